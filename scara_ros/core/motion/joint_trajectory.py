"""Joint trajectories as ros2_control's joint_trajectory_controller (JTC) follows them (no ROS).

A trajectory is a list of points, each a time from the trajectory's start (s) and positions,
optionally velocities, optionally accelerations too, for joint1..joint4 (rad, rad, m, rad;
per s; per s^2). Between two knots the reference is the spline JTC uses for what both fill:
positions only, linear; with velocities, cubic; with accelerations, quintic. When the first
point lies after the start, the first knot is the state the arm's reference has at the start
(position, velocity and acceleration). After the last point the reference holds it.

Tolerances follow control_msgs/JointTolerance: per joint a position and a velocity bound;
0 takes the default, -1 (any negative) means no check. A path tolerance is checked while the
trajectory runs, a goal tolerance at its end (within ``goal_time`` s after it, 0: no limit).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from scara_ros.core.arm.model import JOINT_NAMES, JOINT_UNITS, ScaraModel, joint_errors
from scara_ros.core.outcome import ACCEPTED, ErrorCode, Verdict
from scara_ros.core.params import ConfigError, ParamSpec, check_params
from scara_ros.core.sample import JointSample

ALL_JOINTS = -1
_DOFS = len(JOINT_NAMES)
_DEGREE = 6  # coefficients per segment and joint: quintic, lower kinds padded with zeros


@dataclass(frozen=True, eq=False)
class TrajectoryPoints:
    """Points as given: ``times`` (M,) s from the start; ``positions`` (M, 4); velocities and
    accelerations (M, 4) or None where the points leave them out."""

    times: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray | None = None
    accelerations: np.ndarray | None = None


def check_points(model: ScaraModel, points: TrajectoryPoints) -> Verdict:
    """INVALID_GOAL naming the problem if a point is not finite, has the wrong number of
    values, is outside the joint limits, or if the times do not increase; else SUCCESSFUL."""
    reason = _points_problem(model, points)
    return Verdict(ErrorCode.INVALID_GOAL, reason) if reason else ACCEPTED


def _points_problem(model: ScaraModel, points: TrajectoryPoints) -> str:
    times, positions = points.times, points.positions
    if len(times) == 0:
        return "the trajectory has no points"
    if not np.isfinite(times).all() or times[0] < 0.0:
        return f"time_from_start {times.tolist()} must be finite and >= 0"
    later = np.diff(times) > 0.0
    if not later.all():
        k = int(np.argmin(later)) + 1
        return (
            f"time_from_start must increase: point {k} at {times[k]:g} s is not after"
            f" point {k - 1} at {times[k - 1]:g} s"
        )
    for field, values in (
        ("positions", positions),
        ("velocities", points.velocities),
        ("accelerations", points.accelerations),
    ):
        if values is not None and not np.isfinite(values).all():
            k = int(np.argmin(np.isfinite(values).all(axis=1)))
            return f"point {k}: {field} {values[k].tolist()} must be finite"
    if points.accelerations is not None and points.velocities is None:
        return "points with accelerations need velocities too"
    for k, error in enumerate(joint_errors(model, positions)):
        if error:
            return f"point {k}: {error}"
    return ""


@dataclass(frozen=True, eq=False)
class SplineTrajectory:
    """The reference through the knots: ``times`` (K,) plan time s, from 0; polynomial
    coefficients (K - 1, 6, 4) per segment, in powers of the time since its knot."""

    times: np.ndarray
    coefficients: np.ndarray
    final: np.ndarray  # (4,) the last point's positions, held after it

    @classmethod
    def through(cls, start: JointSample, points: TrajectoryPoints) -> SplineTrajectory:
        """From the reference ``start`` at plan time 0 through checked ``points``."""
        times, p, v, a = points.times, points.positions, points.velocities, points.accelerations
        has_v, has_a = v is not None, a is not None
        if times[0] > 0.0:  # the first point lies ahead: start from the reference now
            times = np.concatenate([[0.0], times])
            p = np.vstack([start.position, p])
            v = np.vstack([start.velocity, v]) if has_v else None
            a = np.vstack([start.acceleration, a]) if has_a else None
        if len(times) == 1:  # one point at time 0: hold it
            times, p = np.array([0.0, 0.0]), np.vstack([p, p])
            has_v = has_a = False
        coefficients = _segment(
            np.diff(times)[:, np.newaxis],
            (p[:-1], p[1:]),
            (v[:-1], v[1:]) if has_v else None,
            (a[:-1], a[1:]) if has_a else None,
        )
        return cls(times, np.moveaxis(coefficients, 0, 1), p[-1].copy())

    @property
    def duration(self) -> float:
        """Plan time of the last point (s)."""
        return float(self.times[-1])

    def active_joint(self, t: float) -> int:
        return ALL_JOINTS

    def sample(self, t: float) -> JointSample:
        """The reference at plan time ``t`` (s): the last point's position at rest after it."""
        if t >= self.duration:
            return JointSample.at_rest(self.final)
        k = min(
            max(int(np.searchsorted(self.times, t, side="right")) - 1, 0),
            len(self.coefficients) - 1,
        )
        tau = max(t - float(self.times[k]), 0.0)
        c = self.coefficients[k]
        powers = tau ** np.arange(_DEGREE)
        position = powers @ c
        velocity = (np.arange(1, _DEGREE) * powers[:-1]) @ c[1:]
        acceleration = (np.arange(2, _DEGREE) * np.arange(1, _DEGREE - 1) * powers[:-2]) @ c[2:]
        return JointSample(position, velocity, acceleration)


