"""Lagrangian dynamics and computed-torque control: properties, finite differences, settling."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator

import numpy as np
import pytest

from scara_ros import paper
from scara_ros.core.arm.model import load_model
from scara_ros.core.params import ConfigError, config_path, load_params_file
from scara_ros.core.physics.computed_torque import (
    ComputedTorqueGains,
    SingleArmLoop,
    closed_loop_step,
    computed_torque,
    rkam_held_torque,
)
from scara_ros.core.physics.dynamics import (
    Model,
    ScaraDynamics,
    TwoLinkArm,
    bias_forces,
    forward_dynamics,
    inverse_dynamics,
    kinetic_energy,
    load_chapter_arm,
    load_dynamics,
    mass_matrix,
    potential_energy,
)
from scara_ros.core.physics.integrators import MEASURED_ORDER, RKAM, STEPPERS, integrate
from scara_ros.core.sample import JointSample

pytestmark = pytest.mark.core

VALUES = load_params_file(config_path("dynamics.yaml"))
LINKS = (0.5334, 0.5334)  # m, any positive lengths do for these tests
SCARA = ScaraDynamics.from_params(VALUES, LINKS)
TILTED = ScaraDynamics.from_params(
    {**VALUES, "dynamics.gravity_direction": [0.6, 0.0, -0.8]}, LINKS
)
CHAPTER = TwoLinkArm.from_params(VALUES)
GAINS = ComputedTorqueGains.from_params(VALUES)
MODELS = {"chapter": CHAPTER, "scara": SCARA, "tilted": TILTED}


def random_state(model: Model, shape: tuple[int, ...], seed: int = 0) -> Iterator[np.ndarray]:
    """Three arrays (q, qd, and qdd or tau) of shape (*shape, n), uniform in [-2.5, 2.5]."""
    rng = np.random.default_rng(seed)
    return (rng.uniform(-2.5, 2.5, (*shape, model.n_joints)) for _ in range(3))


def frictionless(model: Model) -> Model:
    if isinstance(model, ScaraDynamics):
        return dataclasses.replace(model, viscous_friction=(0.0,) * 4)
    return model


# --- an independent Lagrangian: point masses and a rotor, from the parameters --------------------


def lagrangian(name: str, q: np.ndarray, qd: np.ndarray) -> float:
    """L = T - V from the positions and velocities of the lumped masses (base frame)."""
    prefix = "chapter" if name == "chapter" else "dynamics"
    elbow, forearm = VALUES[f"{prefix}.link_mass"]
    l1, l2 = VALUES["chapter.link_length"] if name == "chapter" else LINKS
    direction = [0.6, 0.0, -0.8] if name == "tilted" else VALUES[f"{prefix}.gravity_direction"]
    gravity = VALUES[f"{prefix}.gravity"] * np.array(direction)
    q1, q12 = q[0], q[0] + q[1]
    p1 = l1 * np.array([np.cos(q1), np.sin(q1), 0.0])
    p2 = p1 + l2 * np.array([np.cos(q12), np.sin(q12), 0.0])
    v1 = l1 * qd[0] * np.array([-np.sin(q1), np.cos(q1), 0.0])
    v2 = v1 + l2 * (qd[0] + qd[1]) * np.array([-np.sin(q12), np.cos(q12), 0.0])
    kinetic = 0.5 * elbow * v1 @ v1 + 0.5 * forearm * v2 @ v2
    potential = -gravity @ (elbow * p1 + forearm * p2)
    if name != "chapter":  # quill and payload below the end of link 2, d3 down; the wrist,
        moving = VALUES["dynamics.quill_mass"] + VALUES["dynamics.payload_mass"]
        v3 = v2 + np.array([0.0, 0.0, -qd[2]])
        yaw_rate = qd[0] + qd[1] - qd[3]  # the tool's yaw q1 + q2 - q4 (its z axis points down)
        kinetic += 0.5 * moving * v3 @ v3 + 0.5 * VALUES["dynamics.wrist_inertia"] * yaw_rate**2
        potential -= moving * gravity @ (p2 + np.array([0.0, 0.0, -q[2]]))
    return kinetic - potential


def gradient(function, x: np.ndarray, step: float) -> np.ndarray:
    unit = np.eye(len(x)) * step
    return np.array([(function(x + e) - function(x - e)) / (2 * step) for e in unit])


def euler_lagrange(name: str, q, qd, qdd, step=1e-5, dt=1e-3) -> np.ndarray:
    """d/dt dL/dq' - dL/dq by central differences (five points in time), along the path
    q + q' t + q'' t^2 / 2."""

    def momentum(t):
        position, rate = q + qd * t + 0.5 * qdd * t**2, qd + qdd * t
        return gradient(lambda x: lagrangian(name, position, x), rate, step)

    rate_of_momentum = (
        momentum(-2 * dt) - 8 * momentum(-dt) + 8 * momentum(dt) - momentum(2 * dt)
    ) / (12 * dt)
    return rate_of_momentum - gradient(lambda x: lagrangian(name, x, qd), q, step)


