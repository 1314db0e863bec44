"""How the core and the nodes report a refusal or the end of a request: an error code and a
reason (no ROS)."""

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
class Verdict:
    """The one failure vocabulary of core and nodes: ``code`` and ``reason``.

    SUCCESSFUL with '' (or what was done), else the error code and why: the problem, the
    limit, in the request's own values. A check returns one; a function that yields a value
    returns the value or the Verdict that refuses it (never a bare string); plans and outcomes
    are Verdicts with more fields.
    """

    code: ErrorCode
    reason: str

    @property
    def success(self) -> bool:
        return self.code == ErrorCode.SUCCESSFUL


ACCEPTED = Verdict(ErrorCode.SUCCESSFUL, "")


class RefusedError(Exception):
    """A refusal raised where an exception is the right tool: from deep in a computation (the
    planner's checks) or a handler's parsing, up to the one place that turns it into a
    result. ``verdict`` is that result; the message is its reason."""

    def __init__(self, reason: str, code: ErrorCode = ErrorCode.INVALID_GOAL) -> None:
        super().__init__(reason)
        self.verdict = Verdict(code, reason)


@dataclass(frozen=True, eq=False)
class Outcome(Verdict):
    """How a command or goal ended: ``code`` and ``reason`` ('' or what, and which limit).

    ``time`` (s) is the simulated time then and ``position`` (rad, rad, m, rad) where the arm
    was; a goal adds the largest tracking error it saw (rad or m) and, along a straight line,
    the largest distance of the tool from it (m); a trajectory its late waypoints.
    """

    time: float
    position: tuple[float, ...]
    max_tracking_error: float = 0.0
    late: tuple = ()
    max_path_deviation: float = 0.0

    @property
    def canceled(self) -> bool:
        return self.code == ErrorCode.CANCELED
