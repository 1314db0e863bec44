"""Jerk-limited joint motion of the AdeptThree through ruckig (no ROS imports).

Joint vectors are (q1, q2, d3, q4) in (rad, rad, m, rad); their rates are per s, s^2 and s^3.
Plan time t (s) is 0 at the current state. A plan is a chain of ruckig trajectories
(:class:`Segment`): it starts exactly at the current state, which may be moving, ends at rest,
and keeps every joint within its position, velocity, acceleration and jerk limits (ruckig's
jerk is piecewise constant; a velocity above a scaled limit at t = 0 is braked down first).

- ``simultaneous``: one time-synchronised segment; all joints start at t = 0 and arrive
  together at the plan's duration.
- ``sequential``: joint 1 moves while the others rest, then joint 2, 3 and 4; a joint already
  within ``goal_tolerance`` of its target is skipped (it ends where it is); each moving
  joint takes its own time-optimal move. If the arm is moving, a first segment brakes every
  joint to rest as fast as its limits allow (active joint -1), then the sequence starts
  from where the arm stopped.
- waypoints: segment k runs from waypoint k-1 to waypoint k, through which the arm passes at
  rest; a requested time from start stretches the segment to arrive then (ruckig's
  ``minimum_duration``), or, if the limits need longer, the waypoint is reported late.

Each segment brings its joints to within ruckig's precision (1e-8 rad or m, 1e-8 per s) of
its goal, so a goal on a limit may be passed by that much; the next segment starts exactly
at the goal. A plan from a moving state that cannot stop inside the joint limits is
refused. A current position outside a limit (an overshoot of the simulated arm, say) is
accepted: the plan goes no further out than it starts, and the target must be inside. The
segments are chained here: ruckig's own waypoint input is never used (the community build
sends such requests to a remote server).
"""

from __future__ import annotations

import bisect
import math
import re
import threading
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import ruckig

from scara_ros.core.model import (
    JOINT_NAMES,
    ScaraModel,
    joint_error,
    joint_errors,
    joint_vector_error,
    load_model,
)
from scara_ros.core.params import (
    ConfigError,
    ParamSpec,
    check_params,
    config_path,
    load_params_file,
)

MODES = ("simultaneous", "sequential")
ALL_JOINTS = -1  # Segment.active_joint when every joint may move
_DOFS = len(JOINT_NAMES)
_ZEROS = (0.0,) * _DOFS
_RUCKIG_SUCCESS = (ruckig.Result.Working, ruckig.Result.Finished)
_RUCKIG_PRECISION = 1e-8  # rad or m: ruckig's p_precision, how far a final position may miss
_JERK_NUDGE = 1.0 - 1e-9  # jerk limit factor of the retry in _with_nudged_jerk
_LATE_SLACK = 1e-9  # s: an arrival this close after its requested time is on time (rounding)
RUCKIG_MAX_DURATION = 7.6e3  # s: ruckig's numerical limit of a trajectory's duration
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

MOTION_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec(
        "motion.max_acceleration",
        "joint acceleration limits (rad/s^2, rad/s^2, m/s^2, rad/s^2), > 0",
        kind=list,
    ),
    ParamSpec(
        "motion.max_jerk", "joint jerk limits (rad/s^3, rad/s^3, m/s^3, rad/s^3), > 0", kind=list
    ),
    ParamSpec(
        "motion.goal_tolerance",
        "a final joint value this close to its target counts as arrived (rad or m), > 0",
        minimum=0.0,
    ),
    ParamSpec(
        "motion.velocity_command_timeout",
        "the arm comes to rest when velocity commands stop for longer than this (s), > 0",
        minimum=0.0,
    ),
    ParamSpec(
        "motion.max_duration",
        "longest motion accepted (s): a goal or trajectory that needs longer is refused",
        minimum=0.0,
        maximum=RUCKIG_MAX_DURATION,
    ),
)

_LIMIT_PARAMS = {
    "max_acceleration": "motion.max_acceleration",
    "max_jerk": "motion.max_jerk",
    "goal_tolerance": "motion.goal_tolerance",
    "velocity_command_timeout": "motion.velocity_command_timeout",
    "max_duration": "motion.max_duration",
}


