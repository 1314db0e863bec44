"""The velocity follower: tracking, scaling, joint limits, timeout, refusals, resets."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from motion_cases import LIMITS, MODEL, SLACK, moving, positions

from scara_ros.core.motion.velocity_follower import VelocityFollower
from scara_ros.core.params import ConfigError
from scara_ros.core.sample import JointSample

pytestmark = pytest.mark.core

# --- velocity follower ------------------------------------------------------------------------

DT = 0.002


def run(follower: VelocityFollower, seconds: float) -> JointSample:
    """Step for ``seconds``; the states stacked (N, 4)."""
    steps = [follower.step() for _ in range(round(seconds / DT))]
    return JointSample(
        np.array([s.position for s in steps]),
        np.array([s.velocity for s in steps]),
        np.array([s.acceleration for s in steps]),
    )


def follower_at(position: list[float]) -> VelocityFollower:
    follower = VelocityFollower(LIMITS, DT)
    assert follower.reset(JointSample.at_rest(position)) == ""
    return follower


def test_follower_tracks_a_commanded_velocity_within_its_limits() -> None:
    follower = follower_at([-1.0, 0.5, 0.05, 0.0])
    command = np.array([0.5, -0.3, 0.05, 1.0])
    states = []
    for _ in range(5):  # keep commanding within the timeout
        assert follower.set_target_velocity(command) == ""
        states.append(run(follower, 0.1))
    final = follower.step()
    np.testing.assert_allclose(final.velocity, command, atol=1e-9)
    np.testing.assert_allclose(final.acceleration, 0.0, atol=1e-9)
    accelerations = np.concatenate([s.acceleration for s in states])
    assert (np.abs(accelerations) <= LIMITS.max_acceleration * (1 + SLACK)).all()
    jerks = np.abs(np.diff(accelerations, axis=0)) / DT
    assert (jerks <= LIMITS.max_jerk * (1 + SLACK)).all()


def test_follower_scales_a_too_fast_command_keeping_its_direction() -> None:
    follower = follower_at([0.0, 0.5, 0.1, 0.0])
    command = 3.0 * MODEL.max_velocity * np.array([0.1, -0.5, 0.2, 0.05])
    for _ in range(4):  # joint 2 needs about 0.35 s to reach its speed limit
        follower.set_target_velocity(command)
        velocity = run(follower, 0.15).velocity[-1]
    assert np.max(np.abs(velocity) / MODEL.max_velocity) == pytest.approx(1.0)
    np.testing.assert_allclose(
        velocity / np.linalg.norm(velocity), command / np.linalg.norm(command)
    )


@given(start=positions(), command=st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4))
@settings(max_examples=25, deadline=None)
def test_follower_never_drives_a_joint_past_its_limits(start: np.ndarray, command: list) -> None:
    follower = follower_at(start.tolist())
    states = []
    for _ in range(12):
        follower.set_target_velocity(np.array(command) * MODEL.max_velocity)
        states.append(run(follower, 0.15))
    position = np.concatenate([s.position for s in states])
    assert (position >= MODEL.lower - SLACK).all() and (position <= MODEL.upper + SLACK).all()


def test_follower_stops_at_a_joint_limit_and_leaves_it_on_command() -> None:
    upper = MODEL.upper[0]
    follower = follower_at([upper - 0.5, 0.5, 0.1, 0.0])
    positions = []
    for _ in range(20):
        follower.set_target_velocity([MODEL.max_velocity[0], 0, 0, 0])
        states = run(follower, 0.1)
        positions.append(states.position[:, 0])
    assert (np.concatenate(positions) <= upper).all()
    assert states.position[-1, 0] > upper - 1e-3, "stops at the limit, not before"
    assert not moving(states)[-1].any()
    follower.set_target_velocity([-1.0, 0, 0, 0])
    assert run(follower, 0.1).velocity[-1, 0] < -0.5


def test_follower_comes_to_rest_after_the_command_timeout() -> None:
    timeout = LIMITS.velocity_command_timeout
    follower = follower_at([0.0, 0.5, 0.1, 0.0])
    follower.set_target_velocity([0.3, 0.0, 0.0, 0.0])
    cruising = run(follower, timeout - DT)
    assert cruising.velocity[-1, 0] == pytest.approx(0.3)
    stopping = run(follower, 1.0)
    assert stopping.velocity[0, 0] == pytest.approx(0.3), "no braking before the timeout"
    assert stopping.velocity[2, 0] < 0.3, "brakes as soon as the timeout has passed"
    assert not moving(stopping)[-1].any()


def test_follower_refuses_a_bad_command_and_keeps_going() -> None:
    follower = follower_at([0.0, 0.5, 0.1, 0.0])
    follower.set_target_velocity([0.2, 0.0, 0.0, 0.0])
    run(follower, 0.1)
    assert "is not finite" in follower.set_target_velocity([math.nan, 0, 0, 0])
    assert "shape (2,)" in follower.set_target_velocity([0.0, 0.0])
    assert follower.step().velocity[0] == pytest.approx(0.2)


def test_follower_reset_continues_from_a_moving_state() -> None:
    follower = VelocityFollower(LIMITS, DT)
    state = JointSample(np.array([0.0, 0.5, 0.1, 0.0]), np.array([1.0, 0, 0, 0]), np.zeros(4))
    assert follower.reset(state) == ""
    first = follower.step()
    assert first.position[0] == pytest.approx(DT * 1.0, rel=1e-2)
    assert not moving(run(follower, 1.0))[-1].any()
    with pytest.raises(ConfigError, match=r"dt = 0\.0 s"):
        VelocityFollower(LIMITS, 0.0)
