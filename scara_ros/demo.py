"""`make demo`: a pick-and-place cycle on the simulated AdeptThree, summarised and recorded.

Starts ``scara_ik_service``, ``scara_jacobian`` and ``scara_joint_simulator`` as child
processes (DDS kept on this machine, on a domain of its own), then runs each step: the IK
service solves the target, the Jacobian service rates it (manipulability), and the arm goes
there by ``move_joints`` (simultaneous or sequential), ``move_to_pose``, or a straight
Cartesian line of velocity commands (``cartesian_velocity_cmd`` -> ``joint_velocity_cmd``).
Prints a summary table, writes a PNG figure and an MCAP recording of every topic into
``--out``, and stops the children before it exits (status 1 if a step failed). The simulator
runs with ``publish_tf``, so the recording also holds ``/tf``, ``/tf_static`` and
``/robot_description``: Foxglove's 3D panel draws the arm moving.
"""

from __future__ import annotations

import argparse
import math
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped, TwistStamped
from rcl_interfaces.msg import Log
from rclpy.action import ActionClient
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from rclpy.task import Future
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from scara_interfaces.action import MoveJoints, MoveToPose
from scara_interfaces.srv import ComputeJacobian, SolveIK
from scara_ros.client import call_service, spin_for, spin_until_done
from scara_ros.dds import LATCHED, isolate_dds
from scara_ros.processes import NODES, start_nodes, stop_nodes
from scara_ros.recording import McapRecorder
from scara_ros.ros.tf_publisher import TF_STATIC_QOS

STARTUP_TIMEOUT_SEC = 20.0
CALL_TIMEOUT_SEC = 5.0
MOVE_TIMEOUT_SEC = 15.0
STOP_TIMEOUT_SEC = 5.0
SETTLE_SEC = 0.1  # wait after a move before reading the reached pose
LINE_SPEED = 0.1  # m/s, top speed of the Cartesian line
LINE_GAIN = 3.0  # 1/s, proportional gain of the Cartesian line on the pose error
LINE_PERIOD_SEC = 0.02  # between Cartesian velocity commands
LINE_TOLERANCE = 0.1e-3  # m and rad: the line has arrived
SETTLED_SPEED = 0.01  # rad/s and m/s: a measured arm with every joint slower has settled
PATH_TOLERANCE = 2e-3  # m: largest allowed distance from the straight line
ROSOUT = QoSProfile(depth=100, durability=DurabilityPolicy.TRANSIENT_LOCAL)  # + start-up logs
RECORDED_TOPICS = {
    "/joint_states": (JointState, 100),
    "/scara/ee_pose": (PoseStamped, 100),
    "/scara/ee_twist": (TwistStamped, 100),
    "/scara/cartesian_velocity_cmd": (TwistStamped, 100),
    "/scara/joint_velocity_cmd": (JointState, 100),
    "/scara/simulator_status": (DiagnosticStatus, LATCHED),
    "/rosout": (Log, ROSOUT),
    # the arm in Foxglove's 3D panel: the URDF, and its links' transforms (publish_tf)
    "/robot_description": (String, LATCHED),
    "/tf": (TFMessage, 100),
    "/tf_static": (TFMessage, TF_STATIC_QOS),
}
SIMULATOR = "scara_joint_simulator"
SIMULATOR_ARGS = ("--ros-args", "-p", "publish_tf:=true")  # no robot_state_publisher here


@dataclass(frozen=True)
class Pose:
    """Tool point (m) in the base frame and tool yaw (rad)."""

    x: float
    y: float
    z: float
    yaw: float

    @property
    def point(self) -> np.ndarray:
        return np.array([self.x, self.y, self.z])

    def raised(self, dz: float) -> Pose:
        """The same pose ``dz`` m higher."""
        return Pose(self.x, self.y, self.z + dz, self.yaw)


@dataclass(frozen=True)
class Step:
    """One move of the cycle: ``kind`` is move_joints, move_to_pose or line."""

    name: str
    kind: str
    target: Pose
    mode: str = "simultaneous"
    elbow: str = ""
    method: str = "geometric"

    @property
    def label(self) -> str:
        return self.kind if self.kind == "line" else f"{self.kind} {self.mode[:3]}"


