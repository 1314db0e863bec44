"""rclpy's executors side by side: rclpy.experimental.EventsExecutor against those in use.

Each node runs as its own process (``executor_node.py``), in a namespace per executor:

1. The IK service under SingleThreadedExecutor (what it uses) and EventsExecutor: p50 and p99
   round trip, one call in flight, in interleaved rounds; and throughput with 8 calls in
   flight at a time.
2. The joint simulator under PoolExecutor (what it uses) and EventsExecutor: CPU seconds
   per simulated second while idle with a subscriber, and whether a MoveJoints goal is
   answered and succeeds.

A server that does not answer within 10 s is reported as such. Adopt EventsExecutor only
where it is faster and answers everything (issue 10).
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import rclpy
from bench_ik_service import ik_requests, round_trips
from bench_many_simulators import cpu_seconds, stop
from rclpy.action import ActionClient
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import JointState

from scara_interfaces.action import MoveJoints
from scara_interfaces.srv import SolveIK
from scara_ros.client import spin_for, spin_until_done
from scara_ros.dds import isolate_dds

HERE = Path(__file__).resolve().parent
ROUNDS, CALLS_PER_ROUND, IN_FLIGHT = 20, 50, 8
ANSWER_SEC, WINDOW_SEC = 10.0, 10.0


def start(node: str, executor: str) -> subprocess.Popen:
    command = [sys.executable, str(HERE / "executor_node.py"), node, executor]
    return subprocess.Popen([*command, "--ros-args", "-r", f"__ns:=/{executor}"])


def answers(executor, client, request) -> bool:
    if not client.wait_for_service(timeout_sec=ANSWER_SEC):
        return False
    return spin_until_done(executor, client.call_async(request), timeout_sec=ANSWER_SEC)


def throughput(executor, client, requests) -> float:
    """Calls per second with IN_FLIGHT calls outstanding at a time."""
    begin = time.perf_counter()
    for first in range(0, len(requests), IN_FLIGHT):
        futures = [client.call_async(r) for r in requests[first : first + IN_FLIGHT]]
        for future in futures:
            if not spin_until_done(executor, future, timeout_sec=ANSWER_SEC):
                raise RuntimeError(f"{client.srv_name} stopped answering")
    return len(requests) / (time.perf_counter() - begin)


def bench_ik(executor, node) -> None:
    names = ("single", "events")
    servers = [start("ik", name) for name in names]
    try:
        requests = ik_requests(ROUNDS * CALLS_PER_ROUND)
        clients = {name: node.create_client(SolveIK, f"/{name}/scara/solve_ik") for name in names}
        live = {name: c for name, c in clients.items() if answers(executor, c, requests[0])}
        for name in set(names) - set(live):
            print(f"IK service, {name}: no answer within {ANSWER_SEC:g} s")
        samples = {name: [] for name in live}
        for first in range(0, len(requests), CALLS_PER_ROUND):
            for name, client in live.items():
                batch = requests[first : first + CALLS_PER_ROUND]
                samples[name] += round_trips(executor, client, batch)
        for name, client in live.items():
            p50, p99 = np.percentile(np.array(samples[name]) * 1e6, [50, 99])
            rate = throughput(executor, client, requests)
            print(f"IK service, {name}: p50 {p50:.0f} us, p99 {p99:.0f} us; {rate:.0f} calls/s")
    finally:
        for server in servers:
            stop(server)


def bench_simulator(executor, node) -> None:
    names = ("pool", "events")
    servers = dict(zip(names, (start("simulator", name) for name in names), strict=True))
    counts = dict.fromkeys(names, 0)
    for name in names:
        node.create_subscription(
            JointState,
            f"/{name}/joint_states",
            lambda _, n=name: counts.__setitem__(n, counts[n] + 1),
            100,
        )
    try:
        spin_for(executor, 5.0)  # start-up and discovery
        cpu0 = {name: cpu_seconds(p.pid) for name, p in servers.items()}
        begin = time.monotonic()
        spin_for(executor, WINDOW_SEC)
        elapsed = time.monotonic() - begin
        for name, process in servers.items():
            cost = (cpu_seconds(process.pid) - cpu0[name]) / elapsed
            goal = move(executor, node, name)
            print(f"simulator, {name}: idle {cost:.3f} CPU s per s; MoveJoints: {goal}")
    finally:
        for process in servers.values():
            stop(process)


def move(executor, node, name: str) -> str:
    client = ActionClient(node, MoveJoints, f"/{name}/scara/move_joints")
    if not client.wait_for_server(timeout_sec=ANSWER_SEC):
        return "no server"
    sent = client.send_goal_async(MoveJoints.Goal(positions=[0.3, 0.8, 0.05, 0.2]))
    if not spin_until_done(executor, sent, timeout_sec=ANSWER_SEC):
        return f"goal not answered within {ANSWER_SEC:g} s"
    result = sent.result().get_result_async()
    if not spin_until_done(executor, result, timeout_sec=ANSWER_SEC):
        return f"no result within {ANSWER_SEC:g} s"
    return "succeeded" if result.result().result.success else result.result().result.message


def main() -> None:
    isolate_dds()
    rclpy.init()
    node = rclpy.create_node("bench_executors")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        bench_ik(executor, node)
        bench_simulator(executor, node)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
