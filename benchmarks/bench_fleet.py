"""A fleet of arms in one scara_fleet_simulator process, against one process per arm.

For fleets of 10 to 100 arms, idle or with 10 moving (1 kHz physics,
100 Hz joint_states each): the rate of every arm's /joint_states at subscribers in other
processes (one listener process per 100 arms, raw messages), moves running back and forth,
and the fleet's CPU seconds per second per arm; then the same for one idle single-arm
simulator process, the baseline of the ratio. The listeners subscribe reliably (rclpy's
default); the idle 100 and the single process are measured again with best-effort
subscriptions, as robot_state_publisher and the Jacobian node subscribe to joint states.
Targets (issue 13): at 100 arms every arm at least 95 % of its rate; CPU per idle arm at
most a tenth of one single-arm process.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import rclpy
from bench_many_simulators import cpu_seconds, start_listener, stop
from rclpy.action import ActionClient
from rclpy.executors import SingleThreadedExecutor

from scara_interfaces.action import MoveJoints
from scara_ros.client import spin_for
from scara_ros.dds import isolate_dds

BIN = Path(sys.executable).parent
CASES = ((10, 10), (25, 0), (50, 0), (50, 10), (100, 0), (100, 10))  # (arms, moving)
IDLE_CASE = (100, 0)  # measured again with best-effort subscribers
QOS = {False: "", True: " (best-effort subscribers)"}
ARMS_PER_LISTENER = 100  # one listener: fewer processes compete for the 2 cores
RATE_HZ, WINDOW_SEC = 100.0, 10.0
# Participants that join keep the fleet's DDS threads busy for tens of seconds while the
# fleet's endpoints are sent to them: once the listeners hear every arm (the fleet is built),
# the window starts when the fleet's CPU use (s/s) in two DISCOVERY_POLL_SEC windows in a
# row differs by less than STEADY, or after DISCOVERY_MAX_SEC.
STEADY, DISCOVERY_POLL_SEC, DISCOVERY_MAX_SEC = 0.1, 3.0, 60.0
TARGETS = ([0.6, 1.1, 0.1, -0.5], [0.0, 0.5, 0.0, 0.0])  # back and forth


def fleet_process(names: list[str]) -> subprocess.Popen:
    arms = f"arms:=[{', '.join(names)}]"
    command = [str(BIN / "scara_fleet_simulator"), "--ros-args", "-p", arms]
    return subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


class Mover:
    """Keeps a move running on one arm, alternating between two targets, without waiting
    for its answers (all movers go on at once); counts moves and the seconds spent moving
    (goal accepted to result)."""

    def __init__(self, node, namespace: str) -> None:
        self.client = ActionClient(node, MoveJoints, f"{namespace}/scara/move_joints")
        self.sent = self.result = None
        self.count, self.moving_since, self.moving = 0, 0.0, 0.0

    def keep_moving(self) -> None:
        """Send the next goal once the last has ended; take up its acceptance."""
        if self.sent is not None and self.sent.done():
            if self.sent.result().accepted:
                self.result = self.sent.result().get_result_async()
                self.moving_since = time.monotonic()
                self.count += 1
            self.sent = None
        if self.sent is None and (self.result is None or self.result.done()):
            if self.result is not None:
                self.moving += time.monotonic() - self.moving_since
                self.result = None
            self.sent = self.client.send_goal_async(
                MoveJoints.Goal(positions=TARGETS[self.count % 2])
            )

    def start_window(self) -> None:
        self.count, self.moving_since, self.moving = 0, time.monotonic(), 0.0

    def moving_share(self, start: float, end: float) -> float:
        """The share of [start, end] (monotonic s) this arm spent moving."""
        running = end - max(self.moving_since, start) if self.result is not None else 0.0
        return (self.moving + running) / (end - start)


def measure_fleet(executor, node, size: int, moving: int, best_effort: bool = False) -> float:
    names = [f"fleet/arm{i}" for i in range(size)]
    namespaces = [f"/{name}" for name in names]
    fleet = fleet_process(names)
    groups = [namespaces[k : k + ARMS_PER_LISTENER] for k in range(0, size, ARMS_PER_LISTENER)]
    listeners = [start_listener(group, -1.0, best_effort) for group in groups]
    movers = [Mover(node, namespace) for namespace in namespaces[:moving]]
    try:
        for mover in movers:
            assert mover.client.wait_for_server(timeout_sec=60)
        for listener in listeners:
            assert listener.stdout.readline().strip() == "heard"
        settled = wait_for_discovery(executor, fleet.pid)
        for listener in listeners:
            listener.stdin.write("count\n")
            listener.stdin.flush()
            assert listener.stdout.readline().strip() == "counting"
        for mover in movers:
            mover.start_window()
        cpu0, start = cpu_seconds(fleet.pid), time.monotonic()
        while time.monotonic() - start < WINDOW_SEC:
            for mover in movers:
                mover.keep_moving()
            spin_for(executor, 0.01)
        end = time.monotonic()
        cpu = (cpu_seconds(fleet.pid) - cpu0) / (end - start)
        shares = [mover.moving_share(start, end) for mover in movers]
        rates: dict[str, float] = {}
        for listener in listeners:
            rates.update(json.loads(listener.stdout.readline()))
        moves = sum(mover.count for mover in movers)
        share = f", moving {100 * min(shares):.0f}-{100 * max(shares):.0f} %" if movers else ""
        low = min(rates.values())
        print(
            f"fleet of {size:3d} arms{QOS[best_effort]} ({moving} moving, {moves} moves{share};"
            " CPU steady"
            f" {settled:.0f} s after every arm was heard): rate min {low:6.1f} Hz,"
            f" mean {sum(rates.values()) / size:6.1f} Hz (every arm >= 95 %:"
            f" {low >= 0.95 * RATE_HZ}); CPU {cpu:.3f} s/s, {cpu / size:.4f} s/s per arm",
            flush=True,
        )
        return cpu / size
    finally:
        for process in [fleet, *listeners]:
            stop(process)


def wait_for_discovery(executor, pid: int) -> float:
    """Spin until process ``pid``'s CPU use is steady (see STEADY); the seconds it took."""
    start, last = time.monotonic(), None
    while time.monotonic() - start < DISCOVERY_MAX_SEC:
        cpu0, window_start = cpu_seconds(pid), time.monotonic()
        spin_for(executor, DISCOVERY_POLL_SEC)
        use = (cpu_seconds(pid) - cpu0) / (time.monotonic() - window_start)
        if last is not None and abs(use - last) < STEADY * max(last, 0.05):
            break
        last = use
    return time.monotonic() - start


