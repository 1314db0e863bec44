"""The nodes' console scripts: ``--help`` without importing rclpy, else the node's ``main``
(see :mod:`scara_ros.ros.node_help`). This module imports no ROS package."""

from __future__ import annotations

import importlib
import sys
from collections.abc import Sequence
from pathlib import Path

from scara_ros.ros.node_help import ENTRY_POINTS, asks_for_help, help_text


def start(entry_point: str, argv: Sequence[str] | None = None) -> None:
    """Print the help of ``entry_point`` if asked, else run its node's ``main``."""
    argv = list(sys.argv if argv is None else argv)
    if asks_for_help(argv):
        print(help_text(entry_point, Path(argv[0]).name))
        return
    module, _ = ENTRY_POINTS[entry_point]
    importlib.import_module(f"scara_ros.nodes.{module}").main(argv)


def scara_ik_service() -> None:
    start("scara_ik_service")


def scara_jacobian() -> None:
    start("scara_jacobian")


def scara_joint_simulator() -> None:
    start("scara_joint_simulator")


def scara_fleet_simulator() -> None:
    start("scara_fleet_simulator")


def scara_panel() -> None:
    start("scara_panel")
