"""A Fast DDS discovery server between three hosts whose multicast is blocked (test/netns.py).

Host A runs the wheel's `fast-discovery-server` and `scara bringup` (IK service, Jacobian
node, simulator), host B a fleet, host C the `scara` command and probes. Every host drops
all multicast, so no participant finds another by DDS's own discovery: only through the
server, whose address each takes from ROS_DISCOVERY_SERVER. Then the server is killed and
started again. Creating namespaces needs root and blocking multicast nftables; elsewhere
those tests are skipped.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator

import numpy as np
import pytest
from conftest import BIN, NodeProcess
from netns import NEEDS_NFT, NEEDS_ROOT, Host, network
from test_hosts import EE_POSE_PROBE, TARGET

from scara_ros.core.arm.kinematics import forward
from scara_ros.core.arm.model import load_model
from scara_ros.exit_codes import NO_NODE

pytestmark = pytest.mark.ros

MODEL = load_model()
PORT = 11811  # the server's UDP port (Fast DDS's default): each host has its own ports
DISCOVERY = 20  # s: --timeout of the clients while discovery goes through the server
START_UP = 120  # s: the fleet compiles its loop (about 6 s) on a machine other runs load
UNFOUND = 5  # s: --timeout of a client that must find nothing
# A crashed server's clients hold it until its lease ends (Fast DDS's default leaseDuration,
# which fast-discovery-server keeps): restarted sooner, it may not be found again.
SERVER_LEASE = 20.0  # s
RECOVERED = 30.0  # s from a restart to the first answered call (measured 1.5-7.6 s)
FLEET_ARM, FLEET_TARGET = "cell1/arm2", [0.4, 0.8, 0.05, 0.2]
BACK = ["0", "0.5", "0", "0"]  # rad, rad, m, rad: where the moves after a restart go
WHOLE_GRAPH_PROBE = """
import json, sys, time, rclpy
rclpy.init()
node = rclpy.create_node("scara_graph_probe")
deadline = time.monotonic() + float(sys.argv[1])
while "scara_jacobian" not in node.get_node_names() and time.monotonic() < deadline:
    rclpy.spin_once(node, timeout_sec=0.1)
end = time.monotonic() + 2.0  # the topics of a node come after its name
while time.monotonic() < end:
    rclpy.spin_once(node, timeout_sec=0.1)
print(json.dumps({"nodes": node.get_node_names(),
                  "topics": [name for name, _ in node.get_topic_names_and_types()]}))
"""

# Calls /scara/solve_fk once a second for argv[1] s after its first answer (said 'ready'),
# each within 2 s; then prints how many were answered and how many were not.
FK_CALLER = """
import json, sys, time, rclpy
from scara_interfaces.srv import SolveFK
rclpy.init()
node = rclpy.create_node("scara_fk_caller")
client = node.create_client(SolveFK, "/scara/solve_fk")
counts, end = {"answered": 0, "lost": 0}, None
while end is None or time.monotonic() < end:
    if client.wait_for_service(timeout_sec=2.0):
        future = client.call_async(SolveFK.Request(positions=[0.1, 0.2, 0.0, 0.0]))
        rclpy.spin_until_future_complete(node, future, timeout_sec=2.0)
        if end is None and future.done():
            print("ready", flush=True)
            end = time.monotonic() + float(sys.argv[1])
        elif end is not None:
            counts["answered" if future.done() else "lost"] += 1
    time.sleep(1.0)
