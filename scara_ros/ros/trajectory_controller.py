"""The simulator's trajectory controller, with ros2_control's joint_trajectory_controller's
interface and rules, so MoveIt and other JTC clients drive the simulated arm unchanged.

Under ``<controller_name>`` (relative: a namespace moves it with the arm): the action
``follow_joint_trajectory`` (control_msgs/FollowJointTrajectory), the topic
``joint_trajectory`` (the same trajectories, no result), ``controller_state``
(JointTrajectoryControllerState at ``state_publish_rate``) and the service ``query_state``
(QueryTrajectoryState). Joint names come in any order; a goal naming only some joints is
refused with INVALID_JOINTS unless ``allow_partial_joints_goal`` (the others then hold);
invalid points give INVALID_GOAL, a trajectory that ended before now OLD_HEADER_TIMESTAMP;
each such goal is accepted and aborted at once with the code and the reason. Path and goal
tolerances follow JointTolerance (0: ``constraints.*``, -1: unchecked). A goal preempts any
other motion of the arm and is preempted by it; cancel brakes to rest within the limits.
"""

from __future__ import annotations

import math
from array import array
from collections.abc import Callable

import numpy as np
from builtin_interfaces.msg import Duration, Time
from control_msgs.action import FollowJointTrajectory
from control_msgs.msg import JointTrajectoryControllerState
from control_msgs.srv import QueryTrajectoryState
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.action.server import ServerGoalHandle
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.node import Node
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from scara_ros.core.arm.model import JOINT_NAMES
from scara_ros.core.motion.joint_trajectory import (
    ControllerSettings,
    SplineTrajectory,
    Tolerances,
    TrajectoryGoal,
    TrajectoryPoints,
    check_points,
)
from scara_ros.core.outcome import ErrorCode, Outcome, Verdict
from scara_ros.core.owner.arm_controller import ArmController, ArmSnapshot, Ticket
from scara_ros.ros.checked_goals import CheckedGoals
from scara_ros.ros.convert import joint_order, set_time
from scara_ros.ros.goals import RESULT_TIMEOUT_SEC, AcceptedGoals
from scara_ros.ros.listened import Listened


