"""Lagrangian dynamics of the chapter's 2-link arm and of the AdeptThree simulator model.

Two-link arm (chapter 2, eqs. 1-2): links of lengths d1, d2 in a plane, point masses M1, M2
at their ends, q1 from the plane's x axis, q2 relative to link 1, counter-clockwise. With
c12 = cos(q1 + q2), s12 = sin(q1 + q2), the masses sit at p1 = d1 (c1, s1), p2 = p1 +
d2 (c12, s12), and, with g = (gx, gy) the in-plane gravity acceleration,

    T = 1/2 (M1 + M2) d1^2 q1'^2 + 1/2 M2 d2^2 (q1' + q2')^2 + M2 d1 d2 c2 q1' (q1' + q2')
    V = -M1 g . p1 - M2 g . p2.

The Euler-Lagrange equations d/dt dL/dq' - dL/dq = tau give tau = A(q) q'' + B(q, q') + C(q):

    A11 = (M1 + M2) d1^2 + M2 d2^2 + 2 M2 d1 d2 c2,  A12 = A21 = M2 d2^2 + M2 d1 d2 c2,
    A22 = M2 d2^2;
    B1 = -M2 d1 d2 s2 (2 q1' q2' + q2'^2),  B2 = M2 d1 d2 s2 q1'^2;
    C2 = M2 d2 (gx s12 - gy c12),  C1 = (M1 + M2) d1 (gx s1 - gy c1) + C2.

The extracted eq. 2 lost exponents, the M2 d2^2 term and the factor 2 of D11, and the sign
of a Coriolis term: it gives D122 = D211, but the q2'^2 coefficient of B1 and the q1'^2
coefficient of B2 are opposite, as the power balance q'^T B = q'^T A' q' / 2 requires. The
chapter's gravity terms, proportional to sin q1 and sin(q1 + q2) of "a double inverted
pendulum", are those of g along -x: q = 0 points straight up.

AdeptThree simulator model (joint vector (q1, q2, d3, q4), rad, rad, m, rad), a rigid body
model that its URDF states too: joints 1-2 are the 2-link arm in the horizontal base x-y
plane, with M2 carrying the quill and the payload too; joint 3 moves the quill and payload,
mass m3, along -z (d3 grows downwards), so its gravity force is C3 = -m3 g3 with g3 the
gravity component along +d3; joint 4 turns the wrist, inertia J4 about its axis, which
points down: the wrist's absolute yaw rate is w = q1' + q2' - q4', and its kinetic energy
1/2 J4 w^2 couples joint 4 to joints 1 and 2 (the drive's reaction acts on link 2).
Viscous friction F q' adds to the bias on every joint:

    tau = M(q) q'' + bias(q, q'),  bias = B + C + F q',
    M = [[A11 + J4, A12 + J4, 0, -J4], [A12 + J4, A22 + J4, 0, -J4], [0, 0, m3, 0],
         [-J4, -J4, 0, J4]].

In closed form, with r = tau - bias: A [q1'', q2''] = [r1 + r4, r2 + r4], d3'' = r3 / m3 and
q4'' = q1'' + q2'' + r4 / J4.

A payload (:mod:`payload`: mass m, centre of mass at a distance r from the tool axis in the
direction beta of the tool frame, inertia Ic about its own vertical axis) adds m to M2 and to
m3, and Ic + m r^2 to J4. Its offset couples the wrist to links 1 and 2: with the absolute
angles t1 = q1, t12 = q1 + q2 and the yaw phi = q1 + q2 - q4, its kinetic energy has the
cross terms k1 t1' phi' + k2 t12' phi', k1 = m r l1 cos(q2 - q4 + beta), k2 = m r l2
cos(beta - q4), so M gains g u^T + u g^T with g = (k1 + k2, k2, 0, 0) and u = (1, 1, 0, -1),
and the bias the Coriolis forces of a planar chain in absolute angles (f_i = -sum_j C_ij
sin(D_ij) t_j'^2), mapped to the joints by tau = T^T f, plus the offset's in-plane gravity
moment m r (gx sin(phi + beta) - gy cos(phi + beta)) on phi. The closed form then solves
(A - g g^T / J4) [q1'', q2''] = [r1 + r4, r2 + r4] + g r4 / J4, the yaw acceleration
phi'' = -(r4 + g . [q1'', q2'']) / J4 and q4'' = q1'' + q2'' - phi''.

Arrays: the last axis is the joint axis, leading axes are batch axes. The model classes
also give the terms per joint component (floats or arrays) for the single-arm float path.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from functools import cached_property
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from scara_ros.core.arm.model import load_model
from scara_ros.core.arrays import Scalar, columns, stacked
from scara_ros.core.arrays import cos_sin as array_cos_sin
from scara_ros.core.params import (
    ConfigError,
    ParamSpec,
    config_path,
    load_params_file,
    read_params,
)
from scara_ros.core.physics.payload import NO_PAYLOAD, Payload

CosSin = Callable[[Scalar], tuple[Scalar, Scalar]]
Terms = tuple[Scalar, ...]

DIRECTION_TOLERANCE = 1e-3
"""Largest |norm - 1| accepted for a gravity direction; the vector is then normalised."""


def float_cos_sin(angle: float) -> tuple[float, float]:
    """cos and sin of one angle (rad) in Python floats."""
    return math.cos(angle), math.sin(angle)


def _gravity_specs(prefix: str, frame: str) -> tuple[ParamSpec, ParamSpec]:
    return (
        ParamSpec(f"{prefix}.gravity", "gravitational acceleration (m/s^2)", float, 0.0, 100.0),
        ParamSpec(
            f"{prefix}.gravity_direction",
            f"unit vector of gravity in the {frame} (x, y, z)",
            list,
            -1.0,
            1.0,
        ),
    )


CHAPTER_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("chapter.link_mass", "point masses M1, M2 at the link ends (kg)", list, 0.01, 1e3),
    ParamSpec("chapter.link_length", "link lengths d1, d2 (m)", list, 0.01, 100.0),
    *_gravity_specs("chapter", "plane frame, x along link 1 at q1 = 0; z does no work"),
)

# the arm's rigid-body constants: read-only on a running simulator, like its geometry
DYNAMICS_PARAMS: tuple[ParamSpec, ...] = tuple(
    replace(spec, read_only=True)
    for spec in (
        ParamSpec(
            "dynamics.link_mass",
            "masses lumped at the elbow and at the end of link 2, without quill and payload (kg)",
            list,
            0.01,
            1e3,
        ),
        ParamSpec(
            "dynamics.quill_mass",
            "joint-3 moving mass with the tool flange (kg)",
            float,
            0.01,
            1e3,
        ),
        ParamSpec("dynamics.payload_mass", "payload at the tool (kg)", float, 0.0, 25.0),
        ParamSpec(
            "dynamics.wrist_inertia", "inertia about the joint-4 axis (kg m^2)", float, 1e-6, 100.0
        ),
        ParamSpec(
            "dynamics.viscous_friction",
            "viscous friction per joint (N m s/rad, N m s/rad, N s/m, N m s/rad)",
            list,
            0.0,
            1e4,
        ),
        ParamSpec(
            "dynamics.effort_limit", "effort limit per joint (N m, N m, N, N m)", list, 0.0, 1e5
        ),
        *_gravity_specs("dynamics", "base frame, z up"),
    )
)

_VECTOR_SIZES = {
    "link_mass": 2,
    "link_length": 2,
    "gravity_direction": 3,
    "viscous_friction": 4,
    "effort_limit": 4,
}


def read_dynamics_params(values: Mapping[str, Any]) -> dict[str, Any]:
    """The checked ``dynamics.*`` values by short name (DYNAMICS_PARAMS); ConfigError if bad."""
    return read_params(DYNAMICS_PARAMS, values, _VECTOR_SIZES)


def gravity_vector(params: Mapping[str, Any], prefix: str) -> np.ndarray:
    """Gravity acceleration (3,) in m/s^2 from its magnitude and unit direction."""
    direction = np.asarray(params["gravity_direction"])
    norm = float(np.linalg.norm(direction))
    if abs(norm - 1.0) > DIRECTION_TOLERANCE:
        raise ConfigError(
            f"{prefix}.gravity_direction = {list(params['gravity_direction'])} must be a unit "
            f"vector (norm {norm:.6g}, tolerance {DIRECTION_TOLERANCE})"
        )
    return params["gravity"] * direction / norm


@dataclass(frozen=True)
class TwoLinkArm:
    """Planar 2-link arm with point masses at the link ends (module docstring, eq. 2).

    ``mass`` (M1, M2) in kg, ``length`` (d1, d2) in m, ``gravity`` (gx, gy) in m/s^2 in the
    plane frame (x along link 1 at q1 = 0).
    """

    mass: tuple[float, float]
    length: tuple[float, float]
    gravity: tuple[float, float] = (0.0, 0.0)
    n_joints: ClassVar[int] = 2

    @classmethod
    def from_params(cls, values: Mapping[str, Any]) -> TwoLinkArm:
        """The chapter preset from ``chapter.*`` parameters (CHAPTER_PARAMS)."""
        params = read_params(CHAPTER_PARAMS, values, _VECTOR_SIZES)
        gx, gy, _ = gravity_vector(params, "chapter")
        return cls(params["link_mass"], params["link_length"], (float(gx), float(gy)))

    @cached_property
    def inertia_constants(self) -> tuple[float, float, float]:
        """(M1 + M2) d1^2 + M2 d2^2, M2 d1 d2, M2 d2^2 (kg m^2)."""
        (m1, m2), (d1, d2) = self.mass, self.length
        return (m1 + m2) * d1 * d1 + m2 * d2 * d2, m2 * d1 * d2, m2 * d2 * d2

    @cached_property
    def gravity_moments(self) -> tuple[float, float, float, float]:
        """(M1 + M2) d1 (gx, gy) and M2 d2 (gx, gy) in N m (zeros without in-plane gravity)."""
        (m1, m2), (d1, d2), (gx, gy) = self.mass, self.length, self.gravity
        return (m1 + m2) * d1 * gx, (m1 + m2) * d1 * gy, m2 * d2 * gx, m2 * d2 * gy

    @property
    def in_plane_gravity(self) -> bool:
        """Whether gravity has a component in the arm's plane (else its terms are skipped)."""
        return self.gravity != (0.0, 0.0)

    def inertia_terms(self, cos_sin: CosSin, q: Sequence[Scalar]) -> Terms:
        """(A11, A12, A22) in kg m^2."""
        return _two_link_inertia(self.inertia_constants, cos_sin(q[1])[0])

    def dynamics_terms(
        self, cos_sin: CosSin, q: Sequence[Scalar], qd: Sequence[Scalar]
    ) -> tuple[Terms, Terms]:
        """(A11, A12, A22) and the bias (B1 + C1, B2 + C2) in N m."""
        return two_link_dynamics_terms(self, cos_sin, q, qd)

    def potential_energy_terms(self, cos_sin: CosSin, q: Sequence[Scalar]) -> Scalar:
        """V = -M1 g.p1 - M2 g.p2 (J), positions from the joint-1 axis; 0 without gravity."""
        if not self.in_plane_gravity:
            return 0.0 * q[0]
        moments = self.gravity_moments
        (c1, s1), (c12, s12) = cos_sin(q[0]), cos_sin(q[0] + q[1])
        return -(moments[0] * c1 + moments[1] * s1 + moments[2] * c12 + moments[3] * s12)


