"""ArmController: the goal state machine and the inbox, driven tick by tick with no DDS."""

from __future__ import annotations

import dataclasses
import threading

import numpy as np
import pytest

from scara_ros.core.motion.limits import load_motion_limits
from scara_ros.core.motion.planner import plan_move
from scara_ros.core.motion.reference import REST_SPEED
from scara_ros.core.outcome import ErrorCode, Outcome
from scara_ros.core.owner.arm_controller import (
    ArmController,
    ArmSnapshot,
    MoveGoal,
    Planned,
    Ticket,
)
from scara_ros.core.params import config_path, load_params_file
from scara_ros.core.physics.computed_torque import ComputedTorqueGains
from scara_ros.core.physics.dynamics import load_dynamics
from scara_ros.core.physics.simulation import ArmSimulation, SimulationSettings
from scara_ros.core.sample import JointSample

pytestmark = pytest.mark.core

VALUES = load_params_file(config_path("simulator.yaml")) | load_params_file(
    config_path("dynamics.yaml")
)
LIMITS = load_motion_limits()
SETTINGS = SimulationSettings.from_params(VALUES)
GAINS = ComputedTorqueGains.from_params(VALUES)
DT = SETTINGS.dt
TARGET = np.array([0.9, 1.2, 0.1, -0.8])
SLACK = 1e-6  # relative slack of limit checks (ruckig's float rounding)


def controller() -> ArmController:
    return ArmController(ArmSimulation(load_dynamics(), GAINS, SETTINGS), LIMITS)


def goal(target=TARGET, mode: str = "simultaneous", scaling: float = 1.0) -> MoveGoal:
    return MoveGoal(np.asarray(target, dtype=float), mode, scaling)


def run(
    arm: ArmController, ticket: Ticket, steps: int = 1, most: float = 20.0
) -> tuple[Outcome, list[ArmSnapshot]]:
    """Tick until ``ticket`` ends (at most ``most`` simulated s); the outcome and snapshots."""
    snapshots = []
    for _ in range(round(most / (steps * DT))):
        snapshots.append(arm.tick(steps))
        outcome = ticket.wait(0.0)
        if outcome is not None:
            return outcome, snapshots
    raise AssertionError(f"no outcome within {most} s")


def ticks(arm: ArmController, count: int, steps: int = 1) -> list[ArmSnapshot]:
    return [arm.tick(steps) for _ in range(count)]


