"""What each ``scara`` command does (:mod:`scara_ros.cli` parses, then imports this).

Exit codes: 0 ok, 1 the request failed (refused, rejected or aborted), 2 usage, 3 no running
node or a time-out, 130 interrupted.
"""

from __future__ import annotations

import argparse
import json
import math
import signal
import subprocess
import sys
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from scara_interfaces.srv import ComputeJacobian, SetPayload, SolveFK, SolveIK
from scara_ros.client import POLL_SEC, call_service, spin_until_done, wait_until
from scara_ros.core.names import JOINT_NAMES, JOINT_UNITS
from scara_ros.dds import use_scara_profile
from scara_ros.exit_codes import FAILED, INTERRUPTED, NO_NODE, OK
from scara_ros.processes import NODES, PANEL, start_nodes, stop_nodes
from scara_ros.ros.params import RCLError
from scara_ros.ros.stop import destroy

if TYPE_CHECKING:  # actions and numpy are imported where used: `scara ik` starts faster
    from rclpy.action import ActionClient
    from sensor_msgs.msg import JointState

    from scara_ros.core.arm.model import ScaraModel

STOP_TIMEOUT_SEC = 10.0  # bringup: how long children get to exit after SIGINT
SILENCE_SEC = 2.0  # move: feedback that stops this long means the action server is gone
REFRESH_SEC = 0.1  # state table and progress bar
BAR_WIDTH = 30
HINT = "is `scara bringup` running?"


class CliError(Exception):
    """A failure to report to the user on stderr, with the exit code it maps to."""

    def __init__(self, message: str, code: int = FAILED) -> None:
        super().__init__(message)
        self.code = code


# --- ROS plumbing ------------------------------------------------------------------------------


class Ros:
    """One rclpy context, node and single-threaded executor for this invocation."""

    def __init__(self, timeout: float) -> None:
        self.timeout = timeout
        self.context = Context()
        use_scara_profile()
        try:
            rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
            self.node = rclpy.create_node("scara_cli", context=self.context)
        except RCLError as error:  # e.g. DDS security asked for and impossible
            self.context.try_shutdown()
            raise CliError(f"cannot start ROS: {error}") from None
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def close(self) -> None:
        self.executor.shutdown()
        destroy(self.node)
        self.context.try_shutdown()

    def call(self, srv_type: Any, name: str, request: Any) -> Any:
        """Call service ``name``; raise CliError (exit 3) if it is missing or silent."""
        client = self.node.create_client(srv_type, name)
        if not wait_until(client.service_is_ready, self.timeout):
            raise CliError(f"no {name} service: {HINT}", NO_NODE)
        answer = call_service(self.executor, client, request, self.timeout)
        if answer is None:
            raise CliError(f"{name} did not answer within {self.timeout:g} s", NO_NODE)
        return answer

    def action_client(self, action_type: Any, name: str) -> ActionClient:
        """An action client whose server is up; raise CliError (exit 3) if there is none."""
        from rclpy.action import ActionClient

        client = ActionClient(self.node, action_type, name)
        if not wait_until(client.server_is_ready, self.timeout):
            raise CliError(f"no {name} action server: {HINT}", NO_NODE)
        return client

    def spin_once(self) -> None:
        self.executor.spin_once(timeout_sec=POLL_SEC)


@contextmanager
def ros_session(args: argparse.Namespace) -> Iterator[Ros]:
    ros = Ros(args.timeout)
    try:
        yield ros
    finally:
        ros.close()


@contextmanager
def signal_flag(*signums: int) -> Iterator[list[bool]]:
    """Turn the signals into a flag (``flag[0]``) while inside, for a loop to react in time."""
    flag = [False]

    def handler(_signum: int, _frame: Any) -> None:
        flag[0] = True

    previous = {signum: signal.signal(signum, handler) for signum in signums}
    try:
        yield flag
    finally:
        for signum, old_handler in previous.items():
            signal.signal(signum, old_handler)


# --- formatting --------------------------------------------------------------------------------


def joint_lines(positions: Sequence[float]) -> str:
    """One line per joint, with units (and degrees for the revolute joints)."""
    lines = []
    for name, unit, value in zip(JOINT_NAMES, JOINT_UNITS, positions, strict=True):
        degrees = f"  ({math.degrees(value):9.3f} deg)" if unit == "rad" else ""
        lines.append(f"  {name}  {value:10.6f} {unit}{degrees}")
    return "\n".join(lines)


