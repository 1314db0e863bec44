"""publish_tf: the simulator's /tf and /tf_static, as robot_state_publisher would publish them
from /robot_description and /joint_states (the entry point as a process, over Fast DDS)."""

from __future__ import annotations

import numpy as np
import pytest
from arm import Arm
from conftest import start_node
from parameter_client import Parameters
from tf2_msgs.msg import TFMessage

from scara_interfaces.action import MoveJoints
from scara_ros.core.arm.frames import (
    fixed_joints,
    joint_transforms,
    moving_joints,
    robot_chain,
    transform_matrix,
)
from scara_ros.core.arm.kinematics import forward_transform
from scara_ros.core.arm.model import load_model
from scara_ros.ros.tf_publisher import TF_STATIC_QOS

pytestmark = pytest.mark.ros

MODEL = load_model()
CHAIN = robot_chain(MODEL)
MOVING, FIXED = moving_joints(CHAIN), fixed_joints(CHAIN)


@pytest.fixture(scope="module", autouse=True)
def simulator():
    yield from start_node("scara_joint_simulator", "--ros-args", "-p", "publish_tf:=true")


@pytest.fixture(scope="module")
def parameters(ros_client) -> Parameters:
    return Parameters(ros_client, "/scara_joint_simulator")


def stamp_ns(header) -> int:
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def frames(message: TFMessage) -> list[tuple[str, str]]:
    return [(t.header.frame_id, t.child_frame_id) for t in message.transforms]


def values(message: TFMessage) -> tuple[np.ndarray, np.ndarray]:
    """Translations (F, 3) and quaternions (F, 4) of ``message``'s transforms."""
    transforms = [t.transform for t in message.transforms]
    translations = [[t.translation.x, t.translation.y, t.translation.z] for t in transforms]
    rotations = [[t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w] for t in transforms]
    return np.array(translations), np.array(rotations)


def latched_static(ros_client) -> TFMessage:
    """The /tf_static message a subscriber made now receives."""
    received: list[TFMessage] = []
    subscription = ros_client.node.create_subscription(
        TFMessage, "/tf_static", received.append, TF_STATIC_QOS
    )
    try:
        assert ros_client.spin_until(lambda: received, 10.0), "no latched /tf_static"
        ros_client.spin_until(lambda: False, 0.3)
        assert len(received) == 1
        return received[0]
    finally:
        ros_client.node.destroy_subscription(subscription)


def matched(messages: list[TFMessage], states: list) -> list[tuple[TFMessage, object]]:
    """(message, joint state) of each /tf message that has a joint state of its stamp."""
    by_stamp = {stamp_ns(state.header): state for state in states}
    pairs = [(m, by_stamp.get(stamp_ns(m.transforms[0].header))) for m in messages]
    return [(message, state) for message, state in pairs if state is not None]


def test_tf_carries_the_moving_joints_at_the_joint_state_of_its_stamp(ros_client):
    arm = Arm(ros_client)
    received: list[TFMessage] = []
    ros_client.node.create_subscription(TFMessage, "/tf", received.append, 200)
    handle = arm.send(arm.move_joints, MoveJoints.Goal(positions=[0.6, -0.8, 0.15, 1.2]))
    assert handle.accepted
    assert arm.result(handle).success
    pairs = matched(received, arm.states)
    assert len(pairs) > 50, f"{len(pairs)} of {len(received)} /tf stamps are joint states'"
    seen = np.array([state.position for _, state in pairs])
    assert np.ptp(seen, axis=0).min() > 0.1, "every joint moved while /tf was published"
    for (message, _), q in zip(pairs, seen, strict=True):
        assert frames(message) == [(j.parent, j.child) for j in MOVING]
        assert len({stamp_ns(t.header) for t in message.transforms}) == 1
        translations, quaternions = values(message)
        expected_translations, expected_quaternions = joint_transforms(MOVING, q)
        np.testing.assert_allclose(translations, expected_translations, atol=1e-12)
        np.testing.assert_allclose(quaternions, expected_quaternions, atol=1e-12)


def test_tf_static_is_latched_and_with_tf_gives_the_tool_at_the_forward_kinematics(ros_client):
    static = latched_static(ros_client)
    assert frames(static) == [(j.parent, j.child) for j in FIXED] == [("link4", "tool0")]
    translations, quaternions = values(static)
    np.testing.assert_allclose(translations, [[0.0, 0.0, MODEL.d4]], atol=1e-15)
    np.testing.assert_allclose(quaternions, [[0.0, 0.0, 0.0, 1.0]], atol=1e-15)
    arm = Arm(ros_client)
    received: list[TFMessage] = []
    ros_client.node.create_subscription(TFMessage, "/tf", received.append, 100)
    assert ros_client.spin_until(lambda: matched(received, arm.states), 10.0)
    message, state = matched(received, arm.states)[-1]
    tool = np.eye(4)
    for transform in [*transform_matrix(*values(message)), *transform_matrix(*values(static))]:
        tool = tool @ transform
    np.testing.assert_allclose(tool, forward_transform(MODEL, state.position), atol=1e-12)


def test_switched_off_both_topics_go_and_switched_on_they_come_back(ros_client, parameters):
    node = ros_client.node
    assert node.count_publishers("/tf") == 1 and node.count_publishers("/tf_static") == 1
    assert parameters.set("publish_tf", False).successful
    assert ros_client.spin_until(
        lambda: node.count_publishers("/tf") + node.count_publishers("/tf_static") == 0, 5.0
    ), "/tf or /tf_static still has a publisher after publish_tf := false"
    received: list[TFMessage] = []
    node.create_subscription(TFMessage, "/tf", received.append, 10)
    ros_client.spin_until(lambda: False, 0.5)
    assert not received
    assert parameters.set("publish_tf", True).successful
    assert ros_client.spin_until(lambda: len(received) > 5, 5.0), "no /tf after switching on"
    assert frames(latched_static(ros_client)) == [("link4", "tool0")]
