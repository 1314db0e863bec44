"""Straight-line moves in the core: the path, its check before acceptance, its timing, braking
along it, and the controller running it as a goal (no DDS)."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from motion_cases import LIMITS, MODEL
from test_controller import assert_within_limits, controller, goal, references, run, ticks

from scara_ros.core.arm.kinematics import forward, task_acceleration_bias, task_jacobian
from scara_ros.core.motion.limits import MotionLimits
from scara_ros.core.motion.linear_move import LinearGoal, linear_goal, plan_linear
from scara_ros.core.motion.linear_path import LinearPath
from scara_ros.core.outcome import ErrorCode
from scara_ros.core.params import ConfigError, config_path, load_params_file
from scara_ros.core.sample import JointSample

pytestmark = pytest.mark.core

HOME = np.array([0.0, 0.5, 0.0, 0.0])
HOME_POINT, HOME_YAW = forward(MODEL, HOME)
ON_LINE = 1e-9  # m: the reference's tool point from the line
SLACK = 1e-6  # relative slack of the sampled limit checks (sampling between the check's)
LINEAR = LIMITS.linear


def offset(dx: float, dy: float, dz: float) -> np.ndarray:
    """The tool point displaced from where the arm starts (m)."""
    return HOME_POINT + np.array([dx, dy, dz])


def planned(target, yaw: float, start=HOME, scaling: float = 1.0) -> LinearPath:
    result = plan_linear(LIMITS, JointSample.at_rest(start), linear_goal(target, yaw, scaling))
    assert result.success, result.reason
    return result.plan


def refusal(target, yaw: float = 0.0, start=HOME) -> str:
    result = plan_linear(LIMITS, JointSample.at_rest(start), linear_goal(target, yaw, 1.0))
    assert not result.success and result.code == ErrorCode.INVALID_GOAL
    return result.reason


def dense(path: LinearPath, step: float = 1e-3) -> tuple[np.ndarray, JointSample]:
    times = np.arange(0.0, path.duration + step, step)
    return times, path.sample_many(times)


def distance_from_segment(start, end, points) -> np.ndarray:
    start, end = np.asarray(start), np.asarray(end)
    length = np.linalg.norm(end - start)
    axis = (end - start) / length
    along = np.clip((points - start) @ axis, 0.0, length)
    return np.linalg.norm(points - start - along[..., None] * axis, axis=-1)


@st.composite
def starts(draw: st.DrawFn) -> np.ndarray:
    """Joint positions well inside the limits and away from the elbow singularity."""
    q2 = draw(st.floats(0.4, 2.3)) * draw(st.sampled_from([1.0, -1.0]))
    return np.array(
        [draw(st.floats(-2.3, 2.3)), q2, draw(st.floats(0.02, 0.28)), draw(st.floats(-4.0, 4.0))]
    )


displacements = st.tuples(*(st.floats(-0.4, 0.4),) * 2, st.floats(-0.1, 0.1))


# --- the path -------------------------------------------------------------------------------


@given(starts(), displacements, st.floats(-math.pi, math.pi), st.floats(0.2, 1.0))
@settings(max_examples=40, deadline=None)
def test_the_reference_is_the_exact_ik_of_a_path_on_the_line(start, move, yaw, scaling):
    """FK of the sampled joints lies on the line to 1e-9 m and is the path's point; the
    rates are J^-1 xdot and J^-1 (xddot - Jdot qdot) of the path."""
    point, start_yaw = forward(MODEL, start)
    target = point + np.array(move)
    result = plan_linear(LIMITS, JointSample.at_rest(start), linear_goal(target, yaw, scaling))
    if not result.success:
        pattern = r"the (line passes \(.+\) m, where|line takes|target \(.+\) m: )"
        assert re.match(pattern, result.reason), result.reason
        return
    path = result.plan
    _, sample = dense(path, 2e-3)
    points, yaws = forward(MODEL, sample.position)
    if np.linalg.norm(target - point) > 1e-6:
        assert distance_from_segment(point, target, points).max() < ON_LINE
    share = np.linalg.norm(points - point, axis=-1) / max(np.linalg.norm(target - point), 1e-300)
    if np.linalg.norm(target - point) > 1e-3:  # yaw goes with the point's share of the way
        turn = math.remainder(yaw - float(start_yaw), 2 * math.pi)
        expected = float(start_yaw) + share * turn
        assert np.abs(np.remainder(yaws - expected + math.pi, 2 * math.pi) - math.pi).max() < 1e-8
    jacobian = task_jacobian(MODEL, sample.position)
    twist = np.einsum("...ij,...j->...i", jacobian, sample.velocity)
    direction = np.append(target - point, math.remainder(yaw - float(start_yaw), 2 * math.pi))
    cross = np.cross(twist[:, :3], direction[:3])
    assert np.abs(cross).max() < 1e-9  # the tool moves along the line, nowhere else
    acceleration = np.einsum("...ij,...j->...i", jacobian, sample.acceleration)
    acceleration += np.stack(
        task_acceleration_bias(MODEL, sample.position.T, sample.velocity.T), -1
    )
    assert np.abs(np.cross(acceleration[:, :3], direction[:3])).max() < 1e-8
    final_point, final_yaw = forward(MODEL, path.final)
    np.testing.assert_allclose(final_point, target, atol=1e-8)
    assert abs(math.remainder(float(final_yaw) - yaw, 2 * math.pi)) < 1e-8


@given(starts(), displacements, st.floats(-math.pi, math.pi))
@settings(max_examples=30, deadline=None)
def test_the_joints_stay_within_their_speed_and_acceleration_limits_and_have_no_steps(
    start, move, yaw
):
    point, _ = forward(MODEL, start)
    result = plan_linear(LIMITS, JointSample.at_rest(start), linear_goal(point + move, yaw, 1.0))
    assume(result.success)
    path = result.plan
    _, sample = dense(path, 1e-3)
    assert np.all(np.abs(sample.velocity) <= LIMITS.max_velocity * (1 + SLACK) + 1e-9)
    assert np.all(np.abs(sample.acceleration) <= LIMITS.max_acceleration * (1 + SLACK) + 1e-9)
    steps = np.abs(np.diff(sample.velocity, axis=0))  # continuous: no step beyond a * dt
    assert np.all(steps <= LIMITS.max_acceleration * 1e-3 * (1 + 1e-3) + 1e-9)
    np.testing.assert_allclose(sample.velocity[[0, -1]], 0.0, atol=1e-7)  # rest to rest


def test_the_tool_speed_and_acceleration_along_the_line_keep_their_limits():
    path = planned(offset(-0.3, 0.4, 0.0), 0.5)
    times = np.arange(0.0, path.duration, 1e-3)
    state = path.path_states(times)
    speed = state.velocity * path.line.distance / path.line.length
    assert speed.max() <= LINEAR.max_speed * (1 + 1e-9)
    assert np.abs(np.diff(speed)).max() <= LINEAR.max_acceleration * 1e-3 * (1 + 1e-6)
    assert np.abs(state.acceleration).max() <= LINEAR.max_acceleration * (1 + 1e-9)
    assert speed.max() > 0.9 * LINEAR.max_speed  # 0.5 m is long enough to reach it


def test_one_sample_is_the_batch_of_one():
    path = planned(offset(-0.3, 0.4, -0.1), 0.5)
    for t in (0.0, 0.1234, path.duration / 2, path.duration, path.duration + 1.0):
        one, many = path.sample(t), path.sample_many(np.array([t]))
        for field in ("position", "velocity", "acceleration"):
            np.testing.assert_allclose(getattr(one, field), getattr(many, field)[0], atol=1e-12)


def test_a_turn_in_place_keeps_the_point_and_the_yaw_rate_limit():
    path = planned(HOME_POINT, HOME_YAW + 1.5)
    _, sample = dense(path)
    points, yaws = forward(MODEL, sample.position)
    assert np.abs(points - HOME_POINT).max() < ON_LINE
    rate = np.abs(np.diff(np.unwrap(yaws))) / 1e-3
    assert rate.max() <= LINEAR.max_yaw_rate * (1 + 1e-3)
    assert path.duration > 1.5 / LINEAR.max_yaw_rate


def test_a_line_to_where_the_tool_is_takes_no_time():
    path = planned(HOME_POINT, float(HOME_YAW))
    assert path.duration == 0.0
    np.testing.assert_allclose(path.final, HOME, atol=1e-12)


# --- slowed, not refused --------------------------------------------------------------------


def test_a_vertical_line_is_slowed_to_joint3s_speed_limit_not_refused():
    path = planned(offset(0.0, 0.0, -0.3), float(HOME_YAW))
    assert path.limits.speed < LINEAR.max_speed
    _, sample = dense(path, 5e-4)
    quill = np.abs(sample.velocity[:, 2]).max()
    assert MODEL.max_velocity[2] * 0.99 < quill <= MODEL.max_velocity[2] * (1 + SLACK)


def test_a_line_near_the_outer_reach_is_slowed_where_the_elbow_straightens():
    """From the elbow bent to 0.2 rad inward along the radius: joint 2 must turn fast."""
    start = np.array([0.0, 0.2, 0.1, 0.0])
    point, yaw = forward(MODEL, start)
    inward = point * np.array([1.0, 1.0, 0.0]) / np.hypot(*point[:2])
    path = planned(point - 0.4 * inward, float(yaw), start=start)
    _, sample = dense(path, 5e-4)
    ratio = np.max(np.abs(sample.velocity) / LIMITS.max_velocity)
    accel = np.max(np.abs(sample.acceleration) / LIMITS.max_acceleration)
    assert (
        path.limits.speed < LINEAR.max_speed or path.limits.acceleration < LINEAR.max_acceleration
    )
    assert max(ratio, accel) > 0.98  # slowed just to a joint's limit
    assert ratio <= 1 + SLACK and accel <= 1 + SLACK


# --- refused on arrival, naming the point and the limit -------------------------------------


def named_point(reason: str) -> np.ndarray:
    match = re.match(r"the line passes \((\S+), (\S+), (\S+)\) m, where ", reason)
    assert match, reason
    return np.array([float(v) for v in match.groups()])


def test_a_line_past_the_base_is_refused_where_joint2_reaches_its_limit():
    target = np.array([-0.7, -0.1, 0.7])
    reason = refusal(target)
    point = named_point(reason)
    assert "joint2" in reason and f"limit {MODEL.upper[1]:.4g} rad" in reason
    assert distance_from_segment(HOME_POINT, target, point[None])[0] < 1e-5
    inner = 2 * MODEL.l1 * math.cos(MODEL.upper[1] / 2)  # the radius joint 2's limit leaves
    assert np.hypot(*point[:2]) == pytest.approx(inner, abs=2e-3)


@pytest.mark.parametrize("target", [(1.3, 0.3, 0.7), (1e300, 0.0, 0.7), (-1e308, 1e308, 0.7)])
def test_a_target_out_of_reach_is_refused_before_the_path_is_sampled(target):
    """(A line between two points in reach stays in it: the reach's disc is convex.)"""
    reason = refusal(target, yaw=1e308)
    assert reason.startswith("the target (") and "beyond the reach l1 + l2 = " in reason


def test_a_target_below_the_stroke_is_refused_naming_it():
    reason = refusal(offset(0.0, 0.0, -0.4))  # z is linear along a line: only a target leaves
    assert reason.startswith("the target (") and "outside the stroke" in reason
    assert "joint3" in reason and f"{MODEL.z_min:.6g}" in reason


def test_a_line_through_the_elbow_singularity_margin_is_refused():
    reason = refusal([1.0667, 0.0, 0.7])  # in reach, but the elbow nearly straight
    assert "singularity" in reason and "velocity.manipulability_threshold = 0.014" in reason


def test_a_line_that_turns_joint4_past_its_limit_is_refused():
    start = np.array([0.0, 0.5, 0.0, 4.6])  # joint 4 near its upper limit 4.712 rad
    point, yaw = forward(MODEL, start)
    reason = refusal(point, float(yaw) - 0.5, start=start)  # q4 = q1 + q2 - yaw grows
    assert "joint4" in reason and "upper limit" in reason


@pytest.mark.parametrize(
    ("point", "yaw", "scaling", "expected"),
    [
        ((math.nan, 0.0, 0.7), 0.0, 1.0, "is not finite"),
        ((0.7, 0.2, 0.7), math.inf, 1.0, "is not finite"),
        ((0.7, 0.2, 0.7), 0.0, 1.5, "velocity_scaling = 1.5 must be in (0, 1]"),
    ],
)
def test_bad_requests_are_refused_naming_the_field(point, yaw, scaling, expected):
    verdict = linear_goal(point, yaw, scaling)
    assert not isinstance(verdict, LinearGoal) and expected in verdict.reason


def test_linear_limits_come_from_motion_yaml_and_refuse_non_positive_values():
    values = load_params_file(config_path("motion.yaml"))
    assert LINEAR.max_speed == values["linear.max_speed"]
    assert LINEAR.max_yaw_rate == values["linear.max_yaw_rate"]
    with pytest.raises(ConfigError, match=r"linear.max_jerk = 0.0 must be finite and > 0"):
        MotionLimits.from_params({**values, "linear.max_jerk": 0.0}, MODEL)


# --- braking along the line -----------------------------------------------------------------


@pytest.mark.parametrize("at", [0.05, 0.3, 0.45])
def test_a_braked_line_stops_on_the_line_smoothly(at):
    target = offset(-0.3, 0.4, 0.0)
    path = planned(target, 0.5)
    braked = path.braked(at)
    assert braked.duration <= path.duration
    _, sample = dense(braked, 1e-3)
    points = forward(MODEL, sample.position)[0]
    assert distance_from_segment(HOME_POINT, target, points).max() < ON_LINE
    before, after = path.sample(at - 1e-9), braked.sample(at + 1e-9)
    np.testing.assert_allclose(after.velocity, before.velocity, atol=1e-6)
    steps = np.abs(np.diff(sample.velocity, axis=0))
    assert np.all(steps <= LIMITS.max_acceleration * 1e-3 * 1.01 + 1e-9)
    np.testing.assert_allclose(braked.sample(braked.duration).velocity, 0.0, atol=1e-7)
    assert np.linalg.norm(forward(MODEL, braked.final)[0] - target) > 1e-3


# --- the controller runs it as a goal -------------------------------------------------------


def test_the_simulated_arm_tracks_the_line_and_arrives_within_the_tolerances():
    arm = controller()
    target, yaw = HOME_POINT + 0.5 * np.array([-0.6, 0.8, 0.0]), 0.8
    outcome, snapshots = run(arm, arm.start_goal(linear_goal(target, yaw, 1.0)), steps=1)
    assert outcome.success, outcome.reason
    points = forward(MODEL, np.array([s.position for s in snapshots]))[0]
    deviation = distance_from_segment(HOME_POINT, target, points).max()
    assert deviation < 2e-4 and outcome.max_path_deviation == pytest.approx(deviation, rel=1e-6)
    point, final_yaw = forward(MODEL, outcome.position)
    assert np.linalg.norm(point - target) < LINEAR.position_tolerance
    assert abs(math.remainder(float(final_yaw) - yaw, 2 * math.pi)) < LINEAR.yaw_tolerance
    assert_within_limits(snapshots)


def test_a_line_preempting_a_joint_move_brakes_first_and_the_reference_has_no_step():
    arm = controller()
    first = arm.start_goal(goal())
    before = ticks(arm, 300)
    assert np.max(np.abs(before[-1].reference.velocity)) > 0.1
    second = arm.start_goal(linear_goal([0.6, 0.5, 0.65], 0.0, 1.0))
    outcome, after = run(arm, second)
    assert first.wait(0.0).code == ErrorCode.PREEMPTED
    assert outcome.success, outcome.reason
    assert_within_limits([*before, *after])


def test_a_line_preempting_a_line_has_no_step():
    arm = controller()
    first = arm.start_goal(linear_goal(offset(-0.3, 0.4, 0.0), 0.5, 1.0))
    before = ticks(arm, 300)
    second = arm.start_goal(linear_goal([0.6, -0.3, 0.7], 0.0, 1.0))
    outcome, after = run(arm, second)
    assert first.wait(0.0).code == ErrorCode.PREEMPTED and outcome.success, outcome.reason
    assert_within_limits([*before, *after])


def test_a_cancel_brakes_along_the_line_then_the_goal_is_canceled_at_rest():
    arm = controller()
    target = offset(-0.3, 0.4, 0.0)
    ticket = arm.start_goal(linear_goal(target, 0.5, 1.0))
    before = ticks(arm, 300)
    arm.cancel(ticket)
    outcome, after = run(arm, ticket)
    assert outcome.code == ErrorCode.CANCELED, outcome.reason
    positions = references([*before, *after])[0]
    assert distance_from_segment(HOME_POINT, target, forward(MODEL, positions)[0]).max() < ON_LINE
    assert_within_limits([*before, *after])
    np.testing.assert_allclose(after[-1].reference.velocity, 0.0, atol=1e-6)


def test_a_line_that_cannot_start_from_the_reference_ends_refused():
    arm = controller()
    ticket = arm.start_goal(linear_goal([-0.7, -0.1, 0.7], 0.0, 1.0))
    outcome = ticket.wait(0.0) or run(arm, ticket)[0]
    assert outcome.code == ErrorCode.INVALID_GOAL and "joint2" in outcome.reason
