"""The panel's view of one arm's nodes: latest states in, requests and goals out (ROS side).

One node and one executor, spun in a thread of their own for the panel's lifetime; the web
side calls the ``async`` methods from its event loop, which wait on rclpy futures without
blocking it. Names are relative, so the panel follows the arm's namespace.
"""

from __future__ import annotations

import asyncio
import threading
import time
from dataclasses import dataclass, field

import numpy as np
from action_msgs.msg import GoalStatus
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import TwistStamped
from rclpy.action import ActionClient
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.task import Future
from sensor_msgs.msg import JointState

from scara_interfaces.action import MoveJoints, MoveLinear, MoveToPose
from scara_interfaces.srv import ComputeJacobian, SolveFK, SolveIK
from scara_ros.core.arm.model import JOINT_NAMES
from scara_ros.dds import LATCHED
from scara_ros.ros.stop import spin

ANSWER_SEC = 3.0  # s a request may wait for its node
STALE_SEC = 1.0  # s without /joint_states after which the simulator counts as missing
ENDED = {
    GoalStatus.STATUS_SUCCEEDED: "succeeded",
    GoalStatus.STATUS_CANCELED: "canceled",
    GoalStatus.STATUS_ABORTED: "aborted",
}


@dataclass
class GoalState:
    """The panel's running goal: its feedback as it comes, then its result.

    Written by the ROS thread (feedback, result) and the web side (a cancel request), each
    field by one of them only; :attr:`state` is derived from them.
    """

    mode: str
    active_joint: int = -1
    progress: float = 0.0  # 0 to 1: the last feedback's, 1 once succeeded
    executing: bool = False  # feedback came
    canceling: bool = False  # the panel asked for a cancel
    ended: str = ""  # succeeded, canceled or aborted, as the result says
    message: str = ""  # the result's
    distance_to_go: float | None = None  # m, a line's last feedback
    path_deviation: float | None = None  # m, a line's result: its largest distance off it
    handle: object = field(default=None, repr=False)

    @property
    def state(self) -> str:
        """accepted, executing, canceling, then succeeded, canceled or aborted."""
        if self.ended:
            return self.ended
        if self.canceling:
            return "canceling"
        return "executing" if self.executing else "accepted"


