"""One simulated arm's ROS interface, for the single-arm simulator and for each arm of a fleet.

On its node, with relative names (a namespace moves them with the arm): ``joint_states``,
the latched ``scara/simulator_status`` and ``robot_description`` (published again when the
payload changes), the services ``scara/reset``, ``scara/pause``, ``scara/step`` and
``scara/set_payload``, the motion actions and topics
(:mod:`scara_ros.ros.motion_server`) and the trajectory controller
(:mod:`scara_ros.ros.trajectory_controller`). The physics thread hands it each snapshot.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import SetBool, Trigger

from scara_interfaces.srv import SetPayload, Step
from scara_ros.core.arm.model import JOINT_NAMES
from scara_ros.core.motion.joint_trajectory import ControllerSettings
from scara_ros.core.outcome import ErrorCode, Outcome
from scara_ros.core.owner.arm_controller import ArmController, ArmSnapshot, Ticket
from scara_ros.core.owner.pacing import RealTimeMeter
from scara_ros.core.physics.payload import NO_PAYLOAD, Payload
from scara_ros.dds import LATCHED
from scara_ros.ros.convert import stamp
from scara_ros.ros.executor import Handover
from scara_ros.ros.listened import Listened
from scara_ros.ros.motion_server import MotionServer
from scara_ros.ros.serialized import SerializedJointState
from scara_ros.ros.trajectory_controller import TrajectoryController

SLIP_FRACTION = 0.9  # an achieved real-time factor below this share of the target: behind
ANSWER_TIMEOUT_SEC = 5.0  # wall s a service waits for the physics loop to apply its command


class ArmInterface:
    """The topics, services and actions of ``arm`` on ``node``; see the module.

    ``urdf`` gives the robot description of the arm carrying a payload, ``controller`` the
    trajectory controller's settings in force and ``clock_offset`` the node's clock minus the
    arm's simulated time (s).
    """

    def __init__(
        self,
        node: Node,
        arm: ArmController,
        urdf: Callable[[Payload], str],
        controller: Callable[[], ControllerSettings],
        clock_offset: Callable[[], float],
    ) -> None:
        self.node, self.arm, self.urdf = node, arm, urdf
        self.handover = Handover(node)  # the physics thread never logs itself
        self.reported = ""  # the failure last reported
        self.motion = MotionServer(node, arm)
        self.trajectories = TrajectoryController(node, arm, controller, clock_offset)
        self.description_pub = node.create_publisher(String, "robot_description", LATCHED)
        self.described = NO_PAYLOAD  # the payload of the description last published
        self.description_pub.publish(String(data=urdf(NO_PAYLOAD)))
        self.state_pub = node.create_publisher(JointState, "joint_states", 10)
        self.states_listened = Listened(self.state_pub)
        self.state_bytes = SerializedJointState(JOINT_NAMES)
        self.status_pub = node.create_publisher(
            DiagnosticStatus, "scara/simulator_status", LATCHED
        )
        node.create_service(Trigger, "scara/reset", self.reset)
        node.create_service(SetBool, "scara/pause", self.pause)
        node.create_service(Step, "scara/step", self.step)
        node.create_service(SetPayload, "scara/set_payload", self.set_payload)

    # --- the physics thread --------------------------------------------------------------

    def publish_state(self, snapshot: ArmSnapshot, stamp_ns: int) -> None:
        """Publish joint_states (and controller_state when due) stamped ``stamp_ns``, each
        only while subscribed (a volatile topic: nobody could tell otherwise)."""
        if self.states_listened():  # an idle arm's cost is mostly this publish
            state = snapshot.position, snapshot.velocity, snapshot.effort
            self.state_pub.publish(self.state_bytes.serialized(stamp_ns, *state))
        self.trajectories.publish_state(snapshot, stamp_ns)

    def status_due(self, snapshot: ArmSnapshot) -> bool:
        """True if the arm's failure or payload changed since the last report."""
        # identity, not equality: a tick of a fleet of idle arms compares every arm's
        return snapshot.failure != self.reported or snapshot.payload is not self.described

    def publish_status(self, snapshot: ArmSnapshot, meter: RealTimeMeter, target: float) -> None:
        """Report on the latched status topic: a failure, or how the simulation runs at
        ``meter``'s real-time factor against ``target``."""
        failure = snapshot.failure
        if failure and failure != self.reported:
            logger = self.node.get_logger()
            self.handover(lambda: logger.error(f"{failure}; holding the last finite state"))
        self.reported = failure
        if snapshot.payload is not self.described:
            self.described = snapshot.payload
            self.description_pub.publish(String(data=self.urdf(snapshot.payload)))
        values = {
            "simulated_time": f"{snapshot.time:.3f}",
            "real_time_factor": f"{meter.factor:.3f}",
            "target_real_time_factor": f"{target:g}",
            "behind": f"{meter.behind:.3f}",
            "integrator": snapshot.integrator,
            "paused": str(snapshot.paused).lower(),
            **payload_values(snapshot.payload, snapshot.payload_model),
        }
        if failure:
            level, message = DiagnosticStatus.ERROR, failure
        elif snapshot.paused:
            level, message = DiagnosticStatus.OK, "paused"
        elif 0.0 < meter.factor < SLIP_FRACTION * target:
            level = DiagnosticStatus.WARN
            message = f"behind: real-time factor {meter.factor:.2f} of {target:g}, time slips"
        else:
            level, message = DiagnosticStatus.OK, "running"
        self.status_pub.publish(
            DiagnosticStatus(
                level=level,
                name=self.node.get_fully_qualified_name(),
                message=message,
                values=[KeyValue(key=key, value=value) for key, value in values.items()],
            )
        )

    # --- services ------------------------------------------------------------------------

    def reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        """Back to the configured initial state, running, holding it."""
        outcome = self.answer(self.arm.reset())
        response.success, response.message = outcome.success, outcome.reason
        return response

    def pause(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        """Pause (true) or resume (false) the physics; joint_states keep coming."""
        outcome = self.answer(self.arm.pause(request.data))
        response.success, response.message = outcome.success, outcome.reason
        return response

    def step(self, request: Step.Request, response: Step.Response) -> Step.Response:
        """Advance the paused arm by ``request.steps`` physics steps; say the new time."""
        outcome = self.answer(self.arm.step(request.steps))
        response.success, response.message = outcome.success, outcome.reason
        response.sim_time = stamp(outcome.time)
        return response

    def set_payload(
        self, request: SetPayload.Request, response: SetPayload.Response
    ) -> SetPayload.Response:
        """Carry the payload asked for from the next physics step on, if within its bounds."""
        com = request.center_of_mass
        payload = Payload(request.mass, (com.x, com.y, com.z), request.inertia)
        outcome = self.answer(self.arm.set_payload(payload))
        response.success, response.message = outcome.success, outcome.reason
        return response

    def answer(self, ticket: Ticket) -> Outcome:
        """The outcome of a command, or a failure if the physics loop does not answer."""
        return answer(self.arm, ticket)


def payload_values(payload: Payload, payload_model: str) -> dict[str, str]:
    """The status's key/values of the payload carried (SI units) and the law's model of it."""
    return {
        "payload_mass": f"{payload.mass:g}",
        "payload_center_of_mass": " ".join(f"{x:g}" for x in payload.center_of_mass),
        "payload_inertia": f"{payload.inertia:g}",
        "payload_model": payload_model,
    }


def answer(arm: ArmController, ticket: Ticket) -> Outcome:
    """The outcome of a command to ``arm``, or a failure if its physics loop does not answer
    within ANSWER_TIMEOUT_SEC."""
    outcome = ticket.wait(ANSWER_TIMEOUT_SEC)
    if outcome is None:
        snapshot = arm.snapshot
        reason = f"the physics loop did not answer within {ANSWER_TIMEOUT_SEC:g} s"
        return Outcome(ErrorCode.STOPPED, reason, snapshot.time, snapshot.position)
    return outcome


def report_publishing_failure(node: Node, handover: Handover, error: Exception) -> bool:
    """Log, through ``handover``, that the physics thread failed to publish; False if the
    node is stopping (its context shut down while publishing), and the loop should end."""
    if not node.context.ok():
        return False
    message = f"publishing failed: {error}"
    handover(lambda: node.get_logger().error(message))
    return True


def clock_now_ns(node: Node) -> int:
    """``node``'s clock now (ns): the system clock, read directly unless ROS time (a /clock
    from elsewhere) is active, since the node's clock costs more than the rest of a tick."""
    clock = node.get_clock()
    return clock.now().nanoseconds if clock.ros_time_is_active else time.time_ns()
