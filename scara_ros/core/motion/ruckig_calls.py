"""Calls into ruckig with the checks and error handling every planner here needs (no ROS).

Joint vectors are (q1, q2, d3, q4) in (rad, rad, m, rad); rates per s, s^2 and s^3.
A refusal is a :class:`~scara_ros.core.outcome.RefusedError` whose message names the problem
and the limit.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

import numpy as np
import ruckig

from scara_ros.core.arm.model import JOINT_NAMES
from scara_ros.core.motion.limits import RUCKIG_MAX_DURATION, MotionLimits
from scara_ros.core.outcome import RefusedError
from scara_ros.core.sample import JointSample

DOFS = len(JOINT_NAMES)
ZEROS = (0.0,) * DOFS
RUCKIG_PRECISION = 1e-8  # rad or m: ruckig's p_precision, how far a final position may miss
_RUCKIG_SUCCESS = (ruckig.Result.Working, ruckig.Result.Finished)
_JERK_NUDGE = 1.0 - 1e-9  # jerk limit factor of the retry in with_nudged_jerk
# ruckig's Result codes (result.hpp); the Python enum of ruckig 0.19 lacks some of them
_RUCKIG_ERRORS = {
    -1: "error",
    -100: "invalid input",
    -101: f"the trajectory would last longer than ruckig's limit of {RUCKIG_MAX_DURATION:g} s",
    -102: "positional limits",
    -104: "a zero limit",
    -110: "error in the execution time calculation",
    -111: "error in the synchronization calculation",
}


class RuckigState(NamedTuple):
    """Joint position, velocity and acceleration as lists of 4 floats (SI, see module)."""

    position: Sequence[float]
    velocity: Sequence[float]
    acceleration: Sequence[float]


def rest_state(position: Sequence[float]) -> RuckigState:
    return RuckigState(position, ZEROS, ZEROS)


def is_moving(state: RuckigState) -> bool:
    return any(state.velocity) or any(state.acceleration)


def float_array(name: str, value: Any) -> np.ndarray:
    """``value`` as a float array; raise RefusedError naming ``name`` if it is not numeric."""
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise RefusedError(f"{name} {value!r} is not numeric") from None


def joint_list(name: str, value: Any) -> list[float]:
    """``value`` as 4 finite floats; raise RefusedError naming ``name`` otherwise."""
    array = float_array(name, value)
    if array.shape != (DOFS,):
        raise RefusedError(f"{name} has shape {array.shape}, expected (4,): (q1, q2, d3, q4)")
    values = array.tolist()
    if not all(map(math.isfinite, values)):
        raise RefusedError(f"{name} {values} is not finite (NaN or infinite)")
    return values


def checked_state(prefix: str, state: JointSample) -> RuckigState:
    """``state`` as lists of 4 finite floats; raise RefusedError naming the bad field."""
    return RuckigState(
        joint_list(f"{prefix}position", state.position),
        joint_list(f"{prefix}velocity", state.velocity),
        joint_list(f"{prefix}acceleration", state.acceleration),
    )


def first_line(error: Exception) -> str:
    return str(error).strip().splitlines()[0]


def ruckig_input(
    limits: MotionLimits,
    interface: ruckig.ControlInterface,
    synchronization: ruckig.Synchronization,
) -> ruckig.InputParameter:
    """A ruckig input with the joint limits, control interface and synchronisation set."""
    params = ruckig.InputParameter(DOFS)
    params.control_interface = interface
    params.synchronization = synchronization
    params.max_velocity = limits.max_velocity.tolist()
    params.max_acceleration = limits.max_acceleration.tolist()
    params.max_jerk = limits.max_jerk.tolist()
    return params


def with_nudged_jerk(params: ruckig.InputParameter, call: Callable[[], Any]) -> Any:
    """``call()``; if ruckig raises, once more with ``params``' jerk limits 1e-9 lower.

    Ruckig 0.19 fails on inputs exactly on a boundary between its profile types, which round
    limits make likely (a 0.2 rad move from rest at 10 rad/s^2 and 100 rad/s^3); the slightly
    stricter limits move the input off the boundary. A second failure propagates.
    """
    try:
        return call()
    except ruckig.RuckigError:
        jerk = params.max_jerk
        params.max_jerk = [_JERK_NUDGE * j for j in jerk]
        try:
            return call()
        finally:
            params.max_jerk = jerk


def ruckig_call(params: ruckig.InputParameter, call: Callable[[], Any]) -> None:
    """``call()``, a ruckig calculation on ``params`` (see with_nudged_jerk); raise
    RefusedError with the reason if it fails, whatever the result code."""
    try:
        result = with_nudged_jerk(params, call)
    except ruckig.RuckigError as error:
        raise RefusedError(f"ruckig refused the input: {first_line(error)}") from None
    except ValueError as error:  # a code its Python enum lacks: "-101 is not a valid Result"
        code = re.match(r"\s*(-?\d+)", str(error))
        raise RefusedError(ruckig_failure(int(code[1]) if code else None)) from None
    if result not in _RUCKIG_SUCCESS:
        raise RefusedError(ruckig_failure(int(result.value)))


def ruckig_failure(code: int | None) -> str:
    """Why ruckig failed, from its result ``code`` (None: unknown)."""
    return f"ruckig failed with result {code}: {_RUCKIG_ERRORS.get(code, 'unknown error')}"


def set_current(params: ruckig.InputParameter, state: RuckigState) -> None:
    params.current_position, params.current_velocity, params.current_acceleration = state


def velocity_input(limits: MotionLimits) -> ruckig.InputParameter:
    """Velocity-interface input: each joint reaches its target velocity (0: rest) as fast as
    its limits allow, unsynchronised."""
    return ruckig_input(limits, ruckig.ControlInterface.Velocity, ruckig.Synchronization.No)
