"""Each link's transform from the URDF's chain: the product from base_link to tool0 is the
core's forward kinematics at every joint position."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from motion_cases import MODEL, positions

from scara_ros.core.arm.frames import (
    BASE_FRAME,
    chain_transform,
    fixed_joints,
    joint_transforms,
    moving_joints,
    robot_chain,
    transform_matrix,
)
from scara_ros.core.arm.kinematics import forward, forward_transform, tool_quaternion
from scara_ros.core.names import JOINT_NAMES

pytestmark = pytest.mark.core

CHAIN = robot_chain(MODEL)


@given(positions())
def test_the_tool_frame_of_the_chain_is_the_forward_kinematics(q):
    np.testing.assert_allclose(chain_transform(CHAIN, q), forward_transform(MODEL, q), atol=1e-12)


@given(positions())
def test_the_tool_translation_and_rotation_are_the_closed_form_pose(q):
    translation, quaternion = joint_transforms(CHAIN, q)
    product = np.eye(4)
    for k in range(len(CHAIN)):
        product = product @ transform_matrix(translation[k], quaternion[k])
    point, yaw = forward(MODEL, q)
    np.testing.assert_allclose(product[:3, 3], point, atol=1e-12)
    tool_rotation = transform_matrix(np.zeros(3), tool_quaternion(yaw))[:3, :3]
    np.testing.assert_allclose(product[:3, :3], tool_rotation, atol=1e-12)


@given(st.lists(positions(), min_size=1, max_size=5))
def test_a_batch_gives_each_rows_transforms_with_unit_quaternions(rows):
    batch = np.array(rows)
    translations, quaternions = joint_transforms(CHAIN, batch)
    assert translations.shape == (len(rows), len(CHAIN), 3)
    np.testing.assert_allclose(np.linalg.norm(quaternions, axis=-1), 1.0, atol=1e-15)
    for row, q in enumerate(batch):
        one_translation, one_quaternion = joint_transforms(CHAIN, q)
        np.testing.assert_allclose(translations[row], one_translation, atol=1e-15)
        np.testing.assert_allclose(quaternions[row], one_quaternion, atol=1e-15)


def test_the_chain_joins_base_link_to_tool0_through_the_four_joints():
    assert CHAIN[0].parent == BASE_FRAME and CHAIN[-1].child == "tool0"
    assert all(a.child == b.parent for a, b in itertools.pairwise(CHAIN))
    assert [joint.name for joint in moving_joints(CHAIN)] == list(JOINT_NAMES)
    assert [joint.index for joint in moving_joints(CHAIN)] == [0, 1, 2, 3]
    assert [joint.name for joint in fixed_joints(CHAIN)] == ["tool0_joint"]


def test_only_its_own_joint_moves_a_link():
    q = np.array([0.3, -0.7, 0.12, 1.1])
    moved = np.array([0.3, -0.7, 0.2, 1.1])  # joint3 only
    before, after = (transform_matrix(*joint_transforms(CHAIN, p)) for p in (q, moved))
    changed = [not np.allclose(a, b) for a, b in zip(before, after, strict=True)]
    assert changed == [False, False, True, False, False]
