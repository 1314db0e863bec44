"""Every entry point as a process: ``--help`` prints its help and starts nothing; a node that
cannot start says why in one line on stderr and exits 1; an integer is taken for a float."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import sysconfig
import time
from pathlib import Path

import pytest
from conftest import BIN, start_node

from scara_interfaces.srv import SolveFK

pytestmark = pytest.mark.ros

NODES = (
    "scara_ik_service",
    "scara_jacobian",
    "scara_joint_simulator",
    "scara_fleet_simulator",
    "scara_panel",
)
HELP_SEC = 5.0  # s: --help on a busy 2-core machine (about 0.3 s idle; a node's imports: 1-2 s)
FAIL_SEC = 30.0  # s: a refused start, which may have imported the node first
STARTS = ("rclpy", "aiohttp", "numba")  # what starting a node imports, --help must not


def run(command: list[str], env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(command, capture_output=True, text=True, timeout=FAIL_SEC, env=env)


def imported(stderr: str) -> set[str]:
    """Top-level packages named in ``python -X importtime``'s report."""
    return {
        line.rsplit("|", 1)[1].strip().split(".")[0]
        for line in stderr.splitlines()
        if line.startswith("import time:") and "|" in line
    }


def assert_help(command: list[str], *expected: str) -> None:
    """``command`` prints help holding ``expected``, exits 0 quickly and imports none of
    STARTS (so it opened no DDS participant and no port)."""
    began = time.monotonic()
    result = run(command)
    elapsed = time.monotonic() - began
    assert result.returncode == 0, result.stderr
    assert all(text in result.stdout for text in expected), result.stdout
    assert elapsed < HELP_SEC, f"{command} took {elapsed:.2f} s"
    traced = run([sys.executable, "-X", "importtime", *command])
    assert traced.returncode == 0 and not imported(traced.stderr) & set(STARTS)


@pytest.mark.parametrize("name", NODES)
@pytest.mark.parametrize("option", ["--help", "-h"])
def test_a_node_prints_its_help_and_starts_nothing(name, option):
    assert_help(
        [str(BIN / name), option],
        f"usage: {name} [-h] [--ros-args ARGUMENT...]",
        "-p NAME:=VALUE",
        "--params-file FILE",
        "-r __ns:=/NS",
        "geometry.l1  (float, default 0.5334 in arm.yaml, >= 0, read-only)",
        "exit status: 0",
    )


def test_help_describes_the_node_and_its_own_parameters():
    simulator = run([str(BIN / "scara_joint_simulator"), "--help"]).stdout
    assert simulator.startswith("scara_joint_simulator: Joint-simulator node:")
    assert "publish_rate  (float, default 100.0 in simulator.yaml, >= 1, <= 1000, live)" in (
        simulator
    )
    assert "integrator  (str, default rkam in simulator.yaml, one of rkam" in simulator
    fleet = run([str(BIN / "scara_fleet_simulator"), "--help"]).stdout
    assert "arms  (list of str, default ['arm1', 'arm2'] in fleet.yaml, read-only)" in fleet
    assert "publish_clock" not in fleet.split("parameters (")[1]
    panel = run([str(BIN / "scara_panel"), "--help"]).stdout
    assert "port  (int, default 8080 in panel.yaml, >= 1, <= 65535, read-only)" in panel


def test_help_after_ros_args_is_rcls_and_refused():
    result = run([str(BIN / "scara_ik_service"), "--ros-args", "--help"])
    assert result.returncode == 1
    assert result.stderr.strip() == (
        "scara_ik_service: cannot start: unknown ROS argument --help (-h goes before --ros-args)"
    )


@pytest.mark.parametrize(
    ("command", "expected"),
    [
        (["scara_paper", "--help"], "usage: scara_paper"),
        (["scara_keystore", "--help"], "usage: scara_keystore"),
        (["scara", "--help"], "usage: scara"),
        *(
            (["scara", command, "--help"], f"usage: scara {command}")
            for command in ("bringup", "ik", "fk", "jacobian", "move", "state")
        ),
        (["scara", "paper", "--help"], "usage: scara_paper"),  # scara_paper's own
        (["scara", "panel", "--help"], "usage: scara panel [-h] [--ros-args ARGUMENT...]"),
    ],
)
def test_every_other_command_prints_its_help_and_starts_nothing(command, expected):
    assert_help([str(BIN / command[0]), *command[1:]], expected)


def assert_refused(
    command: list[str], expected: str, env: dict[str, str] | None = None, program: str = ""
) -> None:
    """``command`` exits 1 with one line on stderr: ``program: ...expected...`` (program:
    the command's file name unless given)."""
    result = run(command, env)
    assert result.returncode == 1, result.stdout + result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith(f"{program or Path(command[0]).name}: "), lines[0]
    assert expected in lines[0], lines[0]


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("params")
    (folder / "broken.yaml").write_text("/**:\n  ros__parameters:\n    a: [1,\n")
    (folder / "text.yaml").write_text("just some words\n")
    (folder / "typo.yaml").write_text("/**:\n  ros__parameters:\n    geometry:\n      lone: 1.0\n")
    return folder