class TrajectoryController:
    """Turns FollowJointTrajectory goals and trajectories into commands to ``arm``.

    ``settings()`` gives the controller's live parameters; ``clock_offset()`` the node's
    clock minus the simulated time (s), to place header stamps in simulated time.
    """

    def __init__(
        self,
        node: Node,
        arm: ArmController,
        settings: Callable[[], ControllerSettings],
        clock_offset: Callable[[], float],
    ) -> None:
        self.node, self.arm = node, arm
        self.settings, self.clock_offset = settings, clock_offset
        self.checked = CheckedGoals()  # of each accepted request: its goal or refusal
        self.accepted = AcceptedGoals(node, arm)
        name = settings().name
        ActionServer(
            node,
            FollowJointTrajectory,
            f"{name}/follow_joint_trajectory",
            execute_callback=self.execute,
            goal_callback=self.check_goal,
            handle_accepted_callback=self.start,
            cancel_callback=lambda _: CancelResponse.ACCEPT,
            result_timeout=RESULT_TIMEOUT_SEC,
            callback_group=ReentrantCallbackGroup(),
        )
        node.create_subscription(
            JointTrajectory,
            f"{name}/joint_trajectory",
            self.on_trajectory,
            10,
            callback_group=MutuallyExclusiveCallbackGroup(),
        )
        self.state_pub = node.create_publisher(
            JointTrajectoryControllerState, f"{name}/controller_state", 10
        )
        node.create_service(QueryTrajectoryState, f"{name}/query_state", self.query_state)
        self.state_slot = -1  # the last published stamp in units of the state period
        self.state_listened = Listened(self.state_pub)
        self.state_msg = JointTrajectoryControllerState(  # refilled by the physics thread
            joint_names=list(JOINT_NAMES), speed_scaling_factor=1.0
        )

    # --- goals -------------------------------------------------------------------------------

    def goal_of(self, request: FollowJointTrajectory.Goal) -> TrajectoryGoal | Verdict:
        """The checked goal of a request, or its refusal."""
        snapshot, settings = self.arm.snapshot, self.settings()
        if snapshot.stopped:
            return Verdict(ErrorCode.INVALID_GOAL, snapshot.stopped)
        if request.multi_dof_trajectory.points:
            return Verdict(ErrorCode.INVALID_JOINTS, "the arm has no multi-DOF joints")
        points = self.points_of(request.trajectory, snapshot, settings)
        if isinstance(points, Verdict):
            return points
        path = _tolerances(request.path_tolerance, settings.path)
        goal = _tolerances(request.goal_tolerance, settings.goal)
        if isinstance(path, Verdict) or isinstance(goal, Verdict):
            return path if isinstance(path, Verdict) else goal
        goal_time = _seconds(request.goal_time_tolerance) or settings.goal_time
        return self.timed(request.trajectory, points, path, goal, goal_time)

    def points_of(
        self, trajectory: JointTrajectory, snapshot: ArmSnapshot, settings: ControllerSettings
    ) -> TrajectoryPoints | Verdict:
        """The trajectory's points for joint1..joint4 (missing joints hold), or a refusal."""
        names = list(trajectory.joint_names)
        order = joint_order(names, settings.allow_partial_joints_goal, "allow_partial_joints_goal")
        if isinstance(order, Verdict):
            return order
        if not trajectory.points:
            return Verdict(ErrorCode.INVALID_GOAL, "the trajectory has no points")
        fields = []
        for field in ("positions", "velocities", "accelerations"):
            values = _field(trajectory.points, field, len(names))
            if isinstance(values, Verdict):
                return values
            fields.append(values)
        held = (snapshot.reference.position, np.zeros(4), np.zeros(4))
        positions, velocities, accelerations = (
            None if values is None else _all_joints(values, order, rest)
            for values, rest in zip(fields, held, strict=True)
        )
        if positions is None:
            return Verdict(ErrorCode.INVALID_GOAL, "every point needs positions")
        times = np.array([_seconds(p.time_from_start) for p in trajectory.points])
        points = TrajectoryPoints(times, positions, velocities, accelerations)
        checked = check_points(snapshot.limits.model, points)
        return points if checked.success else checked

    def timed(
        self,
        trajectory: JointTrajectory,
        points: TrajectoryPoints,
        path: Tolerances,
        goal: Tolerances,
        goal_time: float,
    ) -> TrajectoryGoal | Verdict:
        """The goal starting at ``header.stamp`` (zero: now); points already past are
        dropped; OLD_HEADER_TIMESTAMP if none is left, INVALID_GOAL if it would end later
        than ``motion.max_duration`` from now."""
        stamp = _seconds(trajectory.header.stamp)
        delay = 0.0
        if stamp > 0.0:
            delay = stamp - (self.arm.snapshot.time + self.clock_offset())
        if delay < 0.0:
            future = points.times + delay > 0.0
            if not future.any():
                ended = -(points.times[-1] + delay)
                return Verdict(
                    ErrorCode.OLD_HEADER_TIMESTAMP,
                    f"the trajectory ended {ended:.3f} s ago (header.stamp {stamp:.3f} s)",
                )
            points = TrajectoryPoints(
                points.times[future] + delay,
                points.positions[future],
                None if points.velocities is None else points.velocities[future],
                None if points.accelerations is None else points.accelerations[future],
            )
            delay = 0.0
        longest = self.arm.snapshot.limits.max_duration
        if delay + points.times[-1] > longest:
            return Verdict(
                ErrorCode.INVALID_GOAL,
                f"the trajectory ends {delay + points.times[-1]:g} s from now, beyond"
                f" motion.max_duration = {longest:g} s",
            )
        start = self.arm.snapshot.reference  # plan here, not in the physics loop
        spline = SplineTrajectory.through(start, points)
        return TrajectoryGoal(points, path, goal, goal_time, delay, spline, start)

    def check_goal(self, request: FollowJointTrajectory.Goal) -> GoalResponse:
        """Accept every goal; one that cannot be followed is aborted with its error code."""
        goal = self.goal_of(request)
        if isinstance(goal, Verdict):
            self.node.get_logger().warn(f"follow_joint_trajectory refused: {goal.reason}")
        self.checked.keep(request, goal)
        return GoalResponse.ACCEPT

    def start(self, handle: ServerGoalHandle) -> None:
        goal = self.checked.take(handle.request)
        if goal is None:
            goal = self.goal_of(handle.request)
        if isinstance(goal, Verdict):
            snapshot = self.arm.snapshot
            outcome = Outcome(goal.code, goal.reason, snapshot.time, snapshot.position)
            ticket = Ticket.ended(outcome)
        else:
            ticket = self.arm.follow_joint_trajectory(goal)
        self.accepted.start(handle, ticket)

    def execute(self, handle: ServerGoalHandle) -> FollowJointTrajectory.Result:
        outcome = self.accepted.execute(
            handle, lambda: 1.0 / self.settings().action_monitor_rate, self.publish_feedback
        )
        if outcome is None:
            return FollowJointTrajectory.Result(
                error_code=ErrorCode.INVALID_GOAL, error_string="the simulator is shutting down"
            )
        code = ErrorCode.SUCCESSFUL if outcome.canceled else outcome.code  # as JTC reports
        return FollowJointTrajectory.Result(error_code=int(code), error_string=outcome.reason)

    def publish_feedback(self, handle: ServerGoalHandle, ticket: Ticket) -> None:
        snapshot = self.arm.snapshot
        if snapshot.goal is None or snapshot.goal.ticket is not ticket:
            return
        desired, actual, error = _points(snapshot)
        feedback = FollowJointTrajectory.Feedback(
            joint_names=list(JOINT_NAMES), desired=desired, actual=actual, error=error
        )
        feedback.header.stamp = self.node.get_clock().now().to_msg()
        handle.publish_feedback(feedback)

    # --- topics and the service --------------------------------------------------------------

    def on_trajectory(self, msg: JointTrajectory) -> None:
        """Follow a trajectory as a goal with the default tolerances, without a result."""
        settings = self.settings()
        points = self.points_of(msg, self.arm.snapshot, settings)
        goal = points
        if not isinstance(points, Verdict):
            goal = self.timed(msg, points, settings.path, settings.goal, settings.goal_time)
        if isinstance(goal, Verdict):
            self.node.get_logger().warn(
                f"joint_trajectory refused: {goal.reason}", throttle_duration_sec=1.0
            )
            return
        self.arm.follow_joint_trajectory(goal)

    def publish_state(self, snapshot: ArmSnapshot, stamp_ns: int) -> None:
        """Publish controller_state, stamped ``stamp_ns`` (ns), if one is due
        (state_publish_rate).

        Called by the physics thread with each joint state, so at most at their rate: a timer
        would wake the executor, whose wait-set rebuild costs more than the message.
        """
        if not self.state_listened():
            return  # nobody listens: a fleet's arms skip the costly message
        slot = stamp_ns * self.settings().state_publish_rate // 1_000_000_000
        if slot == self.state_slot:
            return  # not due
        self.state_slot = slot
        state = self.state_msg
        _fill_points((state.reference, state.feedback, state.error), snapshot)
        state.output.effort = array("d", snapshot.effort)
        set_time(state.header.stamp, stamp_ns)
        self.state_pub.publish(state)

    def query_state(
        self, request: QueryTrajectoryState.Request, response: QueryTrajectoryState.Response
    ) -> QueryTrajectoryState.Response:
        """The reference of the running trajectory at ``request.time`` (the node's clock)."""
        snapshot = self.arm.snapshot
        if snapshot.plan is None:
            response.success, response.message = False, "no trajectory is active"
            return response
        plan, start = snapshot.plan
        when = _seconds(request.time) - self.clock_offset() - start
        sample = plan.sample(when)
        response.success = True
        response.name = list(JOINT_NAMES)
        response.position = sample.position.tolist()
        response.velocity = sample.velocity.tolist()
        response.acceleration = sample.acceleration.tolist()
        return response


