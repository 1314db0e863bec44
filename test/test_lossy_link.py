"""A link that loses packets (test/netns.py): 0, 10 and 30 % of the UDP packets dropped at
random, both ways, between host A (the IK service, the simulator) and host B (the clients).

Host B's client (test/host_client.py) keeps one participant for the whole module, as a
planner or panel does; the calls, goals and /joint_states it sees are measured against the
clean link of the same run. The figures are in docs/network.md.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Iterator

import numpy as np
import pytest
from conftest import NodeProcess
from host_client import HostClient, connected, delivered
from netns import NEEDS_NFT, NEEDS_ROOT, Host, network, serving

from scara_ros.core.arm.kinematics import forward
from scara_ros.core.arm.model import load_model

pytestmark = [pytest.mark.ros, NEEDS_ROOT, NEEDS_NFT]

MODEL = load_model()
LOSSES = (0, 10, 30)  # % of the UDP packets each host drops
CONFIGURATIONS = [
    [0.6, 1.1, 0.12, -0.4],
    [0.2, 0.9, 0.05, 0.3],
    [-0.5, 1.3, 0.1, 0.0],
    [0.9, 0.7, 0.0, 1.0],
    [0.1, 1.5, 0.15, -1.0],
]  # rad, rad, m, rad: IK targets, each reached by the right elbow
GOALS = ([0.6, 1.1, 0.1, -0.5], [0.0, 0.5, 0.0, 0.0])  # there and back
CALL_TIMEOUT = 10.0  # s: each call's and goal's own timeout on host B
SLOWEST_CALL = 3.0  # s: bound of an IK call at any loss (with Fast DDS's 3 s heartbeat: 9 s)
GOAL_DELAY = 4.0  # s: bound of what loss adds to a goal (3 s heartbeats: 21 s)
STATES_WINDOW = 5.0  # s of /joint_states measured per loss
CLEAN: dict[str, float] = {}  # the clean link's figures, for the lossy ones


def pose(q: list[float]) -> list[float]:
    (x, y, z), yaw = forward(MODEL, np.array(q))
    return [float(x), float(y), float(z), float(yaw)]


@pytest.fixture(scope="module")
def hosts(tmp_path_factory) -> Iterator[list[Host]]:
    with network("l", 2, tmp_path_factory.mktemp("lossy")) as both:
        yield both


@pytest.fixture(scope="module")
def nodes(hosts) -> Iterator[dict[str, NodeProcess]]:
    yield from serving(hosts[0], "scara_ik_service", "scara_joint_simulator")


@pytest.fixture(scope="module")
def far(hosts, nodes) -> Iterator[HostClient]:
    yield from connected(hosts[1], pose(CONFIGURATIONS[0]))


@pytest.fixture(scope="module")
def near(hosts, nodes) -> Iterator[HostClient]:
    """A client on the simulator's host: what was published (the link is not crossed)."""
    yield from connected(hosts[0])


@pytest.fixture(params=LOSSES, ids=[f"{loss}%" for loss in LOSSES])
def loss(request, hosts) -> Iterator[int]:
    for host in hosts:
        host.drop_udp(request.param)
    yield request.param
    for host in hosts:
        host.drop_udp(0)


def test_ik_calls_are_answered_through_loss(far, loss):
    poses = [pose(q) for q in CONFIGURATIONS] * 2
    answer = far.ask("ik", within=len(poses) * CALL_TIMEOUT + 5, poses=poses, timeout=CALL_TIMEOUT)
    seconds = [call["seconds"] for call in answer["calls"]]
    for call, q in zip(answer["calls"], CONFIGURATIONS * 2, strict=True):
        assert call["positions"] is not None, call["message"]
        np.testing.assert_allclose(call["positions"], q, atol=1e-9)
    print(f"\n{loss} % loss: IK calls p50 {np.median(seconds):.3f} s, max {max(seconds):.3f} s")
    assert max(seconds) < SLOWEST_CALL


@pytest.mark.parametrize("action", ["move_joints", "follow"])
def test_goals_succeed_through_loss(far, loss, action):
    durations = []
    for target in GOALS:
        follow = {"points": [[1.0, *target]]}  # reached in 1 s
        request = {"positions": target} if action == "move_joints" else follow
        answer = far.ask(action, within=CALL_TIMEOUT + 5, timeout=CALL_TIMEOUT, **request)
        assert answer["stage"] == "done", f"timed out waiting for the {answer['stage']}"
        if action == "move_joints":
            assert answer["success"], answer["message"]
            np.testing.assert_allclose(answer["final_positions"], target, atol=2e-3)
        else:
            assert answer["error_code"] == 0, answer["message"]
        durations.append(answer["ended"] - answer["sent"])
    slowest = max(durations)
    CLEAN.setdefault(action, slowest)  # the 0 % case runs first
    print(f"\n{loss} % loss: {action} goals {', '.join(f'{d:.2f}' for d in durations)} s")
    assert slowest < CLEAN[action] + GOAL_DELAY


def test_a_new_scara_command_finds_the_nodes_through_loss(hosts, nodes, loss):
    """A fresh process: discovery itself crosses the lossy link."""
    x, y, z, yaw = map(str, pose(CONFIGURATIONS[1]))
    began = time.monotonic()
    command = [sys.executable, "-m", "scara_ros.cli", "ik", x, y, z, "--yaw", yaw, "--json"]
    result = hosts[1].run(*command, "--timeout", "20", timeout=40)
    assert result.returncode == 0, result.stderr
    print(f"\n{loss} % loss: scara ik from host B in {time.monotonic() - began:.2f} s")


def test_joint_states_keep_their_rate_through_loss(far, near, loss):
    """Best effort loses about the dropped share, at the rate; reliable repairs what it can
    while the writer still holds it (its 10 samples: 0.1 s), late by the repair. Shares are
    of what a listener on host A got; on a loaded machine a subscriber misses a few."""
    near.send("states", seconds=STATES_WINDOW + 1)
    answer = far.ask("states", within=STATES_WINDOW + 10, seconds=STATES_WINDOW)
    published = near.answer(within=10)["states"]["reliable"]
    period = np.median(np.diff(published["stamps"]))
    figures = {}
    for qos, states in answer["states"].items():
        assert states["non_finite"] == 0
        stamps = np.array(states["stamps"])
        latency = np.array(states["received"]) - stamps
        assert np.all(np.diff(stamps) > 0), f"{qos}: states out of order or repeated"
        assert np.median(np.diff(stamps)) == pytest.approx(period, rel=0.1)  # at the rate
        figures[qos] = (delivered(states, published), *np.percentile(latency, [50, 99]))
    print(
        f"\n{loss} % loss, /joint_states at host B ({1 / period:.0f} Hz): "
        + "; ".join(
            f"{qos} {share:.1%} of the states, latency p50 {p50 * 1e3:.1f} ms,"
            f" p99 {p99 * 1e3:.0f} ms"
            for qos, (share, p50, p99) in figures.items()
        )
    )
    best_effort, reliable = figures["best_effort"][0], figures["reliable"][0]
    assert best_effort == pytest.approx(1 - loss / 100, abs=0.1)
    assert reliable > 0.75 and reliable >= best_effort - 0.01  # the same at 0 %
    assert figures["reliable"][2] < 1.0  # s: p99 latency, repairs included
