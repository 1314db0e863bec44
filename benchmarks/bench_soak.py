"""Soak: a fleet of 20 arms, the IK service and the Jacobian node under work for a while.

``python benchmarks/bench_soak.py [--minutes N]`` (default 10). A scara_fleet_simulator of
ARMS arms, scara_ik_service and scara_jacobian (following the first arm) run as processes;
this process starts a random valid goal on a random idle arm every GOAL_PERIOD_SEC (one
goal per arm at a time, so none preempts another): MoveJoints, MoveToPose,
FollowJointTrajectory, a trajectory on ``scara/joint_trajectory`` or on the trajectory
controller's topic, or joint velocity commands, and checks each one's end (succeeded, at
its target, moved as commanded). IK_CLIENTS client processes call ``/scara/solve_ik`` at
IK_RATE_HZ each and check every answer by FK (test_load's checks). Every SAMPLE_SEC the
nodes' resident memory is read; the slope (MB per hour) is a least-squares fit over the
second half of the run. A listener process counts every arm's /joint_states in a window of
its own every RATE_EVERY_SEC. At the end, every WARN or ERROR line a node printed counts as
a problem (no goal here provokes one). Prints a summary table; :func:`soak` returns it.
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import random
import sys
import threading
import time
from collections import Counter
from collections.abc import Generator, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import rclpy
from builtin_interfaces.msg import Duration
from control_msgs.action import FollowJointTrajectory
from rclpy.action import ActionClient
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from scara_interfaces.action import MoveJoints, MoveToPose
from scara_ros.client import call_service, wait_until
from scara_ros.core.arm.kinematics import forward
from scara_ros.core.arm.model import JOINT_NAMES
from scara_ros.core.params import config_path, load_params_file

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))

from bench_many_simulators import WINDOW_SEC, start_listener
from conftest import NodeProcess, RosClient
from test_load import (
    KEEP_ALL,
    MODEL,
    call_all,
    reachable_requests,
    resident_kib,
)

ARMS = 20
GOAL_PERIOD_SEC = 0.2  # a new goal on some idle arm this often
IK_CLIENTS, IK_RATE_HZ = 3, 15  # client processes, calls per second each
SAMPLE_SEC = 2.0  # resident memory read this often
RATE_EVERY_SEC = 30.0  # a 10 s /joint_states window this often
RATE_HZ = load_params_file(config_path("simulator.yaml"))["publish_rate"]  # every arm's
GOAL_TIMEOUT_SEC = 30.0  # for a result, an arrival, a stop: a loaded machine slips time
TOLERANCE = 2e-3  # rad or m: twice motion.goal_tolerance, a goal's end against its target
POSE_TOLERANCE = 5e-3  # m or rad: a MoveToPose's end, by FK
REST_SEC = 0.5  # after velocity commands, at rest this long: none is still on its way
VELOCITY_SEC = 1.0  # joint velocity commands for this long, every 50 ms
MARGIN = 0.1  # of each joint's range: targets keep this far from the limits
LOG_PROBLEMS = ("[WARN]", "[ERROR]", "Traceback")
MAX_SLOPE_MB_PER_HOUR = 5.0  # the bound the summary's verdict applies
LATEST = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
NODES = ("fleet", "ik", "jacobian")


@dataclass
class SoakReport:
    """What a soak measured; :meth:`problems` lists what went wrong."""

    minutes: float
    goals: Counter = field(default_factory=Counter)  # kind: goals ended
    failures: list[str] = field(default_factory=list)  # 'kind on arm: problem'
    ik_answers: int = 0
    ik_problems: list[str] = field(default_factory=list)
    memory: dict[str, list[tuple[float, float]]] = field(default_factory=dict)  # (s, MB)
    rates: list[dict[str, float]] = field(default_factory=list)  # one per window
    log_problems: dict[str, list[str]] = field(default_factory=dict)

    def slope(self, name: str) -> float:
        """Resident memory growth of process ``name`` (MB per hour), least squares over
        the second half of the run."""
        samples = np.array(self.memory[name])
        late = samples[samples[:, 0] >= samples[-1, 0] / 2]
        return float(np.polyfit(late[:, 0] / 3600.0, late[:, 1], 1)[0])

    def lowest_rate(self) -> float:
        return min(min(window.values()) for window in self.rates)

    def problems(self, max_slope: float, min_rate: float) -> list[str]:
        """Everything that went wrong, given the bounds (MB per hour, Hz)."""
        found = [*self.failures, *self.ik_problems]
        found += [f"{name}: {line}" for name, lines in self.log_problems.items() for line in lines]
        found += [
            f"{name}: memory grows {self.slope(name):+.1f} MB/h (bound {max_slope:g})"
            for name in NODES
            if self.slope(name) > max_slope
        ]
        if not self.rates:
            found.append("no /joint_states window was counted")
        elif self.lowest_rate() < min_rate:
            found.append(f"an arm's /joint_states fell to {self.lowest_rate():.1f} Hz")
        return found

    def print_summary(self) -> None:
        print(f"\nsoak of {self.minutes:g} min, {ARMS} arms")
        print(f"{'goals':<28} {'ended':>7} {'failed':>7}")
        failed = Counter(line.split(" on ")[0] for line in self.failures)
        for kind, count in sorted(self.goals.items()):
            print(f"  {kind:<26} {count:7d} {failed[kind]:7d}")
        print(f"  {'all':<26} {sum(self.goals.values()):7d} {len(self.failures):7d}")
        print(f"IK answers {self.ik_answers}, wrong or missing {len(self.ik_problems)}")
        print(
            f"{'process':<10} {'RSS first MB':>13} {'last MB':>8} {'last/first':>10} {'MB/h':>8}"
        )
        for name in NODES:
            first, last = self.memory[name][0][1], self.memory[name][-1][1]
            print(
                f"  {name:<8} {first:13.1f} {last:8.1f} {last / first:10.3f}"
                f" {self.slope(name):+8.1f}"
            )
        if self.rates:
            means = [sum(window.values()) / len(window) for window in self.rates]
            print(
                f"/joint_states in {len(self.rates)} windows: lowest arm"
                f" {self.lowest_rate():.1f} Hz ({self.lowest_rate() / RATE_HZ:.3f} x {RATE_HZ:g}),"
                f" mean {sum(means) / len(means):.1f} Hz"
            )
        lines = sum(len(found) for found in self.log_problems.values())
        print(f"unprovoked WARN/ERROR lines: {lines}", flush=True)
        for failure in self.failures[:5]:
            print(f"  failed: {failure}")


Task = Generator[None, None, str]  # advanced by the driver; returns '' or the problem


def pause(seconds: float) -> Generator[None, None, None]:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        yield


def until_done(future, timeout: float) -> Generator[None, None, bool]:
    end = time.monotonic() + timeout
    while not future.done():
        if time.monotonic() > end:
            return False
        yield
    return True


class SoakArm:
    """One arm of the fleet as the driver sees it: action clients, publishers, its latest
    joint state (a depth-1 subscription of a node never spun, taken when needed)."""

    def __init__(self, node, quiet_node, namespace: str) -> None:
        self.namespace = namespace
        self.move_joints = ActionClient(node, MoveJoints, f"{namespace}/scara/move_joints")
        self.move_to_pose = ActionClient(node, MoveToPose, f"{namespace}/scara/move_to_pose")
        self.follow = ActionClient(
            node,
            FollowJointTrajectory,
            f"{namespace}/scara_arm_controller/follow_joint_trajectory",
        )
        self.topics = {
            topic: node.create_publisher(JointTrajectory, f"{namespace}/{topic}", 10)
            for topic in TRAJECTORY_TOPICS
        }
        self.velocity = node.create_publisher(
            JointState, f"{namespace}/scara/joint_velocity_cmd", 10
        )
        self.states = quiet_node.create_subscription(
            JointState, f"{namespace}/joint_states", lambda _: None, LATEST
        )
        self.last: JointState | None = None

    def wait_for_servers(self, timeout: float) -> bool:
        clients = (self.move_joints, self.move_to_pose, self.follow)
        return all(wait_until(client.server_is_ready, timeout) for client in clients)

    def latest(self) -> JointState:
        """The newest joint state (the one before if none came since)."""
        with self.states.handle:
            taken = self.states.handle.take_message(JointState, False)
        if taken is not None:
            self.last = taken[0]
        return self.last

    def position(self) -> np.ndarray:
        return np.array(self.latest().position)


def action_result(client: ActionClient, goal) -> Generator[None, None, object]:
    """The result of ``goal`` sent by ``client``, or the problem (str)."""
    sent = client.send_goal_async(goal)
    if not (yield from until_done(sent, GOAL_TIMEOUT_SEC)):
        return "no answer to the goal"
    if not sent.result().accepted:
        return "rejected"
    result = sent.result().get_result_async()
    if not (yield from until_done(result, GOAL_TIMEOUT_SEC)):
        return f"no result in {GOAL_TIMEOUT_SEC:g} s"
    return result.result().result


def arrival(arm: SoakArm, target: np.ndarray) -> Task:
    """'' once the arm is within TOLERANCE of ``target``, else how far it is after
    GOAL_TIMEOUT_SEC."""
    end = time.monotonic() + GOAL_TIMEOUT_SEC
    while (error := float(np.abs(arm.position() - target).max())) > TOLERANCE:
        if time.monotonic() > end:
            return f"{error:.3g} from its target {GOAL_TIMEOUT_SEC:g} s later"
        yield
    return ""


def rest(arm: SoakArm) -> Task:
    """'' once the arm has been at rest for REST_SEC, else its speeds after
    GOAL_TIMEOUT_SEC."""
    end, still_since = time.monotonic() + GOAL_TIMEOUT_SEC, time.monotonic()
    while time.monotonic() - still_since < REST_SEC:
        velocity = np.abs(arm.latest().velocity)
        if velocity.max() > 1e-2:
            still_since = time.monotonic()
        if time.monotonic() > end:
            return f"not at rest {GOAL_TIMEOUT_SEC:g} s after its commands: {velocity.round(3)}"
        yield
    return ""


def random_joints(rng: np.random.Generator) -> np.ndarray:
    """Joints within the limits, MARGIN of the range inside, joint 2 clear of 0 by 0.2 rad
    (an elbow either way)."""
    span = MODEL.upper - MODEL.lower
    while True:
        q = rng.uniform(MODEL.lower + MARGIN * span, MODEL.upper - MARGIN * span)
        if abs(q[1]) > 0.2:
            return q


def move_joints(arm: SoakArm, rng: np.random.Generator) -> Task:
    target = random_joints(rng)
    result = yield from action_result(arm.move_joints, MoveJoints.Goal(positions=target.tolist()))
    if isinstance(result, str):
        return result
    error = float(np.abs(np.array(result.final_positions) - target).max())
    if not result.success or error > TOLERANCE:
        return f"success {result.success} ({result.message}), {error:.3g} from the target"
    return ""


def move_to_pose(arm: SoakArm, rng: np.random.Generator) -> Task:
    q = random_joints(rng)
    position, yaw = forward(MODEL, q)
    goal = MoveToPose.Goal(yaw=float(yaw), elbow="right" if q[1] > 0 else "left")
    goal.position.x, goal.position.y, goal.position.z = position.tolist()
    result = yield from action_result(arm.move_to_pose, goal)
    if isinstance(result, str):
        return result
    reached, reached_yaw = forward(MODEL, np.array(result.final_positions))
    error = max(
        float(np.abs(reached - position).max()),
        abs(math.remainder(float(reached_yaw - yaw), 2 * math.pi)),
    )
    if not result.success or error > POSE_TOLERANCE:
        return f"success {result.success} ({result.message}), {error:.3g} from the pose"
    return ""


def random_trajectory(arm: SoakArm, rng: np.random.Generator) -> JointTrajectory:
    """Two points, 1 s apart, each up to 15 % of every joint's range from the one before."""
    span = MODEL.upper - MODEL.lower
    low, high = MODEL.lower + MARGIN * span, MODEL.upper - MARGIN * span
    trajectory = JointTrajectory(joint_names=list(JOINT_NAMES))
    point = arm.position()
    for second in (1, 2):
        point = np.clip(point + rng.uniform(-0.15, 0.15, 4) * span, low, high)
        trajectory.points.append(
            JointTrajectoryPoint(positions=point.tolist(), time_from_start=Duration(sec=second))
        )
    return trajectory


