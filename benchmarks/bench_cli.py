"""How fast the `scara` command answers, against the interpreter's own start in this run.

Wall time (median of RUNS) of: `python -c pass` (the floor: this venv's interpreter start,
.pth hooks included), `scara --help`, and `scara ik` against a running IK node (start,
imports, discovery, one call). Target (issue 13): --help within 0.3 s, one call within 1 s.
"""

from __future__ import annotations

import signal
import statistics
import subprocess
import sys
import time
from pathlib import Path

from scara_ros.dds import isolate_dds

BIN = Path(sys.executable).parent
RUNS = 7
COMMANDS = {
    "python -c pass": [sys.executable, "-c", "pass"],
    "scara --help": [str(BIN / "scara"), "--help"],
    "scara ik 0.6 0.3 0.5": [str(BIN / "scara"), "ik", "0.6", "0.3", "0.5", "--timeout", "10"],
}
TARGETS = {"scara --help": 0.3, "scara ik 0.6 0.3 0.5": 1.0}


def seconds(command: list[str]) -> float:
    start = time.perf_counter()
    subprocess.run(command, check=True, capture_output=True)
    return time.perf_counter() - start


def main() -> None:
    isolate_dds()
    ik = subprocess.Popen([str(BIN / "scara_ik_service")])
    try:
        seconds(COMMANDS["scara ik 0.6 0.3 0.5"])  # the node is up and warm
        times = {name: [] for name in COMMANDS}
        for _ in range(RUNS):  # interleaved: noise falls on all alike
            for name, command in COMMANDS.items():
                times[name].append(seconds(command))
    finally:
        ik.send_signal(signal.SIGINT)
        ik.wait(timeout=10)
    floor = statistics.median(times["python -c pass"])
    for name, values in times.items():
        median = statistics.median(values)
        target = TARGETS.get(name)
        verdict = "" if target is None else f"  target {target:g} s: {median <= target}"
        print(f"{name:24} median {median:.3f} s ({median / floor:.1f} x the floor){verdict}")


if __name__ == "__main__":
    main()