# The functions from here to ScaraDynamics take their model by attribute only and use
# nothing but arithmetic and the cos_sin given: floats, arrays, or compiled
# (scara_ros.core.physics.compiled_loop jits them for a fleet).


def two_link_dynamics_terms(
    arm: Any, cos_sin: CosSin, q: Sequence[Scalar], qd: Sequence[Scalar]
) -> tuple[Terms, Terms]:
    """A :class:`TwoLinkArm`'s (A11, A12, A22) and bias (B1 + C1, B2 + C2) in N m."""
    (c2, s2), qd1, qd2 = cos_sin(q[1]), qd[0], qd[1]
    coupling = arm.inertia_constants[1] * s2
    bias1 = -coupling * qd2 * (2.0 * qd1 + qd2)
    bias2 = coupling * qd1 * qd1
    if arm.in_plane_gravity:
        moments = arm.gravity_moments
        (c1, s1), (c12, s12) = cos_sin(q[0]), cos_sin(q[0] + q[1])
        gravity2 = moments[2] * s12 - moments[3] * c12
        bias1 = bias1 + moments[0] * s1 - moments[1] * c1 + gravity2
        bias2 = bias2 + gravity2
    return _two_link_inertia(arm.inertia_constants, c2), (bias1, bias2)


def _two_link_inertia(constants: tuple[float, float, float], c2: Scalar) -> Terms:
    base, cross, distal = constants
    return base + 2.0 * cross * c2, distal + cross * c2, distal


