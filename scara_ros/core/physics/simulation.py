"""One simulated AdeptThree under computed-torque control, guarded against numerical blow-up.

The arm is stepped at a fixed ``dt`` by a named integrator. After every batch of steps the
energy balance is checked: the arm's energy may grow by no more than the work the actuators
did (friction only removes energy), within a tolerance. A non-finite state, a violated
balance or an error raised while stepping (by the reference, say) stops the integration; the
simulation then holds its last finite state and reports why, so no NaN ever leaves it and
no fault goes unreported.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from scara_ros.core.arrays import Scalar
from scara_ros.core.params import ConfigError, ParamSpec, check_params
from scara_ros.core.physics.computed_torque import (
    CONTROL_PARAMS,
    ZERO,
    ComputedTorqueGains,
    SingleArmLoop,
)
from scara_ros.core.physics.dynamics import (
    CosSin,
    ScaraDynamics,
    float_cos_sin,
    kinetic_energy_terms,
)
from scara_ros.core.physics.integrators import STEPPERS, get_stepper
from scara_ros.core.physics.payload import NO_PAYLOAD, Payload, PayloadLimits

SIMULATION_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("dt", "physics step (s)", minimum=1e-5, maximum=0.01, read_only=True),
    ParamSpec("integrator", "stepper of the arm dynamics", kind=str, choices=tuple(STEPPERS)),
    ParamSpec("initial_positions", "joint positions at start and reset (rad, rad, m, rad)", list),
    ParamSpec(
        "energy_tolerance",
        "energy gain beyond the actuators' work that counts as numerical blow-up (J)",
        minimum=0.0,
    ),
)


_PAYLOAD_MODEL = next(spec for spec in CONTROL_PARAMS if spec.name == "control.payload_model")


@dataclass(frozen=True)
class SimulationSettings:
    """Step ``dt`` (s), integrator name, initial joint positions, blow-up tolerance (J), the
    controller's payload model (``control.payload_model``) and the payload's bounds."""

    dt: float
    integrator: str
    initial_positions: tuple[float, ...]
    energy_tolerance: float
    payload_limits: PayloadLimits
    payload_model: str = "known"

    @classmethod
    def from_params(cls, values: Mapping[str, Any]) -> SimulationSettings:
        """From SIMULATION_PARAMS, PAYLOAD_PARAMS and ``control.payload_model``."""
        checked = check_params(SIMULATION_PARAMS, values)
        get_stepper(checked["integrator"])
        initial = tuple(float(x) for x in checked["initial_positions"])
        if len(initial) != 4 or not np.isfinite(initial).all():
            raise ConfigError(f"initial_positions = {list(initial)} must be 4 finite numbers")
        return cls(
            checked["dt"],
            checked["integrator"],
            initial,
            checked["energy_tolerance"],
            PayloadLimits.from_params(values),
            check_params((_PAYLOAD_MODEL,), values)[_PAYLOAD_MODEL.name],
        )

    def control_model(self, nominal: ScaraDynamics, model: ScaraDynamics) -> ScaraDynamics:
        """The law's model of an arm ``model`` whose nominal is ``nominal``."""
        return model if self.payload_model == "known" else nominal


Reference = Callable[[float], tuple[Sequence[float], Sequence[float], Sequence[float]]]


class ArmLoop(Protocol):
    """Joint state ``q``, ``qd`` and last torque ``torque`` (lists of 4), a reference (the
    last ``command``, as ``commanded``), and ``run``: closed-loop steps that return the work
    the actuators did (J)."""

    q: list[float]
    qd: list[float]
    torque: list[float]
    commanded: tuple[Sequence[float], Sequence[float], Sequence[float]]

    def command(
        self, position: Sequence[float], velocity: Sequence[float], acceleration: Sequence[float]
    ) -> None: ...

    def run(self, steps: int, dt: float) -> float: ...


def make_loop(
    model: ScaraDynamics,
    gains: ComputedTorqueGains,
    integrator: str,
    q: Sequence[float],
    qd: Sequence[float] = ZERO,
    control: ScaraDynamics | None = None,
) -> ArmLoop:
    """The fastest loop for ``integrator``: one arm in Python floats (the law on
    ``control``'s model, None: the arm's)."""
    return SingleArmLoop(model, gains, q, qd, integrator, control)


def energy(
    model: ScaraDynamics,
    q: Sequence[Scalar],
    qd: Sequence[Scalar],
    cos_sin: CosSin = float_cos_sin,
) -> Scalar:
    """Kinetic plus potential energy (J) of one arm (lists of 4 floats), or, with the arrays'
    ``cos_sin``, of many arms from their joint components (arrays (n,) each)."""
    kinetic = kinetic_energy_terms(model.inertia_terms(cos_sin, q), qd)
    return kinetic + model.potential_energy_terms(cos_sin, q)


