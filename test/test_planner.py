"""Trajectory planning: moves and waypoints, their timing, order, continuity, limits, reasons."""

from __future__ import annotations

import dataclasses
import math
import threading

import numpy as np
import pytest
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st
from motion_cases import LIMITS, MODEL, SLACK, moving, positions

from scara_ros.core.motion.plan import Plan
from scara_ros.core.motion.planner import (
    Planner,
    plan_move,
    plan_waypoints,
    planner_for,
    waypoint_states,
)
from scara_ros.core.sample import JointSample

pytestmark = pytest.mark.core

RUCKIG_PRECISION = 1e-8  # rad or m, per s: how close ruckig brings a joint to its target
DENSE = 2001  # samples per plan

fractions = st.floats(0.0, 1.0)
scalings = st.floats(0.05, 1.0)
modes = st.sampled_from(["simultaneous", "sequential"])


@st.composite
def moving_states(draw: st.DrawFn, rest: bool = True) -> JointSample:
    """A state the arm can be in: at rest (if ``rest``), or part-way along a plan (as when
    preempted)."""
    start = JointSample.at_rest(draw(positions()))
    if rest and draw(st.booleans()):
        return start
    plan = plan_move(LIMITS, start, draw(positions()), draw(modes)).plan
    return plan.sample(draw(fractions) * plan.duration)


def dense(plan: Plan) -> tuple[np.ndarray, JointSample]:
    times = np.linspace(0.0, plan.duration, DENSE)
    return times, plan.sample_many(times)


def assert_within_limits(plan: Plan) -> None:
    """Position, velocity and acceleration bounds at dense samples; jerk via |da| <= j dt.

    Positions may pass a limit by ruckig's precision where a goal lies on it."""
    times, s = dense(plan)
    assert (s.position >= LIMITS.lower - RUCKIG_PRECISION).all()
    assert (s.position <= LIMITS.upper + RUCKIG_PRECISION).all()
    assert (np.abs(s.velocity) <= LIMITS.max_velocity * (1 + SLACK) + RUCKIG_PRECISION).all()
    assert (np.abs(s.acceleration) <= LIMITS.max_acceleration * (1 + SLACK) + SLACK).all()
    jerk_bound = LIMITS.max_jerk * np.diff(times)[:, None] * (1 + SLACK) + SLACK
    assert (np.abs(np.diff(s.acceleration, axis=0)) <= jerk_bound).all()


def assert_passable(plan: Plan) -> None:
    """Each segment ends in a state from which ruckig keeps the speed limits: a joint at
    velocity v with acceleration a reaches |v| + a^2 / (2 max_jerk) before or after it."""
    for segment in plan.segments:
        velocity, acceleration = (np.array(x) for x in segment.final_state[1:])
        peak = np.abs(velocity) + acceleration**2 / (2.0 * LIMITS.max_jerk)
        assert (peak <= LIMITS.max_velocity).all(), (segment.final_state, peak)


def assert_state(sample: JointSample, expected: JointSample, tolerance: float = 1e-12) -> None:
    for name in ("position", "velocity", "acceleration"):
        np.testing.assert_allclose(
            getattr(sample, name), getattr(expected, name), rtol=0, atol=tolerance
        )


# --- plans: timing, order and limits ---------------------------------------------------------


@given(start=positions(), target=positions(), scaling=scalings)
@settings(max_examples=60, deadline=None)
def test_simultaneous_joints_start_at_zero_and_arrive_together(
    start: np.ndarray, target: np.ndarray, scaling: float
) -> None:
    result = plan_move(LIMITS, JointSample.at_rest(start), target, velocity_scaling=scaling)
    assert result.success, result.reason
    plan = result.plan
    movers = np.abs(target - start) > 1e-6
    assume(movers.any())
    assert [s.active_joint for s in plan.segments] == [-1]
    early, late = plan.sample(1e-3 * plan.duration), plan.sample((1 - 1e-3) * plan.duration)
    assert moving(early)[movers].all(), "every moving joint starts at t = 0"
    assert moving(late)[movers].all(), "no moving joint arrives before the others"
    assert_state(plan.sample(plan.duration), JointSample.at_rest(target), RUCKIG_PRECISION)
    np.testing.assert_array_equal(plan.final, target)