def follow_trajectory(arm: SoakArm, rng: np.random.Generator) -> Task:
    trajectory = random_trajectory(arm, rng)
    goal = FollowJointTrajectory.Goal(trajectory=trajectory)
    result = yield from action_result(arm.follow, goal)
    if isinstance(result, str):
        return result
    if result.error_code != FollowJointTrajectory.Result.SUCCESSFUL:
        return f"error code {result.error_code}: {result.error_string}"
    return (yield from arrival(arm, np.array(trajectory.points[-1].positions)))


def trajectory_topic(topic: str):
    def publish_trajectory(arm: SoakArm, rng: np.random.Generator) -> Task:
        trajectory = random_trajectory(arm, rng)
        arm.topics[topic].publish(trajectory)
        target = np.array(trajectory.points[-1].positions)
        return (yield from arrival(arm, target))

    return publish_trajectory


def joint_velocity(arm: SoakArm, rng: np.random.Generator) -> Task:
    """Velocities towards the middle of each range for VELOCITY_SEC, then no more: the arm
    brakes to rest, each joint having moved towards the middle, at most half as far again as
    commanded (the last command is followed until it times out, 0.2 s, and the arm brakes;
    this loaded process may publish it late); less: a command came late, and the arm
    stopped meanwhile, as it must."""
    start = arm.position()
    span = MODEL.upper - MODEL.lower
    towards = np.where(start < (MODEL.lower + MODEL.upper) / 2, 1.0, -1.0)
    velocity = towards * rng.uniform(0.02, 0.05, 4) * span
    command = JointState(name=list(JOINT_NAMES), velocity=velocity.tolist())
    end = time.monotonic() + VELOCITY_SEC
    while time.monotonic() < end:
        arm.velocity.publish(command)
        yield from pause(0.05)
    yield from pause(0.5)  # past velocity_command_timeout
    if problem := (yield from rest(arm)):
        return problem
    shares = (arm.position() - start) / (velocity * VELOCITY_SEC)
    if shares.min() < 0.05 or shares.max() > 1.5:
        return f"moved {shares.round(2)} of the commanded distances"
    return ""


