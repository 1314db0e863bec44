"""Jerk-limited joint motion plans of the AdeptThree through ruckig (no ROS imports).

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
- waypoints: segment k runs from waypoint k-1 to waypoint k, which the arm passes with a
  velocity and an acceleration (estimated from the requested times by
  :func:`waypoint_states`, from velocities if given; the acceleration no larger than the
  jerk limit lets a joint pass at that velocity within its speed limit; at rest where there
  are no times, and at the first and last waypoint); a requested time from start stretches
  the segment to arrive then (ruckig's ``minimum_duration``), or, if the limits need
  longer, the waypoint is reported late. A waypoint state with which a segment would leave
  the joint limits on its way is dropped: the arm passes that waypoint at rest.

Each segment brings its joints to within ruckig's precision (1e-8 rad or m, 1e-8 per s) of
its goal, so a goal on a limit may be passed by that much; the next segment starts exactly
at the goal. A plan from a moving state that cannot stop inside the joint limits is
refused. A current position outside a limit (an overshoot of the simulated arm, say) is
accepted: the plan goes no further out than it starts, and the target must be inside. The
segments are chained here: ruckig's own waypoint input is never used (the community build
sends such requests to a remote server).
"""

from __future__ import annotations

import math
import threading
from collections.abc import Sequence
from typing import Any

import numpy as np
import ruckig

from scara_ros.core.arm.model import ScaraModel, joint_error, joint_errors, joint_vector_error
from scara_ros.core.motion.limits import MotionLimits, scaling_error
from scara_ros.core.motion.plan import ALL_JOINTS, LateWaypoint, Plan, PlanResult, Segment
from scara_ros.core.motion.ruckig_calls import (
    DOFS,
    RUCKIG_PRECISION,
    ZEROS,
    RuckigState,
    checked_state,
    float_array,
    is_moving,
    joint_list,
    rest_state,
    ruckig_call,
    ruckig_input,
    set_current,
    velocity_input,
)
from scara_ros.core.names import MODES
from scara_ros.core.outcome import RefusedError
from scara_ros.core.sample import JointSample

_LATE_SLACK = 1e-9  # s: an arrival this close after its requested time is on time (rounding)
_PASSING_MARGIN = 1.0 - 1e-9  # factor of passing_acceleration's bound (see there)


def _position_list(model: ScaraModel, name: str, value: Any) -> list[float]:
    """``value`` as 4 floats within the joint limits; raise RefusedError otherwise."""
    position = joint_list(name, value)
    if not _within(model, position):
        error = joint_vector_error(model, position)
        raise RefusedError(f"{name} outside the joint limits: {error}")
    return position


def _within(model: ScaraModel, position: Sequence[float]) -> bool:
    """True if every joint value is within its limits (a loop: twice as fast as all())."""
    for value, (lower, upper) in zip(position, model.bounds, strict=True):
        if not lower <= value <= upper:
            return False
    return True


def _checked_waypoints(model: ScaraModel, waypoints: Any) -> list[list[float]]:
    """(M >= 1, 4) waypoints within the joint limits as lists; raise RefusedError otherwise."""
    array = float_array("waypoints", waypoints)
    if array.ndim != 2 or array.shape[1] != DOFS or len(array) == 0:
        raise RefusedError(f"waypoints have shape {array.shape}, expected (M, 4) with M >= 1")
    for index, error in enumerate(joint_errors(model, array)):
        if error:
            raise RefusedError(f"waypoint {index}: {error}")
    return array.tolist()


