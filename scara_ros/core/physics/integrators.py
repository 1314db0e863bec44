"""Fixed-step integrators for second-order systems y'' = f(t, y, y') (chapter 2, eqs. 7-19).

Every stepper has the signature ``step(f, t, y, v, h) -> (y1, v1)``: ``y`` and ``v = y'`` are
arrays of shape (..., m), leading axes batch axes; ``f(t, y, v)`` returns y'' of the same
shape and must accept extra leading axes (with ``t`` a float or an array broadcastable
against them). Units are those of the problem; ``h`` is in the unit of ``t``.

The chapter's three "parallel 2-stage" formulas share one template, :class:`ParallelTwoStage`:
with u1 = f(t, y, v), every further stage i at the node c_i uses u1 only,

    k_i = v + c_i h u1,   u_i = f(t + c_i h, y + c_i h v, k_i),
    y1 = y + h mean_b(v, k_2, ...),   v1 = v + h mean_b(u1, u_2, ...),

so the further stages are evaluated in ONE call of f, stacked on a new leading axis. The
mean is arithmetic (RKAM, eqs. 8-10: nodes 1/2, 1, weights 1/6, 4/6, 1/6) or a weighted
geometric mean, prod x_i^b_i (RKGM). The extracted text keeps the nodes of the geometric
formulas (2/3 for type I, eqs. 12-15; 1/6 for type II, eqs. 16-19) and that type I combines
(k1, k2) and type II (k1, k3), but not the exponents. They follow from consistency and from
the order the chapter claims: expanding x_i = x_1 (1 + d_i), prod x_i^b_i = x_1 (1 + sum b_i
d_i + O(d^2)), so y' = const is reproduced iff sum b_i = 1, and the h^2 term is right iff
sum b_i c_i = 1/2. With one further stage that fixes b = (1 - 1/(2c), 1/(2c)):

    RKGM I  (c = 2/3):  y1 = y + h v^(1/4) k2^(3/4),   v1 = v + h u1^(1/4) u2^(3/4)
    RKGM II (c = 1/6):  y1 = y + h k3^3 / v^2,        v1 = v + h u3^3 / u1^2

(the text's "k3 3" in eq. 19 is the exponent 3). The type-I stage u3 at h that the text
lists is not used by its combination, so it is not evaluated.

A geometric mean of values that are zero or of different signs is undefined. Here it is taken
per component, sign-aware: sign * prod |x_i|^b_i where all x_i share one strict sign, and the
arithmetic mean with the same weights elsewhere (still consistent and second order). Note
that type II's exponent -2 makes it unbounded as v or u1 tends to 0 with unchanged sign.

Orders of accuracy, measured (slope of log error against log h at a fixed final time, see
``scara_paper``), not taken from the text, are :data:`MEASURED_ORDER`. The chapter claims 3
for its formulas; they are second order: even RKAM, applied to y' = lambda y, gives
1 + z + z^2 / 2 (z = h lambda), without the z^3 / 6 of a third-order method.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import Protocol

import numpy as np

from scara_ros.core.params import ConfigError

Acceleration = Callable[[float | np.ndarray, np.ndarray, np.ndarray], np.ndarray]


class Stepper(Protocol):
    """One step of ``h``: (y1, v1) from (y, v) at ``t``; ``first`` is f(t, y, v) if the
    caller has it already (every stepper here starts with that evaluation)."""

    def __call__(
        self,
        f: Acceleration,
        t: float,
        y: np.ndarray,
        v: np.ndarray,
        h: float,
        first: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]: ...


@dataclass(frozen=True)
class ParallelTwoStage:
    """A parallel formula: ``nodes`` c_i (fractions of h) of the stages after the first, the
    ``weights`` b_i of the mean over (first, further stages...), arithmetic or geometric."""

    nodes: tuple[float, ...]
    weights: tuple[float, ...]
    geometric: bool

    def __call__(
        self,
        f: Acceleration,
        t: float,
        y: np.ndarray,
        v: np.ndarray,
        h: float,
        first: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        y, v = np.asarray(y, dtype=float), np.asarray(v, dtype=float)
        u1 = f(t, y, v) if first is None else first
        offsets = h * np.reshape(self.nodes, (-1,) + (1,) * y.ndim)
        stage_v = v + offsets * u1
        stage_u = f(t + offsets, y + offsets * v, stage_v)
        return y + h * self._mean(v, stage_v), v + h * self._mean(u1, stage_u)

    def _mean(self, first: np.ndarray, rest: np.ndarray) -> np.ndarray:
        arithmetic = self.weights[0] * first
        for weight, value in zip(self.weights[1:], rest, strict=True):
            arithmetic += weight * value
        if not self.geometric:
            return arithmetic
        values = np.concatenate([first[None], rest])
        return sign_aware_geometric_mean(self.weights, values, arithmetic)


def sign_aware_geometric_mean(
    weights: Sequence[float], values: np.ndarray, fallback: np.ndarray
) -> np.ndarray:
    """prod values_i^weights_i over axis 0, with the sign the values share; ``fallback``
    (the arithmetic mean) where they are zero or of different signs."""
    sign = np.sign(values[0])
    defined = (sign != 0.0) & np.all(np.sign(values) == sign, axis=0)
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        log_magnitude = np.tensordot(np.asarray(weights), np.log(np.abs(values)), axes=1)
        geometric = sign * np.exp(log_magnitude)
    return np.where(defined, geometric, fallback)


def rk4(
    f: Acceleration,
    t: float,
    y: np.ndarray,
    v: np.ndarray,
    h: float,
    first: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Classical fourth-order Runge-Kutta on the first-order system (y, v)' = (v, f)."""
    half = 0.5 * h
    a1 = f(t, y, v) if first is None else first
    v2 = v + half * a1
    a2 = f(t + half, y + half * v, v2)
    v3 = v + half * a2
    a3 = f(t + half, y + half * v2, v3)
    v4 = v + h * a3
    a4 = f(t + h, y + h * v3, v4)
    sixth = h / 6.0
    return (
        y + sixth * (v + 2.0 * (v2 + v3) + v4),
        v + sixth * (a1 + 2.0 * (a2 + a3) + a4),
    )


