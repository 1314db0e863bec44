"""Load: eight client processes hammer `/scara/solve_ik` while the simulator publishes.

Each client calls as fast as it can with one request in flight, checks every answer against
the core FK, and reports its waits; meanwhile this process counts `/joint_states` and the
IK server's resident memory is read before and after the measured calls.
"""

from __future__ import annotations

import math
import multiprocessing
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import start_node
from rclpy.qos import HistoryPolicy, QoSProfile
from sensor_msgs.msg import JointState

from scara_interfaces.srv import SolveIK
from scara_ros.client import spin_until_done
from scara_ros.core.arm.kinematics import forward
from scara_ros.core.arm.model import load_model

pytestmark = pytest.mark.ros

MODEL = load_model()
CLIENTS = 8
WARM_UP_CALLS = 300
CALLS = 2000
MAX_WAIT_SEC = 2.0  # bound on any single round trip under load (seen: 0.6 s max)
MIN_RATE_FRACTION = 0.95  # of the configured /joint_states rate
PUBLISH_RATE_HZ = 100.0
MAX_MEMORY_GROWTH = 0.10  # of the server's resident memory after the warm-up
TOLERANCE_M = 1e-9
# Fast DDS sends every response to every client of a service and each client filters its own;
# with the default keep-last-10 history, a starved client loses its answer to the others'.
KEEP_ALL = QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=0)


@pytest.fixture(scope="module")
def ik_node():
    yield from start_node("scara_ik_service")


@pytest.fixture(scope="module", autouse=True)
def simulator():
    rate = f"publish_rate:={PUBLISH_RATE_HZ}"
    yield from start_node("scara_joint_simulator", "--ros-args", "-p", rate)


def reachable_requests(count: int, seed: int) -> list[SolveIK.Request]:
    """IK requests for the tool poses of random joint vectors within the limits."""
    q = np.random.default_rng(seed).uniform(MODEL.lower, MODEL.upper, size=(count, 4))
    positions, yaws = forward(MODEL, q)
    requests = []
    for position, yaw, q2 in zip(positions.tolist(), yaws.tolist(), q[:, 1], strict=True):
        request = SolveIK.Request(yaw=yaw, elbow="right" if q2 > 0 else "left")
        request.position.x, request.position.y, request.position.z = position
        requests.append(request)
    return requests


def answer_error(request: SolveIK.Request, response: SolveIK.Response | None) -> str:
    """'' if ``response`` solves ``request`` (core FK within TOLERANCE_M), else the problem."""
    if response is None:
        return "no answer"
    if not response.success:
        return f"refused: {response.message}"
    position, yaw = forward(MODEL, np.array(response.solution.position))
    p = request.position
    offset = float(np.max(np.abs(position - [p.x, p.y, p.z])))
    yaw_offset = abs(math.remainder(float(yaw) - request.yaw, 2 * math.pi))
    if offset > TOLERANCE_M or yaw_offset > TOLERANCE_M:
        return f"FK of the solution is {offset:.3g} m, {yaw_offset:.3g} rad off"
    return ""


def call_all(executor, client, requests) -> tuple[list[float], list[str]]:
    """Call ``client`` with each request in turn; the waits (s) and the problems found."""
    waits, problems = [], []
    for request in requests:
        start = time.monotonic()
        future = client.call_async(request)
        done = spin_until_done(executor, future, timeout_sec=10 * MAX_WAIT_SEC)
        waits.append(time.monotonic() - start)
        problem = answer_error(request, future.result() if done else None)
        if problem:
            problems.append(problem)
    return waits, problems


def hammer_ik(seed: int, ready, go, results) -> None:
    """Client process: warm up, wait for ``go``, make CALLS calls, put (waits, problems)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    context = Context()
    rclpy.init(context=context)
    node = rclpy.create_node(f"scara_load_client_{seed}", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    client = node.create_client(SolveIK, "/scara/solve_ik", qos_profile=KEEP_ALL)
    try:
        if not client.wait_for_service(timeout_sec=30):
            results.put(([], ["/scara/solve_ik is not available"]))
            return
        call_all(executor, client, reachable_requests(WARM_UP_CALLS, seed + 1000))
        ready.put(seed)
        go.wait(timeout=60)
        results.put(call_all(executor, client, reachable_requests(CALLS, seed)))
    finally:
        executor.shutdown()
        node.destroy_node()
        context.try_shutdown()


def resident_kib(pid: int) -> int:
    """VmRSS of process ``pid`` in KiB."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    raise AssertionError(f"no VmRSS for process {pid}")


def collect(ros_client, queue, count: int, timeout: float) -> list:
    """``count`` items from ``queue``, spinning ``ros_client`` meanwhile."""
    items: list = []

    def arrived() -> bool:
        while not queue.empty():
            items.append(queue.get())
        return len(items) == count

    assert ros_client.spin_until(arrived, timeout=timeout), f"{len(items)} of {count} arrived"
    return items


def test_ik_under_load_stays_correct_fast_and_lean(ros_client, ik_node):
    arrivals: list[float] = []
    ros_client.node.create_subscription(
        JointState, "/joint_states", lambda _: arrivals.append(time.monotonic()), 1000
    )
    spawn = multiprocessing.get_context("spawn")
    ready, results, go = spawn.Queue(), spawn.Queue(), spawn.Event()
    clients = [
        spawn.Process(target=hammer_ik, args=(seed, ready, go, results)) for seed in range(CLIENTS)
    ]
    for process in clients:
        process.start()
    try:
        collect(ros_client, ready, CLIENTS, timeout=60)
        memory_before = resident_kib(ik_node.process.pid)
        window_start = time.monotonic()
        go.set()
        outcomes = collect(ros_client, results, CLIENTS, timeout=120)
        window = time.monotonic() - window_start
        memory_after = resident_kib(ik_node.process.pid)
    finally:
        for process in clients:
            process.join(timeout=10)
            if process.is_alive():
                process.kill()
    waits = np.concatenate([w for w, _ in outcomes])
    problems = [p for _, found in outcomes for p in found]
    rate = sum(window_start <= t <= window_start + window for t in arrivals) / window
    growth = memory_after / memory_before - 1.0
    print(
        f"\n{len(waits)} calls in {window:.1f} s ({len(waits) / window:.0f}/s):"
        f" wait max {waits.max() * 1e3:.1f} ms, p99 {np.percentile(waits, 99) * 1e3:.2f} ms,"
        f" p50 {np.median(waits) * 1e3:.2f} ms; /joint_states {rate:.1f} Hz of"
        f" {PUBLISH_RATE_HZ:g}; IK server VmRSS {memory_before} -> {memory_after} KiB"
        f" ({growth:+.1%})"
    )
    assert not problems, f"{len(problems)} bad answers, first: {problems[:3]}"
    assert len(waits) == CLIENTS * CALLS
    assert waits.max() < MAX_WAIT_SEC
    assert rate >= MIN_RATE_FRACTION * PUBLISH_RATE_HZ
    assert growth < MAX_MEMORY_GROWTH
