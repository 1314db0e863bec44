"""Motion interfaces of the joint simulator: ruckig trajectories as actions and topics.

Actions ``scara/move_joints`` (MoveJoints) and ``scara/move_to_pose`` (MoveToPose), topics
``scara/joint_trajectory`` (JointTrajectory, executed point after point) and
``scara/joint_velocity_cmd`` (JointState velocities, followed with ruckig's velocity
interface). One motion runs at a time: a new goal or command preempts the running goal,
which is aborted with a message, and motion continues smoothly from the current reference.
Cancel brings the arm to rest within its limits. Goals that cannot be executed (planned
from the reference on arrival) are rejected and the reason is logged. Long plans are made
outside the physics lock, so no trajectory stalls the arm's loop or the services.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field

import numpy as np
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.action.server import ServerGoalHandle
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.node import Node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from scara_interfaces.action import MoveJoints, MoveToPose
from scara_ros.core.model import JOINT_NAMES, ScaraModel
from scara_ros.core.motion import MotionSource
from scara_ros.core.simulation import ArmSimulation
from scara_ros.core.trajectory import (
    MODES,
    MotionLimits,
    Plan,
    PlanResult,
    VelocityFollower,
    effective_velocity_scaling,
    plan_move,
    plan_waypoints,
    planner_for,
)
from scara_ros.nodes.convert import joint_vector, solve_pose

FEEDBACK_PERIOD_SEC = 0.05  # wall time between feedback messages
SETTLE_TIME_SEC = 1.0  # simulated time after the plan ends for the arm to settle


@dataclass
class Goal:
    """A validated request: joint target, mode and velocity scaling."""

    target: np.ndarray
    mode: str
    scaling: float


@dataclass
class Execution:
    """The plan of an accepted goal and its simulated start time (s)."""

    plan: Plan
    start_time: float
    ended_by: str = ""  # why the goal must abort: preempted, or the simulation stopped
    done: threading.Event = field(default_factory=threading.Event)


class MotionServer:
    """Feeds the simulation's reference from goals and commands; shares the node's lock."""

    def __init__(
        self,
        node: Node,
        simulation: ArmSimulation,
        lock: threading.Lock,
        model: ScaraModel,
        limits: MotionLimits,
    ) -> None:
        self.node, self.simulation, self.lock = node, simulation, lock
        self.model, self.limits = model, limits
        self.motion = MotionSource(
            VelocityFollower(limits, simulation.settings.dt), simulation.state[0]
        )
        self.active: tuple[ServerGoalHandle, Execution] | None = None
        self.start_failures: dict[bytes, str] = {}  # goal id: why its plan failed at start
        self.checked: dict[int, tuple] = {}  # id of an accepted request: (request, Goal)
        group = ReentrantCallbackGroup()
        for action, name in ((MoveJoints, "move_joints"), (MoveToPose, "move_to_pose")):
            ActionServer(
                node,
                action,
                f"scara/{name}",
                execute_callback=self.execute,
                goal_callback=self.check_goal,
                handle_accepted_callback=self.start,
                cancel_callback=lambda _: CancelResponse.ACCEPT,
                callback_group=group,
            )
        node.create_subscription(  # its own group: a long trajectory never delays a service
            JointTrajectory,
            "scara/joint_trajectory",
            self.on_trajectory,
            10,
            callback_group=MutuallyExclusiveCallbackGroup(),
        )
        node.create_subscription(JointState, "scara/joint_velocity_cmd", self.on_velocity, 10)

    def stopped(self) -> str:
        """'' while the simulation runs; else why motion is refused until a reset."""
        failure = self.simulation.failure
        return f"the simulation has stopped ({failure}); call scara/reset" if failure else ""

    def set_limits(self, model: ScaraModel, limits: MotionLimits) -> None:
        """Plan and follow with ``model`` and ``limits`` from now on (with the lock held)."""
        self.model, self.limits = model, limits
        self.motion.set_follower(VelocityFollower(limits, self.simulation.settings.dt))

    # --- goals -------------------------------------------------------------------------------

    def goal_of(self, request) -> Goal | str:
        """The joint target of a MoveJoints or MoveToPose request, or why it is refused."""
        stopped = self.stopped()
        if stopped:
            return stopped
        mode = request.mode or MODES[0]
        if mode not in MODES:
            return f"unknown mode {request.mode!r}, expected one of {', '.join(MODES)}"
        scaling, problem = effective_velocity_scaling(request.velocity_scaling)
        if problem:
            return problem
        if isinstance(request, MoveJoints.Goal):
            target, problem = joint_vector(self.model, request.positions, "positions")
            return problem or Goal(target, mode, scaling)
        with self.lock:
            seed = list(self.simulation.state[0])
        q, problem = solve_pose(
            self.model, request.position, request.yaw, request.elbow, seed=seed
        )
        return problem or Goal(np.array(q), mode, scaling)

    def check_goal(self, request) -> GoalResponse:
        """Accept a goal that can be planned from the reference now (this thread's planner);
        keep what it was checked as (one IK per MoveToPose) for :meth:`start`."""
        goal = self.goal_of(request)
        if not isinstance(goal, str):
            with self.lock:
                current = self.motion.current()
            result = plan_move(self.limits, current, goal.target, goal.mode, goal.scaling)
            if result.success:
                self.checked[id(request)] = (request, goal)
                return GoalResponse.ACCEPT
            goal = result.reason
        self.node.get_logger().warn(f"goal rejected: {goal}")
        return GoalResponse.REJECT

    def start(self, handle: ServerGoalHandle) -> None:
        """Plan the accepted goal from the current reference and make it the active one."""
        request, goal = self.checked.pop(id(handle.request), (None, None))
        if request is not handle.request:
            goal = self.goal_of(handle.request)
        if isinstance(goal, str):
            result = PlanResult(False, goal, None)
        else:
            with self.lock:
                current = self.motion.current()
                result = plan_move(self.limits, current, goal.target, goal.mode, goal.scaling)
                if result.success:
                    self.run_plan(result.plan, handle, "a newer goal")
        if not result.success:
            self.node.get_logger().error(f"goal aborted: {result.reason}")
            self.start_failures[bytes(handle.goal_id.uuid)] = result.reason
        handle.execute()

    def run_plan(self, plan: Plan, handle: ServerGoalHandle | None, by: str) -> None:
        """Start ``plan`` now, preempting the active goal (with the lock held)."""
        self.preempt(by)
        execution = Execution(plan, self.simulation.time)
        self.motion.follow_plan(plan, execution.start_time)
        if handle is not None:
            self.active = (handle, execution)

    def preempt(self, by: str) -> None:
        if self.active is not None:
            self.active[1].ended_by = f"preempted by {by}"
            self.active = None

    def execute(self, handle: ServerGoalHandle):
        """Publish feedback until the active goal ends; return its result."""
        with self.lock:
            execution = self.active[1] if self.active and self.active[0] is handle else None
        if execution is None:
            handle.abort()
            reason = self.start_failures.pop(bytes(handle.goal_id.uuid), "preempted at start")
            return _result(handle, False, f"could not be planned: {reason}", [], 0.0)
        while self.node.context.ok():
            time.sleep(FEEDBACK_PERIOD_SEC)
            with self.lock:
                outcome = self.progress(handle, execution)
            if outcome is not None:
                return outcome
        handle.abort()  # the physics has stopped: the goal cannot end otherwise
        return _result(handle, False, "the simulator is shutting down", [], 0.0)

    def progress(self, handle: ServerGoalHandle, execution: Execution):
        """Feedback now, or the result if the goal has ended (with the lock held)."""
        q = np.array(self.simulation.state[0])
        error = self.motion.max_error
        execution.ended_by = execution.ended_by or self.stopped()
        if execution.ended_by:
            if self.active is not None and self.active[1] is execution:
                self.active = None
            handle.abort()
            return _result(handle, False, execution.ended_by, q, error)
        if handle.is_cancel_requested:
            return self.cancel(handle, q, error)
        elapsed = self.simulation.time - execution.start_time
        plan = execution.plan
        message = _action(handle).Feedback(
            desired=plan.sample(elapsed).position.tolist(),
            actual=q.tolist(),
            active_joint=plan.active_joint(elapsed),
            progress=min(elapsed / plan.duration, 1.0) if plan.duration > 0 else 1.0,
        )
        handle.publish_feedback(message)
        offset = float(np.max(np.abs(q - plan.final)))
        if elapsed >= plan.duration and offset <= self.limits.goal_tolerance:
            self.active = None
            handle.succeed()
            return _result(handle, True, "reached the target", q, error)
        if elapsed >= plan.duration + SETTLE_TIME_SEC:
            self.active = None
            handle.abort()
            message = (
                f"final position off by {offset:.3g} beyond the goal tolerance"
                f" {self.limits.goal_tolerance}"
            )
            return _result(handle, False, message, q, error)
        return None

    def cancel(self, handle: ServerGoalHandle, q: np.ndarray, error: float):
        """Brake once; report the goal canceled when the arm's reference is at rest."""
        if self.active is not None and self.active[0] is handle:
            self.active = None
            self.motion.brake()
        if not self.motion.at_rest:
            return None
        handle.canceled()
        return _result(handle, False, "canceled: the arm is at rest", q, error)

    # --- topics ------------------------------------------------------------------------------

    def on_trajectory(self, msg: JointTrajectory) -> None:
        """Execute a joint trajectory point after point, keeping its times where possible.

        The plan is made outside the lock from the reference then; if the reference moved
        meanwhile, only the plan's first segment is planned again, under the lock.
        """
        logger = self.node.get_logger()
        stopped = self.stopped()
        if stopped:
            logger.warn(f"joint_trajectory refused: {stopped}", throttle_duration_sec=1.0)
            return
        order = _joint_order(list(msg.joint_names))
        if isinstance(order, str):
            logger.warn(f"joint_trajectory refused: {order}")
            return
        waypoints = [np.asarray(p.positions, dtype=float) for p in msg.points]
        if not waypoints or any(w.shape != (4,) for w in waypoints):
            logger.warn("joint_trajectory refused: every point needs 4 positions")
            return
        waypoints = np.array(waypoints)[:, order]
        times = [p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in msg.points]
        with self.lock:
            start = self.motion.current()
        result = plan_waypoints(self.limits, start, waypoints, times)
        if result.success:
            with self.lock:
                current = self.motion.current()
                if current is not start:
                    result = planner_for(self.limits).restart(result.plan, current, times)
                if result.success:
                    self.run_plan(result.plan, None, "a joint_trajectory")
        if not result.success:
            logger.warn(f"joint_trajectory refused: {result.reason}")
        elif result.late:
            logger.info(_late_summary(result, len(waypoints)))

    def on_velocity(self, msg: JointState) -> None:
        """Follow commanded joint velocities until they stop for the configured timeout."""
        order = _joint_order(list(msg.name))
        velocity = np.asarray(msg.velocity, dtype=float)
        problem = self.stopped() or (order if isinstance(order, str) else "")
        if not problem and velocity.shape != (4,):
            problem = f"{velocity.size} velocities for 4 joints"
        if not problem:
            with self.lock:
                self.preempt("a joint velocity command")
                problem = self.motion.follow_velocity(velocity[order])
        if problem:
            self.node.get_logger().warn(
                f"joint_velocity_cmd refused: {problem}", throttle_duration_sec=1.0
            )


def _late_summary(result: PlanResult, count: int) -> str:
    """One line for all the late points of a trajectory's plan."""
    latest = max(result.late, key=lambda late: late.delay)
    return (
        f"joint_trajectory: {len(result.late)} of {count} points arrive after their"
        f" time_from_start, which the limits do not allow; the latest, point {latest.index},"
        f" {latest.delay:.3f} s after its {latest.requested_time:.3f} s"
    )


def _joint_order(names: list[str]) -> list[int] | str:
    """Indices that reorder values given for ``names`` into joint1..joint4 (empty: as is)."""
    if not names:
        return list(range(len(JOINT_NAMES)))
    if sorted(names) != sorted(JOINT_NAMES):
        return f"joint names {names} must be {', '.join(JOINT_NAMES)}"
    return [names.index(name) for name in JOINT_NAMES]


def _action(handle: ServerGoalHandle):
    """The action type (MoveJoints or MoveToPose) of a goal."""
    return MoveJoints if isinstance(handle.request, MoveJoints.Goal) else MoveToPose


def _result(handle: ServerGoalHandle, success: bool, message: str, q, error: float):
    return _action(handle).Result(
        success=success, message=message, final_positions=list(q), max_tracking_error=error
    )