class ArmBridge:
    """Subscriptions, clients and action clients of one arm, on ``node``."""

    def __init__(self, node: Node) -> None:
        self.node = node
        self.q = self.qd = None
        self.states_at = 0.0  # monotonic s of the last joint state
        self.stamp = 0.0  # its header stamp (s, the simulator's clock)
        self.status: DiagnosticStatus | None = None
        self.jacobian: ComputeJacobian.Response | None = None
        self.goal: GoalState | None = None
        node.create_subscription(JointState, "joint_states", self.on_state, 10)
        node.create_subscription(
            DiagnosticStatus, "scara/simulator_status", self.on_status, LATCHED
        )
        self.ik = node.create_client(SolveIK, "scara/solve_ik")
        self.fk = node.create_client(SolveFK, "scara/solve_fk")
        self.jacobian_client = node.create_client(ComputeJacobian, "scara/compute_jacobian")
        self.move_joints = ActionClient(node, MoveJoints, "scara/move_joints")
        self.move_to_pose = ActionClient(node, MoveToPose, "scara/move_to_pose")
        self.move_linear = ActionClient(node, MoveLinear, "scara/move_linear")
        self.cartesian = node.create_publisher(TwistStamped, "scara/cartesian_velocity_cmd", 10)
        self.joint_velocity = node.create_publisher(JointState, "scara/joint_velocity_cmd", 10)
        node.create_timer(0.2, self.refresh_jacobian)
        self.executor = SingleThreadedExecutor(context=node.context)
        self.executor.add_node(node)
        self.thread = threading.Thread(target=self.spin, name="ros", daemon=True)
        self.thread.start()

    def spin(self) -> None:
        spin(self.executor)

    # --- what comes in ---------------------------------------------------------------------

    def on_state(self, msg: JointState) -> None:
        index = {name: i for i, name in enumerate(msg.name)}
        if all(name in index for name in JOINT_NAMES) and len(msg.position) >= len(msg.name):
            order = [index[name] for name in JOINT_NAMES]
            q = np.asarray(msg.position, dtype=float)[order]
            qd = np.zeros(4)
            if len(msg.velocity) >= len(msg.name):
                qd = np.asarray(msg.velocity, dtype=float)[order]
            if np.isfinite(q).all() and np.isfinite(qd).all():
                self.q, self.qd, self.states_at = q, qd, time.monotonic()
                self.stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9

    def on_status(self, status: DiagnosticStatus) -> None:
        self.status = status

    def refresh_jacobian(self) -> None:
        """Ask for the Jacobian at the latest joints (manipulability, singularity)."""
        if self.q is None or not self.jacobian_client.service_is_ready():
            return
        request = ComputeJacobian.Request(positions=self.q.tolist())
        future = self.jacobian_client.call_async(request)
        future.add_done_callback(lambda done: setattr(self, "jacobian", done.result()))

    def missing(self) -> list[str]:
        """The nodes that do not answer now."""
        missing = []
        if time.monotonic() - self.states_at > STALE_SEC:
            missing.append("scara_joint_simulator (no /joint_states)")
        if not self.ik.service_is_ready():
            missing.append("scara_ik_service")
        if not self.jacobian_client.service_is_ready():
            missing.append("scara_jacobian")
        return missing

    # --- what goes out ---------------------------------------------------------------------

    async def call(self, client, request):
        """The response of ``client`` to ``request``, or None if its node does not answer."""
        if not client.service_is_ready():
            return None
        try:
            return await asyncio.wait_for(_awaitable(client.call_async(request)), ANSWER_SEC)
        except TimeoutError:
            return None

    async def send_goal(self, client: ActionClient, goal, mode: str) -> tuple[bool, str]:
        """Send a goal (preempting the panel's running one); whether it was accepted."""
        if not client.server_is_ready():
            return False, f"{client._action_name} is not available"
        state = GoalState(mode)
        sent = client.send_goal_async(goal, feedback_callback=lambda f: _feedback(state, f))
        try:
            handle = await asyncio.wait_for(_awaitable(sent), ANSWER_SEC)
        except TimeoutError:
            return False, "the simulator did not answer the goal"
        if not handle.accepted:
            return False, "the simulator rejected the goal"
        state.handle = handle
        self.goal = state
        handle.get_result_async().add_done_callback(lambda done: _finished(state, done))
        return True, "accepted"

    def cancel(self) -> bool:
        """Cancel the panel's running goal (the arm brakes to rest); whether there was one."""
        goal = self.goal
        if goal is None or goal.ended or goal.handle is None:
            return False
        goal.canceling = True
        goal.handle.cancel_goal_async()
        return True

    def publish_twist(self, linear: list[float], angular_z: float) -> None:
        msg = TwistStamped()
        msg.header.stamp = self.node.get_clock().now().to_msg()
        msg.twist.linear.x, msg.twist.linear.y, msg.twist.linear.z = linear
        msg.twist.angular.z = angular_z
        self.cartesian.publish(msg)

    def publish_joint_velocity(self, velocity: list[float]) -> None:
        self.joint_velocity.publish(JointState(name=list(JOINT_NAMES), velocity=velocity))

    def stop(self) -> None:
        """Wait for the thread, which ends at STOP (it must not outlive the context)."""
        self.thread.join(timeout=2.0)
        self.executor.shutdown(timeout_sec=1.0)


def _awaitable(future: Future) -> asyncio.Future:
    """An asyncio future of the running loop that ends with the rclpy ``future``."""
    loop = asyncio.get_running_loop()
    result = loop.create_future()

    def done(finished: Future) -> None:
        loop.call_soon_threadsafe(_settle, result, finished)

    future.add_done_callback(done)
    return result


def _settle(result: asyncio.Future, finished: Future) -> None:
    if result.done():
        return
    error = finished.exception()
    if error is not None:
        result.set_exception(error)
    else:
        result.set_result(finished.result())


def _feedback(state: GoalState, message) -> None:
    if state.ended:
        return  # feedback late behind the result
    feedback = message.feedback
    if isinstance(feedback, MoveLinear.Feedback):
        state.distance_to_go = feedback.distance_to_go
    else:
        state.active_joint = feedback.active_joint
    state.progress = feedback.progress
    state.executing = True


def _finished(state: GoalState, done: Future) -> None:
    response = done.result()
    state.message = response.result.message
    if isinstance(response.result, MoveLinear.Result):
        state.path_deviation = response.result.max_path_deviation
    if response.status == GoalStatus.STATUS_SUCCEEDED:
        state.progress = 1.0
    state.ended = ENDED.get(response.status, "aborted")