def pose_text(position: Sequence[float], yaw: float) -> str:
    x, y, z = position
    return (
        f"x {x:.6f} m, y {y:.6f} m, z {z:.6f} m, yaw {yaw:.6f} rad ({math.degrees(yaw):.3f} deg)"
    )


def matrix_text(values: Sequence[float], columns: int) -> str:
    return "\n".join("  " + " ".join(f"{v:10.6f}" for v in row) for row in rows(values, columns))


def rows(values: Sequence[float], columns: int) -> list[list[float]]:
    """A row-major matrix of ``columns`` columns as a list of rows."""
    values = list(values)
    return [values[start : start + columns] for start in range(0, len(values), columns)]


def emit(args: argparse.Namespace, data: dict[str, Any], text: str) -> None:
    """Print ``data`` as one JSON object with --json, else the readable ``text``."""
    print(json.dumps(data) if args.json else text)


def refused(response: Any) -> None:
    """Raise CliError (exit 1) with the server's message if it refused the request."""
    if not response.success:
        raise CliError(response.message)


# --- services ----------------------------------------------------------------------------------


def ik_request(
    position: Sequence[float], yaw: float, elbow: str, method: str = ""
) -> SolveIK.Request:
    request = SolveIK.Request(yaw=yaw, elbow=elbow, method=method)
    request.position.x, request.position.y, request.position.z = position
    return request


def run_ik(args: argparse.Namespace) -> int:
    with ros_session(args) as ros:  # discovery runs on DDS's threads while messages load
        request = ik_request((args.x, args.y, args.z), args.yaw, args.elbow, args.method)
        response = ros.call(SolveIK, "/scara/solve_ik", request)
    refused(response)
    positions = list(response.solution.position)
    data = {"joint_names": list(response.solution.name), "positions": positions}
    emit(args, data, "joint positions:\n" + joint_lines(positions))
    return OK


def run_fk(args: argparse.Namespace) -> int:
    with ros_session(args) as ros:
        request = SolveFK.Request(positions=joint_values(args))
        response = ros.call(SolveFK, "/scara/solve_fk", request)
    refused(response)
    position = [response.position.x, response.position.y, response.position.z]
    data = {"position": position, "yaw": response.yaw}
    emit(args, data, "tool pose: " + pose_text(position, response.yaw))
    return OK


def run_jacobian(args: argparse.Namespace) -> int:
    with ros_session(args) as ros:
        request = ComputeJacobian.Request(positions=joint_values(args))
        response = ros.call(ComputeJacobian, "/scara/compute_jacobian", request)
    refused(response)
    data = {
        "jacobian": rows(response.jacobian, 4),
        "direct_jacobian": rows(response.direct_jacobian, 3),
        "determinant": response.determinant,
        "manipulability": response.manipulability,
        "singular": response.singular,
    }
    text = (
        "tool-configuration Jacobian (6x4, the chapter's eq. 42):\n"
        f"{matrix_text(response.jacobian, 4)}\n"
        f"direct Jacobian (3x3):\n{matrix_text(response.direct_jacobian, 3)}\n"
        f"determinant {response.determinant:.6f} m^2, manipulability"
        f" {response.manipulability:.6f} m^2, singular: {'yes' if response.singular else 'no'}"
    )
    emit(args, data, text)
    return OK


def run_payload(args: argparse.Namespace) -> int:
    request = SetPayload.Request(mass=args.mass, inertia=args.inertia)
    com = request.center_of_mass
    com.x, com.y, com.z = args.com
    with ros_session(args) as ros:
        response = ros.call(SetPayload, arm_name(args, "scara/set_payload"), request)
    refused(response)
    emit(args, {"message": response.message}, response.message)
    return OK


# --- move --------------------------------------------------------------------------------------


def arm_name(args: argparse.Namespace, name: str) -> str:
    """The absolute name of the arm's topic, service or action ``name`` (under --arm)."""
    namespace = args.arm.strip("/")
    return f"/{namespace}/{name}" if namespace else f"/{name}"