class ArmSimulation:
    """The arm, its simulated time (s), and the reason it stopped ('' while running).

    ``nominal`` is the arm as configured, ``model`` the one simulated: the nominal arm with
    the attached ``payload``.
    """

    def __init__(
        self, model: ScaraDynamics, gains: ComputedTorqueGains, settings: SimulationSettings
    ) -> None:
        self.nominal, self.gains, self.settings = model, gains, settings
        self.reset()

    def reset(self) -> None:
        """Back to the initial positions at rest, holding them, with no payload, at time 0,
        running."""
        self.model, self.payload = self.nominal, NO_PAYLOAD
        self.loop = self._loop(self.settings.initial_positions, ZERO)
        self.time = 0.0
        self.failure = ""
        self.at_fixed_point = 0  # steps of a batch that leaves the held arm as it is

    def reconfigure(self, gains: ComputedTorqueGains, settings: SimulationSettings) -> None:
        """Use ``gains`` and ``settings`` (the same ``dt``) from the next step on; the state,
        the reference and the time go on."""
        check_same_step(self.settings, settings)
        self.gains, self.settings = gains, settings
        self._carry_on()

    def set_payload(self, payload: Payload) -> None:
        """Carry ``payload`` (checked) from the next step on, as a grasp would: the joint
        state goes on, the rigid body changes."""
        self.model, self.payload = self.nominal.with_payload(payload), payload
        self._carry_on()

    def _loop(self, q: Sequence[float], qd: Sequence[float]) -> ArmLoop:
        settings = self.settings
        control = settings.control_model(self.nominal, self.model)
        return make_loop(self.model, self.gains, settings.integrator, q, qd, control)

    def _carry_on(self) -> None:
        """A new loop of the current model and settings from the state the last one left."""
        loop = self.loop
        self.loop = self._loop(loop.q, loop.qd)
        self.loop.torque = loop.torque
        self.loop.command(*loop.commanded)
        self.at_fixed_point = 0

    def command(
        self,
        position: Sequence[float],
        velocity: Sequence[float] = (0.0,) * 4,
        acceleration: Sequence[float] = (0.0,) * 4,
    ) -> None:
        """Track this reference (rad, rad, m, rad; per s; per s^2) from now on."""
        self.loop.command(position, velocity, acceleration)
        self.at_fixed_point = 0

    @property
    def state(self) -> tuple[list[float], list[float], list[float]]:
        """Positions, velocities and efforts (N m, N m, N, N m) of joint1..joint4."""
        return self.loop.q, self.loop.qd, self.loop.torque

    def advance(self, steps: int, reference: Reference | None = None) -> str:
        """Integrate ``steps`` steps of ``dt``; return '' or why integration stopped.

        ``reference(t)``, if given, is the (position, velocity, acceleration) to track at
        simulated time t, sampled at the start of every step; otherwise the last command holds.
        A held arm whose last batch of as many steps left its state unchanged to the bit is
        at a fixed point of that batch: the same batch would give the same state again, so
        only time advances (an idle simulator then costs almost nothing).
        """
        if self.failure:
            return self.failure
        if holds_fixed_point(reference, self.at_fixed_point, steps):
            self.time += steps * self.settings.dt
            return ""
        loop = self.loop
        start = loop.q, loop.qd, loop.torque
        energy0 = energy(self.model, loop.q, loop.qd)
        try:
            work = self._run(steps, reference)
        except Exception as error:  # any fault stops the arm, with its reason
            self.failure = fault_reason(self.time, error)
        else:
            self.failure = blow_up_reason(
                self.time,
                loop.q,
                loop.qd,
                lambda: energy(self.model, loop.q, loop.qd) - energy0 - work,
                self.settings,
            )
        if self.failure:
            loop.q, loop.qd, loop.torque = start
        else:
            self.time += steps * self.settings.dt
        unchanged = reference is None and (loop.q, loop.qd) == start[:2]
        self.at_fixed_point = steps if unchanged else 0
        return self.failure

    def _run(self, steps: int, reference: Reference | None) -> float:
        """Step ``steps`` times; the work the actuators did (J)."""
        loop, dt = self.loop, self.settings.dt
        if reference is None:
            return loop.run(steps, dt)  # each step's torque is held: its work is torque . dq
        work = 0.0
        for step in range(steps):
            loop.command(*reference(self.time + step * dt))
            work += loop.run(1, dt)
        return work


# --- the guard, the same for one arm and for each arm of a fleet ---------------------------


def check_same_step(settings: SimulationSettings, new: SimulationSettings) -> None:
    """Raise ConfigError unless ``new`` keeps the ``dt`` of ``settings``."""
    if new.dt != settings.dt:
        raise ConfigError(f"dt = {new.dt} s: the step cannot change while running")


def holds_fixed_point(reference: Reference | None, at_fixed_point: int, steps: int) -> bool:
    """True if ``steps`` steps would leave a held arm (no ``reference``) as it is: its last
    batch of as many steps did (``at_fixed_point``), so only its time need advance."""
    return reference is None and at_fixed_point == steps


def fault_reason(time: float, error: Exception) -> str:
    """Why an arm stopped when ``error`` was raised while stepping it at ``time`` (s)."""
    return f"fault at t = {time:.3f} s: {type(error).__name__}: {error}"


def blow_up_reason(
    time: float,
    q: Sequence[float],
    qd: Sequence[float],
    energy_gain: Callable[[], float],
    settings: SimulationSettings,
) -> str:
    """'' unless the state reached from ``time`` (s) is not finite or, if it is, the arm's
    energy grew (``energy_gain()``, J, beyond the actuators' work) more than the tolerance:
    then why."""
    if not all(map(math.isfinite, [*q, *qd])):
        return f"numerical blow-up at t = {time:.3f} s: non-finite joint state"
    gain = energy_gain()
    if gain > settings.energy_tolerance:
        return (
            f"numerical blow-up at t = {time:.3f} s: energy grew {gain:.3g} J beyond"
            f" the actuators' work (tolerance {settings.energy_tolerance} J)"
        )
    return ""