@dataclass(frozen=True, eq=False)
class MotionLimits:
    """Joint limits for motion: the model's position and speed limits and ``motion.*``.

    ``max_acceleration`` (rad/s^2, rad/s^2, m/s^2, rad/s^2) and ``max_jerk`` (per s^3) are
    read-only float arrays of shape (4,); ``goal_tolerance`` (rad or m),
    ``velocity_command_timeout`` (s) and ``max_duration`` (s, at most ruckig's 7.6e3 s) are
    > 0. Construction raises :class:`ConfigError`.
    """

    model: ScaraModel
    max_acceleration: np.ndarray
    max_jerk: np.ndarray
    goal_tolerance: float
    velocity_command_timeout: float
    max_duration: float

    def __post_init__(self) -> None:
        for field in ("max_acceleration", "max_jerk"):
            vector = _positive_vector(_LIMIT_PARAMS[field], getattr(self, field))
            object.__setattr__(self, field, vector)
        for field in ("goal_tolerance", "velocity_command_timeout", "max_duration"):
            _check_positive(_LIMIT_PARAMS[field], getattr(self, field))
        if self.max_duration > RUCKIG_MAX_DURATION:
            raise ConfigError(
                f"motion.max_duration = {self.max_duration} s is above ruckig's limit"
                f" {RUCKIG_MAX_DURATION:g} s"
            )

    @classmethod
    def from_params(cls, values: Mapping[str, Any], model: ScaraModel) -> MotionLimits:
        """Build from dotted parameter values (``MOTION_PARAMS``); raise ConfigError if bad."""
        checked = check_params(MOTION_PARAMS, values)
        return cls(model, **{field: checked[name] for field, name in _LIMIT_PARAMS.items()})

    @property
    def lower(self) -> np.ndarray:
        """Lower position limits (rad, rad, m, rad), from the model."""
        return self.model.lower

    @property
    def upper(self) -> np.ndarray:
        """Upper position limits (rad, rad, m, rad), from the model."""
        return self.model.upper

    @property
    def max_velocity(self) -> np.ndarray:
        """Speed limits (rad/s, rad/s, m/s, rad/s), from the model."""
        return self.model.max_velocity


def _check_positive(name: str, value: float) -> None:
    if not (math.isfinite(value) and value > 0.0):
        raise ConfigError(f"{name} = {value} must be finite and > 0")


def _positive_vector(name: str, value: Any) -> np.ndarray:
    try:
        vector = np.array(value, dtype=float)
    except (TypeError, ValueError) as error:
        raise ConfigError(f"{name} = {value!r} must be a list of 4 numbers") from error
    if vector.shape != (_DOFS,):
        raise ConfigError(f"{name} = {value!r} must be a list of 4 numbers")
    for joint, limit in enumerate(vector.tolist()):
        _check_positive(f"{name}[{joint}] ({JOINT_NAMES[joint]})", limit)
    vector.setflags(write=False)
    return vector


def load_motion_limits(
    path: str | Path | None = None, model: ScaraModel | None = None
) -> MotionLimits:
    """Read the limits from a params file, by default ``config/motion.yaml`` and arm.yaml."""
    values = load_params_file(path or config_path("motion.yaml"))
    return MotionLimits.from_params(values, model or load_model())


@dataclass(frozen=True, eq=False)
class JointSample:
    """Joint position (rad, rad, m, rad), velocity (per s), acceleration (per s^2): (..., 4)."""

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray

    @classmethod
    def at_rest(cls, position: Any) -> JointSample:
        """The arm standing still at ``position`` (rad, rad, m, rad)."""
        position = np.array(position, dtype=float)
        return cls(position, np.zeros_like(position), np.zeros_like(position))


class Segment(NamedTuple):
    """One ruckig trajectory of a plan, from plan time ``start_time`` for ``duration`` (s).

    It ends at rest at ``final`` (rad, rad, m, rad). ``trajectory`` is ruckig's, in segment
    time; ``active_joint`` is -1 when every joint follows it, or 1-4 when only that joint
    does and the others rest at ``final``.
    """

    start_time: float
    duration: float
    active_joint: int
    final: np.ndarray
    trajectory: ruckig.Trajectory

    @property
    def end_time(self) -> float:
        """Plan time (s) at which the segment ends."""
        return self.start_time + self.duration