def move_goal(args: argparse.Namespace) -> tuple[Any, str, Any]:
    """(action type, action name, goal) for --joints, --pose or --pose with --linear."""
    from scara_interfaces.action import MoveJoints, MoveLinear, MoveToPose

    if args.linear:
        goal = MoveLinear.Goal(yaw=args.yaw, velocity_scaling=args.scaling)
        goal.position.x, goal.position.y, goal.position.z = args.pose
        return MoveLinear, arm_name(args, "scara/move_linear"), goal
    common = {"mode": args.mode, "velocity_scaling": args.scaling}
    if args.joints is not None:
        goal = MoveJoints.Goal(positions=args.joints, **common)
        return MoveJoints, arm_name(args, "scara/move_joints"), goal
    goal = MoveToPose.Goal(yaw=args.yaw, elbow=args.elbow, **common)
    goal.position.x, goal.position.y, goal.position.z = args.pose
    return MoveToPose, arm_name(args, "scara/move_to_pose"), goal


def rejection_reason(args: argparse.Namespace, ros: Ros) -> str:
    """Why the default arm model would refuse these joint targets or this line, if it would."""
    if args.linear:
        return line_rejection_reason(args, ros)
    if args.joints is None or len(args.joints) != len(JOINT_NAMES):
        return ""
    from scara_ros.core.arm.model import joint_vector_error, load_model

    reason = joint_vector_error(load_model(), args.joints)
    return f": {reason}" if reason else ""


def line_rejection_reason(args: argparse.Namespace, ros: Ros) -> str:
    """Why the line from the arm's latest joint state would be refused under the default
    configuration (the simulator logs its own reason), if it would."""
    from scara_ros.core.motion.limits import load_motion_limits
    from scara_ros.core.motion.linear_move import linear_goal, plan_linear
    from scara_ros.core.outcome import Verdict
    from scara_ros.core.sample import JointSample

    latest = joint_states(ros, arm_name(args, "joint_states"), ros.timeout)
    if not latest:
        return ""
    goal = linear_goal(args.pose, args.yaw, args.scaling)
    start = JointSample.at_rest(latest[-1].position[:4])
    result = goal if isinstance(goal, Verdict) else plan_linear(load_motion_limits(), start, goal)
    return "" if result.success else f": {result.reason}"


def progress_bar(feedback: Any) -> str:
    done = round(BAR_WIDTH * min(max(feedback.progress, 0.0), 1.0))
    if hasattr(feedback, "distance_to_go"):  # a line
        where = f"{1000.0 * feedback.distance_to_go:.1f} mm to go"
    else:
        where = "all joints" if feedback.active_joint < 0 else f"joint{feedback.active_joint}"
    return f"\r[{'#' * done}{'.' * (BAR_WIDTH - done)}] {feedback.progress:6.1%}  {where:16}"


class GoalWatch:
    """Feedback of one goal: draws the progress bar and remembers when the server last spoke.

    A server may learn of this client's feedback subscription only after it accepted the
    goal (discovery is not symmetric): until the first feedback, silence is measured from
    the acceptance against the user's --timeout rather than SILENCE_SEC.
    """

    def __init__(self, first_within: float) -> None:
        self.limit = max(first_within, SILENCE_SEC)  # s of silence allowed; SILENCE_SEC once heard
        self.last_heard = time.monotonic()
        self.last_drawn = 0.0

    def accepted(self) -> None:
        self.last_heard = time.monotonic()

    def on_feedback(self, message: Any) -> None:
        self.limit = SILENCE_SEC
        self.last_heard = time.monotonic()
        if self.last_heard - self.last_drawn >= REFRESH_SEC:
            self.last_drawn = self.last_heard
            print(progress_bar(message.feedback), end="", file=sys.stderr, flush=True)

    def silence(self) -> str:
        """Why the server counts as gone ('' while it does not): its feedback stopped."""
        silent = time.monotonic() - self.last_heard
        if silent <= self.limit:
            return ""
        return f"no feedback for {silent:.1f} s (limit {self.limit:g} s)"


def wait_for_result(
    ros: Ros, client: ActionClient, handle: Any, watch: GoalWatch, interrupted: list[bool]
) -> Any:
    """The goal's result response; on Ctrl-C (``interrupted[0]``, set even before the goal was
    accepted) cancel it and raise CliError (exit 130).

    A server that leaves the graph, or whose feedback stops (see :class:`GoalWatch`), raises
    CliError (exit 3).
    """
    watch.accepted()
    future = handle.get_result_async()
    while not future.done():
        if interrupted[0]:
            cancel_goal(ros, handle, future)
        why = "it left the graph" if not client.server_is_ready() else watch.silence()
        if why:
            raise CliError(
                f"lost the action server ({why}): the goal's outcome is unknown", NO_NODE
            )
        ros.spin_once()
    return future.result()


