"""The controllers of a fleet's arms, served and ticked by one loop (no ROS imports)."""

from __future__ import annotations

import queue

from scara_ros.core.motion.limits import MotionLimits
from scara_ros.core.owner.arm_controller import ArmController, ArmSnapshot
from scara_ros.core.physics.fleet_simulation import FleetSimulation


class FleetController:
    """One :class:`ArmController` per arm of ``fleet``, all sharing one inbox: a physics
    thread serves every arm's commands as they come and ticks them all in one batch."""

    def __init__(self, fleet: FleetSimulation, limits: MotionLimits) -> None:
        inbox: queue.SimpleQueue = queue.SimpleQueue()
        self.fleet = fleet
        self.arms = [ArmController(arm, limits, inbox) for arm in fleet.arms]

    def serve_until(self, deadline: float) -> None:
        """Apply commands for any arm as they come until ``deadline`` (``time.monotonic()``,
        s) or a :meth:`wake`."""
        self.arms[0].serve_until(deadline)

    def wake(self) -> None:
        """End a :meth:`serve_until` now."""
        self.arms[0].wake()

    def tick(self, steps: int) -> list[ArmSnapshot]:
        """Tick every arm ``steps`` steps, integrating them together; their snapshots. An
        arm that holds still and had no command only has its time advanced."""
        commanded = self.arms[0].apply_commands()  # for every arm: the inbox is shared
        full = [arm in commanded or not arm.holds_still(steps) for arm in self.arms]
        with self.fleet.batch():
            for arm, ticked in zip(self.arms, full, strict=True):
                if ticked:
                    arm.start_tick(steps)
        self.fleet.pass_time([index for index, ticked in enumerate(full) if not ticked], steps)
        return [
            arm.finish_tick() if ticked else arm.time_passed()
            for arm, ticked in zip(self.arms, full, strict=True)
        ]
