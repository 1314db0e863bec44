"""Computed-torque control of the AdeptThree simulator model, and its closed loop.

    tau = sat( M(q) (qdd_ref + Kd (qd_ref - qd) + Kp (q_ref - q)) + bias(q, qd) )

With the model exact and no saturation every joint error e = q_ref - q obeys
e'' + Kd e' + Kp e = 0; Kp = omega^2, Kd = 2 zeta omega from a natural frequency omega (rad/s)
and a damping ratio zeta per joint. ``sat`` clips each joint to +- its effort limit. The
reference (q_ref, qd_ref, qdd_ref) is a :class:`JointSample`, so a trajectory generator can
feed it; :meth:`JointSample.at_rest` (zero rate and acceleration) holds a position.

The controller's model may differ from the arm's: ``control.payload_model`` says whether it
includes an attached payload (``known``: the arm's own model) or keeps the nominal arm
(``nominal``), so the law then runs with a model error. The loop holds the torque over each
control step (zero-order hold) and steps the arm with a chosen stepper;
:class:`SingleArmLoop` is the same loop for one arm in Python floats, the code a fleet runs
compiled (:mod:`scara_ros.core.physics.compiled_loop`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from scara_ros.core.arrays import Scalar, columns, stacked
from scara_ros.core.params import ParamSpec, read_params
from scara_ros.core.physics.dynamics import (
    CosSin,
    ScaraDynamics,
    Terms,
    acceleration_terms,
    apply_scara,
    array_cos_sin,
    float_cos_sin,
    joint_last,
    joint_major,
    scara_acceleration_terms,
    scara_dynamics_terms,
    solve_dynamics,
    solve_scara,
)
from scara_ros.core.physics.integrators import (
    RKAM,
    RKGM1,
    RKGM2,
    ParallelTwoStage,
    Stepper,
    get_stepper,
)
from scara_ros.core.sample import JointSample

PAYLOAD_MODELS = ("known", "nominal")
CONTROL_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec(
        "control.natural_frequency",
        "closed-loop natural frequency per joint (rad/s)",
        list,
        0.0,
        1e3,
    ),
    ParamSpec("control.damping_ratio", "closed-loop damping ratio per joint (1)", list, 0.0, 10.0),
    ParamSpec(
        "control.payload_model",
        "the controller's model of an attached payload: known (the arm's) or nominal (none)",
        kind=str,
        choices=PAYLOAD_MODELS,
    ),
)
_VECTOR_SIZES = {"natural_frequency": 4, "damping_ratio": 4}
ZERO = (0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class ComputedTorqueGains:
    """Per-joint gains of e'' + Kd e' + Kp e = 0: ``kp`` in 1/s^2, ``kd`` in 1/s."""

    kp: tuple[float, ...]
    kd: tuple[float, ...]

    @classmethod
    def from_natural_frequency(
        cls, natural_frequency: Sequence[float], damping_ratio: Sequence[float]
    ) -> ComputedTorqueGains:
        """Kp = omega^2, Kd = 2 zeta omega (omega in rad/s, zeta dimensionless)."""
        pairs = list(zip(natural_frequency, damping_ratio, strict=True))
        return cls(tuple(w * w for w, _ in pairs), tuple(2.0 * z * w for w, z in pairs))

    @classmethod
    def from_params(cls, values: Mapping[str, Any]) -> ComputedTorqueGains:
        """From ``control.*`` parameters (CONTROL_PARAMS); ConfigError if one is bad."""
        params = read_params(CONTROL_PARAMS, values, _VECTOR_SIZES)
        return cls.from_natural_frequency(params["natural_frequency"], params["damping_ratio"])


def torque_terms(
    model: ScaraDynamics,
    gains: ComputedTorqueGains,
    cos_sin: CosSin,
    reference: Sequence[Sequence[Scalar]],
    q: Sequence[Scalar],
    qd: Sequence[Scalar],
) -> tuple[Terms, Terms, Terms]:
    """Inertia and bias terms at (q, qd) and the computed torque before saturation, per
    joint component (floats or arrays); ``reference`` is (positions, rates, accelerations)
    per joint, as :meth:`JointSample.components`."""
    inertia, bias = scara_dynamics_terms(model, cos_sin, q, qd)
    command = servo_accelerations(gains, reference, q, qd)
    return inertia, bias, apply_scara(inertia, bias, command)


