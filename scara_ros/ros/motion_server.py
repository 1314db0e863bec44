"""Motion interfaces of the joint simulator: ruckig trajectories as actions and topics.

Actions ``scara/move_joints`` (MoveJoints), ``scara/move_to_pose`` (MoveToPose) and
``scara/move_linear`` (MoveLinear: the tool along a straight line, checked as a whole on
arrival; feedback and result in tool space), topics
``scara/joint_trajectory`` (JointTrajectory, executed point after point) and
``scara/joint_velocity_cmd`` (JointState velocities, followed with ruckig's velocity
interface). One motion runs at a time: a new goal or command preempts the running goal,
which is aborted with a message, and motion continues smoothly from the current reference.
Cancel brings the arm to rest within its limits. Goals that cannot be executed (planned
from the reference on arrival) are rejected and the reason is logged.

Each callback checks its request once, plans it from the arm's latest snapshot (outside the
physics loop, so no trajectory stalls it) and hands one command to the
:class:`~scara_ros.core.owner.arm_controller.ArmController`, which owns the arm.
"""

from __future__ import annotations

from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from geometry_msgs.msg import Pose
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.action.server import ServerGoalHandle
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from scara_interfaces.action import MoveJoints, MoveLinear, MoveToPose
from scara_ros.core.arm.kinematics import forward, tool_quaternion, wrap_angle
from scara_ros.core.arm.model import JOINT_NAMES, ScaraModel
from scara_ros.core.motion.limits import effective_velocity_scaling
from scara_ros.core.motion.linear_move import LinearGoal, linear_goal
from scara_ros.core.motion.linear_path import LinearPath
from scara_ros.core.motion.planner import MODES, plan_waypoints
from scara_ros.core.outcome import ErrorCode, Outcome, Verdict
from scara_ros.core.owner.arm_controller import (
    ArmController,
    ArmSnapshot,
    MoveGoal,
    Planned,
    Ticket,
)
from scara_ros.ros.checked_goals import CheckedGoals
from scara_ros.ros.convert import joint_order, joint_vector, solve_pose
from scara_ros.ros.executor import Handover
from scara_ros.ros.goals import RESULT_TIMEOUT_SEC, AcceptedGoals

FEEDBACK_PERIOD_SEC = 0.05  # wall time between feedback messages


