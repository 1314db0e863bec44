"""``scara``: one command to start the arm's nodes, call their services and actions, and watch.

Exit codes: 0 ok, 1 the request failed (refused, rejected or aborted), 2 usage, 3 no running
node or a time-out, 130 interrupted. This module only parses (it imports neither numpy nor
rclpy, so ``--help`` is quick); :mod:`scara_ros.cli_commands` does the work.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from scara_ros.core.names import ELBOWS, IK_METHODS, JOINT_UNITS, MODES
from scara_ros.exit_codes import INTERRUPTED, OK, USAGE
from scara_ros.processes import exit_flushed

DEFAULT_TIMEOUT_SEC = 3.0
DESCRIPTION = "Start the SCARA arm's nodes, call their services and actions, watch the arm."


# --- arguments ---------------------------------------------------------------------------------


def scaling(text: str) -> float:
    value = float(text)
    if not 0.0 < value <= 1.0:
        raise argparse.ArgumentTypeError(f"{text} is not in (0, 1]")
    return value


def add_talking(sub: Any, name: str, help_text: str) -> argparse.ArgumentParser:
    """A subcommand that talks to nodes: --timeout, and --json for one JSON object."""
    parser = sub.add_parser(name, help=help_text, description=help_text)
    parser.add_argument(
        "--timeout",
        type=float,
        default=DEFAULT_TIMEOUT_SEC,
        metavar="SEC",
        help=f"seconds to find the node and hear from it (default {DEFAULT_TIMEOUT_SEC:g})",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    return parser


def add_joints(parser: argparse.ArgumentParser) -> None:
    for name, unit in zip(("Q1", "Q2", "D3", "Q4"), JOINT_UNITS, strict=True):
        parser.add_argument(name.lower(), type=float, metavar=name, help=unit)


def add_pose_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--yaw", type=float, default=0.0, metavar="R", help="tool yaw, rad")
    parser.add_argument(
        "--elbow",
        choices=[elbow for elbow in ELBOWS if elbow],
        default="",
        help="right: q2 > 0, left: q2 < 0 (default: the branch nearest the current joints)",
    )


def add_ik(sub: Any) -> None:
    parser = add_talking(sub, "ik", "inverse kinematics: tool point (m) to joints")
    for axis in ("x", "y", "z"):
        parser.add_argument(axis, type=float, metavar=axis.upper(), help=f"tool {axis}, m")
    add_pose_options(parser)
    parser.add_argument("--method", choices=IK_METHODS, default=IK_METHODS[0])


def add_move(sub: Any) -> None:
    parser = add_talking(sub, "move", "move the arm to joint targets or a tool pose")
    target = parser.add_mutually_exclusive_group(required=True)
    target.add_argument(
        "--joints", type=float, nargs=4, metavar=("Q1", "Q2", "D3", "Q4"), help="rad, rad, m, rad"
    )
    target.add_argument("--pose", type=float, nargs=3, metavar=("X", "Y", "Z"), help="m")
    add_pose_options(parser)
    parser.add_argument("--mode", choices=MODES, default=MODES[0])
    parser.add_argument(
        "--scaling", type=scaling, default=1.0, metavar="S", help="velocity scaling in (0, 1]"
    )
    parser.add_argument(
        "--linear",
        action="store_true",
        help="with --pose: the tool along the straight line to it (scara/move_linear), yaw"
        " with it, on the arm's elbow (--elbow and --mode do not apply); exit 0 arrived, 1"
        " rejected (the reason names the point and the limit) or aborted, 130 Ctrl-C (the"
        " arm brakes along the line)",
    )


def add_payload(sub: Any) -> None:
    parser = add_talking(sub, "payload", "attach a payload to the tool at once (MASS 0: release)")
    parser.add_argument("mass", type=float, metavar="MASS", help="kg")
    parser.add_argument(
        "--com",
        type=float,
        nargs=3,
        default=(0.0, 0.0, 0.0),
        metavar=("X", "Y", "Z"),
        help="centre of mass in the tool frame, m (default: the tool point)",
    )
    parser.add_argument(
        "--inertia",
        type=float,
        default=0.0,
        metavar="I",
        help="kg m^2 about the axis through the centre of mass parallel to the tool axis",
    )


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="scara", description=DESCRIPTION)
    parser.add_argument(
        "--arm",
        default="",
        metavar="NAMESPACE",
        help="the arm's namespace, for move, state and payload (a fleet's cell1/arm2, or a"
        " simulator started with -r __ns:=/NAMESPACE); the IK, FK and Jacobian services stay"
        " global",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    bringup = sub.add_parser("bringup", help="run the three nodes until Ctrl-C")
    bringup.add_argument(
        "--params-file", action="append", default=[], metavar="FILE", help="ROS 2 params file"
    )
    bringup.add_argument(
        "--panel",
        action="store_true",
        help="also start the panel (scara_panel; prints its address)",
    )
    add_ik(sub)
    add_joints(add_talking(sub, "fk", "forward kinematics: joints to tool pose"))
    add_joints(add_talking(sub, "jacobian", "Jacobians at a joint configuration"))
    add_move(sub)
    add_payload(sub)
    state = add_talking(sub, "state", "joint states and tool pose, live at 10 Hz")
    state.add_argument("--once", action="store_true", help="print one snapshot and exit")
    sub.add_parser("paper", help="the chapter's tables: scara_paper with the same arguments")
    sub.add_parser("panel", help="the operator panel in the browser: scara_panel, same arguments")
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``scara``; returns the exit code."""
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["paper"]:
        from scara_ros import paper

        return paper.main(argv[1:])
    if argv[:1] == ["panel"]:
        from scara_ros.nodes import entry_points

        entry_points.start("scara_panel", ["scara panel", *argv[1:]])
        return OK
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        if args.command == "move" and args.linear and args.pose is None:
            parser.error("move --linear needs --pose X Y Z (a straight line to a tool pose)")
    except SystemExit as exit_:
        return USAGE if exit_.code else OK
    from scara_ros import cli_commands as commands

    try:
        return getattr(commands, f"run_{args.command}")(args)
    except commands.CliError as error:
        print(f"scara {args.command}: {error}", file=sys.stderr)
        return error.code
    except KeyboardInterrupt:
        return INTERRUPTED


def entry_point() -> None:
    """The ``scara`` console script: ``main``, then, once the output is flushed, exit without
    the interpreter's teardown of rclpy and Fast DDS (0.15 s here; the nodes are already
    destroyed). ``scara paper`` exits as usual: it writes files."""
    code = main()
    if sys.argv[1:2] == ["paper"]:
        sys.exit(code)
    exit_flushed(code)


if __name__ == "__main__":
    entry_point()