def _segment(
    duration: np.ndarray,
    positions: tuple[np.ndarray, np.ndarray],
    velocities: tuple[np.ndarray, np.ndarray] | None,
    accelerations: tuple[np.ndarray, np.ndarray] | None,
) -> np.ndarray:
    """(6, K, 4) coefficients of JTC's spline over K segments of ``duration`` (K, 1) s
    between knots (K, 4) each, vectorised; a zero duration holds its first knot."""
    (p0, p1), h = positions, np.where(duration > 0.0, duration, 1.0)  # h: the length (s)
    c = np.zeros((_DEGREE, *np.shape(p0)))
    c[0] = p0
    if velocities is None:  # linear
        c[1] = (p1 - p0) / h
        return c
    v0, v1 = velocities
    c[1] = v0
    if accelerations is None:  # cubic
        c[2] = (3.0 * (p1 - p0) - (2.0 * v0 + v1) * h) / h**2
        c[3] = (2.0 * (p0 - p1) + (v0 + v1) * h) / h**3
        return c
    a0, a1 = accelerations  # quintic
    c[2] = a0 / 2.0
    c[3] = (20.0 * (p1 - p0) - (8.0 * v1 + 12.0 * v0) * h - (3.0 * a0 - a1) * h**2) / (2.0 * h**3)
    c[4] = (30.0 * (p0 - p1) + (14.0 * v1 + 16.0 * v0) * h + (3.0 * a0 - 2.0 * a1) * h**2) / (
        2.0 * h**4
    )
    c[5] = (12.0 * (p1 - p0) - 6.0 * (v1 + v0) * h - (a0 - a1) * h**2) / (2.0 * h**5)
    return c


@dataclass(frozen=True)
class Tolerances:
    """Per-joint bounds (4,) on |reference - arm| position and velocity; inf: unchecked."""

    position: np.ndarray
    velocity: np.ndarray

    @property
    def checked(self) -> bool:
        """Whether any bound is finite (anything to check)."""
        return bool(np.isfinite(self.position).any() or np.isfinite(self.velocity).any())

    @classmethod
    def resolve(cls, requested: dict[int, tuple[float, float]], default: Tolerances) -> Tolerances:
        """JointTolerance rules for ``requested`` {joint index: (position, velocity)}: 0 the
        default, negative no check, else the value."""
        bounds = [default.position.copy(), default.velocity.copy()]
        for joint, values in requested.items():
            for bound, value in zip(bounds, values, strict=True):
                if value < 0.0:
                    bound[joint] = math.inf
                elif value > 0.0:
                    bound[joint] = value
        return cls(*bounds)

    def violation(self, reference: JointSample, q: Any, qd: Any, what: str) -> str:
        """'' if the arm at (q, qd) is within these bounds of ``reference``; else the first
        joint that is not, its error and the bound."""
        for kind, bound, error in (
            ("position", self.position, np.asarray(q) - reference.position),
            ("velocity", self.velocity, np.asarray(qd) - reference.velocity),
        ):
            outside = np.abs(error) > bound
            if outside.any():
                j = int(np.argmax(outside))
                unit = JOINT_UNITS[j] + ("/s" if kind == "velocity" else "")
                return (
                    f"{JOINT_NAMES[j]} {what} {kind} error {error[j]:.4g} {unit} is beyond the"
                    f" tolerance {bound[j]:g} {unit}"
                )
        return ""