@given(start=positions(), target=positions(), keep=st.lists(st.booleans(), min_size=4, max_size=4))
@settings(max_examples=60, deadline=None)
def test_sequential_moves_one_joint_at_a_time_in_order_and_skips_those_at_target(
    start: np.ndarray, target: np.ndarray, keep: list[bool]
) -> None:
    tolerance = LIMITS.goal_tolerance
    target = np.where(keep, start + np.clip(target - start, -tolerance, tolerance) / 2, target)
    plan = plan_move(LIMITS, JointSample.at_rest(start), target, "sequential").plan
    expected = [j + 1 for j in range(4) if abs(target[j] - start[j]) > tolerance]
    assert [s.active_joint for s in plan.segments] == (expected or [-1])
    times, samples = dense(plan)
    movers = moving(samples)
    assert (movers.sum(axis=1) <= 1).all(), "at most one joint moves at a time"
    active = np.array([plan.active_joint(t) for t in times])
    rows, joints = np.nonzero(movers)
    np.testing.assert_array_equal(active[rows], joints + 1)
    assert (np.diff(active) >= 0).all(), "joints move in the order 1, 2, 3, 4"
    moved = np.isin(np.arange(4), np.array(expected) - 1)
    np.testing.assert_allclose(plan.final[moved], target[moved], atol=1e-12)
    np.testing.assert_array_equal(plan.final[~moved], start[~moved])


@given(current=moving_states(), target=positions(), mode=modes, scaling=scalings)
@settings(max_examples=80, deadline=None)
def test_plans_from_any_reachable_state_respect_every_limit_and_start_there(
    current: JointSample, target: np.ndarray, mode: str, scaling: float
) -> None:
    result = plan_move(LIMITS, current, target, mode, scaling)
    if not result.success:
        assert "moving too fast to stop within its limits" in result.reason
        return
    plan = result.plan
    assert_within_limits(plan)
    assert_state(plan.sample(0.0), current)
    assert_state(plan.sample_many(0.0), current)
    assert_state(plan.sample(plan.duration), JointSample.at_rest(plan.final), RUCKIG_PRECISION)


def test_a_plan_that_would_overrun_a_limit_is_refused_naming_it() -> None:
    upper = MODEL.upper[0]
    current = JointSample(
        np.array([upper - 0.05, 0, 0.1, 0]), np.array([2.5, 0, 0, 0]), np.zeros(4)
    )
    for mode in ("simultaneous", "sequential"):
        result = plan_move(LIMITS, current, [0.0, 0.0, 0.1, 0.0], mode)
        assert not result.success and result.plan is None
        assert "moving too fast to stop within its limits: joint1" in result.reason
        assert "above its upper limit 2.618 rad" in result.reason


def test_from_just_outside_a_limit_the_arm_may_move_back_but_not_further_out() -> None:
    start = np.array([0.0, 0.5, MODEL.upper[2] + 1e-4, 0.0])
    for mode in ("simultaneous", "sequential"):
        plan = plan_move(LIMITS, JointSample.at_rest(start), [1.0, 0.5, 0.1, 0.0], mode).plan
        d3 = plan.sample_many(np.linspace(0.0, plan.duration, DENSE)).position[:, 2]
        assert d3.max() <= start[2] and plan.final[2] == 0.1
    outwards = JointSample(start, np.array([0.0, 0.0, 0.01, 0.0]), np.zeros(4))
    result = plan_move(LIMITS, outwards, [1.0, 0.5, 0.1, 0.0])
    assert not result.success
    assert "stop within its limits: joint3" in result.reason
    assert "above its upper limit 0.305 m" in result.reason


@given(current=moving_states(rest=False), target=positions())
@settings(max_examples=40, deadline=None)
def test_sequential_from_a_moving_state_brakes_everything_first(
    current: JointSample, target: np.ndarray
) -> None:
    assume(moving(current).any())
    result = plan_move(LIMITS, current, target, "sequential")
    assume(result.success)
    first, *rest = result.plan.segments
    assert first.active_joint == -1 and first.start_time == 0.0
    after_brake = result.plan.sample(first.end_time)
    assert not moving(after_brake).any()
    assert [s.active_joint for s in rest] == sorted({s.active_joint for s in rest})


