"""Many single-arm simulator processes on one machine, each at 100 Hz, and one idle arm's cost.

For 1, 8, 16 and 32 ``scara_joint_simulator`` processes (namespaces /arm0, /arm1, ...), all
holding still: the /joint_states rate each arm keeps at a subscriber in another process
(one listener process per 8 arms, raw messages, so that no single Python executor is what
limits the count), the real-time factor each reports on its status, and the CPU seconds
each spends per simulated second (from /proc). Target (issue 10): at 32 arms every arm
keeps 90 % of its rate or reports a real-time factor below 1 that accounts for the gap; none
collapses. The cost of
one idle arm is the 1-process figure (target: at most a third of 0.08 CPU s per s).
"""

from __future__ import annotations

import contextlib
import json
import os
import queue
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Sequence
from pathlib import Path

import rclpy
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from scara_ros.client import spin_for
from scara_ros.dds import LATCHED, isolate_dds

SIMULATOR = str(Path(sys.executable).parent / "scara_joint_simulator")
COUNTS = (1, 8, 16, 32)
RATE_HZ, WINDOW_SEC = 100.0, 10.0
ARMS_PER_LISTENER = 8
SETTLE_SEC = 3.0  # s a listener waits, once it hears every arm, before counting
SWEEP_SEC, QUEUE_DEPTH = 0.01, 100  # a listener takes its messages every 10 ms
TICKS_PER_SEC = os.sysconf("SC_CLK_TCK")


def cpu_seconds(pid: int) -> float:
    """User and system CPU time (s) of process ``pid`` so far."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICKS_PER_SEC


class Arm:
    """One namespaced simulator: its process and last status."""

    def __init__(self, node, index: int) -> None:
        self.namespace = f"/arm{index}"
        self.process = subprocess.Popen(
            [SIMULATOR, "--ros-args", "-r", f"__ns:={self.namespace}"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        self.status = None
        node.create_subscription(
            DiagnosticStatus, f"{self.namespace}/scara/simulator_status", self.report, LATCHED
        )

    def report(self, status: DiagnosticStatus) -> None:
        self.status = status

    def real_time_factor(self) -> float:
        values = {item.key: item.value for item in self.status.values} if self.status else {}
        return float(values.get("real_time_factor", "nan"))

    def stop(self) -> None:
        stop(self.process)


def stop(process: subprocess.Popen) -> None:
    process.send_signal(signal.SIGINT)
    try:
        process.wait(timeout=15)
    except subprocess.TimeoutExpired:
        process.kill()


def start_listener(
    namespaces: list[str],
    settle: float = SETTLE_SEC,
    best_effort: bool = False,
    prefix: Sequence[str] = (),
    env: dict[str, str] | None = None,
) -> subprocess.Popen:
    """A listener process for ``namespaces`` (reliable subscriptions, or best effort as
    robot_state_publisher's and the Jacobian node's) that starts counting ``settle`` s
    after it has heard from each, or, with a negative ``settle``, says 'heard' then and
    counts a window for each line that comes on its stdin, until it ends. ``prefix`` runs
    it elsewhere (a host of test/netns.py), with the environment ``env``."""
    reliability = ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE
    listener = [sys.executable, __file__, "--listen", str(settle), reliability.name]
    return subprocess.Popen(
        [*prefix, *listener, *namespaces],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        env=env,
    )


def listen(settle: float, reliability: ReliabilityPolicy, namespaces: list[str]) -> None:
    """Count raw /joint_states messages of ``namespaces``; print 'counting' when the window
    starts and, at its end, the rate of each (JSON).

    Every SWEEP_SEC the listener takes whatever each subscription holds (a queue of
    QUEUE_DEPTH, more than a sweep's messages): an executor would rebuild its wait set of
    every subscription for each message (160 us per message at 100 arms, most of a core)."""
    rclpy.init()
    node = rclpy.create_node("bench_listener")
    qos = QoSProfile(depth=QUEUE_DEPTH, reliability=reliability)
    subscriptions = {
        namespace: node.create_subscription(
            JointState, f"{namespace}/joint_states", lambda _: None, qos, raw=True
        )
        for namespace in namespaces
    }
    counts = dict.fromkeys(namespaces, 0)

    def sweep_for(seconds: float, until=lambda: False) -> None:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline and not until():
            for namespace, subscription in subscriptions.items():
                with subscription.handle:
                    while subscription.handle.take_message(JointState, True) is not None:
                        counts[namespace] += 1
            time.sleep(SWEEP_SEC)

    def count_window() -> None:
        counts.update(dict.fromkeys(namespaces, 0))
        print("counting", flush=True)
        start = time.monotonic()
        sweep_for(WINDOW_SEC)
        elapsed = time.monotonic() - start
        print(json.dumps({name: count / elapsed for name, count in counts.items()}), flush=True)

    sweep_for(60.0, until=lambda: all(counts.values()))
    if settle >= 0.0:
        sweep_for(settle)  # discovery and start-up settle
        count_window()
        return
    print("heard", flush=True)
    lines: queue.Queue[str] = queue.Queue()
    threading.Thread(target=read_lines, args=(lines,), daemon=True).start()
    while True:  # one window for each line, until stdin ends
        sweep_for(float("inf"), until=lambda: not lines.empty())
        if not lines.get():
            return
        count_window()


def read_lines(lines: queue.Queue[str]) -> None:
    """Put each line of stdin on ``lines``, then '' at its end."""
    for line in sys.stdin:
        lines.put(line)
    lines.put("")


def measure(executor, node, count: int) -> None:
    arms = [Arm(node, index) for index in range(count)]
    names = [arm.namespace for arm in arms]
    groups = [names[k : k + ARMS_PER_LISTENER] for k in range(0, count, ARMS_PER_LISTENER)]
    listeners = [start_listener(group) for group in groups]
    try:
        for listener in listeners:
            assert listener.stdout.readline().strip() == "counting"
        cpu0 = [cpu_seconds(arm.process.pid) for arm in arms]
        start = time.monotonic()
        spin_for(executor, WINDOW_SEC)
        elapsed = time.monotonic() - start
        cpu = [(cpu_seconds(a.process.pid) - c) / elapsed for a, c in zip(arms, cpu0, strict=True)]
        rate_of = {}
        for listener in listeners:
            rate_of.update(json.loads(listener.stdout.readline()))
        rates = [rate_of[name] for name in names]
        factors = [arm.real_time_factor() for arm in arms]
        explained = all(
            rate >= 0.9 * RATE_HZ or factor * RATE_HZ <= rate * 1.1
            for rate, factor in zip(rates, factors, strict=True)
        )
        print(
            f"{count:3d} processes: rate min {min(rates):6.1f} Hz, mean"
            f" {sum(rates) / count:6.1f} Hz; reported real-time factor min {min(factors):.2f};"
            f" CPU per arm {sum(cpu) / count:.3f} s/s; every gap explained: {explained}",
            flush=True,
        )
    finally:
        for process in [arm.process for arm in arms] + listeners:
            stop(process)


def main() -> None:
    if sys.argv[1:2] == ["--listen"]:
        with contextlib.suppress(KeyboardInterrupt):  # stop() between windows
            listen(float(sys.argv[2]), ReliabilityPolicy[sys.argv[3]], sys.argv[4:])
        return
    isolate_dds()
    rclpy.init()
    node = rclpy.create_node("bench_many_simulators")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        for count in COUNTS:
            measure(executor, node, count)
            time.sleep(2.0)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
