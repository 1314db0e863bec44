"""Computed torque with a payload the controller knows or not, and what a payload costs a step.

1. Tracking: the standard move (home (0, 0.5, 0, 0) to (0.9, 1.2, 0.1, -0.8) at velocity
   scaling 0.3, where no joint saturates) of one simulated arm (ArmController over
   ArmSimulation, no DDS), carrying 2 kg at (0.15, -0.05, 0.04) m in the tool frame with
   0.01 kg m^2, with ``control.payload_model`` known and nominal, and without payload as the
   baseline. Printed per joint: the largest tracking error during the move and the error at
   the end of the settle time; and the ratio nominal / known.
2. Cost: the single arm's float loop (steps per second) carrying the offset payload, known
   and nominal, against the same loop without payload, in the same run (alternating, the
   best of 7 runs of 5 000 steps each).
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from scara_ros.core.motion.limits import load_motion_limits
from scara_ros.core.owner.arm_controller import ArmController, MoveGoal
from scara_ros.core.params import config_path, load_params_file
from scara_ros.core.physics.computed_torque import ComputedTorqueGains
from scara_ros.core.physics.dynamics import load_dynamics
from scara_ros.core.physics.payload import NO_PAYLOAD, Payload
from scara_ros.core.physics.simulation import ArmSimulation, SimulationSettings

VALUES = load_params_file(config_path("simulator.yaml")) | load_params_file(
    config_path("dynamics.yaml")
)
SETTINGS = SimulationSettings.from_params(VALUES)
GAINS = ComputedTorqueGains.from_params(VALUES)
NOMINAL, LIMITS = load_dynamics(), load_motion_limits()
PAYLOAD = Payload(2.0, (0.15, -0.05, 0.04), 0.01)
TARGET, SCALING = np.array([0.9, 1.2, 0.1, -0.8]), 0.3
STEPS = 10  # physics steps per tick, as the simulator's 100 Hz
ROUNDS = 7


def arm(payload: Payload, payload_model: str) -> ArmController:
    settings = dataclasses.replace(SETTINGS, payload_model=payload_model)
    controller = ArmController(ArmSimulation(NOMINAL, GAINS, settings), LIMITS)
    controller.set_payload(payload)
    controller.tick(STEPS)
    return controller


def tracking(payload: Payload, payload_model: str) -> tuple[np.ndarray, np.ndarray, str]:
    """Per joint the largest |reference - position| during the move and the error after
    it (rad or m), and how the goal ended."""
    controller = arm(payload, payload_model)
    ticket = controller.start_goal(MoveGoal(TARGET, "simultaneous", SCALING))
    largest = np.zeros(4)
    while (outcome := ticket.wait(0.0)) is None:
        snapshot = controller.tick(STEPS)
        error = np.abs(snapshot.reference.position - np.array(snapshot.position))
        largest = np.maximum(largest, error)
    return largest, np.abs(TARGET - np.array(outcome.position)), outcome.reason


def steps_per_second(payload: Payload, payload_model: str, steps: int = 5_000) -> float:
    loop = arm(payload, payload_model).simulation.loop
    loop.command(TARGET)
    start = time.perf_counter()
    loop.run(steps, SETTINGS.dt)
    return steps / (time.perf_counter() - start)


def main() -> None:
    np.set_printoptions(formatter={"float": lambda x: f"{x:.2g}"})
    print(f"standard move to {TARGET} at scaling {SCALING}, payload {PAYLOAD.describe()}")
    results = {}
    for name, payload, model in (
        ("no payload", NO_PAYLOAD, "known"),
        ("known", PAYLOAD, "known"),
        ("nominal", PAYLOAD, "nominal"),
    ):
        largest, final, reason = tracking(payload, model)
        results[name] = largest
        print(f"{name:>10}: largest error {largest}, at the end {final} ({reason})")
    ratio = results["nominal"].max() / results["known"].max()
    print(f"largest tracking error nominal / known: {ratio:.0f} x")
    cases = {"no payload": (NO_PAYLOAD, "known"), "known": (PAYLOAD, "known")}
    cases["nominal"] = PAYLOAD, "nominal"
    best = dict.fromkeys(cases, 0.0)
    for _ in range(ROUNDS):  # alternating, the best of each: a shared machine's load moves
        for name, (payload, model) in cases.items():
            best[name] = max(best[name], steps_per_second(payload, model))
    for name in ("known", "nominal"):
        print(f"float loop with the payload, {name}: {best[name] / best['no payload']:.2f} x")
    print(f"(without payload {best['no payload']:.0f} steps/s, best of {ROUNDS})")


if __name__ == "__main__":
    main()