@pytest.mark.parametrize(
    ("name", "arguments", "expected"),
    [
        ("scara_ik_service", ["extra"], "unexpected argument 'extra'"),
        ("scara_ik_service", ["--ros-args", "--bogus"], "unknown ROS argument --bogus"),
        ("scara_ik_service", ["--ros-args", "-p"], "Couldn't parse trailing -p flag"),
        ("scara_ik_service", ["--params-file", "{}/none.yaml"], "unexpected argument"),
        (
            "scara_jacobian",
            ["--ros-args", "--params-file", "{}/none.yaml"],
            "cannot start: params file {}/none.yaml: No such file or directory",
        ),
        (
            "scara_jacobian",
            ["--ros-args", "--params-file", "{}/broken.yaml"],
            "params file {}/broken.yaml is not YAML (line 4)",
        ),
        (
            "scara_joint_simulator",
            ["--ros-args", "--params-file", "{}/text.yaml"],
            "params file {}/text.yaml is not a ROS 2 params file",
        ),
        (
            "scara_ik_service",
            ["--ros-args", "-p", "geometry.lone:=1"],
            "invalid configuration: geometry.lone is not a parameter of scara_ik_service"
            " (did you mean geometry.l",
        ),
        (
            "scara_ik_service",
            ["--ros-args", "-p", "publish_rate:=50.0"],
            "publish_rate is not a parameter of scara_ik_service",
        ),
        (
            "scara_fleet_simulator",
            ["--ros-args", "-p", "publish_clock:=true"],
            "publish_clock is not a parameter of scara_fleet_simulator",
        ),
        (
            "scara_fleet_simulator",
            ["--ros-args", "-p", "initial_positions_of.arm3:=[0.0, 0.5, 0.0, 0.0]"],
            "initial_positions_of.arm3 names no arm of arms = ['arm1', 'arm2']",
        ),
        (
            "scara_jacobian",
            ["--ros-args", "--params-file", "{}/typo.yaml"],
            "geometry.lone in {}/typo.yaml is not a parameter of any scara_ros node",
        ),
        (
            "scara_ik_service",
            ["--ros-args", "-p", "geometry.l1:=abc"],
            "geometry.l1 = 'abc' must be of type float",
        ),
        (
            "scara_joint_simulator",
            ["--ros-args", "-p", "publish_rate:=true"],
            "publish_rate = True must be of type float",
        ),
        (
            "scara_joint_simulator",
            ["--ros-args", "-p", "motion.max_acceleration:=[a, b, c, d]"],
            "motion.max_acceleration = ['a', 'b', 'c', 'd'] must be a list of numbers",
        ),
        ("scara_panel", ["--ros-args", "-p", "port:=80.5"], "port = 80.5 must be of type int"),
        (
            "scara_ik_service",
            ["--ros-args", "-r", "__ns:=arm1"],
            "namespace 'arm1' is not absolute: pass -r __ns:=/arm1",
        ),
        (
            "scara_joint_simulator",
            ["--ros-args", "-r", "__ns:=/cell//arm1"],
            "namespace '/cell//arm1': namespace must not contain repeated '/'",
        ),
        (
            "scara_jacobian",
            ["--ros-args", "-r", "__node:=2nd"],
            "node name '2nd': node name must not start with a number: pass -r __node:=NAME",
        ),
    ],
)
def test_a_start_up_failure_is_one_line_and_exit_1(name, arguments, expected, files):
    command = [str(BIN / name), *(argument.format(files) for argument in arguments)]
    assert_refused(command, expected.format(files))


@pytest.mark.parametrize("domain", ["300", "233", "one"])
def test_a_domain_id_out_of_range_is_refused(domain):
    env = os.environ | {"ROS_DOMAIN_ID": domain}
    expected = f"ROS_DOMAIN_ID={domain} is not 0..232: set ROS_DOMAIN_ID=N"
    assert_refused([str(BIN / "scara_ik_service")], expected, env)


@pytest.mark.parametrize("command", [["scara_panel"], ["scara", "panel"]])
def test_a_panel_port_in_use_is_one_line(command):
    with socket.create_server(("127.0.0.1", 0)) as taken:
        port = taken.getsockname()[1]
        arguments = [str(BIN / command[0]), *command[1:], "--ros-args", "-p", f"port:={port}"]
        expected = f"cannot start: port {port} on 127.0.0.1 is in use: pass --ros-args -p port:=N"
        assert_refused(arguments, expected, program=" ".join(command))


def test_a_missing_config_folder_is_one_line(tmp_path):
    """An interpreter whose prefix holds the package but not its share/ folder."""
    (tmp_path / "bin").mkdir()
    (tmp_path / "bin" / "python").symlink_to(sys.executable)
    (tmp_path / "pyvenv.cfg").write_text((Path(sys.prefix) / "pyvenv.cfg").read_text())
    packages = Path(sysconfig.get_paths()["purelib"]).relative_to(sys.prefix)
    (tmp_path / packages).parent.mkdir(parents=True)
    (tmp_path / packages).symlink_to(Path(sys.prefix) / packages)
    env = {k: v for k, v in os.environ.items() if k != "AMENT_PREFIX_PATH"}
    command = [str(tmp_path / "bin" / "python"), str(BIN / "scara_ik_service")]
    result = run(command, env)
    assert result.returncode == 1
    assert len(result.stderr.strip().splitlines()) == 1, result.stderr
    assert "not found in" in result.stderr and str(tmp_path / "share") in result.stderr


@pytest.fixture(scope="module")
def integer_ik_node(tmp_path_factory):
    """The IK service given integers for floats: on the command line and in a params file."""
    path = tmp_path_factory.mktemp("integers") / "l2.yaml"
    path.write_text("/**:\n  ros__parameters:\n    geometry:\n      l2: 1\n")
    arguments = ["--ros-args", "-p", "geometry.l1:=2", "--params-file", str(path)]
    yield from start_node("scara_ik_service", *arguments, "-r", "__ns:=/integers")


def test_integers_are_taken_for_floats_at_start(ros_client, integer_ik_node):
    request = SolveFK.Request(positions=[0.0, 0.0, 0.0, 0.0])
    response = ros_client.call(SolveFK, "/integers/scara/solve_fk", request, timeout=20.0)
    assert response.success, response.message
    assert response.position.x == pytest.approx(3.0)  # l1 + l2 = 2 m + 1 m, stretched along x
