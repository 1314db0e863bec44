"""Every node entry point stops cleanly on SIGINT and SIGTERM; arms in namespaces stay apart."""

from __future__ import annotations

import signal

import numpy as np
import pytest
from conftest import NodeProcess, start_node
from rclpy.action import ActionClient
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from scara_interfaces.action import MoveJoints
from scara_ros.client import spin_until_done
from scara_ros.processes import NODES

pytestmark = pytest.mark.ros


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("entry_point", NODES)
def test_entry_point_exits_cleanly_on_signal(entry_point, sig):
    node = NodeProcess(entry_point)
    node.wait_for("[INFO]")  # its start line: a signal while it imports kills it
    node.process.send_signal(sig)
    status, output = node.stop()
    assert status == 0, output
    assert "Traceback" not in output


@pytest.fixture(scope="module")
def arm1():
    yield from start_node("scara_joint_simulator", "--ros-args", "-r", "__ns:=/arm1")


@pytest.fixture(scope="module")
def arm2():
    yield from start_node("scara_joint_simulator", "--ros-args", "-r", "__ns:=/arm2")


def test_two_arms_in_namespaces_have_no_crosstalk(ros_client, arm1, arm2):
    seen = {name: [] for name in ("/arm1/joint_states", "/arm2/joint_states", "/joint_states")}
    for topic, inbox in seen.items():
        ros_client.node.create_subscription(JointState, topic, inbox.append, 100)
    mover = ActionClient(ros_client.node, MoveJoints, "/arm1/scara/move_joints")
    assert mover.wait_for_server(timeout_sec=15)
    assert ros_client.call(Trigger, "/arm2/scara/reset", Trigger.Request()).success
    goal = mover.send_goal_async(MoveJoints.Goal(positions=[0.5, 1.0, 0.1, 0.3]))
    assert spin_until_done(ros_client.executor, goal, 10.0) and goal.result().accepted
    result = goal.result().get_result_async()
    assert spin_until_done(ros_client.executor, result, 20.0)
    assert result.result().result.success
    ros_client.spin_until(lambda: False, timeout=0.3)
    arm1 = np.array([m.position for m in seen["/arm1/joint_states"]])
    arm2 = np.array([m.position for m in seen["/arm2/joint_states"]])
    assert len(arm1) > 50 and len(arm2) > 50 and not seen["/joint_states"]
    np.testing.assert_allclose(arm1[-1], [0.5, 1.0, 0.1, 0.3], atol=1e-3)
    assert np.ptp(arm2, axis=0).max() < 1e-9  # arm 2 never moved
