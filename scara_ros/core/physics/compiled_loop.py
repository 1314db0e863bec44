"""The single arm's float closed loop, compiled by numba, run over a fleet's arms in one call.

numpy pays its per-call cost (about 1 us) for each of the few hundred array operations of a
batched step, whatever the number of arms: below 1 000 arms that overhead is the step's
cost. Here the float path of :mod:`scara_ros.core.physics.computed_torque` (the one a single
arm runs, in Python floats) is compiled as it is: each of its functions is cloned into one
namespace in which the functions it calls are their compiled versions, and its models, gains
and formulas are handed over as named tuples of their constants. So each arm of a fleet steps
by the very code of the single arm, to the bit (IEEE arithmetic, no fast-math, the same
libm), in a loop compiled once per process (numba caches nothing for cloned functions).
"""

from __future__ import annotations

import types
from collections import namedtuple
from collections.abc import Callable
from dataclasses import fields, is_dataclass
from functools import cache, lru_cache
from typing import Any

import numba
import numpy as np

from scara_ros.core.physics import computed_torque, dynamics
from scara_ros.core.physics.computed_torque import ComputedTorqueGains
from scara_ros.core.physics.dynamics import ScaraDynamics
from scara_ros.core.physics.integrators import RKAM, RKGM1, RKGM2, get_stepper

_FLOAT_PATH = (
    dynamics.float_cos_sin,
    dynamics.two_link_dynamics_terms,
    dynamics._two_link_inertia,
    dynamics.scara_dynamics_terms,
    dynamics.offset_terms,
    dynamics.scara_acceleration_terms,
    dynamics.solve_scara,
    dynamics._solve_block,
    dynamics.apply_scara,
    dynamics._apply_block,
    computed_torque.torque_terms,
    computed_torque.servo_accelerations,
    computed_torque._saturated,
    computed_torque._clipped,
    computed_torque.held_torque_work,
    computed_torque.float_closed_loop_step,
    computed_torque._stage,
    computed_torque._geometric_mean,
    computed_torque._rk4_stage,
    computed_torque._rk4_mean,
    *computed_torque.FLOAT_STEPS.values(),
    computed_torque.geometric_held_torque,
)


def constants(value: Any, **derived: Any) -> Any:
    """A dataclass instance as a named tuple of its fields (numba reads those), numbers as
    floats; nested dataclasses too; ``derived`` values (constants already) added or put in
    place of fields."""
    if is_dataclass(value):
        values = {
            field.name: constants(getattr(value, field.name))
            for field in fields(value)
            if field.name not in derived
        }
        values.update(derived)
        return _tuple_type(type(value).__name__, tuple(values))(**values)
    if isinstance(value, tuple):
        return tuple(constants(element) for element in value)
    is_number = isinstance(value, int | float) and not isinstance(value, bool)
    return float(value) if is_number else value


@cache
def _tuple_type(name: str, field_names: tuple[str, ...]) -> type:
    """One named tuple type per name and fields: numba compiles once per type."""
    return namedtuple(name, field_names)


_ARM_PROPERTIES = ("inertia_constants", "gravity_moments", "in_plane_gravity")


@lru_cache(maxsize=256)  # bounded: each payload set makes a model
def _model(model: ScaraDynamics) -> Any:
    """The model's constants, with those its arm's dynamics read (cached properties)."""
    arm = model.arm
    derived = {name: constants(getattr(arm, name)) for name in _ARM_PROPERTIES}
    return constants(model, arm=constants(arm, **derived))


@cache
def _compiled() -> dict[str, Callable[..., Any]]:
    """The float path's functions compiled, by name, with :func:`_run_arms`."""
    namespace: dict[str, Any] = {**vars(dynamics), **vars(computed_torque)}
    formulas = {"RKAM": constants(RKAM), "RKGM1": constants(RKGM1), "RKGM2": constants(RKGM2)}
    namespace.update(formulas)
    functions = (*_FLOAT_PATH, _run_arms)
    for function in functions:  # the merged namespace must not shadow what any one uses
        own = function.__globals__
        for name in function.__code__.co_names:
            if name in own and name not in formulas and namespace[name] is not own[name]:
                raise RuntimeError(f"{function.__name__}: {name} differs in the namespace")
    for function in functions:
        clone = types.FunctionType(
            function.__code__, namespace, function.__name__, function.__defaults__
        )
        namespace[function.__name__] = numba.njit(error_model="numpy")(clone)
    return namespace


def _run_arms(model, control, known, gains, step, references, q, qd, dt, torque, work):
    """Step arm i of q, qd (n, 4) len(references) times, with references[s, i] (positions,
    rates, accelerations) at step s, in place, the law on ``control``'s model (``known``: it
    is ``model``); its last torque and the work done out."""
    for i in range(q.shape[0]):
        x = (q[i, 0], q[i, 1], q[i, 2], q[i, 3])
        v = (qd[i, 0], qd[i, 1], qd[i, 2], qd[i, 3])
        done = 0.0
        for s in range(references.shape[0]):
            r = references[s, i]
            reference = (
                (r[0, 0], r[0, 1], r[0, 2], r[0, 3]),
                (r[1, 0], r[1, 1], r[1, 2], r[1, 3]),
                (r[2, 0], r[2, 1], r[2, 2], r[2, 3]),
            )
            x1, v, held = float_closed_loop_step(  # noqa: F821
                model, control, known, gains, step, reference, x, v, dt
            )
            done += held_torque_work(held, x, x1)  # noqa: F821
            x = x1
        for joint in range(4):
            q[i, joint], qd[i, joint], torque[i, joint] = x[joint], v[joint], held[joint]
        work[i] = done


class CompiledLoop:
    """The closed loop of ``model`` under ``gains`` with ``integrator`` (a name of
    :data:`scara_ros.core.physics.computed_torque.FLOAT_STEPS`), compiled, for batches of
    arms (of ``model``, or of another model of the same arm given to :meth:`run`)."""

    def __init__(self, model: ScaraDynamics, gains: ComputedTorqueGains, integrator: str) -> None:
        get_stepper(integrator)  # ConfigError for an unknown name
        functions = _compiled()
        self.model, self._gains = model, constants(gains)
        self._step = functions[computed_torque.FLOAT_STEPS[integrator].__name__]
        self._run = functions["_run_arms"]

    @classmethod
    def prepared(
        cls, model: ScaraDynamics, gains: ComputedTorqueGains, integrator: str
    ) -> CompiledLoop:
        """The loop, compiled now: seconds the first time per integrator in a process."""
        loop = cls(model, gains, integrator)
        loop.run(np.zeros((1, 1, 3, 4)), np.zeros((1, 4)), np.zeros((1, 4)), 1e-3)
        return loop

    def run(
        self,
        references: np.ndarray,
        q: np.ndarray,
        qd: np.ndarray,
        dt: float,
        models: tuple[ScaraDynamics, ScaraDynamics] | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Step arms q, qd (n, 4) once per reference of ``references`` (steps, n, 3, 4) of
        ``dt`` s: their new q, qd, the torque of the last step and each arm's work (J).
        ``models``: the arms' model and the law's (None: the loop's model for both)."""
        plant, law = (self.model, self.model) if models is None else models
        q, qd = np.array(q, dtype=float), np.array(qd, dtype=float)
        torque, work = np.zeros_like(q), np.zeros(len(q))
        references = np.ascontiguousarray(references, dtype=float)
        arguments = (_model(plant), _model(law), law is plant, self._gains, self._step)
        self._run(*arguments, references, q, qd, dt, torque, work)
        return q, qd, torque, work