@pytest.mark.parametrize("name", MODELS)
def test_equations_of_motion_are_the_euler_lagrange_equations(name: str) -> None:
    model = frictionless(MODELS[name])
    for q, qd, qdd in zip(*random_state(model, (4,), seed=1), strict=True):
        expected = euler_lagrange(name, q, qd, qdd)
        np.testing.assert_allclose(inverse_dynamics(model, q, qd, qdd), expected, atol=1e-5)


@pytest.mark.parametrize("name", MODELS)
def test_energies_are_those_of_the_lumped_masses(name: str) -> None:
    model = MODELS[name]
    q, qd, _ = random_state(model, (), seed=2)
    kinetic = lagrangian(name, q, qd) - lagrangian(name, q, 0 * qd)
    assert kinetic_energy(model, q, qd) == pytest.approx(kinetic, rel=1e-12)
    assert potential_energy(model, q) == pytest.approx(-lagrangian(name, q, 0 * qd), abs=1e-9)


@pytest.mark.parametrize("name", MODELS)
def test_mass_matrix_is_symmetric_positive_definite(name: str) -> None:
    model = MODELS[name]
    q, _, _ = random_state(model, (50,))
    matrix = mass_matrix(model, q)
    np.testing.assert_array_equal(matrix, np.swapaxes(matrix, -1, -2))
    assert (np.linalg.eigvalsh(matrix) > 0.0).all()


@pytest.mark.parametrize("name", MODELS)
def test_inverse_dynamics_inverts_forward_dynamics(name: str) -> None:
    model = MODELS[name]
    q, qd, tau = random_state(model, (3, 7))
    qdd = forward_dynamics(model, q, qd, tau)
    assert qdd.shape == (3, 7, model.n_joints)
    np.testing.assert_allclose(inverse_dynamics(model, q, qd, qdd), tau, atol=1e-10)
    expected = np.linalg.solve(mass_matrix(model, q), (tau - bias_forces(model, q, qd))[..., None])
    np.testing.assert_allclose(qdd, expected[..., 0], rtol=1e-10, atol=1e-10)


def test_scara_gravity_and_friction() -> None:
    q, qd, _ = random_state(SCARA, (5,))
    at_rest = bias_forces(SCARA, q, np.zeros_like(qd))
    weight = (VALUES["dynamics.quill_mass"] + VALUES["dynamics.payload_mass"]) * 9.80665
    np.testing.assert_allclose(at_rest, np.broadcast_to([0.0, 0.0, -weight, 0.0], (5, 4)))
    friction = bias_forces(SCARA, q, qd) - bias_forces(frictionless(SCARA), q, qd)
    np.testing.assert_allclose(friction, qd * VALUES["dynamics.viscous_friction"], rtol=1e-12)


def test_chapter_preset() -> None:
    arm = load_chapter_arm()
    assert (arm.mass, arm.length) == ((2.0, 5.0), (1.0, 1.0))
    assert arm.gravity == (-9.80665, 0.0)
    geometry = load_model()
    assert load_dynamics().arm.length == (geometry.l1, geometry.l2)  # from config/arm.yaml


@pytest.mark.parametrize("method", tuple(STEPPERS))
def test_energy_is_conserved_to_the_steppers_order(method: str) -> None:
    arm, (q0, qd0), horizon = CHAPTER, paper.NONLINEAR_START, paper.NONLINEAR_HORIZON
    start = kinetic_energy(arm, q0, qd0) + potential_energy(arm, q0)
    drift = []
    for h in paper.NONLINEAR_STEPS:
        f = paper.arm_acceleration(arm)
        _, q, qd = integrate(STEPPERS[method], f, 0.0, q0, qd0, h, round(horizon / h))
        drift.append(
            abs(kinetic_energy(arm, q[-1], qd[-1]) + potential_energy(arm, q[-1]) - start)
        )
    slope = paper.convergence_order(paper.NONLINEAR_STEPS, drift)
    assert abs(slope - MEASURED_ORDER[method]["nonlinear"]) <= 0.3


