"""A straight-line tool move as a joint reference: the exact IK of a jerk-limited path (no ROS).

The tool point runs along the segment from where a :class:`Line` starts to its end (m, base
frame), its yaw interpolated with it, on the elbow branch it starts on. One path coordinate
s (m) runs from 0 to the line's ``length`` L = max(distance, |yaw change| max_speed /
max_yaw_rate): the point covers distance s / L of the way, and so does the yaw, so a path
speed limit of max_speed keeps the point within max_speed and the yaw rate within
max_yaw_rate (the yaw's acceleration and jerk limits are the point's in the same ratio).

s(t) is one ruckig profile, kept as its constant-jerk pieces; the joints at every sample are
the exact IK of the pose at s: position by IK, velocity J^-1 xdot, acceleration
J^-1 (xddot - Jdot qdot), J the (vx, vy, vz, wz) task Jacobian. Joint vectors are (rad, rad,
m, rad); plan time t (s) is 0 where the path starts.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
import ruckig

from scara_ros.core.arm.kinematics import (
    elbow_branch,
    forward,
    task_acceleration_bias,
    task_to_joint_rates,
)
from scara_ros.core.arm.model import ScaraModel
from scara_ros.core.arrays import stacked
from scara_ros.core.motion.plan import (
    ALL_JOINTS,
    Plan,
    evaluate_pieces,
    profile_pieces,
    rest_pieces,
)
from scara_ros.core.motion.ruckig_calls import ruckig_call
from scara_ros.core.sample import JointSample

_SEED_POINTS = 257  # samples of q1 along a line that pick its turn at every point


@dataclass(frozen=True, eq=False)
class Line:
    """The straight segment ``start`` -> ``end`` (x, y, z) m with yaw ``start_yaw`` + u
    ``turn`` (rad) at the fraction u = s / ``length`` of the way; ``start_joints`` (4,) is
    where the arm is at s = 0, on ``elbow`` ("right": q2 > 0, "left": q2 < 0).

    Path coordinates s and their rates are floats (one sample) or arrays (...) alike."""

    model: ScaraModel
    start_joints: np.ndarray
    start: tuple[float, float, float]
    end: tuple[float, float, float]
    start_yaw: float
    turn: float
    length: float
    elbow: str

    @classmethod
    def between(
        cls, model: ScaraModel, start_joints: Any, end: Any, end_yaw: float, metres_per_rad: float
    ) -> Line:
        """From the tool at ``start_joints`` to ``end`` (m) and ``end_yaw`` (rad, the shorter
        way round); ``metres_per_rad`` = max_speed / max_yaw_rate sets the yaw's share of L."""
        q = np.array(start_joints, dtype=float)
        point, yaw = forward(model, q)
        end = np.array(end, dtype=float)
        turn = math.remainder(end_yaw - float(yaw), 2.0 * math.pi)  # exact for any finite yaw
        length = max(math.dist(point.tolist(), end.tolist()), abs(turn) * metres_per_rad)
        elbow = "right" if q[1] >= 0.0 else "left"
        return cls(
            model, q, tuple(point.tolist()), tuple(end.tolist()), float(yaw), turn, length, elbow
        )

    @cached_property
    def distance(self) -> float:
        """Length of the segment (m)."""
        return math.dist(self.start, self.end)

    @cached_property
    def rates(self) -> tuple[float, float, float, float]:
        """d(x, y, z, yaw)/ds (m/m, rad/m); zero for a line of no length."""
        if self.length == 0.0:
            return (0.0,) * 4
        change = (*(b - a for a, b in zip(self.start, self.end, strict=True)), self.turn)
        return tuple(value / self.length for value in change)

    def poses(self, s: Any) -> tuple[Any, ...]:
        """(x, y, z) m and yaw rad (not wrapped) at path coordinates s (m)."""
        s = _clipped(s, self.length)
        origin = (*self.start, self.start_yaw)
        return tuple(a + s * rate for a, rate in zip(origin, self.rates, strict=True))

    def joints(self, s: Any, speed: Any = 0.0, acceleration: Any = 0.0) -> JointSample:
        """The exact IK (..., 4) of the path at coordinates s (m) moving at ``speed`` (m/s) and
        ``acceleration`` (m/s^2) along it."""
        q = self.positions(s)
        qdot = task_to_joint_rates(self.model, q, [speed * rate for rate in self.rates])
        bias = task_acceleration_bias(self.model, q, qdot)
        task = [acceleration * rate - b for rate, b in zip(self.rates, bias, strict=True)]
        qddot = task_to_joint_rates(self.model, q, task)
        if isinstance(q[0], float):  # one sample: the physics step's fast path
            return JointSample(np.array(q), np.array(qdot), np.array(qddot))
        return JointSample(stacked(q), stacked(qdot), stacked(qddot))

    def positions(self, s: Any) -> tuple[Any, ...]:
        """Joint positions (q1, q2, d3, q4) at path coordinates s (m): q1 and q2 by IK on the
        line's branch, q1 on the turn the path is on; q4 follows q1 + q2 - yaw from the
        start, so it never jumps a turn."""
        x, y, z, yaw = self.poses(s)
        seed = np.interp(s, *self._q1_along)
        seed = float(seed) if isinstance(x, float) else seed
        q1, q2, d3, _ = elbow_branch(self.model, (x, y, z), yaw, self.elbow, (seed, 0.0, 0.0, 0.0))
        start = self.start_joints.tolist()
        q4 = start[3] + (q1 - start[0]) + (q2 - start[1]) - (yaw - self.start_yaw)
        return q1, q2, d3, q4

    @cached_property
    def _q1_along(self) -> tuple[np.ndarray, np.ndarray]:
        """Path coordinates (m) and q1 (rad) there, continuous from the start's q1: the seeds
        that keep IK on the path's turn of q1."""
        s = np.linspace(0.0, self.length, _SEED_POINTS)
        x, y, z, yaw = self.poses(s)
        seed = tuple(np.full(len(s), value) for value in self.start_joints.tolist())
        q1 = elbow_branch(self.model, (x, y, z), yaw, self.elbow, seed)[0]
        q1 = np.unwrap(np.concatenate([[self.start_joints[0]], q1]))[1:]
        return s, q1

    def deviation(self, q: Any) -> float:
        """Distance (m) of the tool point of joints ``q`` (4,) from the segment."""
        point = forward(self.model, q)[0] - self.start
        if self.distance == 0.0:
            return float(np.linalg.norm(point))
        axis = (np.array(self.end) - self.start) / self.distance
        along = np.clip(np.dot(point, axis), 0.0, self.distance)
        return float(np.linalg.norm(point - along * axis))