@given(start=positions(), target=positions(), scalings=st.lists(scalings, min_size=2, max_size=2))
@settings(max_examples=60, deadline=None)
def test_velocity_scaling_slows_the_plan_and_its_speeds(
    start: np.ndarray, target: np.ndarray, scalings: list[float]
) -> None:
    slow, fast = sorted(scalings)
    for mode in ("simultaneous", "sequential"):
        plans = [
            plan_move(LIMITS, JointSample.at_rest(start), target, mode, s).plan
            for s in (slow, fast)
        ]
        assert plans[0].duration >= plans[1].duration * (1 - SLACK)
        _, samples = dense(plans[0])
        assert (np.abs(samples.velocity) <= slow * MODEL.max_velocity * (1 + SLACK)).all()


def test_halving_the_scaling_lengthens_a_long_move() -> None:
    start, target = JointSample.at_rest([-2.0, -2.0, 0.0, -4.0]), [2.0, 2.0, 0.3, 4.0]
    full, half = (plan_move(LIMITS, start, target, velocity_scaling=s).plan for s in (1, 0.5))
    assert half.duration > 1.5 * full.duration


@given(
    current=moving_states(),
    target=positions(),
    mode=modes,
    scaling=scalings,
    times=st.lists(fractions),
)
@settings(max_examples=60, deadline=None)
def test_vectorised_sampling_matches_ruckig_and_clamps(
    current: JointSample, target: np.ndarray, mode: str, scaling: float, times: list[float]
) -> None:
    result = plan_move(LIMITS, current, target, mode, scaling)
    assume(result.success)
    plan = result.plan
    times = np.array([-1.0, *(np.array(times) * plan.duration), plan.duration + 1.0])
    batch = plan.sample_many(times)
    for t, position, velocity, acceleration in zip(
        times, batch.position, batch.velocity, batch.acceleration, strict=True
    ):
        assert_state(JointSample(position, velocity, acceleration), plan.sample(t), 1e-9)
    assert plan.sample_many(np.zeros((2, 3))).position.shape == (2, 3, 4)


def test_a_move_on_a_ruckig_profile_boundary_is_still_planned() -> None:
    """0.2 rad = 2 a^3 / j^2 at a = 10, j = 100: bare ruckig 0.19 raises on this move."""
    limits = dataclasses.replace(
        LIMITS, max_acceleration=[10.0, 15.0, 5.0, 30.0], max_jerk=[100.0, 150.0, 50.0, 300.0]
    )
    start, target = [-2.1, 0.5, 0.1, 0.0], [-1.9, 0.5, 0.1, 0.0]
    for mode in ("simultaneous", "sequential"):
        result = plan_move(limits, JointSample.at_rest(start), target, mode)
        assert result.success, result.reason
        assert result.plan.duration == pytest.approx(0.4)
        np.testing.assert_array_equal(result.plan.final, target)


def test_a_plan_is_not_changed_by_later_plans() -> None:
    start = JointSample.at_rest([0.0, 0.5, 0.0, 0.0])
    plan = plan_move(LIMITS, start, [1.0, -1.0, 0.2, 2.0], "sequential").plan
    times = np.linspace(0.0, plan.duration, 50)
    before = plan.sample_many(times).position.copy()
    single = [plan.sample(t).position for t in times]
    for mode in ("simultaneous", "sequential"):
        plan_move(LIMITS, start, [-1.0, 1.0, 0.1, -2.0], mode)
    np.testing.assert_array_equal(plan.sample_many(times).position, before)
    np.testing.assert_array_equal([plan.sample(t).position for t in times], single)


def test_already_at_the_target_gives_a_zero_length_plan_at_rest() -> None:
    start = JointSample.at_rest([0.1, 0.2, 0.1, 0.3])
    for mode in ("simultaneous", "sequential"):
        plan = plan_move(LIMITS, start, start.position, mode).plan
        assert plan.duration == 0.0
        assert_state(plan.sample(1.0), start)
        assert plan.active_joint(0.0) == -1


def test_each_thread_plans_with_its_own_ruckig_objects() -> None:
    planners: list[Planner] = []
    thread = threading.Thread(target=lambda: planners.append(planner_for(LIMITS)))
    thread.start()
    thread.join()
    assert planner_for(LIMITS) is planner_for(LIMITS)
    assert planners[0] is not planner_for(LIMITS) and planners[0].limits is LIMITS


# --- bad inputs -------------------------------------------------------------------------------


