"""Every entry point stops at SIGINT and at SIGTERM, idle and with goals running: exit status
0 within STOP_LIMIT_SEC, goals in flight aborted (the client hears so), and nothing printed
but what stopped (no stack of a stalled teardown: stop.bounded_teardown)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest
from conftest import NodeProcess
from control_msgs.action import FollowJointTrajectory
from rclpy.action import ActionClient
from test_panel import free_port
from test_trajectory_controller import STATUS_ABORTED, trajectory

from scara_interfaces.action import MoveJoints
from scara_ros.client import spin_until_done

pytestmark = pytest.mark.ros

STOP_LIMIT_SEC = 3.0
SIGNALS = [signal.SIGINT, signal.SIGTERM]
FORBIDDEN = ("Traceback", "nanobind", "leaked", "[ERROR]", "(most recent call first)")
ARMS = ["cell1/arm1", "cell1/arm2", "cell2/arm1"]
BIND_SHM = 'mount --bind "$0" /dev/shm && exec "$@"'  # runs "$@" with the folder $0 as /dev/shm
FAR = [2.0, -2.0, 0.3, 4.0]  # from the initial positions: seconds of motion at low scaling


def stop(node: NodeProcess, signum: signal.Signals) -> str:
    """Send ``signum``; assert a clean, quiet exit in time; return the output."""
    node.process.send_signal(signum)
    start = time.monotonic()
    try:
        status = node.process.wait(timeout=STOP_LIMIT_SEC)
    except subprocess.TimeoutExpired:
        status = None
    elapsed = time.monotonic() - start
    _, output = node.stop(timeout=1.0)
    assert status == 0, f"status {status} after {elapsed:.2f} s:\n{output}"
    for text in FORBIDDEN:
        assert text not in output, output
    return output


def goals_in_flight(ros_client, clients: list[tuple[ActionClient, object]]) -> list:
    """Send each goal; return their result futures once every one is accepted."""
    results = []
    for client, goal in clients:
        assert client.wait_for_server(timeout_sec=15)
        sent = client.send_goal_async(goal)
        assert spin_until_done(ros_client.executor, sent, 10.0) and sent.result().accepted
        results.append(sent.result().get_result_async())
    ros_client.spin_until(lambda: False, timeout=0.5)  # moving
    assert not any(result.done() for result in results)
    return results


def assert_aborted(ros_client, results: list) -> None:
    """Every goal ended as aborted, and its client heard it before the server went."""
    assert ros_client.spin_until(lambda: all(result.done() for result in results), 5.0)
    assert [result.result().status for result in results] == [STATUS_ABORTED] * len(results)


def move_far(ros_client, namespace: str = "") -> tuple[ActionClient, MoveJoints.Goal]:
    client = ActionClient(ros_client.node, MoveJoints, f"{namespace}/scara/move_joints")
    return client, MoveJoints.Goal(positions=FAR, mode="sequential", velocity_scaling=0.05)


def follow_far(ros_client, namespace: str) -> tuple[ActionClient, FollowJointTrajectory.Goal]:
    name = f"{namespace}/scara_arm_controller/follow_joint_trajectory"
    client = ActionClient(ros_client.node, FollowJointTrajectory, name)
    path = trajectory([1.0, 20.0], [[0.0, 0.5, 0.0, 0.0], FAR])
    return client, FollowJointTrajectory.Goal(trajectory=path)


IDLE = {
    "scara_ik_service": ((), "serving scara/solve_ik"),
    "scara_jacobian": ((), "serving scara/compute_jacobian"),
    "scara_joint_simulator": ((), "simulating at"),
    "scara_fleet_simulator": (("--ros-args", "-p", f"arms:=[{', '.join(ARMS)}]"), "simulating 3"),
}


@pytest.mark.parametrize("signum", SIGNALS, ids=lambda s: s.name)
@pytest.mark.parametrize("entry_point", IDLE)
def test_an_idle_node_stops_cleanly(entry_point, signum):
    args, marker = IDLE[entry_point]
    node = NodeProcess(entry_point, *args)
    node.wait_for(marker)
    assert f"stopped by {signum.name}" in stop(node, signum)


@pytest.mark.skipif(os.geteuid() != 0, reason="a private /dev/shm needs root (mount)")
def test_a_stopped_node_and_the_command_leave_no_shared_memory(tmp_path):
    """Fast DDS's shared-memory files go with their participant: left behind, they fill
    /dev/shm run after run (a node's action servers kept its participant alive)."""
    own_shm = ["unshare", "--mount", "--propagation", "private", "sh", "-c", BIND_SHM, tmp_path]
    for entry_point, (args, marker) in IDLE.items():
        node = NodeProcess(entry_point, *args, prefix=own_shm)
        node.wait_for(marker)
        if entry_point == "scara_joint_simulator":  # the command's action client too
            move = [sys.executable, "-m", "scara_ros.cli", "move", "--joints", "0.1", "0.6"]
            subprocess.run([*own_shm, *move, "0", "0"], check=True, capture_output=True)
        stop(node, signal.SIGINT)
        assert not [f.name for f in tmp_path.iterdir() if "fastrtps" in f.name], entry_point


@pytest.mark.parametrize("signum", SIGNALS, ids=lambda s: s.name)
def test_the_panel_stops_cleanly(signum):
    node = NodeProcess("scara_panel", "--ros-args", "-p", f"port:={free_port()}")
    node.wait_for("scara panel: http://")
    assert f"stopped by {signum.name}" in stop(node, signum)


@pytest.mark.parametrize("signum", SIGNALS, ids=lambda s: s.name)
def test_the_simulator_stops_with_goals_running(ros_client, signum):
    node = NodeProcess("scara_joint_simulator")
    node.wait_for("simulating at")
    results = goals_in_flight(ros_client, [move_far(ros_client)])
    stop(node, signum)
    assert_aborted(ros_client, results)


@pytest.mark.parametrize("signum", SIGNALS, ids=lambda s: s.name)
def test_the_fleet_stops_with_goals_running(ros_client, signum):
    node = NodeProcess("scara_fleet_simulator", *IDLE["scara_fleet_simulator"][0])
    node.wait_for("simulating 3")
    goals = [move_far(ros_client, f"/{ARMS[0]}")]
    goals += [follow_far(ros_client, f"/{arm}") for arm in ARMS[1:]]
    results = goals_in_flight(ros_client, goals)
    stop(node, signum)
    assert_aborted(ros_client, results)


@pytest.mark.parametrize("goal", [False, True], ids=["idle", "goal running"])
@pytest.mark.parametrize("signum", SIGNALS, ids=lambda s: s.name)
def test_bringup_stops_every_node_cleanly(ros_client, signum, goal):
    node = NodeProcess("scara", "bringup")
    node.wait_for(*(marker for _, marker in list(IDLE.values())[:3]))
    results = goals_in_flight(ros_client, [move_far(ros_client)]) if goal else []
    output = stop(node, signum)
    assert output.count("stopped by SIGINT") == 3, output  # bringup passes SIGINT on
    assert output.rstrip().endswith("stopped every node"), output
    if goal:
        assert_aborted(ros_client, results)


STALLED = """
import ctypes, time
from scara_ros.ros.stop import STOP, bounded_teardown
STOP.request("SIGINT")
with bounded_teardown("stalled", 0.2):
    {stall}
"""


def run_stalled(stall: str) -> tuple[subprocess.CompletedProcess, float]:
    """A process that stops and then stalls in its teardown; its result and wall time (s)."""
    start = time.monotonic()
    code = STALLED.format(stall=stall)
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=10)
    return done, time.monotonic() - start


def test_a_stalled_teardown_ends_the_process_in_time():
    done, elapsed = run_stalled("time.sleep(10)")
    assert done.returncode == 0 and elapsed < 5.0, (elapsed, done.stderr)
    assert done.stderr == "stalled: stopped; teardown still running after 0.2 s: exiting\n"


def test_a_teardown_stalled_holding_the_gil_ends_with_its_stack():
    done, elapsed = run_stalled("ctypes.PyDLL(None).sleep(10)  # C, holding the GIL")
    assert done.returncode == 1 and elapsed < 5.0, (elapsed, done.stderr)
    assert "(most recent call first)" in done.stderr and "line 6 in <module>" in done.stderr
