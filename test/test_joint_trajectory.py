"""JTC's splines and tolerances in the core: knots met exactly, kinds by what points fill."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from scara_ros.core.arm.model import load_model
from scara_ros.core.motion.joint_trajectory import (
    SplineTrajectory,
    Tolerances,
    TrajectoryPoints,
    check_points,
)
from scara_ros.core.outcome import ErrorCode
from scara_ros.core.sample import JointSample

pytestmark = pytest.mark.core

MODEL = load_model()
START = JointSample(np.array([0.1, 0.6, 0.05, 0.0]), np.array([0.2, -0.1, 0.0, 0.3]), np.zeros(4))
TIMES = np.array([0.5, 1.0, 1.6])
POSITIONS = np.array([[0.3, 0.7, 0.1, 0.2], [0.5, 0.9, 0.12, 0.1], [0.6, 1.0, 0.1, -0.2]])
VELOCITIES = np.array([[0.4, 0.3, 0.05, -0.1], [0.2, 0.1, 0.0, -0.4], [0.0, 0.0, 0.0, 0.0]])
ACCELERATIONS = np.array([[0.1, 0.0, -0.2, 0.3], [-0.5, 0.2, 0.0, 0.1], [0.0] * 4])


def spline(velocities=None, accelerations=None, times=TIMES) -> SplineTrajectory:
    points = TrajectoryPoints(times, POSITIONS, velocities, accelerations)
    assert check_points(MODEL, points).success
    return SplineTrajectory.through(START, points)


@pytest.mark.parametrize(
    "velocities, accelerations", [(None, None), (VELOCITIES, None), (VELOCITIES, ACCELERATIONS)]
)
def test_every_kind_meets_each_knot_with_what_it_fills(velocities, accelerations):
    trajectory = spline(velocities, accelerations)
    for k, t in enumerate(TIMES):
        before, after = trajectory.sample(t - 1e-9), trajectory.sample(t + 1e-9)
        np.testing.assert_allclose(before.position, POSITIONS[k], atol=1e-7)
        np.testing.assert_allclose(after.position, POSITIONS[k], atol=1e-7)
        if velocities is not None and t < TIMES[-1]:
            np.testing.assert_allclose(before.velocity, velocities[k], atol=1e-6)
            np.testing.assert_allclose(after.velocity, velocities[k], atol=1e-6)
        if accelerations is not None and t < TIMES[-1]:
            np.testing.assert_allclose(after.acceleration, accelerations[k], atol=1e-5)
    np.testing.assert_array_equal(trajectory.sample(0.0).position, START.position)


def test_linear_segments_move_at_constant_velocity_and_the_first_starts_from_the_reference():
    trajectory = spline()
    for t in np.linspace(0.51, 0.99, 7):
        sample = trajectory.sample(t)
        np.testing.assert_allclose(sample.velocity, (POSITIONS[1] - POSITIONS[0]) / 0.5)
        np.testing.assert_array_equal(sample.acceleration, 0.0)
    np.testing.assert_allclose(
        trajectory.sample(0.25).position, (START.position + POSITIONS[0]) / 2
    )


def test_cubic_and_quintic_start_with_the_reference_velocity():
    for accelerations in (None, ACCELERATIONS):
        sample = spline(VELOCITIES, accelerations).sample(0.0)
        np.testing.assert_allclose(sample.velocity, START.velocity, atol=1e-12)


@settings(max_examples=50, deadline=None)
@given(st.floats(0.0, 1.6))
def test_velocity_and_acceleration_are_the_derivatives_of_position(t):
    trajectory, h = spline(VELOCITIES, ACCELERATIONS), 1e-6
    if any(abs(t - knot) < 2 * h for knot in (0.0, *TIMES)):
        return  # a knot: one-sided derivatives differ for the lower kinds
    forward, backward = trajectory.sample(t + h), trajectory.sample(t - h)
    sample = trajectory.sample(t)
    np.testing.assert_allclose(
        sample.velocity, (forward.position - backward.position) / (2 * h), atol=1e-6
    )
    np.testing.assert_allclose(
        sample.acceleration, (forward.velocity - backward.velocity) / (2 * h), atol=1e-5
    )


def test_after_the_last_point_the_reference_holds_it_at_rest():
    trajectory = spline(VELOCITIES)
    assert trajectory.duration == pytest.approx(TIMES[-1])
    late = trajectory.sample(5.0)
    np.testing.assert_array_equal(late.position, POSITIONS[-1])
    assert not late.velocity.any() and not late.acceleration.any()


def test_a_first_point_at_time_zero_is_the_start():
    times = TIMES - TIMES[0]
    trajectory = spline(times=times)
    np.testing.assert_array_equal(trajectory.sample(0.0).position, POSITIONS[0])
    assert trajectory.duration == pytest.approx(times[-1])


@pytest.mark.parametrize(
    "change, reason",
    [
        (dict(times=np.array([0.5, 0.5, 1.6])), "time_from_start must increase: point 1"),
        (
            dict(positions=np.add(POSITIONS, [[0, 0, math.nan, 0], [0] * 4, [0] * 4])),
            "point 0: positions",
        ),
        (dict(positions=np.add(POSITIONS, [[0] * 4, [0, 3.0, 0, 0], [0] * 4])), "point 1: joint2"),
        (dict(accelerations=ACCELERATIONS), "accelerations need velocities"),
        (dict(times=np.array([])), "no points"),
    ],
)
def test_invalid_points_are_refused_with_the_reason(change, reason):
    fields = dict(times=TIMES, positions=POSITIONS, velocities=None, accelerations=None) | change
    if "times" in change and len(change["times"]) == 0:
        fields["positions"] = np.zeros((0, 4))
    checked = check_points(MODEL, TrajectoryPoints(**fields))
    assert checked.code == ErrorCode.INVALID_GOAL and reason in checked.reason


def test_tolerances_follow_the_joint_tolerance_rules():
    default = Tolerances(np.full(4, 0.01), np.full(4, math.inf))
    resolved = Tolerances.resolve({0: (0.0, 0.5), 1: (-1.0, 0.0), 3: (0.2, -1.0)}, default)
    np.testing.assert_array_equal(resolved.position, [0.01, math.inf, 0.01, 0.2])
    np.testing.assert_array_equal(resolved.velocity, [0.5, math.inf, math.inf, math.inf])
    reference = JointSample.at_rest([0.0, 0.0, 0.0, 0.0])
    assert resolved.violation(reference, [0.005, 5.0, 0.0, 0.1], [0.4, 9.0, 0, 0], "path") == ""
    message = resolved.violation(reference, [0.0, 0.0, 0.02, 0.0], np.zeros(4), "path")
    assert message == "joint3 path position error 0.02 m is beyond the tolerance 0.01 m"