TRAJECTORY_TOPICS = ("scara/joint_trajectory", "scara_arm_controller/joint_trajectory")
KINDS = {
    "MoveJoints": move_joints,
    "MoveToPose": move_to_pose,
    "FollowJointTrajectory": follow_trajectory,
    "scara/joint_trajectory": trajectory_topic(TRAJECTORY_TOPICS[0]),
    "controller joint_trajectory": trajectory_topic(TRAJECTORY_TOPICS[1]),
    "joint_velocity_cmd": joint_velocity,
}


def drive(executor, arms: list[SoakArm], seconds: float, report: SoakReport, seed: int) -> None:
    """Start a goal of a random kind on a random idle arm every GOAL_PERIOD_SEC for
    ``seconds``, advance every running one, and wait for the last to end."""
    rng = np.random.default_rng(seed)
    choose = random.Random(seed)
    running: dict[str, tuple[str, Task]] = {}
    end = next_goal = time.monotonic()
    end += seconds
    while time.monotonic() < end or running:
        executor.spin_once(timeout_sec=0.005)
        now = time.monotonic()
        if end > now >= next_goal:
            next_goal += GOAL_PERIOD_SEC
            idle = [arm for arm in arms if arm.namespace not in running]
            if idle:
                arm, kind = choose.choice(idle), choose.choice(list(KINDS))
                running[arm.namespace] = (kind, KINDS[kind](arm, rng))
        for namespace, (kind, task) in list(running.items()):
            try:
                next(task)
            except StopIteration as ended:
                del running[namespace]
                report.goals[kind] += 1
                if ended.value:
                    report.failures.append(f"{kind} on {namespace}: {ended.value}")


