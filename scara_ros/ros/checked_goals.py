"""What an action server's goal callback found about a request, kept for its start."""

from __future__ import annotations

from typing import Any


class CheckedGoals:
    """The check of each accepted request (its goal, and what came with it) until it starts.

    rclpy hands the goal callback and the accepted-goal callback the same request object, so
    a check is kept by the request's identity; a check kept for another request that had the
    same id (freed, its memory reused) is not handed out.
    """

    def __init__(self) -> None:
        self._kept: dict[int, tuple[Any, Any]] = {}

    def keep(self, request: Any, checked: Any) -> None:
        self._kept[id(request)] = (request, checked)

    def take(self, request: Any) -> Any | None:
        """The check kept for ``request`` (then forgotten), or None if none was kept: the
        goal was accepted by another path than the goal callback."""
        kept, checked = self._kept.pop(id(request), (None, None))
        return checked if kept is request else None