REST = JointSample.at_rest([0.0, 0.5, 0.1, 0.0])


@pytest.mark.parametrize(
    ("current", "target", "mode", "scaling", "reason"),
    [
        (
            REST,
            [math.nan, 0, 0, 0],
            "simultaneous",
            1.0,
            "target [nan, 0.0, 0.0, 0.0] is not finite",
        ),
        (REST, [0, 0, 0], "simultaneous", 1.0, "target has shape (3,), expected (4,)"),
        (REST, "abc", "simultaneous", 1.0, "target 'abc' is not numeric"),
        (REST, [0, 3.0, 0, 0], "simultaneous", 1.0, "target outside the joint limits: joint2 = 3"),
        (REST, [0, 0, -0.01, 0], "sequential", 1.0, "joint3 = -0.01 m is below its lower limit 0"),
        (REST, [0, 0, 0, 0], "sideways", 1.0, "unknown mode 'sideways', expected one of"),
        (REST, [0, 0, 0, 0], "simultaneous", 0.0, "velocity_scaling = 0.0 must be in (0, 1]"),
        (REST, [0, 0, 0, 0], "sequential", 1.5, "velocity_scaling = 1.5 must be in (0, 1]"),
        (REST, [0, 0, 0, 0], "simultaneous", math.nan, "velocity_scaling = nan"),
        (
            dataclasses.replace(REST, velocity=np.array([0, math.inf, 0, 0])),
            [0, 0, 0, 0],
            "simultaneous",
            1.0,
            "current velocity [0.0, inf, 0.0, 0.0] is not finite",
        ),
    ],
)
def test_bad_requests_fail_with_a_reason_naming_the_problem(
    current: JointSample, target: object, mode: str, scaling: float, reason: str
) -> None:
    result = plan_move(LIMITS, current, target, mode, scaling)
    assert not result.success and result.plan is None
    assert reason in result.reason


# --- waypoints --------------------------------------------------------------------------------

AT_ZERO = JointSample.at_rest([0.0] * 4)
# joint2 reached waypoint 1 at its 3.5 rad/s limit still speeding up: over it by 0.053 rad/s
FULL_SPEED_WAYPOINTS = [[0.0, -2.0, 0.0, 0.0], [0.0, -1.0, 0.0, 0.0], [0.0] * 4, [0, 1.0, 0, 0]]
FULL_SPEED_FACTORS = [1.0, 0.5, 0.375, 1.0]


@given(
    current=moving_states(),
    waypoints=st.lists(positions(), min_size=1, max_size=4),
    factors=st.lists(st.floats(0.3, 2.0), min_size=4, max_size=4),
)
@example(
    current=AT_ZERO,
    waypoints=[np.array(w) for w in FULL_SPEED_WAYPOINTS],
    factors=FULL_SPEED_FACTORS,
)
@settings(max_examples=50, deadline=None)
def test_waypoints_are_passed_with_their_velocities_on_time_or_reported_late(
    current: JointSample, waypoints: list[np.ndarray], factors: list[float]
) -> None:
    untimed = plan_waypoints(LIMITS, current, waypoints)
    assume(untimed.success)
    needed = [s.duration for s in untimed.plan.segments]
    requested = np.cumsum(
        [f * d + 0.01 for f, d in zip(factors[: len(needed)], needed, strict=True)]
    )
    result = plan_waypoints(LIMITS, current, waypoints, requested)
    assert result.success, result.reason
    plan = result.plan
    assert_within_limits(plan)
    assert_passable(plan)
    assert_state(plan.sample(0.0), current)
    velocities, accelerations = waypoint_states(
        waypoints, requested, LIMITS.max_velocity, LIMITS.max_acceleration, LIMITS.max_jerk
    )
    late = []
    for index, segment in enumerate(plan.segments):
        _, velocity, acceleration = segment.final_state
        estimated = (tuple(velocities[index]), tuple(accelerations[index]))
        # exact: the planner's own waypoint_states call on the same values; IEEE arithmetic only
        assert (velocity, acceleration) in (estimated, ((0.0,) * 4, (0.0,) * 4))
        passed = JointSample(waypoints[index], np.array(velocity), np.array(acceleration))
        assert_state(plan.sample(segment.end_time), passed, RUCKIG_PRECISION)
        assert segment.end_time >= requested[index] - 1e-9
        if segment.end_time > requested[index] + 1e-9:
            late.append(index)
    assert plan.segments[-1].final_velocity == (0.0,) * 4  # at rest at the last
    assert [w.index for w in result.late] == late
    for entry in result.late:
        assert entry.requested_time == requested[entry.index]
        assert entry.delay == pytest.approx(
            plan.segments[entry.index].end_time - entry.requested_time
        )
        assert entry.delay > 0