def servo_accelerations(
    gains: ComputedTorqueGains,
    reference: Sequence[Sequence[Scalar]],
    q: Sequence[Scalar],
    qd: Sequence[Scalar],
) -> Terms:
    """qdd_ref + Kd (qd_ref - qd) + Kp (q_ref - q) per joint (floats or arrays)."""
    (p, v, a), kp, kd = reference, gains.kp, gains.kd
    return (
        a[0] + kd[0] * (v[0] - qd[0]) + kp[0] * (p[0] - q[0]),
        a[1] + kd[1] * (v[1] - qd[1]) + kp[1] * (p[1] - q[1]),
        a[2] + kd[2] * (v[2] - qd[2]) + kp[2] * (p[2] - q[2]),
        a[3] + kd[3] * (v[3] - qd[3]) + kp[3] * (p[3] - q[3]),
    )


def computed_torque(
    model: ScaraDynamics, gains: ComputedTorqueGains, reference: JointSample, q: Any, qd: Any
) -> np.ndarray:
    """(..., 4) saturated computed torque (N m, N m, N, N m) at joint state ``q``, ``qd``."""
    return stacked(_saturated_torque(model, model, gains, reference, columns(q), columns(qd))[0])


def _saturated_torque(
    model: ScaraDynamics,
    control: ScaraDynamics,
    gains: ComputedTorqueGains,
    reference: JointSample,
    q: Sequence[np.ndarray],
    qd: Sequence[np.ndarray],
) -> tuple[Terms, Terms]:
    """Saturated torque of the law with ``control``'s model and the accelerations it gives
    the arm ``model`` at (q, qd), per joint (arrays)."""
    components = reference.components()
    inertia, bias, raw = torque_terms(control, gains, array_cos_sin, components, q, qd)
    torque = tuple(
        np.minimum(np.maximum(t, -limit), limit)
        for t, limit in zip(raw, model.effort_limit, strict=True)
    )
    if control is not model:
        return torque, acceleration_terms(model, array_cos_sin, q, qd, torque)
    return torque, solve_dynamics(inertia, bias, torque)


