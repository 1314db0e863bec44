"""Parameters through the standard parameter services, from another process.

Read-only ones are refused; live ones change behaviour or are refused with the reason and
change nothing; what a dump writes is always a params file the node starts with.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
import yaml
from arm import Arm
from conftest import NodeProcess
from parameter_client import Parameters, plain
from rosgraph_msgs.msg import Clock
from watch import StateWatcher

from scara_interfaces.action import MoveJoints
from scara_interfaces.srv import SolveIK
from scara_ros.client import spin_until_done
from scara_ros.core.arm.model import load_model

pytestmark = pytest.mark.ros

MODEL = load_model()
STARTUP_SEC = 20.0  # s: a node starting on a busy 2-core machine, with discovery


def rate(seconds: float = 1.5) -> float:
    """The /joint_states rate (Hz) seen over ``seconds``, after a settling pause."""
    with StateWatcher() as watcher:
        time.sleep(0.5 + seconds)
    stamps = np.array(watcher.stamps)
    stamps = stamps[stamps > stamps[-1] - seconds]
    return (len(stamps) - 1) / (stamps[-1] - stamps[0])


@pytest.fixture(scope="module")
def simulator_parameters(ros_client, simulator) -> Parameters:
    return Parameters(ros_client, "/scara_joint_simulator")


def test_publish_rate_applies_live(simulator_parameters):
    assert rate() == pytest.approx(100.0, rel=0.05)
    assert simulator_parameters.set("publish_rate", 50.0).successful
    assert rate() == pytest.approx(50.0, rel=0.05)
    assert simulator_parameters.set("publish_rate", 100.0).successful
    assert rate() == pytest.approx(100.0, rel=0.05)


@pytest.mark.parametrize(
    ("name", "value", "reason"),
    [
        ("integrator", "bogus", "integrator = 'bogus' must be one of rkam"),
        ("motion.max_acceleration", [-1.0, 0.0, 5.0, 30.0], "motion.max_acceleration[0]"),
        ("initial_positions", [0.0, 0.5], "initial_positions = [0.0, 0.5] must be 4 finite"),
        ("initial_positions", [0.0, 3.0, 0.0, 0.0], "initial_positions: joint2 = 3"),
        ("publish_rate", 5000.0, "publish_rate"),
        ("control.damping_ratio", [1.0, 1.0], "control.damping_ratio"),
        ("geometry.l1", 0.6, "read-only"),
        ("dynamics.quill_mass", 5.0, "read-only"),
        ("dt", 0.002, "read-only"),
        ("velocity.damping", 0.1, "read-only"),
    ],
)
def test_invalid_or_read_only_values_are_refused_and_change_nothing(
    simulator_parameters, name, value, reason
):
    before = simulator_parameters.get(name)
    result = simulator_parameters.set(name, value)
    assert not result.successful
    assert reason in result.reason
    assert plain(simulator_parameters.get(name)) == plain(before)


def test_an_integer_is_taken_where_a_float_is_declared(simulator_parameters):
    before = plain(simulator_parameters.get("motion.max_acceleration"))
    assert simulator_parameters.set("publish_rate", 50).successful
    assert simulator_parameters.get("publish_rate") == 50.0
    assert isinstance(simulator_parameters.get("publish_rate"), float)
    assert simulator_parameters.set("motion.max_acceleration", [8, 8, 4, 20]).successful
    assert plain(simulator_parameters.get("motion.max_acceleration")) == [8.0, 8.0, 4.0, 20.0]
    assert simulator_parameters.set("motion.max_acceleration", before).successful
    assert simulator_parameters.set("publish_rate", 100.0).successful
    refused = simulator_parameters.set("publish_rate", "fast")
    assert not refused.successful and "DOUBLE" in refused.reason
    assert simulator_parameters.get("publish_rate") == 100.0


def test_motion_limits_apply_live(ros_client, simulator_parameters):
    arm = Arm(ros_client)
    arm.reset()
    slow = MoveJoints.Goal(positions=[0.5, 0.8, 0.1, 0.2], velocity_scaling=0.01)
    assert simulator_parameters.set("motion.max_duration", 10.0).successful
    assert not arm.send(arm.move_joints, slow).accepted
    assert simulator_parameters.set("motion.max_duration", 3600.0).successful
    handle = arm.send(arm.move_joints, slow)
    assert handle.accepted
    assert spin_until_done(ros_client.executor, handle.cancel_goal_async(), 5.0)
    arm.result(handle)


@pytest.mark.parametrize("integrator", ["rk4", "euler", "rkgm1", "rkam"])
def test_the_integrator_switches_live_and_the_arm_moves(
    ros_client, simulator_parameters, integrator
):
    arm = Arm(ros_client)
    arm.reset()
    assert simulator_parameters.set("integrator", integrator).successful
    assert simulator_parameters.set("control.natural_frequency", [25.0, 25.0, 30.0, 30.0])
    target = [0.4, 0.9, 0.1, -0.3]
    result = arm.result(arm.send(arm.move_joints, MoveJoints.Goal(positions=target)))
    assert result.success, result.message
    assert simulator_parameters.set("control.natural_frequency", [20.0, 20.0, 30.0, 30.0])


def has_clock(ros_client) -> bool:
    return ros_client.node.count_publishers("/clock") > 0


def test_clock_exists_only_while_publish_clock_is_true(ros_client, simulator_parameters):
    assert ros_client.spin_until(
        lambda: "/joint_states" in dict(ros_client.node.get_topic_names_and_types()), 10.0
    )
    assert not has_clock(ros_client)
    ticks = []
    ros_client.node.create_subscription(Clock, "/clock", ticks.append, 10)
    assert simulator_parameters.set("publish_clock", True).successful
    assert ros_client.spin_until(lambda: len(ticks) > 10, 5.0)
    assert simulator_parameters.set("publish_clock", False).successful
    ros_client.spin_until(lambda: False, 0.3)
    count = len(ticks)
    assert ros_client.spin_until(lambda: not has_clock(ros_client), 5.0)
    assert len(ticks) <= count + 1


def test_a_dump_is_a_params_file_the_simulator_starts_with(
    simulator_parameters, ros_client, tmp_path
):
    assert simulator_parameters.set("publish_rate", 40.0).successful
    assert not simulator_parameters.set("integrator", "bogus").successful
    dump = simulator_parameters.dump()
    assert dump["publish_rate"] == 40.0 and dump["integrator"] in ("rkam", "rk4")
    path = tmp_path / "dump.yaml"
    path.write_text(yaml.safe_dump({"/**": {"ros__parameters": dump}}))
    node = NodeProcess(
        "scara_joint_simulator", "--ros-args", "--params-file", str(path), "-r", "__ns:=/dumped"
    )
    try:  # a refused file ends the process at once; a slow start on a busy machine is fine
        ros_client.spin_until(
            lambda: (
                node.process.poll() is not None
                or "/dumped/joint_states" in dict(ros_client.node.get_topic_names_and_types())
            ),
            STARTUP_SEC,
        )
        assert node.process.poll() is None, node.log()
    finally:
        node.stop()
    assert simulator_parameters.set("publish_rate", 100.0).successful


def test_ik_reach_tolerance_applies_live(ros_client, ik_node):
    parameters = Parameters(ros_client, "/scara_ik_service")
    request = SolveIK.Request(elbow="right")
    request.position.x, request.position.z = MODEL.reach_max + 0.005, 0.6
    assert not ros_client.call(SolveIK, "/scara/solve_ik", request).success
    assert parameters.set("ik.reach_tolerance", 0.01).successful
    assert ros_client.call(SolveIK, "/scara/solve_ik", request).success
    assert parameters.set("ik.reach_tolerance", 1e-6).successful
    assert not parameters.set("geometry.l2", 0.6).successful
    assert "read-only" in parameters.set("velocity.damping", 0.1).reason  # unused here