@dataclass(frozen=True, eq=False)
class Plan:
    """Segments chained from the current state (t = 0) to rest at ``final`` at ``duration``.

    Sampling clamps t to [0, duration]; at a segment boundary the later segment is used.
    """

    segments: tuple[Segment, ...]

    @property
    def duration(self) -> float:
        """Time (s) from the current state to rest at ``final``."""
        return self.segments[-1].end_time

    @property
    def final(self) -> np.ndarray:
        """Joint positions at the end (rad, rad, m, rad)."""
        return self.segments[-1].final

    def sample(self, t: float) -> JointSample:
        """The planned state at plan time ``t`` (s), arrays (4,)."""
        segment, local_time = self._segment_at(t)
        state = [np.array(x) for x in segment.trajectory.at_time(local_time)]
        if segment.active_joint != ALL_JOINTS:
            joint = segment.active_joint - 1
            rest = (segment.final, np.zeros(_DOFS), np.zeros(_DOFS))
            for values, resting in zip(state, rest, strict=True):
                values[:joint], values[joint + 1 :] = resting[:joint], resting[joint + 1 :]
        return JointSample(*state)

    def sample_many(self, times: Any) -> JointSample:
        """The planned states at an array (...) of plan times (s), shape (..., 4), vectorised."""
        times = np.clip(np.asarray(times, dtype=float), 0.0, self.duration)
        return _evaluate(self._pieces, times)

    def active_joint(self, t: float) -> int:
        """1-4: the only joint moving at plan time ``t`` (s, sequential); -1: any may move."""
        return self._segment_at(t)[0].active_joint

    def _segment_at(self, t: float) -> tuple[Segment, float]:
        t = min(max(t, 0.0), self.duration)
        segment = self.segments[bisect.bisect_right(self._start_times, t) - 1]
        return segment, t - segment.start_time

    @cached_property
    def _start_times(self) -> list[float]:
        return [segment.start_time for segment in self.segments]

    @cached_property
    def _pieces(self) -> np.ndarray:
        """(5, 4, K) plan start time (s), p, v, a, j of every constant-jerk piece per joint."""
        pieces = np.concatenate([_segment_pieces(s) for s in self.segments], axis=-1)
        np.maximum.accumulate(pieces[0], axis=-1, out=pieces[0])  # ulp rounding at joints
        return pieces


def _segment_pieces(segment: Segment) -> np.ndarray:
    """(5, 4, 10) the pieces of a segment's joints, start times in plan time (s)."""
    profiles = segment.trajectory.profiles[0]
    moving = range(_DOFS) if segment.active_joint == ALL_JOINTS else [segment.active_joint - 1]
    pieces = np.array(
        [
            _profile_pieces(profiles[j]) if j in moving else _rest_pieces(segment.final[j])
            for j in range(_DOFS)
        ]
    ).transpose(1, 0, 2)
    pieces[0] = segment.start_time + np.minimum(pieces[0], segment.duration)
    return pieces


def _profile_pieces(profile: Any) -> list[list[float]]:
    """Start (s), p, v, a, j of one joint's ruckig profile: 2 braking, 7 phases, then hold."""
    brake = profile.brake
    phase_starts = np.cumsum([brake.duration, *profile.t]).tolist()
    return [
        [0.0, brake.t[0], *phase_starts],
        [*brake.p, *profile.p],
        [*brake.v, *profile.v],
        [*brake.a, *profile.a],
        [*brake.j, *profile.j, 0.0],
    ]


def _rest_pieces(position: float) -> list[list[float]]:
    """Start (s), p, v, a, j of a joint resting at ``position``, in the layout above."""
    return [[0.0] * 10, [position] * 10, [0.0] * 10, [0.0] * 10, [0.0] * 10]


def _evaluate(pieces: np.ndarray, times: np.ndarray) -> JointSample:
    """States (..., 4) at plan times (...) (s) from constant-jerk pieces (5, 4, K)."""
    starts, position, velocity, acceleration, jerk = pieces
    flat = times.ravel()
    piece = np.stack([np.searchsorted(row, flat, side="right") - 1 for row in starts], -1)
    joint = np.arange(_DOFS)
    tau = flat[:, None] - starts[joint, piece]
    p, v, a, j = (x[joint, piece] for x in (position, velocity, acceleration, jerk))
    state = np.stack(
        [
            p + tau * (v + tau * (a / 2.0 + tau * j / 6.0)),
            v + tau * (a + tau * j / 2.0),
            a + tau * j,
        ]
    )
    return JointSample(*state.reshape(3, *times.shape, _DOFS))


@dataclass(frozen=True)
class LateWaypoint:
    """A waypoint (0-based ``index``) reached after its requested time from start (s)."""

    index: int
    requested_time: float
    arrival_time: float

    @property
    def delay(self) -> float:
        """How much later than requested the arm arrives (s)."""
        return self.arrival_time - self.requested_time


