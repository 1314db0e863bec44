"""Pacing a simulation loop against the wall clock, and measuring what it achieves (no ROS).

Times are wall seconds of ``time.monotonic()`` and simulated seconds.
"""

from __future__ import annotations

import time

MAX_LAG_SEC = 0.25  # wall s a loop may fall behind and catch up; beyond that, time slips


class Pacer:
    """Deadlines ``period`` wall seconds apart (``time.monotonic()``), for a loop that
    sleeps until each."""

    def __init__(self) -> None:
        self.deadline = time.monotonic()

    def next(self, period: float) -> None:
        """The next deadline, ``period`` s after the last. A loop more than MAX_LAG_SEC behind
        does not catch up: it sleeps a whole period, and simulated time slips."""
        now = time.monotonic()
        self.deadline += period
        if self.deadline < now - MAX_LAG_SEC:
            self.deadline = now + period


class RealTimeMeter:
    """The real-time factor a loop achieves (simulated s per wall s), over windows of
    ``window`` wall seconds, and how far behind its deadlines it runs."""

    def __init__(self, sim_time: float, window: float = 1.0) -> None:
        self.window = window
        self.factor = 0.0
        self.behind = 0.0  # s: how far the last deadline lay in the past
        self._start = (time.monotonic(), sim_time)

    def update(self, sim_time: float, deadline: float) -> bool:
        """Record a step to ``sim_time`` due at ``deadline``; True once a window is over."""
        now = time.monotonic()
        self.behind = max(now - deadline, 0.0)
        wall0, sim0 = self._start
        if sim_time < sim0:  # reset: measure afresh
            self.restart(sim_time)
            return False
        if now - wall0 < self.window:
            return False
        self.factor = (sim_time - sim0) / (now - wall0)
        self._start = (now, sim_time)
        return True

    def restart(self, sim_time: float) -> None:
        """Measure afresh from ``sim_time`` now (after a reset or a pause)."""
        self._start = (time.monotonic(), sim_time)
