"""The `scara_jacobian` entry point as a real process, driven over Fast DDS."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import start_node
from geometry_msgs.msg import PoseStamped, TwistStamped
from sensor_msgs.msg import JointState

from scara_interfaces.srv import ComputeJacobian
from scara_ros.core.arm.kinematics import (
    direct_jacobian,
    forward,
    geometric_jacobian,
    task_jacobian,
    tool_jacobian,
    tool_quaternion,
)
from scara_ros.core.arm.model import JOINT_NAMES, load_model

pytestmark = pytest.mark.ros

MODEL = load_model()
Q = np.array([0.4, 1.1, 0.12, -0.7])
QD = np.array([0.2, -0.3, 0.05, 0.6])


@pytest.fixture(scope="module", autouse=True)
def jacobian_node():
    yield from start_node("scara_jacobian")


class Inbox:
    """Messages received on one topic."""

    def __init__(self, ros_client, msg_type, topic: str) -> None:
        self.messages: list = []
        self.subscription = ros_client.node.create_subscription(
            msg_type, topic, self.messages.append, 10
        )


@pytest.fixture(scope="module")
def topics(ros_client):
    node = ros_client.node
    inboxes = {
        "pose": Inbox(ros_client, PoseStamped, "/scara/ee_pose"),
        "twist": Inbox(ros_client, TwistStamped, "/scara/ee_twist"),
        "joint_cmd": Inbox(ros_client, JointState, "/scara/joint_velocity_cmd"),
    }
    publishers = {
        "joint_states": node.create_publisher(JointState, "/joint_states", 10),
        "cartesian": node.create_publisher(TwistStamped, "/scara/cartesian_velocity_cmd", 10),
    }
    assert ros_client.spin_until(
        lambda: all(p.get_subscription_count() > 0 for p in publishers.values()), timeout=10
    ), "scara_jacobian did not subscribe"
    return inboxes, publishers


def publish_until_answered(ros_client, publisher, msg, inbox, timeout=5.0):
    """Publish ``msg`` until ``inbox`` gets a new message; return that message."""
    count = len(inbox.messages)
    deadline = ros_client.node.get_clock().now().nanoseconds + timeout * 1e9
    while ros_client.node.get_clock().now().nanoseconds < deadline:
        publisher.publish(msg)
        if ros_client.spin_until(lambda: len(inbox.messages) > count, timeout=0.2):
            return inbox.messages[-1]
    raise AssertionError("no answer")


def joint_state(q, qd=None, names=JOINT_NAMES) -> JointState:
    msg = JointState(name=list(names), position=[float(v) for v in q])
    if qd is not None:
        msg.velocity = [float(v) for v in qd]
    return msg


def test_pose_and_twist_follow_joint_states(ros_client, topics):
    inboxes, publishers = topics
    order = [2, 0, 3, 1]  # joint order in the message must not matter
    msg = joint_state(Q[order], QD[order], names=[JOINT_NAMES[i] for i in order])
    pose = publish_until_answered(ros_client, publishers["joint_states"], msg, inboxes["pose"])
    position, yaw = forward(MODEL, Q)
    p, o = pose.pose.position, pose.pose.orientation
    np.testing.assert_allclose([p.x, p.y, p.z], position, atol=1e-12)
    np.testing.assert_allclose([o.x, o.y, o.z, o.w], tool_quaternion(yaw), atol=1e-12)
    assert pose.header.frame_id == "base_link"
    assert ros_client.spin_until(lambda: inboxes["twist"].messages)
    twist = inboxes["twist"].messages[-1].twist
    expected = geometric_jacobian(MODEL, Q) @ QD
    got = [twist.linear.x, twist.linear.y, twist.linear.z]
    got += [twist.angular.x, twist.angular.y, twist.angular.z]
    np.testing.assert_allclose(got, expected, atol=1e-12)


# NaN, and finite angles whose sum q1 + q2 overflows (the pose would be NaN)
@pytest.mark.parametrize("q", [[math.nan, 0.0, 0.1, 0.0], [1.5e308, 1.5e308, 0.1, 0.0]])
def test_non_finite_joint_states_publish_nothing(ros_client, topics, q):
    inboxes, publishers = topics
    ros_client.spin_until(lambda: False, timeout=0.5)  # answers to earlier tests arrive
    count = len(inboxes["pose"].messages)
    for _ in range(5):
        publishers["joint_states"].publish(joint_state(q))
        ros_client.spin_until(lambda: False, timeout=0.1)
    assert len(inboxes["pose"].messages) == count
    published = [m.pose.position for m in inboxes["pose"].messages]
    assert all(np.isfinite([p.x, p.y, p.z]).all() for p in published)


def test_cartesian_velocity_becomes_joint_velocities(ros_client, topics):
    inboxes, publishers = topics
    publish_until_answered(ros_client, publishers["joint_states"], joint_state(Q), inboxes["pose"])
    command = TwistStamped()
    command.twist.linear.x, command.twist.linear.y, command.twist.linear.z = 0.05, -0.02, 0.01
    command.twist.angular.z = 0.1
    answer = publish_until_answered(
        ros_client, publishers["cartesian"], command, inboxes["joint_cmd"]
    )
    assert list(answer.name) == list(JOINT_NAMES)
    qdot = np.array(answer.velocity)
    np.testing.assert_allclose(task_jacobian(MODEL, Q) @ qdot, [0.05, -0.02, 0.01, 0.1], atol=1e-9)


def test_fast_cartesian_command_is_scaled_to_the_joint_limits(ros_client, topics):
    inboxes, publishers = topics
    publish_until_answered(ros_client, publishers["joint_states"], joint_state(Q), inboxes["pose"])
    command = TwistStamped()
    command.twist.linear.x = 50.0
    answer = publish_until_answered(
        ros_client, publishers["cartesian"], command, inboxes["joint_cmd"]
    )
    qdot = np.array(answer.velocity)
    assert np.all(np.abs(qdot) <= MODEL.max_velocity + 1e-12)
    assert np.isclose(np.max(np.abs(qdot) / MODEL.max_velocity), 1.0)
    direction = task_jacobian(MODEL, Q) @ qdot
    np.testing.assert_allclose(direction / np.linalg.norm(direction), [1, 0, 0, 0], atol=1e-9)


def test_compute_jacobian_matches_the_core(ros_client):
    request = ComputeJacobian.Request(positions=Q.tolist())
    response = ros_client.call(ComputeJacobian, "/scara/compute_jacobian", request)
    assert response.success, response.message
    np.testing.assert_allclose(np.reshape(response.jacobian, (6, 4)), tool_jacobian(MODEL, Q))
    block = direct_jacobian(MODEL, Q)
    np.testing.assert_allclose(np.reshape(response.direct_jacobian, (3, 3)), block)
    assert response.determinant == pytest.approx(np.linalg.det(block))
    assert response.manipulability > 0 and not response.singular


def test_outstretched_arm_is_singular(ros_client):
    request = ComputeJacobian.Request(positions=[0.3, 0.0, 0.1, 0.0])
    response = ros_client.call(ComputeJacobian, "/scara/compute_jacobian", request)
    assert response.success and response.singular
    assert response.determinant == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize(
    ("positions", "expected"),
    [
        ([0.0, 0.1], "expected 4"),
        ([0.0, math.inf, 0.1, 0.0], "joint2"),
        ([9.0, 0, 0, 0], "joint1"),
    ],
)
def test_bad_jacobian_requests_are_refused(ros_client, positions, expected):
    request = ComputeJacobian.Request(positions=positions)
    response = ros_client.call(ComputeJacobian, "/scara/compute_jacobian", request)
    assert not response.success
    assert expected in response.message
