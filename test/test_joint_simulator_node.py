"""The `scara_joint_simulator` entry point as a real process, observed over Fast DDS."""

from __future__ import annotations

import subprocess

import numpy as np
import pytest
from conftest import BIN, start_node
from diagnostic_msgs.msg import DiagnosticStatus
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool, Trigger
from tf2_msgs.msg import TFMessage

from scara_interfaces.srv import Step
from scara_ros.core.arm.model import JOINT_NAMES
from scara_ros.core.params import config_path, load_params_file
from scara_ros.dds import LATCHED

pytestmark = pytest.mark.ros

SETTINGS = load_params_file(config_path("simulator.yaml"))
INITIAL, DT = SETTINGS["initial_positions"], SETTINGS["dt"]
RATE = 200.0


@pytest.fixture(scope="module", autouse=True)
def simulator():
    yield from start_node(
        "scara_joint_simulator",
        "--ros-args",
        "-p",
        f"publish_rate:={RATE}",
        "-p",
        "publish_clock:=true",
    )


@pytest.fixture(scope="module")
def states(ros_client):
    """(publisher's wall time in s, message) of each joint state: kept for seconds, so a
    test process that takes them late on a loaded machine loses none."""
    received: list[tuple[float, JointState]] = []

    def keep(message: JointState, info: dict) -> None:
        received.append((info["source_timestamp"] * 1e-9, message))

    ros_client.node.create_subscription(JointState, "/joint_states", keep, 2000)
    assert ros_client.spin_until(lambda: len(received) > 10, timeout=15)
    return received


def sim_time_of(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def sim_time(msg: JointState) -> float:
    return sim_time_of(msg.header.stamp)


def collect(ros_client, states, seconds: float) -> list[JointState]:
    start = len(states)
    ros_client.spin_until(lambda: False, timeout=seconds)
    return [m for _, m in states[start:]]


def sent_over(states: list[tuple[float, JointState]], start: int, seconds: float) -> bool:
    """Whether the states from index ``start`` on were sent over ``seconds`` s."""
    return len(states) > start and states[-1][0] - states[start][0] >= seconds


def test_publishes_at_the_configured_rate_holding_position(ros_client, states):
    start = len(states)
    assert ros_client.spin_until(lambda: sent_over(states, start, 2.0), timeout=10)
    sent = np.array([t for t, _ in states[start:]])
    messages = [m for _, m in states[start:]]
    # timed by when the simulator sent them (the test process may take them late); the
    # median interval, as one stall of a loaded machine slips time (pacing.MAX_LAG_SEC)
    assert np.median(np.diff(sent)) == pytest.approx(1.0 / RATE, rel=0.05)
    for msg in messages:
        assert list(msg.name) == list(JOINT_NAMES)
        assert np.isfinite(msg.position).all() and np.isfinite(msg.velocity).all()
        np.testing.assert_allclose(msg.position, INITIAL, atol=1e-6)
    stamps = np.array([sim_time(m) for m in messages])
    np.testing.assert_allclose(np.diff(stamps), 1.0 / RATE, rtol=1e-6)


def test_pause_freezes_simulated_time_and_resume_continues(ros_client, states):
    assert ros_client.call(SetBool, "/scara/pause", SetBool.Request(data=True)).success
    collect(ros_client, states, 0.2)
    paused = collect(ros_client, states, 0.5)
    assert len(paused) > 10
    assert len({sim_time(m) for m in paused}) == 1
    assert ros_client.call(SetBool, "/scara/pause", SetBool.Request(data=False)).success
    collect(ros_client, states, 0.2)
    running = collect(ros_client, states, 0.5)
    assert sim_time(running[-1]) > sim_time(paused[-1]) + 0.3


def test_reset_restarts_simulated_time(ros_client, states):
    before = sim_time(collect(ros_client, states, 0.5)[-1])
    assert before > 1.0
    assert ros_client.call(Trigger, "/scara/reset", Trigger.Request()).success
    after = collect(ros_client, states, 0.3)
    assert min(sim_time(m) for m in after) < 0.35
    np.testing.assert_allclose(after[-1].position, INITIAL, atol=1e-6)


def test_step_advances_the_paused_arm_by_whole_steps(ros_client, states):
    assert not ros_client.call(Step, "/scara/step", Step.Request(steps=10)).success  # running
    assert ros_client.call(SetBool, "/scara/pause", SetBool.Request(data=True)).success
    try:
        start = sim_time(collect(ros_client, states, 0.2)[-1])
        answer = ros_client.call(Step, "/scara/step", Step.Request(steps=250))
        assert answer.success, answer.message
        assert sim_time_of(answer.sim_time) == pytest.approx(start + 250 * DT, abs=1e-9)
        assert sim_time(collect(ros_client, states, 0.2)[-1]) == sim_time_of(answer.sim_time)
        too_many = ros_client.call(Step, "/scara/step", Step.Request(steps=10**6))
        assert not too_many.success and "must be from 1 to 1000" in too_many.message
    finally:
        assert ros_client.call(SetBool, "/scara/pause", SetBool.Request(data=False)).success


def test_status_reports_time_and_real_time_factor_each_second(ros_client):
    received = []
    ros_client.node.create_subscription(
        DiagnosticStatus, "/scara/simulator_status", received.append, LATCHED
    )
    assert ros_client.spin_until(lambda: len(received) >= 3, timeout=5)
    assert received[-1].level == DiagnosticStatus.OK
    values = {item.key: item.value for item in received[-1].values}
    assert float(values["real_time_factor"]) == pytest.approx(1.0, abs=0.1)
    assert float(values["target_real_time_factor"]) == 1.0
    assert float(values["simulated_time"]) > 0.0 and float(values["behind"]) < 0.5
    assert values["integrator"] == "rkam" and values["paused"] == "false"


def test_publishes_no_tf_by_default(ros_client, states):
    """robot_state_publisher does it on a ROS install: publish_tf is false unless asked."""
    assert SETTINGS["publish_tf"] is False
    received = []
    ros_client.node.create_subscription(TFMessage, "/tf", received.append, 10)
    ros_client.node.create_subscription(TFMessage, "/tf_static", received.append, LATCHED)
    collect(ros_client, states, 0.5)
    assert not received
    assert ros_client.node.count_publishers("/tf") == 0
    assert ros_client.node.count_publishers("/tf_static") == 0


@pytest.mark.parametrize(
    ("override", "parameter"),
    [
        ("dt:=0.5", "dt"),
        ("integrator:=leapfrog", "integrator"),
        ("publish_rate:=5000.0", "publish_rate"),
        ("initial_positions:=[0.0,3.0,0.0,0.0]", "joint2"),
    ],
)
def test_bad_parameters_stop_the_node_at_start(override, parameter):
    command = [str(BIN / "scara_joint_simulator"), "--ros-args", "-p", override]
    result = subprocess.run(command, capture_output=True, text=True, timeout=30)
    assert result.returncode != 0
    assert parameter in result.stderr
