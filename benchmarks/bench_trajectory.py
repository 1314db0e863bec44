"""Planning time per 4-joint move through scara_ros.core.motion.planner against bare ruckig.

Run: ``python benchmarks/bench_trajectory.py [--moves N]``. Random rest states and targets
within the limits of config/arm.yaml and config/motion.yaml; every move is timed alone
(perf_counter_ns) through ``plan_move`` (input checks, ruckig, limit checks, the Plan), and
the baseline makes the same ruckig calculation directly with the same inputs (time
synchronised for a simultaneous move, unsynchronised for a sequential one, whose segments
replay each joint's profile in turn). Prints p50 and p99 in microseconds and their ratios
to the baseline. Target: p50 and p99 <= 50 us per move, wrapper included.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import ruckig

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # measure this source tree

from scara_ros.core.motion import planner
from scara_ros.core.motion.limits import MotionLimits, load_motion_limits
from scara_ros.core.motion.planner import plan_move
from scara_ros.core.sample import JointSample

MAX_MICROSECONDS = 50.0
WARM_UP = 200


class DirectRuckig:
    """Bare ruckig, reusing one input and trajectory, as a hand-written planner would."""

    def __init__(self, limits: MotionLimits) -> None:
        self.tolerance = limits.goal_tolerance
        self.ruckig = ruckig.Ruckig(4)
        self.trajectory = ruckig.Trajectory(4)
        self.input = ruckig.InputParameter(4)
        self.input.max_velocity = limits.max_velocity.tolist()
        self.input.max_acceleration = limits.max_acceleration.tolist()
        self.input.max_jerk = limits.max_jerk.tolist()

    def calculate(
        self, position: list[float], target: list[float], sync: ruckig.Synchronization
    ) -> None:
        """One calculation from rest at ``position`` to rest at ``target``."""
        self.input.current_position = position
        self.input.target_position = target
        self.input.synchronization = sync
        self.ruckig.calculate(self.input, self.trajectory)

    def simultaneous(self, position: list[float], target: list[float]) -> None:
        """One time-synchronised calculation, as plan_move makes."""
        self.calculate(position, target, ruckig.Synchronization.Time)

    def sequential(self, position: list[float], target: list[float]) -> None:
        """One unsynchronised calculation moving the joints beyond the goal tolerance (each
        joint's time-optimal profile, replayed one after another by plan_move)."""
        moved = [
            t if abs(t - p) > self.tolerance else p for p, t in zip(position, target, strict=True)
        ]
        self.calculate(position, moved, ruckig.Synchronization.No)


def microseconds(call: Callable[..., object], arguments: list[tuple]) -> np.ndarray:
    """Wall time (us) of ``call(*args)`` for each tuple of ``arguments``, after a warm-up."""
    for args in arguments[:WARM_UP]:
        call(*args)
    times = np.empty(len(arguments))
    for i, args in enumerate(arguments):
        start = time.perf_counter_ns()
        call(*args)
        times[i] = time.perf_counter_ns() - start
    return times / 1e3


def report(case: str, wrapped: np.ndarray, baseline: np.ndarray) -> bool:
    """Print p50 and p99 (us) of both and their ratios; True if the target is met."""
    p50, p99 = np.percentile(wrapped, [50, 99])
    b50, b99 = np.percentile(baseline, [50, 99])
    met = p99 <= MAX_MICROSECONDS
    ratios = f"{p50 / b50:.1f} {p99 / b99:.1f}"
    verdict = "met" if met else "MISSED"
    print(f"{case:14} {p50:7.1f} {p99:7.1f} {b50:11.1f} {b99:10.1f} {ratios:>11}  {verdict}")
    return met


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--moves", type=int, default=20000, help="random moves per case")
    args = parser.parse_args()
    limits = load_motion_limits()
    rng = np.random.default_rng(2024)
    starts = rng.uniform(limits.lower, limits.upper, (args.moves, 4))
    targets = rng.uniform(limits.lower, limits.upper, (args.moves, 4))
    rest = [JointSample.at_rest(start) for start in starts]
    pairs = list(zip(starts.tolist(), targets.tolist(), strict=True))
    direct = DirectRuckig(limits)
    print(f"core: {planner.__file__}")
    print(f"{args.moves} random moves per case; load average {os.getloadavg()[0]:.2f}")
    print(f"{'case':14} {'p50 us':>7} {'p99 us':>7} {'ruckig p50':>11} {'ruckig p99':>10} ratios")
    all_met = True
    for mode in planner.MODES:
        requests = [(limits, s, t, mode) for s, t in zip(rest, targets, strict=True)]
        wrapped = microseconds(plan_move, requests)
        all_met &= report(mode, wrapped, microseconds(getattr(direct, mode), pairs))
    verdict = "met" if all_met else "MISSED"
    print(f"target (p50 and p99 <= {MAX_MICROSECONDS:g} us per move, wrapper included): {verdict}")


if __name__ == "__main__":
    main()