class MotionServer:
    """Turns the motion actions and topics of ``node`` into commands to ``arm``."""

    def __init__(self, node: Node, arm: ArmController) -> None:
        self.node, self.arm = node, arm
        self.checked = CheckedGoals()  # of each accepted request: its goal and plan
        self.accepted = AcceptedGoals(node, arm)
        self.handover = Handover(node)  # logs of the physics thread's callbacks
        self.planning = ThreadPoolExecutor(1, thread_name_prefix="planning")  # trajectories
        group = ReentrantCallbackGroup()
        for action, name, execute in (
            (MoveJoints, "move_joints", self.execute),
            (MoveToPose, "move_to_pose", self.execute),
            (MoveLinear, "move_linear", self.execute_linear),
        ):
            ActionServer(
                node,
                action,
                f"scara/{name}",
                execute_callback=execute,
                goal_callback=self.check_goal,
                handle_accepted_callback=self.start,
                cancel_callback=lambda _: CancelResponse.ACCEPT,
                result_timeout=RESULT_TIMEOUT_SEC,
                callback_group=group,
            )
        node.create_subscription(JointTrajectory, "scara/joint_trajectory", self.on_trajectory, 10)
        node.create_subscription(JointState, "scara/joint_velocity_cmd", self.on_velocity, 10)

    # --- goals -------------------------------------------------------------------------------

    def goal_of(self, request, snapshot: ArmSnapshot) -> MoveGoal | LinearGoal | Verdict:
        """The goal of a MoveJoints, MoveToPose or MoveLinear request, or its refusal."""
        if snapshot.stopped:
            return Verdict(ErrorCode.STOPPED, snapshot.stopped)
        if isinstance(request, MoveLinear.Goal):
            point = request.position
            return linear_goal((point.x, point.y, point.z), request.yaw, request.velocity_scaling)
        mode = request.mode or MODES[0]
        if mode not in MODES:
            return _invalid(f"unknown mode {request.mode!r}, expected one of {', '.join(MODES)}")
        scaling = effective_velocity_scaling(request.velocity_scaling)
        if isinstance(scaling, Verdict):
            return scaling
        model = snapshot.limits.model
        if isinstance(request, MoveJoints.Goal):
            target = joint_vector(model, request.positions, "positions")
            return target if isinstance(target, Verdict) else MoveGoal(target, mode, scaling)
        seed = list(snapshot.position)
        q = solve_pose(model, request.position, request.yaw, request.elbow, seed=seed)
        return q if isinstance(q, Verdict) else MoveGoal(np.array(q), mode, scaling)

    def check_goal(self, request) -> GoalResponse:
        """Accept a goal that can be planned from the reference now; keep the goal and its
        plan (one IK per MoveToPose) for :meth:`start`."""
        snapshot = self.arm.snapshot
        goal = self.goal_of(request, snapshot)
        if not isinstance(goal, Verdict):
            current = snapshot.reference
            result = goal.plan_from(snapshot.limits, current)
            if result.success:
                self.checked.keep(request, (goal, Planned(result, current)))
                return GoalResponse.ACCEPT
            goal = result
        self.node.get_logger().warn(f"goal rejected: {goal.reason}")
        return GoalResponse.REJECT

    def start(self, handle: ServerGoalHandle) -> None:
        """Hand the accepted goal to the arm, which preempts the active one."""
        checked = self.checked.take(handle.request)
        if checked is not None:
            ticket = self.arm.start_goal(*checked)
        else:  # accepted by another path than check_goal: refuse it at execution
            snapshot = self.arm.snapshot
            reason = "the goal was not checked on arrival"
            ticket = Ticket.ended(
                Outcome(ErrorCode.INVALID_GOAL, reason, snapshot.time, snapshot.position)
            )
        self.accepted.start(handle, ticket)

    def execute(self, handle: ServerGoalHandle):
        """Publish feedback until the goal ends; return its result."""
        outcome = self.accepted.execute(handle, lambda: FEEDBACK_PERIOD_SEC, self.publish_feedback)
        if outcome is None:
            return _result(handle, False, "the simulator is shutting down", [], 0.0)
        return _result(
            handle, outcome.success, outcome.reason, outcome.position, outcome.max_tracking_error
        )

    def execute_linear(self, handle: ServerGoalHandle) -> MoveLinear.Result:
        """Publish tool-space feedback until the line's goal ends; its result: the pose
        error at the end, the largest distance of the tool from the line."""
        outcome = self.accepted.execute(handle, lambda: FEEDBACK_PERIOD_SEC, self.linear_feedback)
        if outcome is None:
            return MoveLinear.Result(success=False, message="the simulator is shutting down")
        request = handle.request
        point, yaw = forward(self.arm.snapshot.limits.model, outcome.position)
        target = np.array([request.position.x, request.position.y, request.position.z])
        return MoveLinear.Result(
            success=outcome.success,
            message=outcome.reason,
            final_positions=list(outcome.position),
            position_error=float(np.linalg.norm(point - target)),
            yaw_error=abs(float(wrap_angle(request.yaw - yaw))),
            max_path_deviation=outcome.max_path_deviation,
        )

    def linear_feedback(self, handle: ServerGoalHandle, ticket: Ticket) -> None:
        """Progress and distance to go of the reference along the line; the tool pose by FK
        of the simulated joints."""
        snapshot = self.arm.snapshot
        feedback = snapshot.goal
        if feedback is None or feedback.ticket is not ticket:
            return
        progress, to_go = 1.0, 0.0
        if snapshot.plan is not None and isinstance(snapshot.plan[0], LinearPath):
            path, start = snapshot.plan
            progress = path.fraction(snapshot.time - start)
            to_go = path.distance_to_go(snapshot.time - start)
        message = MoveLinear.Feedback(progress=progress, distance_to_go=to_go)
        message.tool_pose = tool_pose(snapshot.limits.model, feedback.actual)
        handle.publish_feedback(message)

    def publish_feedback(self, handle: ServerGoalHandle, ticket: Ticket) -> None:
        feedback = self.arm.snapshot.goal
        if feedback is not None and feedback.ticket is ticket:
            message = _action(handle).Feedback(
                desired=feedback.desired,
                actual=feedback.actual,
                active_joint=feedback.active_joint,
                progress=feedback.progress,
            )
            handle.publish_feedback(message)

    # --- topics ------------------------------------------------------------------------------

    def on_trajectory(self, msg: JointTrajectory) -> None:
        """Execute a joint trajectory through its points without stopping (at their
        velocities, if given, else estimated), keeping their times where the limits allow.

        The plan is made on the planning thread from the latest reference; if the reference
        has moved by the time the arm takes it, only its first segment is planned again.
        """
        snapshot = self.arm.snapshot
        problem = snapshot.stopped
        order = _joint_order(msg.joint_names)
        if not problem and isinstance(order, Verdict):
            problem = order.reason
        waypoints = [np.asarray(p.positions, dtype=float) for p in msg.points]
        if not problem and (not waypoints or any(w.shape != (4,) for w in waypoints)):
            problem = "every point needs 4 positions"
        velocities = _point_velocities(msg.points)
        if not problem and isinstance(velocities, Verdict):
            problem = velocities.reason
        if problem:
            self._warn_trajectory(problem)
            return
        waypoints = np.array(waypoints)[:, order]
        if velocities is not None:
            velocities = velocities[:, order]
        times = [p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in msg.points]
        self.planning.submit(self._plan_trajectory, snapshot, waypoints, times, velocities)

    def _plan_trajectory(
        self,
        snapshot: ArmSnapshot,
        waypoints: np.ndarray,
        times: list[float],
        velocities: np.ndarray | None,
    ) -> None:
        """Plan on the planning thread (not an executor callback: a callback that runs long
        makes rclpy's executor rebuild its wait set over and over); hand the plan over."""
        limits, start = snapshot.limits, snapshot.reference
        result = plan_waypoints(limits, start, waypoints, times, velocities=velocities)
        if not result.success:
            self.handover(lambda: self._warn_trajectory(result.reason))
            return
        ticket = self.arm.follow_trajectory(Planned(result, snapshot.reference), times)
        count = len(waypoints)
        ticket.then(lambda outcome: self.handover(lambda: self._report_trajectory(outcome, count)))

    def _report_trajectory(self, outcome: Outcome, count: int) -> None:
        if not outcome.success:
            self._warn_trajectory(outcome.reason)
        elif outcome.late:
            self.node.get_logger().info(_late_summary(outcome.late, count))

    def _warn_trajectory(self, reason: str) -> None:
        self.node.get_logger().warn(
            f"joint_trajectory refused: {reason}", throttle_duration_sec=1.0
        )

    def on_velocity(self, msg: JointState) -> None:
        """Follow commanded joint velocities until they stop for the configured timeout."""
        order = _joint_order(msg.name)
        velocity = np.asarray(msg.velocity, dtype=float)
        problem = self.arm.snapshot.stopped or (order.reason if isinstance(order, Verdict) else "")
        if not problem and velocity.shape != (4,):
            problem = f"{velocity.size} velocities for 4 joints"
        if problem:
            self._warn_velocity(problem)
            return
        ticket = self.arm.command_velocity(velocity[order])
        ticket.then(
            lambda outcome: (
                outcome.success or self.handover(lambda: self._warn_velocity(outcome.reason))
            )
        )

    def _warn_velocity(self, reason: str) -> None:
        self.node.get_logger().warn(
            f"joint_velocity_cmd refused: {reason}", throttle_duration_sec=1.0
        )


