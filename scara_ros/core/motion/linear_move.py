"""Straight-line goals, planned and checked as a whole before they are accepted (no ROS).

:func:`plan_linear` plans a :class:`~scara_ros.core.motion.linear_path.LinearPath` from the
current reference: if that moves (a goal preempting another), the joints first brake to rest
as fast as their limits allow, and the line starts where they stop. The path is then sampled
densely (every 0.5 mm of the path coordinate): every sample must be in reach and stroke,
within the joint limits on the start's elbow branch, and away from the elbow singularity
(manipulability l1 l2 |sin q2| at least ``velocity.manipulability_threshold``); else the goal
is refused naming the point and the limit. Then the profile is timed: where the joints
would need more than their speed or acceleration limits, the whole path is slowed by one
time scale (speed x k, acceleration x k^2, jerk x k^3), never refused for it, unless it then
lasts longer than ``motion.max_duration``. Joint vectors are (rad, rad, m, rad).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import ruckig

from scara_ros.core.arm.kinematics import manipulability, solve_ik, solve_ik_pose, wrap_angle
from scara_ros.core.arm.model import joint_errors
from scara_ros.core.motion.limits import MotionLimits, effective_velocity_scaling
from scara_ros.core.motion.linear_path import Line, LinearPath, PathLimits, path_profile
from scara_ros.core.motion.plan import Plan, PlanResult
from scara_ros.core.motion.planner import planner_for
from scara_ros.core.motion.ruckig_calls import checked_state, is_moving
from scara_ros.core.outcome import ErrorCode, RefusedError, Verdict
from scara_ros.core.sample import JointSample

CHECK_SPACING = 5e-4  # m: largest step of the path coordinate between the check's samples
_MIN_SAMPLES = 64  # samples of the shortest path and profile
_TIME_STEP = 1e-3  # s: the timing check samples the profile this often (or 20000 times)
_MAX_TIME_SAMPLES = 20000
_SLOWING_MARGIN = 0.999  # factor under the time scale at which a sampled joint hits its limit


@dataclass(frozen=True, eq=False)
class LinearGoal:
    """A checked straight-line goal: tool ``point`` (3,) m, ``yaw`` rad, ``scaling`` of the
    ``linear.*`` speed limits in (0, 1]."""

    point: np.ndarray
    yaw: float
    scaling: float

    def plan_from(self, limits: MotionLimits, current: JointSample) -> PlanResult:
        return plan_linear(limits, current, self)

    def joint_tolerance(self, limits: MotionLimits) -> np.ndarray:
        """(4,) joint tolerances (rad, rad, m, rad) within which the tool is within the
        ``linear.*`` tolerances of the target: the tool point moves at most (l1 + l2) |dq1| +
        l2 |dq2| + |dd3|, the yaw |dq1| + |dq2| + |dq4|; each term gets a third."""
        model, linear = limits.model, limits.linear
        point, yaw = linear.position_tolerance / 3.0, linear.yaw_tolerance / 3.0
        return np.array(
            [min(point / model.reach_max, yaw), min(point / model.l2, yaw), point, yaw]
        )


def linear_goal(point: Any, yaw: float, velocity_scaling: float) -> LinearGoal | Verdict:
    """The goal of a request (point (x, y, z) m, yaw rad, velocity_scaling, 0 for 1), or the
    INVALID_GOAL Verdict naming what is wrong."""
    scaling = effective_velocity_scaling(velocity_scaling)
    if isinstance(scaling, Verdict):
        return scaling
    values = [*np.asarray(point, dtype=float).tolist(), float(yaw)]
    if not all(map(math.isfinite, values)):
        reason = f"target {values[:3]} m, yaw {values[3]} rad is not finite"
        return Verdict(ErrorCode.INVALID_GOAL, reason)
    return LinearGoal(np.array(values[:3]), values[3], scaling)


def plan_linear(limits: MotionLimits, current: JointSample, goal: LinearGoal) -> PlanResult:
    """The checked, timed straight line from the reference ``current`` to ``goal`` (see the
    module), or the INVALID_GOAL result that names the point and the limit."""
    try:
        return PlanResult.planned(_plan(limits, current, goal))
    except RefusedError as error:
        return PlanResult.refused(error)


def _plan(limits: MotionLimits, current: JointSample, goal: LinearGoal) -> LinearPath:
    start = checked_state("current ", current)
    brake = planner_for(limits).brake(current) if is_moving(start) else None
    origin = start.position if brake is None else brake.final
    linear = limits.linear
    ratio = linear.max_speed / linear.max_yaw_rate
    line = Line.between(limits.model, origin, goal.point, goal.yaw, ratio)
    check_line(limits, line)
    speed = PathLimits(goal.scaling * linear.max_speed, linear.max_acceleration, linear.max_jerk)
    path = _timed(limits, line, speed, brake)
    if path.duration > limits.max_duration:
        raise RefusedError(
            f"the line takes {path.duration:.6g} s within the joint limits, longer than"
            f" motion.max_duration = {limits.max_duration:g} s"
        )
    return path


def check_line(limits: MotionLimits, line: Line) -> None:
    """Raise RefusedError naming the first sample of ``line`` that is out of reach or stroke,
    beyond a joint limit, or too near the elbow singularity; first the target itself (so a
    target far out is refused before the path is sampled)."""
    model = limits.model
    end_yaw = line.start_yaw + line.turn
    end = solve_ik_pose(model, line.end, end_yaw, line.elbow, seed=line.start_joints.tolist())
    if isinstance(end, Verdict):
        x, y, z = line.end
        raise RefusedError(f"the target ({x:.6g}, {y:.6g}, {z:.6g}) m: {end.reason}")
    count = max(_MIN_SAMPLES, math.ceil(line.length / CHECK_SPACING) + 1)
    s = np.linspace(0.0, line.length, count)
    *point, yaws = line.poses(s)
    points = np.stack(point, axis=-1)
    seeds = np.broadcast_to(line.start_joints, (count, 4))
    solved = solve_ik(model, points, wrap_angle(yaws), line.elbow, seed=seeds)
    if not solved.success.all():
        first = int(np.argmin(solved.success))
        _refuse_at(points[first], solved.reasons[first].replace("target", "the tool point", 1))
    q = np.stack(line.positions(s), axis=-1)
    errors = joint_errors(model, q)
    first = next((i for i, error in enumerate(errors) if error), None)
    if first is not None:
        _refuse_at(points[first], f"{line.elbow} elbow: {errors[first]}")
    near = manipulability(model, q) < model.manipulability_threshold
    if near.any():
        first = int(np.argmax(near))
        _refuse_at(
            points[first],
            f"the elbow is too near its singularity (joint2 = {q[first, 1]:.6g} rad):"
            f" manipulability l1 l2 |sin q2| = {manipulability(model, q[first]):.4g} m^2 is"
            f" below velocity.manipulability_threshold = {model.manipulability_threshold:g} m^2",
        )


def _refuse_at(point: np.ndarray, reason: str) -> None:
    x, y, z = point.tolist()
    raise RefusedError(f"the line passes ({x:.6g}, {y:.6g}, {z:.6g}) m, where {reason}")


def _timed(limits: MotionLimits, line: Line, speed: PathLimits, brake: Plan | None) -> LinearPath:
    """The path at ``speed``, slowed by one time scale where the joints would exceed their
    speed or acceleration limits."""
    path = _profiled(line, speed, brake)
    factor = time_scale(limits, path)
    if factor < 1.0:
        path = _profiled(line, speed.scaled(_SLOWING_MARGIN * factor), brake)
    return path


def _profiled(line: Line, speed: PathLimits, brake: Plan | None) -> LinearPath:
    """The path along ``line`` from rest to rest, time-optimal at ``speed``."""
    if line.length == 0.0:
        return LinearPath(line, (), speed, brake)
    position = ruckig.ControlInterface.Position
    trajectory = path_profile(speed, position, (0.0, 0.0, 0.0), line.length)
    return LinearPath(line, ((0.0, trajectory),), speed, brake)


def time_scale(limits: MotionLimits, path: LinearPath) -> float:
    """The largest factor k <= 1 by which ``path``'s time scale keeps every sampled joint
    within its speed limit (speeds go with k) and acceleration limit (with k^2)."""
    count = math.ceil(path.path_duration / _TIME_STEP) + 1
    count = min(max(_MIN_SAMPLES, count), _MAX_TIME_SAMPLES)
    state = path.path_states(np.linspace(0.0, path.path_duration, count))
    joints = path.line.joints(state.position, state.velocity, state.acceleration)
    speed = np.max(np.abs(joints.velocity) / limits.max_velocity)
    acceleration = np.max(np.abs(joints.acceleration) / limits.max_acceleration)
    return min(1.0, 1.0 / max(speed, 1e-300), 1.0 / math.sqrt(max(acceleration, 1e-300)))