def closed_loop_step(
    model: ScaraDynamics,
    gains: ComputedTorqueGains,
    reference: JointSample,
    q: Any,
    qd: Any,
    dt: float,
    stepper: Stepper = RKAM,
    control: ScaraDynamics | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One control step of ``dt`` s: the torque (of the law with ``control``'s model, by
    default the arm's), held over the step, and the arm stepped by ``stepper``. Returns the
    new q, qd and the torque applied, each (..., 4).

    No simulator runs this numpy path: one arm runs the float path below (SingleArmLoop), a
    fleet its compiled copy (compiled_loop). It is the reference they are checked against,
    in the tests and the benchmarks, written with numpy's array operations over any batch.

    The step runs joint-major (joint axis first, contiguous per joint); the q, qd returned
    are (..., 4) views of that storage, so feeding them back costs no copy.
    """
    q, qd = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
    law = model if control is None else control
    torque, first = _saturated_torque(model, law, gains, reference, columns(q), columns(qd))
    batch_ndim = q.ndim - 1

    def acceleration(_t: Any, y: np.ndarray, v: np.ndarray) -> np.ndarray:
        joint_axis = y.ndim - 1 - batch_ndim  # 0, or 1 for the stacked stages
        y_columns, v_columns = columns(y, joint_axis), columns(v, joint_axis)
        terms = acceleration_terms(model, array_cos_sin, y_columns, v_columns, torque)
        return stacked(terms, joint_axis)

    y1, v1 = stepper(acceleration, 0.0, joint_major(q), joint_major(qd), dt, stacked(first, 0))
    return joint_last(y1), joint_last(v1), stacked(torque)


class SingleArmLoop:
    """:func:`closed_loop_step` for ONE arm, in Python floats: the same model, law and
    formula (``integrator``, any of :data:`STEPPERS`) without numpy's per-call cost, for a
    node stepping in a loop.

    ``q`` and ``qd`` (lists of 4 floats) are the joint state and ``torque`` the torque of the
    last step (N m, N m, N, N m); it holds its initial position until :meth:`command` sets a
    reference. ``control`` is the law's model (None: the arm's ``model``).
    """

    def __init__(
        self,
        model: ScaraDynamics,
        gains: ComputedTorqueGains,
        q: Sequence[float],
        qd: Sequence[float] = ZERO,
        integrator: str = "rkam",
        control: ScaraDynamics | None = None,
    ) -> None:
        get_stepper(integrator)  # ConfigError for an unknown name
        self.model, self.gains, self._step = model, gains, FLOAT_STEPS[integrator]
        self.control = model if control is None else control
        self.q, self.qd = [float(x) for x in q], [float(x) for x in qd]
        self.torque = list(ZERO)
        self.command(self.q)

    def command(
        self,
        position: Sequence[float],
        velocity: Sequence[float] = ZERO,
        acceleration: Sequence[float] = ZERO,
    ) -> None:
        """Set the reference (rad, rad, m, rad and their rates and accelerations)."""
        self._reference = tuple(
            tuple(float(x) for x in values) for values in (position, velocity, acceleration)
        )

    @property
    def commanded(self) -> tuple[tuple[float, ...], ...]:
        """The reference last set: positions, rates and accelerations."""
        return self._reference

    def step(self, dt: float) -> list[float]:
        """Advance ``dt`` s; return the torque applied (N m, N m, N, N m)."""
        self.run(1, dt)
        return self.torque

    def run(self, steps: int, dt: float) -> float:
        """Advance ``steps`` steps of ``dt`` s; return the work the actuators did (J)."""
        model, control, gains = self.model, self.control, self.gains
        reference, step, known = self._reference, self._step, self.control is self.model
        q, qd, torque, work = tuple(self.q), tuple(self.qd), self.torque, 0.0
        for _ in range(steps):
            q1, qd, torque = float_closed_loop_step(
                model, control, known, gains, step, reference, q, qd, dt
            )
            work += held_torque_work(torque, q, q1)
            q = q1
        self.q, self.qd, self.torque = list(q), list(qd), list(torque)
        return work


# The float path from here on is written for numba as well: models and gains by attribute,
# tuples and floats, no generators (scara_ros.core.physics.compiled_loop jits it for a fleet).


def float_closed_loop_step(
    model: ScaraDynamics,
    control: ScaraDynamics,
    known: bool,
    gains: ComputedTorqueGains,
    step: Callable[..., tuple[Terms, Terms]],
    reference: tuple[Terms, Terms, Terms],
    q: Terms,
    qd: Terms,
    h: float,
) -> tuple[Terms, Terms, Terms]:
    """:func:`closed_loop_step` of one arm in floats with ``step`` (of :data:`FLOAT_STEPS`),
    the law on ``control``'s model (``known``: it is the arm's ``model``): the new q, qd and
    the torque held over the step."""
    inertia, bias, raw = torque_terms(control, gains, float_cos_sin, reference, q, qd)
    torque = _saturated(raw, model.effort_limit)
    if known:
        first = solve_scara(inertia, bias, torque)
    else:
        first = scara_acceleration_terms(model, float_cos_sin, q, qd, torque)
    q1, qd1 = step(model, torque, q, qd, first, h)
    return q1, qd1, torque


def _saturated(torque: Terms, limits: Sequence[float]) -> Terms:
    """Each joint's torque clipped to +- its limit, in floats (a NaN stays NaN)."""
    return (
        _clipped(torque[0], limits[0]),
        _clipped(torque[1], limits[1]),
        _clipped(torque[2], limits[2]),
        _clipped(torque[3], limits[3]),
    )


def _clipped(value: float, limit: float) -> float:
    """``value`` clipped to [-limit, limit]; NaN stays NaN."""
    return -limit if value < -limit else limit if value > limit else value


