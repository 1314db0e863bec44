"""Goal acceptance to first motion, and tracking, of MoveJoints against FollowJointTrajectory.

The simulator publishes at 1 kHz in real time; a client in this process sends goals from
rest, alternating between the two interfaces, and for each measures the wall time from the
accepted goal response to the first joint state that differs from the start. The
FollowJointTrajectory goals are MoveIt-like trajectories (points 20 ms apart with positions,
velocities and accelerations) to the same targets. Printed: p50, p99 and max latency per
interface, next to the publishing period (the resolution of the measurement), and the
largest tracking error each saw (MoveJoints' max_tracking_error; the trajectory
controller's feedback error at 20 Hz).
"""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import rclpy
from builtin_interfaces.msg import Duration
from control_msgs.action import FollowJointTrajectory
from rclpy.action import ActionClient
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from scara_interfaces.action import MoveJoints
from scara_ros.client import spin_for, spin_until_done
from scara_ros.core.arm.model import JOINT_NAMES
from scara_ros.dds import isolate_dds

RATE_HZ, GOALS = 1000.0, 30
START = np.array([0.0, 0.5, 0.0, 0.0])  # the initial positions of config/simulator.yaml
TARGETS = ([0.4, 0.9, 0.1, -0.3], [-0.4, 0.3, 0.05, 0.6])
PERIOD, DURATION = 0.02, 1.5  # s: MoveIt-like point spacing, and the trajectory's length


class FirstMotion:
    """Wall time of the first joint state whose position differs from the reference one."""

    def __init__(self, node) -> None:
        self.start: np.ndarray | None = None
        self.moved_at: float | None = None
        self.latest: np.ndarray | None = None
        node.create_subscription(JointState, "joint_states", self.receive, 100)

    def arm(self) -> None:
        self.start, self.moved_at = self.latest, None

    def receive(self, msg: JointState) -> None:
        self.latest = np.array(msg.position)
        waiting = self.start is not None and self.moved_at is None
        if waiting and np.abs(self.latest - self.start).max() > 1e-9:
            self.moved_at = time.monotonic()


def main() -> None:
    isolate_dds()
    simulator = Path(sys.executable).parent / "scara_joint_simulator"
    process = subprocess.Popen([str(simulator), "--ros-args", "-p", f"publish_rate:={RATE_HZ}"])
    rclpy.init()
    node = rclpy.create_node("bench_motion_client")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        results = measure(node, executor)
    finally:
        process.send_signal(signal.SIGINT)
        process.wait(timeout=10)
        node.destroy_node()
        rclpy.try_shutdown()
    print(
        f"goal accepted -> first motion on /joint_states (publishing period {1e3 / RATE_HZ} ms):"
    )
    for name, (latencies, errors) in results.items():
        p50, p99 = np.percentile(latencies, [50, 99])
        print(
            f"{name:22} {len(latencies)} goals: p50 {p50:.2f} ms, p99 {p99:.2f} ms,"
            f" max {max(latencies):.2f} ms; largest tracking error {max(errors):.2e} rad or m"
        )
    (move, _), (follow, _) = results.values()
    ratio = np.percentile(follow, 50) / np.percentile(move, 50)
    print(f"FollowJointTrajectory / MoveJoints p50 latency: {ratio:.2f}")


def moveit_like(target: list[float]) -> JointTrajectory:
    """Points every PERIOD s of a cosine blend from START to ``target`` over DURATION s."""
    msg = JointTrajectory(joint_names=list(JOINT_NAMES))
    delta = np.array(target) - START
    for t in np.arange(PERIOD, DURATION + PERIOD / 2, PERIOD):
        phase, rate = np.pi * t / DURATION, np.pi / DURATION
        point = JointTrajectoryPoint(
            positions=(START + delta * (1 - np.cos(phase)) / 2).tolist(),
            velocities=(delta * rate * np.sin(phase) / 2).tolist(),
            accelerations=(delta * rate**2 * np.cos(phase) / 2).tolist(),
        )
        point.time_from_start = Duration(sec=int(t), nanosec=round(t % 1 * 1e9))
        msg.points.append(point)
    return msg


def measure(node, executor) -> dict[str, tuple[list[float], list[float]]]:
    """Latencies (ms) and largest tracking errors per goal, for each interface."""
    move = ActionClient(node, MoveJoints, "scara/move_joints")
    follow = ActionClient(
        node, FollowJointTrajectory, "scara_arm_controller/follow_joint_trajectory"
    )
    reset = node.create_client(Trigger, "scara/reset")
    ready = all(c.wait_for_server(timeout_sec=20) for c in (move, follow))
    if not (ready and reset.wait_for_service(timeout_sec=20)):
        raise RuntimeError("scara_joint_simulator is not available")
    motion = FirstMotion(node)
    results = {"MoveJoints": ([], []), "FollowJointTrajectory": ([], [])}
    for index in range(2 * GOALS):
        target = TARGETS[index // 2 % 2]
        errors: list[float] = []
        if index % 2 == 0:
            name, client = "MoveJoints", move
            goal, feedback = MoveJoints.Goal(positions=target), None
        else:
            name, client = "FollowJointTrajectory", follow
            goal = FollowJointTrajectory.Goal(trajectory=moveit_like(target))

            def feedback(message, errors=errors):
                errors.append(float(np.abs(message.feedback.error.positions).max()))

        spin_until_done(executor, reset.call_async(Trigger.Request()), 5.0)
        spin_for(executor, 0.2)
        motion.arm()
        future = client.send_goal_async(goal, feedback_callback=feedback)
        spin_until_done(executor, future, 5.0)
        accepted_at = time.monotonic()
        if not future.result().accepted:
            raise RuntimeError("goal rejected")
        deadline = accepted_at + 2.0
        while motion.moved_at is None and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.001)
        if motion.moved_at is None:
            raise RuntimeError("no motion within 2 s")
        result = future.result().get_result_async()
        spin_until_done(executor, result, 10.0)
        if name == "MoveJoints":
            errors.append(result.result().result.max_tracking_error)
        results[name][0].append((motion.moved_at - accepted_at) * 1e3)
        results[name][1].append(max(errors))
    return results


if __name__ == "__main__":
    main()