def euler(
    f: Acceleration,
    t: float,
    y: np.ndarray,
    v: np.ndarray,
    h: float,
    first: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Explicit Euler on (y, v)' = (v, f)."""
    return y + h * v, v + h * (f(t, y, v) if first is None else first)


RKAM = ParallelTwoStage((0.5, 1.0), (1.0 / 6.0, 4.0 / 6.0, 1.0 / 6.0), geometric=False)
RKGM1 = ParallelTwoStage((2.0 / 3.0,), (0.25, 0.75), geometric=True)
RKGM2 = ParallelTwoStage((1.0 / 6.0,), (-2.0, 3.0), geometric=True)

STEPPERS: Mapping[str, Stepper] = MappingProxyType(
    {"rkam": RKAM, "rkgm1": RKGM1, "rkgm2": RKGM2, "rk4": rk4, "euler": euler}
)

MEASURED_ORDER: Mapping[str, Mapping[str, float]] = MappingProxyType(
    {
        "rkam": {"linear": 2.0, "nonlinear": 2.0},
        "rkgm1": {"linear": 1.3, "nonlinear": 2.0},
        "rkgm2": {"linear": 1.7, "nonlinear": 2.0},
        "rk4": {"linear": 4.0, "nonlinear": 4.0},
        "euler": {"linear": 1.0, "nonlinear": 0.9},
    }
)
"""Slopes of log(error) against log(h), measured by ``scara_paper`` (and re-measured by the
tests) on the linear model (t = 1 s, h = 1/4 ... 1/128 s) and on the nonlinear 2-link arm (a
0.5 s swing in which no q' or q'' component changes sign, h = 1/32 ... 1/1024 s).

All three parallel formulas are second order. The geometric ones fall short on the linear
model because it starts at rest: with v = 0 exactly the first step falls back to the
arithmetic mean, and for the n-th step after it the y-update averages v_n ~ n h u and
v_n + c h u, values whose ratio 1 + c / n does not tend to 1 as h -> 0; the geometric mean then
differs from the arithmetic one by O(h / n), which sums to an extra O(h^2 log(1/h)) error.
The local slopes creep towards 2 as h falls (type I: 0.7 at h = 1/4 to 1.7 at h = 1/128)."""


def get_stepper(name: str) -> Stepper:
    """The stepper called ``name``; ConfigError listing the valid names otherwise."""
    try:
        return STEPPERS[name]
    except KeyError:
        raise ConfigError(
            f"integrator {name!r} is unknown; valid names: {', '.join(STEPPERS)}"
        ) from None


def integrate(
    stepper: Stepper,
    f: Acceleration,
    t0: float,
    y0: np.ndarray,
    v0: np.ndarray,
    h: float,
    n_steps: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Trajectory of ``n_steps`` fixed steps: times (n+1,), y and v of shape (n+1, ...)."""
    y0, v0 = np.asarray(y0, dtype=float), np.asarray(v0, dtype=float)
    times = t0 + h * np.arange(n_steps + 1)
    ys, vs = np.empty((n_steps + 1, *y0.shape)), np.empty((n_steps + 1, *v0.shape))
    ys[0], vs[0] = y0, v0
    for n in range(n_steps):
        ys[n + 1], vs[n + 1] = stepper(f, times[n], ys[n], vs[n], h)
    return times, ys, vs