def _checked_times(times: Any, count: int, max_duration: float) -> list[float] | None:
    """Requested times from start (s), finite, in [0, max_duration] and increasing; raise
    RefusedError if not."""
    if times is None:
        return None
    array = float_array("times_from_start", times)
    if array.shape != (count,):
        raise RefusedError(f"times_from_start has shape {array.shape}, expected ({count},)")
    values = array.tolist()
    if not all(math.isfinite(t) and t >= 0.0 for t in values):
        raise RefusedError(f"times_from_start {values} s must be finite and >= 0")
    if values[-1] > max_duration:
        raise RefusedError(
            f"times_from_start [{count - 1}] = {values[-1]:g} s is beyond"
            f" motion.max_duration = {max_duration:g} s"
        )
    for index in range(1, count):
        if not values[index] > values[index - 1]:
            raise RefusedError(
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


def waypoint_states(
    waypoints: Any,
    times: Any,
    max_velocity: Any,
    max_acceleration: Any,
    max_jerk: Any,
    velocities: Any = None,
) -> tuple[np.ndarray, np.ndarray]:
    """(M, 4) velocities and accelerations (per s, s^2) with which to pass (M, 4) waypoints
    at increasing times (M,) (s).

    Velocities, unless given: at an inner waypoint where a joint keeps its direction, the
    harmonic mean of the slopes of the two segments around it (monotone: the joint does not
    overshoot), 0 where it turns or stops. Accelerations: the central difference of the
    velocities. Both 0 at the first and the last waypoint, and within +-``max_velocity`` and
    +-``max_acceleration`` (4,); each acceleration also within :func:`passing_acceleration`
    of its velocity under ``max_jerk`` (4,), so the speed stays within its limit around it.
    """
    waypoints = np.asarray(waypoints, dtype=float)
    accelerations = np.zeros_like(waypoints)
    if velocities is None:
        velocities = _monotone_velocities(waypoints, times, np.asarray(max_velocity))
    if len(waypoints) < 3:
        return np.asarray(velocities, dtype=float), accelerations
    times, velocities = np.asarray(times, dtype=float), np.asarray(velocities, dtype=float)
    central = (velocities[2:] - velocities[:-2]) / (times[2:] - times[:-2])[:, None]
    passing = passing_acceleration(velocities[1:-1], max_velocity, max_jerk)
    bound = np.minimum(max_acceleration, passing)
    accelerations[1:-1] = np.clip(central, -bound, bound)
    return velocities, accelerations


def passing_acceleration(velocity: Any, max_velocity: Any, max_jerk: Any) -> np.ndarray:
    """Largest |acceleration| (per s^2) with which joints at ``velocity`` (..., 4) (per s)
    can pass a waypoint with their speed within ``max_velocity`` (4,) under ``max_jerk`` (4,)
    (per s^3); 0 at or beyond ``max_velocity``.

    A joint at velocity v with acceleration a and a jerk of at most j has a speed of at least
    |v| + a^2 / (2 j) while a ramps from or to 0 (before the waypoint if a slows it, after it
    if a speeds it up), hence |a| <= sqrt(2 j (max - |v|)). Ruckig keeps its limits only from
    such states (from others it brakes, overshooting). 1e-9 smaller, for rounding and for the
    1e-9 lower jerk of a retry in with_nudged_jerk.
    """
    headroom = np.maximum(np.asarray(max_velocity) - np.abs(velocity), 0.0)
    return _PASSING_MARGIN * np.sqrt(2.0 * np.asarray(max_jerk) * headroom)


def _monotone_velocities(waypoints: np.ndarray, times: Any, bound: np.ndarray) -> np.ndarray:
    velocities = np.zeros_like(waypoints)
    if len(waypoints) < 3:
        return velocities
    slopes = np.diff(waypoints, axis=0) / np.diff(np.asarray(times, dtype=float))[:, None]
    before, after = slopes[:-1], slopes[1:]
    same_way = before * after > 0.0
    harmonic = 2.0 * before * after / np.where(same_way, before + after, 1.0)
    velocities[1:-1] = np.clip(np.where(same_way, harmonic, 0.0), -bound, bound)
    return velocities


def _checked_velocities(velocities: Any, count: int, max_velocity: Sequence[float]) -> np.ndarray:
    """(M, 4) waypoint velocities, finite, within +-``max_velocity`` and 0 at the last
    waypoint; raise RefusedError otherwise."""
    array = float_array("waypoint velocities", velocities)
    if array.shape != (count, DOFS):
        raise RefusedError(f"waypoint velocities have shape {array.shape}, expected ({count}, 4)")
    for index, row in enumerate(array.tolist()):
        for joint, (value, limit) in enumerate(zip(row, max_velocity, strict=True), start=1):
            if not abs(value) <= limit:
                raise RefusedError(
                    f"waypoint {index}: joint{joint} velocity {value:g} per s is beyond its"
                    f" limit of {limit:g} per s"
                )
    if array[-1].any():
        raise RefusedError(f"waypoint {count - 1}: the last velocities must be 0 (the arm stops)")
    return array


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
    if extrema.min < min(lower, start) - RUCKIG_PRECISION:
        return joint_error(model, joint, extrema.min)
    if extrema.max > max(upper, start) + RUCKIG_PRECISION:
        return joint_error(model, joint, extrema.max)
    return ""


class Planner:
    """Plans under one set of limits, reusing its ruckig objects; use one per thread.

    Each plan owns new ruckig trajectories, so the next call does not change it.
    """

    def __init__(self, limits: MotionLimits) -> None:
        self.limits = limits
        self._ruckig = ruckig.Ruckig(DOFS)
        self._max_velocity = limits.max_velocity.tolist()
        self._move_input = ruckig_input(
            limits, ruckig.ControlInterface.Position, ruckig.Synchronization.Time
        )
        self._stop_input = velocity_input(limits)
        self._target_rates = (ZEROS, ZEROS)  # the move input's target velocity and acceleration

    def move(
        self,
        current: JointSample,
        target: Any,
        mode: str = MODES[0],
        velocity_scaling: float = 1.0,
    ) -> PlanResult:
        """Plan from ``current`` to rest at ``target`` (rad, rad, m, rad); see the module."""
        try:
            start = self._start(current, velocity_scaling)
            goal = _position_list(self.limits.model, "target", target)
            if mode not in MODES:
                raise RefusedError(f"unknown mode {mode!r}, expected one of {', '.join(MODES)}")
            if mode == "sequential":
                segments = self._sequential(start, goal)
            else:
                segments = [self._reach(start, rest_state(goal), 0.0)]
            self._check_duration(segments[-1].end_time)
        except RefusedError as refusal:
            return PlanResult.refused(refusal)
        return PlanResult.planned(Plan(tuple(segments)))

    def waypoints(
        self,
        current: JointSample,
        waypoints: Any,
        times_from_start: Any = None,
        velocity_scaling: float = 1.0,
        velocities: Any = None,
    ) -> PlanResult:
        """Plan from ``current`` through (M, 4) waypoints, optionally timed (see the module).

        ``times_from_start`` (M,) (s, increasing): where the limits allow, waypoint k is
        reached exactly then; where not, as soon as they allow, and it is listed as late.
        ``velocities`` (M, 4) (per s, 0 at the last): how to pass each waypoint, instead of
        the estimate.
        """
        try:
            start = self._start(current, velocity_scaling)
            goals = _checked_waypoints(self.limits.model, waypoints)
            times = _checked_times(times_from_start, len(goals), self.limits.max_duration)
            segments = self._through(start, self._targets(goals, times, velocities), times)
            self._check_duration(segments[-1].end_time)
        except RefusedError as refusal:
            return PlanResult.refused(refusal)
        return PlanResult.planned(Plan(tuple(segments)), _late_waypoints(segments, times))

    def _targets(
        self, goals: list[list[float]], times: list[float] | None, velocities: Any
    ) -> list[RuckigState]:
        """The state in which to pass each goal: see :func:`waypoint_states`."""
        max_velocity = self._move_input.max_velocity
        if velocities is not None:
            velocities = _checked_velocities(velocities, len(goals), max_velocity)
        if times is None:
            accelerations = np.zeros((len(goals), DOFS))
            velocities = accelerations if velocities is None else velocities
        else:
            limits = self.limits
            velocities, accelerations = waypoint_states(
                goals, times, max_velocity, limits.max_acceleration, limits.max_jerk, velocities
            )
        return [
            RuckigState(goal, tuple(v), tuple(a))
            for goal, v, a in zip(goals, velocities.tolist(), accelerations.tolist(), strict=True)
        ]

    def restart(
        self,
        stale: PlanResult,
        current: JointSample,
        times_from_start: Sequence[float] | None = None,
        velocity_scaling: float = 1.0,
    ) -> PlanResult:
        """The waypoint plan ``stale`` (of :meth:`waypoints`, same arguments) as if planned
        from ``current`` instead: its first segment planned anew, and each later one shifted in
        time where that is exact, planned anew where not, until timing and state are as before.

        A late segment lasts as long as its limits need wherever it starts, so a shift keeps
        it exact; a plan whose points are all late or all on time costs one or two ruckig
        calculations and no work per later waypoint, however many it has.
        """
        times, old = times_from_start, stale.plan.segments
        try:
            start = self._start(current, velocity_scaling)
            arrival = None if times is None else times[0]
            segments = [self._pass(start, old[0].final_state, 0.0, arrival)]
            for index, stale_segment in enumerate(old[1:], start=1):
                previous, in_step = segments[-1], segments[-1].ends_like(old[index - 1])
                if in_step and abs(previous.end_time - stale_segment.start_time) <= _LATE_SLACK:
                    return self._rejoined(stale, segments, times)
                requested = None if times is None else times[index]
                segments.append(self._retimed(stale_segment, previous, in_step, requested))
            self._check_duration(segments[-1].end_time)
        except RefusedError as refusal:
            return PlanResult.refused(refusal)
        return PlanResult.planned(Plan(tuple(segments)), _late_waypoints(segments, times))

    def _rejoined(
        self, stale: PlanResult, head: list[Segment], times: Sequence[float] | None
    ) -> PlanResult:
        """``stale`` with its first len(``head``) segments replaced by ``head``, which ends in
        step with the rest: the rest and its late waypoints are kept as they are."""
        kept = len(head)
        late_head = _late_waypoints(head, None if times is None else times[:kept])
        late = stale.late
        late_after = next((i for i, w in enumerate(late) if w.index >= kept), len(late))
        segments = head + list(stale.plan.segments[kept:])
        return PlanResult.planned(Plan(tuple(segments)), late_head + late[late_after:])

    def _retimed(
        self, stale: Segment, previous: Segment, same_start: bool, requested: float | None
    ) -> Segment:
        """Waypoint segment ``stale`` started after ``previous`` instead (from the same state
        if ``same_start``), to arrive at ``requested`` (s) if it can."""
        clock = previous.end_time
        lasts_as_needed = requested is None or stale.end_time > requested + _LATE_SLACK
        if (
            same_start
            and lasts_as_needed
            and (requested is None or requested - clock <= stale.duration)
        ):
            return stale._replace(start_time=clock)
        return self._pass(previous.final_state, stale.final_state, clock, requested)

    def _start(self, current: JointSample, velocity_scaling: float) -> RuckigState:
        """The checked current state; sets the scaled speed limits for this plan."""
        reason = scaling_error(velocity_scaling)
        if reason:
            raise RefusedError(reason)
        self._move_input.max_velocity = [velocity_scaling * v for v in self._max_velocity]
        return checked_state("current ", current)

    def _sequential(self, start: RuckigState, goal: list[float]) -> list[Segment]:
        """Brake to rest if moving, then move each joint not within tolerance, 1 to 4.

        One unsynchronised ruckig calculation gives every joint its time-optimal move from
        rest; segment k replays joint k's profile while the others rest.
        """
        segments = [self._stop(start)] if is_moving(start) else []
        position = segments[0].final.tolist() if segments else list(start.position)
        tolerance = self.limits.goal_tolerance
        movers = [joint for joint in range(DOFS) if abs(goal[joint] - position[joint]) > tolerance]
        if not movers:
            return segments or [self._stop(start)]
        targets = [goal[j] if j in movers else position[j] for j in range(DOFS)]
        unsynchronised = ruckig.Synchronization.No
        trajectory = self._move(rest_state(position), rest_state(targets), unsynchronised)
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
        self, start: RuckigState, targets: list[RuckigState], times: list[float] | None
    ) -> list[Segment]:
        """Segments from ``start`` through each target state, each at its time if it can; a
        waypoint from whose state the next segment cannot be planned (it would leave the
        limits) is passed at rest instead."""
        segments: list[Segment] = []
        starts: list[RuckigState] = []
        for index, target in enumerate(targets):
            clock = segments[-1].end_time if segments else 0.0
            requested = None if times is None else times[index]
            try:
                segment = self._pass(start, target, clock, requested)
            except RefusedError:
                previous = segments[-1] if segments else None
                if previous is None or previous.final_state == rest_state(previous.final.tolist()):
                    raise
                before = None if times is None else times[index - 1]
                at_rest = rest_state(previous.final.tolist())
                segments[-1] = self._pass(starts[-1], at_rest, previous.start_time, before)
                start = segments[-1].final_state
                segment = self._pass(start, target, segments[-1].end_time, requested)
            starts.append(start)
            segments.append(segment)
            start = segment.final_state
        return segments

    def _pass(
        self, start: RuckigState, target: RuckigState, start_time: float, requested: float | None
    ) -> Segment:
        """Segment from ``start`` at plan time ``start_time`` (s) to the ``target`` state,
        arriving at ``requested`` (s) if it can; to rest at the target's position if the
        target state would take the segment past a joint limit."""
        minimum = None if requested is None else max(requested - start_time, 0.0)
        at_rest = rest_state(target.position)
        if target != at_rest:
            try:
                return self._reach(start, target, start_time, minimum)
            except RefusedError:
                pass  # e.g. beyond a limit on the way: through this waypoint at rest
        return self._reach(start, at_rest, start_time, minimum)

    def _reach(
        self,
        start: RuckigState,
        target: RuckigState,
        start_time: float,
        minimum_duration: float | None = None,
    ) -> Segment:
        """Time-synchronised segment from ``start`` to the ``target`` state, at least as long
        as ``minimum_duration`` (s) if given."""
        trajectory = self._move(start, target, ruckig.Synchronization.Time, minimum_duration)
        _, velocity, acceleration = target
        final = np.array(target.position)
        return Segment(
            start_time, trajectory.duration, ALL_JOINTS, final, trajectory, velocity, acceleration
        )

    def _move(
        self,
        start: RuckigState,
        target: RuckigState,
        synchronization: ruckig.Synchronization,
        minimum_duration: float | None = None,
    ) -> ruckig.Trajectory:
        """Ruckig trajectory from ``start`` to the ``target`` state (see :meth:`_calculate`)."""
        params = self._move_input
        set_current(params, start)
        params.target_position = target.position
        if target[1:] != self._target_rates:  # each set converts: skipped for moves to rest
            params.target_velocity, params.target_acceleration = self._target_rates = target[1:]
        params.synchronization = synchronization
        params.minimum_duration = minimum_duration
        return self._calculate(params, start.position)

    def brake(self, current: JointSample) -> Plan:
        """A plan from the moving ``current`` to rest as fast as the limits allow;
        RefusedError if the arm cannot stop within its joint limits."""
        return Plan((self._stop(checked_state("current ", current)),))

    def _stop(self, start: RuckigState) -> Segment:
        """Segment at t = 0 that brings every joint to rest as fast as its limits allow."""
        set_current(self._stop_input, start)
        trajectory = self._calculate(self._stop_input, start.position)
        final = np.array(trajectory.at_time(trajectory.duration)[0])
        return Segment(0.0, trajectory.duration, ALL_JOINTS, final, trajectory)

    def _calculate(
        self, params: ruckig.InputParameter, start: Sequence[float]
    ) -> ruckig.Trajectory:
        """A new ruckig trajectory for ``params``, within the joint limits and
        ``max_duration``, or RefusedError."""
        trajectory = ruckig.Trajectory(DOFS)
        ruckig_call(params, lambda: self._ruckig.calculate(params, trajectory))
        overrun = _limit_overrun(self.limits.model, trajectory, start)
        if overrun:
            raise RefusedError(f"the arm is moving too fast to stop within its limits: {overrun}")
        self._check_duration(trajectory.duration)
        return trajectory

    def _check_duration(self, duration: float) -> None:
        """Raise RefusedError if a motion of ``duration`` (s) is longer than allowed."""
        if duration > self.limits.max_duration:
            raise RefusedError(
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
    mode: str = MODES[0],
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
    velocities: Any = None,
) -> PlanResult:
    """Plan from ``current`` through (M, 4) waypoints; see :meth:`Planner.waypoints`."""
    planner = planner_for(limits)
    return planner.waypoints(current, waypoints, times_from_start, velocity_scaling, velocities)