def scara_dynamics_terms(
    model: Any, cos_sin: CosSin, q: Sequence[Scalar], qd: Sequence[Scalar]
) -> tuple[Terms, Terms]:
    """A :class:`ScaraDynamics`' inertia terms (A11, A12, A22, m3, J4, g1, g2) and bias
    B + C + F q' per joint (N m, N m, N, N m)."""
    (a11, a12, a22), (bias1, bias2) = two_link_dynamics_terms(model.arm, cos_sin, q, qd)
    f1, f2, f3, f4 = model.viscous_friction
    bias1, bias2, bias4 = bias1 + f1 * qd[0], bias2 + f2 * qd[1], f4 * qd[3]
    g1, g2 = 0.0 * a11, 0.0 * a11
    if model.offset_coupling[1] != 0.0:
        (g1, g2), (extra1, extra2, yaw) = offset_terms(model, cos_sin, q, qd)
        bias1, bias2, bias4 = bias1 + extra1 + yaw, bias2 + extra2 + yaw, bias4 - yaw
    bias = (bias1, bias2, f3 * qd[2] - model.quill_mass * model.quill_gravity, bias4)
    return (a11, a12, a22, model.quill_mass, model.wrist_inertia, g1, g2), bias


def offset_terms(
    model: Any, cos_sin: CosSin, q: Sequence[Scalar], qd: Sequence[Scalar]
) -> tuple[tuple[Scalar, Scalar], Terms]:
    """The payload offset's coupling g = (k1 + k2, k2) (kg m^2), and its velocity and
    gravity forces f1, f12, f_phi on the absolute angles (N m, module docstring) as
    (f1 + f12, f12, f_phi): joint 1 takes all three, joint 2 the last two, joint 4 -f_phi."""
    c13, c23 = model.offset_coupling
    beta = model.offset_angle
    (cos13, sin13), (cos23, sin23) = cos_sin(q[1] - q[3] + beta), cos_sin(beta - q[3])
    k1, k2 = c13 * cos13, c23 * cos23
    s13, s23 = c13 * sin13, c23 * sin23
    yaw_rate, rate12 = qd[0] + qd[1] - qd[3], qd[0] + qd[1]
    on_12 = -s23 * yaw_rate * yaw_rate
    on_yaw = s13 * qd[0] * qd[0] + s23 * rate12 * rate12
    if model.arm.in_plane_gravity:
        moment_x, moment_y = model.offset_gravity
        cos_yaw, sin_yaw = cos_sin(q[0] + q[1] - q[3] + beta)
        on_yaw = on_yaw + moment_x * sin_yaw - moment_y * cos_yaw
    return (k1 + k2, k2), (on_12 - s13 * yaw_rate * yaw_rate, on_12, on_yaw)


