"""The URDF's kinematic chain of the AdeptThree and each link's transform at joint positions.

The chain is the URDF's (:mod:`scara_ros.core.urdf` writes its joints from it): base_link,
link1 .. link4 and tool0, joined by joint1 .. joint4 (each turning or sliding about its
frame's z axis) and the fixed tool0_joint. A joint's transform, parent link to child link,
is its origin (a translation, then a roll about x) times its motion at the joint's position
(a turn about z, or a slide along it), as robot_state_publisher computes it: the moving
joints' transforms are what /tf carries, the fixed ones /tf_static. Their product from
base_link to tool0 is the core's forward kinematics (``forward_transform``).

Transforms are a translation (..., 3) in m and a unit quaternion (..., 4) in ROS order
(x, y, z, w); leading axes are batch axes, as in :mod:`scara_ros.core.arm.kinematics`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import reduce
from typing import Any

import numpy as np

from scara_ros.core.arm.model import JOINT_NAMES, ScaraModel

REVOLUTE, PRISMATIC, FIXED = "revolute", "prismatic", "fixed"
BASE_FRAME = "base_link"


@dataclass(frozen=True)
class ChainJoint:
    """One URDF joint: ``parent`` to ``child`` link, its origin (``xyz`` in m, then ``roll``
    about x in rad) and its ``kind``; a moving joint's axis is its frame's z, and its
    position is element ``index`` of the joint vector (None when fixed)."""

    name: str
    kind: str
    parent: str
    child: str
    xyz: tuple[float, float, float]
    roll: float
    index: int | None


def robot_chain(model: ScaraModel) -> tuple[ChainJoint, ...]:
    """The chain of ``model``, from the base: the chapter's D-H rows as URDF joints
    (alpha = pi of the second row is joint3's roll: the quill's z axis points down)."""
    links = (BASE_FRAME, "link1", "link2", "link3", "link4")
    origins = ((0.0, 0.0, 0.0, 0.0), (model.l1, 0.0, model.d1, 0.0), (model.l2, 0.0, 0.0, math.pi))
    origins += ((0.0, 0.0, 0.0, 0.0),)
    kinds = (REVOLUTE, REVOLUTE, PRISMATIC, REVOLUTE)
    joints = tuple(
        ChainJoint(JOINT_NAMES[j], kinds[j], links[j], links[j + 1], origin[:3], origin[3], j)
        for j, origin in enumerate(origins)
    )
    tool = ChainJoint("tool0_joint", FIXED, "link4", "tool0", (0.0, 0.0, model.d4), 0.0, None)
    return (*joints, tool)


def moving_joints(chain: tuple[ChainJoint, ...]) -> tuple[ChainJoint, ...]:
    """The joints whose transform follows the joint states (/tf)."""
    return tuple(joint for joint in chain if joint.kind != FIXED)


def fixed_joints(chain: tuple[ChainJoint, ...]) -> tuple[ChainJoint, ...]:
    """The joints whose transform never changes (/tf_static)."""
    return tuple(joint for joint in chain if joint.kind == FIXED)


def joint_transforms(joints: tuple[ChainJoint, ...], q: Any) -> tuple[np.ndarray, np.ndarray]:
    """Each joint's parent-to-child transform at joint positions ``q`` (..., 4) (rad, m):
    translations (..., J, 3) in m and quaternions (..., J, 4), one per joint of ``joints``.

    The origin's roll r and a turn t about z compose to Rx(r) Rz(t), the quaternion
    (sin(r/2) cos(t/2), -sin(r/2) sin(t/2), cos(r/2) sin(t/2), cos(r/2) cos(t/2)); a slide d
    along z moves the child by Rx(r) (0, 0, d) = (0, -sin(r) d, cos(r) d).
    """
    q = np.asarray(q, dtype=float)
    index = [0 if joint.index is None else joint.index for joint in joints]
    position = q[..., index]  # (..., J); the masks below zero a fixed joint's
    turn = np.where([joint.kind == REVOLUTE for joint in joints], position, 0.0)
    slide = np.where([joint.kind == PRISMATIC for joint in joints], position, 0.0)
    roll = np.array([joint.roll for joint in joints])
    cos_t, sin_t = np.cos(0.5 * turn), np.sin(0.5 * turn)
    cos_r, sin_r = np.cos(0.5 * roll), np.sin(0.5 * roll)
    translation = np.array([joint.xyz for joint in joints]) + np.stack(
        [np.zeros_like(slide), 0.0 - np.sin(roll) * slide, np.cos(roll) * slide], axis=-1
    )
    quaternion = np.stack(
        [sin_r * cos_t, 0.0 - sin_r * sin_t, cos_r * sin_t, cos_r * cos_t], axis=-1
    )
    return translation, quaternion


def transform_matrix(translation: Any, quaternion: Any) -> np.ndarray:
    """(..., 4, 4) homogeneous transform of translations (..., 3) (m) and unit quaternions
    (..., 4) (x, y, z, w)."""
    translation = np.asarray(translation, dtype=float)
    x, y, z, w = np.moveaxis(np.asarray(quaternion, dtype=float), -1, 0)
    matrix = np.zeros((*translation.shape[:-1], 4, 4))
    matrix[..., 0, :3] = np.stack(
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1
    )
    matrix[..., 1, :3] = np.stack(
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1
    )
    matrix[..., 2, :3] = np.stack(
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1
    )
    matrix[..., :3, 3] = translation
    matrix[..., 3, 3] = 1.0
    return matrix


def chain_transform(chain: tuple[ChainJoint, ...], q: Any) -> np.ndarray:
    """(..., 4, 4) base_link to the chain's last link (tool0) at ``q``: the product of every
    joint's transform, in order."""
    matrices = transform_matrix(*joint_transforms(chain, q))
    return reduce(np.matmul, np.moveaxis(matrices, -3, 0))