@dataclass(frozen=True)
class PlanResult:
    """``plan`` if ``success``, else None and ``reason`` naming the problem and the limit.

    ``late``: waypoints that the limits do not let the arm reach at their requested times.
    """

    success: bool
    reason: str
    plan: Plan | None
    late: tuple[LateWaypoint, ...] = ()


class _RefusedError(Exception):
    """A request that cannot be planned; the message is the PlanResult reason."""


class _State(NamedTuple):
    """Joint position, velocity and acceleration as lists of 4 floats (SI, see module)."""

    position: Sequence[float]
    velocity: Sequence[float]
    acceleration: Sequence[float]


def _at_rest(position: Sequence[float]) -> _State:
    return _State(position, _ZEROS, _ZEROS)


def _is_moving(state: _State) -> bool:
    return any(state.velocity) or any(state.acceleration)


def scaling_error(velocity_scaling: float) -> str:
    """'' if ``velocity_scaling`` is in (0, 1], else why it is refused."""
    if 0.0 < velocity_scaling <= 1.0:
        return ""
    return f"velocity_scaling = {velocity_scaling} must be in (0, 1]"


def effective_velocity_scaling(requested: float) -> tuple[float, str]:
    """The scaling to plan with and '' (0, unset in a ROS message, means 1.0), or the reason."""
    if requested == 0.0:
        return 1.0, ""
    reason = scaling_error(requested)
    return requested, reason and f"{reason} (or 0 for 1.0)"


def _float_array(name: str, value: Any) -> np.ndarray:
    """``value`` as a float array; raise _RefusedError naming ``name`` if it is not numeric."""
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise _RefusedError(f"{name} {value!r} is not numeric") from None


def _joint_list(name: str, value: Any) -> list[float]:
    """``value`` as 4 finite floats; raise _RefusedError naming ``name`` otherwise."""
    array = _float_array(name, value)
    if array.shape != (_DOFS,):
        raise _RefusedError(f"{name} has shape {array.shape}, expected (4,): (q1, q2, d3, q4)")
    values = array.tolist()
    if not all(map(math.isfinite, values)):
        raise _RefusedError(f"{name} {values} is not finite (NaN or infinite)")
    return values


def _checked_state(prefix: str, state: JointSample) -> _State:
    """``state`` as lists of 4 finite floats; raise _RefusedError naming the bad field."""
    return _State(
        _joint_list(f"{prefix}position", state.position),
        _joint_list(f"{prefix}velocity", state.velocity),
        _joint_list(f"{prefix}acceleration", state.acceleration),
    )


def _position_list(model: ScaraModel, name: str, value: Any) -> list[float]:
    """``value`` as 4 floats within the joint limits; raise _RefusedError otherwise."""
    position = _joint_list(name, value)
    if not _within(model, position):
        error = joint_vector_error(model, position)
        raise _RefusedError(f"{name} outside the joint limits: {error}")
    return position


def _within(model: ScaraModel, position: Sequence[float]) -> bool:
    """True if every joint value is within its limits (a loop: twice as fast as all())."""
    for value, (lower, upper) in zip(position, model.bounds, strict=True):
        if not lower <= value <= upper:
            return False
    return True


def _checked_waypoints(model: ScaraModel, waypoints: Any) -> list[list[float]]:
    """(M >= 1, 4) waypoints within the joint limits as lists; raise _RefusedError otherwise."""
    array = _float_array("waypoints", waypoints)
    if array.ndim != 2 or array.shape[1] != _DOFS or len(array) == 0:
        raise _RefusedError(f"waypoints have shape {array.shape}, expected (M, 4) with M >= 1")
    for index, error in enumerate(joint_errors(model, array)):
        if error:
            raise _RefusedError(f"waypoint {index}: {error}")
    return array.tolist()


def _checked_times(times: Any, count: int, max_duration: float) -> list[float] | None:
    """Requested times from start (s), finite, in [0, max_duration] and increasing; raise
    _RefusedError if not."""
    if times is None:
        return None
    array = _float_array("times_from_start", times)
    if array.shape != (count,):
        raise _RefusedError(f"times_from_start has shape {array.shape}, expected ({count},)")
    values = array.tolist()
    if not all(math.isfinite(t) and t >= 0.0 for t in values):
        raise _RefusedError(f"times_from_start {values} s must be finite and >= 0")
    if values[-1] > max_duration:
        raise _RefusedError(
            f"times_from_start [{count - 1}] = {values[-1]:g} s is beyond"
            f" motion.max_duration = {max_duration:g} s"
        )
    for index in range(1, count):
        if not values[index] > values[index - 1]:
            raise _RefusedError(
                f"times_from_start must increase: [{index}] = {values[index]} s is not after"
                f" [{index - 1}] = {values[index - 1]} s"
            )
    return values


