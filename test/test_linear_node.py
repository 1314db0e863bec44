"""scara/move_linear on the joint simulator, observed from /joint_states in another process.

The tool computed from /joint_states by FK (published at 200 Hz) is what every bound here is
checked on: the tracking lag of the computed-torque loop leaves it about 0.01 mm off the line
during a 0.5 m line at full speed (measured; the bound is 0.2 mm), and it arrives within
0.01 mm and 1e-4 rad (``linear.position_tolerance``, ``linear.yaw_tolerance``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from arm import Arm
from conftest import start_node
from geometry_msgs.msg import Point
from parameter_client import Parameters
from rclpy.action import ActionClient

from scara_interfaces.action import MoveJoints, MoveLinear
from scara_ros.client import spin_until_done
from scara_ros.core.arm.kinematics import forward, task_jacobian
from scara_ros.core.arm.model import load_model
from scara_ros.core.params import config_path, load_params_file

pytestmark = pytest.mark.ros

MODEL = load_model()
LINEAR = load_params_file(config_path("motion.yaml"))
RATE = 200.0  # Hz of /joint_states here
PATH_BOUND = 2e-4  # m: the tool's largest distance from the line, from /joint_states
START = np.array(load_params_file(config_path("simulator.yaml"))["initial_positions"])
START_POINT, START_YAW = forward(MODEL, START)
ACROSS = START_POINT + 0.5 * np.array([-0.6, 0.8, 0.0])  # 0.5 m from the start, inside reach
DOWN = START_POINT + np.array([0.0, 0.0, -0.25])  # straight down 0.25 m


@pytest.fixture(scope="module", autouse=True)
def simulator():
    yield from start_node("scara_joint_simulator", "--ros-args", "-p", f"publish_rate:={RATE}")


@pytest.fixture(scope="module")
def arm(ros_client) -> Arm:
    return Arm(ros_client, depth=round(10 * RATE))  # every state of a move, even if we stall


@pytest.fixture(scope="module")
def move_linear(ros_client) -> ActionClient:
    client = ActionClient(ros_client.node, MoveLinear, "/scara/move_linear")
    assert client.wait_for_server(timeout_sec=15)
    return client


def line_goal(point, yaw: float, scaling: float = 1.0) -> MoveLinear.Goal:
    x, y, z = (float(v) for v in point)
    return MoveLinear.Goal(position=Point(x=x, y=y, z=z), yaw=yaw, velocity_scaling=scaling)


def distances_from(start: np.ndarray, end: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Distance (m) of each point (N, 3) from the segment start -> end."""
    axis = (end - start) / np.linalg.norm(end - start)
    along = np.clip((points - start) @ axis, 0.0, np.linalg.norm(end - start))
    return np.linalg.norm(points - start - along[:, None] * axis, axis=1)


def tool_points(arm: Arm) -> np.ndarray:
    return forward(MODEL, arm.positions())[0]


def consecutive(arm: Arm) -> np.ndarray:
    """(N - 1,) True where two joint states came within 2.5 periods of each other: a reader
    that stalls on a loaded machine loses messages (history depth 100), and the pair around
    such a gap is no step of the arm."""
    stamps = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in arm.states])
    return np.diff(stamps) < 2.5 / RATE


def assert_no_velocity_steps(arm: Arm) -> None:
    """No joint's velocity changes between two consecutive joint states (5 ms apart) by more
    than 0.25 rad/s or m/s, as test_motion_node requires of joint moves (a line's largest
    change is 0.06, at the 30 rad/s^2 of joint 4)."""
    jumps = np.abs(np.diff(arm.velocities(), axis=0))[consecutive(arm)].max(axis=0)
    assert np.all(jumps < 0.25), f"velocity jumps between 5 ms samples: {jumps}"


def tool_speeds(arm: Arm) -> np.ndarray:
    """(N,) the tool point's speed (m/s) in each joint state, |J(q) qdot|."""
    jacobian = task_jacobian(MODEL, arm.positions())[:, :3, :]
    return np.linalg.norm(np.einsum("nij,nj->ni", jacobian, arm.velocities()), axis=1)


def test_a_half_metre_line_at_full_speed_stays_on_it_and_arrives(arm, move_linear):
    arm.reset(START)
    feedback = []
    future = move_linear.send_goal_async(line_goal(ACROSS, 0.8), feedback_callback=feedback.append)
    assert spin_until_done(arm.ros.executor, future, 10.0)
    handle = future.result()
    assert handle.accepted
    result = arm.result(handle)
    assert result.success, result.message
    arm.wait(0.1)
    distances = distances_from(START_POINT, ACROSS, tool_points(arm))
    assert distances.max() < PATH_BOUND, f"{distances.max():.3g} m off the line"
    assert result.position_error < LINEAR["linear.position_tolerance"]
    assert result.yaw_error < LINEAR["linear.yaw_tolerance"]
    assert 0.0 < result.max_path_deviation < PATH_BOUND
    point, yaw = forward(MODEL, result.final_positions)
    assert np.linalg.norm(point - ACROSS) == pytest.approx(result.position_error, abs=1e-9)
    assert abs(yaw - 0.8) == pytest.approx(result.yaw_error, abs=1e-9)
    messages = [f.feedback for f in feedback]
    assert len(messages) > 5
    progress = [m.progress for m in messages]
    assert progress == sorted(progress) and 0.0 <= progress[0] < 0.5 and progress[-1] <= 1.0
    to_go = [m.distance_to_go for m in messages]
    assert to_go == sorted(to_go, reverse=True) and to_go[0] <= 0.5 + 1e-9
    poses = np.array(
        [
            [m.tool_pose.position.x, m.tool_pose.position.y, m.tool_pose.position.z]
            for m in messages
        ]
    )
    assert distances_from(START_POINT, ACROSS, poses).max() < PATH_BOUND