@dataclass
class StepResult:
    """What one step reached: errors in m and rad, times in s since the demo started."""

    step: Step
    success: bool
    message: str
    position_error: float
    yaw_error: float
    start: float
    end: float
    peak_error: float  # action: max tracking error (rad or m); line: path deviation (m)
    manipulability: float  # m^2, at the IK solution of the target


PICK = Pose(0.65, 0.35, 0.55, 0.3)
PLACE = Pose(0.25, -0.6, 0.5, -0.4)
APPROACH = 0.12  # m above the pick and place poses


def cycle(short: bool) -> list[Step]:
    """The pick-and-place steps; ``short`` keeps one of each kind of move."""
    above_pick, above_place = PICK.raised(APPROACH), PLACE.raised(APPROACH)
    steps = [
        Step("above pick", "move_joints", above_pick, elbow="right"),
        Step("down to pick", "line", PICK),
        Step("lift from pick", "move_to_pose", above_pick),
        Step("above place", "move_joints", above_place, "sequential", "left", "algebraic"),
        Step("down to place", "move_to_pose", PLACE),
        Step("lift from place", "line", above_place),
        Step("back above pick", "move_to_pose", above_pick, "sequential", "right"),
    ]
    return [steps[i] for i in (0, 1, 3, 4)] if short else steps


def yaw_of(msg: PoseStamped) -> float:
    """Tool yaw (rad) of a pose whose orientation is Rz(yaw) Rx(pi) = (cos, sin, 0, 0)(yaw/2)."""
    o = msg.pose.orientation
    return 2.0 * math.atan2(o.y, o.x)


def angle_error(a: float, b: float) -> float:
    """|a - b| wrapped to [0, pi] (rad)."""
    return abs(math.remainder(a - b, 2 * math.pi))


def pose_error(target: Pose, pose: Pose) -> np.ndarray:
    """(dx, dy, dz, dyaw) from ``pose`` to ``target`` (m, rad, yaw wrapped to [-pi, pi])."""
    return np.append(target.point - pose.point, math.remainder(target.yaw - pose.yaw, 2 * math.pi))


def distance_from_line(point: np.ndarray, origin: np.ndarray, direction: np.ndarray) -> float:
    """Distance (m) of ``point`` from the line through ``origin`` along unit ``direction``."""
    offset = point - origin
    return float(np.linalg.norm(offset - direction * offset.dot(direction)))


@dataclass
class Trace:
    """Joint states and tool poses seen, with receive times (s since the demo started)."""

    origin: float = field(default_factory=time.monotonic)
    joint_times: list[float] = field(default_factory=list)
    positions: list[Sequence[float]] = field(default_factory=list)
    velocities: list[Sequence[float]] = field(default_factory=list)
    pose_times: list[float] = field(default_factory=list)
    points: list[tuple[float, float, float]] = field(default_factory=list)
    last_pose: PoseStamped | None = None

    def now(self) -> float:
        return time.monotonic() - self.origin

    def on_joint_state(self, msg: JointState) -> None:
        self.joint_times.append(self.now())
        self.positions.append(list(msg.position))
        self.velocities.append(list(msg.velocity))

    def on_pose(self, msg: PoseStamped) -> None:
        p = msg.pose.position
        self.pose_times.append(self.now())
        self.points.append((p.x, p.y, p.z))
        self.last_pose = msg

    def streaming(self) -> bool:
        """Whether both joint states and tool poses have arrived."""
        return bool(self.positions) and self.last_pose is not None

    def at_rest(self) -> bool:
        """Whether every joint of the latest joint state is slower than ``SETTLED_SPEED``."""
        return float(np.abs(self.velocities[-1]).max()) < SETTLED_SPEED

    def pose(self) -> Pose:
        """The latest tool pose."""
        p = self.last_pose.pose.position
        return Pose(p.x, p.y, p.z, yaw_of(self.last_pose))


