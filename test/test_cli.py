"""The `scara` command line as a process, against node processes started by the fixtures."""

from __future__ import annotations

import json
import math
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from conftest import BIN, NodeProcess, start_node
from std_srvs.srv import Trigger

from scara_ros import cli_commands
from scara_ros.cli import DEFAULT_TIMEOUT_SEC, main
from scara_ros.core.arm.kinematics import forward
from scara_ros.core.arm.model import JOINT_NAMES, load_model
from scara_ros.core.params import config_path, load_params_file

pytestmark = pytest.mark.ros

MODEL = load_model()
INITIAL = load_params_file(config_path("simulator.yaml"))["initial_positions"]
ROOT = Path(__file__).resolve().parents[1]
DISCOVERY = "15"  # s: --timeout while the fixtures' nodes may still be starting
START_UP = 2.5  # s: Python, rclpy and DDS start-up of one `scara` process on a loaded machine
ARRIVED = 2e-3  # rad or m: twice the default goal tolerance
# A domain that no run claims (scara_ros.dds hands out 1..100): no node answers there.
EMPTY_DOMAIN = str(int(os.environ["ROS_DOMAIN_ID"]) + 100)


@pytest.fixture(scope="module", autouse=True)
def ik_node():
    yield from start_node("scara_ik_service")


@pytest.fixture(scope="module", autouse=True)
def jacobian_node():
    yield from start_node("scara_jacobian")


@pytest.fixture(scope="module", autouse=True)
def simulator():
    yield from start_node("scara_joint_simulator")