@given(current=moving_states(), waypoints=st.lists(positions(), min_size=1, max_size=4))
@settings(max_examples=30, deadline=None)
def test_untimed_waypoints_are_passed_at_rest(
    current: JointSample, waypoints: list[np.ndarray]
) -> None:
    result = plan_waypoints(LIMITS, current, waypoints)
    assume(result.success)
    for segment, waypoint in zip(result.plan.segments, waypoints, strict=True):
        at_rest = JointSample.at_rest(waypoint)
        assert_state(result.plan.sample(segment.end_time), at_rest, RUCKIG_PRECISION)


def test_waypoint_states_follow_the_path_and_stop_where_a_joint_turns() -> None:
    waypoints = [[0.0, 0.0, 0.0, 0.0], [0.1, 0.1, 0.1, 0.0], [0.3, 0.0, 0.11, 0.0]]
    waypoints.append([0.6, 0.4, 0.4, 0.4])
    times = [0.0, 1.0, 2.0, 3.0]
    velocities, accelerations = waypoint_states(
        waypoints, times, [0.15, 1, 1, 1], [9, 9, 9, 0.01], [100.0] * 4
    )
    assert not velocities[[0, -1]].any() and not accelerations[[0, -1]].any()
    np.testing.assert_allclose(velocities[1], [0.1333333333, 0.0, 2 * 0.1 * 0.01 / 0.11, 0])
    np.testing.assert_allclose(velocities[2], [0.15, 0.0, 2 * 0.01 * 0.29 / 0.3, 0.0])  # 0.24
    np.testing.assert_allclose(accelerations[1], (velocities[2] - velocities[0]) / 2.0)
    np.testing.assert_allclose(accelerations[2, 1:3], (velocities[3] - velocities[1])[1:3] / 2.0)
    assert accelerations[2, 0] == 0.0  # at its speed limit: any would take it beyond
    assert accelerations[2, 3] == 0.0


def test_waypoint_accelerations_let_a_joint_pass_within_its_speed_limit() -> None:
    waypoints = np.zeros((4, 4))
    waypoints[:, 0] = [0.0, 0.9, 1.9, 2.0]  # slopes 0.9, 1 and 0.1 rad/s
    velocities, accelerations = waypoint_states(
        waypoints, [0, 1, 2, 3], [1] * 4, [1] * 4, [0.01] * 4
    )
    speed, jerk = velocities[1, 0], 0.01
    assert speed == pytest.approx(2 * 0.9 / 1.9) and 0.0 < speed < 1.0
    # the central difference, 0.091 rad/s^2, would ramp to 0 only at 1.36 rad/s
    assert accelerations[1, 0] == pytest.approx(math.sqrt(2 * jerk * (1 - speed)), rel=1e-8)
    assert speed + accelerations[1, 0] ** 2 / (2 * jerk) <= 1.0


def test_a_waypoint_at_full_speed_is_passed_within_the_limits() -> None:
    """Found by Hypothesis: joint2 reached waypoint 1 at its 3.5 rad/s limit with 4 rad/s^2
    still speeding it up, a state from which ruckig's next segment braked at 3.553 rad/s."""
    untimed = plan_waypoints(LIMITS, AT_ZERO, FULL_SPEED_WAYPOINTS)
    needed = [s.duration for s in untimed.plan.segments]
    scaled = [f * d + 0.01 for f, d in zip(FULL_SPEED_FACTORS, needed, strict=True)]
    result = plan_waypoints(LIMITS, AT_ZERO, FULL_SPEED_WAYPOINTS, np.cumsum(scaled))
    assert result.success, result.reason
    assert_within_limits(result.plan)
    assert_passable(result.plan)
    full_speed = result.plan.segments[1]
    assert full_speed.final_velocity[1] == LIMITS.max_velocity[1]
    assert full_speed.final_acceleration[1] == 0.0


