"""The joint simulator, with a fault injected into its loop once a trigger file exists.

Run by test_loop_fault as a process of its own, like the entry point, with the file's path
in ``SCARA_FAULT_TRIGGER``: the injected fault makes the arm's next step raise, as a
failing reference or integrator would.
"""

from __future__ import annotations

import os
import threading
import time
from pathlib import Path

from scara_ros.nodes.joint_simulator import JointSimulatorNode, executor
from scara_ros.ros.params import run

POLL_SEC = 0.02


class InjectedFaultError(RuntimeError):
    """What the arm's loop raises once the fault is injected."""


class FaultySimulatorNode(JointSimulatorNode):
    def __init__(self) -> None:
        super().__init__()
        trigger = Path(os.environ["SCARA_FAULT_TRIGGER"])
        threading.Thread(target=self.inject, args=(trigger,), daemon=True).start()

    def inject(self, trigger: Path) -> None:
        while not trigger.exists():
            time.sleep(POLL_SEC)
        self.arm.simulation.loop.command = _fail


def _fail(*_) -> None:
    raise InjectedFaultError("injected by the test")


if __name__ == "__main__":
    run(FaultySimulatorNode, executor=executor)
