"""Joint-simulator node: the AdeptThree dynamics under computed torque, on `joint_states`.

Entry point ``scara_joint_simulator``. A physics thread steps the arm at ``dt`` with the
integrator named by ``integrator`` and publishes ``joint_states`` at ``publish_rate``, paced
by ``real_time_factor`` (0: as fast as possible); with ``publish_clock`` it also publishes
the simulated time on ``/clock`` (which exists only then) and stamps with it. Geometry,
dynamics and ``dt`` are read-only; every other parameter applies live, at a step boundary.
Services ``scara/reset``, ``scara/pause`` and ``scara/step`` (steps while paused);
``scara/simulator_status`` reports, about once a second, the simulated time, the achieved
real-time factor and how far behind the loop runs (behind schedule it catches up for at most
0.25 s, then sleeps and lets simulated time slip), and at once a numerical blow-up or a fault
in the loop, after which the last finite state is held. The reference comes from the motion
interfaces (:mod:`scara_ros.ros.motion_server`); with none the arm holds its position.
"""

from __future__ import annotations

import sys
import threading
from dataclasses import dataclass

from rclpy.node import Node
from rclpy.publisher import Publisher
from rosgraph_msgs.msg import Clock

from scara_ros.core.arm.model import ScaraModel, joint_errors, model_params
from scara_ros.core.motion.joint_trajectory import CONTROLLER_PARAMS, ControllerSettings
from scara_ros.core.motion.limits import MOTION_PARAMS, MotionLimits
from scara_ros.core.owner.arm_controller import ArmController, ArmSnapshot
from scara_ros.core.owner.pacing import Pacer, RealTimeMeter
from scara_ros.core.params import ConfigError, ParamSpec
from scara_ros.core.physics.computed_torque import CONTROL_PARAMS, ComputedTorqueGains
from scara_ros.core.physics.dynamics import DYNAMICS_PARAMS, ScaraDynamics
from scara_ros.core.physics.simulation import SIMULATION_PARAMS, ArmSimulation, SimulationSettings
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

PUBLISH_PARAMS = (
    ParamSpec(
        "publish_rate", "joint_states rate in simulated time (Hz)", minimum=1.0, maximum=1000.0
    ),
    ParamSpec(
        "publish_clock", "publish /clock with the simulated time and stamp with it", kind=bool
    ),
    ParamSpec(
        "real_time_factor",
        "simulated seconds per wall second; 0: as fast as possible",
        minimum=0.0,
        maximum=1000.0,
    ),
)
SIMULATOR_PARAMS = (
    model_params("ik.")  # for MoveToPose; velocity.* are the Jacobian node's
    + DYNAMICS_PARAMS
    + CONTROL_PARAMS
    + SIMULATION_PARAMS
    + PUBLISH_PARAMS
    + MOTION_PARAMS
    + CONTROLLER_PARAMS
)
PARAMS_FILES = ("arm.yaml", "dynamics.yaml", "simulator.yaml", "motion.yaml", "controller.yaml")
# s: how long a thread may hold the interpreter while another waits for it (Python's default
# is 5 ms); the physics thread wakes at its deadlines and must not wait behind a busy thread
GIL_SWITCH_INTERVAL = 0.001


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
            robot_urdf(live.limits.model, values),
            lambda: self.live.controller,
            self.clock_offset,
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
        """The arm's state (on /clock's time while publish_clock), and its status when due."""
        if live.publish_clock != (self.clock_pub is not None):
            self.clock_pub = _toggled(self, self.clock_pub)
        if self.clock_pub is None:
            self.interface.publish_state(snapshot, clock_now_ns(self))
        else:
            self.interface.publish_state(snapshot, round(snapshot.time * 1e9))
            self.clock_pub.publish(Clock(clock=stamp(snapshot.time)))
        interface = self.interface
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


def dynamics(values: dict, live: LiveSettings) -> ScaraDynamics:
    """The arm's dynamics from the parameter ``values`` (its geometry from ``live``)."""
    geometry = live.limits.model
    return ScaraDynamics.from_params(values, (geometry.l1, geometry.l2))


@dataclass(frozen=True)
class LiveSettings:
    """What the simulator builds from its parameters, each checked (ConfigError if bad)."""

    limits: MotionLimits
    gains: ComputedTorqueGains
    settings: SimulationSettings
    controller: ControllerSettings
    steps_per_tick: int  # physics steps per joint_states message
    wall_period: float  # wall s between messages; 0: as fast as possible
    publish_clock: bool
    target_factor: float  # the real-time factor asked for (0: as fast as possible)

    @classmethod
    def from_params(cls, values: dict) -> LiveSettings:
        geometry = ScaraModel.from_params(values)
        settings = SimulationSettings.from_params(values)
        problem = joint_errors(geometry, [settings.initial_positions])[0]
        if problem:
            raise ConfigError(f"initial_positions: {problem}")
        return cls(
            MotionLimits.from_params(values, geometry),
            ComputedTorqueGains.from_params(values),
            settings,
            ControllerSettings.from_params(values),
            *_pacing(values, settings.dt),
            values["publish_clock"],
            values["real_time_factor"],
        )

    def period(self, paused: bool) -> float:
        """Wall s to the next tick; paused and unpaced, one message period (no spinning)."""
        if paused and self.wall_period == 0.0:
            return self.steps_per_tick * self.settings.dt
        return self.wall_period


def _toggled(node: Node, clock_pub: Publisher | None) -> Publisher | None:
    """A /clock publisher if there was none, else none: /clock exists only while in use."""
    if clock_pub is None:
        return node.create_publisher(Clock, "/clock", 10)
    node.destroy_publisher(clock_pub)
    return None


def _pacing(values: dict, dt: float) -> tuple[int, float]:
    """Physics steps per published message, and the wall time between messages (s)."""
    steps = round(1.0 / (values["publish_rate"] * dt))
    if steps < 1:
        raise ConfigError(
            f"publish_rate = {values['publish_rate']} Hz is above the physics rate 1/dt ="
            f" {1.0 / dt:g} Hz"
        )
    factor = values["real_time_factor"]
    return steps, (steps * dt / factor if factor > 0 else 0.0)


def executor() -> PoolExecutor:
    """Threads for goals overlapping in preemptions and cancels, services and subscriptions."""
    return PoolExecutor(num_threads=8)


def main(args: list[str] | None = None) -> None:
    sys.setswitchinterval(GIL_SWITCH_INTERVAL)
    run(JointSimulatorNode, args, params_files=PARAMS_FILES, executor=executor)


if __name__ == "__main__":
    main()