@dataclass(frozen=True, eq=False)
class TrajectoryGoal:
    """A checked trajectory to follow: its points, tolerances while it runs and at its end,
    the time allowed after its end to come within them (s, 0: unlimited), when it starts
    relative to now (s, > 0: later), and its spline if already made."""

    points: TrajectoryPoints
    path: Tolerances
    goal: Tolerances
    goal_time: float
    start_delay: float = 0.0
    planned: SplineTrajectory | None = None  # made by the caller from the reference
    planned_from: JointSample | None = None  # ... it had then; used if it is still current

    def spline_from(self, start: JointSample) -> SplineTrajectory:
        """The spline from the reference ``start``: the one planned, if it started there."""
        if self.planned is not None and self.planned_from is start:
            return self.planned
        return SplineTrajectory.through(start, self.points)


CONTROLLER_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec(
        "controller_name",
        "name of the trajectory controller: its action and topics are under it",
        kind=str,
        read_only=True,
    ),
    ParamSpec(
        "allow_partial_joints_goal", "accept goals naming only some joints (others hold)", bool
    ),
    ParamSpec("action_monitor_rate", "feedback rate of a goal (Hz)", minimum=1.0, maximum=1000.0),
    ParamSpec(
        "state_publish_rate",
        "controller_state rate (Hz)",
        minimum=1.0,
        maximum=1000.0,
        read_only=True,
    ),
    ParamSpec(
        "constraints.goal_time",
        "time after a trajectory's end to come within the goal tolerances (s); 0: unlimited",
        minimum=0.0,
    ),
    ParamSpec(
        "constraints.stopped_velocity_tolerance",
        "joint speed at a trajectory's end that counts as stopped (rad/s or m/s); 0: any",
        minimum=0.0,
    ),
    *(
        ParamSpec(
            f"constraints.{joint}.{kind}",
            f"default {what} position tolerance of {joint} ({unit}); 0: unchecked",
            minimum=0.0,
        )
        for joint, unit in zip(JOINT_NAMES, JOINT_UNITS, strict=True)
        for kind, what in (("trajectory", "path"), ("goal", "goal"))
    ),
)


@dataclass(frozen=True)
class ControllerSettings:
    """What the trajectory controller takes from its parameters (CONTROLLER_PARAMS)."""

    name: str
    allow_partial_joints_goal: bool
    action_monitor_rate: float
    state_publish_rate: float
    goal_time: float
    path: Tolerances
    goal: Tolerances

    @classmethod
    def from_params(cls, values: Mapping[str, Any]) -> ControllerSettings:
        checked = check_params(CONTROLLER_PARAMS, values)
        if not checked["controller_name"]:
            raise ConfigError("controller_name must not be empty")
        stopped = checked["constraints.stopped_velocity_tolerance"] or math.inf
        return cls(
            checked["controller_name"],
            checked["allow_partial_joints_goal"],
            checked["action_monitor_rate"],
            checked["state_publish_rate"],
            checked["constraints.goal_time"],
            _default_tolerances(checked, "trajectory", math.inf),
            _default_tolerances(checked, "goal", stopped),
        )


def _default_tolerances(values: Mapping[str, Any], kind: str, speed: float) -> Tolerances:
    """Per-joint ``constraints.<joint>.<kind>`` position bounds (0: unchecked), ``speed``."""
    position = [values[f"constraints.{joint}.{kind}"] or math.inf for joint in JOINT_NAMES]
    return Tolerances(np.array(position), np.full(_DOFS, speed))
