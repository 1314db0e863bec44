"""SIGTERM right after a burst of calls: does every node stop, and how fast?

Each cycle starts ``scara_ik_service``, lets CLIENTS client processes make CALLS
``scara/solve_ik`` calls each, sends SIGTERM as soon as they have finished and times the
exit. Prints the cycles, how many exited with status 0 within LIMIT_SEC, the distribution of
exit times, and every other outcome. Target: all of them. ``--cycles N`` (default 100).
"""

from __future__ import annotations

import argparse
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from scara_ros.dds import isolate_dds

BIN = Path(sys.executable).parent
CLIENTS, CALLS, LIMIT_SEC = 4, 200, 3.0
CLIENT = f"""
import rclpy
from rclpy.executors import SingleThreadedExecutor
from scara_interfaces.srv import SolveIK
from scara_ros.client import call_service, wait_until
rclpy.init()
node = rclpy.create_node("stop_bench_client")
executor = SingleThreadedExecutor()
executor.add_node(node)
client = node.create_client(SolveIK, "scara/solve_ik")
assert wait_until(client.service_is_ready, 20.0), "no scara/solve_ik"
request = SolveIK.Request()
request.position.x, request.position.z = 0.5, 0.1
for _ in range({CALLS}):
    assert call_service(executor, client, request, 5.0) is not None, "no answer"
"""


def cycle() -> tuple[float | None, int | None, str]:
    """One cycle: the exit time (s, None if still running at LIMIT_SEC), status, output."""
    service = subprocess.Popen(
        [str(BIN / "scara_ik_service")],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    clients = [subprocess.Popen([sys.executable, "-c", CLIENT]) for _ in range(CLIENTS)]
    failed = [client.wait() for client in clients]
    start = time.monotonic()
    service.send_signal(signal.SIGTERM)
    try:
        status = service.wait(timeout=LIMIT_SEC)
        elapsed = time.monotonic() - start
    except subprocess.TimeoutExpired:
        service.kill()
        status, elapsed = None, None
    output = service.communicate()[0]
    if any(failed):
        output += f"\n(a client failed: {failed})"
    return elapsed, status, output


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--cycles", type=int, default=100)
    cycles = parser.parse_args().cycles
    isolate_dds()
    times, others = [], []
    for index in range(cycles):
        elapsed, status, output = cycle()
        if elapsed is not None and status == 0:
            times.append(elapsed)
        else:
            others.append(f"cycle {index}: status {status}, time {elapsed}\n{output[-2000:]}")
            print(others[-1], flush=True)
    print(f"{cycles} cycles: {len(times)} exited 0 within {LIMIT_SEC:g} s")
    if times:
        quantiles = np.percentile(times, [0, 50, 90, 99, 100])
        names = ("min", "p50", "p90", "p99", "max")
        print("exit time s:", *(f"{k} {v:.3f}" for k, v in zip(names, quantiles, strict=True)))
    sys.exit(1 if others else 0)


if __name__ == "__main__":
    main()