def _late_waypoints(
    segments: Sequence[Segment], times: Sequence[float] | None
) -> tuple[LateWaypoint, ...]:
    """The waypoints that ``segments`` reach after their requested ``times`` (s)."""
    if times is None:
        return ()
    return tuple(
        LateWaypoint(index, requested, segment.end_time)
        for index, (segment, requested) in enumerate(zip(segments, times, strict=True))
        if segment.end_time > requested + _LATE_SLACK
    )


def _first_line(error: Exception) -> str:
    return str(error).strip().splitlines()[0]


def _ruckig_input(
    limits: MotionLimits,
    interface: ruckig.ControlInterface,
    synchronization: ruckig.Synchronization,
) -> ruckig.InputParameter:
    """A ruckig input with the joint limits, control interface and synchronisation set."""
    params = ruckig.InputParameter(_DOFS)
    params.control_interface = interface
    params.synchronization = synchronization
    params.max_velocity = limits.max_velocity.tolist()
    params.max_acceleration = limits.max_acceleration.tolist()
    params.max_jerk = limits.max_jerk.tolist()
    return params


def _with_nudged_jerk(params: ruckig.InputParameter, call: Callable[[], Any]) -> Any:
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


def _ruckig_call(params: ruckig.InputParameter, call: Callable[[], Any]) -> None:
    """``call()``, a ruckig calculation on ``params`` (see _with_nudged_jerk); raise
    _RefusedError with the reason if it fails, whatever the result code."""
    try:
        result = _with_nudged_jerk(params, call)
    except ruckig.RuckigError as error:
        raise _RefusedError(f"ruckig refused the input: {_first_line(error)}") from None
    except ValueError as error:  # a code its Python enum lacks: "-101 is not a valid Result"
        code = re.match(r"\s*(-?\d+)", str(error))
        raise _RefusedError(_ruckig_failure(int(code[1]) if code else None)) from None
    if result not in _RUCKIG_SUCCESS:
        raise _RefusedError(_ruckig_failure(int(result.value)))


def _ruckig_failure(code: int | None) -> str:
    """Why ruckig failed, from its result ``code`` (None: unknown)."""
    return f"ruckig failed with result {code}: {_RUCKIG_ERRORS.get(code, 'unknown error')}"


def _set_current(params: ruckig.InputParameter, state: _State) -> None:
    params.current_position, params.current_velocity, params.current_acceleration = state


def _velocity_input(limits: MotionLimits) -> ruckig.InputParameter:
    """Velocity-interface input: each joint reaches its target velocity (0: rest) as fast as
    its limits allow, unsynchronised."""
    return _ruckig_input(limits, ruckig.ControlInterface.Velocity, ruckig.Synchronization.No)


def _limit_overrun(
    model: ScaraModel, trajectory: ruckig.Trajectory, start: Sequence[float]
) -> str:
    """'' if no joint of ``trajectory`` goes beyond its limits (or, where its ``start`` is
    already outside, beyond its start); else the furthest value of each joint that does."""
    messages = []
    for joint, (extrema, (lower, upper)) in enumerate(
        zip(trajectory.position_extrema, model.bounds, strict=True)
    ):
        if extrema.min < lower or extrema.max > upper:  # rare: check in detail
            messages.append(_overrun(model, joint, extrema, start[joint]))
    return "; ".join(message for message in messages if message)


def _overrun(model: ScaraModel, joint: int, extrema: Any, start: float) -> str:
    """'' if a joint's position ``extrema`` from ``start`` go no further out than the limits
    or than the start; else the limit that the furthest value passes."""
    lower, upper = model.bounds[joint]
    if extrema.min < min(lower, start) - _RUCKIG_PRECISION:
        return joint_error(model, joint, extrema.min)
    if extrema.max > max(upper, start) + _RUCKIG_PRECISION:
        return joint_error(model, joint, extrema.max)
    return ""


