"""A dead link (test/netns.py): host B's cable pulled for 5 s and for 30 s during a goal.

Host A runs the IK service and the simulator, with a listener of its own; host B the
clients: one kept across the module (test/host_client.py), as a planner or panel is, and
`scara` commands started when needed. The arm goes on with what it was given; the far
goal ends with its result once the link is back; calls from B work again within
RECOVERY; `scara move` across a cut exits with its documented status. Fast DDS drops a
participant it has not heard from for its lease (20 s): the 30 s cut outlasts it. Figures
are in docs/network.md.
"""

from __future__ import annotations

import time
from collections.abc import Iterator

import numpy as np
import pytest
from conftest import NodeProcess
from host_client import HostClient, connected, popen_scara, read_until
from netns import NEEDS_ROOT, Host, network, serving

from scara_ros.cli_commands import SILENCE_SEC
from scara_ros.core.arm.kinematics import forward
from scara_ros.core.arm.model import load_model
from scara_ros.exit_codes import NO_NODE, OK

pytestmark = [pytest.mark.ros, NEEDS_ROOT]

MODEL = load_model()
LEASE = 20.0  # s: Fast DDS's default lease duration, which config/fastdds.xml keeps
START, TARGET = [0.0, 0.5, 0.0, 0.0], [0.6, 1.1, 0.1, -0.5]  # rad, rad, m, rad
GOAL_SECONDS = 4.0  # the trajectory's length: it ends while the link is down
CUT_AFTER = 1.0  # s after the goal's acceptance
RESULT_WITHIN = 5.0  # s after the link returns (measured 0.04-0.97 s)
RECOVERY = 10.0  # s after the link returns until B's calls work (measured up to 4.5 s)
MAX_PAUSE = 1.0  # s: the longest silence of /joint_states on the simulator's host
IK_POSE = [float(v) for v in (*forward(MODEL, np.array(TARGET))[0], 0.0)]


@pytest.fixture(scope="module")
def hosts(tmp_path_factory) -> Iterator[list[Host]]:
    with network("d", 2, tmp_path_factory.mktemp("dead")) as both:
        yield both


@pytest.fixture(scope="module")
def nodes(hosts) -> Iterator[dict[str, NodeProcess]]:
    yield from serving(hosts[0], "scara_ik_service", "scara_joint_simulator")


@pytest.fixture(scope="module")
def far(hosts, nodes) -> Iterator[HostClient]:
    yield from connected(hosts[1], IK_POSE)


@pytest.fixture(scope="module")
def near(hosts, nodes) -> Iterator[HostClient]:
    """A listener on the simulator's host: what happens there while B is cut off."""
    yield from connected(hosts[0], IK_POSE)


def pull_cable(host: Host, seconds: float) -> tuple[float, float]:
    """The link of ``host`` down for ``seconds``; the wall times it went down and up."""
    down = time.time()
    host.set_link(False)
    try:
        time.sleep(seconds)
    finally:
        host.set_link(True)
    return down, time.time()


def assert_the_arm_went_on(states: dict, down: float, up: float, target: list[float]) -> None:
    """The listener on A heard the simulator while B was cut off, never silent for long (a
    loaded machine pauses it for up to 0.5 s), and the arm reached ``target``."""
    assert states["non_finite"] == 0
    stamps = np.array(states["stamps"])
    during = stamps[(stamps > down - 1) & (stamps < up + 1)]
    assert np.diff(during).max() < MAX_PAUSE
    np.testing.assert_allclose(states["positions"][-1], target, atol=2e-3)
    print(f"\non host A, {len(during) / (up - down + 2):.0f} states per s during the cut")


@pytest.mark.parametrize(
    ("cut", "target"), [(5.0, TARGET), pytest.param(30.0, START, marks=pytest.mark.slow)]
)
def test_a_goal_goes_on_across_a_cut_and_the_far_host_recovers(hosts, far, near, cut, target):
    b = hosts[1]
    far.send("follow", points=[[GOAL_SECONDS, *target]], timeout=CUT_AFTER + cut + RESULT_WITHIN)
    assert far.read(within=20)["accepted"]
    near.send("states", seconds=CUT_AFTER + cut + 1)
    time.sleep(CUT_AFTER)
    down, up = pull_cable(b, cut)
    fresh = popen_scara(b, "ik", *map(str, IK_POSE[:3]), "--timeout", str(RECOVERY))

    goal = far.answer(within=RESULT_WITHIN + 5)
    assert goal["stage"] == "done", f"timed out waiting for the {goal['stage']}"
    assert goal["error_code"] == 0, goal["message"]
    assert goal["ended"] - up < RESULT_WITHIN
    answered = far.ask("until_ik", within=RECOVERY + 5, pose=IK_POSE, timeout=RECOVERY)
    assert answered["answered"], f"no IK answer within {RECOVERY:g} s of the link's return"
    resumed = far.ask("until_states", within=RECOVERY + 5, count=10, timeout=RECOVERY)
    streams = {qos: log["received"][9] - up for qos, log in resumed["states"].items()}
    assert all(t < RECOVERY for t in streams.values()), f"/joint_states back after {streams}"
    assert_the_arm_went_on(near.answer(within=10)["states"]["reliable"], down, up, target)
    graph = [*goal["graph"], *answered["graph"], *resumed["graph"]]
    lost = [t - down for t, count in graph if count == 0]  # /joint_states publishers known
    back = [t - up for t, count in graph if count > 0 and t > down]
    if cut > LEASE:  # A's participant was dropped at its lease and found again
        assert len(lost) == 1 and lost[0] == pytest.approx(LEASE, abs=2.0)
        assert len(back) == 1 and 0 < back[0] < RECOVERY
        assert goal["asked"] == 2  # the first request's answer went with the participant
    else:
        assert not lost and goal["asked"] == 1
    _, errors = fresh.communicate(timeout=RECOVERY + 20)
    assert fresh.returncode == OK, errors
    print(
        f"\n{cut:g} s cut: far participant lost after {lost[0] if lost else '-'} s, back"
        f" {back[0] if back else '-'} s after the link; the result {goal['ended'] - up:.2f} s,"
        f" an IK answer {answered['answered'] - up:.2f} s after, 10 states on each"
        f" subscription {max(streams.values()):.2f} s after, a new scara ik exited"
        f" {time.time() - up:.2f} s after"
    )


def test_scara_move_across_a_cut_exits_with_a_lost_server_and_then_works(hosts, far, near):
    b = hosts[1]
    assert far.ask("move_joints", within=30, positions=START, timeout=20)["success"]
    move = popen_scara(b, "move", "--joints", *map(str, TARGET), "--scaling", "0.2")
    read_until(move.stderr, lambda text: b"%" in text, within=30)  # the goal runs: its bar
    near.send("states", seconds=8.0)
    down = time.time()
    b.set_link(False)
    try:
        _, errors = move.communicate(timeout=SILENCE_SEC + 3)
        exited = time.time() - down
    finally:
        b.set_link(True)
    up = time.time()
    assert move.returncode == NO_NODE, errors  # lost the server, or its answer to the goal
    assert errors.strip().splitlines()[-1].startswith("scara move: "), errors
    assert_the_arm_went_on(near.answer(within=15)["states"]["reliable"], down, up, TARGET)

    again = popen_scara(b, "move", "--joints", *map(str, START), "--timeout", str(RECOVERY))
    _, errors = again.communicate(timeout=RECOVERY + 20)
    assert again.returncode == OK, errors
    print(f"\nscara move: exit {NO_NODE} {exited:.2f} s into the cut; the next move exited 0")
