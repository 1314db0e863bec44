"""scara_fleet_simulator as a process: ten arms in one loop, each with its own interface."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
from conftest import BIN, start_node
from control_msgs.action import FollowJointTrajectory
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import Point
from parameter_client import Parameters
from rclpy.action import ActionClient
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
from test_cli import printed_joints, scara
from test_tf_publisher import MOVING, frames, latched_static, stamp_ns, values
from tf2_msgs.msg import TFMessage

from scara_interfaces.action import MoveJoints, MoveLinear
from scara_ros.client import spin_until_done
from scara_ros.core.arm.frames import joint_transforms
from scara_ros.core.arm.kinematics import forward
from scara_ros.core.arm.model import load_model
from scara_ros.core.params import config_path, load_params_file
from scara_ros.dds import LATCHED

pytestmark = pytest.mark.ros

ARMS = [f"cell{1 + i // 5}/arm{1 + i % 5}" for i in range(10)]  # cell1/arm1 .. cell2/arm5
HOME = load_params_file(config_path("simulator.yaml"))["initial_positions"]
OWN_HOME = [0.5, 0.3, 0.05, 0.2]  # cell2/arm2's own initial positions
MODEL = load_model()
TOLERANCE = load_params_file(config_path("motion.yaml"))["motion.goal_tolerance"]


@pytest.fixture(scope="module")
def fleet():
    yield from start_node(
        "scara_fleet_simulator",
        "--ros-args",
        "-p",
        f"arms:=[{', '.join(ARMS)}]",
        "-p",
        f"initial_positions_of.cell2.arm2:={OWN_HOME}",
    )


class Fleet:
    """The latest joint state and status of every arm, seen from this process."""

    def __init__(self, ros_client) -> None:
        self.ros, node = ros_client, ros_client.node
        self.states: dict[str, list[JointState]] = {arm: [] for arm in ARMS}
        self.status: dict[str, DiagnosticStatus] = {}
        for arm in ARMS:
            node.create_subscription(
                JointState, f"/{arm}/joint_states", self.states[arm].append, 100
            )
            node.create_subscription(
                DiagnosticStatus,
                f"/{arm}/scara/simulator_status",
                lambda msg, arm=arm: self.status.__setitem__(arm, msg),
                LATCHED,
            )
        assert ros_client.spin_until(lambda: all(self.states.values()), 20.0), "no joint_states"

    def position(self, arm: str) -> np.ndarray:
        return np.array(self.states[arm][-1].position)

    def wait(self, seconds: float) -> None:
        self.ros.spin_until(lambda: False, timeout=seconds)

    def move(self, arm: str, target: list[float]):
        client = ActionClient(self.ros.node, MoveJoints, f"/{arm}/scara/move_joints")
        assert client.wait_for_server(timeout_sec=10)
        future = client.send_goal_async(MoveJoints.Goal(positions=target))
        assert spin_until_done(self.ros.executor, future, 10.0) and future.result().accepted
        result = future.result().get_result_async()
        assert spin_until_done(self.ros.executor, result, 20.0)
        return result.result().result


@pytest.fixture(scope="module")
def arms(ros_client, fleet) -> Fleet:
    return Fleet(ros_client)


def test_every_arm_publishes_its_joint_states_at_100_hz_from_its_initial_positions(arms):
    for states in arms.states.values():
        states.clear()
    arms.wait(2.0)
    for arm, states in arms.states.items():
        stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in states]
        rate = (len(stamps) - 1) / (stamps[-1] - stamps[0])
        assert rate == pytest.approx(100.0, rel=0.05), arm
        home = OWN_HOME if arm == "cell2/arm2" else HOME
        np.testing.assert_allclose(arms.position(arm), home, atol=1e-6, err_msg=arm)


def test_a_goal_moves_its_arm_only_and_a_reset_brings_only_it_back(arms, ros_client):
    others = {arm: arms.position(arm) for arm in ARMS if arm != "cell1/arm3"}
    target = [0.6, 1.0, 0.1, -0.4]
    result = arms.move("cell1/arm3", target)
    assert result.success, result.message
    arms.wait(0.2)
    np.testing.assert_allclose(arms.position("cell1/arm3"), target, atol=TOLERANCE)
    for arm, before in others.items():
        np.testing.assert_allclose(arms.position(arm), before, atol=1e-9, err_msg=arm)
    reset = ros_client.call(Trigger, "/cell1/arm3/scara/reset", Trigger.Request())
    assert reset.success, reset.message
    arms.wait(0.3)
    np.testing.assert_allclose(arms.position("cell1/arm3"), HOME, atol=1e-6)


def test_two_arms_move_at_once_each_to_its_own_target(arms):
    targets = {"cell1/arm1": [0.3, 0.9, 0.05, 0.3], "cell2/arm5": [-0.4, 1.2, 0.1, -0.3]}
    clients = {
        arm: ActionClient(arms.ros.node, MoveJoints, f"/{arm}/scara/move_joints")
        for arm in targets
    }
    futures = []
    for arm, target in targets.items():
        assert clients[arm].wait_for_server(timeout_sec=10)
        futures.append(clients[arm].send_goal_async(MoveJoints.Goal(positions=target)))
    results = []
    for future in futures:
        assert spin_until_done(arms.ros.executor, future, 10.0)
        results.append(future.result().get_result_async())
    for result in results:
        assert spin_until_done(arms.ros.executor, result, 20.0)
        assert result.result().result.success
    arms.wait(0.2)
    for arm, target in targets.items():
        np.testing.assert_allclose(arms.position(arm), target, atol=TOLERANCE, err_msg=arm)


def test_an_arm_of_the_fleet_runs_a_straight_line(arms, ros_client):
    arm = "cell2/arm4"
    assert ros_client.call(Trigger, f"/{arm}/scara/reset", Trigger.Request()).success
    arms.wait(0.3)
    others = {other: arms.position(other) for other in ARMS if other != arm}
    start, _ = forward(MODEL, arms.position(arm))
    end = start + np.array([-0.3, 0.3, -0.1])
    client = ActionClient(ros_client.node, MoveLinear, f"/{arm}/scara/move_linear")
    assert client.wait_for_server(timeout_sec=10)
    goal = MoveLinear.Goal(position=Point(x=end[0], y=end[1], z=end[2]), yaw=0.3)
    arms.states[arm].clear()
    future = client.send_goal_async(goal)
    assert spin_until_done(arms.ros.executor, future, 10.0) and future.result().accepted
    result = future.result().get_result_async()
    assert spin_until_done(arms.ros.executor, result, 20.0)
    line = result.result().result
    assert line.success, line.message
    assert line.position_error < 1e-5 and 0.0 < line.max_path_deviation < 2e-4
    arms.wait(0.1)
    points = forward(MODEL, np.array([m.position for m in arms.states[arm]]))[0]
    axis = (end - start) / np.linalg.norm(end - start)
    off_line = points - start - np.outer((points - start) @ axis, axis)
    assert np.linalg.norm(off_line, axis=1).max() < 2e-4
    for other, before in others.items():
        # 1e-6: an arm may still settle by nanometres from an earlier test's goal
        np.testing.assert_allclose(arms.position(other), before, atol=1e-6, err_msg=other)


def test_every_arm_has_the_trajectory_controller_and_a_status(arms):
    for arm in ARMS:
        client = ActionClient(
            arms.ros.node,
            FollowJointTrajectory,
            f"/{arm}/scara_arm_controller/follow_joint_trajectory",
        )
        assert client.wait_for_server(timeout_sec=10), arm
    assert arms.ros.spin_until(lambda: len(arms.status) == len(ARMS), 10.0)
    for arm, status in arms.status.items():
        assert (
            status.level == DiagnosticStatus.OK and status.name == f"/{arm}/scara_joint_simulator"
        )


def test_fast_dds_sends_from_batch_scheduled_threads(fleet, arms):
    """config/fleet_fastdds.xml: a sending thread woken on the writer's core must not
    preempt the writer (it would spin on the writer's mutex)."""
    tasks = Path(f"/proc/{fleet.process.pid}/task")
    senders = [t for t in tasks.iterdir() if (t / "comm").read_text().startswith("dds.asyn")]
    assert senders
    assert {os.sched_getscheduler(int(t.name)) for t in senders} == {os.SCHED_BATCH}


def test_publish_tf_sends_every_arm_in_one_message_its_frames_under_its_namespace(arms):
    parameters = Parameters(arms.ros, "/scara_fleet_simulator")
    received: list[TFMessage] = []
    arms.ros.node.create_subscription(TFMessage, "/tf", received.append, 100)

    def stamped_alike() -> list[tuple[TFMessage, list[JointState]]]:
        """Each /tf message with every arm's joint state of its stamp."""
        states = [{stamp_ns(m.header): m for m in arms.states[arm]} for arm in ARMS]
        found = []
        for message in received:
            stamp = stamp_ns(message.transforms[0].header)
            if all(stamp in by_stamp for by_stamp in states):
                found.append((message, [by_stamp[stamp] for by_stamp in states]))
        return found

    for states in arms.states.values():  # the module's states so far: slow to search
        states.clear()
    assert parameters.set("publish_tf", True).successful
    try:
        assert arms.ros.spin_until(stamped_alike, 10.0), "no /tf stamped as the joint states"
        static = latched_static(arms.ros)
    finally:
        assert parameters.set("publish_tf", False).successful
    assert frames(static) == [(f"{arm}/link4", f"{arm}/tool0") for arm in ARMS]
    message, states = stamped_alike()[-1]
    expected = [(f"{arm}/{j.parent}", f"{arm}/{j.child}") for arm in ARMS for j in MOVING]
    assert frames(message) == expected
    translations, quaternions = values(message)
    for k, state in enumerate(states):
        expected_translations, expected_quaternions = joint_transforms(MOVING, state.position)
        rows = slice(k * len(MOVING), (k + 1) * len(MOVING))
        np.testing.assert_allclose(translations[rows], expected_translations, atol=1e-12)
        np.testing.assert_allclose(quaternions[rows], expected_quaternions, atol=1e-12)


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("arms:=[arm1, arm1]", "names an arm twice"),
        ("arms:=[1arm]", "is not a relative namespace"),
        ("arms:=[/abs]", "is not a relative namespace"),
    ],
)
def test_a_bad_fleet_configuration_stops_the_node_with_the_reason(override, message):
    command = [str(BIN / "scara_fleet_simulator"), "--ros-args", "-p", override]
    result = subprocess.run(command, capture_output=True, text=True, timeout=30)
    assert result.returncode != 0 and message in result.stderr


def test_the_cli_drives_and_reads_one_arm_of_the_fleet_by_its_namespace(arms):
    target = [-0.3, 0.7, 0.08, 0.5]
    arms.wait(1.0)  # the arms moved before have settled
    others = {arm: arms.position(arm) for arm in ARMS if arm != "cell1/arm4"}
    move = scara("--arm", "cell1/arm4", "move", "--joints", *map(str, target), "--timeout", "10")
    assert move.returncode == 0, move.stderr
    state = scara("--arm", "/cell1/arm4/", "state", "--once", "--timeout", "10")
    assert state.returncode == 0, state.stderr
    np.testing.assert_allclose(printed_joints(state.stdout), target, atol=TOLERANCE)
    arms.wait(0.2)
    for arm, before in others.items():
        np.testing.assert_allclose(arms.position(arm), before, atol=1e-9, err_msg=arm)
    missing = scara("--arm", "cell9/arm9", "move", "--joints", *map(str, target), "--timeout", "1")
    assert missing.returncode == 3 and "/cell9/arm9/scara/move_joints" in missing.stderr
