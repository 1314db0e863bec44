"""A fault inside the physics loop, injected into a simulator process.

It must not pass silently: the status turns to ERROR with the reason, the running goal is
aborted with it, motion is refused until a reset, and /joint_states keeps coming with the
last finite state.
"""

from __future__ import annotations

import os
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from arm import Arm
from conftest import NodeProcess, start_node
from diagnostic_msgs.msg import DiagnosticStatus

from scara_interfaces.action import MoveJoints
from scara_ros.dds import LATCHED

pytestmark = pytest.mark.ros

TRIGGER = Path(tempfile.mkdtemp()) / "inject"


@pytest.fixture(scope="module")
def node() -> Iterator[NodeProcess]:
    """The simulator in a process of its own that injects a fault when TRIGGER exists."""
    script = Path(__file__).with_name("faulty_simulator.py")
    os.environ["SCARA_FAULT_TRIGGER"] = str(TRIGGER)
    yield from start_node(str(script), prefix=[sys.executable])


def inject_fault(node: NodeProcess) -> None:
    """Make the simulator's next step raise, as a failing reference would."""
    TRIGGER.touch()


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
