"""A payload on the tool: its dynamics (pinocchio reads the same URDF), its bounds, the arm
carrying it at once, and the controller with and without it in its model (no DDS)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_controller import GAINS, LIMITS, SETTINGS, VALUES, goal, run

from scara_ros.core.arm.model import load_model
from scara_ros.core.owner.arm_controller import ArmController
from scara_ros.core.owner.fleet_controller import FleetController
from scara_ros.core.physics.compiled_loop import CompiledLoop, _compiled
from scara_ros.core.physics.dynamics import (
    ScaraDynamics,
    bias_forces,
    forward_dynamics,
    inverse_dynamics,
    kinetic_energy,
    load_dynamics,
    mass_matrix,
    potential_energy,
)
from scara_ros.core.physics.fleet_simulation import FleetSimulation
from scara_ros.core.physics.payload import NO_PAYLOAD, Payload, PayloadLimits, check_payload
from scara_ros.core.physics.simulation import ArmSimulation
from scara_ros.core.urdf import robot_urdf

pytestmark = pytest.mark.core

GEOMETRY = load_model()
NOMINAL = load_dynamics()
LIMITS_OF_PAYLOAD = PayloadLimits.from_params(VALUES)
GRASPED = Payload(2.0, (0.15, -0.05, 0.04), 0.01)  # kg, m (tool frame), kg m^2
HEAVY = Payload(15.0, (0.2, 0.1, 0.05), 0.2)
TILT = [0.6, 0.0, -0.8]  # a wall-mounted arm's gravity has in-plane components


def arm_of(payload: Payload, direction=None):
    """The core's model and pinocchio's (from the URDF) of the arm carrying ``payload``."""
    values = VALUES if direction is None else {**VALUES, "dynamics.gravity_direction": direction}
    core = ScaraDynamics.from_params(values, (GEOMETRY.l1, GEOMETRY.l2)).with_payload(payload)
    rigid = pin.buildModelFromXML(robot_urdf(GEOMETRY, values, payload))
    gravity = values["dynamics.gravity"] * np.array(values["dynamics.gravity_direction"])
    rigid.gravity.linear = gravity
    return core, rigid


def random_states(count: int, seed: int):
    rng = np.random.default_rng(seed)
    q = rng.uniform(GEOMETRY.lower, GEOMETRY.upper, size=(count, 4))
    return q, rng.uniform(-3.0, 3.0, (count, 4)), rng.uniform(-50.0, 50.0, (count, 4))


@pytest.mark.parametrize("payload", [GRASPED, HEAVY, Payload(3.0, (0.0, 0.0, 0.1), 0.05)])
@pytest.mark.parametrize("direction", [None, TILT])
def test_the_urdf_with_a_payload_and_the_dynamics_agree(payload, direction):
    core, rigid = arm_of(payload, direction)
    data = rigid.createData()
    friction = np.array(core.viscous_friction)
    frictionless = dataclasses.replace(core, viscous_friction=(0.0,) * 4)
    for q, qd, tau in zip(*random_states(40, seed=3), strict=True):
        inertia = pin.crba(rigid, data, q)
        inertia = np.triu(inertia) + np.triu(inertia, 1).T
        np.testing.assert_allclose(inertia, mass_matrix(core, q), atol=1e-9)
        bias = pin.nonLinearEffects(rigid, data, q, qd)
        np.testing.assert_allclose(bias, bias_forces(frictionless, q, qd), atol=1e-9)
        qdd = pin.aba(rigid, data, q, qd, tau - friction * qd)
        np.testing.assert_allclose(qdd, forward_dynamics(core, q, qd, tau), atol=1e-9)


@pytest.mark.parametrize("direction", [None, TILT])
def test_the_energies_with_a_payload_are_the_rigid_bodys(direction):
    core, rigid = arm_of(HEAVY, direction)
    data = rigid.createData()
    for q, qd, _ in zip(*random_states(20, seed=4), strict=True):
        expected = 0.5 * qd @ mass_matrix(core, q) @ qd
        assert kinetic_energy(core, q, qd) == pytest.approx(expected, rel=1e-12)
        # the potential's gradient is the gravity load (its constant is the model's choice)
        step = 1e-6
        gradient = [
            (potential_energy(core, q + e) - potential_energy(core, q - e)) / (2 * step)
            for e in np.eye(4) * step
        ]
        gravity = pin.computeGeneralizedGravity(rigid, data, q)
        np.testing.assert_allclose(gradient, gravity, atol=1e-6)


def test_inverse_dynamics_inverts_forward_dynamics_with_a_payload():
    core = NOMINAL.with_payload(HEAVY)
    q, qd, tau = random_states(30, seed=5)
    qdd = forward_dynamics(core, q, qd, tau)
    np.testing.assert_allclose(inverse_dynamics(core, q, qd, qdd), tau, atol=1e-9)
    assert (np.linalg.eigvalsh(mass_matrix(core, q)) > 0.0).all()


def test_no_payload_is_the_nominal_arm_and_a_second_one_is_refused():
    assert NOMINAL.with_payload(NO_PAYLOAD) is NOMINAL
    with pytest.raises(ValueError, match="carries 2 kg"):
        NOMINAL.with_payload(GRASPED).with_payload(GRASPED)


@pytest.mark.parametrize(
    ("payload", "message"),
    [
        (Payload(30.0), "mass = 30 kg is above payload.max_mass = 25 kg"),
        (Payload(-1.0), "mass = -1 kg must not be negative"),
        (Payload(1.0, inertia=2.0), "inertia = 2 kg m^2 is above payload.max_inertia = 1.5"),
        (Payload(1.0, (0.3, 0.2, 0.0)), "is 0.360555 m from the tool point, beyond"),
        (Payload(1.0, (0.0, float("nan"), 0.0)), "center_of_mass.y = nan m must be finite"),
        (Payload(float("inf")), "mass = inf kg must be finite"),
    ],
)
def test_a_payload_out_of_bounds_is_refused_naming_field_value_and_bound(payload, message):
    verdict = check_payload(payload, LIMITS_OF_PAYLOAD)
    assert not verdict.success and message in verdict.reason
    arm = ArmController(ArmSimulation(NOMINAL, GAINS, SETTINGS), LIMITS)
    outcome, _ = run(arm, arm.set_payload(payload))
    assert not outcome.success and message in outcome.reason
    assert arm.snapshot.payload == NO_PAYLOAD


def test_a_payload_changes_the_arm_at_the_next_step_and_a_reset_releases_it():
    arm = ArmController(ArmSimulation(NOMINAL, GAINS, SETTINGS), LIMITS)
    held = arm.tick(10).effort[2]
    outcome, _ = run(arm, arm.set_payload(GRASPED))
    assert outcome.success and "carrying 2 kg" in outcome.reason
    loaded = arm.tick(1)  # the law knows it: the quill holds the extra weight at once
    gravity = VALUES["dynamics.gravity"]
    assert loaded.effort[2] - held == pytest.approx(-GRASPED.mass * gravity, abs=1e-6)
    assert loaded.payload == GRASPED and loaded.payload_model == "known"
    run(arm, arm.reset())
    assert arm.snapshot.payload == NO_PAYLOAD
    assert arm.tick(10).effort[2] == pytest.approx(held, abs=1e-9)


def tracking(payload_model: str, payload: Payload = GRASPED):
    """The outcome of a standard move carrying ``payload``, the law's model ``payload_model``."""
    settings = dataclasses.replace(SETTINGS, payload_model=payload_model)
    arm = ArmController(ArmSimulation(NOMINAL, GAINS, settings), LIMITS)
    assert run(arm, arm.set_payload(payload))[0].success
    # at 0.3 of the speed limits no joint saturates: the difference is the model's alone
    return run(arm, arm.start_goal(goal([0.9, 1.2, 0.1, -0.8], scaling=0.3)))[0]


