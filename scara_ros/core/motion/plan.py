"""A planned joint motion: ruckig segments chained in plan time, sampled one or many (no ROS).

Plan time t (s) is 0 at the state the plan starts from; joint vectors are (q1, q2, d3, q4) in
(rad, rad, m, rad).
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass
from functools import cached_property
from typing import Any, NamedTuple

import numpy as np
import ruckig

from scara_ros.core.motion.ruckig_calls import DOFS, ZEROS, RuckigState
from scara_ros.core.outcome import ErrorCode, RefusedError, Verdict
from scara_ros.core.sample import JointSample

ALL_JOINTS = -1  # Segment.active_joint when every joint may move


class Segment(NamedTuple):
    """One ruckig trajectory of a plan, from plan time ``start_time`` for ``duration`` (s).

    It ends at ``final`` (rad, rad, m, rad) with ``final_velocity`` and
    ``final_acceleration`` (per s and s^2: at rest, except where a plan passes a waypoint).
    ``trajectory`` is ruckig's, in segment time; ``active_joint`` is -1 when every joint
    follows it, or 1-4 when only that joint does and the others rest at ``final``.
    """

    start_time: float
    duration: float
    active_joint: int
    final: np.ndarray
    trajectory: ruckig.Trajectory
    final_velocity: tuple[float, ...] = ZEROS
    final_acceleration: tuple[float, ...] = ZEROS

    @property
    def end_time(self) -> float:
        """Plan time (s) at which the segment ends."""
        return self.start_time + self.duration

    @property
    def final_state(self) -> RuckigState:
        """Where the segment ends: position, velocity, acceleration."""
        return RuckigState(self.final.tolist(), self.final_velocity, self.final_acceleration)

    def ends_like(self, other: Segment) -> bool:
        """True if both segments end in the same state, to the bit."""
        return self.final_state == other.final_state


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
            rest = (segment.final, np.zeros(DOFS), np.zeros(DOFS))
            for values, resting in zip(state, rest, strict=True):
                values[:joint], values[joint + 1 :] = resting[:joint], resting[joint + 1 :]
        return JointSample(*state)

    def sample_many(self, times: Any) -> JointSample:
        """The planned states at an array (...) of plan times (s), shape (..., 4), vectorised."""
        times = np.clip(np.asarray(times, dtype=float), 0.0, self.duration)
        return evaluate_pieces(self._pieces, times)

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
    moving = range(DOFS) if segment.active_joint == ALL_JOINTS else [segment.active_joint - 1]
    pieces = np.array(
        [
            profile_pieces(profiles[j]) if j in moving else rest_pieces(segment.final[j])
            for j in range(DOFS)
        ]
    ).transpose(1, 0, 2)
    pieces[0] = segment.start_time + np.minimum(pieces[0], segment.duration)
    return pieces


def profile_pieces(profile: Any) -> list[list[float]]:
    """Start (s), p, v, a, j of one coordinate's ruckig profile: 2 braking, 7 phases, then
    hold."""
    brake = profile.brake
    phase_starts = np.cumsum([brake.duration, *profile.t]).tolist()
    return [
        [0.0, brake.t[0], *phase_starts],
        [*brake.p, *profile.p],
        [*brake.v, *profile.v],
        [*brake.a, *profile.a],
        [*brake.j, *profile.j, 0.0],
    ]


def rest_pieces(position: float) -> list[list[float]]:
    """Start (s), p, v, a, j of a joint resting at ``position``, in the layout above."""
    return [[0.0] * 10, [position] * 10, [0.0] * 10, [0.0] * 10, [0.0] * 10]


def evaluate_pieces(pieces: np.ndarray, times: np.ndarray) -> JointSample:
    """States (..., D) at plan times (...) (s) from constant-jerk pieces (5, D, K) of D
    coordinates (the joints, or a path's one)."""
    starts, position, velocity, acceleration, jerk = pieces
    dofs = len(starts)
    flat = times.ravel()
    piece = np.stack([np.searchsorted(row, flat, side="right") - 1 for row in starts], -1)
    joint = np.arange(dofs)
    tau = flat[:, None] - starts[joint, piece]
    p, v, a, j = (x[joint, piece] for x in (position, velocity, acceleration, jerk))
    state = np.stack(
        [
            p + tau * (v + tau * (a / 2.0 + tau * j / 6.0)),
            v + tau * (a + tau * j / 2.0),
            a + tau * j,
        ]
    )
    return JointSample(*state.reshape(3, *times.shape, dofs))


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
class PlanResult(Verdict):
    """``plan`` if ``success``, else None, ``code`` INVALID_GOAL (a plan fails only on what
    it was asked) and ``reason`` naming the problem and the limit.

    ``late``: waypoints that the limits do not let the arm reach at their requested times.
    """

    plan: Plan | None = None
    late: tuple[LateWaypoint, ...] = ()

    @classmethod
    def planned(cls, plan: Plan, late: tuple[LateWaypoint, ...] = ()) -> PlanResult:
        return cls(ErrorCode.SUCCESSFUL, "", plan, tuple(late))

    @classmethod
    def refused(cls, error: RefusedError) -> PlanResult:
        return cls(error.verdict.code, error.verdict.reason)
