"""Fleet-simulator node: many AdeptThrees in one process, stepped by one batched physics loop.

Entry point ``scara_fleet_simulator``. ``arms`` lists the arms' namespaces, relative to the
node's (``cell1/arm1``, ...); each arm gets the interface of ``scara_joint_simulator`` under
its namespace, on a node of its own (:mod:`scara_ros.ros.arm_interface`): joint_states,
status, reset, pause, step, set_payload (a payload per arm), the motion actions and topics
and the trajectory controller. An arm starts, and resets, at ``initial_positions_of.<its
namespace, dots for slashes>`` if that is set, else at ``initial_positions``; both are
read-only here. The other parameters are the
single simulator's, for every arm at once and live where they are live there, except
``publish_clock``: the arms' simulated times part after one is reset, so the fleet stamps
with the node's clock. With ``publish_tf`` every arm's transforms go in one ``/tf`` message,
its frames prefixed by its namespace (``cell1/arm1/base_link``). One physics thread serves
every arm's commands and steps all arms together
(:class:`scara_ros.core.physics.fleet_simulation.FleetSimulation`).
"""

from __future__ import annotations

import os
import re
import sys
import threading
from functools import partial

from rclpy.node import Node
from rclpy.parameter import Parameter

from scara_ros.core.arm.frames import robot_chain
from scara_ros.core.arm.model import joint_errors
from scara_ros.core.owner.arm_controller import ArmController, ArmSnapshot
from scara_ros.core.owner.fleet_controller import FleetController
from scara_ros.core.owner.pacing import Pacer, RealTimeMeter
from scara_ros.core.params import ConfigError
from scara_ros.core.physics.fleet_simulation import FleetSimulation
from scara_ros.core.urdf import robot_urdf
from scara_ros.dds import FLEET_PROFILE
from scara_ros.ros.arm_interface import (
    ArmInterface,
    answer,
    clock_now_ns,
    report_publishing_failure,
)
from scara_ros.ros.executor import PoolExecutor
from scara_ros.ros.params import apply_live, declare, run, undeclared
from scara_ros.ros.schema import FLEET_PARAMS, PER_ARM_PREFIX, initial_spec
from scara_ros.ros.simulator_settings import GIL_SWITCH_INTERVAL, LiveSettings, dynamics
from scara_ros.ros.stop import STOP_TIMEOUT_SEC, destroy, spin
from scara_ros.ros.tf_publisher import TfPublisher, frame_prefix

PUBLICATION_MODE = "RMW_FASTRTPS_PUBLICATION_MODE"  # rmw_fastrtps_cpp's, read at rclpy.init
ARMS_PER_EXECUTOR = 10  # see serve()
# An executing goal holds a thread until it ends: one per arm, two while one preempts
# another, and a few for services and topics. With 4, four arms' goals held them all and
# the other arms' velocity commands and trajectories waited seconds (bench_soak).
THREADS_PER_EXECUTOR = 2 * ARMS_PER_EXECUTOR + 4
NO_TYPE_DESCRIPTION_SERVICE = Parameter("start_type_description_service", value=False)
_NAMESPACE = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*")


def arm_namespaces(names: list[str]) -> list[str]:
    """The checked ``arms``: relative ROS namespaces, distinct, at least one."""
    if not names:
        raise ConfigError("arms = [] must name at least one arm")
    for name in names:
        if not _NAMESPACE.fullmatch(name):
            raise ConfigError(
                f"arms: {name!r} is not a relative namespace (names of letters, digits and _"
                " joined by /, not starting with a digit)"
            )
    if len(set(names)) != len(names):
        raise ConfigError(f"arms = {names} names an arm twice")
    return names


