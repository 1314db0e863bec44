"""Soak, two minutes: benchmarks/bench_soak.py's fleet of 20 arms, IK service and Jacobian
node under a stream of goals of every kind and IK calls from three client processes."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

from bench_soak import GOAL_PERIOD_SEC, IK_CLIENTS, IK_RATE_HZ, KINDS, RATE_HZ, soak

pytestmark = [pytest.mark.ros, pytest.mark.slow]

MINUTES = 2.0
MIN_RATE = 0.9 * RATE_HZ  # every arm, in every window, on 2 cores busy with all of it
# MB per hour over the second minute: kept for rclpy's 15 minutes, the goals grew the fleet
# by 20-32 MB/h at a goal every 0.2 s (issue 22; docs/soak.md), and the goal count asserted
# below keeps that pace; since they are kept 60 s, the second minute measured 7.6 (RSS,
# read every 2 s, moves by tenths of a MB at random).
MAX_SLOPE_MB_PER_HOUR = 15.0


def test_two_minutes_of_goals_and_ik_calls_end_right_and_leak_nothing():
    report = soak(MINUTES)
    report.print_summary()
    seconds = MINUTES * 60
    assert sum(report.goals.values()) >= 0.8 * seconds / GOAL_PERIOD_SEC
    assert set(report.goals) == set(KINDS)
    assert report.ik_answers >= 0.5 * seconds * IK_CLIENTS * IK_RATE_HZ
    assert len(report.rates) >= 3
    problems = report.problems(max_slope=MAX_SLOPE_MB_PER_HOUR, min_rate=MIN_RATE)
    assert not problems, "\n".join(problems[:20])