def test_the_controller_that_knows_the_payload_tracks_better_than_the_nominal_one():
    known, nominal = tracking("known"), tracking("nominal")
    assert known.success, known.reason
    # without it, the quill sags by m g / (m3 omega3^2) = 3.6 mm: no integral action
    assert not nominal.success and "joint3 goal position error 0.0036" in nominal.reason
    assert nominal.max_tracking_error > 50.0 * known.max_tracking_error


def test_a_fleet_arm_carries_its_payload_as_a_single_arm_does():
    """Arm 1 of a fleet with a payload, arm 0 without: each steps as the single arm."""
    for payload_model in ("known", "nominal"):
        settings = dataclasses.replace(SETTINGS, payload_model=payload_model)
        initial = [SETTINGS.initial_positions] * 2
        fleet = FleetController(FleetSimulation(NOMINAL, GAINS, settings, initial), LIMITS)
        alone = ArmController(ArmSimulation(NOMINAL, GAINS, settings), LIMITS)
        for arm in (fleet.arms[1], alone):
            arm.set_payload(GRASPED)
            arm.start_goal(goal([0.5, 1.0, 0.15, 0.6]))
        fleet.arms[0].start_goal(goal([0.5, 1.0, 0.15, 0.6]))
        for _ in range(100):
            empty, carrying = fleet.tick(10)
            expected = alone.tick(10)
            assert carrying.payload == GRASPED and empty.payload == NO_PAYLOAD
            np.testing.assert_array_equal(carrying.position, expected.position)
            np.testing.assert_array_equal(carrying.effort, expected.effort)
        assert empty.effort[2] != carrying.effort[2]


def test_a_payload_reuses_the_fleets_compiled_loop():
    loop = CompiledLoop.prepared(NOMINAL, GAINS, "rkam")
    run_arms = _compiled()["_run_arms"]
    compiled = len(run_arms.signatures)
    carrying = NOMINAL.with_payload(HEAVY)
    for models in ((carrying, NOMINAL), (carrying, carrying)):
        loop.run(np.zeros((1, 1, 3, 4)), np.zeros((1, 4)), np.zeros((1, 4)), 1e-3, models)
    assert len(run_arms.signatures) == compiled  # the same types: nothing compiled again


numbers = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.floats(-1.0, 30.0))


@settings(max_examples=300)
@given(mass=numbers, x=numbers, y=numbers, z=numbers, inertia=numbers)
def test_any_payload_is_accepted_within_the_bounds_or_refused_with_a_reason(
    mass, x, y, z, inertia
):
    payload = Payload(mass, (x, y, z), inertia)
    verdict = check_payload(payload, LIMITS_OF_PAYLOAD)
    within = (
        0.0 <= mass <= LIMITS_OF_PAYLOAD.max_mass
        and 0.0 <= inertia <= LIMITS_OF_PAYLOAD.max_inertia
        and math.sqrt(x * x + y * y + z * z) <= LIMITS_OF_PAYLOAD.max_offset
    )  # False for any NaN
    assert verdict.success == within, verdict.reason
    if within:  # what is accepted is a rigid body: its mass matrix is positive definite
        q = random_states(5, seed=6)[0]
        assert (np.linalg.eigvalsh(mass_matrix(NOMINAL.with_payload(payload), q)) > 0.0).all()
    else:
        assert verdict.reason.startswith("payload refused: ")