def scara_acceleration_terms(
    model: Any, cos_sin: CosSin, q: Sequence[Scalar], qd: Sequence[Scalar], tau: Sequence[Scalar]
) -> Terms:
    """A :class:`ScaraDynamics`' forward dynamics per joint component: M^-1 (tau - bias)."""
    inertia, bias = scara_dynamics_terms(model, cos_sin, q, qd)
    return solve_scara(inertia, bias, tau)


def solve_scara(inertia: Terms, bias: Terms, tau: Sequence[Scalar]) -> Terms:
    """q'' = M^-1 (tau - bias) of the 4 joints in closed form (module docstring): the 2x2
    block less the payload offset's coupling, then the quill, and the wrist coupled to
    joints 1-2."""
    wrist, g1, g2 = inertia[4], inertia[5], inertia[6]
    r4 = tau[3] - bias[3]
    reduced = (
        inertia[0] - g1 * g1 / wrist,
        inertia[1] - g1 * g2 / wrist,
        inertia[2] - g2 * g2 / wrist,
    )
    share = r4 / wrist
    qdd1, qdd2 = _solve_block(
        reduced, tau[0] - bias[0] + r4 + g1 * share, tau[1] - bias[1] + r4 + g2 * share
    )
    yaw = -(r4 + g1 * qdd1 + g2 * qdd2) / wrist
    return qdd1, qdd2, (tau[2] - bias[2]) / inertia[3], qdd1 + qdd2 - yaw


