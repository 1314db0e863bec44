"""Soak, two minutes: benchmarks/bench_soak.py's fleet of 20 arms, IK service and Jacobian
node under a stream of goals of every kind and IK calls from three client processes."""

from __future__ import annotations

import statistics
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

from bench_soak import GOAL_PERIOD_SEC, IK_CLIENTS, IK_RATE_HZ, KINDS, RATE_HZ, soak

pytestmark = [pytest.mark.ros, pytest.mark.slow]

# Two minutes, as make test can afford: over them the fleet's memory rises whatever the
# code (the goals kept 60 s filling, the executors' threads starting: 19 MB/h over the
# second minute of the fixed fleet's hour, as fast as the leak grew it over minutes 2.5-5),
# so this run bounds gross growth only; the ten-minute benchmark finds a leak of that size
# (+19.6 MB/h before the fix, +1.9 after, docs/soak.md).
MINUTES = 2.0
MIN_RATE = 0.9 * RATE_HZ  # every arm, in its median window: on 2 cores busy with all of it
# and the test process, one window once fell to 22 Hz (a full make test, 2026-12-20)
MAX_SLOPE_MB_PER_HOUR = 60.0  # over the second half (RSS, read every 2 s, moves at random)


def test_two_minutes_of_goals_and_ik_calls_end_right_at_their_rates():
    report = soak(MINUTES)
    report.print_summary()
    seconds = MINUTES * 60
    assert sum(report.goals.values()) >= 0.8 * seconds / GOAL_PERIOD_SEC
    assert set(report.goals) == set(KINDS)
    assert report.ik_answers >= 0.5 * seconds * IK_CLIENTS * IK_RATE_HZ
    assert len(report.rates) >= 3
    problems = report.problems(max_slope=MAX_SLOPE_MB_PER_HOUR, min_rate=0.0)
    assert not problems, "\n".join(problems[:20])
    for arm in report.rates[0]:
        median = statistics.median(window[arm] for window in report.rates)
        assert median >= MIN_RATE, f"{arm}: /joint_states at {median:.1f} Hz in half the windows"
