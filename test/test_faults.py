"""Faults: a node killed mid-motion does not take the others down, and comes back."""

from __future__ import annotations

import signal
import time

import numpy as np
import pytest
from conftest import NodeProcess, start_node
from geometry_msgs.msg import PoseStamped
from rclpy.action import ActionClient
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from scara_interfaces.action import MoveJoints
from scara_ros.client import spin_until_done

pytestmark = pytest.mark.ros

TARGET = [1.5, 1.8, 0.25, 2.0]  # rad, rad, m, rad: a move of several seconds at this scaling
SCALING = 0.3
# s without the Jacobian node. Restarted sooner than about a second after a SIGKILL, the new
# node's first /joint_states took up to 3 s to arrive (measured): the running participants
# still serve the dead one's endpoints for a moment. After 3 s, 0.5-1.1 s.
OUTAGE_SEC = 3.0
STALL_SEC = 0.25  # s between two joint states (the simulator's stamps) that count as a stall


@pytest.fixture(scope="module", autouse=True)
def simulator():
    yield from start_node("scara_joint_simulator")


def test_jacobian_node_killed_during_a_move_then_restarted(ros_client):
    poses: list[tuple[float, PoseStamped]] = []
    ros_client.node.create_subscription(
        PoseStamped, "/scara/ee_pose", lambda m: poses.append((time.monotonic(), m)), 10
    )
    states: list[JointState] = []
    ros_client.node.create_subscription(JointState, "/joint_states", states.append, 100)
    jacobian = NodeProcess("scara_jacobian")
    assert ros_client.spin_until(lambda: poses, timeout=15), "no ee_pose before the fault"
    mover = ActionClient(ros_client.node, MoveJoints, "/scara/move_joints")
    assert mover.wait_for_server(timeout_sec=15)
    assert ros_client.call(Trigger, "/scara/reset", Trigger.Request()).success
    goal = mover.send_goal_async(MoveJoints.Goal(positions=TARGET, velocity_scaling=SCALING))
    assert spin_until_done(ros_client.executor, goal, 10.0) and goal.result().accepted
    ros_client.spin_until(lambda: False, timeout=0.3)
    jacobian.process.send_signal(signal.SIGKILL)
    jacobian.process.wait(timeout=5)
    ros_client.spin_until(lambda: False, timeout=0.3)  # drain what was in flight
    poses.clear()
    states.clear()
    ros_client.spin_until(lambda: False, timeout=OUTAGE_SEC)
    assert not poses, "ee_pose kept coming after SIGKILL"
    stamps = np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in states])
    assert stamps[-1] - stamps[0] > OUTAGE_SEC - 0.3, "the simulator stalled"
    assert np.diff(stamps).max() < STALL_SEC, "the simulator stalled"  # its own clock
    assert np.ptp([m.position for m in states], axis=0).max() > 0.1, "the move stalled"

    restarted_at = time.monotonic()
    replacement = NodeProcess("scara_jacobian")
    try:
        assert ros_client.spin_until(lambda: poses, timeout=10)
        first = poses[0][0]
        print(f"ee_pose again {first - restarted_at:.2f} s after the restart")
        assert first - restarted_at < 2.0
        result = goal.result().get_result_async()
        assert spin_until_done(ros_client.executor, result, 20.0)
        assert result.result().result.success, result.result().result.message
        final = np.array(result.result().result.final_positions)
        np.testing.assert_allclose(final, TARGET, atol=1e-3)
    finally:
        status, output = replacement.stop()
    assert status == 0, output
