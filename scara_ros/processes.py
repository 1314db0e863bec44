"""The arm's three node entry points as child processes: start them, stop them cleanly; and
the end of a process whose work is done."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, NoReturn

NODES = ("scara_ik_service", "scara_jacobian", "scara_joint_simulator")
PANEL = "scara_panel"


def start_nodes(
    ros_args: Sequence[str] = (), names: Sequence[str] = NODES, **popen: Any
) -> dict[str, subprocess.Popen]:
    """Start the nodes ``names`` from this interpreter's bin directory; ``popen`` as Popen's."""
    bin_dir = Path(sys.executable).parent
    return {name: subprocess.Popen([str(bin_dir / name), *ros_args], **popen) for name in names}


def stop_nodes(children: Mapping[str, subprocess.Popen], timeout_sec: float) -> list[str]:
    """SIGINT every child still running, wait ``timeout_sec`` in all, kill what is left.

    Returns the names of the children that had to be killed.
    """
    for child in children.values():
        if child.poll() is None:
            child.send_signal(signal.SIGINT)
    deadline, killed = time.monotonic() + timeout_sec, []
    for name, child in children.items():
        try:
            child.wait(timeout=max(deadline - time.monotonic(), 0.0))
        except subprocess.TimeoutExpired:
            child.kill()
            child.wait()
            killed.append(name)
    return killed


def exit_flushed(code: int) -> NoReturn:
    """Flush stdout and stderr and end the process at once with ``code``, without the
    interpreter's teardown: for a process that has destroyed its nodes and shut rclpy
    down. The teardown adds nothing then but time (0.6-0.9 s for a simulator, 0.15 s for
    ``scara``) and, after ``gc.freeze()``, nanobind's report of the frozen ruckig objects."""
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)