def test_a_dense_timed_path_is_followed_without_stopping_on_time() -> None:
    times = 0.02 * np.arange(1, 101)
    tau = times / times[-1]
    waypoints = np.zeros((100, 4)) + REST.position
    waypoints[:, 0] = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)  # 0 to 1 rad in 2 s, smooth
    result = plan_waypoints(LIMITS, REST, waypoints, times)
    assert result.success
    assert all(w.delay < 0.005 for w in result.late)  # ruckig's jerk limit at the start
    plan = result.plan
    assert plan.duration == pytest.approx(times[-1], abs=1e-9)
    assert_within_limits(plan)
    inner = np.linspace(0.1, times[-1] - 0.1, 500)
    speed = plan.sample_many(inner).velocity[:, 0]
    tau = inner / times[-1]
    path_speed = 30.0 * tau**2 * (1.0 - tau) ** 2 / times[-1]  # peak 0.94 rad/s
    assert speed.min() > 0.0  # never at rest between points
    np.testing.assert_allclose(speed, path_speed, atol=0.01)
    np.testing.assert_allclose(plan.sample_many(times[5:]).position, waypoints[5:], atol=1e-8)


def test_given_waypoint_velocities_are_used_and_checked() -> None:
    waypoints = [[0.2, 0.5, 0.1, 0.0], [0.4, 0.5, 0.1, 0.0], [0.6, 0.5, 0.1, 0.0]]
    velocities = [[0.0] * 4, [0.3, 0.0, 0.0, 0.0], [0.0] * 4]
    result = plan_waypoints(LIMITS, REST, waypoints, [1.0, 2.0, 3.0], velocities=velocities)
    assert result.success
    assert result.plan.sample(2.0).velocity[0] == pytest.approx(0.3, abs=1e-8)
    too_fast = [[0.0] * 4, [9.0, 0.0, 0.0, 0.0], [0.0] * 4]
    refused = plan_waypoints(LIMITS, REST, waypoints, [1.0, 2.0, 3.0], velocities=too_fast)
    assert "waypoint 1: joint1 velocity 9 per s is beyond its limit of 2.6" in refused.reason
    moving_at_the_end = [[0.0] * 4, [0.0] * 4, [0.1, 0.0, 0.0, 0.0]]
    refused = plan_waypoints(LIMITS, REST, waypoints, None, velocities=moving_at_the_end)
    assert "waypoint 2: the last velocities must be 0" in refused.reason


def test_a_waypoint_velocity_that_would_leave_the_limits_is_dropped_there() -> None:
    upper = LIMITS.upper[2]  # the quill's
    waypoints = [[0.0, 0.5, upper - 0.02, 0.0], [0.0, 0.5, upper - 1e-4, 0.0], [0.0] * 4]
    velocities = [[0.0] * 4, [0.0, 0.0, 0.5, 0.0], [0.0] * 4]  # full speed just short of it
    result = plan_waypoints(LIMITS, REST, waypoints, [1.0, 2.0, 4.0], velocities=velocities)
    assert result.success, result.reason
    assert result.plan.segments[1].final_velocity == (0.0,) * 4
    assert_within_limits(result.plan)


def test_feasible_times_are_kept_exactly() -> None:
    waypoints = [[0.5, 0.5, 0.1, 0.0], [0.5, -0.5, 0.2, 1.0], [-1.0, -0.5, 0.0, 1.0]]
    result = plan_waypoints(LIMITS, REST, waypoints, [2.0, 4.0, 7.5])
    assert result.success and result.late == ()
    assert [s.end_time for s in result.plan.segments] == pytest.approx([2.0, 4.0, 7.5], abs=1e-12)


def test_too_early_times_make_late_waypoints_with_their_delay() -> None:
    waypoints = [
        [2.0, 0.5, 0.1, 0.0],
        [2.0, 0.5, 0.1, 0.0],
        [-2.0, 0.5, 0.1, 0.0],
        [-2.0, 0, 0, 0],
    ]
    result = plan_waypoints(LIMITS, REST, waypoints, [0.1, 5.0, 5.5, 100.0])
    assert result.success
    assert [w.index for w in result.late] == [0, 2]
    assert all(w.delay > 0.5 for w in result.late)
    assert result.plan.segments[1].end_time == pytest.approx(5.0)
    assert result.plan.segments[3].end_time == pytest.approx(100.0)


