"""Both packages build with colcon, the ROS way, and run from the install space."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[1]
PREFIX = sys.prefix  # where the ROS 2 wheels put ament_cmake and the message packages


@pytest.fixture(scope="module")
def workspace(tmp_path_factory) -> Path:
    """A colcon workspace with this repository as its source, built."""
    if shutil.which("colcon", path=str(Path(sys.executable).parent)) is None:
        pytest.fail("colcon is not installed in this environment (requirements-dev.txt)")
    root = tmp_path_factory.mktemp("colcon_ws")
    source = root / "src" / "scara_ros"
    shutil.copytree(ROOT, source, ignore=shutil.ignore_patterns(".venv", "build", "out", ".git"))
    env = os.environ | {"AMENT_PREFIX_PATH": PREFIX, "CMAKE_PREFIX_PATH": PREFIX}
    command = [
        str(Path(sys.executable).parent / "colcon"),
        "build",
        "--base-paths",
        str(source / "scara_interfaces"),
        str(source),
        "--cmake-args",
        f"-DPython3_EXECUTABLE={sys.executable}",
        "-DBUILD_TESTING=OFF",
    ]
    build = subprocess.run(command, cwd=root, env=env, capture_output=True, text=True, timeout=600)
    assert build.returncode == 0, build.stdout[-4000:] + build.stderr[-4000:]
    return root


def in_install_space(workspace: Path, command: str) -> subprocess.CompletedProcess:
    """Run ``command`` in a shell that has sourced the workspace's setup.sh."""
    script = f". {workspace / 'install' / 'setup.sh'} && {command}"
    env = os.environ | {"AMENT_PREFIX_PATH": PREFIX}
    return subprocess.run(
        ["sh", "-c", script], cwd=workspace, env=env, capture_output=True, text=True, timeout=120
    )


def test_packages_import_from_the_install_space(workspace):
    code = (
        "import scara_interfaces, scara_ros; print(scara_interfaces.__file__, scara_ros.__file__)"
    )
    result = in_install_space(workspace, f"{sys.executable} -c '{code}'")
    assert result.returncode == 0, result.stderr
    install = (workspace / "install").resolve()
    paths = [Path(path).resolve() for path in result.stdout.split()]
    assert all(path.is_relative_to(install) for path in paths), paths


def test_entry_point_runs_from_the_install_space(workspace):
    entry_point = workspace / "install" / "scara_ros" / "lib" / "scara_ros" / "scara_paper"
    assert entry_point.is_file()
    result = in_install_space(workspace, f"{entry_point} --json")
    assert result.returncode == 0, result.stderr
    assert set(json.loads(result.stdout)["orders"]) == {"rkam", "rkgm1", "rkgm2", "rk4", "euler"}
    share = workspace / "install" / "scara_ros" / "share" / "scara_ros"
    assert (share / "config" / "arm.yaml").is_file() and (share / "urdf").is_dir()
