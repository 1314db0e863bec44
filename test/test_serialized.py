"""The joint states and transforms published as bytes are the messages rclpy would have
serialized."""

from __future__ import annotations

import numpy as np
import pytest
from geometry_msgs.msg import TransformStamped
from hypothesis import given
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from tf2_msgs.msg import TFMessage

from scara_ros.core.names import JOINT_NAMES
from scara_ros.ros.serialized import SerializedJointState, SerializedTransforms

pytestmark = pytest.mark.core

FLOATS = st.lists(st.floats(allow_nan=False), min_size=4, max_size=4)
STAMPS = st.integers(min_value=0, max_value=2**31 * 1_000_000_000 - 1)


@given(STAMPS, FLOATS, FLOATS, FLOATS)
def test_serialized_state_reads_back_as_the_message(stamp_ns, position, velocity, effort):
    message = deserialize_message(
        SerializedJointState(JOINT_NAMES).serialized(stamp_ns, position, velocity, effort),
        JointState,
    )
    assert (message.header.stamp.sec, message.header.stamp.nanosec) == divmod(
        stamp_ns, 1_000_000_000
    )
    assert list(message.name) == list(JOINT_NAMES)
    assert message.header.frame_id == ""
    assert list(message.position) == position
    assert list(message.velocity) == velocity
    assert list(message.effort) == effort


def test_a_refilled_state_has_the_layout_of_the_serializer():
    state = SerializedJointState(["a", "bb", "ccc"], frame_id="base_link")
    state.serialized(5, [9.0] * 3, [8.0] * 3, [7.0] * 3)  # the buffer is reused
    expected = JointState(name=["a", "bb", "ccc"], position=[1.0, 2.0, 3.0])
    expected.header.frame_id = "base_link"
    expected.header.stamp.sec, expected.header.stamp.nanosec = 3, 250
    expected.velocity, expected.effort = [-1.0, 0.0, 1.0], [0.5, 0.25, 0.125]
    data = state.serialized(3_000_000_250, [1.0, 2.0, 3.0], [-1.0, 0.0, 1.0], [0.5, 0.25, 0.125])
    assert len(data) == len(serialize_message(expected))
    assert deserialize_message(data, JointState) == expected


def test_the_same_sequences_again_give_the_new_stamp_and_their_values():
    state = SerializedJointState(JOINT_NAMES)
    held = (0.5, -0.25, 0.125, 2.0), (0.0,) * 4, (1.0, 2.0, 3.0, 4.0)
    state.serialized(1, *held)
    message = deserialize_message(state.serialized(2_000_000_003, *held), JointState)
    assert (message.header.stamp.sec, message.header.stamp.nanosec) == (2, 3)
    assert (tuple(message.position), tuple(message.velocity), tuple(message.effort)) == held
    moved = deserialize_message(state.serialized(4, (0.0,) * 4, *held[1:]), JointState)
    assert list(moved.position) == [0.0] * 4


FRAMES = [("base_link", "link1"), ("link1", "link2"), ("arm7/link2", "arm7/link3")]
TRANSFORM_VALUES = st.lists(
    st.lists(st.floats(allow_nan=False), min_size=7, max_size=7), min_size=3, max_size=3
)


@given(STAMPS, TRANSFORM_VALUES)
def test_serialized_transforms_read_back_as_the_message(stamp_ns, values):
    transforms = SerializedTransforms(FRAMES)
    transforms.serialized(7, np.ones((3, 3)), np.ones((3, 4)))  # the buffer is reused
    table = np.array(values)
    data = transforms.serialized(stamp_ns, table[:, :3], table[:, 3:])
    expected = TFMessage()
    for (parent, child), row in zip(FRAMES, values, strict=True):
        transform = TransformStamped(child_frame_id=child)
        transform.header.frame_id = parent
        transform.header.stamp.sec, transform.header.stamp.nanosec = divmod(
            stamp_ns, 1_000_000_000
        )
        translation, rotation = transform.transform.translation, transform.transform.rotation
        translation.x, translation.y, translation.z = row[:3]
        rotation.x, rotation.y, rotation.z, rotation.w = row[3:]
        expected.transforms.append(transform)
    assert data == serialize_message(expected)