def _solve_block(inertia: Terms, r1: Scalar, r2: Scalar) -> tuple[Scalar, Scalar]:
    """[A11 A12; A12 A22]^-1 (r1, r2)."""
    a11, a12, a22 = inertia[0], inertia[1], inertia[2]
    inverse_det = 1.0 / (a11 * a22 - a12 * a12)
    return (a22 * r1 - a12 * r2) * inverse_det, (a11 * r2 - a12 * r1) * inverse_det


def apply_scara(inertia: Terms, bias: Terms, qdd: Sequence[Scalar]) -> Terms:
    """tau = M q'' + bias of the 4 joints."""
    yaw = qdd[0] + qdd[1] - qdd[3]  # the wrist's yaw acceleration
    wrist, g1, g2 = inertia[4], inertia[5], inertia[6]
    coupled = g1 * qdd[0] + g2 * qdd[1]  # the payload offset's share
    tau1, tau2 = _apply_block(inertia, bias, qdd[0], qdd[1])
    return (
        tau1 + (wrist + g1) * yaw + coupled,
        tau2 + (wrist + g2) * yaw + coupled,
        inertia[3] * qdd[2] + bias[2],
        bias[3] - wrist * yaw - coupled,
    )


def _apply_block(inertia: Terms, bias: Terms, x1: Scalar, x2: Scalar) -> tuple[Scalar, Scalar]:
    """[A11 A12; A12 A22] (x1, x2) + (bias1, bias2)."""
    a11, a12, a22 = inertia[0], inertia[1], inertia[2]
    return a11 * x1 + a12 * x2 + bias[0], a12 * x1 + a22 * x2 + bias[1]


