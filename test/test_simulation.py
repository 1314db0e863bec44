"""ArmSimulation: stepping, reset, and the blow-up guard that holds the last finite state."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from scara_ros.core.params import ConfigError, config_path, load_params_file
from scara_ros.core.physics.computed_torque import (
    ComputedTorqueGains,
    SingleArmLoop,
    closed_loop_step,
)
from scara_ros.core.physics.dynamics import load_dynamics
from scara_ros.core.physics.integrators import STEPPERS, get_stepper
from scara_ros.core.physics.simulation import ArmSimulation, SimulationSettings, energy
from scara_ros.core.sample import JointSample

pytestmark = pytest.mark.core

VALUES = load_params_file(config_path("simulator.yaml")) | load_params_file(
    config_path("dynamics.yaml")
)
MODEL = load_dynamics()
GAINS = ComputedTorqueGains.from_params(VALUES)


def simulation(**changes) -> ArmSimulation:
    settings = dataclasses.replace(SimulationSettings.from_params(VALUES), **changes)
    return ArmSimulation(MODEL, GAINS, settings)


@pytest.mark.parametrize("integrator", ["rkam", "rkgm1", "rkgm2", "rk4", "euler"])
def test_every_integrator_tracks_a_set_point(integrator):
    sim = simulation(integrator=integrator)
    target = [0.4, 0.9, 0.1, -0.5]
    sim.command(target)
    assert sim.advance(1500) == ""
    q, qd, _ = sim.state
    np.testing.assert_allclose(q, target, atol=1e-3)
    np.testing.assert_allclose(qd, 0.0, atol=1e-2)
    assert sim.time == pytest.approx(1.5)


def test_reset_returns_to_the_initial_state():
    sim = simulation()
    sim.command([0.4, 0.9, 0.1, -0.5])
    sim.advance(200)
    sim.reset()
    q, qd, effort = sim.state
    assert q == list(sim.settings.initial_positions) and qd == [0.0] * 4
    assert effort == [0.0] * 4 and sim.time == 0.0


def test_non_finite_command_stops_integration_and_keeps_the_last_finite_state():
    sim = simulation()
    sim.command([0.2, 0.6, 0.05, 0.0])
    sim.advance(100)
    before = [list(x) for x in sim.state]
    sim.command([math.nan, 0.6, 0.05, 0.0])
    assert "non-finite" in sim.advance(10)
    assert [list(x) for x in sim.state] == before
    assert sim.advance(10) == sim.failure  # stays stopped until reset
    sim.reset()
    assert sim.failure == "" and sim.advance(10) == ""


def test_energy_created_by_an_unstable_step_is_detected():
    """Explicit Euler on the free, frictionless spinning arm creates energy every step."""
    free = dataclasses.replace(MODEL, viscous_friction=(0.0,) * 4, effort_limit=(0.0,) * 4)
    settings = dataclasses.replace(
        SimulationSettings.from_params(VALUES), integrator="euler", dt=0.01
    )
    sim = ArmSimulation(free, GAINS, settings)
    sim.loop.qd = [6.0, -6.0, 0.0, 0.0]
    start_energy = energy(free, sim.loop.q, sim.loop.qd)
    reasons = [sim.advance(10) for _ in range(100)]
    failure = next(r for r in reasons if r)
    assert "energy grew" in failure and "tolerance" in failure
    assert np.isfinite(sim.state[0]).all()
    assert energy(free, sim.loop.q, sim.loop.qd) <= start_energy + settings.energy_tolerance * 2


def test_rkam_conserves_the_energy_of_the_same_free_arm():
    free = dataclasses.replace(MODEL, viscous_friction=(0.0,) * 4, effort_limit=(0.0,) * 4)
    sim = ArmSimulation(free, GAINS, SimulationSettings.from_params(VALUES))
    sim.loop.qd = [6.0, -6.0, 0.0, 0.0]
    start_energy = energy(free, sim.loop.q, sim.loop.qd)
    assert all(sim.advance(10) == "" for _ in range(100))
    assert energy(free, sim.loop.q, sim.loop.qd) == pytest.approx(start_energy, rel=1e-6)


def array_loop(integrator: str, start, target, steps: int, dt: float):
    """The numpy reference: :func:`closed_loop_step` of one arm; state, torque and work."""
    stepper = get_stepper(integrator)
    reference = JointSample(np.array(target), np.full(4, 0.1), np.zeros(4))
    q, qd, torque, work = np.array(start), np.zeros(4), np.zeros(4), 0.0
    for _ in range(steps):
        q1, qd, torque = closed_loop_step(MODEL, GAINS, reference, q, qd, dt, stepper)
        work += float(torque @ (q1 - q))
        q = q1
    return q, qd, torque, work


@pytest.mark.parametrize("integrator", list(STEPPERS))
def test_the_float_loop_runs_like_numpy_and_counts_the_same_work(integrator):
    start, target = [0.1, 0.4, 0.02, -0.3], [0.5, 1.1, 0.2, 0.4]
    floats = SingleArmLoop(MODEL, GAINS, start, integrator=integrator)
    floats.command(target, [0.1] * 4, [0.0] * 4)
    work = floats.run(200, 1e-3)
    q, qd, torque, array_work = array_loop(integrator, start, target, 200, 1e-3)
    assert work == pytest.approx(array_work, rel=1e-12)
    for got, expected in ((floats.q, q), (floats.qd, qd), (floats.torque, torque)):
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12)
    gain = energy(MODEL, floats.q, floats.qd) - energy(MODEL, start, [0.0] * 4)
    assert 0.0 < gain < work  # friction takes its share of the actuators' work


@pytest.mark.parametrize(
    ("name", "value", "message"),
    [
        ("dt", 0.5, "dt = 0.5 is above its maximum"),
        ("dt", 0.0, "dt = 0.0 is below its minimum"),
        ("integrator", "leapfrog", "integrator"),
        ("initial_positions", [0.0, 0.0], "initial_positions"),
    ],
)
def test_bad_settings_are_refused(name, value, message):
    with pytest.raises(ConfigError, match=message):
        SimulationSettings.from_params(VALUES | {name: value})


def test_a_reference_sampled_every_step_is_tracked():
    """A smooth reference (position, rate, acceleration) is followed to the controller's
    accuracy: computed torque with the exact model leaves only the stepping error."""
    sim = simulation()
    start = np.array(sim.settings.initial_positions)
    amplitude = np.array([0.3, -0.2, 0.05, 0.5])
    omega = 2.0

    def reference(t: float):
        phase = omega * t
        return (
            start + amplitude * np.sin(phase),
            amplitude * omega * np.cos(phase),
            -amplitude * omega**2 * np.sin(phase),
        )

    assert sim.advance(1000, reference) == ""
    np.testing.assert_allclose(sim.state[0], reference(1.0)[0], atol=2e-3)


@pytest.mark.parametrize("integrator", ["rkam", "rk4"])
def test_a_held_arm_at_its_fixed_point_skips_steps_with_the_same_result(integrator):
    held, direct = simulation(integrator=integrator), simulation(integrator=integrator)
    target = [0.3, 0.9, 0.1, -0.4]
    held.command(target)
    direct.command(target)
    batches = 300  # 3 s: settled to the last bit
    for _ in range(batches):
        held.advance(10)
    assert held.at_fixed_point == 10
    direct.loop.run(10 * batches, direct.settings.dt)
    assert held.state == direct.state  # exact: the same float code from a state it keeps
    assert held.time == pytest.approx(batches * 10 * held.settings.dt)
    held.command([0.3, 0.9, 0.2, -0.4])  # a new reference: stepping again
    held.advance(10)
    assert held.at_fixed_point == 0 and held.state[0][2] != 0.1
