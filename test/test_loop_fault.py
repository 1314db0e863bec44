"""A fault inside the physics loop, injected into a simulator running in this process.

It must not pass silently: the status turns to ERROR with the reason, the running goal is
aborted with it, motion is refused until a reset, and /joint_states keeps coming with the
last finite state.
"""

from __future__ import annotations

import threading

import numpy as np
import pytest
import rclpy
from arm import Arm
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.qos import DurabilityPolicy, QoSProfile

from scara_interfaces.action import MoveJoints
from scara_ros.nodes.joint_simulator import PARAMS_FILES, JointSimulatorNode, executor
from scara_ros.nodes.params import with_default_params

LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)


class InjectedFaultError(RuntimeError):
    """What the test makes the arm's loop raise."""


@pytest.fixture(scope="module")
def node():
    rclpy.init(args=with_default_params(["scara_joint_simulator"], PARAMS_FILES))
    simulator = JointSimulatorNode()
    spinning = executor()
    spinning.add_node(simulator)
    spinner = threading.Thread(target=spinning.spin, daemon=True)
    spinner.start()
    yield simulator
    spinning.shutdown()
    simulator.destroy_node()
    rclpy.try_shutdown()
    spinner.join(timeout=5.0)


def inject_fault(simulator: JointSimulatorNode) -> None:
    """Make the next step raise, as a failing reference would."""

    def fail(*_):
        raise InjectedFaultError("injected by the test")

    simulator.arm.simulation.loop.command = fail


def test_a_fault_aborts_the_goal_reports_and_holds_until_reset(ros_client, node):
    arm = Arm(ros_client)
    statuses: list[DiagnosticStatus] = []
    ros_client.node.create_subscription(
        DiagnosticStatus, "/scara/simulator_status", statuses.append, LATCHED
    )
    arm.reset()
    handle = arm.send(arm.move_joints, MoveJoints.Goal(positions=[1.5, 1.5, 0.2, 2.0]))
    assert handle.accepted
    arm.wait(0.3)
    inject_fault(node)
    result = arm.result(handle, timeout=5.0)
    assert not result.success
    assert "InjectedFaultError: injected by the test" in result.message
    assert ros_client.spin_until(
        lambda: statuses and statuses[-1].level == DiagnosticStatus.ERROR, 5.0
    )
    assert "InjectedFaultError" in statuses[-1].message
    refused = arm.send(arm.move_joints, MoveJoints.Goal(positions=[0.1, 0.6, 0.0, 0.0]))
    assert not refused.accepted
    arm.states.clear()
    arm.wait(0.5)
    held = arm.positions()
    assert len(held) > 20 and np.isfinite(held).all()
    np.testing.assert_array_equal(held, held[:1].repeat(len(held), 0))

    arm.reset()  # a new loop: the fault is gone with the old one
    assert ros_client.spin_until(lambda: statuses[-1].level == DiagnosticStatus.OK, 5.0)
    target = [0.1, 0.6, 0.05, 0.0]
    done = arm.result(arm.send(arm.move_joints, MoveJoints.Goal(positions=target)))
    assert done.success, done.message
