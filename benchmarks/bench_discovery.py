"""A fleet of 100 arms heard from three other hosts: multicast discovery against a server.

Four hosts made of network namespaces (test/netns.py; needs root): a scara_fleet_simulator
of 100 idle arms on host 1, one listener on each of hosts 2 to 4 subscribing (reliably) to
every arm's /joint_states (bench_many_simulators' listener). Once the fleet runs, the
three listeners start together. Measured for each way of discovery: the seconds until every
listener has heard every arm, and the fleet's CPU (process CPU seconds per wall second)
alone before they come (from ALONE_SEC after its start), while they join (until every arm
is heard), over the SETTLE_SEC after, and in a WINDOW_SEC window where each listener counts
its arms' rates. First multicast discovery (Fast DDS's simple discovery, the default), then
the wheel's fast-discovery-server on host 1 with multicast blocked on every host and every
participant pointed at it (ROS_DISCOVERY_SERVER); its own CPU is printed too. Then the
server's figures as ratios to multicast's of the same run (``--rounds N``: N such pairs, the
order alternating). The 2-core machine runs the
fleet, the three listeners (about a third of a core each) and the server: the rates the
listeners count bound what the fleet sends, so compare CPU only where they agree.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

from bench_many_simulators import cpu_seconds, start_listener, stop

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))
from netns import Host, network

ARMS, LISTENERS = 100, 3
NAMESPACES = [f"/fleet/arm{i}" for i in range(ARMS)]
START_UP, SETTLE_SEC, WINDOW_SEC, ALONE_SEC = 300.0, 15.0, 10.0, 5.0
PORT = 11811
HEARD_WITHIN = 60.0  # s: a listener says 'heard' by then even if some arm is unheard


class CpuMeter:
    """CPU seconds per wall second of a process since the last reading."""

    def __init__(self, pid: int) -> None:
        self.pid, self.cpu, self.wall = pid, cpu_seconds(pid), time.monotonic()

    def read(self) -> float:
        cpu, wall = cpu_seconds(self.pid), time.monotonic()
        use = (cpu - self.cpu) / (wall - self.wall)
        self.cpu, self.wall = cpu, wall
        return use


def measure(hosts: list[Host], server: bool) -> dict[str, float]:
    """Run the fleet and the listeners with one way of discovery; its figures."""
    fleet_host, listener_hosts = hosts[0], hosts[1:]
    env = {"ROS_DISCOVERY_SERVER": f"{fleet_host.address}:{PORT}"} if server else {}
    started = []
    if server:
        arguments = ("-i", "0", "-l", fleet_host.address, "-p", str(PORT))
        started.append(fleet_host.start("fast-discovery-server", *arguments))
        started[0].wait_for("Server is running")
    arms = f"arms:=[{', '.join(name[1:] for name in NAMESPACES)}]"
    fleet = fleet_host.start("scara_fleet_simulator", "--ros-args", "-p", arms, **env)
    started.append(fleet)
    listeners = []
    try:
        fleet.wait_for(f"simulating {ARMS} arms", timeout=START_UP)
        time.sleep(ALONE_SEC)  # its own endpoints reach the server
        meters = [CpuMeter(node.process.pid) for node in started]
        time.sleep(ALONE_SEC)
        figures = {"alone": meters[-1].read()}
        joined = time.monotonic()
        listeners = [
            start_listener(NAMESPACES, -1.0, prefix=host.prefix, env=host.env(**env))
            for host in listener_hosts
        ]
        for listener in listeners:
            assert listener.stdout.readline().strip() == "heard"
        figures["heard"] = time.monotonic() - joined
        figures["joining"] = meters[-1].read()
        time.sleep(SETTLE_SEC)
        figures["settling"] = meters[-1].read()
        for listener in listeners:
            listener.stdin.write("count\n")
            listener.stdin.flush()
            assert listener.stdout.readline().strip() == "counting"
        rates = [json.loads(listener.stdout.readline()) for listener in listeners]
        figures["steady"] = meters[-1].read()
        figures["rate"] = min(min(each.values()) for each in rates)
        figures["mean"] = sum(sum(each.values()) for each in rates) / (ARMS * LISTENERS)
        figures["unheard"] = sum(rate == 0.0 for each in rates for rate in each.values())
        if server:
            figures["server"] = meters[0].read()
        return figures
    finally:
        for listener in listeners:
            stop(listener)
        for node in reversed(started):
            node.stop(timeout=30)


def report(name: str, figures: dict[str, float]) -> None:
    capped = " (a listener gave up: some arm unheard)" if figures["unheard"] else ""
    server = f"; the server {figures['server']:.3f} CPU s/s" if "server" in figures else ""
    print(
        f"{name}: every listener heard every arm {figures['heard']:.1f} s after they"
        f" started{capped}; fleet CPU s/s: alone {figures['alone']:.3f}, while they joined"
        f" {figures['joining']:.3f}, the {SETTLE_SEC:g} s after {figures['settling']:.3f},"
        f" steady {figures['steady']:.3f}; arms at the listeners: slowest"
        f" {figures['rate']:.1f} Hz, mean {figures['mean']:.1f} Hz{server}",
        flush=True,
    )


def run(hosts: list[Host], server: bool) -> dict[str, float]:
    for host in hosts:
        host.clear_rules()
        if server:
            host.block_multicast()
    figures = measure(hosts, server)
    report("discovery server, multicast blocked" if server else "multicast discovery", figures)
    return figures


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=1, help="pairs of runs, order alternating")
    rounds = parser.parse_args().rounds
    if os.geteuid() != 0:
        print("bench_discovery: skipped: the namespace hosts of test/netns.py need root")
        return
    with tempfile.TemporaryDirectory() as shm, network("b", 1 + LISTENERS, Path(shm)) as hosts:
        for round_ in range(rounds):
            order = (False, True) if round_ % 2 == 0 else (True, False)
            figures = {server: run(hosts, server) for server in order}
            ratios = ", ".join(
                f"{key} {figures[True][key] / figures[False][key]:.2f}"
                for key in ("heard", "alone", "joining", "settling", "steady", "mean")
            )
            print(
                f"server / multicast: time until every arm heard, fleet CPU, mean rate: {ratios}"
            )


if __name__ == "__main__":
    main()
