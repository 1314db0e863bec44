"""Joint-simulator node: the AdeptThree dynamics under computed torque, on `joint_states`.

Entry point ``scara_joint_simulator``. A physics thread steps the arm at ``dt`` with the
integrator named by ``integrator`` and publishes ``joint_states`` at ``publish_rate``, paced
by ``real_time_factor`` (0: as fast as possible); with ``publish_clock`` it also publishes
the simulated time on ``/clock`` (which exists only then) and stamps with it; with
``publish_tf``, each link's transform on ``/tf`` and ``/tf_static`` (which exist only then;
:mod:`scara_ros.ros.tf_publisher`). Geometry, dynamics and ``dt`` are read-only; every other
parameter applies live, at a step boundary.
Services ``scara/reset``, ``scara/pause``, ``scara/step`` (steps while paused) and
``scara/set_payload`` (the rigid body changes at the next step; ``robot_description`` follows);
``scara/simulator_status`` reports, about once a second, the simulated time, the achieved
real-time factor and how far behind the loop runs (behind schedule it catches up for at most
0.25 s, then sleeps and lets simulated time slip), and at once a numerical blow-up or a fault
in the loop, after which the last finite state is held. The reference comes from the motion
interfaces (:mod:`scara_ros.ros.motion_server`); with none the arm holds its position.
"""

from __future__ import annotations

import sys
import threading
from functools import partial

from rclpy.node import Node
from rclpy.publisher import Publisher
from rosgraph_msgs.msg import Clock

from scara_ros.core.arm.frames import robot_chain
from scara_ros.core.owner.arm_controller import ArmController, ArmSnapshot
from scara_ros.core.owner.pacing import Pacer, RealTimeMeter
from scara_ros.core.params import ConfigError
from scara_ros.core.physics.simulation import ArmSimulation
from scara_ros.core.urdf import robot_urdf
from scara_ros.ros.arm_interface import (
    ArmInterface,
    answer,
    clock_now_ns,
    report_publishing_failure,
)
from scara_ros.ros.convert import stamp
from scara_ros.ros.executor import PoolExecutor
from scara_ros.ros.params import apply_live, declare, run
from scara_ros.ros.schema import SIMULATOR_PARAMS
from scara_ros.ros.simulator_settings import GIL_SWITCH_INTERVAL, LiveSettings, dynamics
from scara_ros.ros.tf_publisher import TfPublisher, frame_prefix


class JointSimulatorNode(Node):
    """Simulates one arm and publishes its joint states from a physics thread.

    The arm belongs to an :class:`ArmController`, driven by the physics thread alone:
    services, actions and the parameter callback send it commands and read its snapshots.
    """

    def __init__(self) -> None:
        super().__init__("scara_joint_simulator")
        values = declare(self, SIMULATOR_PARAMS)
        self.live = live = LiveSettings.from_params(values)
        simulation = ArmSimulation(dynamics(values, live), live.gains, live.settings)
        self.arm = ArmController(simulation, live.limits)
        self.clock_pub = None  # made and destroyed by the physics thread, after publish_clock
        self.meter = RealTimeMeter(simulation.time)
        self.interface = ArmInterface(
            self,
            self.arm,
            partial(robot_urdf, live.limits.model, values),
            lambda: self.live.controller,
            self.clock_offset,
        )
        # made, switched and published by the physics thread, after publish_tf
        self.tf = TfPublisher(
            self, robot_chain(live.limits.model), [frame_prefix(self.get_namespace())]
        )
        apply_live(self, SIMULATOR_PARAMS, values, self.reconfigure)
        self.interface.publish_status(self.arm.snapshot, self.meter, live.target_factor)
        self.stop = threading.Event()
        self.context.on_shutdown(self.stop_physics)
        self.physics = threading.Thread(target=self.run_physics, name="physics", daemon=True)
        self.physics.start()
        # also the process's first log call: rclpy's first inspects every module's source
        # path (tens of ms holding the interpreter), better now than during a motion
        self.get_logger().info(
            f"simulating at {1.0 / live.settings.dt:g} Hz, joint_states every"
            f" {live.steps_per_tick} steps"
        )

    def run_physics(self) -> None:
        """Tick the arm at each deadline and publish; between deadlines, sleep, waking only
        to apply commands as they come; until the node stops."""
        pacer = Pacer()
        while not self.stop.is_set():
            self.arm.serve_until(pacer.deadline)
            live = self.live
            snapshot = self.arm.tick(live.steps_per_tick)
            try:
                self.publish(snapshot, live, pacer.deadline)
            except Exception as error:
                if not report_publishing_failure(self, self.interface.handover, error):
                    return
            pacer.next(live.period(snapshot.paused))

    def publish(self, snapshot: ArmSnapshot, live: LiveSettings, deadline: float) -> None:
        """The arm's state and transforms (on /clock's time while publish_clock), and its
        status when due."""
        if live.publish_clock != (self.clock_pub is not None):
            self.clock_pub = _toggled(self, self.clock_pub)
        if self.clock_pub is None:
            stamp_ns = clock_now_ns(self)
        else:
            stamp_ns = round(snapshot.time * 1e9)
            self.clock_pub.publish(Clock(clock=stamp(snapshot.time)))
        interface = self.interface
        interface.publish_state(snapshot, stamp_ns)
        self.tf.switch(live.publish_tf, stamp_ns)
        self.tf.publish([snapshot.position], stamp_ns)
        if self.meter.update(snapshot.time, deadline) or interface.status_due(snapshot):
            interface.publish_status(snapshot, self.meter, live.target_factor)

    def stop_physics(self) -> None:
        self.stop.set()
        self.arm.wake()

    def reconfigure(self, values: dict) -> None:
        """Apply live parameter values at the next step boundary, or raise ConfigError."""
        live = LiveSettings.from_params(values)
        outcome = answer(self.arm, self.arm.reconfigure(live.gains, live.settings, live.limits))
        if not outcome.success:
            raise ConfigError(outcome.reason)
        self.live = live  # applied: the next request sees the new values

    def clock_offset(self) -> float:
        """The node's clock minus the simulated time (s): 0 while it publishes /clock."""
        if self.live.publish_clock:
            return 0.0
        return clock_now_ns(self) * 1e-9 - self.arm.snapshot.time

    def destroy_node(self) -> None:
        self.stop_physics()
        self.physics.join(timeout=5.0)
        super().destroy_node()


def _toggled(node: Node, clock_pub: Publisher | None) -> Publisher | None:
    """A /clock publisher if there was none, else none: /clock exists only while in use."""
    if clock_pub is None:
        return node.create_publisher(Clock, "/clock", 10)
    node.destroy_publisher(clock_pub)
    return None


def executor() -> PoolExecutor:
    """Threads for goals overlapping in preemptions and cancels, services and subscriptions."""
    return PoolExecutor(num_threads=8)


def main(args: list[str] | None = None) -> None:
    sys.setswitchinterval(GIL_SWITCH_INTERVAL)
    run(JointSimulatorNode, args, executor=executor)


if __name__ == "__main__":
    main()
