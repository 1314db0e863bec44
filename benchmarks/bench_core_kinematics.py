"""Batch FK and IK throughput against the same core calls made one pose at a time.

Run: ``python benchmarks/bench_core_kinematics.py [--poses N] [--loop M]``. Random joint
vectors within the limits of config/arm.yaml give reachable poses; each case times the batch
call (best of a few repeats) and a Python loop over single poses, then prints poses per second
and their ratio. Then it prints the cost of one call for one pose made as the service nodes
make it: solve_ik with (1, 3), (1,) and (1, 4) arrays, joint_errors of one row, forward of
one q. Targets: batch >= 100x the loop and >= 2 million poses/s; one pose <= 25 us a call.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # measure this source tree

from scara_ros.core.arm import kinematics
from scara_ros.core.arm.kinematics import forward, solve_ik, solve_ik_pose
from scara_ros.core.arm.model import ScaraModel, joint_errors, load_model

MIN_RATIO, MIN_BATCH_RATE, MAX_SINGLE_US = 100.0, 2e6, 25.0


def best_seconds(run: Callable[[], object], repeats: int) -> float:
    """Shortest wall time of ``repeats`` calls (s): the least disturbed by other processes."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        run()
        times.append(time.perf_counter() - start)
    return min(times)


def random_configurations(model: ScaraModel, count: int, elbow: str) -> np.ndarray:
    """(count, 4) joint vectors within the limits, on the given elbow branch if any."""
    q = np.random.default_rng(2024).uniform(model.lower, model.upper, (count, 4))
    if elbow:
        q[:, 1] = np.abs(q[:, 1]) * (1.0 if elbow == "right" else -1.0)
    return q


def ik_cases(model: ScaraModel, poses: int) -> list[tuple[str, Callable, Callable]]:
    """(name, batch call, single-pose call) for each elbow option and method."""
    cases = []
    for elbow in kinematics.ELBOWS:
        position, yaw = forward(model, random_configurations(model, poses, elbow))
        for method in kinematics.IK_METHODS:

            def batch(p=position, y=yaw, e=elbow, m=method) -> None:
                result = solve_ik(model, p, y, elbow=e, method=m)
                assert result.success.all(), "benchmark poses must be reachable"

            def single(i: int, p=position, y=yaw, e=elbow, m=method) -> None:
                solve_ik(model, p[i], y[i], elbow=e, method=m)

            cases.append((f"IK elbow={elbow!r:7} {method}", batch, single))
    return cases


def single_pose_cases(
    model: ScaraModel, count: int
) -> list[tuple[str, Callable, Callable | None]]:
    """(name, call for pose i, seeded call or None) for one pose, as the nodes pass it."""
    cases = []
    for elbow in kinematics.ELBOWS:
        q = random_configurations(model, count, elbow)
        position, yaw = forward(model, q)
        requests = list(zip(position.tolist(), yaw.tolist(), q.tolist(), strict=True))
        for method in kinematics.IK_METHODS:

            def call(i: int, r=requests, e=elbow, m=method) -> None:
                solve_ik_pose(model, r[i][0], r[i][1], e, m)

            def seeded(i: int, r=requests, e=elbow, m=method) -> None:
                solve_ik_pose(model, r[i][0], r[i][1], e, m, r[i][2])

            cases.append((f"solve_ik_pose elbow={elbow!r:7} {method}", call, seeded))
    rows = [row[np.newaxis] for row in random_configurations(model, count, "")]
    cases.append(("joint_errors one row", lambda i: joint_errors(model, rows[i]), None))
    cases.append(("forward one q", lambda i: forward(model, rows[i][0]), None))
    return cases


def microseconds_per_call(call: Callable[[int], object], count: int) -> float:
    """Best per-call time (us) of ``count`` calls for distinct poses, over 3 repeats."""
    return best_seconds(lambda: [call(i) for i in range(count)], 3) / count * 1e6


def report_single_pose(model: ScaraModel, count: int) -> bool:
    """Print the per-call cost of one pose; True if every one is within MAX_SINGLE_US."""
    print(f"{'one pose, as the nodes call':37} {'us/call':>8} {'seeded':>8}  targets")
    all_met = True
    for name, call, seeded in single_pose_cases(model, count):
        costs = [microseconds_per_call(c, count) for c in (call, seeded) if c is not None]
        met = max(costs) <= MAX_SINGLE_US
        all_met &= met
        shown = " ".join(f"{cost:8.1f}" for cost in costs)
        print(f"{name:37} {shown:17}  {'met' if met else 'MISSED'}")
    return all_met


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=1_000_000, help="batch size")
    parser.add_argument("--loop", type=int, default=3000, help="single-pose calls timed")
    parser.add_argument("--repeats", type=int, default=5, help="batch timings, best kept")
    args = parser.parse_args()
    model = load_model()
    q = random_configurations(model, args.poses, "")
    cases = [("FK", lambda: forward(model, q), lambda i: forward(model, q[i]))]
    cases += ik_cases(model, args.poses)
    print(f"core: {kinematics.__file__}")
    print(f"{args.poses} poses per batch, {args.loop} single-pose calls per loop")
    print(f"{'case':32} {'batch poses/s':>14} {'loop poses/s':>13} {'ratio':>7}  targets")
    all_met = True
    for name, batch, single in cases:
        batch_rate = args.poses / best_seconds(batch, args.repeats)
        loop_rate = args.loop / best_seconds(lambda s=single: [s(i) for i in range(args.loop)], 2)
        ratio = batch_rate / loop_rate
        met = ratio >= MIN_RATIO and batch_rate >= MIN_BATCH_RATE
        all_met &= met
        verdict = "met" if met else "MISSED"
        print(f"{name:32} {batch_rate:14.3e} {loop_rate:13.3e} {ratio:7.0f}  {verdict}")
    all_met &= report_single_pose(model, args.loop)
    print(
        f"targets (ratio >= {MIN_RATIO:g}, batch >= {MIN_BATCH_RATE:.0e} poses/s,"
        f" one pose <= {MAX_SINGLE_US:g} us):",
        "all met" if all_met else "MISSED",
    )


if __name__ == "__main__":
    main()