@dataclass(frozen=True)
class ScaraDynamics:
    """AdeptThree simulator dynamics (module docstring): joints 1-2 ``arm``, the quill mass
    (kg) and gravity along +d3 (m/s^2) of joint 3, the joint-4 rotor inertia (kg m^2),
    viscous friction and effort limits per joint (SI, rad / m based)."""

    arm: TwoLinkArm
    quill_mass: float
    quill_gravity: float
    wrist_inertia: float
    viscous_friction: tuple[float, float, float, float]
    effort_limit: tuple[float, float, float, float]
    payload: Payload = NO_PAYLOAD  # attached (with_payload): in the masses and terms above
    offset_coupling: tuple[float, float] = (0.0, 0.0)  # m r l1, m r l2 (kg m^2)
    offset_gravity: tuple[float, float] = (0.0, 0.0)  # m r (gx, gy) (N m)
    offset_angle: float = 0.0  # beta (rad)
    n_joints: ClassVar[int] = 4

    @classmethod
    def from_params(
        cls, values: Mapping[str, Any], link_lengths: tuple[float, float]
    ) -> ScaraDynamics:
        """From ``dynamics.*`` parameters (DYNAMICS_PARAMS) and the kinematic l1, l2 (m)."""
        params = read_dynamics_params(values)
        gravity = gravity_vector(params, "dynamics")
        moving = params["quill_mass"] + params["payload_mass"]
        elbow, forearm = params["link_mass"]
        arm = TwoLinkArm(
            (elbow, forearm + moving), link_lengths, (float(gravity[0]), float(gravity[1]))
        )
        return cls(
            arm,
            moving,
            -float(gravity[2]),
            params["wrist_inertia"],
            params["viscous_friction"],
            params["effort_limit"],
        )

    def with_payload(self, payload: Payload) -> ScaraDynamics:
        """This nominal arm (no payload attached) carrying ``payload`` (module docstring)."""
        if self.payload.attached:
            raise ValueError(f"the arm carries {self.payload.describe()} already")
        if not payload.attached:
            return self
        mass, radius = payload.mass, payload.radius
        (elbow, forearm), (l1, l2), (gx, gy) = self.arm.mass, self.arm.length, self.arm.gravity
        return replace(
            self,
            arm=TwoLinkArm((elbow, forearm + mass), self.arm.length, self.arm.gravity),
            quill_mass=self.quill_mass + mass,
            wrist_inertia=self.wrist_inertia + payload.inertia + mass * radius * radius,
            payload=payload,
            offset_coupling=(mass * radius * l1, mass * radius * l2),
            offset_gravity=(mass * radius * gx, mass * radius * gy),
            offset_angle=payload.angle,
        )

    def inertia_terms(self, cos_sin: CosSin, q: Sequence[Scalar]) -> Terms:
        """(A11, A12, A22, m3, J4, g1, g2): the arm's 2x2 block, the quill mass, the wrist
        inertia and the payload offset's coupling, from which M follows (module docstring)."""
        block = self.arm.inertia_terms(cos_sin, q)
        if self.offset_coupling[1] != 0.0:
            coupling = offset_terms(self, cos_sin, q, (0.0 * q[0],) * 4)[0]
        else:
            coupling = (0.0 * block[0], 0.0 * block[0])
        return (*block, self.quill_mass, self.wrist_inertia, *coupling)

    def dynamics_terms(
        self, cos_sin: CosSin, q: Sequence[Scalar], qd: Sequence[Scalar]
    ) -> tuple[Terms, Terms]:
        """Inertia terms and bias B + C + F q' per joint (N m, N m, N, N m)."""
        return scara_dynamics_terms(self, cos_sin, q, qd)

    def potential_energy_terms(self, cos_sin: CosSin, q: Sequence[Scalar]) -> Scalar:
        """Arm potential plus -m3 g3 d3 (J) and the payload offset's in-plane part: masses'
        positions from the joint-1 axis, d3 = 0."""
        potential = (
            self.arm.potential_energy_terms(cos_sin, q)
            - self.quill_mass * self.quill_gravity * q[2]
        )
        if self.offset_coupling[1] != 0.0 and self.arm.in_plane_gravity:
            moment_x, moment_y = self.offset_gravity
            cos_yaw, sin_yaw = cos_sin(q[0] + q[1] - q[3] + self.offset_angle)
            potential = potential - (moment_x * cos_yaw + moment_y * sin_yaw)
        return potential


Model = TwoLinkArm | ScaraDynamics


def solve_dynamics(inertia: Terms, bias: Terms, tau: Sequence[Scalar]) -> Terms:
    """q'' = M^-1 (tau - bias) per component, in closed form (2 or 4 joints)."""
    if len(tau) == 4:
        return solve_scara(inertia, bias, tau)
    return _solve_block(inertia, tau[0] - bias[0], tau[1] - bias[1])


def apply_dynamics(inertia: Terms, bias: Terms, qdd: Sequence[Scalar]) -> Terms:
    """tau = M q'' + bias per component (2 or 4 joints)."""
    if len(qdd) == 4:
        return apply_scara(inertia, bias, qdd)
    return _apply_block(inertia, bias, qdd[0], qdd[1])


def kinetic_energy_terms(inertia: Terms, qd: Sequence[Scalar]) -> Scalar:
    """1/2 q'^T M q' (J) from the inertia terms (2 or 4 joints)."""
    a11, a12, a22 = inertia[0], inertia[1], inertia[2]
    v1, v2 = qd[0], qd[1]
    twice = v1 * (a11 * v1 + 2.0 * a12 * v2) + a22 * v2 * v2
    if len(qd) == 4:
        yaw_rate = v1 + v2 - qd[3]
        twice = twice + inertia[3] * qd[2] * qd[2] + inertia[4] * yaw_rate * yaw_rate
        twice = twice + 2.0 * yaw_rate * (inertia[5] * v1 + inertia[6] * v2)
    return 0.5 * twice