def references(snapshots: list[ArmSnapshot]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Reference positions, velocities and accelerations, (N, 4) each."""
    samples = [s.reference for s in snapshots]
    return tuple(
        np.array([getattr(r, f) for r in samples])
        for f in ("position", "velocity", "acceleration")
    )


def assert_within_limits(snapshots: list[ArmSnapshot]) -> None:
    """The reference never exceeds a velocity or acceleration limit, nor jumps."""
    position, velocity, acceleration = references(snapshots)
    assert np.all(np.abs(velocity) <= LIMITS.max_velocity * (1 + SLACK) + SLACK)
    assert np.all(np.abs(acceleration) <= LIMITS.max_acceleration * (1 + SLACK) + SLACK)
    jumps = np.abs(np.diff(velocity, axis=0))  # per step of DT: at most max acceleration * DT
    assert np.all(jumps <= LIMITS.max_acceleration * DT * (1 + SLACK) + SLACK)
    moves = np.abs(np.diff(position, axis=0))
    assert np.all(moves <= LIMITS.max_velocity * DT * (1 + SLACK) + SLACK)


def test_a_goal_succeeds_within_the_goal_tolerance_after_its_plan():
    arm = controller()
    start = arm.snapshot.reference
    duration = plan_move(LIMITS, start, TARGET).plan.duration
    outcome, snapshots = run(arm, arm.start_goal(goal()), steps=10)
    assert outcome.success and outcome.code == ErrorCode.SUCCESSFUL, outcome.reason
    assert outcome.reason == "reached the target"
    assert np.max(np.abs(np.array(outcome.position) - TARGET)) <= LIMITS.goal_tolerance
    assert duration <= outcome.time <= duration + LIMITS.settle_time
    progress = [s.goal.progress for s in snapshots if s.goal is not None]
    assert progress == sorted(progress) and 0.9 < progress[-1] <= 1.0
    assert snapshots[-1].goal is None  # no goal is active after the outcome


def test_a_plan_made_from_the_current_reference_is_used_and_a_stale_one_replanned():
    arm = controller()
    start = arm.snapshot.reference
    planned = Planned(plan_move(LIMITS, start, TARGET), start)
    assert run(arm, arm.start_goal(goal(), planned), steps=10)[0].success
    stale = JointSample.at_rest([0.0, 0.3, 0.0, 0.0])  # not where the arm is now
    wrong = plan_move(LIMITS, stale, [0.0, 0.6, 0.0, 0.0])
    back = np.array([0.2, 0.8, 0.05, 0.1])
    outcome, snapshots = run(arm, arm.start_goal(goal(back), Planned(wrong, stale)), steps=1)
    assert outcome.success, outcome.reason
    np.testing.assert_allclose(outcome.position, back, atol=LIMITS.goal_tolerance)
    assert_within_limits(snapshots)  # planned anew from the real reference: no jump


def test_sequential_goals_move_one_joint_at_a_time_in_order():
    arm = controller()
    outcome, snapshots = run(arm, arm.start_goal(goal(mode="sequential")), steps=5)
    assert outcome.success, outcome.reason
    active = [s.goal.active_joint for s in snapshots if s.goal is not None]
    order = [joint for i, joint in enumerate(active) if i == 0 or active[i - 1] != joint]
    assert order == [1, 2, 3, 4]
    position = references(snapshots)[0]
    for index in range(1, len(position)):
        now, last = snapshots[index].goal, snapshots[index - 1].goal
        joint = now and now.active_joint
        if joint in (1, 2, 3, 4) and last is not None and last.active_joint == joint:
            still = [j for j in range(4) if j != joint - 1]
            np.testing.assert_array_equal(position[index, still], position[index - 1, still])


def test_a_newer_goal_preempts_and_the_reference_stays_smooth():
    arm = controller()
    first = arm.start_goal(goal())
    before = ticks(arm, 300)
    assert np.max(np.abs(before[-1].reference.velocity)) > 0.1  # well under way
    second = arm.start_goal(goal([-0.5, 0.7, 0.15, 1.0]))
    after = ticks(arm, 1)
    preempted = first.wait(0.0)
    assert preempted.code == ErrorCode.PREEMPTED
    assert preempted.reason == "preempted by a newer goal"
    outcome, rest = run(arm, second)
    assert outcome.success, outcome.reason
    assert_within_limits(before + after + rest)


def test_cancel_brakes_within_the_limits_and_ends_canceled_at_rest():
    arm = controller()
    ticket = arm.start_goal(goal())
    moving = ticks(arm, 400)
    speed = np.max(np.abs(moving[-1].reference.velocity))
    assert speed > 0.5
    reply = arm.cancel(ticket)
    outcome, braking = run(arm, ticket)
    assert reply.wait(0.0).success
    assert outcome.canceled and outcome.reason == "canceled: the arm is at rest"
    assert_within_limits(moving + braking)
    assert np.all(np.abs(braking[-1].reference.velocity) < REST_SPEED)
    stop_time = outcome.time - moving[-1].time
    assert stop_time < 2.0 * speed / LIMITS.max_acceleration.min() + 0.5  # braked, not coasted
    position = references(braking)[0]
    assert np.all(position >= LIMITS.lower - SLACK) and np.all(position <= LIMITS.upper + SLACK)


def test_cancel_of_a_goal_that_is_not_active_is_refused():
    arm = controller()
    done = arm.start_goal(goal(arm.snapshot.position))  # already there: succeeds at once
    assert run(arm, done)[0].success
    reply = arm.cancel(done)
    arm.tick(1)
    assert reply.wait(0.0).code == ErrorCode.REFUSED


def test_a_goal_the_arm_cannot_settle_on_is_aborted_after_the_settle_time():
    arm = controller()
    sluggish = ComputedTorqueGains.from_natural_frequency([2.0] * 4, [1.0] * 4)
    quick = dataclasses.replace(LIMITS, settle_time=0.05)
    arm.reconfigure(sluggish, SETTINGS, quick)
    start = arm.snapshot.reference
    duration = plan_move(quick, start, TARGET).plan.duration
    outcome, _ = run(arm, arm.start_goal(goal()))
    assert outcome.code == ErrorCode.GOAL_TOLERANCE_VIOLATED
    assert "goal position error" in outcome.reason and "is beyond the tolerance" in outcome.reason
    assert outcome.reason.endswith("after motion.settle_time = 0.05 s")
    assert outcome.time == pytest.approx(duration + 0.05, abs=2 * DT)


def test_a_reset_during_a_goal_aborts_it_and_returns_to_the_initial_state():
    arm = controller()
    ticket = arm.start_goal(goal())
    ticks(arm, 200, steps=1)
    reply = arm.reset()
    snapshot = arm.tick(0)
    assert ticket.wait(0.0).code == ErrorCode.PREEMPTED
    assert ticket.wait(0.0).reason == "preempted by a reset"
    assert reply.wait(0.0).success and snapshot.time == 0.0
    assert snapshot.position == SETTINGS.initial_positions
    np.testing.assert_array_equal(snapshot.reference.position, SETTINGS.initial_positions)
    assert not np.any(snapshot.reference.velocity) and snapshot.goal is None


def test_a_velocity_command_preempts_a_goal_smoothly():
    arm = controller()
    ticket = arm.start_goal(goal())
    before = ticks(arm, 300)
    command = [-0.2, 0.1, 0.0, 0.3]
    replies, after = [], []
    for _ in range(10):  # a 20 Hz teleoperation stream, within the command timeout
        replies.append(arm.command_velocity(command))
        after += ticks(arm, 50)
    assert all(reply.wait(0.0).success for reply in replies)
    assert ticket.wait(0.0).reason == "preempted by a joint velocity command"
    np.testing.assert_allclose(after[-1].reference.velocity, command, atol=1e-9)
    assert_within_limits(before + after)


def test_a_fault_aborts_the_goal_refuses_motion_until_a_reset():
    arm = controller()
    ticket = arm.start_goal(goal())
    ticks(arm, 50, steps=10)

    def fail(*_):
        raise RuntimeError("injected")

    arm.simulation.loop.command = fail
    held = arm.tick(10)
    outcome = ticket.wait(0.0)
    assert outcome.code == ErrorCode.STOPPED and "RuntimeError: injected" in outcome.reason
    assert "call scara/reset" in held.stopped
    assert arm.tick(10).position == held.position  # the last finite state, held
    refused = arm.start_goal(goal())
    velocity = arm.command_velocity([0.1, 0.0, 0.0, 0.0])
    arm.tick(10)
    assert refused.wait(0.0).code == ErrorCode.STOPPED
    assert velocity.wait(0.0).code == ErrorCode.STOPPED
    arm.reset()
    assert arm.tick(10).failure == ""
    assert run(arm, arm.start_goal(goal()), steps=10)[0].success


def test_a_fault_while_applying_a_command_is_reported_not_raised():
    arm = controller()

    def broken(*_):
        raise ValueError("bad follower")

    arm.motion.follow_velocity = broken
    reply = arm.command_velocity([0.1, 0.0, 0.0, 0.0])
    snapshot = arm.tick(1)
    assert reply.wait(0.0).code == ErrorCode.STOPPED
    assert "ValueError: bad follower" in snapshot.failure


def test_steps_only_while_paused_by_exactly_that_many_steps():
    arm = controller()
    running = arm.step(5)
    arm.tick(0)
    assert running.wait(0.0).reason == "the simulation is running: pause it first (scara/pause)"
    arm.pause(True)
    paused = arm.tick(10)
    assert paused.paused and arm.tick(10).time == paused.time  # paused: time stands
    reply = arm.step(7)
    arm.tick(0)
    assert reply.wait(0.0).time == pytest.approx(paused.time + 7 * DT, abs=1e-12)
    too_many = arm.step(round(1 / DT) + 1)
    arm.tick(0)
    assert "must be from 1 to 1000" in too_many.wait(0.0).reason


def test_commands_from_many_threads_are_each_applied_once_in_order():
    arm = controller()
    tickets: list[list[Ticket]] = [[] for _ in range(4)]

    def send(mine: list[Ticket], sign: float) -> None:
        for k in range(200):
            mine.append(arm.command_velocity([sign * 1e-3 * k, 0.0, 0.0, 0.0]))

    senders = [threading.Thread(target=send, args=(t, 1.0)) for t in tickets]
    for sender in senders:
        sender.start()
    while any(s.is_alive() for s in senders):
        arm.tick(1)
    arm.tick(1)
    outcomes = [[t.wait(0.0) for t in mine] for mine in tickets]
    assert all(o is not None and o.success for mine in outcomes for o in mine)
    for mine in outcomes:  # each thread's commands are applied in the order it sent them
        times = [o.time for o in mine]
        assert times == sorted(times)
