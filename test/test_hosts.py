"""Two hosts made of network namespaces (test/netns.py): DDS across a perfect link.

Host A runs the IK service and the simulator, host B the Jacobian node and the clients.
Creating namespaces needs root; elsewhere the module is skipped.
"""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Iterator

import numpy as np
import pytest
from conftest import NodeProcess
from netns import NEEDS_ROOT, Host, network

from scara_ros.core.arm.kinematics import forward
from scara_ros.core.arm.model import load_model

pytestmark = [pytest.mark.ros, NEEDS_ROOT]

MODEL = load_model()
DISCOVERY = "20"  # s: --timeout of the clients while discovery crosses the link
TARGET = [0.6, 1.1, 0.12, -0.4]  # rad, rad, m, rad
EE_POSE_PROBE = """
import json, rclpy
from geometry_msgs.msg import PoseStamped
rclpy.init()
node = rclpy.create_node("scara_pose_probe")
poses = []
node.create_subscription(PoseStamped, "/scara/ee_pose", poses.append, 10)
while not poses:
    rclpy.spin_once(node, timeout_sec=0.1)
p = poses[-1].pose.position
print(json.dumps([p.x, p.y, p.z]))
"""


@pytest.fixture(scope="module")
def hosts(tmp_path_factory) -> Iterator[list[Host]]:
    with network("h", 2, tmp_path_factory.mktemp("hosts")) as both:
        yield both


@pytest.fixture(scope="module")
def nodes(hosts) -> Iterator[dict[str, NodeProcess]]:
    a, b = hosts
    started = {
        "scara_ik_service": a.start("scara_ik_service"),
        "scara_joint_simulator": a.start("scara_joint_simulator"),
        "scara_jacobian": b.start("scara_jacobian"),
    }
    yield started
    for name, node in started.items():
        status, output = node.stop()
        assert status == 0, f"{name} exited with {status}:\n{output}"


def scara(host: Host, *args: str) -> subprocess.CompletedProcess:
    """`scara ARGS` on ``host``; fails the test unless it exits 0."""
    result = host.run(sys.executable, "-m", "scara_ros.cli", *args, "--timeout", DISCOVERY)
    assert result.returncode == 0, result.stderr
    return result


def test_services_actions_and_topics_cross_the_link(hosts, nodes):
    a, b = hosts
    received_before = a.packets_received(), b.packets_received()
    (x, y, z), yaw = forward(MODEL, np.array(TARGET))
    solution = json.loads(
        scara(b, "ik", str(x), str(y), str(z), "--yaw", str(yaw), "--json").stdout
    )
    np.testing.assert_allclose(solution["positions"], TARGET, atol=1e-9)  # service B -> A

    scara(b, "move", "--joints", *map(str, TARGET))  # action B -> A
    state = json.loads(scara(b, "state", "--once", "--json").stdout)  # /joint_states A -> B
    np.testing.assert_allclose(state["position"], TARGET, atol=2e-3)

    probe = b.run(sys.executable, "-c", EE_POSE_PROBE)  # the Jacobian node on B follows A's arm
    assert probe.returncode == 0, probe.stderr
    np.testing.assert_allclose(json.loads(probe.stdout), [x, y, z], atol=2e-3)

    jacobian = json.loads(scara(a, "jacobian", *map(str, TARGET), "--json").stdout)  # A -> B
    assert len(jacobian["jacobian"]) == 6
    after = a.packets_received(), b.packets_received()
    assert all(now > before + 100 for now, before in zip(after, received_before, strict=True))


@pytest.fixture(scope="module")
def fleets(hosts, nodes) -> Iterator[None]:
    a, b = hosts
    started = [
        a.start("scara_fleet_simulator", "--ros-args", "-p", "arms:=[cell1/arm1, cell1/arm2]"),
        b.start("scara_fleet_simulator", "--ros-args", "-p", "arms:=[cell2/arm1]"),
    ]
    yield
    for node in started:
        status, output = node.stop()
        assert status == 0, f"scara_fleet_simulator exited with {status}:\n{output}"


@pytest.mark.parametrize(
    ("client", "arm", "target"),
    [(1, "cell1/arm2", [0.4, 0.8, 0.05, 0.2]), (0, "cell2/arm1", [-0.3, 1.0, 0.1, -0.2])],
)
def test_a_client_on_one_host_drives_a_fleets_arm_on_the_other(hosts, fleets, client, arm, target):
    host = hosts[client]
    scara(host, "--arm", arm, "move", "--joints", *map(str, target))
    state = json.loads(scara(host, "--arm", arm, "state", "--once", "--json").stdout)
    np.testing.assert_allclose(state["position"], target, atol=2e-3)
