"""Message fields to core arrays, with the checks that make a request safe to solve."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point
from sensor_msgs.msg import JointState

from scara_ros.core.arm.kinematics import IK_METHODS, solve_ik_pose
from scara_ros.core.arm.model import JOINT_NAMES, ScaraModel, joint_errors
from scara_ros.core.outcome import ErrorCode, Verdict


def joint_vector(
    model: ScaraModel, values: Sequence[float], field: str, allow_empty: bool = False
) -> np.ndarray | Verdict | None:
    """``values`` as a (4,) array of joint values (rad, rad, m, rad), or the Verdict refusing
    them (INVALID_GOAL).

    An empty ``values`` is allowed (returned as None) when ``allow_empty``; then the values
    are a hint, checked for being finite but not against the joint limits.
    """
    q = np.asarray(values, dtype=float)
    if allow_empty and q.size == 0:
        return None
    if q.shape != (len(JOINT_NAMES),):
        names = ", ".join(JOINT_NAMES)
        return _invalid(f"{field} has {q.size} values; expected {len(JOINT_NAMES)} ({names})")
    if allow_empty:
        ok = bool(np.isfinite(q).all())
        return q if ok else _invalid(f"{field} must be finite, got {q.tolist()}")
    problem = joint_errors(model, q[np.newaxis])[0]
    return q if not problem else _invalid(f"{field}: {problem}")


def joint_order(
    names: Sequence[str], allow_partial: bool = False, partial_parameter: str = ""
) -> list[int | None] | Verdict:
    """The one rule for joint names in a message: for joint1..joint4, the index of its values
    in ``names`` (None: left out, allowed only with ``allow_partial``), or INVALID_JOINTS.

    ``names`` must be distinct joint names; ``partial_parameter`` names the parameter that
    would allow leaving joints out, for the reason.
    """
    names = list(names)
    unknown = [name for name in names if name not in JOINT_NAMES]
    if unknown or len(set(names)) != len(names):
        reason = f"joint names {names} must be distinct names of {', '.join(JOINT_NAMES)}"
        return Verdict(ErrorCode.INVALID_JOINTS, reason)
    missing = [name for name in JOINT_NAMES if name not in names]
    if missing and not allow_partial:
        unless = f" and {partial_parameter} is false" if partial_parameter else ""
        reason = f"joint names {names} leave out {', '.join(missing)}{unless}"
        return Verdict(ErrorCode.INVALID_JOINTS, reason)
    return [names.index(name) if name in names else None for name in JOINT_NAMES]


def joint_state_arrays(msg: JointState) -> tuple[np.ndarray, np.ndarray] | Verdict:
    """Positions and velocities of joint1..joint4 from a JointState in any joint order.

    Missing velocities count as zero. Refused (INVALID_GOAL) when a joint is missing, the
    arrays are short, or a value is not finite.
    """
    index = {name: i for i, name in enumerate(msg.name)}
    missing = [name for name in JOINT_NAMES if name not in index]
    if missing:
        return _invalid(f"joint_states lacks {', '.join(missing)}")
    order = [index[name] for name in JOINT_NAMES]
    if len(msg.position) <= max(order):
        return _invalid(
            f"joint_states has {len(msg.position)} positions for {len(msg.name)} names"
        )
    q = np.asarray(msg.position, dtype=float)[order]
    qd = np.zeros(len(JOINT_NAMES))
    if len(msg.velocity) > max(order):
        qd = np.asarray(msg.velocity, dtype=float)[order]
    if not (np.isfinite(q).all() and np.isfinite(qd).all()):
        return _invalid("joint_states holds non-finite values")
    return q, qd


def _invalid(reason: str) -> Verdict:
    return Verdict(ErrorCode.INVALID_GOAL, reason)


def solve_pose(
    model: ScaraModel,
    point: Point,
    yaw: float,
    elbow: str,
    method: str = "",
    seed: Sequence[float] | None = None,
) -> list[float] | Verdict:
    """IK of one tool pose given as message fields: the joint values, or the Verdict why not.

    An empty ``method`` is the default, geometric.
    """
    position = (point.x, point.y, point.z)
    method = method or IK_METHODS[0]
    return solve_ik_pose(model, position, yaw, elbow, method, seed)


def stamp(seconds: float) -> Time:
    """A stamp of ``seconds``."""
    result = Time()
    set_time(result, round(seconds * 1e9))
    return result


def set_time(stamp: Time, nanoseconds: int) -> None:
    stamp.sec, stamp.nanosec = divmod(nanoseconds, 1_000_000_000)
