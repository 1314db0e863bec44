"""The panel in headless Chromium while the arm moves: drawing latency, frame rate, CPU.

Starts the three nodes and ``scara_panel``, opens the page in Debian's Chromium (Playwright),
and sends sequential moves back and forth for WINDOW_SEC. Printed: the latency from a
``/joint_states`` message's stamp to the frame that drew it (p50, p99; the page measures it
on the machine's one clock), the frames per second, and the panel process's CPU share over
the window, next to the simulator's in the same run.

``--against DIR`` also measures the panel of another source tree (e.g. ``git archive`` of an
older commit's ``scara_ros`` and ``config`` into DIR), run as ``python -m scara_ros.nodes.panel``
with DIR first on the path, alternating with this one in the same run on the same nodes, and
prints each figure's ratio (this panel / DIR's): the machine is shared, so only ratios compare.
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import socket
import subprocess
import sys
import time

import numpy as np
from bench_many_simulators import cpu_seconds, stop
from playwright.sync_api import sync_playwright

from scara_ros.dds import isolate_dds
from scara_ros.processes import NODES, PANEL, start_nodes

WINDOW_SEC = 10.0
POSES = ((0.6, 0.3, 0.6), (0.2, -0.7, 0.5))
ROUNDS = 2  # windows per panel when comparing two, alternating


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--against", metavar="DIR", help="a source tree whose panel to compare")
    against = parser.parse_args().against
    chromium = shutil.which("chromium")
    if chromium is None:
        sys.exit("no Chromium (apt-get install chromium)")
    isolate_dds()
    nodes = start_nodes((), NODES)
    panels = {"this": None} if against is None else {"this": None, against: against}
    figures = {name: [] for name in panels}
    try:
        with sync_playwright() as playwright:
            browser = playwright.chromium.launch(executable_path=chromium, args=["--no-sandbox"])
            for _ in range(1 if against is None else ROUNDS):
                for name, source in panels.items():
                    figures[name].append(measure_panel(browser, source, nodes))
            browser.close()
    finally:
        for process in nodes.values():
            stop(process)
    if against is not None:
        mean = {name: np.mean(rounds, axis=0) for name, rounds in figures.items()}
        ratios = mean["this"] / mean[against]
        print(
            "this panel / "
            + against
            + ": "
            + ", ".join(
                f"{label} {ratio:.2f}" for label, ratio in zip(FIGURES, ratios, strict=True)
            )
        )


FIGURES = ("latency p50", "latency p99", "frames/s", "panel CPU")


def measure_panel(browser, source: str | None, nodes: dict[str, subprocess.Popen]) -> list:
    """One window on a panel started for it (installed, or ``source``'s); its FIGURES."""
    port = free_port()
    args = ["--ros-args", "-p", f"port:={port}"]
    if source is None:
        panel = start_nodes(args, (PANEL,))[PANEL]
    else:
        env = os.environ | {
            "PYTHONPATH": os.pathsep.join([source, os.environ.get("PYTHONPATH", "")])
        }
        panel = subprocess.Popen([sys.executable, "-m", "scara_ros.nodes.panel", *args], env=env)
    print(f"panel of {source or 'this tree (installed)'}:", flush=True)
    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    try:
        return measure(page, port, {**nodes, PANEL: panel})
    finally:
        page.close()
        stop(panel)


def measure(page, port: int, nodes: dict[str, subprocess.Popen]) -> list[float]:
    deadline = time.monotonic() + 30.0
    while True:
        try:
            page.goto(f"http://127.0.0.1:{port}/")
            break
        except Exception:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.2)
    page.wait_for_function("window.panel.state && window.panel.state.q", timeout=20000)
    time.sleep(2.0)
    processes = {name: nodes[name].pid for name in (PANEL, "scara_joint_simulator")}
    cpu0 = {name: cpu_seconds(pid) for name, pid in processes.items()}
    frames0 = page.evaluate("window.panel.frames")
    page.evaluate("window.panel.latencies = []")
    start, move = time.monotonic(), 0
    while time.monotonic() - start < WINDOW_SEC:
        for field, value in zip(("#x", "#y", "#z"), POSES[move % 2], strict=True):
            page.fill(field, str(value))
        page.click("#sequential")
        move += 1
        time.sleep(2.5)
    elapsed = time.monotonic() - start
    frames = (page.evaluate("window.panel.frames") - frames0) / elapsed
    latencies = np.array(page.evaluate("window.panel.latencies")) * 1e3
    p50, p99 = np.percentile(latencies, [50, 99])
    print(f"joint state -> drawn: p50 {p50:.1f} ms, p99 {p99:.1f} ms over {len(latencies)} states")
    print(f"frames per second while moving: {frames:.1f} ({move} sequential moves)")
    shares = {name: (cpu_seconds(pid) - cpu0[name]) / elapsed for name, pid in processes.items()}
    for name, share in shares.items():
        print(f"{name}: {share:.3f} CPU s per s")
    return [p50, p99, frames, shares[PANEL]]


if __name__ == "__main__":
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    main()