def ik_client(seed: int, seconds: float, results) -> None:
    """Client process: IK_RATE_HZ calls a second for ``seconds``, each answer checked by
    FK; puts (calls, problems)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    from scara_interfaces.srv import SolveIK

    context = Context()
    rclpy.init(context=context)
    node = rclpy.create_node(f"scara_soak_ik_{seed}", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    client = node.create_client(SolveIK, "/scara/solve_ik", qos_profile=KEEP_ALL)
    calls, problems = 0, []
    try:
        first = reachable_requests(1, 1_000_000 * (seed + 1) - 1)[
            0
        ]  # answered once: the reply path matched
        if call_service(executor, client, first, 30.0) is None:
            problems.append("/scara/solve_ik did not answer")
            return
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            second = time.monotonic() + 1.0
            requests = reachable_requests(IK_RATE_HZ, 1_000_000 * (seed + 1) + calls)
            problems += call_all(executor, client, requests)[1]
            calls += len(requests)
            time.sleep(max(0.0, second - time.monotonic()))
    except Exception as error:  # reported with the answers
        problems.append(f"IK client {seed} failed: {error!r}")
    finally:
        results.put((calls, problems))
        executor.shutdown()
        node.destroy_node()
        context.try_shutdown()


def sample_memory(pids: dict[str, int], report: SoakReport, stopped: threading.Event) -> None:
    """Each node's resident memory (MB) every SAMPLE_SEC until ``stopped``."""
    start = time.monotonic()
    while True:
        for name, pid in pids.items():
            sample = (time.monotonic() - start, resident_kib(pid) / 1024)
            report.memory.setdefault(name, []).append(sample)
        if stopped.wait(SAMPLE_SEC):
            return