class Planner:
    """Plans under one set of limits, reusing its ruckig objects; use one per thread.

    Each plan owns new ruckig trajectories, so the next call does not change it.
    """

    def __init__(self, limits: MotionLimits) -> None:
        self.limits = limits
        self._ruckig = ruckig.Ruckig(_DOFS)
        self._max_velocity = limits.max_velocity.tolist()
        self._move_input = _ruckig_input(
            limits, ruckig.ControlInterface.Position, ruckig.Synchronization.Time
        )
        self._stop_input = _velocity_input(limits)

    def move(
        self,
        current: JointSample,
        target: Any,
        mode: str = "simultaneous",
        velocity_scaling: float = 1.0,
    ) -> PlanResult:
        """Plan from ``current`` to rest at ``target`` (rad, rad, m, rad); see the module."""
        try:
            start = self._start(current, velocity_scaling)
            goal = _position_list(self.limits.model, "target", target)
            if mode not in MODES:
                raise _RefusedError(f"unknown mode {mode!r}, expected one of {', '.join(MODES)}")
            if mode == "sequential":
                segments = self._sequential(start, goal)
            else:
                segments = [self._reach(start, goal, 0.0)]
            self._check_duration(segments[-1].end_time)
        except _RefusedError as refusal:
            return PlanResult(False, str(refusal), None)
        return PlanResult(True, "", Plan(tuple(segments)))

    def waypoints(
        self,
        current: JointSample,
        waypoints: Any,
        times_from_start: Any = None,
        velocity_scaling: float = 1.0,
    ) -> PlanResult:
        """Plan from ``current`` through (M, 4) waypoints, at rest at each, optionally timed.

        ``times_from_start`` (M,) (s, increasing): where the limits allow, waypoint k is
        reached exactly then; where not, as soon as they allow, and it is listed as late.
        """
        try:
            start = self._start(current, velocity_scaling)
            goals = _checked_waypoints(self.limits.model, waypoints)
            times = _checked_times(times_from_start, len(goals), self.limits.max_duration)
            segments = self._through(start, goals, times)
            self._check_duration(segments[-1].end_time)
        except _RefusedError as refusal:
            return PlanResult(False, str(refusal), None)
        return PlanResult(True, "", Plan(tuple(segments)), _late_waypoints(segments, times))

    def restart(
        self,
        plan: Plan,
        current: JointSample,
        times_from_start: Sequence[float] | None = None,
        velocity_scaling: float = 1.0,
    ) -> PlanResult:
        """The waypoint ``plan`` (of :meth:`waypoints`, same arguments) as if planned from
        ``current`` instead: its first segment planned anew, and each later one shifted in
        time where that is exact, planned anew where not, until the timing is as before.

        A late segment lasts as long as its limits need wherever it starts, so a shift keeps
        it exact; a plan whose points are all late or all on time costs one or two ruckig
        calculations, however many waypoints it has.
        """
        times = times_from_start
        try:
            start = self._start(current, velocity_scaling)
            first = plan.segments[0].final.tolist()
            segments = [self._reach(start, first, 0.0, None if times is None else times[0])]
            for index, stale in enumerate(plan.segments[1:], start=1):
                clock = segments[-1].end_time
                if abs(clock - stale.start_time) <= _LATE_SLACK:  # in step again
                    segments += plan.segments[index:]
                    break
                requested = None if times is None else times[index]
                previous = plan.segments[index - 1].final.tolist()
                segments.append(self._retimed(stale, previous, clock, requested))
            self._check_duration(segments[-1].end_time)
        except _RefusedError as refusal:
            return PlanResult(False, str(refusal), None)
        return PlanResult(True, "", Plan(tuple(segments)), _late_waypoints(segments, times))

    def _retimed(
        self, stale: Segment, previous: list[float], clock: float, requested: float | None
    ) -> Segment:
        """Waypoint segment ``stale`` (from rest at ``previous``) started at plan time
        ``clock`` (s) instead, to arrive at ``requested`` (s) if it can."""
        lasts_as_needed = requested is None or stale.end_time > requested + _LATE_SLACK
        if lasts_as_needed and (requested is None or requested - clock <= stale.duration):
            return stale._replace(start_time=clock)
        minimum = max(requested - clock, 0.0)
        return self._reach(_at_rest(previous), stale.final.tolist(), clock, minimum)

    def _start(self, current: JointSample, velocity_scaling: float) -> _State:
        """The checked current state; sets the scaled speed limits for this plan."""
        reason = scaling_error(velocity_scaling)
        if reason:
            raise _RefusedError(reason)
        self._move_input.max_velocity = [velocity_scaling * v for v in self._max_velocity]
        return _checked_state("current ", current)

    def _sequential(self, start: _State, goal: list[float]) -> list[Segment]:
        """Brake to rest if moving, then move each joint not within tolerance, 1 to 4.

        One unsynchronised ruckig calculation gives every joint its time-optimal move from
        rest; segment k replays joint k's profile while the others rest.
        """
        segments = [self._stop(start)] if _is_moving(start) else []
        position = segments[0].final.tolist() if segments else list(start.position)
        tolerance = self.limits.goal_tolerance
        movers = [
            joint for joint in range(_DOFS) if abs(goal[joint] - position[joint]) > tolerance
        ]
        if not movers:
            return segments or [self._stop(start)]
        targets = [goal[j] if j in movers else position[j] for j in range(_DOFS)]
        trajectory = self._move(_at_rest(position), targets, ruckig.Synchronization.No)
        durations = trajectory.independent_min_durations
        clock = segments[0].duration if segments else 0.0
        final = np.array(position)
        for joint in movers:
            final = final.copy()
            final[joint] = targets[joint]
            segments.append(Segment(clock, durations[joint], joint + 1, final, trajectory))
            clock += durations[joint]
        return segments

    def _through(
        self, start: _State, goals: list[list[float]], times: list[float] | None
    ) -> list[Segment]:
        """Segments from ``start`` through each goal at rest, each at its time if it can."""
        segments, clock = [], 0.0
        for index, goal in enumerate(goals):
            minimum = None if times is None else max(times[index] - clock, 0.0)
            segment = self._reach(start, goal, clock, minimum)
            clock = segment.end_time
            segments.append(segment)
            start = _at_rest(goal)
        return segments

    def _reach(
        self,
        start: _State,
        goal: list[float],
        start_time: float,
        minimum_duration: float | None = None,
    ) -> Segment:
        """Time-synchronised segment from ``start`` to rest at ``goal``, at least as long as
        ``minimum_duration`` (s) if given."""
        trajectory = self._move(start, goal, ruckig.Synchronization.Time, minimum_duration)
        return Segment(start_time, trajectory.duration, ALL_JOINTS, np.array(goal), trajectory)

    def _move(
        self,
        start: _State,
        goal: list[float],
        synchronization: ruckig.Synchronization,
        minimum_duration: float | None = None,
    ) -> ruckig.Trajectory:
        """Ruckig trajectory from ``start`` to rest at ``goal`` (see :meth:`_calculate`)."""
        params = self._move_input
        _set_current(params, start)
        params.target_position = goal
        params.synchronization = synchronization
        params.minimum_duration = minimum_duration
        return self._calculate(params, start.position)

    def _stop(self, start: _State) -> Segment:
        """Segment at t = 0 that brings every joint to rest as fast as its limits allow."""
        _set_current(self._stop_input, start)
        trajectory = self._calculate(self._stop_input, start.position)
        final = np.array(trajectory.at_time(trajectory.duration)[0])
        return Segment(0.0, trajectory.duration, ALL_JOINTS, final, trajectory)

    def _calculate(
        self, params: ruckig.InputParameter, start: Sequence[float]
    ) -> ruckig.Trajectory:
        """A new ruckig trajectory for ``params``, within the joint limits and
        ``max_duration``, or _RefusedError."""
        trajectory = ruckig.Trajectory(_DOFS)
        _ruckig_call(params, lambda: self._ruckig.calculate(params, trajectory))
        overrun = _limit_overrun(self.limits.model, trajectory, start)
        if overrun:
            raise _RefusedError(f"the arm is moving too fast to stop within its limits: {overrun}")
        self._check_duration(trajectory.duration)
        return trajectory

    def _check_duration(self, duration: float) -> None:
        """Raise _RefusedError if a motion of ``duration`` (s) is longer than allowed."""
        if duration > self.limits.max_duration:
            raise _RefusedError(
                f"the motion takes {duration:.6g} s, longer than motion.max_duration ="
                f" {self.limits.max_duration:g} s"
            )


