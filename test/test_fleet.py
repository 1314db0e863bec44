"""The fleet: many arms stepped by one batched loop, each exactly as a single arm (no DDS)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from test_controller import DT, GAINS, LIMITS, SETTINGS, goal

from scara_ros.core.motion.reference import MotionSource
from scara_ros.core.outcome import ErrorCode
from scara_ros.core.owner.arm_controller import ArmController
from scara_ros.core.owner.fleet_controller import FleetController
from scara_ros.core.physics.compiled_loop import CompiledLoop, _compiled
from scara_ros.core.physics.computed_torque import FLOAT_STEPS, ComputedTorqueGains
from scara_ros.core.physics.dynamics import load_dynamics
from scara_ros.core.physics.fleet_simulation import FleetSimulation
from scara_ros.core.physics.simulation import ArmSimulation

pytestmark = pytest.mark.core

MODEL = load_dynamics()
STEPS = 10  # physics steps per tick, as the simulator's 1 kHz / 100 Hz
HOME = np.array(SETTINGS.initial_positions)
TARGETS = [[0.9, 1.2, 0.1, -0.8], [-0.5, 0.8, 0.05, 0.3], [0.2, -1.0, 0.15, 2.0]]


def fleet(count: int, settings=SETTINGS) -> FleetController:
    initial = HOME + 0.05 * np.arange(count)[:, None]  # each arm starts elsewhere
    return FleetController(FleetSimulation(MODEL, GAINS, settings, initial), LIMITS)


def single(initial, settings=SETTINGS) -> ArmController:
    initial_settings = dataclasses.replace(settings, initial_positions=tuple(initial))
    return ArmController(ArmSimulation(MODEL, GAINS, initial_settings), LIMITS)


def largest_difference(count: int, moving: int, settings=SETTINGS, ticks: int = 150) -> float:
    """Step a fleet of ``count`` arms, the first ``moving`` of them to targets, and as many
    single-arm simulators side by side for ``ticks`` ticks (150: accelerating, cruising and
    arriving); the largest difference of their states (rad, m, per s, N m, N)."""
    arms = fleet(count, settings)
    alone = [single(arm.simulation.state[0], settings) for arm in arms.arms]
    for index in range(moving):  # in both modes; the others hold
        mode = "sequential" if index % 3 == 1 else "simultaneous"
        target = TARGETS[index % len(TARGETS)]
        arms.arms[index].start_goal(goal(target, mode))
        alone[index].start_goal(goal(target, mode))
    worst = 0.0
    for _ in range(ticks):
        snapshots = arms.tick(STEPS)
        for snapshot, arm in zip(snapshots, alone, strict=True):
            expected = arm.tick(STEPS)
            assert snapshot.time == expected.time
            for field in ("position", "velocity", "effort"):
                error = np.abs(np.subtract(getattr(snapshot, field), getattr(expected, field)))
                worst = max(worst, float(error.max()))
    return worst


@pytest.mark.slow  # about a minute: the single arms step in Python floats
@pytest.mark.parametrize("integrator", sorted(FLOAT_STEPS))
def test_every_arm_of_a_fleet_steps_as_the_single_arm_simulator(integrator) -> None:
    settings = dataclasses.replace(SETTINGS, integrator=integrator)
    # to the bit: the single arm's Python float code, compiled by numba without fast-math or
    # SVML, calling the same libm in the same process (numpy's kernels play no part)
    assert largest_difference(5, 3, settings) == 0.0


@pytest.mark.slow
def test_a_hundred_moving_arms_step_as_the_single_arm_to_the_bit() -> None:
    assert largest_difference(100, 100, ticks=40) == 0.0


def test_a_goal_moves_its_arm_only() -> None:
    arms = fleet(4)
    start = [arm.snapshot.position for arm in arms.arms]
    ticket = arms.arms[2].start_goal(goal(TARGETS[0]))
    for _ in range(300):
        arms.tick(STEPS)
        if ticket.wait(0.0) is not None:
            break
    assert ticket.wait(0.0).success
    for index, arm in enumerate(arms.arms):
        moved = np.abs(np.subtract(arm.snapshot.position, start[index])).max()
        assert (moved > 0.1) == (index == 2), index
    np.testing.assert_allclose(arms.arms[2].snapshot.position, TARGETS[0], atol=1e-3)


class FailingMotion(MotionSource):
    def __call__(self, t: float):
        raise FloatingPointError("injected")


def test_one_arms_fault_stops_that_arm_only_and_says_so() -> None:
    arms = fleet(3)
    for arm in arms.arms:
        arm.start_goal(goal(TARGETS[0]))
    arms.tick(STEPS)
    broken = arms.arms[1]
    broken.motion.__class__ = FailingMotion  # its reference raises from now on
    held = arms.fleet.q[1].copy()
    snapshots = arms.tick(STEPS)
    assert "FloatingPointError: injected" in snapshots[1].failure
    assert snapshots[0].failure == snapshots[2].failure == ""
    for _ in range(5):
        snapshots = arms.tick(STEPS)
    np.testing.assert_array_equal(snapshots[1].position, held)  # holds its last state
    assert snapshots[0].position != snapshots[2].position  # the others go on


def test_a_blow_up_of_one_arm_stops_it_and_a_reset_brings_it_back() -> None:
    arms = fleet(3)
    arms.fleet.qd[0] = [1e200, 0.0, 0.0, 0.0]  # the energy guard sees what no step gives
    arms.fleet.at_fixed_point[:] = 0
    snapshots = arms.tick(STEPS)
    assert "numerical blow-up" in snapshots[0].failure
    assert snapshots[1].failure == snapshots[2].failure == ""
    refused = arms.arms[0].start_goal(goal(TARGETS[1]))
    arms.tick(STEPS)
    assert refused.wait(0.0).code == ErrorCode.STOPPED
    reset = arms.arms[0].reset()
    snapshots = arms.tick(STEPS)
    assert reset.wait(0.0).success and snapshots[0].failure == ""
    np.testing.assert_allclose(snapshots[0].position, HOME, atol=1e-9)
    assert snapshots[0].time == pytest.approx(STEPS * DT)


def test_idle_arms_are_not_stepped_but_their_time_goes_on() -> None:
    arms = fleet(4)
    for _ in range(3):
        arms.tick(STEPS)  # settle to the held fixed point
    before = arms.fleet.q.copy()
    stepped = []
    original = arms.fleet._step_together

    def recorded(rows, *args):
        stepped.append(rows.tolist())
        original(rows, *args)

    arms.fleet._step_together = recorded
    arms.arms[3].start_goal(goal(TARGETS[2]))
    snapshots = arms.tick(STEPS)
    assert stepped == [[3]]
    np.testing.assert_array_equal(arms.fleet.q[:3], before[:3])
    assert all(s.time == pytest.approx(4 * STEPS * DT) for s in snapshots)


def test_new_gains_or_model_values_reuse_the_compiled_loop() -> None:
    run = _compiled()["_run_arms"]
    CompiledLoop.prepared(MODEL, GAINS, "rkam")
    compiled = len(run.signatures)
    stiffer = ComputedTorqueGains.from_natural_frequency([40.0] * 4, [1.0] * 4)
    heavier = dataclasses.replace(MODEL, quill_mass=MODEL.quill_mass + 1.0)
    CompiledLoop.prepared(heavier, stiffer, "rkam")
    assert len(run.signatures) == compiled  # the same types: nothing compiled again
