"""The node entry points' help, read without importing rclpy: each node module's docstring,
how to pass it ROS arguments, and its parameters from their ParamSpec rows.

``-h`` or ``--help`` before ``--ros-args`` asks for it; after ``--ros-args`` it is rcl's
argument. This module imports no ROS package.
"""

from __future__ import annotations

import ast
import importlib
import importlib.util
import itertools
from collections.abc import Sequence
from pathlib import Path

from scara_ros.core.params import ConfigError, ParamSpec, StringList, config_path, config_values
from scara_ros.ros.schema import (
    FLEET_PARAMS,
    IK_SERVICE_PARAMS,
    JACOBIAN_PARAMS,
    PANEL_PARAMS,
    SIMULATOR_PARAMS,
)

ENTRY_POINTS: dict[str, tuple[str, tuple[ParamSpec, ...]]] = {
    "scara_ik_service": ("ik_service", IK_SERVICE_PARAMS),
    "scara_jacobian": ("jacobian", JACOBIAN_PARAMS),
    "scara_joint_simulator": ("joint_simulator", SIMULATOR_PARAMS),
    "scara_fleet_simulator": ("fleet_simulator", FLEET_PARAMS),
    "scara_panel": ("panel", PANEL_PARAMS),
}
HELP_OPTIONS = ("-h", "--help")
_TYPE_NAMES = {list: "list of float", StringList: "list of str"}
USAGE = """\
usage: {prog} [-h] [--ros-args ARGUMENT...]

  -h, --help                     print this help and exit (before --ros-args only)
  --ros-args -p NAME:=VALUE      set a parameter (an integer is fine for a float)
  --ros-args --params-file FILE  parameters from a ROS 2 params file (NODE: ros__parameters:)
  --ros-args -r __ns:=/NS        run in namespace /NS (-r __node:=NAME renames the node)
  --ros-args --log-level LEVEL   debug, info, warn, error or fatal

exit status: 0 stopped (Ctrl-C, SIGTERM); 1 cannot start, one line on stderr saying why"""


def asks_for_help(argv: Sequence[str]) -> bool:
    """True if ``-h`` or ``--help`` comes before ``--ros-args`` in ``argv`` (after argv[0])."""
    own = itertools.takewhile(lambda argument: argument != "--ros-args", argv[1:])
    return any(argument in HELP_OPTIONS for argument in own)


def help_text(entry_point: str, prog: str) -> str:
    """The help of ``entry_point``: its module's docstring, usage and parameters."""
    module, specs = ENTRY_POINTS[entry_point]
    source = importlib.util.find_spec(f"scara_ros.nodes.{module}").origin
    return "\n\n".join((_about(source, prog), USAGE.format(prog=prog), parameters_text(specs)))


def entry_point_of(source: str) -> str | None:
    """The entry point whose node module is the file ``source``, if any."""
    stem = Path(source).stem
    return next((name for name, (module, _) in ENTRY_POINTS.items() if module == stem), None)


def help_for_file(source: str, prog: str) -> str:
    """The help of the node module in file ``source`` (its entry point's if it has one)."""
    entry_point = entry_point_of(source)
    if entry_point is not None:
        return help_text(entry_point, prog)
    return "\n\n".join((_about(source, prog), USAGE.format(prog=prog)))


def _about(source: str, prog: str) -> str:
    """The module docstring of file ``source``, read without importing it."""
    doc = ast.get_docstring(ast.parse(Path(source).read_text())) or ""
    return f"{prog}: {doc}".replace("``", "")


def parameters_text(specs: Sequence[ParamSpec]) -> str:
    """Each parameter: name, type, default (from config/), bounds, live or read-only, and
    its description."""
    try:
        defaults, folder = config_values(), config_path("arm.yaml").parent
    except ConfigError as error:
        defaults, folder = {}, f"nowhere: {error}"
    lines = [f"parameters (set with -p NAME:=VALUE; defaults, commented, in {folder}):"]
    for spec in specs:
        value, file = defaults.get(spec.name, ("not set", ""))
        facts = [_TYPE_NAMES.get(spec.kind, spec.kind.__name__)]
        facts.append(f"default {value}" + (f" in {file}" if file else ""))
        facts += _bounds(spec)
        facts.append("read-only" if spec.read_only else "live")
        lines.append(f"  {spec.name}  ({', '.join(facts)})")
        lines.append(f"      {spec.description}")
    return "\n".join(lines)


def _bounds(spec: ParamSpec) -> list[str]:
    if spec.choices:
        return [f"one of {', '.join(spec.choices)}"]
    bounds = []
    if spec.minimum is not None:
        bounds.append(f">= {spec.minimum:g}")
    if spec.maximum is not None:
        bounds.append(f"<= {spec.maximum:g}")
    return bounds
