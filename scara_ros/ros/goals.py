"""Running an action goal on the ArmController: wait for its ticket, relay cancel, feedback."""

from __future__ import annotations

from collections.abc import Callable

from rclpy.action.server import ServerGoalHandle
from rclpy.node import Node

from scara_ros.core.outcome import Outcome
from scara_ros.core.owner.arm_controller import ArmController, Ticket
from scara_ros.ros.stop import STOP

# s an ended goal stays with its action server (its handle, result and status) for a result
# request still to come; clients ask for the result as the goal is accepted. rclpy's default,
# 900 s, kept every goal of a fleet that took a goal every 0.2 s for a quarter of an hour:
# its memory grew by 20 MB an hour, and each status message listed them all.
RESULT_TIMEOUT_SEC = 60


class AcceptedGoals:
    """The tickets of accepted goals, from their start until they execute on ``arm``."""

    def __init__(self, node: Node, arm: ArmController) -> None:
        self.node, self.arm = node, arm
        self._tickets: dict[bytes, Ticket] = {}

    def start(self, handle: ServerGoalHandle, ticket: Ticket) -> None:
        self._tickets[bytes(handle.goal_id.uuid)] = ticket
        handle.execute()

    def execute(
        self,
        handle: ServerGoalHandle,
        period: Callable[[], float],
        feedback: Callable[[ServerGoalHandle, Ticket], None],
    ) -> Outcome | None:
        """:func:`follow` the goal's ticket."""
        ticket = self._tickets.pop(bytes(handle.goal_id.uuid))
        return follow(
            self.node, self.arm, handle, ticket, period, lambda: feedback(handle, ticket)
        )


def follow(
    node: Node,
    arm: ArmController,
    handle: ServerGoalHandle,
    ticket: Ticket,
    period: Callable[[], float],
    feedback: Callable[[], None],
) -> Outcome | None:
    """Wait for ``ticket``'s outcome, calling ``feedback()`` every ``period()`` s and passing
    a cancel request on to ``arm``; end ``handle`` as the outcome says. None if the process
    stops first (:data:`STOP`): the goal is then aborted, while its server can still say so."""
    canceling = False
    while (outcome := ticket.wait(period())) is None:
        if STOP.requested() or not node.context.ok():
            handle.abort()
            return None
        if handle.is_cancel_requested and not canceling:
            arm.cancel(ticket)
            canceling = True
        feedback()
    if outcome.success:
        handle.succeed()
    elif outcome.canceled and handle.is_cancel_requested:
        handle.canceled()
    else:
        handle.abort()
    return outcome
