"""The simulator's trajectory controller, driven as MoveIt drives JTC, from another process."""

from __future__ import annotations

import math

import numpy as np
import pytest
from arm import Arm
from builtin_interfaces.msg import Duration
from control_msgs.action import FollowJointTrajectory
from control_msgs.msg import JointTolerance, JointTrajectoryControllerState
from control_msgs.srv import QueryTrajectoryState
from parameter_client import Parameters
from rclpy.action import ActionClient
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from scara_interfaces.action import MoveJoints
from scara_ros.client import spin_until_done
from scara_ros.core.arm.model import JOINT_NAMES
from scara_ros.dds import LATCHED

pytestmark = pytest.mark.ros

CONTROLLER = "/scara_arm_controller"
Result = FollowJointTrajectory.Result
START = np.array([0.0, 0.5, 0.0, 0.0])  # the configured initial positions
TARGET = np.array([0.6, 1.1, 0.1, -0.5])
STATE_PUBLISH_RATE = 50.0  # Hz, config/controller.yaml
STATUS_ABORTED, STATUS_CANCELED = 6, 5  # action_msgs/GoalStatus


@pytest.fixture(scope="module")
def jtc(ros_client, simulator):
    return Controller(ros_client)


class Controller:
    """Clients of one arm's trajectory controller, and what it publishes."""

    def __init__(self, ros_client) -> None:
        self.ros, node = ros_client, ros_client.node
        self.arm = Arm(ros_client)
        self.action = ActionClient(
            node, FollowJointTrajectory, f"{CONTROLLER}/follow_joint_trajectory"
        )
        assert self.action.wait_for_server(timeout_sec=15)
        self.states: list[JointTrajectoryControllerState] = []
        node.create_subscription(
            JointTrajectoryControllerState,
            f"{CONTROLLER}/controller_state",
            self.states.append,
            100,
        )
        self.feedback: list = []

    def send(self, trajectory: JointTrajectory, **fields):
        goal = FollowJointTrajectory.Goal(trajectory=trajectory, **fields)
        self.feedback.clear()
        future = self.action.send_goal_async(goal, feedback_callback=self.feedback.append)
        assert spin_until_done(self.ros.executor, future, 10.0)
        handle = future.result()
        assert handle.accepted  # JTC's rules: refusals come as results with their code
        return handle

    def outcome(self, handle, timeout: float = 30.0):
        future = handle.get_result_async()
        assert spin_until_done(self.ros.executor, future, timeout)
        return future.result()

    def run(self, trajectory: JointTrajectory, **fields) -> Result:
        return self.outcome(self.send(trajectory, **fields)).result


def trajectory(times, positions, velocities=None, accelerations=None, names=JOINT_NAMES):
    msg = JointTrajectory(joint_names=list(names))
    for k, t in enumerate(times):
        point = JointTrajectoryPoint(positions=[float(x) for x in positions[k]])
        if velocities is not None:
            point.velocities = [float(x) for x in velocities[k]]
        if accelerations is not None:
            point.accelerations = [float(x) for x in accelerations[k]]
        point.time_from_start = Duration(sec=int(t), nanosec=round((t % 1) * 1e9))
        msg.points.append(point)
    return msg


def moveit_like(start=START, target=TARGET, duration=1.5, period=0.02):
    """A smooth time-parametrised path as MoveIt sends it: positions, velocities and
    accelerations every ``period`` s (a cosine blend from start to target)."""
    times = np.arange(period, duration + period / 2, period)
    s = 0.5 - 0.5 * np.cos(np.pi * times / duration)
    ds = 0.5 * np.pi / duration * np.sin(np.pi * times / duration)
    dds = 0.5 * (np.pi / duration) ** 2 * np.cos(np.pi * times / duration)
    delta = target - start
    return times, start + np.outer(s, delta), np.outer(ds, delta), np.outer(dds, delta)


def test_a_moveit_like_trajectory_is_followed_tracking_its_reference(jtc):
    jtc.arm.reset()
    times, p, v, a = moveit_like()
    assert len(times) >= 60
    result = jtc.run(trajectory(times, p, v, a))
    assert result.error_code == Result.SUCCESSFUL, result.error_string
    errors = np.array([f.feedback.error.positions for f in jtc.feedback])
    assert len(errors) >= 20  # 20 Hz over 1.5 s
    assert np.max(np.abs(errors)) < 2e-3  # the dynamics track the reference closely
    assert np.max(np.abs(errors)) > 0.0  # ... but the arm is simulated, not copied
    jtc.arm.wait(0.3)
    np.testing.assert_allclose(jtc.arm.positions()[-1], TARGET, atol=0.01)


