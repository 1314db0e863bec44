"""How the core reports the end of a request: an error code and a reason (no ROS)."""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum


class ErrorCode(IntEnum):
    """Why a goal or request ended as it did.

    0 to -5 are control_msgs' FollowJointTrajectory result codes, with their meanings; the
    simulator's own start at -100.
    """

    SUCCESSFUL = 0
    INVALID_GOAL = -1
    INVALID_JOINTS = -2
    OLD_HEADER_TIMESTAMP = -3
    PATH_TOLERANCE_VIOLATED = -4
    GOAL_TOLERANCE_VIOLATED = -5
    PREEMPTED = -100  # a newer goal, trajectory, velocity command or reset took over
    CANCELED = -101  # canceled on request; the arm came to rest
    STOPPED = -102  # the simulation stopped (blow-up or fault) until a reset
    REFUSED = -103  # a command that cannot be applied now, for the reason given


@dataclass(frozen=True, eq=False)
class Outcome:
    """How a command or goal ended: ``code`` and ``reason`` ('' or what, and which limit).

    ``time`` (s) is the simulated time then and ``position`` (rad, rad, m, rad) where the arm
    was; a goal adds the largest tracking error it saw (rad or m), a trajectory its late
    waypoints.
    """

    code: ErrorCode
    reason: str
    time: float
    position: tuple[float, ...]
    max_tracking_error: float = 0.0
    late: tuple = ()

    @property
    def success(self) -> bool:
        return self.code == ErrorCode.SUCCESSFUL

    @property
    def canceled(self) -> bool:
        return self.code == ErrorCode.CANCELED
