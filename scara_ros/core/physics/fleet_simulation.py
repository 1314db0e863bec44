"""Many simulated AdeptThrees of one model, stepped together by one batched closed loop.

A :class:`FleetSimulation` holds the joint states of N arms as (N, 4) arrays and advances
every arm that moves with one call of a :class:`CompiledLoop` per tick (all its steps): the
single arm's closed loop (:class:`ArmSimulation`'s), compiled, so each arm's states are the
single arm's to the bit; the same energy guard (:mod:`simulation`'s functions), applied to
each arm alone: an arm that blows up stops, holds its last finite state and reports why; the
others go on. Each arm has a :class:`FleetArm` view with what an owner needs of a simulated
arm (``SimulatedArm`` in :mod:`scara_ros.core.owner.arm_controller`, which
:class:`ArmSimulation` has too), so one ``ArmController`` per arm drives it unchanged.

A tick has two phases: inside :meth:`FleetSimulation.batch`, each arm's ``advance`` only
samples its reference for the coming steps; leaving it integrates them all at once.
Outside, ``advance`` steps that one arm alone (a paused arm's ``step`` command).

Each arm may carry a payload of its own: the arms of one model (the nominal one, or each
payload's) are integrated by one call, the compiled loop given that model.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager

import numpy as np

from scara_ros.core.arrays import columns, cos_sin
from scara_ros.core.params import ConfigError
from scara_ros.core.physics.compiled_loop import CompiledLoop
from scara_ros.core.physics.computed_torque import ComputedTorqueGains
from scara_ros.core.physics.dynamics import ScaraDynamics
from scara_ros.core.physics.payload import NO_PAYLOAD, Payload
from scara_ros.core.physics.simulation import (
    Reference,
    SimulationSettings,
    blow_up_reason,
    check_same_step,
    energy,
    fault_reason,
    holds_fixed_point,
)


class FleetSimulation:
    """N arms of one ``model`` under computed-torque control, stepped together.

    ``initial_positions`` (N, 4) (rad, rad, m, rad): where each arm starts and resets to;
    ``models[i]`` is arm i's model, ``model`` with its ``payloads[i]``.
    """

    def __init__(
        self,
        model: ScaraDynamics,
        gains: ComputedTorqueGains,
        settings: SimulationSettings,
        initial_positions: Sequence[Sequence[float]],
    ) -> None:
        initial = np.array(initial_positions, dtype=float)
        if initial.ndim != 2 or initial.shape[1] != 4 or not np.isfinite(initial).all():
            raise ConfigError(f"initial positions have shape {initial.shape}, expected (N, 4)")
        self.model, self.gains, self.settings = model, gains, settings
        self.loop = CompiledLoop.prepared(model, gains, settings.integrator)
        self.initial = initial
        count = len(initial)
        self.q, self.qd, self.torque = initial.copy(), np.zeros((count, 4)), np.zeros((count, 4))
        self.commanded = np.stack([initial, np.zeros((count, 4)), np.zeros((count, 4))])
        self.time = np.zeros(count)
        self.payloads, self.models = [NO_PAYLOAD] * count, [model] * count
        self.failure = [""] * count
        self.at_fixed_point = np.zeros(count, dtype=int)
        self._batching = False
        self._scheduled: dict[int, tuple[int, np.ndarray | None]] = {}
        self.arms = [FleetArm(self, index) for index in range(count)]

    def __len__(self) -> int:
        return len(self.initial)

    @contextmanager
    def batch(self) -> Iterator[None]:
        """Inside, arms schedule their steps; on leaving, all are integrated together."""
        self._batching, self._scheduled = True, {}
        try:
            yield
        finally:
            self._batching = False
            scheduled, self._scheduled = self._scheduled, {}
            self._integrate(scheduled)

    def reset(self, arm: int) -> None:
        """Arm ``arm`` back to its initial positions at rest, holding them, with no payload,
        time 0, running."""
        self.set_payload(arm, NO_PAYLOAD)
        self.q[arm], self.qd[arm], self.torque[arm] = self.initial[arm], 0.0, 0.0
        self.commanded[0, arm], self.commanded[1:, arm] = self.initial[arm], 0.0
        self.time[arm], self.failure[arm], self.at_fixed_point[arm] = 0.0, "", 0

    def reconfigure(self, gains: ComputedTorqueGains, settings: SimulationSettings) -> None:
        """Use ``gains`` and ``settings`` (the same ``dt``) for every arm from the next step."""
        check_same_step(self.settings, settings)
        self.loop = CompiledLoop.prepared(self.model, gains, settings.integrator)
        self.gains, self.settings = gains, settings
        self.at_fixed_point[:] = 0

    def set_payload(self, arm: int, payload: Payload) -> None:
        """Arm ``arm`` carries ``payload`` (checked) from its next step on; its state goes on."""
        self.payloads[arm], self.models[arm] = payload, self.model.with_payload(payload)
        self.at_fixed_point[arm] = 0

    def prepare(self, integrator: str) -> None:
        """Compile the loop for ``integrator`` now (seconds the first time in a process):
        from another thread before a :meth:`reconfigure`, which then does not stall."""
        CompiledLoop.prepared(self.model, self.gains, integrator)

    def pass_time(self, arms: list[int], steps: int) -> None:
        """Advance the time of ``arms``, each holding a fixed point of ``steps`` steps (see
        :meth:`schedule`), by ``steps`` steps."""
        self.time[arms] += steps * self.settings.dt

    def schedule(self, arm: int, steps: int, reference: Reference | None) -> None:
        """Step ``arm`` ``steps`` times tracking ``reference`` (sampled now, at the start of
        each step) or holding its last command: in this batch, or at once outside one."""
        if self.failure[arm]:
            return
        if holds_fixed_point(reference, self.at_fixed_point[arm], steps):
            self.time[arm] += steps * self.settings.dt  # the held arm would not change
            return
        try:
            samples = None if reference is None else self._sampled(arm, steps, reference)
        except Exception as error:  # any fault stops the arm, with its reason
            self.failure[arm] = fault_reason(self.time[arm], error)
            return
        self._scheduled[arm] = (steps, samples)
        if not self._batching:
            scheduled, self._scheduled = self._scheduled, {}
            self._integrate(scheduled)

    @staticmethod
    def _energy(model: ScaraDynamics, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """(n,) kinetic plus potential energy of arms of ``model`` at ``q``, ``qd`` (n, 4) (J)."""
        return energy(model, columns(q), columns(qd), cos_sin)

    def _sampled(self, arm: int, steps: int, reference: Reference) -> np.ndarray:
        """(steps, 3, 4) reference positions, rates and accelerations at each step start."""
        start, dt = self.time[arm], self.settings.dt
        return np.array([reference(start + step * dt) for step in range(steps)], dtype=float)

    def _integrate(self, scheduled: dict[int, tuple[int, np.ndarray | None]]) -> None:
        """Step the scheduled arms together, as many steps as each asked for, those of one
        model at once."""
        groups: dict[tuple[int, int], list[int]] = {}
        for arm, (steps, _) in scheduled.items():
            groups.setdefault((steps, id(self.models[arm])), []).append(arm)
        for (steps, _), arms in groups.items():
            samples = [scheduled[arm][1] for arm in arms]
            self._step_together(np.array(arms), steps, samples, self.models[arms[0]])

    def _step_together(
        self, arms: np.ndarray, steps: int, samples: list, model: ScaraDynamics
    ) -> None:
        """Integrate ``arms`` (of ``model``) ``steps`` steps in one batch, then guard each
        arm alone."""
        held = self.commanded[:, arms].transpose(1, 0, 2)  # (n, 3, 4)
        references = np.stack(
            [held[i][None].repeat(steps, 0) if s is None else s for i, s in enumerate(samples)],
            axis=1,
        )  # (steps, n, 3, 4)
        q0, qd0 = self.q[arms], self.qd[arms]
        models = model, self.settings.control_model(self.model, model)
        with np.errstate(all="ignore"):  # a blow-up is caught below, per arm
            q, qd, torque, work = self.loop.run(references, q0, qd0, self.settings.dt, models)
            gain = self._energy(model, q, qd) - self._energy(model, q0, qd0) - work
        for i, arm in enumerate(arms.tolist()):
            reason = blow_up_reason(
                self.time[arm], q[i].tolist(), qd[i].tolist(), gain[i].item, self.settings
            )
            if reason:
                self.failure[arm] = reason
                continue
            unchanged = samples[i] is None and (q[i] == q0[i]).all() and (qd[i] == qd0[i]).all()
            self.at_fixed_point[arm] = steps if unchanged else 0
            self.q[arm], self.qd[arm], self.torque[arm] = q[i], qd[i], torque[i]
            if samples[i] is not None:
                self.commanded[:, arm] = samples[i][-1]
            self.time[arm] += steps * self.settings.dt


class FleetArm:
    """One arm of a :class:`FleetSimulation`, a ``SimulatedArm`` as :class:`ArmSimulation` is."""

    def __init__(self, fleet: FleetSimulation, index: int) -> None:
        self.fleet, self.index = fleet, index

    @property
    def settings(self) -> SimulationSettings:
        return self.fleet.settings

    @property
    def time(self) -> float:
        """Simulated time of this arm (s)."""
        return float(self.fleet.time[self.index])

    @property
    def at_fixed_point(self) -> int:
        """Steps of a batch that leave this held arm as it is (0: unknown)."""
        return int(self.fleet.at_fixed_point[self.index])

    @property
    def failure(self) -> str:
        """Why the arm stopped, or '' while it runs."""
        return self.fleet.failure[self.index]

    @failure.setter
    def failure(self, reason: str) -> None:
        self.fleet.failure[self.index] = reason

    @property
    def state(self) -> tuple[list[float], list[float], list[float]]:
        """Positions, velocities and efforts (N m, N m, N, N m) of joint1..joint4."""
        fleet, i = self.fleet, self.index
        return fleet.q[i].tolist(), fleet.qd[i].tolist(), fleet.torque[i].tolist()

    @property
    def payload(self) -> Payload:
        """What this arm carries."""
        return self.fleet.payloads[self.index]

    def set_payload(self, payload: Payload) -> None:
        self.fleet.set_payload(self.index, payload)

    def reset(self) -> None:
        self.fleet.reset(self.index)

    def reconfigure(self, gains: ComputedTorqueGains, settings: SimulationSettings) -> None:
        self.fleet.reconfigure(gains, settings)

    def command(
        self,
        position: Sequence[float],
        velocity: Sequence[float] = (0.0,) * 4,
        acceleration: Sequence[float] = (0.0,) * 4,
    ) -> None:
        """Track this reference (rad, rad, m, rad; per s; per s^2) from now on."""
        self.fleet.commanded[:, self.index] = (position, velocity, acceleration)
        self.fleet.at_fixed_point[self.index] = 0

    def advance(self, steps: int, reference: Reference | None = None) -> str:
        """Step ``steps`` times (see :meth:`FleetSimulation.schedule`); '' or why the arm
        stopped (known at once outside a batch)."""
        self.fleet.schedule(self.index, steps, reference)
        return self.failure
