"""Soak, five minutes: benchmarks/bench_soak.py's fleet of 20 arms, IK service and Jacobian
node under a stream of goals of every kind and IK calls from three client processes."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

from bench_soak import GOAL_PERIOD_SEC, IK_CLIENTS, IK_RATE_HZ, KINDS, RATE_HZ, soak

pytestmark = [pytest.mark.ros, pytest.mark.slow]

# Five minutes, not two: the fleet's memory rises for its first minutes whatever the code
# (the goals kept 60 s filling, the executors' threads starting), 19 MB/h over the second
# minute of the fixed fleet's hour, as fast as the leak; over minutes 2.5-5, the issue's
# window, the leak grew the fleet +19.6 MB/h and the fixed fleet 3-7 (docs/soak.md).
MINUTES = 5.0
MIN_RATE = 0.9 * RATE_HZ  # every arm, in every window, on 2 cores busy with all of it
MAX_SLOPE_MB_PER_HOUR = 10.0  # over the second half (RSS, read every 2 s, moves at random)


def test_five_minutes_of_goals_and_ik_calls_end_right_and_leak_nothing():
    report = soak(MINUTES)
    report.print_summary()
    seconds = MINUTES * 60
    assert sum(report.goals.values()) >= 0.8 * seconds / GOAL_PERIOD_SEC
    assert set(report.goals) == set(KINDS)
    assert report.ik_answers >= 0.5 * seconds * IK_CLIENTS * IK_RATE_HZ
    assert len(report.rates) >= 3
    problems = report.problems(max_slope=MAX_SLOPE_MB_PER_HOUR, min_rate=MIN_RATE)
    assert not problems, "\n".join(problems[:20])