def acceleration_terms(
    model: Model, cos_sin: CosSin, q: Sequence[Scalar], qd: Sequence[Scalar], tau: Sequence[Scalar]
) -> Terms:
    """Forward dynamics per joint component (floats or arrays): M^-1 (tau - bias)."""
    inertia, bias = model.dynamics_terms(cos_sin, q, qd)
    return solve_dynamics(inertia, bias, tau)


def joint_major(x: Any) -> np.ndarray:
    """(n, ...) contiguous copy of an (..., n) array; no copy if x is a view of one."""
    x = np.asarray(x, dtype=float)
    return np.ascontiguousarray(x.transpose((x.ndim - 1, *range(x.ndim - 1))))


def joint_last(x: np.ndarray) -> np.ndarray:
    """(..., n) view of an (n, ...) array."""
    return x.transpose((*range(1, x.ndim), 0))


def mass_matrix(model: Model, q: Any) -> np.ndarray:
    """(..., n, n) symmetric positive definite joint-space inertia M(q) (kg m^2, kg)."""
    a11, a12, a22, *rest = model.inertia_terms(array_cos_sin, columns(q))
    shape = np.shape(a11)
    matrix = np.zeros((*shape, model.n_joints, model.n_joints))
    matrix[..., 0, 0], matrix[..., 0, 1], matrix[..., 1, 0], matrix[..., 1, 1] = a11, a12, a12, a22
    if rest:
        quill, wrist, g1, g2 = rest
        matrix[..., 2, 2] = quill
        wrist_rate = np.array([1.0, 1.0, 0.0, -1.0])  # w = q1' + q2' - q4'
        matrix += np.multiply.outer(np.asarray(wrist), np.outer(wrist_rate, wrist_rate))
        coupling = np.zeros((*shape, 4))
        coupling[..., 0], coupling[..., 1] = g1, g2
        cross = coupling[..., :, None] * wrist_rate
        matrix += cross + np.swapaxes(cross, -1, -2)
    return matrix


def bias_forces(model: Model, q: Any, qd: Any) -> np.ndarray:
    """(..., n) Coriolis, centrifugal, gravity and friction forces: tau at q'' = 0."""
    return stacked(model.dynamics_terms(array_cos_sin, columns(q), columns(qd))[1])


def forward_dynamics(model: Model, q: Any, qd: Any, tau: Any) -> np.ndarray:
    """(..., n) joint accelerations q'' = M^-1 (tau - bias) (rad/s^2, m/s^2)."""
    return stacked(acceleration_terms(model, array_cos_sin, columns(q), columns(qd), columns(tau)))


def inverse_dynamics(model: Model, q: Any, qd: Any, qdd: Any) -> np.ndarray:
    """(..., n) joint efforts tau = M q'' + bias (N m, N m, N, N m)."""
    inertia, bias = model.dynamics_terms(array_cos_sin, columns(q), columns(qd))
    return stacked(apply_dynamics(inertia, bias, columns(qdd)))


def kinetic_energy(model: Model, q: Any, qd: Any) -> np.ndarray:
    """(...) kinetic energy 1/2 q'^T M q' (J)."""
    return kinetic_energy_terms(model.inertia_terms(array_cos_sin, columns(q)), columns(qd))


def potential_energy(model: Model, q: Any) -> np.ndarray:
    """(...) gravitational potential energy (J) relative to the joint-1 axis and d3 = 0."""
    return np.asarray(model.potential_energy_terms(array_cos_sin, columns(q)))


def load_dynamics(
    path: str | Path | None = None, arm_path: str | Path | None = None
) -> ScaraDynamics:
    """The AdeptThree dynamics from ``config/dynamics.yaml`` and l1, l2 of ``config/arm.yaml``."""
    geometry = load_model(arm_path)
    values = load_params_file(path or config_path("dynamics.yaml"))
    return ScaraDynamics.from_params(values, (geometry.l1, geometry.l2))


def load_chapter_arm(path: str | Path | None = None) -> TwoLinkArm:
    """The chapter's 2-link preset from the ``chapter`` section of ``config/dynamics.yaml``."""
    return TwoLinkArm.from_params(load_params_file(path or config_path("dynamics.yaml")))
