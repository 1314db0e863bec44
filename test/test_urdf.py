"""The installed URDF describes the same arm as the core: its D-H model and its dynamics."""

from __future__ import annotations

import dataclasses
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from scara_ros.core.arm.frames import joint_transforms, robot_chain, transform_matrix
from scara_ros.core.arm.kinematics import forward_transform
from scara_ros.core.arm.model import JOINT_NAMES, load_model
from scara_ros.core.params import config_path, load_params_file
from scara_ros.core.physics.dynamics import (
    bias_forces,
    forward_dynamics,
    load_dynamics,
    mass_matrix,
)
from scara_ros.core.urdf import installed_urdf

pytestmark = pytest.mark.core

URDF = Path(__file__).resolve().parents[1] / "urdf" / "adept_three.urdf"
MODEL = load_model()


def rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues' rotation about a unit axis."""
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def origin(joint: ET.Element) -> np.ndarray:
    element = joint.find("origin")
    xyz = np.array(element.get("xyz", "0 0 0").split(), dtype=float)
    roll, pitch, yaw = np.array(element.get("rpy", "0 0 0").split(), dtype=float)
    x, y, z = np.eye(3)
    transform = np.eye(4)
    transform[:3, :3] = rotation(z, yaw) @ rotation(y, pitch) @ rotation(x, roll)
    transform[:3, 3] = xyz
    return transform


def urdf_chain() -> list[ET.Element]:
    """The URDF's joints from base_link to tool0."""
    joints = {j.find("child").get("link"): j for j in ET.parse(URDF).getroot().iter("joint")}
    chain, link = [], "tool0"
    while link in joints:
        chain.insert(0, joints[link])
        link = joints[link].find("parent").get("link")
    assert link == "base_link"
    return chain


def urdf_joint_transform(joint: ET.Element, q: np.ndarray) -> np.ndarray:
    """Parent link -> child link of URDF ``joint`` at joint positions ``q``."""
    motion = np.eye(4)
    if joint.get("type") != "fixed":
        value = q[JOINT_NAMES.index(joint.get("name"))]
        axis = np.array(joint.find("axis").get("xyz").split(), dtype=float)
        if joint.get("type") == "prismatic":
            motion[:3, 3] = axis * value
        else:
            motion[:3, :3] = rotation(axis, value)
    return origin(joint) @ motion


def urdf_tool_transform(q: np.ndarray) -> np.ndarray:
    """base_link -> tool0 by walking the URDF's joint chain."""
    transform = np.eye(4)
    for joint in urdf_chain():
        transform = transform @ urdf_joint_transform(joint, q)
    return transform


def test_urdf_forward_kinematics_matches_the_dh_model():
    rng = np.random.default_rng(11)
    for q in rng.uniform(MODEL.lower, MODEL.upper, size=(200, 4)):
        np.testing.assert_allclose(urdf_tool_transform(q), forward_transform(MODEL, q), atol=1e-12)


def test_each_link_transform_of_the_chain_is_the_urdf_joints():
    """What /tf and /tf_static carry is what robot_state_publisher computes from the file."""
    chain = robot_chain(MODEL)
    urdf = urdf_chain()
    assert [(j.name, j.kind, j.parent, j.child) for j in chain] == [
        (j.get("name"), j.get("type"), j.find("parent").get("link"), j.find("child").get("link"))
        for j in urdf
    ]
    rng = np.random.default_rng(12)
    for q in rng.uniform(MODEL.lower, MODEL.upper, size=(50, 4)):
        transforms = transform_matrix(*joint_transforms(chain, q))
        for transform, joint in zip(transforms, urdf, strict=True):
            np.testing.assert_allclose(transform, urdf_joint_transform(joint, q), atol=1e-12)


def test_urdf_joint_limits_are_the_configured_ones():
    joints = {j.get("name"): j for j in ET.parse(URDF).getroot().iter("joint")}
    for index, name in enumerate(JOINT_NAMES):
        limit = joints[name].find("limit")
        assert float(limit.get("lower")) == MODEL.lower[index]
        assert float(limit.get("upper")) == MODEL.upper[index]
        assert float(limit.get("velocity")) == MODEL.max_velocity[index]


# --- the URDF carries the simulator's dynamics: pinocchio reads it as the core's model ---------

DYNAMICS = load_dynamics()
FRICTION = np.array(DYNAMICS.viscous_friction)


def test_the_installed_urdf_is_the_one_made_from_the_configuration():
    # exact: config values through IEEE + - / only (no libm, no numpy kernels), as repr
    assert URDF.read_text() == installed_urdf()  # regenerate: python -m scara_ros.core.urdf


def rigid_body():
    """pinocchio's model of the installed URDF, gravity as config/dynamics.yaml has it."""
    model = pin.buildModelFromUrdf(str(URDF))
    values = load_params_file(config_path("dynamics.yaml"))
    gravity = values["dynamics.gravity"] * np.array(values["dynamics.gravity_direction"])
    model.gravity.linear = gravity
    return model, model.createData()


def random_states(count: int, seed: int = 5):
    rng = np.random.default_rng(seed)
    q = rng.uniform(MODEL.lower, MODEL.upper, size=(count, 4))
    return q, rng.uniform(-3.0, 3.0, (count, 4)), rng.uniform(-50.0, 50.0, (count, 4))


def test_pinocchio_and_the_core_agree_on_the_urdfs_dynamics():
    model, data = rigid_body()
    np.testing.assert_array_equal(model.damping, FRICTION)  # viscous friction as damping
    frictionless = dataclasses.replace(DYNAMICS, viscous_friction=(0.0,) * 4)
    for q, qd, tau in zip(*random_states(50), strict=True):
        inertia = pin.crba(model, data, q)
        inertia = np.triu(inertia) + np.triu(inertia, 1).T
        np.testing.assert_allclose(inertia, mass_matrix(DYNAMICS, q), atol=1e-9)
        bias = pin.nonLinearEffects(model, data, q, qd)
        np.testing.assert_allclose(bias, bias_forces(frictionless, q, qd), atol=1e-9)
        qdd = pin.aba(model, data, q, qd, tau - FRICTION * qd)  # damping is not in aba
        np.testing.assert_allclose(qdd, forward_dynamics(DYNAMICS, q, qd, tau), atol=1e-9)


def test_the_wrist_drive_reacts_on_links_1_and_2():
    """The issue's case: from rest at (0, 0.5, 0.1, 0) with tau4 = 20 N m (its limit), the
    quill held against gravity: the rigid body's q1'' = -2.6 and q2'' = +9.3 rad/s^2."""
    q, torque = np.array([0.0, 0.5, 0.1, 0.0]), np.array([0.0, 0.0, 0.0, 20.0])
    weight = np.array([0.0, 0.0, bias_forces(DYNAMICS, q, np.zeros(4))[2], 0.0])
    qdd = forward_dynamics(DYNAMICS, q, np.zeros(4), torque + weight)
    assert qdd[0] == pytest.approx(-2.6, abs=0.01) and qdd[1] == pytest.approx(9.29, abs=0.01)
    assert qdd[2] == pytest.approx(0.0, abs=1e-12)