def held_torque_work(torque: Sequence[float], q0: Sequence[float], q1: Sequence[float]) -> float:
    """Work (J) of a torque held while the joints move from q0 to q1: torque . (q1 - q0)."""
    return (
        torque[0] * (q1[0] - q0[0])
        + torque[1] * (q1[1] - q0[1])
        + torque[2] * (q1[2] - q0[2])
        + torque[3] * (q1[3] - q0[3])
    )


def rkam_held_torque(
    model: ScaraDynamics,
    torque: Terms,
    q: Terms,
    qd: Terms,
    first: Terms,
    h: float,
) -> tuple[Terms, Terms]:
    """:data:`RKAM` step of ``h`` s of one arm under a held ``torque``, in Python floats;
    ``first`` is q'' at (q, qd). :class:`ParallelTwoStage`'s arithmetic, term for term."""
    (c2, c3), (b1, b2, b3) = RKAM.nodes, RKAM.weights
    (x1, x2, x3, x4), (v1, v2, v3, v4), (a1, a2, a3, a4) = q, qd, first
    (k21, k22, k23, k24), (u21, u22, u23, u24) = _stage(model, torque, q, qd, first, h * c2)
    (k31, k32, k33, k34), (u31, u32, u33, u34) = _stage(model, torque, q, qd, first, h * c3)
    positions = (
        x1 + h * (b1 * v1 + b2 * k21 + b3 * k31),
        x2 + h * (b1 * v2 + b2 * k22 + b3 * k32),
        x3 + h * (b1 * v3 + b2 * k23 + b3 * k33),
        x4 + h * (b1 * v4 + b2 * k24 + b3 * k34),
    )
    rates = (
        v1 + h * (b1 * a1 + b2 * u21 + b3 * u31),
        v2 + h * (b1 * a2 + b2 * u22 + b3 * u32),
        v3 + h * (b1 * a3 + b2 * u23 + b3 * u33),
        v4 + h * (b1 * a4 + b2 * u24 + b3 * u34),
    )
    return positions, rates


def _stage(
    model: ScaraDynamics, torque: Terms, q: Terms, qd: Terms, first: Terms, offset: float
) -> tuple[Terms, Terms]:
    """A parallel stage ``offset`` s on from (q, qd) along ``first``: its rates and q''."""
    (x1, x2, x3, x4), (v1, v2, v3, v4), (a1, a2, a3, a4) = q, qd, first
    rates = v1 + offset * a1, v2 + offset * a2, v3 + offset * a3, v4 + offset * a4
    points = x1 + offset * v1, x2 + offset * v2, x3 + offset * v3, x4 + offset * v4
    return rates, scara_acceleration_terms(model, float_cos_sin, points, rates, torque)


def geometric_held_torque(
    formula: ParallelTwoStage,
    model: ScaraDynamics,
    torque: Terms,
    q: Terms,
    qd: Terms,
    first: Terms,
    h: float,
) -> tuple[Terms, Terms]:
    """A one-node geometric-mean :class:`ParallelTwoStage` step (RKGM I or II) of ``h`` s of
    one arm under a held ``torque``, in Python floats; ``first`` is q'' at (q, qd)."""
    (node,), (w1, w2) = formula.nodes, formula.weights
    (x1, x2, x3, x4), (v1, v2, v3, v4), (a1, a2, a3, a4) = q, qd, first
    (k1, k2, k3, k4), (u1, u2, u3, u4) = _stage(model, torque, q, qd, first, h * node)
    return (
        (
            x1 + h * _geometric_mean(w1, w2, v1, k1),
            x2 + h * _geometric_mean(w1, w2, v2, k2),
            x3 + h * _geometric_mean(w1, w2, v3, k3),
            x4 + h * _geometric_mean(w1, w2, v4, k4),
        ),
        (
            v1 + h * _geometric_mean(w1, w2, a1, u1),
            v2 + h * _geometric_mean(w1, w2, a2, u2),
            v3 + h * _geometric_mean(w1, w2, a3, u3),
            v4 + h * _geometric_mean(w1, w2, a4, u4),
        ),
    )