class FleetSimulatorNode(Node):
    """Simulates the arms named by ``arms`` in one physics loop; see the module."""

    def __init__(self) -> None:
        super().__init__("scara_fleet_simulator")
        values = declare(self, FLEET_PARAMS)
        names = arm_namespaces(values["arms"])
        self.live = live = _live(values)
        initial = self._initial_positions(names, live)
        fleet = FleetSimulation(dynamics(values, live), live.gains, live.settings, initial)
        self.fleet = FleetController(fleet, live.limits)
        urdf = partial(robot_urdf, live.limits.model, values)
        self.arm_nodes = [self._arm_node(name) for name in names]
        self.interfaces = [
            ArmInterface(node, arm, urdf, lambda: self.live.controller, self._offset(arm))
            for node, arm in zip(self.arm_nodes, self.fleet.arms, strict=True)
        ]
        prefixes = [frame_prefix(node.get_namespace()) for node in self.arm_nodes]
        self.tf = TfPublisher(self, robot_chain(live.limits.model), prefixes)  # physics thread's
        apply_live(self, FLEET_PARAMS, values, self.reconfigure)
        self.meter = RealTimeMeter(0.0)
        self.loop_time = 0.0  # simulated s the loop has stepped (an arm's reset keeps it)
        for interface, arm in zip(self.interfaces, self.fleet.arms, strict=True):
            interface.publish_status(arm.snapshot, self.meter, live.target_factor)
        self.stop = threading.Event()
        self.context.on_shutdown(self.stop_physics)
        self.physics = threading.Thread(target=self.run_physics, name="physics", daemon=True)
        self.physics.start()
        self.get_logger().info(  # also the process's first (expensive) log call
            f"simulating {len(names)} arms at {1.0 / live.settings.dt:g} Hz, joint_states"
            f" every {live.steps_per_tick} steps"
        )

    def _initial_positions(self, names: list[str], live: LiveSettings) -> list:
        """Each arm's initial positions, checked against the joint limits."""
        given = declare(self, [initial_spec(name) for name in names])
        if strays := undeclared(self, PER_ARM_PREFIX):
            raise ConfigError(f"{strays[0]} names no arm of arms = {names}")
        positions = []
        for name in names:
            spec = initial_spec(name)
            value = given.get(spec.name, list(live.settings.initial_positions))
            problem = len(value) != 4 and f"needs 4 values, not {len(value)}"
            problem = problem or joint_errors(live.limits.model, [value])[0]
            if problem:
                raise ConfigError(f"{spec.name} = {value}: {problem}")
            positions.append(value)
        return positions

    def _arm_node(self, name: str) -> Node:
        """The node of arm ``name``: under the fleet's namespace, no parameters of its own."""
        namespace = f"{self.get_namespace().rstrip('/')}/{name}"
        return Node(
            "scara_joint_simulator",
            namespace=namespace,
            context=self.context,
            use_global_arguments=False,  # a __ns remap is the fleet's, not each arm's
            start_parameter_services=False,
            parameter_overrides=[NO_TYPE_DESCRIPTION_SERVICE],  # one entity less per arm
        )

    def _offset(self, arm: ArmController):
        return lambda: clock_now_ns(self) * 1e-9 - arm.snapshot.time

    def run_physics(self) -> None:
        """Tick every arm at each deadline and publish; between deadlines, sleep, waking
        only to apply commands as they come; until the node stops."""
        pacer = Pacer()
        while not self.stop.is_set():
            self.fleet.serve_until(pacer.deadline)
            live = self.live
            snapshots = self.fleet.tick(live.steps_per_tick)
            paused = all(snapshot.paused for snapshot in snapshots)
            if not paused:
                self.loop_time += live.steps_per_tick * live.settings.dt
            try:
                self.publish(snapshots, live, pacer.deadline)
            except Exception as error:
                if not report_publishing_failure(self, self.interfaces[0].handover, error):
                    return
            pacer.next(live.period(paused))

    def publish(self, snapshots: list[ArmSnapshot], live: LiveSettings, deadline: float) -> None:
        """Every arm's state and transforms, stamped alike, and its status when due."""
        stamp_ns = clock_now_ns(self)
        status_due = self.meter.update(self.loop_time, deadline)
        for interface, snapshot in zip(self.interfaces, snapshots, strict=True):
            interface.publish_state(snapshot, stamp_ns)
            if status_due or interface.status_due(snapshot):
                interface.publish_status(snapshot, self.meter, live.target_factor)
        self.tf.switch(live.publish_tf, stamp_ns)
        self.tf.publish([snapshot.position for snapshot in snapshots], stamp_ns)

    def stop_physics(self) -> None:
        self.stop.set()
        self.fleet.wake()

    def reconfigure(self, values: dict) -> None:
        """Apply live parameter values to every arm at the next step boundary, or raise
        ConfigError."""
        live = _live(values)
        self.fleet.fleet.prepare(live.settings.integrator)  # compiled here, not in the loop
        tickets = [
            arm.reconfigure(live.gains, live.settings, live.limits) for arm in self.fleet.arms
        ]
        for arm, ticket in zip(self.fleet.arms, tickets, strict=True):
            outcome = answer(arm, ticket)
            if not outcome.success:
                raise ConfigError(outcome.reason)
        self.live = live

    def destroy_node(self) -> None:
        self.stop_physics()
        self.physics.join(timeout=5.0)
        for node in self.arm_nodes:
            destroy(node)
        super().destroy_node()


def _live(values: dict) -> LiveSettings:
    return LiveSettings.from_params(values | {"publish_clock": False})


def serve(node: FleetSimulatorNode) -> None:
    """Spin the fleet's node, and its arms' nodes in executors of ARMS_PER_EXECUTOR arms on
    threads of their own, until STOP; then wait for their callbacks.

    rclpy's executor rebuilds its whole wait set in Python at every wake-up: one executor
    for 100 arms (1 400 entities) held the interpreter for 31 % of the time while 10 arms
    took goals, and the physics thread fell behind.
    """
    arms = node.arm_nodes
    groups = [arms[k : k + ARMS_PER_EXECUTOR] for k in range(0, len(arms), ARMS_PER_EXECUTOR)]
    executors = [PoolExecutor(num_threads=THREADS_PER_EXECUTOR) for _ in groups]
    threads = []
    for executor, group in zip(executors, groups, strict=True):
        for arm_node in group:
            executor.add_node(arm_node)
        threads.append(threading.Thread(target=spin, args=(executor,), name="arm executor"))
        threads[-1].start()
    fleet_executor = PoolExecutor(num_threads=2)
    fleet_executor.add_node(node)
    try:
        spin(fleet_executor)
    finally:
        for thread in threads:
            thread.join(timeout=STOP_TIMEOUT_SEC)
        for executor in (fleet_executor, *executors):
            executor.shutdown(timeout_sec=STOP_TIMEOUT_SEC)


def main(args: list[str] | None = None) -> None:
    sys.setswitchinterval(GIL_SWITCH_INTERVAL)
    # Fast DDS then sends from a thread of its own, without the GIL the physics thread needs
    # (rclpy holds it while publishing); a value set in the environment is kept
    os.environ.setdefault(PUBLICATION_MODE, "ASYNCHRONOUS")
    run(
        FleetSimulatorNode,
        args,
        serve=serve,
        dds_profile=FLEET_PROFILE,  # writers for a hundred streams: see the file
    )


if __name__ == "__main__":
    main()