def test_a_vertical_line_is_slowed_to_joint3s_speed_limit_and_its_speed_has_no_steps(
    arm, move_linear
):
    arm.reset(START)
    result = arm.result(arm.send(move_linear, line_goal(DOWN, START_YAW)))
    assert result.success, result.message
    arm.wait(0.1)
    speed = tool_speeds(arm)
    quill_limit = MODEL.max_velocity[2]  # 0.5 m/s, below linear.max_speed = 1 m/s
    assert quill_limit < LINEAR["linear.max_speed"]
    assert 0.95 * quill_limit < speed.max() < 1.02 * quill_limit
    accelerations = (np.abs(np.diff(speed)) * RATE)[consecutive(arm)]
    bound = LINEAR["linear.max_acceleration"] * 1.25  # the tracking loop's transients on top
    assert accelerations.max() < bound, f"speed steps: {accelerations.max():.3g} m/s^2"


def send_and_wait_for(arm: Arm, client: ActionClient, goal, under_way: float):
    """Send ``goal`` and spin until its feedback says ``under_way`` of it is done (so a
    stalled machine cannot let it end first); its handle."""
    feedback = []
    future = client.send_goal_async(goal, feedback_callback=feedback.append)
    assert spin_until_done(arm.ros.executor, future, 10.0) and future.result().accepted

    def done() -> bool:
        return bool(feedback) and feedback[-1].feedback.progress >= under_way

    assert arm.ros.spin_until(done, 20.0), "no progress"
    return future.result()


def test_cancel_brakes_along_the_line(arm, move_linear):
    arm.reset(START)
    handle = send_and_wait_for(arm, move_linear, line_goal(ACROSS, 0.0, scaling=0.5), 0.3)
    cancel = handle.cancel_goal_async()
    assert spin_until_done(arm.ros.executor, cancel, 10.0)
    result = arm.result(handle)
    assert not result.success and "cancel" in result.message
    arm.wait(0.3)
    points = tool_points(arm)
    assert distances_from(START_POINT, ACROSS, points).max() < PATH_BOUND
    assert np.linalg.norm(points[-1] - ACROSS) > 0.05
    assert np.abs(arm.velocities()[-1]).max() < 1e-3
    assert_no_velocity_steps(arm)


def test_a_line_preempts_a_joint_move_smoothly(arm, move_linear):
    arm.reset(START)
    joints = MoveJoints.Goal(positions=[1.0, 1.2, 0.1, 0.5], velocity_scaling=0.3)
    first = send_and_wait_for(arm, arm.move_joints, joints, 0.2)
    second = arm.send(move_linear, line_goal(DOWN, START_YAW))
    assert second.accepted
    result = arm.result(first)
    assert not result.success and "preempted" in result.message
    line = arm.result(second)
    assert line.success, line.message
    assert line.position_error < LINEAR["linear.position_tolerance"]
    assert_no_velocity_steps(arm)


def test_linear_max_speed_applies_live_and_a_bad_value_is_refused(arm, move_linear, ros_client):
    parameters = Parameters(ros_client, "/scara_joint_simulator")
    refused = parameters.set("linear.max_speed", -1.0)
    assert not refused.successful and "linear.max_speed" in refused.reason
    assert parameters.set("linear.max_speed", 0.2).successful
    try:
        arm.reset(START)
        result = arm.result(arm.send(move_linear, line_goal(ACROSS, START_YAW)))
        assert result.success, result.message
        arm.wait(0.1)
        assert 0.19 < tool_speeds(arm).max() < 0.2 * 1.02
    finally:
        assert parameters.set("linear.max_speed", LINEAR["linear.max_speed"]).successful


@pytest.mark.parametrize(
    ("point", "yaw", "scaling", "reason"),
    [
        ((0.05, 0.0, 0.6), 0.0, 1.0, "joint2"),  # near the base: joint 2's limit
        ((1.2, 0.0, 0.6), 0.0, 1.0, "beyond the reach"),
        ((0.7, 0.3, 0.1), 0.0, 1.0, "stroke"),
        ((math.nan, 0.3, 0.6), 0.0, 1.0, "not finite"),
        ((0.7, 0.3, 0.6), 0.0, 1.5, "velocity_scaling"),
    ],
)
def test_bad_lines_are_rejected_with_the_reason(
    arm, move_linear, simulator, point, yaw, scaling, reason
):
    arm.reset(START)
    assert not arm.send(move_linear, line_goal(point, yaw, scaling)).accepted
    simulator.wait_for(reason, timeout=5.0)
    arm.wait(0.2)
    np.testing.assert_allclose(arm.positions(), arm.positions()[0:1].repeat(len(arm.states), 0))