def tool_pose(model: ScaraModel, q: Sequence[float]) -> Pose:
    """The tool pose of joints ``q`` by FK: position (m) and the tool frame's rotation
    Rz(yaw) Rx(pi) (as the Jacobian node's pose)."""
    point, yaw = forward(model, q)
    pose = Pose()
    pose.position.x, pose.position.y, pose.position.z = point.tolist()
    x, y, z, w = tool_quaternion(yaw).tolist()
    pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w = x, y, z, w
    return pose


def _late_summary(late: tuple, count: int) -> str:
    """One line for all the late points of a trajectory's plan."""
    latest = max(late, key=lambda point: point.delay)
    return (
        f"joint_trajectory: {len(late)} of {count} points arrive after their"
        f" time_from_start, which the limits do not allow; the latest, point {latest.index},"
        f" {latest.delay:.3f} s after its {latest.requested_time:.3f} s"
    )


def _point_velocities(points: list[JointTrajectoryPoint]) -> np.ndarray | Verdict | None:
    """The points' velocities (M, 4), None if no point gives any, or their refusal."""
    counts = [len(point.velocities) for point in points]
    if not any(counts):
        return None
    if any(count != 4 for count in counts):
        return _invalid("velocities must be given for all 4 joints of every point, or for none")
    return np.array([point.velocities for point in points], dtype=float)


def _joint_order(names: Sequence[str]) -> list[int] | Verdict:
    """The topics' joint order: the one rule (:func:`joint_order`, all four joints), and
    empty names meaning joint1..joint4 as they are."""
    return joint_order(names) if names else list(range(len(JOINT_NAMES)))


def _invalid(reason: str) -> Verdict:
    return Verdict(ErrorCode.INVALID_GOAL, reason)


def _action(handle: ServerGoalHandle):
    """The action type (MoveJoints or MoveToPose) of a goal."""
    return MoveJoints if isinstance(handle.request, MoveJoints.Goal) else MoveToPose


def _result(handle: ServerGoalHandle, success: bool, message: str, q, error: float):
    return _action(handle).Result(
        success=success, message=message, final_positions=list(q), max_tracking_error=error
    )