def _geometric_mean(w1: float, w2: float, first: float, second: float) -> float:
    """first^w1 second^w2 with their common sign; the arithmetic mean where they are zero or
    of different signs (:func:`sign_aware_geometric_mean`'s rule, in floats)."""
    if first * second > 0.0:
        magnitude = math.exp(w1 * math.log(abs(first)) + w2 * math.log(abs(second)))
        return math.copysign(magnitude, first)
    return w1 * first + w2 * second


def rk4_held_torque(
    model: ScaraDynamics, torque: Terms, q: Terms, qd: Terms, first: Terms, h: float
) -> tuple[Terms, Terms]:
    """:func:`rk4`'s step of ``h`` s of one arm under a held ``torque``, in Python floats."""
    half = 0.5 * h
    v2, a2 = _rk4_stage(model, torque, q, qd, qd, first, half)
    v3, a3 = _rk4_stage(model, torque, q, qd, v2, a2, half)
    v4, a4 = _rk4_stage(model, torque, q, qd, v3, a3, h)
    sixth = h / 6.0
    return _rk4_mean(q, sixth, qd, v2, v3, v4), _rk4_mean(qd, sixth, first, a2, a3, a4)


def _rk4_stage(
    model: ScaraDynamics, torque: Terms, q: Terms, qd: Terms, rates: Terms, slopes: Terms, h: float
) -> tuple[Terms, Terms]:
    """The stage ``h`` s on from (q, qd) along ``rates`` and ``slopes``: its rates and q''."""
    stage = (
        qd[0] + h * slopes[0],
        qd[1] + h * slopes[1],
        qd[2] + h * slopes[2],
        qd[3] + h * slopes[3],
    )
    points = (q[0] + h * rates[0], q[1] + h * rates[1], q[2] + h * rates[2], q[3] + h * rates[3])
    return stage, scara_acceleration_terms(model, float_cos_sin, points, stage, torque)


def _rk4_mean(x: Terms, sixth: float, k1: Terms, k2: Terms, k3: Terms, k4: Terms) -> Terms:
    """x + h/6 (k1 + 2 (k2 + k3) + k4) per joint."""
    return (
        x[0] + sixth * (k1[0] + 2.0 * (k2[0] + k3[0]) + k4[0]),
        x[1] + sixth * (k1[1] + 2.0 * (k2[1] + k3[1]) + k4[1]),
        x[2] + sixth * (k1[2] + 2.0 * (k2[2] + k3[2]) + k4[2]),
        x[3] + sixth * (k1[3] + 2.0 * (k2[3] + k3[3]) + k4[3]),
    )


def euler_held_torque(
    model: ScaraDynamics, torque: Terms, q: Terms, qd: Terms, first: Terms, h: float
) -> tuple[Terms, Terms]:
    """:func:`euler`'s step of ``h`` s of one arm, in Python floats."""
    (x1, x2, x3, x4), (v1, v2, v3, v4), (a1, a2, a3, a4) = q, qd, first
    return (
        (x1 + h * v1, x2 + h * v2, x3 + h * v3, x4 + h * v4),
        (v1 + h * a1, v2 + h * a2, v3 + h * a3, v4 + h * a4),
    )


def rkgm1_held_torque(
    model: ScaraDynamics, torque: Terms, q: Terms, qd: Terms, first: Terms, h: float
) -> tuple[Terms, Terms]:
    """:data:`RKGM1`'s step of one arm under a held ``torque``, in Python floats."""
    return geometric_held_torque(RKGM1, model, torque, q, qd, first, h)


def rkgm2_held_torque(
    model: ScaraDynamics, torque: Terms, q: Terms, qd: Terms, first: Terms, h: float
) -> tuple[Terms, Terms]:
    """:data:`RKGM2`'s step of one arm under a held ``torque``, in Python floats."""
    return geometric_held_torque(RKGM2, model, torque, q, qd, first, h)


FLOAT_STEPS = {
    "rkam": rkam_held_torque,
    "rkgm1": rkgm1_held_torque,
    "rkgm2": rkgm2_held_torque,
    "rk4": rk4_held_torque,
    "euler": euler_held_torque,
}
"""The float step of one arm under a held torque for each of :data:`STEPPERS`' names."""
