"""`make demo`: a pick-and-place cycle on the simulated AdeptThree, summarised and recorded.

Starts ``scara_ik_service``, ``scara_jacobian`` and ``scara_joint_simulator`` as child
processes (DDS kept on this machine, on a domain of its own), then runs each step of the
cycle (approach above the part, straight down, payload on, straight up, across, straight
down, payload off, straight up): the IK service solves the target, the Jacobian service
rates it (manipulability), and the arm goes there by ``move_joints``, ``move_to_pose`` or a
straight line (``move_linear``); ``set_payload`` grips and releases the part. Each line's
distance from the straight line is measured on ``/scara/ee_pose`` (the tool from the joint
states). Prints a summary table, writes a PNG figure and an MCAP recording of every topic into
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

from scara_interfaces.action import MoveJoints, MoveLinear, MoveToPose
from scara_interfaces.srv import ComputeJacobian, SetPayload, SolveIK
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
PATH_TOLERANCE = 0.5e-3  # m: largest distance of the measured tool from a straight line
ROSOUT = QoSProfile(depth=100, durability=DurabilityPolicy.TRANSIENT_LOCAL)  # + start-up logs
RECORDED_TOPICS = {
    "/joint_states": (JointState, 100),
    "/scara/ee_pose": (PoseStamped, 100),
    "/scara/ee_twist": (TwistStamped, 100),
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
    """One step of the cycle: ``kind`` is move_joints, move_to_pose, move_linear or
    set_payload (at ``target``, the part's ``mass`` in kg on the tool; 0 releases it)."""

    name: str
    kind: str
    target: Pose
    mode: str = "simultaneous"
    elbow: str = ""
    method: str = "geometric"
    mass: float = 0.0

    @property
    def label(self) -> str:
        if self.kind == "set_payload":
            return f"{self.kind} {self.mass:g} kg"
        return self.kind if self.kind == "move_linear" else f"{self.kind} {self.mode[:3]}"

    @property
    def moves(self) -> bool:
        return self.kind != "set_payload"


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
    peak_error: float  # joint moves: max tracking error (rad or m); lines: the result's
    # largest distance from the line (m, the simulator's own)
    manipulability: float  # m^2, at the IK solution of the target
    origin: np.ndarray  # m: the tool point where the step started
    off_line: float = math.nan  # m: a line's largest distance measured on /scara/ee_pose

    @property
    def is_line(self) -> bool:
        return self.step.kind == "move_linear"


PICK = Pose(0.65, 0.35, 0.55, 0.3)
PLACE = Pose(0.25, -0.6, 0.5, -0.4)
APPROACH = 0.12  # m above the pick and place poses
PART_MASS = 2.0  # kg
PART_CENTER = (0.0, 0.0, 0.04)  # m, in the tool frame: under the tool point
PART_INERTIA = 0.005  # kg m^2 about the tool axis through its centre


def cycle(short: bool) -> list[Step]:
    """The pick-and-place steps; ``short`` stops once the part is lifted (~10 s)."""
    above_pick, above_place = PICK.raised(APPROACH), PLACE.raised(APPROACH)
    steps = [
        Step("above pick", "move_joints", above_pick, elbow="right"),
        Step("down to pick", "move_linear", PICK),
        Step("grip", "set_payload", PICK, mass=PART_MASS),
        Step("lift from pick", "move_linear", above_pick),
        Step("across", "move_to_pose", above_place, "sequential", "left"),
        Step("down to place", "move_linear", PLACE),
        Step("release", "set_payload", PLACE),
        Step("lift from place", "move_linear", above_place),
    ]
    return steps[:4] if short else steps


def yaw_of(msg: PoseStamped) -> float:
    """Tool yaw (rad) of a pose whose orientation is Rz(yaw) Rx(pi) = (cos, sin, 0, 0)(yaw/2)."""
    o = msg.pose.orientation
    return 2.0 * math.atan2(o.y, o.x)


def angle_error(a: float, b: float) -> float:
    """|a - b| wrapped to [0, pi] (rad)."""
    return abs(math.remainder(a - b, 2 * math.pi))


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

    def off_line(self, result: StepResult) -> tuple[np.ndarray, np.ndarray]:
        """Times in the step (s) and distances (m) of the tool poses seen during the line
        ``result`` from the straight line it ran along."""
        times, points = np.array(self.pose_times), np.array(self.points)
        inside = (times >= result.start) & (times <= result.end)
        origin, target = result.origin, result.step.target.point
        direction = (target - origin) / np.linalg.norm(target - origin)
        distances = [distance_from_line(p, origin, direction) for p in points[inside]]
        return times[inside] - result.start, np.array(distances)

    def pose(self) -> Pose:
        """The latest tool pose."""
        p = self.last_pose.pose.position
        return Pose(p.x, p.y, p.z, yaw_of(self.last_pose))


class Arm:
    """The demo's ROS side: service and action clients, the trace."""

    def __init__(self, node: Node, executor: SingleThreadedExecutor, trace: Trace) -> None:
        self.node, self.executor, self.trace = node, executor, trace
        node.create_subscription(JointState, "/joint_states", trace.on_joint_state, 100)
        node.create_subscription(PoseStamped, "/scara/ee_pose", trace.on_pose, 100)
        self.ik = node.create_client(SolveIK, "/scara/solve_ik")
        self.jacobian = node.create_client(ComputeJacobian, "/scara/compute_jacobian")
        self.payload = node.create_client(SetPayload, "/scara/set_payload")
        self.move_joints = ActionClient(node, MoveJoints, "/scara/move_joints")
        self.move_to_pose = ActionClient(node, MoveToPose, "/scara/move_to_pose")
        self.move_linear = ActionClient(node, MoveLinear, "/scara/move_linear")

    def wait_until_ready(self) -> None:
        """Wait for every service and action server, and the first joint state and tool pose."""
        for client in (self.ik, self.jacobian, self.payload):
            if not client.wait_for_service(timeout_sec=STARTUP_TIMEOUT_SEC):
                raise RuntimeError(f"{client.srv_name} is not available")
        for name, action in (
            ("move_joints", self.move_joints),
            ("move_to_pose", self.move_to_pose),
            ("move_linear", self.move_linear),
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
        """Solve, rate and execute ``step``; measure what it reached (and, for a line, how
        far from it the tool went)."""
        q, manipulability = self.solve(step)
        start, origin = self.trace.now(), self.trace.pose().point
        if step.kind == "set_payload":
            success, message, peak = self.set_payload(step.mass)
        else:
            success, message, peak = self.act(step, q)
        end = self.trace.now()
        spin_for(self.executor, SETTLE_SEC)
        reached = self.trace.pose()
        result = StepResult(
            step,
            success,
            message,
            float(np.linalg.norm(reached.point - step.target.point)),
            angle_error(reached.yaw, step.target.yaw),
            start,
            end,
            peak,
            manipulability,
            origin,
        )
        if result.is_line:
            result.off_line = float(self.trace.off_line(result)[1].max(initial=0.0))
            if result.success and result.off_line > PATH_TOLERANCE:
                result.success = False
                result.message = f"left the line by {result.off_line * 1e3:.3f} mm"
        return result

    def set_payload(self, mass: float) -> tuple[bool, str, float]:
        """Attach the part (``mass`` kg) to the tool, or release it (0)."""
        request = SetPayload.Request(mass=mass, inertia=PART_INERTIA if mass else 0.0)
        if mass:
            center = request.center_of_mass
            center.x, center.y, center.z = PART_CENTER
        answer = self.call(self.payload, request, "set_payload")
        return answer.success, answer.message, math.nan

    def act(self, step: Step, q: list[float]) -> tuple[bool, str, float]:
        """Execute ``step`` as an action goal; return success, message, and the max tracking
        error (a line: its largest distance from the line, as the simulator measured it)."""
        if step.kind == "move_joints":
            client, goal = self.move_joints, MoveJoints.Goal(positions=q, mode=step.mode)
        elif step.kind == "move_linear":
            client, goal = self.move_linear, MoveLinear.Goal(yaw=step.target.yaw)
        else:
            client = self.move_to_pose
            goal = MoveToPose.Goal(yaw=step.target.yaw, elbow=step.elbow, mode=step.mode)
        if step.kind != "move_joints":
            goal.position.x, goal.position.y, goal.position.z = step.target.point.tolist()
        handle = self.wait_for(client.send_goal_async(goal), CALL_TIMEOUT_SEC, step.kind)
        if not handle.accepted:
            return False, "goal rejected", math.nan
        answer = self.wait_for(handle.get_result_async(), MOVE_TIMEOUT_SEC, step.kind)
        result = answer.result
        if step.kind == "move_linear":
            return result.success, result.message, result.max_path_deviation
        return result.success, result.message, result.max_tracking_error


def summary(results: list[StepResult]) -> str:
    """The summary table: one row per step, errors in mm and mrad, times in s."""
    header = (
        f"{'#':>2} {'step':16} {'motion':20} {'target x, y, z mm':>21} {'yaw mrad':>8}"
        f" {'err mm':>7} {'mrad':>6} {'time s':>6} {'peak':>6} {'line mm':>7}"
        f" {'manip m2':>8}  ok"
    )
    rows = [header, "-" * len(header)]
    for i, r in enumerate(results, start=1):
        t = r.step.target
        rows.append(
            f"{i:>2} {r.step.name:16} {r.step.label:20}"
            f" {t.x * 1e3:7.1f}{t.y * 1e3:7.1f}{t.z * 1e3:7.1f} {t.yaw * 1e3:8.1f}"
            f" {r.position_error * 1e3:7.3f} {r.yaw_error * 1e3:6.3f} {r.end - r.start:6.2f}"
            f" {cell(r.peak_error * 1e3, 6, 2)} {cell(r.off_line * 1e3, 7, 4)}"
            f" {r.manipulability:8.4f}  " + ("yes" if r.success else f"NO: {r.message}")
        )
    rows.append(
        "peak: largest tracking error of the move (mrad or mm), of a line its largest distance"
        " from the line as the simulator measured it (mm); line mm: that distance measured"
        " here on /scara/ee_pose"
    )
    return "\n".join(rows)


def cell(value: float, width: int, decimals: int) -> str:
    """``value`` in a column of ``width``, blank where it does not apply (NaN)."""
    return " " * width if math.isnan(value) else f"{value:{width}.{decimals}f}"


def first_of_each_motion(results: list[StepResult]) -> list[StepResult]:
    """The first step of each kind of motion, in the order they ran."""
    firsts: dict[str, StepResult] = {}
    for result in results:
        if result.step.moves:
            firsts.setdefault(result.step.label, result)
    return list(firsts.values())


def plot(trace: Trace, results: list[StepResult], path: Path) -> None:
    """PNG: joint positions and velocities over each kind of motion, each line's distance
    from the straight line, and the tool path seen from above over the reachable annulus."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    shown = first_of_each_motion(results)
    figure = plt.figure(figsize=(3.6 * len(shown) + 11, 8), layout="constrained")
    grid = figure.add_gridspec(2, len(shown) + 3)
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
    plot_off_line(figure.add_subplot(grid[:, len(shown)]), trace, results)
    plot_top_view(figure.add_subplot(grid[:, len(shown) + 1 :]), trace, results)
    figure.savefig(path, dpi=80)
    plt.close(figure)


def plot_off_line(axes, trace: Trace, results: list[StepResult]) -> None:
    """Each line's distance from the straight line (um) over its time, from /scara/ee_pose."""
    for result in results:
        if result.is_line:
            times, distances = trace.off_line(result)
            axes.plot(times, distances * 1e6, label=f"{result.step.name}")
    axes.set_xlabel("time in step (s)")
    axes.set_ylabel("tool distance from the straight line (um)")
    bound = f"{PATH_TOLERANCE * 1e6:g} um"
    axes.set_title(f"move_linear: off the line (demo's bound {bound})", fontsize=10)
    axes.legend(fontsize=8)
    axes.grid(True, alpha=0.3)


def plot_top_view(axes, trace: Trace, results: list[StepResult]) -> None:
    """Tool path (x, y) over the annulus l1 - l2 .. l1 + l2 reachable by the tool point."""
    from matplotlib.patches import Annulus

    from scara_ros.core.arm.model import load_model

    model = load_model()
    inner, outer = abs(model.l1 - model.l2), model.l1 + model.l2
    label = f"reach l1 +- l2: {inner:.3f} .. {outer:.3f} m"
    axes.add_patch(Annulus((0.0, 0.0), outer, outer - inner, alpha=0.15, label=label))
    points, times = np.array(trace.points), np.array(trace.pose_times)
    for result in filter(lambda result: result.step.moves, results):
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