print(json.dumps(counts), flush=True)
"""


def on_hosts(test):
    return NEEDS_ROOT(NEEDS_NFT(test))


@pytest.fixture(scope="module")
def hosts(tmp_path_factory) -> Iterator[list[Host]]:
    with network("s", 3, tmp_path_factory.mktemp("hosts")) as three:
        for host in three:
            host.block_multicast()
        yield three


def via_server(hosts: list[Host]) -> dict[str, str]:
    """The environment that points a participant at the server on host A."""
    return {"ROS_DISCOVERY_SERVER": f"{hosts[0].address}:{PORT}"}


def start_server(host: Host) -> NodeProcess:
    arguments = ("-i", "0", "-l", host.address, "-p", str(PORT))
    server = host.start("fast-discovery-server", *arguments)
    try:
        server.wait_for("Server is running", timeout=20)
    except AssertionError:
        server.stop()
        raise
    return server


def scara(host: Host, *args: str, timeout: float = DISCOVERY, **env: str):
    """`scara ARGS` on ``host`` (its exit code and output)."""
    cli = (sys.executable, "-m", "scara_ros.cli")
    return host.run(*cli, *args, "--timeout", str(timeout), timeout=timeout + 60, **env)


def succeeds(result: subprocess.CompletedProcess) -> subprocess.CompletedProcess:
    assert result.returncode == 0, result.stderr
    return result


@on_hosts
def test_without_a_server_hosts_that_block_multicast_find_no_one(hosts):
    a, _, c = hosts
    ik = a.start("scara_ik_service")
    try:
        ik.wait_for("serving scara/solve_ik")
        result = scara(c, "ik", "0.5", "0.3", "0.5", timeout=UNFOUND)
        assert result.returncode == NO_NODE, result.stderr
        assert "no /scara/solve_ik service" in result.stderr
    finally:
        status, output = ik.stop()
    assert status == 0, output


@pytest.fixture(scope="module")
def server(hosts) -> Iterator[list[NodeProcess]]:
    """The running server, in a list so that a test can restart it."""
    running = [start_server(hosts[0])]
    yield running
    status, output = running[0].stop()
    assert status == 0, output


@pytest.fixture(scope="module")
def cell(hosts, server) -> Iterator[None]:
    a, b, _ = hosts
    env, arms = via_server(hosts), "arms:=[cell1/arm1, cell1/arm2]"
    started = {
        "scara bringup": a.start("scara", "bringup", **env),
        "scara_fleet_simulator": b.start("scara_fleet_simulator", "--ros-args", "-p", arms, **env),
    }
    try:
        started["scara bringup"].wait_for("running; Ctrl-C stops every node", timeout=START_UP)
        started["scara_fleet_simulator"].wait_for("simulating 2 arms", timeout=START_UP)
        yield
    finally:
        stopped = {name: node.stop(timeout=20) for name, node in started.items()}
    for name, (status, output) in stopped.items():
        assert status == 0, f"{name} exited with {status}:\n{output}"


@on_hosts
def test_every_node_and_the_cli_meet_through_the_server(hosts, cell):
    c, env = hosts[2], via_server(hosts)
    (x, y, z), yaw = forward(MODEL, np.array(TARGET))
    solution = json.loads(
        succeeds(scara(c, "ik", str(x), str(y), str(z), "--yaw", str(yaw), "--json", **env)).stdout
    )
    np.testing.assert_allclose(solution["positions"], TARGET, atol=1e-9)  # service C -> A

    succeeds(scara(c, "move", "--joints", *map(str, TARGET), **env))  # action C -> A
    state = json.loads(succeeds(scara(c, "state", "--once", "--json", **env)).stdout)
    np.testing.assert_allclose(state["position"], TARGET, atol=2e-3)  # /joint_states A -> C

    jacobian = json.loads(
        succeeds(scara(c, "jacobian", *map(str, TARGET), "--json", **env)).stdout
    )
    assert len(jacobian["jacobian"]) == 6
    probe = succeeds(c.run(sys.executable, "-c", EE_POSE_PROBE, **env))  # the Jacobian node
    np.testing.assert_allclose(json.loads(probe.stdout), [x, y, z], atol=2e-3)

    succeeds(scara(c, "--arm", FLEET_ARM, "move", "--joints", *map(str, FLEET_TARGET), **env))
    arm = json.loads(
        succeeds(scara(c, "--arm", FLEET_ARM, "state", "--once", "--json", **env)).stdout
    )
    np.testing.assert_allclose(arm["position"], FLEET_TARGET, atol=2e-3)  # the fleet on B


def whole_graph(host: Host, **env: str) -> dict[str, list[str]]:
    probe = succeeds(host.run(sys.executable, "-c", WHOLE_GRAPH_PROBE, str(DISCOVERY), **env))
    return json.loads(probe.stdout)


@on_hosts
def test_a_view_of_the_whole_graph_needs_a_super_client(hosts, cell):
    """A client learns every node but only the endpoints that match its own (the scara
    commands make the endpoints they use); a super client, as `ros2 topic list` needs,
    learns every endpoint."""
    c, env = hosts[2], via_server(hosts)
    client = whole_graph(c, **env)
    assert {"scara_jacobian", "scara_fleet_simulator"} <= set(client["nodes"])
    assert "/scara/ee_twist" not in client["topics"]
    everything = whole_graph(c, ROS_SUPER_CLIENT="TRUE", **env)
    assert {"/scara/ee_twist", f"/{FLEET_ARM}/joint_states"} <= set(everything["topics"])


def seconds_until_answered(host: Host, env: dict[str, str]) -> tuple[float, list[str]]:
    """Call `scara ik` from ``host`` until it is answered or RECOVERED s have passed; the
    seconds that took and why each call before failed."""
    start, failures = time.monotonic(), []
    while time.monotonic() - start < RECOVERED:
        result = scara(host, "ik", "0.5", "0.3", "0.5", timeout=UNFOUND, **env)
        if result.returncode == 0:
            break
        failures.append(f"{time.monotonic() - start:.1f} s: {result.stderr.strip()}")
    return time.monotonic() - start, failures


@on_hosts
def test_the_server_killed_and_started_again_after_its_lease_is_found_again(hosts, cell, server):
    """A client that had found its server before goes on calling it while the server is
    down; new calls from host C reach host A and the fleet on B within RECOVERED s of the
    restart. (Started again within its lease, the server may not be found again, even
    after a SIGINT: not within 38 s once in eleven tries; docs/discovery.md.)"""
    c, env = hosts[2], via_server(hosts)
    outage = SERVER_LEASE + 5.0
    command = [*c.prefix, sys.executable, "-c", FK_CALLER, str(outage)]
    caller = subprocess.Popen(command, stdout=subprocess.PIPE, text=True, env=c.env(**env))
    try:
        assert caller.stdout.readline() == "ready\n"
        server[0].process.kill()
        server[0].stop()
        killed = time.monotonic()
        down = scara(c, "ik", "0.5", "0.3", "0.5", timeout=UNFOUND, **env)
        assert down.returncode == NO_NODE, down.stderr  # nothing new is found while it is down
        counts = json.loads(caller.stdout.readline())  # what had found its server talks on
        assert counts["lost"] == 0 and counts["answered"] >= outage / 2, counts
    finally:
        caller.kill()
        caller.wait()
    time.sleep(max(0.0, killed + outage - time.monotonic()))
    restarted = time.monotonic()
    server[0] = start_server(hosts[0])
    answered, failures = seconds_until_answered(c, env)
    print(f"restarted after its lease: first IK answer {answered:.1f} s after the restart")
    assert answered < RECOVERED, "\n".join(failures)
    succeeds(scara(c, "move", "--joints", *BACK, **env))
    succeeds(scara(c, "--arm", FLEET_ARM, "move", "--joints", *BACK, **env))
    print(f"restarted after its lease: both moves done {time.monotonic() - restarted:.1f} s after")


def test_the_documented_command_runs_the_wheels_server():
    """`fastdds discovery` with the venv's bin on the PATH (docs/discovery.md): the wheel's
    fast-discovery-server, with the library path the venv's Python sets."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    env = {**os.environ, "PATH": f"{BIN}{os.pathsep}{os.environ['PATH']}"}
    command = [str(BIN / "fastdds"), "discovery", "-i", "0", "-l", "127.0.0.1", "-p", str(port)]
    server = subprocess.Popen(
        command, stdout=subprocess.PIPE, text=True, env=env, start_new_session=True
    )
    try:
        lines = [server.stdout.readline() for _ in range(6)]
        assert "### Server is running ###\n" in lines, lines
        assert f"UDPv4:[127.0.0.1]:{port}" in "".join(lines)
    finally:
        os.killpg(server.pid, signal.SIGINT)
        rest = server.communicate(timeout=10)[0]
    assert "Server shut down" in rest
