"""Throughput of the batched RKAM closed loop, against scipy's solve_ivp, and one arm's speed.

1. Arm-steps per second of ``closed_loop_step`` (computed torque held over each step, RKAM,
   dt = 1 ms) on the AdeptThree model for 1, 100, 1 000 and 10 000 arms (target: >= 3e6 at
   1 000 arms or more, one core).
2. RKAM at dt = 1 ms against ``scipy.integrate.solve_ivp`` (RK45) at the loosest tolerance
   that is as accurate at the final time (both against DOP853 at rtol 1e-12), as a ratio of
   wall times, on two problems: the closed loop with the torque law inside the right-hand
   side (smooth: an adaptive step can be long), and the simulator's own problem, the torque
   held over each 1 ms control step (solve_ivp restarts every step).
3. Real-time factor of ONE arm: bare ``SingleArmLoop.step`` calls in a Python loop, and
   ``ArmSimulation.advance(10)`` with its energy guard, as the joint-simulator node calls it,
   for every integrator, and each one's cost per dynamics evaluation (stage) against RKAM's
   (targets: >= 120 with RKAM, so that the node with its publishing stays above 50; every
   integrator's cost per stage at most twice RKAM's).

Timings are the best of several repeats (the machine is shared). scipy is needed here only.
Run: ``python benchmarks/bench_stepper.py``.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from collections.abc import Callable

import numpy as np
from scipy.integrate import solve_ivp

from scara_ros.core.params import config_path, load_params_file
from scara_ros.core.physics.computed_torque import (
    ComputedTorqueGains,
    SingleArmLoop,
    closed_loop_step,
    computed_torque,
)
from scara_ros.core.physics.dynamics import ScaraDynamics, forward_dynamics, load_dynamics
from scara_ros.core.physics.integrators import RKAM, STEPPERS, Acceleration
from scara_ros.core.physics.simulation import ArmSimulation, SimulationSettings
from scara_ros.core.sample import JointSample

DT = 1e-3  # s
ARM_COUNTS = (1, 100, 1_000, 10_000)
START_LOW = np.array([-1.0, 0.3, 0.05, -1.0])  # rad, rad, m, rad: inside the joint limits
START_HIGH = np.array([1.0, 1.5, 0.25, 1.0])
MOVE = np.array([0.05, -0.05, 0.01, 0.1])  # set-point offsets small enough not to saturate
STEPS_PER_MESSAGE = 10  # the node's advance() per joint_states message: 100 Hz at dt = 1 ms
SIMULATION_TARGET = [0.3, 0.9, 0.1, 0.2]  # rad, rad, m, rad: a move that saturates at first


def arms(count: int, seed: int = 0) -> tuple[np.ndarray, JointSample]:
    """Random start positions of ``count`` arms and set points near them."""
    start = np.random.default_rng(seed).uniform(START_LOW, START_HIGH, (count, 4))
    return start, JointSample.at_rest(start + MOVE)


def best_time(run: Callable[[], object], repeats: int) -> float:
    """Shortest wall time of ``repeats`` runs (s)."""
    times = []
    for _ in range(repeats):
        began = time.perf_counter()
        run()
        times.append(time.perf_counter() - began)
    return min(times)


def batched_throughput(model: ScaraDynamics, gains: ComputedTorqueGains, count: int) -> float:
    """Arm-steps per second of closed_loop_step for ``count`` arms."""
    q, reference = arms(count)
    steps = max(50, 200_000 // max(count, 100))

    def run() -> None:
        state = q, np.zeros_like(q)
        for _ in range(steps):
            state = closed_loop_step(model, gains, reference, *state, DT)[:2]

    return count * steps / best_time(run, repeats=5)


def continuous_closed_loop(
    model: ScaraDynamics, gains: ComputedTorqueGains, reference: JointSample
) -> Acceleration:
    """q'' of the arms with the torque law evaluated inside the right-hand side."""

    def acceleration(_t, q, qd):
        return forward_dynamics(model, q, qd, computed_torque(model, gains, reference, q, qd))

    return acceleration


def held_torque(model: ScaraDynamics, torque: np.ndarray) -> Acceleration:
    """q'' of the arms under a torque held constant."""
    return lambda _t, q, qd: forward_dynamics(model, q, qd, torque)


def first_order(acceleration: Acceleration, shape: tuple[int, ...]):
    """x' = F(t, x) for solve_ivp, x = (q, qd) flattened."""

    def rhs(t, x):
        q, qd = x.reshape(2, *shape)
        return np.concatenate([qd.ravel(), acceleration(t, q, qd).ravel()])

    return rhs


def loosest_matching_rtol(solve: Callable[[float], np.ndarray], exact: np.ndarray, error: float):
    """The largest RK45 rtol (decades) whose final-time error is at most ``error``."""
    for rtol in 10.0 ** -np.arange(2, 13):
        if np.abs(solve(rtol) - exact).max() <= error:
            return rtol
    raise RuntimeError("no tolerance matches")


def continuous_comparison(model, gains, count: int, horizon: float = 0.2) -> tuple[float, ...]:
    """(RKAM error, rtol, RKAM s, solve_ivp s) on the continuous closed loop."""
    q, reference = arms(count, seed=1)
    acceleration = continuous_closed_loop(model, gains, reference)
    rhs, x0 = first_order(acceleration, q.shape), np.concatenate([q.ravel(), np.zeros(q.size)])

    def rkam() -> np.ndarray:
        y, v = q, np.zeros_like(q)
        for n in range(round(horizon / DT)):
            y, v = RKAM(acceleration, n * DT, y, v, DT)
        return np.concatenate([y.ravel(), v.ravel()])

    def scipy(rtol: float, method: str = "RK45") -> np.ndarray:
        return solve_ivp(rhs, (0, horizon), x0, method=method, rtol=rtol, atol=rtol * 1e-3).y[
            :, -1
        ]

    exact = scipy(1e-12, "DOP853")
    error = np.abs(rkam() - exact).max()
    rtol = loosest_matching_rtol(scipy, exact, error)
    return error, rtol, best_time(rkam, 3), best_time(lambda: scipy(rtol), 3)