def _clipped(s: Any, length: float) -> Any:
    """s (m) clipped into [0, length]: a float stays a float."""
    if isinstance(s, float):
        return min(max(s, 0.0), length)
    return np.clip(s, 0.0, length)


@dataclass(frozen=True)
class PathLimits:
    """Speed (m/s), acceleration (m/s^2) and jerk (m/s^3) of the path coordinate s."""

    speed: float
    acceleration: float
    jerk: float

    def scaled(self, factor: float) -> PathLimits:
        """The limits of the same path run ``factor`` times as fast (time scaling)."""
        return PathLimits(
            factor * self.speed, factor**2 * self.acceleration, factor**3 * self.jerk
        )


def path_profile(
    limits: PathLimits,
    interface: ruckig.ControlInterface,
    state: tuple[float, float, float],
    target: float = 0.0,
) -> ruckig.Trajectory:
    """A ruckig trajectory of s from ``state`` (s, speed, acceleration) to rest at ``target``
    (m, position interface) or to rest as fast as the limits allow (velocity interface);
    RefusedError if ruckig fails."""
    params = ruckig.InputParameter(1)
    params.control_interface = interface
    params.current_position, params.current_velocity, params.current_acceleration = (
        [value] for value in state
    )
    params.target_position, params.target_velocity = [target], [0.0]
    params.max_velocity = [limits.speed]
    params.max_acceleration = [limits.acceleration]
    params.max_jerk = [limits.jerk]
    trajectory = ruckig.Trajectory(1)
    ruckig_call(params, lambda: ruckig.Ruckig(1).calculate(params, trajectory))
    return trajectory


Profile = tuple[tuple[float, ruckig.Trajectory], ...]  # (start in line time, s), each ruckig's


