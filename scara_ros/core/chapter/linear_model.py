"""The chapter's linear model (eq. 5), our closed form of it, and the chapter's printed data.

Eq. 5 decouples the set-point errors of the two joints into e'' + a e' + b e = F (e1, e2 = e1'
for joint 1; e3, e4 = e3' for joint 2). Which a, b, F the printed closed forms (eq. 6) solve
is fixed by their numbers, which survived the PDF extraction: joint 1 decays as
exp(-0.107 t) with frequency 0.401934074 = sqrt(0.1730 - 0.107^2) and settles at
0.15317919 = 0.00265 * 10 / 0.1730; joint 2 has the roots -0.016916839 and -0.113404160 of
s^2 + 0.3610^2 s + 0.0438^2 and settles at 4.874215508 = 0.0967^2 / 0.0438^2. Hence

    joint 1:  e1'' + 0.2140 e1' + 0.1730 e1 = 0.00265 T1,          T1 = 10
    joint 2:  e3'' + 0.3610^2 e3' + 0.0438^2 e3 = 0.0967^2 T2,     T2 = 1

(a = -A11 = 0.2140; only the products B10 T1 = 0.0265 and B20^2 T2 = 0.0967^2 are fixed; the
text's "T1 = T2 =" lost its value and cannot hold for both). Read literally, the printed
second-order form e1'' = -A11 e1' - A10 e1 + B10 T1 with A11 = -0.2140 has the opposite
damping, growth as exp(+0.107 t); the chapter's "exact" columns for e1 and e2 are that
solution, not eq. 6 (see ``scara_paper``).

Closed form (derived here, for any damping a and stiffness b != 0): with s = a / 2,
kappa^2 = s^2 - b, y0 = e(0) - F / b and v0 = e'(0),

    e(t)  = F / b + exp(-s t) [y0 C(t) + (v0 + s y0) S(t)],
    e'(t) = exp(-s t) [v0 C(t) - (b y0 + s v0) S(t)],

where C = cosh(kappa t), S = sinh(kappa t) / kappa if kappa^2 > 0; C = cos(omega t),
S = sin(omega t) / omega with omega^2 = -kappa^2 if kappa^2 < 0; C = 1, S = t if kappa = 0.
(C' = kappa^2 S and S' = C, so e'' + a e' + b e = F and the initial values hold.)
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from types import MappingProxyType
from typing import Any

import numpy as np

PRINTED_PARAMETERS: Mapping[str, float] = MappingProxyType(
    {"A10": 0.1730, "A11": -0.2140, "B10": 0.00265, "A20": 0.0438, "A21": 0.3610, "B20": 0.0967}
)
"""Eq. 5 parameters as printed in the chapter (joint 2's enter squared, see above)."""

DERIVED_TORQUES = (10.0, 1.0)
"""T1, T2 derived from eq. 6's steady states (printed value lost); see the module docstring."""

INITIAL_ERROR = (-1.0, -1.0)
"""e1(0), e3(0) as printed (q = 0 with the lost set point q_d = 1 rad)."""

INITIAL_RATE = (0.0, 0.0)
"""e2(0), e4(0): the printed value was lost; the start at rest and eq. 6 give 0."""

TABLE_TIMES = (0.0, 0.25, 0.5, 0.75, 1.0)
"""s; the chapter's table rows, a step of h = 0.25 s."""


@dataclass(frozen=True)
class DampedJoint:
    """e'' + damping e' + stiffness e = forcing (1/s, 1/s^2, 1/s^2; e in rad)."""

    damping: float
    stiffness: float
    forcing: float

    def solution(self, t: Any, e0: float, v0: float) -> tuple[np.ndarray, np.ndarray]:
        """Closed form e(t), e'(t) (module docstring) at the times ``t`` (s)."""
        t = np.asarray(t, dtype=float)
        s = 0.5 * self.damping
        equilibrium = self.forcing / self.stiffness
        y0 = e0 - equilibrium
        cosine, sine = self._modes(t, s * s - self.stiffness)
        decay = np.exp(-s * t)
        e = equilibrium + decay * (y0 * cosine + (v0 + s * y0) * sine)
        return e, decay * (v0 * cosine - (self.stiffness * y0 + s * v0) * sine)

    @staticmethod
    def _modes(t: np.ndarray, kappa_squared: float) -> tuple[np.ndarray, np.ndarray]:
        """C(t) and S(t) with C' = kappa^2 S, S' = C, C(0) = 1, S(0) = 0."""
        if kappa_squared > 0.0:
            kappa = np.sqrt(kappa_squared)
            return np.cosh(kappa * t), np.sinh(kappa * t) / kappa
        if kappa_squared < 0.0:
            omega = np.sqrt(-kappa_squared)
            return np.cos(omega * t), np.sin(omega * t) / omega
        return np.ones_like(t), t


@dataclass(frozen=True)
class LinearModel:
    """Two decoupled joints: y = (e1, e3) in rad, y' = (e2, e4) in rad/s."""

    joints: tuple[DampedJoint, DampedJoint]

    @cached_property
    def _coefficients(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Damping, stiffness and forcing of the two joints, arrays of shape (2,)."""
        return tuple(
            np.array([getattr(joint, name) for joint in self.joints])
            for name in ("damping", "stiffness", "forcing")
        )

    def acceleration(self, t: Any, y: np.ndarray, v: np.ndarray) -> np.ndarray:
        """(..., 2) y'' = F - a y' - b y, the right-hand side for the integrators."""
        damping, stiffness, forcing = self._coefficients
        return forcing - damping * v - stiffness * y

    def solution(self, t: Any) -> dict[str, np.ndarray]:
        """e1..e4 at the times ``t`` (s) from the chapter's initial values."""
        (e1, e2), (e3, e4) = (
            joint.solution(t, e0, v0)
            for joint, e0, v0 in zip(self.joints, INITIAL_ERROR, INITIAL_RATE, strict=True)
        )
        return {"e1": e1, "e2": e2, "e3": e3, "e4": e4}


def chapter_model(
    parameters: Mapping[str, float] = PRINTED_PARAMETERS,
    torques: tuple[float, float] = DERIVED_TORQUES,
    joint1_damping_sign: float = -1.0,
) -> LinearModel:
    """Eq. 5 in the form that eq. 6 solves: damping -A11, A21^2; stiffness A10, A20^2;
    forcing B10 T1, B20^2 T2. ``joint1_damping_sign = +1`` gives the literal reading, damping
    A11 = -0.2140, that the printed "exact" columns of e1 and e2 follow."""
    p, (t1, t2) = parameters, torques
    return LinearModel(
        (
            DampedJoint(joint1_damping_sign * p["A11"], p["A10"], p["B10"] * t1),
            DampedJoint(p["A21"] ** 2, p["A20"] ** 2, p["B20"] ** 2 * t2),
        )
    )


CHAPTER_MODEL = chapter_model()
LITERAL_MODEL = chapter_model(joint1_damping_sign=1.0)


# --- reference data, as printed in the chapter ---------------------------------------------------


def printed_closed_form(t: Any) -> dict[str, np.ndarray]:
    """Eq. 6 as printed in the chapter, evaluated at ``t`` (s).

    The extraction lost the minus signs; they are restored from e(0) = -1, e'(0) = 0. The
    exponents are kept as printed, typos included (e3: 0.113404416, e4: 0.016916389, where the
    roots are 0.113404160 and 0.016916840). The printed e2 lacks the factor 0.107 of its
    second term (as printed e2(0) = 1.0298, not 0); it is put back.
    """
    t = np.asarray(t, dtype=float)
    omega, decay = 0.401934074, np.exp(-0.107 * t)
    cosine, sine = np.cos(omega * t), np.sin(omega * t)
    bracket = -1.15317919 * cosine - 0.306991074 * sine
    return {
        "e1": decay * bracket + 0.15317919,
        "e2": decay * (0.463502009 * sine - 0.123390173 * cosine) - 0.107 * decay * bracket,
        "e3": 1.029908976 * np.exp(-0.113404416 * t)
        - 6.904124484 * np.exp(-0.016916839 * t)
        + 4.874215508,
        "e4": -0.116795962 * np.exp(-0.11340416 * t) + 0.116795962 * np.exp(-0.016916389 * t),
    }


PRINTED_TABLES: Mapping[str, tuple[tuple[float, float, float, float], ...]] = MappingProxyType(
    {
        "e1": (
            (0.00, -1.00000, -1.00000, 0.00000),
            (0.25, -0.99365, -0.99533, -0.00167),
            (0.50, -0.97424, -0.97864, -0.00440),
            (0.75, -0.94124, -0.94943, -0.00819),
            (1.00, -0.89429, -0.90733, -0.01303),
        ),
        "e2": (
            (0.00, 0.00000, 0.00000, 0.00000),
            (0.25, 0.05114, 0.04598, 0.00515),
            (0.50, 0.10452, 0.09412, 0.01044),
            (0.75, 0.15968, 0.14389, 0.01578),
            (1.00, 0.21610, 0.19499, 0.02110),
        ),
        "e3": (
            (0.00, -1.00000, -1.00000, 0.00000),
            (0.25, -0.99965, -0.99973, -0.00008),
            (0.50, -0.99862, -0.99871, 0.00009),
            (0.75, -0.99693, -0.99700, 0.00007),
            (1.00, -0.99460, -0.99462, 0.00001),
        ),
        "e4": (
            (0.00, 0.00000, 0.00000, 0.00000),
            (0.25, 0.00277, 0.00285, -0.00007),
            (0.50, 0.00545, 0.00560, -0.00015),
            (0.75, 0.00805, 0.00879, -0.00074),
            (1.00, 0.01056, 0.01084, -0.00028),
        ),
    }
)
"""Tables 1-4 as printed in the chapter: rows (t, "exact", parallel RKAM, "error")."""