def control_rate_comparison(model, gains, count: int, steps: int = 50) -> tuple[float, ...]:
    """(RKAM error, rtol, RKAM s, solve_ivp s) on the simulator's problem: the torque held
    over each 1 ms control step, so solve_ivp restarts every step."""
    q0, reference = arms(count, seed=2)

    def scipy(rtol: float, method: str = "RK45") -> np.ndarray:
        q, qd = q0, np.zeros_like(q0)
        for _ in range(steps):
            torque = computed_torque(model, gains, reference, q, qd)
            rhs = first_order(held_torque(model, torque), q.shape)
            x0 = np.concatenate([q.ravel(), qd.ravel()])
            x = solve_ivp(rhs, (0, DT), x0, method=method, rtol=rtol, atol=rtol * 1e-3).y[:, -1]
            q, qd = x.reshape(2, *q.shape)
        return np.concatenate([q.ravel(), qd.ravel()])

    def rkam() -> np.ndarray:
        q, qd = q0, np.zeros_like(q0)
        for _ in range(steps):
            q, qd, _ = closed_loop_step(model, gains, reference, q, qd, DT)
        return np.concatenate([q.ravel(), qd.ravel()])

    exact = scipy(1e-12, "DOP853")
    error = np.abs(rkam() - exact).max()
    rtol = loosest_matching_rtol(scipy, exact, error)
    return error, rtol, best_time(rkam, 3), best_time(lambda: scipy(rtol), 3)


def single_arm_real_time_factor(model: ScaraDynamics, gains: ComputedTorqueGains) -> float:
    """Simulated seconds per wall second of one arm stepped at DT in a Python loop."""
    q, reference = arms(1)
    steps = 5_000

    def run() -> None:
        loop = SingleArmLoop(model, gains, q[0])
        loop.command(reference.position[0])
        for _ in range(steps):
            loop.step(DT)

    return steps * DT / best_time(run, repeats=7)


def simulation_real_time_factor(
    model: ScaraDynamics, gains: ComputedTorqueGains, integrator: str
) -> float:
    """Simulated seconds per wall second of ``ArmSimulation.advance(STEPS_PER_MESSAGE)``
    (energy guard included) with the settings of config/simulator.yaml (and the payload's
    of config/dynamics.yaml) and ``integrator``."""
    files = ("simulator.yaml", "dynamics.yaml")
    values = {k: v for name in files for k, v in load_params_file(config_path(name)).items()}
    settings = SimulationSettings.from_params(values)
    settings = dataclasses.replace(settings, integrator=integrator)
    calls = 300

    def run() -> None:
        simulation = ArmSimulation(model, gains, settings)
        simulation.command(SIMULATION_TARGET)
        for _ in range(calls):
            simulation.advance(STEPS_PER_MESSAGE)

    return calls * STEPS_PER_MESSAGE * settings.dt / best_time(run, repeats=7)


STAGES = {"rkam": 3, "rkgm1": 2, "rkgm2": 2, "rk4": 4, "euler": 1}  # evaluations per step


def main() -> None:
    argparse.ArgumentParser(description=__doc__.splitlines()[0]).parse_args()
    model = load_dynamics()
    gains = ComputedTorqueGains.from_params(load_params_file(config_path("dynamics.yaml")))
    print("batched RKAM closed loop (computed torque, dt = 1 ms)")
    for count in ARM_COUNTS:
        rate = batched_throughput(model, gains, count)
        print(f"  {count:6d} arms: {rate / 1e6:6.2f} M arm-steps/s")
    comparisons = (
        ("torque law inside the RHS, 0.2 s", continuous_comparison),
        ("torque held per 1 ms control step, 50 steps", control_rate_comparison),
    )
    for title, compare in comparisons:
        print(f"RKAM (dt = 1 ms) against solve_ivp RK45 at matched accuracy: {title}")
        for count in (10, 1_000):
            error, rtol, rkam_s, scipy_s = compare(model, gains, count)
            print(
                f"  {count:6d} arms: RKAM error {error:.1e}, matched by RK45 rtol {rtol:.0e};"
                f" RKAM {rkam_s * 1e3:.1f} ms, solve_ivp {scipy_s * 1e3:.1f} ms:"
                f" solve_ivp / RKAM time = {scipy_s / rkam_s:.2f}"
            )
    factor = single_arm_real_time_factor(model, gains)
    print(f"one arm, SingleArmLoop.step in a Python loop: real-time factor {factor:.0f}")
    print(f"one arm, ArmSimulation.advance({STEPS_PER_MESSAGE}) with the energy guard:")
    factors = {name: simulation_real_time_factor(model, gains, name) for name in STEPPERS}
    rkam_stage = 1.0 / (factors["rkam"] * STAGES["rkam"])
    for integrator, factor in factors.items():
        per_stage = 1.0 / (factor * STAGES[integrator]) / rkam_stage
        print(
            f"  {integrator:6s}: real-time factor {factor:6.1f};"
            f" cost per stage {per_stage:.2f} x RKAM's"
        )


if __name__ == "__main__":
    main()