@dataclass(frozen=True, eq=False)
class LinearPath:
    """A straight-line move: ``brake`` (the joints braked to rest first, when the move starts
    from a moving reference; None from rest), then ``line`` along ``profile``: ruckig
    trajectories of s, each from its start (s of line time) until the next one starts, under
    ``limits``; ``profile`` () stays at the line's start.

    The interface of a :class:`~scara_ros.core.motion.plan.Plan`: ``duration``, ``final``,
    ``sample``, ``sample_many``, ``active_joint``; sampling clamps t to [0, duration].
    """

    line: Line
    profile: Profile
    limits: PathLimits
    brake: Plan | None = None

    @property
    def lead(self) -> float:
        """Plan time (s) at which the line starts: the brake's duration, 0 without one."""
        return 0.0 if self.brake is None else self.brake.duration

    @cached_property
    def path_duration(self) -> float:
        """Time (s) along the line, from its start to rest."""
        if not self.profile:
            return 0.0
        start, trajectory = self.profile[-1]
        return start + trajectory.duration

    @property
    def duration(self) -> float:
        """Time (s) from the start to rest at ``final``."""
        return self.lead + self.path_duration

    @cached_property
    def final(self) -> np.ndarray:
        """Joint positions (4,) where the path ends (rad, rad, m, rad)."""
        return np.array(self.line.positions(self.path_state(self.path_duration)[0]))

    def path_state(self, t: float) -> tuple[float, float, float]:
        """s (m), its speed (m/s) and acceleration (m/s^2) at line time t (s): the piece
        polynomials of :func:`evaluate_pieces` in floats, the physics step's fast path."""
        starts, p, v, a, j = self._float_pieces
        t = min(max(t, 0.0), self.path_duration)
        k = bisect.bisect_right(starts, t) - 1
        tau = t - starts[k]
        return (
            p[k] + tau * (v[k] + tau * (a[k] / 2.0 + tau * j[k] / 6.0)),
            v[k] + tau * (a[k] + tau * j[k] / 2.0),
            a[k] + tau * j[k],
        )

    @cached_property
    def _float_pieces(self) -> list[list[float]]:
        return self._pieces[:, 0, :].tolist()

    def path_states(self, t: np.ndarray) -> JointSample:
        """s (m), its speed and acceleration at an array (...) of line times (s)."""
        state = evaluate_pieces(self._pieces, np.clip(t, 0.0, self.path_duration))
        position, velocity, acceleration = state.position, state.velocity, state.acceleration
        return JointSample(position[..., 0], velocity[..., 0], acceleration[..., 0])

    @cached_property
    def _pieces(self) -> np.ndarray:
        """(5, 1, K) start (line time, s), s, speed, acceleration, jerk of every piece."""
        if not self.profile:
            return np.array([rest_pieces(0.0)]).transpose(1, 0, 2)
        ends = [*(start for start, _ in self.profile[1:]), self.path_duration]
        parts = []
        for (start, trajectory), end in zip(self.profile, ends, strict=True):
            pieces = np.array([profile_pieces(trajectory.profiles[0][0])]).transpose(1, 0, 2)
            pieces[0] = start + np.minimum(pieces[0], end - start)
            parts.append(pieces)
        return np.concatenate(parts, axis=-1)

    def sample(self, t: float) -> JointSample:
        """The reference at plan time ``t`` (s), arrays (4,)."""
        if t < self.lead:
            return self.brake.sample(t)
        return self.line.joints(*self.path_state(t - self.lead))

    def sample_many(self, times: Any) -> JointSample:
        """The reference at an array (...) of plan times (s), shape (..., 4), vectorised."""
        times = np.clip(np.asarray(times, dtype=float), 0.0, self.duration)
        state = self.path_states(times - self.lead)
        sample = self.line.joints(state.position, state.velocity, state.acceleration)
        braking = times < self.lead
        if braking.any():
            braked = self.brake.sample_many(times[braking])
            for field in ("position", "velocity", "acceleration"):
                getattr(sample, field)[braking] = getattr(braked, field)
        return sample

    def active_joint(self, t: float) -> int:
        return ALL_JOINTS

    def fraction(self, t: float) -> float:
        """Share (0 to 1) of the line covered at plan time ``t`` (s)."""
        if self.line.length == 0.0:
            return 1.0 if t >= self.duration else 0.0
        return self.path_state(t - self.lead)[0] / self.line.length

    def distance_to_go(self, t: float) -> float:
        """Distance (m) along the segment from the reference at plan time ``t`` to its end."""
        return (1.0 - self.fraction(t)) * self.line.distance

    def deviation(self, t: float, q: Any) -> float:
        """How far (m) the tool at joints ``q`` is from the line at plan time ``t`` (s); 0
        while the joints brake before it."""
        return 0.0 if t < self.lead else self.line.deviation(q)

    def braked(self, t: float) -> LinearPath:
        """This path until plan time ``t`` (s), then braked to rest along the line as fast as
        its limits allow (during the joint brake before the line: that brake, no line)."""
        if t < self.lead:
            return LinearPath(self.line, (), self.limits, self.brake)
        local = min(t - self.lead, self.path_duration)
        velocity = ruckig.ControlInterface.Velocity
        stop = path_profile(self.limits, velocity, self.path_state(local))
        kept = tuple((start, trajectory) for start, trajectory in self.profile if start < local)
        return LinearPath(self.line, (*kept, (local, stop)), self.limits, self.brake)