@pytest.mark.parametrize(
    ("name", "value", "message"),
    [
        ("dynamics.viscous_friction", [5.0, 3.0, -1.0, 0.0], r"viscous_friction\[2\].*minimum 0"),
        ("dynamics.effort_limit", [1.0, 2.0, 3.0], "must have 4 elements"),
        ("dynamics.gravity_direction", [0.0, 0.5, -0.5], "must be a unit vector"),
        ("dynamics.payload_mass", 30.0, "above its maximum 25"),
        ("dynamics.quill_mass", "heavy", "must be of type float"),
    ],
)
def test_bad_parameters_raise_config_error(name: str, value, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        ScaraDynamics.from_params({**VALUES, name: value}, LINKS)


def test_missing_parameter_raises_config_error() -> None:
    values = {k: v for k, v in VALUES.items() if k != "chapter.link_length"}
    with pytest.raises(ConfigError, match=r"chapter\.link_length is not set"):
        TwoLinkArm.from_params(values)
    with pytest.raises(ConfigError, match=r"control.damping_ratio\[1\]"):
        ComputedTorqueGains.from_params({**VALUES, "control.damping_ratio": [1.0, -1.0, 1.0, 1.0]})


# --- computed-torque control ---------------------------------------------------------------------

START = np.array([[0.0, 1.0, 0.1, 0.0], [0.5, -1.2, 0.0, 1.0], [-1.0, 0.3, 0.25, -2.0]])
TARGET = np.array([[0.3, 0.7, 0.15, 0.5], [2.0, 0.5, 0.3, -3.0], [-1.1, 0.25, 0.2, -2.1]])
DT = 1e-3  # s
SETTLING_TIME, SETTLING_TOLERANCE = 2.0, 1e-3  # s; rad and m: every joint of every arm


def test_controller_settles_within_the_effort_limits() -> None:
    reference, q, qd = JointSample.at_rest(TARGET), START, np.zeros_like(START)
    limit, saturated = np.array(SCARA.effort_limit), False
    for step in range(round(2.5 / DT)):
        q, qd, torque = closed_loop_step(SCARA, GAINS, reference, q, qd, DT)
        assert (np.abs(torque) <= limit).all()
        saturated |= bool((np.abs(torque) == limit).any())
        if (step + 1) * DT >= SETTLING_TIME:
            assert np.abs(q - TARGET).max() < SETTLING_TOLERANCE
    assert saturated  # these moves ask for more than the limits at first


def test_single_arm_loop_is_the_batched_loop() -> None:
    loop = SingleArmLoop(SCARA, GAINS, START[1])
    loop.command(TARGET[1])
    reference, q, qd = JointSample.at_rest(TARGET[1]), START[1], np.zeros(4)
    for _ in range(300):
        torque = loop.step(DT)
        q, qd, expected = closed_loop_step(SCARA, GAINS, reference, q, qd, DT)
        np.testing.assert_allclose(torque, expected, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(loop.q, q, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(loop.qd, qd, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("name", ["scara", "tilted"])
def test_single_arm_step_is_the_batched_step_on_random_states(name: str) -> None:
    """From far from the reference (saturated) to near it (not), one float step of each arm
    is the batched numpy step."""
    model = MODELS[name]
    q, qd, offset = random_state(model, (60,), seed=5)
    rate_offset, acceleration, _ = random_state(model, (60,), seed=6)
    spread = np.geomspace(1e-3, 1.0, len(q))[:, None]
    reference = JointSample(q + spread * offset, qd + spread * rate_offset, acceleration)
    q1, qd1, torque = closed_loop_step(model, GAINS, reference, q, qd, DT)
    saturated = np.abs(torque) == np.array(model.effort_limit)
    assert saturated.any() and not saturated.any(axis=-1).all()  # some arms unsaturated
    for arm in range(len(q)):
        loop = SingleArmLoop(model, GAINS, q[arm], qd[arm])
        loop.command(reference.position[arm], reference.velocity[arm], acceleration[arm])
        np.testing.assert_allclose(loop.step(DT), torque[arm], rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(loop.q, q1[arm], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(loop.qd, qd1[arm], rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("name", ["scara", "tilted"])
@pytest.mark.parametrize("seed", range(3))
def test_float_rkam_step_is_rkam(name: str, seed: int) -> None:
    model, h = MODELS[name], 0.05
    q, qd, torque = random_state(model, (), seed=seed)

    def held(_t, y, v):
        return forward_dynamics(model, y, v, torque)

    first = held(0.0, q, qd)
    floats = rkam_held_torque(model, tuple(torque), tuple(q), tuple(qd), tuple(first), h)
    expected = RKAM(held, 0.0, q, qd, h)
    np.testing.assert_allclose(floats[0], expected[0], rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(floats[1], expected[1], rtol=1e-14, atol=1e-15)


def test_without_command_the_arm_holds_its_position() -> None:
    loop = SingleArmLoop(TILTED, GAINS, START[2])
    for _ in range(500):
        loop.step(DT)
    np.testing.assert_allclose(loop.q, START[2], atol=1e-12)
    np.testing.assert_allclose(loop.qd, 0.0, atol=1e-12)


def test_computed_torque_follows_a_reference_trajectory_exactly() -> None:
    """Unsaturated and on the reference, the law commands the reference acceleration."""
    q, qd, _ = random_state(SCARA, (6,), seed=4)
    qd *= 0.1
    qdd = np.full((6, 4), 0.5)
    torque = computed_torque(SCARA, GAINS, JointSample(q, qd, qdd), q, qd)
    np.testing.assert_allclose(forward_dynamics(SCARA, q, qd, torque), qdd, atol=1e-9)
