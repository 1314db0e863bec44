"""Forward and inverse kinematics, Jacobians and resolved rates of the AdeptThree SCARA.

Frames (REP 103): the base frame has its origin where the joint-1 axis meets the floor plane
z = 0, z up. Joint vector q = (q1, q2, d3, q4) in (rad, rad, m, rad). The tool frame sits at
the tool point with rotation Rz(yaw) Rx(pi): its z axis, the approach vector, is (0, 0, -1).
Derived from the chapter's D-H rows (product in :func:`forward_transform`):

    x = l1 cos q1 + l2 cos(q1 + q2),  y = l1 sin q1 + l2 sin(q1 + q2),
    z = d1 - d3 - d4,                 yaw = q1 + q2 - q4.

Arrays: the last axis is the joint or coordinate axis, leading axes are batch axes.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import reduce
from typing import Any, NamedTuple

import numpy as np

from scara_ros.core.arm.model import (
    ScaraModel,
    columns_within_limits,
    distinct_numbers,
    in_limits,
    joint_error,
    joint_vector_error,
)
from scara_ros.core.arrays import Scalar, cos_sin
from scara_ros.core.names import ELBOWS, IK_METHODS
from scara_ros.core.outcome import ErrorCode, Verdict

TWO_PI = 2.0 * np.pi
_BATCH_CHUNK = 16384  # IK poses per numpy pass: 128 KiB temporaries, well inside an L2 cache
_DISTANCE_TIE = 1e-9  # rad^2: branch distances to the seed this close tie; right wins


def wrap_angle(angle: Any) -> np.ndarray:
    """Angle (rad) moved by whole turns into [-pi, pi]."""
    angle = np.asarray(angle, dtype=float)
    return angle - TWO_PI * np.rint(angle * (1.0 / TWO_PI))


# --- elementwise primitives -------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Primitives:
    """The elementwise operations that the per-pose formulas use, for one scalar type.

    Each formula is written once against these: :data:`FLOAT_PRIMITIVES` run it on Python
    floats (one pose, free of numpy's per-call overhead), :data:`ARRAY_PRIMITIVES` on (N,)
    numpy arrays (a batch). Both propagate NaN and infinities as numpy does, so both paths
    give the same results up to the rounding of the transcendental functions (libm and
    numpy's SIMD kernels may round them an ulp apart); only sqrt and arccos outside their
    domain and sin and cos of an infinity would raise on floats, and the formulas pass them
    non-negative, clipped or finite values. Angles are in rad.
    """

    sqrt: Callable[[Scalar], Scalar]
    sin: Callable[[Scalar], Scalar]
    cos: Callable[[Scalar], Scalar]
    arccos: Callable[[Scalar], Scalar]
    arctan2: Callable[[Scalar, Scalar], Scalar]
    rint: Callable[[Scalar], Scalar]  # nearest whole number, halves to even
    ceil: Callable[[Scalar], Scalar]
    maximum: Callable[[Scalar, Scalar], Scalar]
    clip: Callable[[Scalar, float, float], Scalar]
    isfinite: Callable[[Scalar], Scalar]
    where: Callable[[Scalar, Scalar, Scalar], Scalar]  # (condition, if true, if false)
    # (mask, values, function): values with function applied where mask, evaluated there only
    apply_where: Callable[[Scalar, Scalar, Callable[[Scalar], Scalar]], Scalar]


def _float_rint(value: float) -> float:
    return round(value) if math.isfinite(value) else value


def _float_ceil(value: float) -> float:
    return math.ceil(value) if math.isfinite(value) else value


def _float_maximum(a: float, b: float) -> float:
    return a if a >= b or math.isnan(a) else b  # NaN on either side wins, as in np.maximum


def _float_clip(value: float, low: float, high: float) -> float:
    return min(max(value, low), high)  # NaN stays NaN: max and min keep their first argument


def _float_where(condition: bool, if_true: float, if_false: float) -> float:
    return if_true if condition else if_false


def _float_apply_where(mask: bool, value: float, function: Callable[[float], float]) -> float:
    return function(value) if mask else value


def _array_apply_where(
    mask: np.ndarray, values: np.ndarray, function: Callable[[np.ndarray], np.ndarray]
) -> np.ndarray:
    """Writes into ``values``: callers pass a temporary of their own."""
    if mask.any():
        values[mask] = function(values[mask])
    return values


FLOAT_PRIMITIVES = Primitives(
    math.sqrt,
    math.sin,
    math.cos,
    math.acos,
    math.atan2,
    _float_rint,
    _float_ceil,
    _float_maximum,
    _float_clip,
    math.isfinite,
    _float_where,
    _float_apply_where,
)
ARRAY_PRIMITIVES = Primitives(
    np.sqrt,
    np.sin,
    np.cos,
    np.arccos,
    np.arctan2,
    np.rint,
    np.ceil,
    np.maximum,
    np.clip,
    np.isfinite,
    np.where,
    _array_apply_where,
)


# --- forward kinematics -----------------------------------------------------------------------


def dh_transform(theta: Any, d: Any, a: float, alpha: float) -> np.ndarray:
    """(..., 4, 4) standard D-H link transform Rz(theta) Tz(d) Tx(a) Rx(alpha) (rad, m)."""
    theta, d = np.broadcast_arrays(np.asarray(theta, dtype=float), np.asarray(d, dtype=float))
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    transform = np.zeros((*theta.shape, 4, 4))
    transform[..., 0, :] = np.stack([ct, -st * ca, st * sa, a * ct], axis=-1)
    transform[..., 1, :] = np.stack([st, ct * ca, -ct * sa, a * st], axis=-1)
    transform[..., 2, 1], transform[..., 2, 2], transform[..., 2, 3] = sa, ca, d
    transform[..., 3, 3] = 1.0
    return transform


def forward_transform(model: ScaraModel, q: Any) -> np.ndarray:
    """(..., 4, 4) base-to-tool transform: the product of the chapter's four D-H matrices.

    Rows (theta, d, a, alpha): (q1, d1, l1, 0), (q2, 0, l2, pi), (0, d3, 0, 0), (q4, d4, 0, 0).
    """
    return reduce(np.matmul, _link_transforms(model, q))


def link_points(model: ScaraModel, q: Any) -> np.ndarray:
    """(..., 5, 3) points that draw the arm (m, base frame): the joint-1 axis on the floor
    and at the shoulder height d1, the elbow, the wrist (the quill's top, at d1) and the
    tool point, from the same D-H chain as :func:`forward_transform`."""
    transform = None
    origins = []
    for link in _link_transforms(model, q):
        transform = link if transform is None else transform @ link
        origins.append(transform[..., :3, 3])
    elbow, wrist, _, tool = origins
    floor = np.zeros_like(elbow)
    shoulder = floor.copy()
    shoulder[..., 2] = model.d1
    return np.stack([floor, shoulder, elbow, wrist, tool], axis=-2)


def _link_transforms(model: ScaraModel, q: Any) -> tuple[np.ndarray, ...]:
    q1, q2, d3, q4 = np.moveaxis(np.asarray(q, dtype=float), -1, 0)
    return (
        dh_transform(q1, model.d1, model.l1, 0.0),
        dh_transform(q2, 0.0, model.l2, np.pi),
        dh_transform(np.zeros_like(d3), d3, 0.0, 0.0),
        dh_transform(q4, model.d4, 0.0, 0.0),
    )


def forward(model: ScaraModel, q: Any) -> tuple[np.ndarray, np.ndarray]:
    """Closed-form FK: tool point (..., 3) in m (base frame) and yaw (...,) in rad, [-pi, pi]."""
    q = np.asarray(q, dtype=float)
    q12 = np.add(q[..., 0], q[..., 1], out=np.empty(q.shape[:-1]))
    c1, s1 = cos_sin(q[..., 0])
    c12, s12 = cos_sin(q12)
    position = np.empty((*q.shape[:-1], 3))
    for out, link1, link2 in ((position[..., 0], c1, c12), (position[..., 1], s1, s12)):
        link1 *= model.l1
        link2 *= model.l2
        np.add(link1, link2, out=out)
    np.subtract(model.d1 - model.d4, q[..., 2], out=position[..., 2])
    return position, wrap_angle(np.subtract(q12, q[..., 3], out=q12))


def tool_quaternion(yaw: Any) -> np.ndarray:
    """(..., 4) unit quaternion (x, y, z, w) of the tool rotation Rz(yaw) Rx(pi), yaw in rad.

    Rz(yaw) Rx(pi) = (0, 0, sin(yaw/2), cos(yaw/2)) * (1, 0, 0, 0) = (cos, sin, 0, 0)(yaw/2).
    """
    half = 0.5 * np.asarray(yaw, dtype=float)
    quaternion = np.zeros((*half.shape, 4))
    quaternion[..., 0] = np.cos(half)
    quaternion[..., 1] = np.sin(half)
    return quaternion


# --- inverse kinematics -----------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class IKResult:
    """IK solutions q (N, 4), NaN where success (N,) is False; reasons '' or what failed."""

    q: np.ndarray
    success: np.ndarray
    reasons: tuple[str, ...]


class _Branch(NamedTuple):
    """One elbow branch as joint values, floats (one pose) or (N,) arrays."""

    q1: Scalar
    q2: Scalar
    d3: Scalar
    q4: Scalar


@dataclass(eq=False)
class _Target:
    """One pose or a batch: the inputs and the quantities both elbow branches share."""

    x: Scalar  # m
    y: Scalar  # m
    z: Scalar  # m
    yaw: Scalar  # rad, as requested: what a refusal quotes
    wrist_yaw: Scalar  # rad, the yaw moved into [-pi, pi] where it was beyond: what q4 uses
    seed: Sequence[Scalar] | None  # seed joints (q1, q2, d3, q4), None for zero
    r2: Scalar  # squared distance from the joint-1 axis (m^2)
    c2: Scalar  # cos q2 by the cosine law (eqs. 17 and 26), clipped into [-1, 1]
    theta2: Scalar  # |q2| = arccos(c2) (eqs. 18 and 27)
    s2: Scalar  # |sin q2|
    d3: Scalar  # m

    def reference(self, joint: int) -> Scalar:
        """The seed's value of ``joint``, 0 without a seed."""
        return 0.0 if self.seed is None else self.seed[joint]


class _Solution(NamedTuple):
    """Both paths' common outcome: every branch tried, the one chosen, and its success."""

    target: _Target
    branches: dict[str, _Branch]
    chosen: _Branch
    success: Scalar


def solve_ik(
    model: ScaraModel,
    position: Any,
    yaw: Any,
    elbow: str = "",
    method: str = "geometric",
    seed: Any = None,
) -> IKResult:
    """Joint vectors placing the tool point at ``position`` (N, 3) m with ``yaw`` (N,) rad.

    ``elbow``: "right" (q2 >= 0: seen from above, the elbow is right of the line from the
    joint-1 axis to the wrist), "left" (q2 <= 0), or "" for the branch within the joint limits
    nearest to ``seed`` (N, 4) (Euclidean distance over q1, q2, q4; d3 is the same on both),
    default the zero configuration; "right" where the distances tie within rounding.
    ``method``: "geometric" (eqs. 15-21) or "algebraic" (eqs. 22-34); both give q2 by the
    cosine law and arccos, and differ in q1. The chapter takes q1 from arcsin, which cannot
    give angles beyond +-90 deg; both methods here feed the sine and the cosine that the
    method itself supplies to atan2 instead, which is right in every quadrant:

    - geometric: q1 = alpha -+ beta (right / left), alpha = atan2(y, x); beta, the triangle's
      angle at joint 1, from sin beta = l2 sin|q2| / r (sine rule, eq. 20) and
      cos beta = (r^2 + l1^2 - l2^2) / (2 l1 r) (cosine law), both times r > 0;
    - algebraic: s1 from eq. 33, s1 = (y (l1 + l2 c2) - x l2 s2) / r^2, and c1 from eq. 29,
      c1 = (x + l2 s1 s2) / (l1 + l2 c2), with eq. 33 substituted and r^2 =
      (l1 + l2 c2)^2 + (l2 s2)^2 used to cancel l1 + l2 c2, which vanishes on the reachable
      circle r^2 = l2^2 - l1^2 when l2 > l1: c1 = (x (l1 + l2 c2) + y l2 s2) / r^2.

    q1 and q4 = q1 + q2 - yaw are moved by whole turns to the value nearest the seed's, then
    into the joint limits if whole turns can do it; d3 = d1 - d4 - z. Targets up to
    ``reach_tolerance`` outside |l1 - l2| <= r <= l1 + l2 are clipped onto it.

    One pose (N = 1) is solved in Python floats, a batch with numpy; the formulas are shared.
    """
    target = np.atleast_2d(np.asarray(position, dtype=float))
    if target.ndim != 2 or target.shape[1] != 3:
        raise ValueError(f"position has shape {target.shape}, expected (N, 3)")
    count = len(target)
    yaw = _broadcast(yaw, (count,))
    if seed is not None:
        seed = _broadcast(seed, (count, 4))
    if count == 1:
        seed_row = None if seed is None else seed[0].tolist()
        q = solve_ik_pose(model, target[0].tolist(), yaw.item(), elbow, method, seed_row)
        if isinstance(q, Verdict):
            return IKResult(np.full((1, 4), np.nan), np.array([False]), (q.reason,))
        return IKResult(np.array([q]), np.array([True]), ("",))
    option_error = _option_error(elbow, method)
    if option_error:
        return IKResult(
            np.full((count, 4), np.nan), np.zeros(count, bool), (option_error,) * count
        )
    with np.errstate(invalid="ignore", over="ignore"):  # as the float path: NaN and inf fail
        return _solve_batch(model, target, yaw, seed, elbow, method)


def solve_ik_pose(
    model: ScaraModel,
    position: Sequence[float],
    yaw: float,
    elbow: str = "",
    method: str = "geometric",
    seed: Sequence[float] | None = None,
) -> list[float] | Verdict:
    """``solve_ik`` of one pose in Python floats, no numpy: the fast path of the nodes.

    position (x, y, z) m, yaw rad, seed (q1, q2, d3, q4) or None. Returns the joint values,
    or the INVALID_GOAL Verdict that says why there are none.
    """
    option_error = _option_error(elbow, method)
    if option_error:
        return Verdict(ErrorCode.INVALID_GOAL, option_error)
    seed = None if seed is None else list(seed)
    target = _planar_target(FLOAT_PRIMITIVES, model, *position, yaw, seed)
    solution = _solve(FLOAT_PRIMITIVES, model, target, elbow, method)
    if solution.success:
        return list(solution.chosen)
    reason = _failure_reason(
        model,
        _pose_inputs(target),
        _in_reach(model, target.r2),
        math.sqrt(target.r2),
        {side: list(branch) for side, branch in solution.branches.items()},
    )
    return Verdict(ErrorCode.INVALID_GOAL, reason)


def elbow_branch(
    model: ScaraModel,
    point: Sequence[Scalar],
    yaw: Scalar,
    elbow: str,
    seed: Sequence[Scalar],
) -> tuple[Scalar, Scalar, Scalar, Scalar]:
    """Joints (q1, q2, d3, q4) of the ``elbow`` branch ("right" or "left") for the tool point
    (x, y, z) m with ``yaw`` rad, unchecked: no reach or limit test, for poses already
    checked (a path). Floats for one pose, or (N,) arrays; ``seed`` (q1, q2, d3, q4) likewise.

    q1 and q4 take the turn nearest the seed's, as in :func:`solve_ik`, by its geometric
    method.
    """
    ops = FLOAT_PRIMITIVES if isinstance(point[0], float) else ARRAY_PRIMITIVES
    target = _planar_target(ops, model, *point, yaw, seed)
    return tuple(_branch(ops, model, target, elbow, "geometric"))


def _broadcast(value: Any, shape: tuple[int, ...]) -> np.ndarray:
    """``value`` as a float array of ``shape`` by numpy broadcasting (cheap if no copy is due)."""
    array = np.asarray(value, dtype=float)
    if array.shape == shape:
        return array
    if (1,) * (len(shape) - array.ndim) + array.shape == shape:
        return array.reshape(shape)  # only leading axes of length 1 are missing
    return np.broadcast_to(array, shape)


def _option_error(elbow: str, method: str) -> str:
    if elbow not in ELBOWS:
        return f"elbow {elbow!r} is not one of {', '.join(map(repr, ELBOWS))}"
    if method not in IK_METHODS:
        return f"method {method!r} is not one of {', '.join(map(repr, IK_METHODS))}"
    return ""


def _solve_batch(
    model: ScaraModel,
    position: np.ndarray,
    yaw: np.ndarray,
    seed: np.ndarray | None,
    elbow: str,
    method: str,
) -> IKResult:
    """A batch with numpy: position (N, 3) m, yaw (N,) rad, seed (N, 4) or None.

    Solved _BATCH_CHUNK poses at a time, so that the temporaries stay in the CPU cache.
    """
    count = len(position)
    q, success, failures = np.empty((count, 4)), np.empty(count, bool), {}
    for start in range(0, count, _BATCH_CHUNK):
        rows = slice(start, start + _BATCH_CHUNK)
        seed_rows = None if seed is None else tuple(seed[rows].T)
        target = _planar_target(ARRAY_PRIMITIVES, model, *position[rows].T, yaw[rows], seed_rows)
        solution = _solve(ARRAY_PRIMITIVES, model, target, elbow, method)
        for joint, column in enumerate(solution.chosen):
            q[rows, joint] = column
        success[rows] = solution.success
        failed = np.flatnonzero(~solution.success)
        if len(failed):
            q[start + failed] = np.nan
            reasons = _failure_reasons(model, solution, failed)
            failures.update(zip((start + failed).tolist(), reasons, strict=True))
    return IKResult(q, success, _reasons(count, failures))


def _reasons(count: int, failures: dict[int, str]) -> tuple[str, ...]:
    """'' for each of ``count`` poses but the failed ones, ``failures`` by row."""
    if not failures:
        return ("",) * count
    reasons = [""] * count
    for row, reason in failures.items():
        reasons[row] = reason
    return tuple(reasons)


def _planar_target(
    ops: Primitives,
    model: ScaraModel,
    x: Scalar,
    y: Scalar,
    z: Scalar,
    yaw: Scalar,
    seed: Sequence[Scalar] | None,
) -> _Target:
    """The shared quantities of target (x, y, z) m, yaw rad and seed joints (or None)."""
    r2 = x * x + y * y
    c2 = ops.clip((r2 - (model.l1**2 + model.l2**2)) * (0.5 / (model.l1 * model.l2)), -1.0, 1.0)
    s2 = ops.sqrt((1.0 - c2) * (1.0 + c2))  # 1 - c2^2 would lose digits near c2 = +-1
    d3 = (model.d1 - model.d4) - z
    wrist_yaw = _yaw_on_the_circle(ops, yaw)
    return _Target(x, y, z, yaw, wrist_yaw, seed, r2, c2, ops.arccos(c2), s2, d3)


def _yaw_on_the_circle(ops: Primitives, yaw: Scalar) -> Scalar:
    """``yaw`` (rad) moved into [-pi, pi] where it is finite and beyond, else unchanged.

    sin and cos reduce a huge yaw exactly; fmod by the float 2 pi would not (its error of
    2.4e-16 rad grows with the number of turns: 0.04 rad at 1e15 rad).
    """
    beyond = ops.isfinite(yaw) & (abs(yaw) > math.pi)
    finite = ops.where(beyond, yaw, 0.0)  # sin and cos of an infinity raise on floats
    return ops.where(beyond, ops.arctan2(ops.sin(finite), ops.cos(finite)), yaw)


def _solve(
    ops: Primitives, model: ScaraModel, target: _Target, elbow: str, method: str
) -> _Solution:
    """The requested branch, or for elbow "" the valid one nearest the seed."""
    usable = _in_reach(model, target.r2)
    if target.seed is not None:
        q1, q2, d3, q4 = target.seed  # a sum is finite only if its terms are: one test
        usable = usable & ops.isfinite(q1 + q2 + d3 + q4)
    sides = (elbow,) if elbow else ELBOWS[:2]
    branches = {side: _branch(ops, model, target, side, method) for side in sides}
    valid = {side: usable & columns_within_limits(model, b) for side, b in branches.items()}
    if elbow:
        return _Solution(target, branches, branches[elbow], valid[elbow])
    chosen, success = _nearest_valid_branch(ops, branches, valid, target.seed)
    return _Solution(target, branches, chosen, success)


def _in_reach(model: ScaraModel, r2: Scalar) -> Scalar:
    """True where the squared distance r2 (m^2) from the joint-1 axis is in the annulus."""
    outer = (model.reach_max + model.reach_tolerance) ** 2
    inner = max(model.reach_min - model.reach_tolerance, 0.0) ** 2
    return (r2 <= outer) & (r2 >= inner)


def _branch(
    ops: Primitives, model: ScaraModel, target: _Target, elbow: str, method: str
) -> _Branch:
    """Joint values of one elbow branch ("right": q2 >= 0, "left": q2 <= 0)."""
    right = elbow == "right"
    q2 = target.theta2 if right else -target.theta2
    l2s2 = target.s2 * (model.l2 if right else -model.l2)  # l2 sin q2
    q1 = _JOINT1_BY_METHOD[method](ops, model, target, l2s2)
    q1 = _nearest_turn_in_limits(ops, model, 0, q1, target.reference(0))
    q4 = _nearest_turn_in_limits(ops, model, 3, q1 + q2 - target.wrist_yaw, target.reference(3))
    return _Branch(q1, q2, target.d3, q4)


def _joint1_geometric(ops: Primitives, model: ScaraModel, target: _Target, l2s2: Scalar) -> Scalar:
    """q1 = alpha - beta: alpha = atan2(y, x), the target's direction (eq. 19), and beta =
    atan2(r sin beta, r cos beta) from the sine and cosine laws."""
    r_cos_beta = (target.r2 + (model.l1**2 - model.l2**2)) * (0.5 / model.l1)
    return ops.arctan2(target.y, target.x) - ops.arctan2(l2s2, r_cos_beta)


def _joint1_algebraic(ops: Primitives, model: ScaraModel, target: _Target, l2s2: Scalar) -> Scalar:
    """q1 = atan2(r^2 s1, r^2 c1) with s1 from eq. 33 and c1 from eq. 29 (see solve_ik)."""
    k = model.l1 + model.l2 * target.c2
    x, y = target.x, target.y
    return ops.arctan2(y * k - x * l2s2, x * k + y * l2s2)


_JOINT1_BY_METHOD = {"geometric": _joint1_geometric, "algebraic": _joint1_algebraic}


def _nearest_turn_in_limits(
    ops: Primitives, model: ScaraModel, joint: int, angle: Scalar, reference: Scalar
) -> Scalar:
    """angle + 2 pi k (rad) nearest ``reference``, moved by whole turns into the limits if
    they fit; where no whole turn fits, the value nearest ``reference`` stays."""
    lower, upper = model.bounds[joint]
    # beyond a turn outside the limits a reference picks the same turn, and stays exact
    reference = ops.clip(reference, lower - TWO_PI, upper + TWO_PI)
    angle = angle + TWO_PI * ops.rint((reference - angle) * (1.0 / TWO_PI))
    outside = (angle > upper) | (angle < lower)
    return ops.apply_where(
        outside, angle, lambda value: _turned_into_limits(ops, model, joint, value)
    )


def _turned_into_limits(ops: Primitives, model: ScaraModel, joint: int, angle: Scalar) -> Scalar:
    """``angle`` (rad) moved by the fewest whole turns into the limits, unchanged if none fit."""
    lower, upper = model.bounds[joint]
    down = ops.ceil(ops.maximum(angle - upper, 0.0) * (1.0 / TWO_PI))
    up = ops.ceil(ops.maximum(lower - angle, 0.0) * (1.0 / TWO_PI))
    shifted = angle + TWO_PI * (up - down)
    return ops.where(in_limits(model, joint, shifted), shifted, angle)


def _nearest_valid_branch(
    ops: Primitives,
    branches: dict[str, _Branch],
    valid: dict[str, Scalar],
    seed: Sequence[Scalar] | None,
) -> tuple[_Branch, Scalar]:
    """The valid branch nearest the seed, right on a tie, and whether either is valid."""
    right, left = branches["right"], branches["left"]
    right_nearer = _squared_distance(right, seed) <= _squared_distance(left, seed) + _DISTANCE_TIE
    take_right = ops.where(valid["left"], valid["right"] & right_nearer, valid["right"])
    chosen = _Branch(*map(ops.where, (take_right,) * len(right), right, left))
    return chosen, valid["right"] | valid["left"]


def _squared_distance(branch: _Branch, seed: Sequence[Scalar] | None) -> Scalar:
    """Squared distance (rad^2) of (q1, q2, q4) to the seed's, or to zero without a seed."""
    q1, q2, _, q4 = branch
    if seed is not None:
        q1, q2, q4 = q1 - seed[0], q2 - seed[1], q4 - seed[3]
    return q1 * q1 + q2 * q2 + q4 * q4


def _pose_inputs(target: _Target) -> list[Scalar]:
    """(x, y, z, yaw, seed q1 .. q4) of the target as requested, zeros for a missing seed."""
    seed = (0.0,) * 4 if target.seed is None else target.seed
    return [target.x, target.y, target.z, target.yaw, *seed]


def _failure_reasons(model: ScaraModel, solution: _Solution, rows: np.ndarray) -> list[str]:
    """Why each of ``rows`` of a batch has no solution, naming the limit it breaks."""
    r2 = solution.target.r2[rows]
    sides = solution.branches
    per_side = [_rows(branch, rows) for branch in sides.values()]
    solutions = [dict(zip(sides, row, strict=True)) for row in zip(*per_side, strict=True)]
    arguments = (
        _rows(_pose_inputs(solution.target), rows),
        _in_reach(model, r2).tolist(),
        np.sqrt(r2).tolist(),
        solutions,
    )
    return [_failure_reason(model, *row) for row in zip(*arguments, strict=True)]


def _rows(columns: Sequence[Scalar], rows: np.ndarray) -> list[list[float]]:
    """The values of (N,) array columns at ``rows``, one list per row; a float fills a column."""
    picked = [np.full(len(rows), c) if np.ndim(c) == 0 else c[rows] for c in columns]
    return np.column_stack(picked).tolist()


def _failure_reason(
    model: ScaraModel,
    inputs: list[float],
    in_reach: bool,
    radius: float,
    solutions: dict[str, list[float]],
) -> str:
    """Why one pose has no solution; ``inputs`` = (x, y, z, yaw, seed q1 .. q4)."""
    if not all(map(math.isfinite, inputs)):
        x, y, z, yaw, *seed = inputs
        return f"target [{x}, {y}, {z}] m, yaw {yaw} rad or seed {seed} is not finite"
    if not in_reach:
        return _reach_error(model, radius)
    stroke_error = joint_error(model, 2, next(iter(solutions.values()))[2])
    if stroke_error:
        return (
            f"target z = {inputs[2]:.6g} m is outside the stroke z_min .. z_max ="
            f" {model.z_min:.6g} .. {model.z_max:.6g} m ({stroke_error})"
        )
    return "; ".join(
        f"{side} elbow: {joint_vector_error(model, q)}" for side, q in solutions.items()
    )


def _reach_error(model: ScaraModel, radius: float) -> str:
    if radius > model.reach_max:
        bound, name, where = model.reach_max, "l1 + l2", "beyond the reach"
    else:
        bound, name, where = model.reach_min, "|l1 - l2|", "inside the inner reach"
    shown, limit = distinct_numbers(radius, bound)
    return (
        f"target {shown} m from the joint-1 axis is {where} {name} = {limit} m"
        f" (tolerance {model.reach_tolerance:g} m)"
    )


# --- Jacobians --------------------------------------------------------------------------------


def tool_configuration(model: ScaraModel, q: Any) -> np.ndarray:
    """(..., 6) tool configuration vector w = (x, y, z, 0, 0, exp(q4 / pi)) of eq. 40 (m, 1)."""
    q = np.asarray(q, dtype=float)
    w = np.zeros((*q.shape[:-1], 6))
    w[..., :3] = forward(model, q)[0]
    w[..., 5] = np.exp(q[..., 3] / np.pi)
    return w


def _position_jacobian(model: ScaraModel, q: np.ndarray) -> np.ndarray:
    """(..., 3, 4) d(x, y, z)/dq in the base frame (m/rad, and 1 for d3).

    cos and sin of q1 + q2 come from the angle-sum identities, not from the sum: where q1 is
    so large that q1 + q2 rounds to q1 (1e17 rad), the sum would make the planar block
    singular while its determinant, -l1 l2 sin q2, and so the damping, say it is not.
    """
    c1, s1 = np.cos(q[..., 0]), np.sin(q[..., 0])
    c2, s2 = np.cos(q[..., 1]), np.sin(q[..., 1])
    l2s12, l2c12 = model.l2 * (s1 * c2 + c1 * s2), model.l2 * (c1 * c2 - s1 * s2)
    jacobian = np.zeros((*q.shape[:-1], 3, 4))
    jacobian[..., 0, 0] = -model.l1 * s1 - l2s12
    jacobian[..., 0, 1] = -l2s12
    jacobian[..., 1, 0] = model.l1 * c1 + l2c12
    jacobian[..., 1, 1] = l2c12
    jacobian[..., 2, 2] = -1.0
    return jacobian


def tool_jacobian(model: ScaraModel, q: Any) -> np.ndarray:
    """(..., 6, 4) J = dw/dq of the tool configuration vector w (eqs. 41-42, Maple script)."""
    q = np.asarray(q, dtype=float)
    jacobian = np.zeros((*q.shape[:-1], 6, 4))
    jacobian[..., :3, :] = _position_jacobian(model, q)
    jacobian[..., 5, 3] = np.exp(q[..., 3] / np.pi) / np.pi
    return jacobian


def task_to_joint_rates(
    model: ScaraModel, q: Sequence[Scalar], task: Sequence[Scalar]
) -> tuple[Scalar, Scalar, Scalar, Scalar]:
    """Joint rates J^-1 task of task rates (vx, vy, vz, wz) (m/s, rad/s, or their
    derivatives) at joints q, by the exact inverse of the task Jacobian J; floats for one
    pose or (N,) arrays per component. The planar block's determinant is l1 l2 sin q2: near
    the elbow singularity the rates grow without bound (check the manipulability first)."""
    ops = FLOAT_PRIMITIVES if isinstance(q[0], float) else ARRAY_PRIMITIVES
    c1, s1, c12, s12 = _planar_cos_sin(ops, q)
    vx, vy, vz, wz = task
    determinant = model.l1 * model.l2 * ops.sin(q[1])
    q1dot = (model.l2 * c12 * vx + model.l2 * s12 * vy) / determinant
    q2dot = -((model.l1 * c1 + model.l2 * c12) * vx + (model.l1 * s1 + model.l2 * s12) * vy)
    q2dot = q2dot / determinant
    return q1dot, q2dot, -vz, q1dot + q2dot - wz


def task_acceleration_bias(
    model: ScaraModel, q: Sequence[Scalar], qdot: Sequence[Scalar]
) -> tuple[Scalar, Scalar, Scalar, Scalar]:
    """Jdot qdot of the task Jacobian (vx, vy, vz, wz) at joints q moving at qdot: the tool's
    acceleration (m/s^2, rad/s^2) when the joints do not accelerate, so that qddot =
    J^-1 (task acceleration - Jdot qdot). Floats or (N,) arrays per component."""
    ops = FLOAT_PRIMITIVES if isinstance(q[0], float) else ARRAY_PRIMITIVES
    c1, s1, c12, s12 = _planar_cos_sin(ops, q)
    w1, w12 = qdot[0] * qdot[0], (qdot[0] + qdot[1]) * (qdot[0] + qdot[1])
    ax = -model.l1 * c1 * w1 - model.l2 * c12 * w12
    ay = -model.l1 * s1 * w1 - model.l2 * s12 * w12
    return ax, ay, 0.0 * ax, 0.0 * ax


def _planar_cos_sin(ops: Primitives, q: Sequence[Scalar]) -> tuple[Scalar, ...]:
    """cos q1, sin q1, cos(q1 + q2), sin(q1 + q2)."""
    q12 = q[0] + q[1]
    return ops.cos(q[0]), ops.sin(q[0]), ops.cos(q12), ops.sin(q12)


def direct_jacobian(model: ScaraModel, q: Any) -> np.ndarray:
    """(..., 3, 3) the chapter's direct Jacobian: the top-left block d(x, y, z)/d(q1, q2, d3)."""
    return tool_jacobian(model, q)[..., :3, :3]


def direct_jacobian_determinant(model: ScaraModel, q: Any) -> np.ndarray:
    """(...,) det of the direct Jacobian: -1 times the planar 2x2 minor l1 l2 sin q2 (m^2)."""
    return -model.l1 * model.l2 * np.sin(np.asarray(q, dtype=float)[..., 1])


def geometric_jacobian(model: ScaraModel, q: Any) -> np.ndarray:
    """(..., 6, 4) joint rates to the tool twist (vx, vy, vz, wx, wy, wz), base frame.

    v is the velocity of the tool point (m/s); omega_z = dq1 + dq2 - dq4 (joint 4 turns about
    the downward tool axis), omega_x = omega_y = 0.
    """
    q = np.asarray(q, dtype=float)
    jacobian = np.zeros((*q.shape[:-1], 6, 4))
    jacobian[..., :3, :] = _position_jacobian(model, q)
    jacobian[..., 5, :] = (1.0, 1.0, 0.0, -1.0)
    return jacobian


def task_jacobian(model: ScaraModel, q: Any) -> np.ndarray:
    """(..., 4, 4) rows (vx, vy, vz, wz) of the geometric Jacobian: the SCARA's task space."""
    return geometric_jacobian(model, q)[..., [0, 1, 2, 5], :]


def manipulability(model: ScaraModel, q: Any) -> np.ndarray:
    """(...,) Yoshikawa sqrt(det(J J^T)) of the square task Jacobian, = l1 l2 |sin q2| (m^2)."""
    return np.abs(direct_jacobian_determinant(model, q))


def is_singular(model: ScaraModel, q: Any) -> np.ndarray:
    """(...,) True where manipulability is below ``model.manipulability_threshold``."""
    return manipulability(model, q) < model.manipulability_threshold


# --- resolved rates ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class VelocityResult:
    """Joint rates qdot (..., 4) (rad/s, m/s), zero where success (...,) is False.

    ``damped``: damped least squares was used; ``scale``: the factor in (0, 1] applied to keep
    every |qdot_i| <= max_velocity_i; ``reasons``: '' or what failed, in C order of the rows.
    """

    qdot: np.ndarray
    damped: np.ndarray
    scale: np.ndarray
    success: np.ndarray
    reasons: tuple[str, ...]


def damping_squared(model: ScaraModel, q: Any) -> np.ndarray:
    """(...,) lambda^2 (m^2) of damped least squares, Nakamura-Hanafusa / Chiaverini style.

    lambda^2 = damping^2 (1 - (w / w0)^2) for manipulability w below the threshold w0, else 0:
    zero at the threshold, growing smoothly to damping^2 at the singularity. damping and w0
    are ``velocity.damping`` and ``velocity.manipulability_threshold`` of the model.
    """
    ratio = manipulability(model, q) / model.manipulability_threshold
    return np.where(ratio < 1.0, model.damping**2 * (1.0 - ratio * ratio), 0.0)


def joint_velocities_for_twist(model: ScaraModel, q: Any, twist: Any) -> VelocityResult:
    """Joint rates for a tool twist (..., 4) = (vx, vy, vz, wz) (m/s, rad/s, base frame).

    qdot = J^T (J J^T + lambda^2 I)^-1 twist with the (vx, vy, vz, wz) task Jacobian J, which
    is J^-1 twist where lambda = 0 (see :func:`damping_squared`). Then the whole vector is
    scaled by one factor so that |qdot_i| <= max_velocity_i, keeping its direction. Rows
    with a non-finite q or twist, or a twist so large that its rates overflow, fail and get
    qdot = 0.
    """
    q, twist = np.broadcast_arrays(np.asarray(q, dtype=float), np.asarray(twist, dtype=float))
    finite = np.isfinite(q).all(axis=-1) & np.isfinite(twist).all(axis=-1)
    safe_q = np.where(finite[..., None], q, 0.0)
    jacobian = task_jacobian(model, safe_q)
    jacobian_t = np.swapaxes(jacobian, -1, -2)
    lambda2 = damping_squared(model, safe_q)
    gram = jacobian @ jacobian_t + lambda2[..., None, None] * np.eye(4)
    with np.errstate(over="ignore", invalid="ignore"):  # overflow is a failure, found below
        safe_twist = np.where(finite[..., None], twist, 0.0)
        qdot = (jacobian_t @ np.linalg.solve(gram, safe_twist[..., None]))[..., 0]
        scale = 1.0 / np.maximum(np.max(np.abs(qdot) / model.max_velocity, axis=-1), 1.0)
        qdot *= scale[..., None]
    success = finite & np.isfinite(qdot).all(axis=-1)
    qdot[~success] = 0.0
    reasons = _rate_failure_reasons(q, twist, finite, success)
    return VelocityResult(qdot, (lambda2 > 0.0) & finite, scale, success, reasons)


def _rate_failure_reasons(
    q: np.ndarray, twist: np.ndarray, finite: np.ndarray, success: np.ndarray
) -> tuple[str, ...]:
    reasons = [""] * finite.size
    rows_q, rows_twist = q.reshape(-1, 4), twist.reshape(-1, 4)
    for row in np.flatnonzero(~success.ravel()):
        given_q, given_twist = rows_q[row].tolist(), rows_twist[row].tolist()
        if finite.ravel()[row]:
            reasons[row] = f"joint rates for twist {given_twist} overflow"
        else:
            reasons[row] = f"joint vector {given_q} or twist {given_twist} is not finite"
    return tuple(reasons)