class Arm:
    """The demo's ROS side: service and action clients, the line publisher, the trace."""

    def __init__(self, node: Node, executor: SingleThreadedExecutor, trace: Trace) -> None:
        self.node, self.executor, self.trace = node, executor, trace
        node.create_subscription(JointState, "/joint_states", trace.on_joint_state, 100)
        node.create_subscription(PoseStamped, "/scara/ee_pose", trace.on_pose, 100)
        self.twist_pub = node.create_publisher(TwistStamped, "/scara/cartesian_velocity_cmd", 10)
        self.ik = node.create_client(SolveIK, "/scara/solve_ik")
        self.jacobian = node.create_client(ComputeJacobian, "/scara/compute_jacobian")
        self.move_joints = ActionClient(node, MoveJoints, "/scara/move_joints")
        self.move_to_pose = ActionClient(node, MoveToPose, "/scara/move_to_pose")

    def wait_until_ready(self) -> None:
        """Wait for every service and action server, and the first joint state and tool pose."""
        for client in (self.ik, self.jacobian):
            if not client.wait_for_service(timeout_sec=STARTUP_TIMEOUT_SEC):
                raise RuntimeError(f"{client.srv_name} is not available")
        for name, action in (
            ("move_joints", self.move_joints),
            ("move_to_pose", self.move_to_pose),
        ):
            if not action.wait_for_server(timeout_sec=STARTUP_TIMEOUT_SEC):
                raise RuntimeError(f"action /scara/{name} is not available")
        deadline = time.monotonic() + STARTUP_TIMEOUT_SEC
        while not self.trace.streaming() and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.05)
        if not self.trace.streaming():
            raise RuntimeError("no /joint_states or /scara/ee_pose within the start-up time")

    def wait_for(self, future: Future, timeout: float, what: str) -> Any:
        """Spin until ``future`` is done and return its result."""
        if not spin_until_done(self.executor, future, timeout):
            raise RuntimeError(f"{what} did not answer within {timeout} s")
        return future.result()

    def call(self, client: Any, request: Any, what: str) -> Any:
        """The answer of an idempotent service (sent again while unanswered)."""
        answer = call_service(self.executor, client, request, CALL_TIMEOUT_SEC)
        if answer is None:
            raise RuntimeError(f"{what} did not answer within {CALL_TIMEOUT_SEC} s")
        return answer

    def solve(self, step: Step) -> tuple[list[float], float]:
        """Joint target of ``step`` (IK service, seeded with the current joints) and its
        manipulability (Jacobian service, m^2)."""
        target = step.target
        request = SolveIK.Request(yaw=target.yaw, elbow=step.elbow, method=step.method)
        request.position.x, request.position.y, request.position.z = target.point.tolist()
        request.seed = list(self.trace.positions[-1])
        answer = self.call(self.ik, request, "solve_ik")
        if not answer.success:
            raise RuntimeError(f"no IK for {step.name}: {answer.message}")
        q = list(answer.solution.position)
        rates = ComputeJacobian.Request(positions=q)
        jac = self.call(self.jacobian, rates, "jacobian")
        return q, jac.manipulability

    def run(self, step: Step) -> StepResult:
        """Solve, rate and execute ``step``; measure what it reached."""
        q, manipulability = self.solve(step)
        start = self.trace.now()
        if step.kind == "line":
            success, message, peak = self.line(step.target)
        else:
            success, message, peak = self.act(step, q)
        end = self.trace.now()
        spin_for(self.executor, SETTLE_SEC)
        reached = self.trace.pose()
        return StepResult(
            step,
            success,
            message,
            float(np.linalg.norm(reached.point - step.target.point)),
            angle_error(reached.yaw, step.target.yaw),
            start,
            end,
            peak,
            manipulability,
        )

    def act(self, step: Step, q: list[float]) -> tuple[bool, str, float]:
        """Execute ``step`` as an action goal; return success, message, max tracking error."""
        if step.kind == "move_joints":
            client, goal = self.move_joints, MoveJoints.Goal(positions=q, mode=step.mode)
        else:
            client = self.move_to_pose
            goal = MoveToPose.Goal(yaw=step.target.yaw, elbow=step.elbow, mode=step.mode)
            goal.position.x, goal.position.y, goal.position.z = step.target.point.tolist()
        handle = self.wait_for(client.send_goal_async(goal), CALL_TIMEOUT_SEC, step.kind)
        if not handle.accepted:
            return False, "goal rejected", math.nan
        answer = self.wait_for(handle.get_result_async(), MOVE_TIMEOUT_SEC, step.kind)
        result = answer.result
        return result.success, result.message, result.max_tracking_error

    def line(self, target: Pose) -> tuple[bool, str, float]:
        """Drive the tool along the straight line to ``target`` with Cartesian velocity
        commands (proportional on the pose error, capped at ``LINE_SPEED``); return whether it
        arrived within ``LINE_TOLERANCE`` on a path within ``PATH_TOLERANCE`` of the line,
        a message, and the largest distance from the line (m)."""
        origin = self.trace.pose().point
        direction = (target.point - origin) / np.linalg.norm(target.point - origin)
        deviation, deadline = 0.0, time.monotonic() + MOVE_TIMEOUT_SEC
        while time.monotonic() < deadline:
            pose = self.trace.pose()
            deviation = max(deviation, distance_from_line(pose.point, origin, direction))
            error = pose_error(target, pose)
            if np.abs(error).max() < LINE_TOLERANCE and self.trace.at_rest():
                break
            self.twist_pub.publish(self.twist(error))
            spin_for(self.executor, LINE_PERIOD_SEC)
        else:
            return False, f"not at the target within {MOVE_TIMEOUT_SEC} s", deviation
        self.twist_pub.publish(self.twist(np.zeros(4)))  # stop now, not at the command timeout
        if deviation > PATH_TOLERANCE:
            return False, f"left the line by {deviation * 1e3:.2f} mm", deviation
        return True, "arrived", deviation

    def twist(self, error: np.ndarray) -> TwistStamped:
        """Velocity command toward the pose error (dx, dy, dz m, dyaw rad), capped in speed."""
        velocity = LINE_GAIN * error
        speed = float(np.linalg.norm(velocity[:3]))
        if speed > LINE_SPEED:
            velocity *= LINE_SPEED / speed
        msg = TwistStamped()
        msg.header.stamp = self.node.get_clock().now().to_msg()
        msg.header.frame_id = self.trace.last_pose.header.frame_id
        msg.twist.linear.x, msg.twist.linear.y, msg.twist.linear.z = velocity[:3].tolist()
        msg.twist.angular.z = float(velocity[3])
        return msg