def _field(points, field: str, count: int) -> np.ndarray | Verdict | None:
    """(M, count) values of ``field`` of every point; None if no point gives it; else the
    refusal of the wrong lengths."""
    lengths = {len(getattr(point, field)) for point in points}
    if lengths == {0}:
        return None
    if lengths != {count}:
        reason = f"every point needs {count} {field} (one per joint name) or none, got {lengths}"
        return Verdict(ErrorCode.INVALID_GOAL, reason)
    return np.array([getattr(point, field) for point in points], dtype=float)


def _all_joints(values: np.ndarray, order: list[int | None], rest: np.ndarray) -> np.ndarray:
    """(M, 4) for joint1..joint4 from values in the goal's order; ``rest`` where not given."""
    columns = [
        values[:, k] if k is not None else np.full(len(values), rest[j])
        for j, k in enumerate(order)
    ]
    return np.stack(columns, axis=1)


def _tolerances(given, default: Tolerances) -> Tolerances | Verdict:
    """JointTolerance messages over ``default`` (0: default, -1: unchecked)."""
    requested = {}
    for tolerance in given:
        if tolerance.name not in JOINT_NAMES:
            reason = f"tolerance for {tolerance.name!r}, not one of {', '.join(JOINT_NAMES)}"
            return Verdict(ErrorCode.INVALID_JOINTS, reason)
        values = (tolerance.position, tolerance.velocity)
        if not all(map(math.isfinite, values)):
            return Verdict(ErrorCode.INVALID_GOAL, f"tolerance of {tolerance.name} is not finite")
        requested[JOINT_NAMES.index(tolerance.name)] = values
    return Tolerances.resolve(requested, default)


def _points(snapshot: ArmSnapshot) -> tuple[JointTrajectoryPoint, ...]:
    """Reference, arm and error (reference - arm) as trajectory points."""
    points = (JointTrajectoryPoint(), JointTrajectoryPoint(), JointTrajectoryPoint())
    _fill_points(points, snapshot)
    return points


def _fill_points(points: tuple[JointTrajectoryPoint, ...], snapshot: ArmSnapshot) -> None:
    """Refill (reference, arm, error) points from ``snapshot``."""
    reference, feedback, error = points
    want = snapshot.reference
    q, qd = np.array(snapshot.position), np.array(snapshot.velocity)
    _fill(reference, want.position, want.velocity, want.acceleration)
    _fill(feedback, q, qd)
    _fill(error, want.position - q, want.velocity - qd)


def _fill(point: JointTrajectoryPoint, *values: np.ndarray) -> None:
    """Set the point's positions, velocities and accelerations, as many as given."""
    for field, value in zip(("positions", "velocities", "accelerations"), values, strict=False):
        setattr(point, field, array("d", value))


def _seconds(value: Duration | Time) -> float:
    return value.sec + value.nanosec * 1e-9