def cancel_goal(ros: Ros, handle: Any, result: Any) -> None:
    """Cancel the goal, wait for the arm to brake, and raise CliError (exit 130)."""
    print("\ncancelling the goal...", file=sys.stderr, flush=True)
    cancel = handle.cancel_goal_async()
    if not spin_until_done(ros.executor, cancel, ros.timeout):
        raise CliError("the cancel request was not answered", NO_NODE)
    spin_until_done(ros.executor, result, STOP_TIMEOUT_SEC)
    raise CliError("goal cancelled", INTERRUPTED)


def report_result(args: argparse.Namespace, response: Any) -> int:
    from action_msgs.msg import GoalStatus

    result = response.result
    status = {GoalStatus.STATUS_SUCCEEDED: "succeeded", GoalStatus.STATUS_ABORTED: "aborted"}
    data = {
        "success": bool(result.success) and response.status == GoalStatus.STATUS_SUCCEEDED,
        "status": status.get(response.status, f"status {response.status}"),
        "message": result.message,
        "final_positions": list(result.final_positions),
    }
    text = (
        f"goal {data['status']}{': ' + result.message if result.message else ''}\n"
        f"final position:\n{joint_lines(result.final_positions)}\n"
    )
    if args.linear:
        for field in ("position_error", "yaw_error", "max_path_deviation"):
            data[field] = getattr(result, field)
        text += (
            f"pose error {1000.0 * result.position_error:.4f} mm, yaw"
            f" {result.yaw_error:.2e} rad; largest distance from the line"
            f" {1000.0 * result.max_path_deviation:.4f} mm"
        )
    else:
        data["max_tracking_error"] = result.max_tracking_error
        text += f"max tracking error {result.max_tracking_error:.6f} rad or m"
    emit(args, data, text)
    return OK if data["success"] else FAILED


def run_move(args: argparse.Namespace) -> int:
    with ros_session(args) as ros:
        action_type, name, goal = move_goal(args)
        client = ros.action_client(action_type, name)
        if args.pose is not None:
            request = ik_request(args.pose, args.yaw, args.elbow)
            refused(ros.call(SolveIK, "/scara/solve_ik", request))
        watch = GoalWatch(first_within=ros.timeout)
        # Feedback (and the user's Ctrl-C after seeing it) can come before the acceptance.
        with signal_flag(signal.SIGINT) as interrupted:
            sent = client.send_goal_async(goal, feedback_callback=watch.on_feedback)
            if not spin_until_done(ros.executor, sent, ros.timeout):
                raise CliError(f"{name} did not answer the goal within {ros.timeout:g} s", NO_NODE)
            if not sent.result().accepted:
                raise CliError(f"{name} rejected the goal{rejection_reason(args, ros)}")
            try:
                response = wait_for_result(ros, client, sent.result(), watch, interrupted)
            finally:
                print(file=sys.stderr)
    return report_result(args, response)


# --- state -------------------------------------------------------------------------------------


def state_data(message: JointState, model: ScaraModel) -> dict[str, Any]:
    import numpy as np

    from scara_ros.core.arm.kinematics import forward

    position, yaw = forward(model, np.array(message.position[:4], dtype=float))
    return {
        "joint_names": list(message.name),
        "position": list(message.position),
        "velocity": list(message.velocity),
        "effort": list(message.effort),
        "tool": {"position": position.tolist(), "yaw": float(yaw)},
    }


def state_table(data: dict[str, Any]) -> str:
    lines = [f"{'joint':8} {'position':>20} {'velocity':>20} {'effort':>16}"]
    columns = zip(data["joint_names"], JOINT_UNITS, data["position"], strict=False)
    for i, (name, unit, position) in enumerate(columns):
        speed = data["velocity"][i] if i < len(data["velocity"]) else math.nan
        effort = data["effort"][i] if i < len(data["effort"]) else math.nan
        force = "N m" if unit == "rad" else "N"
        lines.append(
            f"{name:8} {position:14.6f} {unit:5} {speed:14.6f} {unit + '/s':5}"
            f" {effort:12.4f} {force}"
        )
    tool = data["tool"]
    lines.append("tool: " + pose_text(tool["position"], tool["yaw"]))
    return "\n".join(lines)


