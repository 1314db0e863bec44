"""Motion on the joint simulator, observed from /joint_states in another process."""

from __future__ import annotations

import math

import numpy as np
import pytest
from arm import Arm
from builtin_interfaces.msg import Duration
from conftest import start_node
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from scara_interfaces.action import MoveJoints, MoveToPose
from scara_ros.client import spin_until_done
from scara_ros.core.arm.kinematics import forward
from scara_ros.core.arm.model import JOINT_NAMES, load_model
from scara_ros.core.params import config_path, load_params_file

pytestmark = pytest.mark.ros

MODEL = load_model()
TOLERANCE = load_params_file(config_path("motion.yaml"))["motion.goal_tolerance"]
MOVING = 0.02  # rad/s or m/s: a joint faster than this is moving


@pytest.fixture(scope="module", autouse=True)
def simulator():
    yield from start_node("scara_joint_simulator", "--ros-args", "-p", "publish_rate:=200.0")


@pytest.fixture(scope="module")
def arm(ros_client) -> Arm:
    return Arm(ros_client)


def test_sequential_moves_one_joint_at_a_time_in_order(arm):
    arm.reset()
    target = [0.6, 1.1, 0.08, -0.7]
    result = arm.result(
        arm.send(arm.move_joints, MoveJoints.Goal(positions=target, mode="sequential"))
    )
    assert result.success, result.message
    arm.wait(0.1)
    moving = np.abs(arm.velocities()) > MOVING
    assert moving.sum(axis=1).max() == 1
    order = [int(np.argmax(row)) + 1 for row in moving if row.any()]
    assert [j for i, j in enumerate(order) if i == 0 or order[i - 1] != j] == [1, 2, 3, 4]
    np.testing.assert_allclose(result.final_positions, target, atol=TOLERANCE)


def test_simultaneous_joints_start_and_stop_together(arm):
    arm.reset()
    target = [-0.5, 0.9, 0.12, 0.8]
    result = arm.result(arm.send(arm.move_joints, MoveJoints.Goal(positions=target)))
    assert result.success, result.message
    arm.wait(0.1)
    moving = np.abs(arm.velocities()) > MOVING
    starts = [np.argmax(moving[:, j]) for j in range(4)]
    stops = [len(moving) - np.argmax(moving[::-1, j]) for j in range(4)]
    period = 1 / 200.0
    assert (max(starts) - min(starts)) * period <= 0.1
    assert (max(stops) - min(stops)) * period <= 0.1
    assert result.max_tracking_error < 0.05


def test_feedback_reference_stays_within_the_joint_limits(arm):
    arm.reset()
    feedback = []
    goal = MoveJoints.Goal(positions=[2.5, -2.5, 0.3, 4.5], velocity_scaling=1.0)
    future = arm.move_joints.send_goal_async(goal, feedback_callback=feedback.append)
    assert spin_until_done(arm.ros.executor, future, 10.0)
    assert arm.result(future.result()).success
    desired = np.array([f.feedback.desired for f in feedback])
    assert len(desired) > 5
    assert np.all(desired >= MODEL.lower - 1e-9) and np.all(desired <= MODEL.upper + 1e-9)


def test_a_new_goal_preempts_smoothly(arm):
    arm.reset()
    first = arm.send(arm.move_joints, MoveJoints.Goal(positions=[2.0, 2.0, 0.3, 4.0]))
    arm.wait(0.3)
    second_target = [-0.3, 0.8, 0.05, 0.0]
    second = arm.send(arm.move_joints, MoveJoints.Goal(positions=second_target))
    result = arm.result(first)
    assert not result.success and "preempted" in result.message
    assert arm.result(second).success
    jumps = np.abs(np.diff(arm.velocities(), axis=0)).max(axis=0)
    assert np.all(jumps < 0.25), f"velocity jumps between 5 ms samples: {jumps}"


def test_cancel_brings_the_arm_to_rest(arm):
    arm.reset()
    handle = arm.send(arm.move_joints, MoveJoints.Goal(positions=[2.0, 2.0, 0.3, 4.0]))
    arm.wait(0.3)
    cancel = handle.cancel_goal_async()
    assert spin_until_done(arm.ros.executor, cancel, 10.0)
    result = arm.result(handle)
    assert not result.success and "cancel" in result.message
    arm.wait(0.5)
    assert np.abs(arm.velocities()[-1]).max() < 1e-3
    assert np.abs(arm.positions()[-1] - [2.0, 2.0, 0.3, 4.0]).max() > 0.1