@pytest.mark.parametrize("kind", ["linear", "cubic", "quintic"])
def test_the_reference_is_the_spline_of_what_the_points_fill(jtc, kind):
    jtc.arm.reset()
    times, p, v, a = moveit_like(duration=1.0, period=0.25)
    velocities = v if kind != "linear" else None
    accelerations = a if kind == "quintic" else None
    jtc.states.clear()
    result = jtc.run(trajectory(times, p, velocities, accelerations))
    assert result.error_code == Result.SUCCESSFUL, result.error_string
    moving = [s.reference for s in jtc.states if np.any(np.abs(s.reference.velocities) > 1e-9)]
    assert len(moving) > 10
    accelerations_seen = np.array([r.accelerations for r in moving])
    if kind == "linear":  # constant velocity between knots
        np.testing.assert_array_equal(accelerations_seen, 0.0)
    else:
        assert np.max(np.abs(accelerations_seen)) > 0.1


def test_controller_state_agrees_with_joint_states_at_rest(jtc):
    jtc.arm.reset()
    jtc.arm.wait(0.5)
    state, joints = jtc.states[-1], jtc.arm.states[-1]
    np.testing.assert_allclose(state.feedback.positions, joints.position, atol=1e-9)
    np.testing.assert_allclose(state.reference.positions, START, atol=1e-9)
    np.testing.assert_allclose(state.error.positions, START - np.array(joints.position), atol=1e-9)
    assert list(state.joint_names) == list(JOINT_NAMES) and state.speed_scaling_factor == 1.0


def test_controller_state_comes_at_its_rate_stamped_like_the_joint_states(jtc):
    jtc.arm.wait(0.2)
    jtc.states.clear()
    jtc.arm.wait(2.0)
    stamps = np.array([s.header.stamp.sec + s.header.stamp.nanosec * 1e-9 for s in jtc.states])
    rate = (len(stamps) - 1) / (stamps[-1] - stamps[0])
    assert rate == pytest.approx(STATE_PUBLISH_RATE, rel=0.05)
    joint_stamps = {(m.header.stamp.sec, m.header.stamp.nanosec) for m in jtc.arm.states}
    assert (jtc.states[-1].header.stamp.sec, jtc.states[-1].header.stamp.nanosec) in joint_stamps


def test_a_partial_goal_needs_allow_partial_joints_goal_and_then_the_others_hold(jtc, ros_client):
    jtc.arm.reset()
    partial = trajectory([1.0], [[0.4, 0.8]], names=["joint2", "joint1"])
    result = jtc.run(partial)
    assert result.error_code == Result.INVALID_JOINTS
    assert (
        "joint3, joint4" in result.error_string
        and "allow_partial_joints_goal" in result.error_string
    )
    parameters = Parameters(ros_client, "/scara_joint_simulator")
    assert parameters.set("allow_partial_joints_goal", True).successful
    try:
        result = jtc.run(partial)
        assert result.error_code == Result.SUCCESSFUL, result.error_string
        jtc.arm.wait(0.2)
        np.testing.assert_allclose(jtc.arm.positions()[-1], [0.8, 0.4, 0.0, 0.0], atol=0.01)
    finally:
        assert parameters.set("allow_partial_joints_goal", False).successful


def test_an_impossible_path_tolerance_aborts_naming_the_joint(jtc):
    jtc.arm.reset()
    times, p, v, a = moveit_like()
    tight = [JointTolerance(name="joint2", position=1e-9)]
    handle = jtc.send(trajectory(times, p, v, a), path_tolerance=tight)
    outcome = jtc.outcome(handle)
    assert outcome.status == STATUS_ABORTED
    assert outcome.result.error_code == Result.PATH_TOLERANCE_VIOLATED
    assert outcome.result.error_string.startswith("joint2 path position error")


def test_an_unreachable_goal_tolerance_aborts_after_the_goal_time(jtc):
    jtc.arm.reset()
    times, p, v, a = moveit_like(duration=0.5)
    exact = [JointTolerance(name=name, position=1e-12) for name in JOINT_NAMES]
    result = jtc.run(
        trajectory(times, p, v, a),
        goal_tolerance=exact,
        goal_time_tolerance=Duration(nanosec=200_000_000),
    )
    assert result.error_code == Result.GOAL_TOLERANCE_VIOLATED
    assert (
        "goal position error" in result.error_string and "goal_time = 0.2 s" in result.error_string
    )


@pytest.mark.parametrize(
    "points, code, reason",
    [
        ([(1.0, [0.1, math.nan, 0.0, 0.0])], Result.INVALID_GOAL, "must be finite"),
        (
            [(1.0, [0.1, 0.6, 0.0, 0.0]), (1.0, [0.2, 0.6, 0.0, 0.0])],
            Result.INVALID_GOAL,
            "increase",
        ),
        ([(1.0, [0.1, 3.0, 0.0, 0.0])], Result.INVALID_GOAL, "joint2"),
        ([(1.0, [0.1, 0.6, 0.0])], Result.INVALID_GOAL, "4 positions"),
    ],
)
def test_invalid_goals_abort_with_the_code_and_the_arm_does_not_move(jtc, points, code, reason):
    jtc.arm.reset()
    msg = trajectory([t for t, _ in points], [q for _, q in points])
    result = jtc.run(msg)
    assert result.error_code == code and reason in result.error_string
    jtc.arm.wait(0.3)
    np.testing.assert_allclose(jtc.arm.positions()[-5:], [START] * 5, atol=1e-9)