def measure_single(executor, best_effort: bool = False) -> float:
    process = subprocess.Popen(
        [str(BIN / "scara_joint_simulator"), "--ros-args", "-r", "__ns:=/single"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    listener = start_listener(["/single"], best_effort=best_effort)
    try:
        assert listener.stdout.readline().strip() == "counting"
        cpu0, start = cpu_seconds(process.pid), time.monotonic()
        spin_for(executor, WINDOW_SEC)
        cpu = (cpu_seconds(process.pid) - cpu0) / (time.monotonic() - start)
        listener.stdout.readline()
        print(f"one single-arm process{QOS[best_effort]}, idle: CPU {cpu:.4f} s/s", flush=True)
        return cpu
    finally:
        for each in (process, listener):
            stop(each)


def main() -> None:
    isolate_dds()
    rclpy.init()
    node = rclpy.create_node("bench_fleet")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        single = measure_single(executor)
        per_arm = {case: measure_fleet(executor, node, *case) for case in CASES}
        single_best_effort = measure_single(executor, best_effort=True)
        idle_best_effort = measure_fleet(executor, node, *IDLE_CASE, best_effort=True)
        for (size, moving), cost in per_arm.items():
            print(
                f"fleet of {size} arms, {moving} moving: CPU per arm {cost / single:.3f} x one"
                " single-arm process (target: <= 0.1 per idle arm)"
            )
        print(
            f"fleet of {IDLE_CASE[0]} arms, idle, best-effort subscribers: CPU per arm"
            f" {idle_best_effort / single_best_effort:.3f} x one single-arm process"
        )
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