@pytest.mark.parametrize(
    "goal",
    [
        MoveJoints.Goal(positions=[math.nan, 0.0, 0.1, 0.0]),
        MoveJoints.Goal(positions=[0.0, 0.1]),
        MoveJoints.Goal(positions=[0.0, 3.0, 0.1, 0.0]),
        MoveJoints.Goal(positions=[0.1, 0.5, 0.1, 0.0], mode="zigzag"),
        MoveJoints.Goal(positions=[0.1, 0.5, 0.1, 0.0], velocity_scaling=1.5),
    ],
)
def test_bad_joint_goals_are_rejected_and_the_arm_stays(arm, goal):
    arm.reset()
    assert not arm.send(arm.move_joints, goal).accepted
    arm.wait(0.3)
    np.testing.assert_allclose(arm.positions(), arm.positions()[0:1].repeat(len(arm.states), 0))


def test_unreachable_pose_is_rejected(arm):
    goal = MoveToPose.Goal()
    goal.position.x, goal.position.z = 1.5, 0.6
    assert not arm.send(arm.move_to_pose, goal).accepted


def test_move_to_pose_ends_at_the_ik_target(arm):
    arm.reset()
    goal = MoveToPose.Goal(yaw=0.4, elbow="left", mode="sequential")
    goal.position.x, goal.position.y, goal.position.z = 0.5, -0.6, 0.55
    result = arm.result(arm.send(arm.move_to_pose, goal))
    assert result.success, result.message
    position, yaw = forward(MODEL, np.array(result.final_positions))
    reach = MODEL.reach_max + 1.0
    np.testing.assert_allclose(position, [0.5, -0.6, 0.55], atol=TOLERANCE * reach * 2)
    assert abs(math.remainder(float(yaw) - 0.4, 2 * math.pi)) < 3 * TOLERANCE
    assert result.final_positions[1] < 0  # the left elbow


def test_joint_trajectory_topic_passes_its_points(arm):
    arm.reset()
    points = [[0.3, 0.7, 0.05, 0.2], [0.6, 0.9, 0.1, -0.2]]
    msg = JointTrajectory(joint_names=list(JOINT_NAMES))
    for i, positions in enumerate(points, start=1):
        msg.points.append(
            JointTrajectoryPoint(positions=positions, time_from_start=Duration(sec=i))
        )
    arm.trajectory.publish(msg)
    arm.wait(3.0)
    seen = arm.positions()
    for point in points:
        assert np.abs(seen - point).max(axis=1).min() < 0.01
    np.testing.assert_allclose(seen[-1], points[-1], atol=TOLERANCE)


def smooth_trajectory(start, target, duration: float, period: float = 0.02) -> JointTrajectory:
    """Points every ``period`` s on a smoothstep path from ``start`` to ``target``."""
    times = np.arange(period, duration + period / 2, period)
    tau = times / duration
    s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
    msg = JointTrajectory(joint_names=list(JOINT_NAMES))
    path = np.add(start, np.outer(s, np.subtract(target, start)))
    for t, positions in zip(times, path, strict=True):
        seconds = int(t)
        msg.points.append(
            JointTrajectoryPoint(
                positions=positions.tolist(),
                time_from_start=Duration(sec=seconds, nanosec=round((t - seconds) * 1e9)),
            )
        )
    return msg


def test_a_dense_joint_trajectory_is_followed_without_stopping_at_its_points(arm):
    arm.reset()
    start, target = arm.positions()[-1], [0.6, 0.9, 0.1, -0.3]
    arm.states.clear()
    arm.trajectory.publish(smooth_trajectory(start, target, duration=1.5))
    arm.wait(2.5)
    speed = arm.velocities()[:, 0]
    stamps = np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in arm.states])
    moving = np.flatnonzero(np.abs(speed) > 1e-3)
    assert 1.4 < stamps[moving[-1]] - stamps[moving[0]] < 1.6  # on time
    middle = (stamps > stamps[moving[0]] + 0.4) & (stamps < stamps[moving[-1]] - 0.4)
    assert speed[middle].min() > 0.2  # peak 0.75 rad/s: no stop at the 75 points
    np.testing.assert_allclose(arm.positions()[-1], target, atol=TOLERANCE)


def test_joint_velocity_commands_are_followed_then_the_arm_stops(arm):
    arm.reset()
    arm.command_velocity([0.5, 0.0, 0.0, 0.0], 0.6)
    assert arm.velocities()[:, 0].max() == pytest.approx(0.5, abs=0.05)
    arm.wait(1.0)
    assert np.abs(arm.velocities()[-1]).max() < 1e-3
    assert arm.positions()[-1][0] > arm.positions()[0][0] + 0.1