@pytest.mark.parametrize(
    ("waypoints", "times", "reason"),
    [
        (
            [[0, 0, 0, 0], [1, 0, 0, 0]],
            [1.0, 1.0],
            "must increase: [1] = 1.0 s is not after [0] = 1.0 s",
        ),
        ([[0, 0, 0, 0], [1, 0, 0, 0]], [2.0, 1.0], "must increase: [1] = 1.0 s is not after"),
        ([[0, 0, 0, 0]], [-1.0], "times_from_start [-1.0] s must be finite and >= 0"),
        ([[0, 0, 0, 0]], [math.nan], "must be finite and >= 0"),
        ([[0, 0, 0, 0]], [1.0, 2.0], "times_from_start has shape (2,), expected (1,)"),
        ([], None, "waypoints have shape (0,), expected (M, 4) with M >= 1"),
        ([[0, 0, 0]], None, "waypoints have shape (1, 3)"),
        ([[0, 0, 0, 0], [0, 0, 9.0, 0]], None, "waypoint 1: joint3 = 9 m is above its upper"),
        ([[0, math.nan, 0, 0]], None, "waypoint 0: joint2 = nan rad is not finite"),
    ],
)
def test_bad_waypoint_requests_are_refused_with_a_reason(
    waypoints: list, times: list | None, reason: str
) -> None:
    result = plan_waypoints(LIMITS, REST, waypoints, times)
    assert not result.success and result.plan is None
    assert reason in result.reason


def test_far_off_times_are_refused_beyond_the_duration_bound() -> None:
    far = LIMITS.max_duration + 1.0
    result = plan_waypoints(LIMITS, REST, [[0.2, 0.7, 0.1, 0.1]], [far])
    assert not result.success
    assert f"[0] = {far:g} s is beyond motion.max_duration" in result.reason
    assert plan_waypoints(LIMITS, REST, [[0.2, 0.7, 0.1, 0.1]], [LIMITS.max_duration]).success


@pytest.mark.parametrize(
    ("scaling", "reason"),
    [
        (1e-4, "longer than motion.max_duration = 1000 s"),  # plans; too long for this bound
        (1e-5, "ruckig failed with result -101: the trajectory would last longer than"),
        (1e-300, "ruckig "),
    ],
)
def test_too_slow_moves_are_refused_with_the_reason(scaling: float, reason: str) -> None:
    limits = dataclasses.replace(LIMITS, max_duration=1000.0)
    result = Planner(limits).move(REST, [0.3, 0.8, 0.1, 0.2], velocity_scaling=scaling)
    assert not result.success and reason in result.reason


def test_a_sequential_move_is_refused_when_its_joints_together_outlast_the_bound() -> None:
    limits = dataclasses.replace(LIMITS, max_duration=1000.0)
    target = [2.4, -0.5, 0.3, -3.5]  # each joint alone within 1000 s at this scaling
    result = Planner(limits).move(REST, target, "sequential", velocity_scaling=1e-3)
    assert not result.success and "longer than motion.max_duration = 1000 s" in result.reason
    assert Planner(limits).move(REST, target, "simultaneous", velocity_scaling=1e-3).success


@settings(max_examples=60, deadline=None)
@given(
    current=moving_states(rest=False),
    waypoints=st.lists(positions(), min_size=1, max_size=4),
    factors=st.lists(st.floats(0.0, 3.0), min_size=4, max_size=4),
)
def test_a_restarted_waypoint_plan_equals_one_planned_from_there(
    current: JointSample, waypoints: list[np.ndarray], factors: list[float]
) -> None:
    times = np.cumsum(factors[: len(waypoints)]).tolist()
    stale = plan_waypoints(LIMITS, REST, waypoints, times)
    fresh = plan_waypoints(LIMITS, current, waypoints, times)
    assume(stale.success and fresh.success)
    restarted = Planner(LIMITS).restart(stale, current, times)
    assert restarted.success
    samples = np.linspace(0.0, fresh.plan.duration, 400)
    np.testing.assert_allclose(
        restarted.plan.sample_many(samples).position,
        fresh.plan.sample_many(samples).position,
        atol=1e-9,
    )
    assert [w.index for w in restarted.late] == [w.index for w in fresh.late]