def summary(results: list[StepResult]) -> str:
    """The summary table: one row per step, errors in mm and mrad, times in s."""
    header = (
        f"{'#':>2} {'step':16} {'motion':16} {'target x, y, z mm':>21} {'yaw mrad':>8}"
        f" {'err mm':>7} {'mrad':>6} {'time s':>6} {'peak':>6} {'manip m2':>8}  ok"
    )
    rows = [header, "-" * len(header)]
    for i, r in enumerate(results, start=1):
        t = r.step.target
        rows.append(
            f"{i:>2} {r.step.name:16} {r.step.label:16}"
            f" {t.x * 1e3:7.1f}{t.y * 1e3:7.1f}{t.z * 1e3:7.1f} {t.yaw * 1e3:8.1f}"
            f" {r.position_error * 1e3:7.3f} {r.yaw_error * 1e3:6.3f} {r.end - r.start:6.2f}"
            f" {r.peak_error * 1e3:6.2f} {r.manipulability:8.4f}  "
            + ("yes" if r.success else f"NO: {r.message}")
        )
    rows.append(
        "peak: largest tracking error of the action (mrad or mm), or distance from the"
        " straight line (mm)"
    )
    return "\n".join(rows)


def first_of_each_motion(results: list[StepResult]) -> list[StepResult]:
    """The first step of each kind of motion, in the order they ran."""
    firsts: dict[str, StepResult] = {}
    for result in results:
        firsts.setdefault(result.step.label, result)
    return list(firsts.values())