def count_rates(listener, report: SoakReport, stopped: threading.Event) -> None:
    """A /joint_states window of the listener every RATE_EVERY_SEC until ``stopped``."""
    while not stopped.wait(RATE_EVERY_SEC - WINDOW_SEC):
        listener.stdin.write("count\n")
        listener.stdin.flush()
        assert listener.stdout.readline().strip() == "counting"
        report.rates.append(json.loads(listener.stdout.readline()))


def log_problems(output: str) -> list[str]:
    return [line for line in output.splitlines() if any(p in line for p in LOG_PROBLEMS)]


def soak(minutes: float, seed: int = 0) -> SoakReport:
    """Run the soak for ``minutes`` (see the module) and return what it measured."""
    names = [f"soak/arm{i}" for i in range(ARMS)]
    nodes = {
        "fleet": NodeProcess(
            "scara_fleet_simulator", "--ros-args", "-p", f"arms:=[{', '.join(names)}]"
        ),
        "ik": NodeProcess("scara_ik_service"),
        "jacobian": NodeProcess("scara_jacobian", "--ros-args", "-r", f"__ns:=/{names[0]}"),
    }
    report = SoakReport(minutes)
    ros = RosClient()  # isolate_dds: conftest's import
    quiet = rclpy.create_node("scara_soak_states", context=ros.context)  # never spun
    try:
        arms = [SoakArm(ros.node, quiet, f"/{name}") for name in names]
        for arm in arms:
            ready = arm.wait_for_servers(60.0)
            assert ready, f"{arm.namespace}'s actions are not there:\n{nodes['fleet'].log()}"
        heard = ros.spin_until(lambda: all(arm.latest() is not None for arm in arms), 20.0)
        assert heard, "no joint_states from some arm"
        pids = {name: process.process.pid for name, process in nodes.items()}
        with measuring(pids, names, report):
            work(ros.executor, arms, minutes * 60, report, seed)
    finally:
        quiet.destroy_node()
        ros.close()
        for name, process in nodes.items():
            status, output = process.stop()
            report.log_problems[name] = log_problems(output) + (
                [f"exited with status {status}"] if status else []
            )
    return report


def work(executor, arms: list[SoakArm], seconds: float, report: SoakReport, seed: int) -> None:
    """The goals (:func:`drive`) and the IK client processes, for ``seconds``."""
    spawn = multiprocessing.get_context("spawn")
    results = spawn.Queue()
    clients = [
        spawn.Process(target=ik_client, args=(seed + k, seconds, results))
        for k in range(IK_CLIENTS)
    ]
    for client in clients:
        client.start()
    try:
        drive(executor, arms, seconds, report, seed)
        for _ in clients:
            calls, problems = results.get(timeout=120)
            report.ik_answers += calls - len(problems)
            report.ik_problems += problems
    finally:
        for client in clients:
            client.join(timeout=30)


@contextmanager
def measuring(pids: dict[str, int], names: list[str], report: SoakReport) -> Iterator[None]:
    """Sample the memory of ``pids`` and the /joint_states rates of ``names`` meanwhile."""
    listener = start_listener([f"/{name}" for name in names], -1.0)
    assert listener.stdout.readline().strip() == "heard"
    stopped = threading.Event()
    threads = [
        threading.Thread(target=sample_memory, args=(pids, report, stopped)),
        threading.Thread(target=count_rates, args=(listener, report, stopped)),
    ]
    for thread in threads:
        thread.start()
    try:
        yield
    finally:
        stopped.set()
        for thread in threads:
            thread.join(timeout=30)
        listener.stdin.close()  # its last window
        listener.wait(timeout=30)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    report = soak(args.minutes, args.seed)
    report.print_summary()
    problems = report.problems(max_slope=MAX_SLOPE_MB_PER_HOUR, min_rate=0.95 * RATE_HZ)
    print(f"problems: {len(problems)}", *problems[:20], sep="\n  ")
    sys.exit(1 if problems else 0)


if __name__ == "__main__":
    main()
