"""Straight-line moves (scara/move_linear): planning time with the path check, the reference's
distance from the line, and the simulated tool's distance from it seen on /joint_states.

Run: ``python benchmarks/bench_linear.py [--goals N]``.

1. Planning: random rest states well inside the limits and targets up to 0.4 m (0.1 m in z)
   and a yaw in [-pi, pi] away; every goal is timed alone (perf_counter_ns) through
   ``plan_linear`` (the brake if moving, the dense path check, the profile and its time
   scaling), and the baseline, measured in the same run, plans the joint-space move
   ``plan_move`` between the same joint endpoints (the IK of the target on the start's elbow).
   Prints p50 and p99 (ms) of both, their ratios, and the share of lines refused.
2. The reference on the line: the largest distance (m) from the segment of the FK of every
   planned path sampled each millisecond (``sample_many``).
3. The joint simulator as a process at 200 Hz: a 0.5 m line at full speed, and the largest
   distance (m) from the line of the tool computed by FK from /joint_states, next to the
   result's own max_path_deviation (the physics thread's, at every published state).
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # measure this source tree

from scara_ros.core.arm.kinematics import forward, solve_ik
from scara_ros.core.motion.limits import load_motion_limits
from scara_ros.core.motion.linear_move import linear_goal, plan_linear
from scara_ros.core.motion.planner import plan_move
from scara_ros.core.sample import JointSample

SIMULATOR = str(Path(sys.executable).parent / "scara_joint_simulator")
RATE_HZ = 200.0
WARM_UP = 50


def random_goals(limits, count: int, rng: np.random.Generator) -> list[tuple]:
    """(start rest state, target point, yaw, joint target) for lines whose target has IK."""
    goals = []
    while len(goals) < count:
        q = np.array(
            [
                rng.uniform(-2.3, 2.3),
                rng.choice([-1, 1]) * rng.uniform(0.4, 2.3),
                rng.uniform(0.02, 0.28),
                rng.uniform(-4.0, 4.0),
            ]
        )
        point = forward(limits.model, q)[0] + rng.uniform([-0.4, -0.4, -0.1], [0.4, 0.4, 0.1])
        yaw = rng.uniform(-math.pi, math.pi)
        elbow = "right" if q[1] >= 0 else "left"
        solved = solve_ik(limits.model, point[None], yaw, elbow, seed=q[None])
        if solved.success[0]:
            goals.append((JointSample.at_rest(q), point, yaw, solved.q[0]))
    return goals


def milliseconds(call: Callable[..., object], arguments: list[tuple]) -> tuple[np.ndarray, list]:
    """Wall time (ms) of ``call(*args)`` for each tuple of ``arguments`` after a warm-up, and
    the results."""
    for args in arguments[:WARM_UP]:
        call(*args)
    times, results = np.empty(len(arguments)), []
    for i, args in enumerate(arguments):
        start = time.perf_counter_ns()
        results.append(call(*args))
        times[i] = time.perf_counter_ns() - start
    return times / 1e6, results


def segment_distance(start: np.ndarray, end: np.ndarray, points: np.ndarray) -> np.ndarray:
    length = np.linalg.norm(end - start)
    if length == 0.0:
        return np.linalg.norm(points - start, axis=-1)
    axis = (end - start) / length
    along = np.clip((points - start) @ axis, 0.0, length)
    return np.linalg.norm(points - start - along[:, None] * axis, axis=-1)


def planning(limits, count: int) -> list:
    goals = random_goals(limits, count, np.random.default_rng(2026))
    lines = [(limits, start, linear_goal(point, yaw, 1.0)) for start, point, yaw, _ in goals]
    joints = [(limits, start, target) for start, _, _, target in goals]
    line_ms, results = milliseconds(plan_linear, lines)
    joint_ms, _ = milliseconds(plan_move, joints)
    p50, p99 = np.percentile(line_ms, [50, 99])
    b50, b99 = np.percentile(joint_ms, [50, 99])
    refused = sum(not result.success for result in results) / len(results)
    print(f"1. planning {count} goals (load average {os.getloadavg()[0]:.2f})")
    print(f"   plan_linear p50 {p50:.3f} ms  p99 {p99:.3f} ms (with the path check)")
    print(f"   plan_move   p50 {b50:.3f} ms  p99 {b99:.3f} ms (joint space, same endpoints)")
    print(f"   ratios p50 {p50 / b50:.0f}  p99 {p99 / b99:.0f}; lines refused {refused:.0%}")
    return [
        (result.plan, goal) for result, goal in zip(results, goals, strict=True) if result.success
    ]


def on_the_line(limits, planned: list) -> None:
    worst = 0.0
    for path, (start, point, _, _) in planned:
        samples = path.sample_many(np.arange(0.0, path.duration + 1e-3, 1e-3))
        start_point = forward(limits.model, start.position)[0]
        points = forward(limits.model, samples.position)[0]
        worst = max(worst, float(segment_distance(start_point, point, points).max()))
    print(f"2. reference on the line: largest distance {worst:.2e} m over {len(planned)} paths")


def simulated_line(limits) -> None:
    import rclpy
    from geometry_msgs.msg import Point
    from rclpy.action import ActionClient
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState

    from scara_interfaces.action import MoveLinear
    from scara_ros.client import spin_for, spin_until_done
    from scara_ros.dds import isolate_dds

    isolate_dds()
    rclpy.init()
    node = rclpy.create_node("bench_linear_client")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    states: list[JointState] = []
    node.create_subscription(JointState, "joint_states", states.append, 4000)
    process = subprocess.Popen(
        [SIMULATOR, "--ros-args", "-p", f"publish_rate:={RATE_HZ}"], stdout=subprocess.DEVNULL
    )
    try:
        client = ActionClient(node, MoveLinear, "scara/move_linear")
        if not client.wait_for_server(timeout_sec=20.0):
            raise RuntimeError("no scara/move_linear")
        spin_for(executor, 0.5)
        start = forward(limits.model, np.array(states[-1].position))[0]
        end = start + 0.5 * np.array([-0.6, 0.8, 0.0])
        goal = MoveLinear.Goal(position=Point(x=end[0], y=end[1], z=end[2]), yaw=0.8)
        states.clear()
        sent = client.send_goal_async(goal)
        if not spin_until_done(executor, sent, 10.0) or not sent.result().accepted:
            raise RuntimeError("the line was not accepted")
        result = sent.result().get_result_async()
        spin_until_done(executor, result, 20.0)
        spin_for(executor, 0.2)
        line = result.result().result
        points = forward(limits.model, np.array([m.position for m in states]))[0]
        seen = float(segment_distance(start, end, points).max())
        print(f"3. a 0.5 m line at full speed on the simulator ({len(states)} joint states)")
        print(f"   from /joint_states by FK: largest distance from the line {seen * 1e3:.4f} mm")
        print(
            f"   result: max_path_deviation {line.max_path_deviation * 1e3:.4f} mm, pose error"
            f" {line.position_error * 1e3:.5f} mm, yaw error {line.yaw_error:.2e} rad"
        )
    finally:
        process.send_signal(signal.SIGINT)
        process.wait(timeout=10)
        node.destroy_node()
        rclpy.try_shutdown()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--goals", type=int, default=500, help="random goals to plan")
    args = parser.parse_args()
    limits = load_motion_limits()
    on_the_line(limits, planning(limits, args.goals))
    simulated_line(limits)


if __name__ == "__main__":
    main()