def scara(*args: str, domain: str | None = None) -> subprocess.CompletedProcess:
    """Run `scara ARGS` (on ``domain`` if given) and return its exit code and output."""
    env = {**os.environ, "ROS_DOMAIN_ID": domain} if domain else None
    return subprocess.run(
        [sys.executable, "-m", "scara_ros.cli", *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env=env,
        timeout=60,
    )


def until_progress(process: subprocess.Popen) -> str:
    """What ``process`` wrote to stderr until its progress bar showed a percentage (the goal
    runs); fails with that text if it ended first."""
    text = ""
    while not text.endswith("%"):
        char = process.stderr.read(1)
        assert char, f"ended before any progress: {text}"
        text += char
    return text


def printed_joints(text: str) -> list[float]:
    """The joint values of `joint<i>  <value> <unit>` lines, in order."""
    return [float(v) for v in re.findall(r"^\s*joint\d\s+(-?\d+\.\d+) (?:rad|m)\b", text, re.M)]


def test_ik_text_and_json_give_joints_that_reach_the_target():
    target, yaw = [0.7, -0.3, 0.55], 0.4
    pose = [*map(str, target), "--yaw", str(yaw), "--elbow", "left", "--timeout", DISCOVERY]
    text, data = scara("ik", *pose), scara("ik", *pose, "--json", "--method", "algebraic")
    assert text.returncode == 0 and data.returncode == 0, text.stderr + data.stderr
    solution = json.loads(data.stdout)
    assert solution["joint_names"] == list(JOINT_NAMES)
    position, solved_yaw = forward(MODEL, np.array(solution["positions"]))
    np.testing.assert_allclose(position, target, atol=1e-9)
    assert math.remainder(float(solved_yaw) - yaw, 2 * math.pi) == pytest.approx(0, abs=1e-9)
    assert solution["positions"][1] < 0  # the left elbow
    np.testing.assert_allclose(printed_joints(text.stdout), solution["positions"], atol=1e-6)


def test_fk_prints_the_tool_pose_with_units():
    q = [0.3, -0.9, 0.12, 0.5]
    result = scara("fk", *map(str, q), "--timeout", DISCOVERY)
    assert result.returncode == 0, result.stderr
    (x, y, z), yaw = forward(MODEL, np.array(q))
    assert f"x {x:.6f} m, y {y:.6f} m, z {z:.6f} m, yaw {yaw:.6f} rad" in result.stdout


def test_jacobian_json_holds_the_direct_block_and_its_determinant():
    q = [0.2, 0.7, 0.1, -0.4]
    result = scara("jacobian", *map(str, q), "--json", "--timeout", DISCOVERY)
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    jacobian = np.array(data["jacobian"])
    assert jacobian.shape == (6, 4)
    np.testing.assert_allclose(data["direct_jacobian"], jacobian[:3, :3])
    expected = -MODEL.l1 * MODEL.l2 * math.sin(q[1])
    assert data["determinant"] == pytest.approx(expected, rel=1e-9)
    assert data["singular"] is False


def test_unreachable_pose_exits_1_naming_the_reach():
    result = scara("ik", "1.5", "0", "0.5", "--timeout", DISCOVERY)
    assert result.returncode == 1
    assert f"{MODEL.reach_max:.4g}" in result.stderr and result.stdout == ""


@pytest.mark.parametrize(
    ("args", "missing", "timeout"),
    [
        (["ik", "0.7", "0.2", "0.5"], "/scara/solve_ik service", DEFAULT_TIMEOUT_SEC),
        (["jacobian", "0", "0.5", "0", "0", "--timeout", "0.5"], "/scara/compute_jacobian", 0.5),
        (["move", "--joints", "0", "0.5", "0", "0", "--timeout", "0.5"], "action server", 0.5),
        (["state", "--once", "--timeout", "0.5"], "/joint_states", 0.5),
    ],
)
def test_without_a_running_node_it_fails_fast_with_exit_3(args, missing, timeout):
    start = time.monotonic()
    result = scara(*args, domain=EMPTY_DOMAIN)
    assert time.monotonic() - start < timeout + START_UP
    assert result.returncode == 3
    assert missing in result.stderr and "scara bringup" in result.stderr


@pytest.mark.parametrize(
    ("mode", "target"),
    [("simultaneous", [0.4, 0.9, 0.05, -0.3]), ("sequential", [-0.2, 0.6, 0.1, 0.3])],
)
def test_move_joints_arrives_and_prints_the_final_position(mode, target):
    result = scara("move", "--joints", *map(str, target), "--mode", mode, "--timeout", DISCOVERY)
    assert result.returncode == 0, result.stderr
    # no progress bar required: a loaded server matched the feedback subscription only
    # after a short move (the Ctrl-C test's long move requires the bar)
    assert "final position" in result.stdout
    np.testing.assert_allclose(printed_joints(result.stdout), target, atol=ARRIVED)


def test_ctrl_c_cancels_the_goal_and_exits_130():
    move = ["move", "--joints", "2.0", "2.0", "0.3", "4.0", "--scaling", "0.2"]
    process = subprocess.Popen(
        [sys.executable, "-m", "scara_ros.cli", *move, "--timeout", DISCOVERY],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        cwd=ROOT,
    )
    progress = until_progress(process)
    process.send_signal(signal.SIGINT)
    _, errors = process.communicate(timeout=20)
    assert process.returncode == 130, progress + errors
    assert "goal cancelled" in errors


def test_losing_the_action_server_mid_goal_exits_3_then_a_restart_starts_afresh():
    env = {**os.environ, "ROS_DOMAIN_ID": EMPTY_DOMAIN}
    simulator = subprocess.Popen([str(BIN / "scara_joint_simulator")], env=env)
    try:
        move = ["move", "--joints", "-2", "-2", "0.3", "-4", "--scaling", "0.2"]
        process = subprocess.Popen(
            [sys.executable, "-m", "scara_ros.cli", *move, "--timeout", DISCOVERY],
            stderr=subprocess.PIPE,
            text=True,
            cwd=ROOT,
            env=env,
        )
        until_progress(process)
    finally:
        simulator.kill()
        simulator.wait()
    start = time.monotonic()
    _, errors = process.communicate(timeout=30)
    assert time.monotonic() - start < 5.0
    assert process.returncode == 3 and "lost the action server" in errors

    restarted = NodeProcess("scara_joint_simulator", env=env)
    try:
        state = scara("state", "--once", "--json", "--timeout", DISCOVERY, domain=EMPTY_DOMAIN)
        assert state.returncode == 0, state.stderr
        np.testing.assert_allclose(json.loads(state.stdout)["position"], INITIAL, atol=1e-9)
        target = [0.4, 0.9, 0.1, 0.5]
        move = ["move", "--joints", *map(str, target), "--timeout", DISCOVERY]
        moved = scara(*move, domain=EMPTY_DOMAIN)
        assert moved.returncode == 0, moved.stderr
        np.testing.assert_allclose(printed_joints(moved.stdout), target, atol=ARRIVED)
    finally:
        status, output = restarted.stop()
    assert status == 0, output


def test_feedback_silence_counts_from_the_first_feedback_or_the_timeout(monkeypatch):
    now = [100.0]
    monkeypatch.setattr(cli_commands.time, "monotonic", lambda: now[0])
    watch = cli_commands.GoalWatch(first_within=6.0)
    watch.accepted()
    now[0] += 5.0  # the server may not know the feedback subscription yet
    assert watch.silence() == ""
    now[0] += 1.5
    assert watch.silence() == "no feedback for 6.5 s (limit 6 s)"
    watch.on_feedback(SimpleNamespace(feedback=SimpleNamespace(progress=0.5, active_joint=-1)))
    now[0] += cli_commands.SILENCE_SEC
    assert watch.silence() == ""
    now[0] += 0.1
    assert watch.silence().startswith("no feedback for 2.1 s")


def test_move_to_a_pose_ends_at_the_target():
    target, yaw = [0.6, 0.3, 0.6], 0.2
    pose = ["--pose", *map(str, target), "--yaw", str(yaw), "--elbow", "right", "--json"]
    result = scara("move", *pose, "--timeout", DISCOVERY)
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    assert data["success"] and data["status"] == "succeeded"
    position, solved_yaw = forward(MODEL, np.array(data["final_positions"]))
    np.testing.assert_allclose(position, target, atol=ARRIVED * (MODEL.reach_max + 1.0))
    assert math.remainder(float(solved_yaw) - yaw, 2 * math.pi) == pytest.approx(
        0, abs=3 * ARRIVED
    )
    assert data["final_positions"][1] > 0  # the right elbow


def test_move_to_an_unreachable_pose_says_why_and_exits_1():
    result = scara("move", "--pose", "1.5", "0", "0.5", "--timeout", DISCOVERY)
    assert result.returncode == 1
    assert f"{MODEL.reach_max:.4g}" in result.stderr


def test_a_rejected_goal_exits_1_and_says_so():
    result = scara("move", "--joints", "0", "3.0", "0.1", "0", "--timeout", DISCOVERY)
    assert result.returncode == 1
    assert "rejected" in result.stderr and "joint2" in result.stderr


def reset_arm(ros_client) -> None:
    assert ros_client.call(Trigger, "/scara/reset", Trigger.Request(), timeout=15.0).success


def test_move_linear_runs_the_tool_along_the_line_to_the_pose(ros_client):
    reset_arm(ros_client)
    target, yaw = [0.7, 0.55, 0.7], 0.4
    pose = ["--pose", *map(str, target), "--yaw", str(yaw), "--linear", "--json"]
    result = scara("move", *pose, "--timeout", DISCOVERY)
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    assert data["success"] and data["status"] == "succeeded"
    linear = load_params_file(config_path("motion.yaml"))
    assert data["position_error"] < linear["linear.position_tolerance"]
    assert data["yaw_error"] < linear["linear.yaw_tolerance"]
    assert 0.0 < data["max_path_deviation"] < 2e-4
    position, _ = forward(MODEL, np.array(data["final_positions"]))
    np.testing.assert_allclose(position, target, atol=linear["linear.position_tolerance"])


def test_a_line_near_the_base_is_rejected_naming_the_point_and_the_limit(ros_client):
    reset_arm(ros_client)
    result = scara("move", "--pose", "-0.7", "-0.1", "0.7", "--linear", "--timeout", DISCOVERY)
    assert result.returncode == 1
    assert "rejected" in result.stderr and "the line passes (" in result.stderr
    assert "joint2" in result.stderr and "upper limit" in result.stderr


def test_state_once_json_has_the_joints_and_the_tool_pose():
    result = scara("state", "--once", "--json", "--timeout", DISCOVERY)
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    assert data["joint_names"] == list(JOINT_NAMES)
    assert len(data["velocity"]) == 4 and len(data["effort"]) == 4
    position, yaw = forward(MODEL, np.array(data["position"]))
    np.testing.assert_allclose(data["tool"]["position"], position, atol=1e-12)
    assert data["tool"]["yaw"] == pytest.approx(float(yaw), abs=1e-12)


def test_live_state_refreshes_until_ctrl_c():
    process = subprocess.Popen(
        [sys.executable, "-m", "scara_ros.cli", "state", "--json", "--timeout", DISCOVERY],
        stdout=subprocess.PIPE,
        text=True,
        cwd=ROOT,
    )
    refreshed = [process.stdout.readline() for _ in range(3)]  # about 10 a second
    process.send_signal(signal.SIGINT)
    rest, _ = process.communicate(timeout=10)
    snapshots = [json.loads(line) for line in [*refreshed, *rest.splitlines()]]
    assert process.returncode == 0
    assert all(snapshot["joint_names"] == list(JOINT_NAMES) for snapshot in snapshots)


def test_paper_passes_its_arguments_on(capsys):
    assert main(["paper", "--json"]) == 0
    assert "tables" in json.loads(capsys.readouterr().out)


@pytest.mark.parametrize(
    "argv",
    [
        ["fk", "0", "0.5"],
        ["move", "--joints", "0", "0", "0", "0", "--scaling", "2"],
        ["move", "--joints", "0", "0", "0", "0", "--linear"],
        ["wave"],
    ],
)
def test_usage_errors_exit_2(argv, capsys):
    assert main(argv) == 2
    assert "usage: scara" in capsys.readouterr().err


def bringup(*args: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "scara_ros.cli", "bringup", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=ROOT,
        env={**os.environ, "ROS_DOMAIN_ID": EMPTY_DOMAIN},
    )


def is_running(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def test_bringup_serves_then_stops_every_node_on_sigint():
    process = bringup()
    started = [process.stdout.readline() for _ in range(3)]
    pids = [int(re.search(r"\(pid (\d+)\)", line).group(1)) for line in started]
    try:
        fk = scara("fk", "0", "0.5", "0", "0", "--timeout", DISCOVERY, domain=EMPTY_DOMAIN)
    finally:
        process.send_signal(signal.SIGINT)
        process.communicate(timeout=20)
    assert fk.returncode == 0, fk.stderr
    assert process.returncode == 0
    assert not any(is_running(pid) for pid in pids)


def test_bringup_exits_non_zero_naming_a_node_that_died(tmp_path):
    params = tmp_path / "bad.yaml"
    params.write_text("/**:\n  ros__parameters:\n    geometry:\n      l1: -1.0\n")
    process = bringup("--params-file", str(params))
    _, errors = process.communicate(timeout=30)
    assert process.returncode == 1
    assert re.search(r"scara_\w+ exited with \d+; stopped the other nodes", errors)
