"""Pacing a simulation loop against the wall clock, and measuring what it achieves (no ROS).

Times are wall seconds of ``time.monotonic()`` and simulated seconds.
"""

from __future__ import annotations

import time

MAX_LAG_SEC = 1.0  # wall seconds the loop may catch up after a stall; beyond, time slips


def sleep_until(deadline: float, idle: bool) -> float:
    """Sleep to ``deadline`` and return it. Behind schedule (the machine was busy), catch up
    without sleeping, but by at most MAX_LAG_SEC: beyond that, simulated time slips."""
    now = time.monotonic()
    if deadline <= now:
        if idle:  # paused and unpaced: do not spin a core
            time.sleep(0.01)
        return max(deadline, now - MAX_LAG_SEC)
    time.sleep(deadline - now)
    return deadline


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
        if now - wall0 < self.window:
            return False
        self.factor = (sim_time - sim0) / (now - wall0)
        self._start = (now, sim_time)
        return True

    def restart(self, sim_time: float) -> None:
        """Measure afresh from ``sim_time`` now (after a reset or a pause)."""
        self._start = (time.monotonic(), sim_time)