def joint_states(ros: Ros, topic: str, timeout: float) -> list[JointState]:
    """The joint states of ``topic`` as they come (a live list), once the first has come
    within ``timeout`` s; empty if none came."""
    from sensor_msgs.msg import JointState

    latest: list[JointState] = []
    ros.node.create_subscription(JointState, topic, latest.append, 10)
    deadline = time.monotonic() + timeout
    while not latest and time.monotonic() <= deadline:
        ros.spin_once()
    return latest


def run_state(args: argparse.Namespace) -> int:
    from scara_ros.core.arm.model import load_model

    model = load_model()
    with ros_session(args) as ros:
        topic = arm_name(args, "joint_states")
        latest = joint_states(ros, topic, args.timeout)
        if not latest:
            raise CliError(f"no {topic} within {args.timeout:g} s: {HINT}", NO_NODE)
        if args.once:
            show_state(args, state_data(latest[-1], model), 0)
            return OK
        watch_state(args, ros, latest, model)
    return OK


def show_state(args: argparse.Namespace, data: dict[str, Any], lines_before: int) -> int:
    """Print one snapshot, over the previous one in place; return its number of lines."""
    text = json.dumps(data) if args.json else state_table(data)
    if lines_before and not args.json and sys.stdout.isatty():
        print(f"\x1b[{lines_before}F\x1b[J", end="")
    print(text, flush=True)
    return text.count("\n") + 1


def watch_state(
    args: argparse.Namespace, ros: Ros, latest: list[JointState], model: ScaraModel
) -> None:
    """Refresh the table every REFRESH_SEC until Ctrl-C."""
    lines = 0
    with signal_flag(signal.SIGINT) as interrupted:
        while not interrupted[0]:
            lines = show_state(args, state_data(latest[-1], model), lines)
            del latest[:-1]
            next_frame = time.monotonic() + REFRESH_SEC
            while time.monotonic() < next_frame and not interrupted[0]:
                ros.spin_once()


# --- bringup -----------------------------------------------------------------------------------


def start_children(params_files: Sequence[str], panel: bool) -> dict[str, subprocess.Popen]:
    """Start every node (and the panel), each in its own process group so a terminal's
    Ctrl-C reaches only us."""
    ros_args = ["--ros-args"] if params_files else []
    for path in params_files:
        ros_args += ["--params-file", path]
    names = (*NODES, PANEL) if panel else NODES
    children = start_nodes(ros_args, names, process_group=0)
    for name, child in children.items():
        print(f"started {name} (pid {child.pid}): {' '.join(child.args)}", flush=True)
    return children


def stop_children(children: dict[str, subprocess.Popen]) -> None:
    """SIGINT to every child still running, wait, then kill whatever is left."""
    for name in stop_nodes(children, STOP_TIMEOUT_SEC):
        print(f"{name} did not stop in {STOP_TIMEOUT_SEC:g} s: killed", file=sys.stderr)


def first_exited(children: dict[str, subprocess.Popen]) -> tuple[str, int] | None:
    for name, child in children.items():
        if child.poll() is not None:
            return name, child.returncode
    return None


def exit_description(status: int) -> str:
    return (
        f"was killed by {signal.Signals(-status).name}" if status < 0 else f"exited with {status}"
    )


def run_bringup(args: argparse.Namespace) -> int:
    """Run the nodes until SIGINT or SIGTERM (exit 0) or until one of them ends (exit 1)."""
    with signal_flag(signal.SIGINT, signal.SIGTERM) as stopping:
        children = start_children(args.params_file, args.panel)
        print("running; Ctrl-C stops every node", flush=True)
        try:
            while not stopping[0] and (exited := first_exited(children)) is None:
                time.sleep(REFRESH_SEC)
        finally:
            stop_children(children)
    if stopping[0]:
        print("stopped every node", flush=True)
        return OK
    name, status = exited
    raise CliError(f"{name} {exit_description(status)}; stopped the other nodes")


def joint_values(args: argparse.Namespace) -> list[float]:
    return [args.q1, args.q2, args.d3, args.q4]