class _ThreadPlanner(threading.local):
    """The Planner of each thread (ruckig objects must not be shared between threads)."""

    planner: Planner | None = None


_THREAD = _ThreadPlanner()


def planner_for(limits: MotionLimits) -> Planner:
    """This thread's Planner for ``limits`` (made anew when the limits object changes)."""
    planner = _THREAD.planner
    if planner is None or planner.limits is not limits:
        planner = _THREAD.planner = Planner(limits)
    return planner


def plan_move(
    limits: MotionLimits,
    current: JointSample,
    target: Any,
    mode: str = "simultaneous",
    velocity_scaling: float = 1.0,
) -> PlanResult:
    """Plan from ``current`` to rest at ``target`` (rad, rad, m, rad); see the module."""
    return planner_for(limits).move(current, target, mode, velocity_scaling)


def plan_waypoints(
    limits: MotionLimits,
    current: JointSample,
    waypoints: Any,
    times_from_start: Any = None,
    velocity_scaling: float = 1.0,
) -> PlanResult:
    """Plan from ``current`` through (M, 4) waypoints; see :meth:`Planner.waypoints`."""
    return planner_for(limits).waypoints(current, waypoints, times_from_start, velocity_scaling)


class VelocityFollower:
    """Tracks commanded joint velocities in steps of ``dt`` (s): online ruckig, velocity mode.

    Commands are scaled down as a whole, keeping their direction, until every |qdot_i| <=
    max_velocity_i. Each joint changes speed as fast as its acceleration and jerk limits
    allow (no synchronisation, so that no joint brakes later than it could). Limit rule: a
    joint's target velocity towards a position limit becomes 0 whenever, after this step,
    braking at full acceleration and jerk would no longer stop it inside that limit; so a
    joint that starts where it can stop always stops at or before its limits. Commands away
    from a limit always pass. ``velocity_command_timeout`` s after the last command the
    target becomes 0 and the arm comes to rest. ``time`` (s) counts the steps since reset.
    Starts at rest at the origin, clipped into the limits; not thread-safe.
    """

    def __init__(self, limits: MotionLimits, dt: float) -> None:
        if not (math.isfinite(dt) and dt > 0.0):
            raise ConfigError(f"velocity follower step dt = {dt} s must be finite and > 0")
        self.limits, self.dt = limits, dt
        self._ruckig = ruckig.Ruckig(_DOFS, dt)
        self._input = _velocity_input(limits)
        self._output = ruckig.OutputParameter(_DOFS)
        self._stop_ruckig = ruckig.Ruckig(_DOFS)
        self._stop_input = _velocity_input(limits)
        self._stop_trajectory = ruckig.Trajectory(_DOFS)
        self._max_velocity = limits.max_velocity.tolist()
        self.reset(JointSample.at_rest(np.clip(0.0, limits.lower, limits.upper)))

    def reset(self, state: JointSample) -> str:
        """Continue from ``state`` with target velocity 0 at time 0; '' or why refused."""
        try:
            start = _checked_state("", state)
        except _RefusedError as refusal:
            return str(refusal)
        _set_current(self._input, start)
        self._ruckig.reset()
        self.time, self._command, self._command_time = 0.0, list(_ZEROS), 0.0
        return ""

    def set_target_velocity(self, qdot: Any) -> str:
        """Command joint velocities (rad/s, rad/s, m/s, rad/s) from now; '' or why refused.

        A refused command changes nothing (nor does it restart the timeout).
        """
        try:
            velocity = _joint_list("target velocity", qdot)
        except _RefusedError as refusal:
            return str(refusal)
        excess = max(abs(v) / limit for v, limit in zip(velocity, self._max_velocity, strict=True))
        scale = 1.0 / max(excess, 1.0)
        self._command, self._command_time = [scale * v for v in velocity], self.time
        return ""

    def step(self) -> JointSample:
        """Advance ``dt`` towards the target velocity within the limits; the new state."""
        timed_out = self.time - self._command_time > self.limits.velocity_command_timeout
        target = list(_ZEROS) if timed_out else self._command
        self._advance(target)
        limited = self._limited(target)
        if limited != target:
            self._advance(limited)
        self._output.pass_to_input(self._input)
        self.time += self.dt
        output = self._output
        return JointSample(
            np.array(output.new_position),
            np.array(output.new_velocity),
            np.array(output.new_acceleration),
        )

    def _advance(self, target: list[float]) -> None:
        self._input.target_velocity = target
        _with_nudged_jerk(self._input, lambda: self._ruckig.update(self._input, self._output))

    def _limited(self, target: list[float]) -> list[float]:
        """``target`` with 0 for each joint that could no longer stop before the limit it
        heads for, braking from the state after this step."""
        output, stop = self._output, self._stop_input
        stop.current_position = output.new_position
        stop.current_velocity = output.new_velocity
        stop.current_acceleration = output.new_acceleration
        _with_nudged_jerk(stop, lambda: self._stop_ruckig.calculate(stop, self._stop_trajectory))
        extrema = self._stop_trajectory.position_extrema
        return [
            0.0 if (v > 0.0 and e.max > upper) or (v < 0.0 and e.min < lower) else v
            for v, e, (lower, upper) in zip(target, extrema, self.limits.model.bounds, strict=True)
        ]