def plot(trace: Trace, results: list[StepResult], path: Path) -> None:
    """PNG: joint positions and velocities over each kind of motion, and the tool path seen
    from above over the reachable annulus."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    shown = first_of_each_motion(results)
    figure = plt.figure(figsize=(3.6 * len(shown) + 7, 8), layout="constrained")
    grid = figure.add_gridspec(2, len(shown) + 2)
    times = np.array(trace.joint_times)
    for column, result in enumerate(shown):
        inside = (times >= result.start) & (times <= result.end)
        for row, (values, unit) in enumerate(
            ((trace.positions, "rad, m"), (trace.velocities, "rad/s, m/s"))
        ):
            axes = figure.add_subplot(grid[row, column])
            axes.plot(times[inside] - result.start, np.array(values)[inside])
            axes.set_xlabel("time in step (s)")
            axes.set_ylabel(("position" if row == 0 else "velocity") + f" ({unit})")
            axes.grid(True, alpha=0.3)
            if row == 0:
                axes.set_title(f"{result.step.name}: {result.step.label}", fontsize=10)
                axes.legend(["joint1", "joint2", "joint3 (m)", "joint4"], fontsize=8)
    plot_top_view(figure.add_subplot(grid[:, len(shown) :]), trace, results)
    figure.savefig(path, dpi=80)
    plt.close(figure)


def plot_top_view(axes, trace: Trace, results: list[StepResult]) -> None:
    """Tool path (x, y) over the annulus l1 - l2 .. l1 + l2 reachable by the tool point."""
    from matplotlib.patches import Annulus

    from scara_ros.core.arm.model import load_model

    model = load_model()
    inner, outer = abs(model.l1 - model.l2), model.l1 + model.l2
    label = f"reach l1 +- l2: {inner:.3f} .. {outer:.3f} m"
    axes.add_patch(Annulus((0.0, 0.0), outer, outer - inner, alpha=0.15, label=label))
    points, times = np.array(trace.points), np.array(trace.pose_times)
    for result in results:
        inside = (times >= result.start) & (times <= result.end)
        axes.plot(points[inside, 0], points[inside, 1], label=result.step.name)
    for name, pose in (("pick", PICK), ("place", PLACE)):
        axes.plot(pose.x, pose.y, "kx")
        axes.annotate(name, (pose.x, pose.y), textcoords="offset points", xytext=(5, 5))
    axes.set_aspect("equal")
    axes.set_xlabel("x (m)")
    axes.set_ylabel("y (m)")
    axes.set_title("tool path, top view (base frame)", fontsize=10)
    axes.legend(fontsize=8, loc="lower left")
    axes.grid(True, alpha=0.3)


def run_cycle(steps: list[Step], out: Path) -> tuple[Trace, list[StepResult]]:
    """Run ``steps`` against the started nodes, recording every topic to ``out/demo.mcap``."""
    node = rclpy.create_node("scara_demo")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    recorder = McapRecorder(node, out / "demo.mcap")
    try:
        for topic, (msg_type, qos) in RECORDED_TOPICS.items():
            recorder.record(topic, msg_type, qos)
        trace = Trace()
        arm = Arm(node, executor, trace)
        arm.wait_until_ready()
        print(f"nodes ready after {trace.now():.1f} s")
        results = []
        for step in steps:
            results.append(arm.run(step))
            print(f"  {step.name}: {'ok' if results[-1].success else results[-1].message}")
        return trace, results
    finally:
        recorder.close()
        executor.shutdown()
        node.destroy_node()


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--short", action="store_true", help="a reduced cycle (~10 s)")
    parser.add_argument("--out", type=Path, default=Path("out"), help="output directory")
    return parser.parse_args(argv)


def start_children(log: TextIO) -> dict[str, subprocess.Popen]:
    """The nodes of NODES, output to ``log``; the simulator with SIMULATOR_ARGS."""
    out = {"stdout": log, "stderr": subprocess.STDOUT}
    processes = {}
    for name in NODES:
        args = SIMULATOR_ARGS if name == SIMULATOR else ()
        processes |= start_nodes(args, (name,), **out)
    return processes


def main(argv: list[str] | None = None) -> int:
    """Run the demo; return 0 when every step succeeded."""
    args = parse_args(argv)
    isolate_dds()
    args.out.mkdir(parents=True, exist_ok=True)
    started = time.monotonic()
    with (args.out / "nodes.log").open("w") as log:
        processes = start_children(log)
        print("started " + ", ".join(f"{name} (pid {p.pid})" for name, p in processes.items()))
        rclpy.init()
        try:
            trace, results = run_cycle(cycle(args.short), args.out)
        except KeyboardInterrupt:
            print("interrupted; the recording so far is kept", file=sys.stderr)
            return 130
        finally:
            stop_nodes(processes, STOP_TIMEOUT_SEC)
            rclpy.try_shutdown()
    print(summary(results))
    plot(trace, results, args.out / "demo.png")
    failed = sum(not r.success for r in results)
    print(f"wrote {args.out / 'demo.png'}, {args.out / 'demo.mcap'}, {args.out / 'nodes.log'}")
    print(f"{len(results) - failed} of {len(results)} steps succeeded", end=", ")
    print(f"in {time.monotonic() - started:.1f} s; nodes stopped")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