def test_a_trajectory_that_ended_before_now_is_an_old_header_timestamp(jtc):
    msg = trajectory([1.0], [TARGET])
    msg.header.stamp = jtc.ros.node.get_clock().now().to_msg()
    msg.header.stamp.sec -= 100
    result = jtc.run(msg)
    assert result.error_code == Result.OLD_HEADER_TIMESTAMP and "ago" in result.error_string


def test_a_new_goal_replaces_the_running_one_smoothly(jtc):
    jtc.arm.reset()
    times, p, v, a = moveit_like(duration=3.0)
    first = jtc.send(trajectory(times, p, v, a))
    jtc.arm.wait(1.0)
    jtc.states.clear()
    times2, p2, v2, a2 = moveit_like(start=np.array(jtc.arm.positions()[-1]), target=START)
    # its first point 0.5 s ahead: JTC joins the reference to it by a quintic over that time
    # (a first point 20 ms ahead, at rest, would ask the moving arm to stop within 20 ms)
    second = jtc.send(trajectory(times2 + 0.5, p2, v2, a2))
    outcome = jtc.outcome(first)
    assert outcome.status == STATUS_ABORTED and "preempted" in outcome.result.error_string
    assert jtc.outcome(second).result.error_code == Result.SUCCESSFUL
    references = [s.reference for s in jtc.states]  # 50 Hz, across the hand-over
    positions = np.array([r.positions for r in references])
    velocities = np.array([r.velocities for r in references])
    assert np.abs(np.diff(positions, axis=0)).max() < 0.1  # rad per 20 ms: no jump
    assert np.abs(np.diff(velocities, axis=0)).max() < 1.0  # continuous from the old one


def test_cancel_brakes_to_rest(jtc):
    jtc.arm.reset()
    times, p, v, a = moveit_like(duration=3.0)
    handle = jtc.send(trajectory(times, p, v, a))
    jtc.arm.wait(1.0)
    cancel = handle.cancel_goal_async()
    assert spin_until_done(jtc.ros.executor, cancel, 5.0)
    outcome = jtc.outcome(handle)
    assert outcome.status == STATUS_CANCELED
    jtc.arm.wait(0.3)
    assert np.max(np.abs(jtc.arm.velocities()[-1])) < 1e-3


def test_query_state_gives_the_reference_of_the_running_trajectory(jtc, ros_client):
    jtc.arm.reset()
    times, p, v, a = moveit_like(duration=2.0)
    handle = jtc.send(trajectory(times, p, v, a))
    jtc.arm.wait(0.5)
    now = ros_client.node.get_clock().now().to_msg()
    answer = ros_client.call(
        QueryTrajectoryState, f"{CONTROLLER}/query_state", QueryTrajectoryState.Request(time=now)
    )
    assert answer.success and list(answer.name) == list(JOINT_NAMES)
    np.testing.assert_allclose(answer.position, jtc.arm.positions()[-1], atol=0.05)
    assert jtc.outcome(handle).result.error_code == Result.SUCCESSFUL


def test_robot_description_reaches_a_late_subscriber(ros_client, simulator):
    received: list[String] = []
    ros_client.node.create_subscription(String, "/robot_description", received.append, LATCHED)
    assert ros_client.spin_until(lambda: received, 5.0)
    assert '<robot name="adept_three">' in received[0].data


def test_a_move_joints_goal_and_a_trajectory_goal_preempt_each_other(jtc):
    jtc.arm.reset()
    times, p, v, a = moveit_like(duration=3.0)
    trajectory_goal = jtc.send(trajectory(times, p, v, a))
    jtc.arm.wait(0.5)
    slow_move = MoveJoints.Goal(positions=[0.2, 0.9, 0.05, 0.3], velocity_scaling=0.1)
    move = jtc.arm.send(jtc.arm.move_joints, slow_move)  # seconds long: still moving below
    preempted = jtc.outcome(trajectory_goal)
    assert preempted.status == STATUS_ABORTED
    assert preempted.result.error_string == "preempted by a newer goal"
    jtc.arm.wait(0.3)
    replacing = jtc.send(trajectory(times, p, v, a))
    assert jtc.arm.result(move).message == "preempted by a newer goal"
    assert jtc.outcome(replacing).result.error_code == Result.SUCCESSFUL
