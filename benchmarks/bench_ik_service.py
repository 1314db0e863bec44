"""IK service round trip against two transport floors, client and servers in other processes.

Prints p50 and p99 of `scara/solve_ik` (the real node), of a SolveIK server that returns a
fixed solution, and of a std_srvs/Trigger server, all measured in this run in interleaved
rounds, and the ratios. Target: IK p50 and p99 at most 1.15 times the fixed-answer ones.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import rclpy
from rclpy.executors import SingleThreadedExecutor
from std_srvs.srv import Trigger

from scara_interfaces.srv import SolveIK
from scara_ros.client import call_service, spin_until_done
from scara_ros.core.arm.kinematics import forward
from scara_ros.core.arm.model import load_model
from scara_ros.dds import isolate_dds

HERE = Path(__file__).resolve().parent
ROUNDS, CALLS_PER_ROUND, WARMUP = 60, 50, 200  # fine interleaving spreads noise bursts evenly
TARGET = 1.15


def ik_requests(count: int) -> list[SolveIK.Request]:
    """Reachable targets, so the real node solves (not refuses) every request."""
    model = load_model()
    q = np.random.default_rng(1).uniform(model.lower, model.upper, size=(count, 4))
    positions, yaws = forward(model, q)
    requests = []
    for (x, y, z), yaw in zip(positions, yaws, strict=True):
        request = SolveIK.Request(yaw=float(yaw))
        request.position.x, request.position.y, request.position.z = x, y, z
        requests.append(request)
    return requests


def round_trips(executor, client, requests) -> list[float]:
    """Seconds per call, one call in flight at a time."""
    times = []
    for request in requests:
        start = time.perf_counter()
        if not spin_until_done(executor, client.call_async(request), timeout_sec=5.0):
            raise RuntimeError(f"{client.srv_name} did not answer")
        times.append(time.perf_counter() - start)
    return times


def main() -> None:
    isolate_dds()
    servers = [
        subprocess.Popen([str(Path(sys.executable).parent / "scara_ik_service")]),
        subprocess.Popen([sys.executable, str(HERE / "baseline_servers.py"), "fixed"]),
        subprocess.Popen([sys.executable, str(HERE / "baseline_servers.py"), "trigger"]),
    ]
    rclpy.init()
    node = rclpy.create_node("bench_ik_client")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        ik = ik_requests(ROUNDS * CALLS_PER_ROUND)
        trigger = [Trigger.Request()] * len(ik)
        cases = {
            "solve_ik": (node.create_client(SolveIK, "scara/solve_ik"), ik),
            "fixed_ik": (node.create_client(SolveIK, "bench/fixed_ik"), ik),
            "trigger": (node.create_client(Trigger, "bench/trigger"), trigger),
        }
        for client, requests in cases.values():
            if not client.wait_for_service(timeout_sec=20.0):
                raise RuntimeError(f"{client.srv_name} is not available")
            if call_service(executor, client, requests[0], timeout_sec=10.0) is None:
                raise RuntimeError(f"{client.srv_name} did not answer")
            round_trips(executor, client, requests[:WARMUP])
        samples = {name: [] for name in cases}
        for start in range(0, len(ik), CALLS_PER_ROUND):
            for name, (client, requests) in cases.items():
                batch = requests[start : start + CALLS_PER_ROUND]
                samples[name] += round_trips(executor, client, batch)
        report(samples)
    finally:
        for server in servers:
            server.send_signal(signal.SIGINT)
        for server in servers:
            try:
                server.wait(timeout=10)
            except subprocess.TimeoutExpired:
                server.kill()
        node.destroy_node()
        rclpy.try_shutdown()


def report(samples: dict[str, list[float]]) -> None:
    stats = {name: np.percentile(np.array(t) * 1e6, [50, 99]) for name, t in samples.items()}
    print(f"{'server':10} {'calls':>6} {'p50 us':>8} {'p99 us':>8}")
    for name, (p50, p99) in stats.items():
        print(f"{name:10} {len(samples[name]):6d} {p50:8.1f} {p99:8.1f}")
    for baseline in ("fixed_ik", "trigger"):
        ratio = stats["solve_ik"] / stats[baseline]
        print(f"solve_ik / {baseline}: p50 {ratio[0]:.3f}, p99 {ratio[1]:.3f}")
    ratio = stats["solve_ik"] / stats["fixed_ik"]
    verdict = "meets" if (ratio <= TARGET).all() else "MISSES"
    print(f"{verdict} the target: solve_ik at most {TARGET} x the fixed-answer round trip")


if __name__ == "__main__":
    main()
