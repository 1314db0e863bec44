"""The one owner of a simulated arm: its simulation, motion reference and goals (no ROS).

Other threads never touch the arm. They submit commands (thread-safe, applied in order)
and read what the controller publishes: after every tick an immutable :class:`ArmSnapshot`,
and for every command a :class:`Ticket` that its :class:`Outcome` completes. Only the thread
that calls :meth:`ArmController.tick` and :meth:`ArmController.serve_until` (the physics
loop) changes anything.

A goal executes its plan, then settles (the plan is over but the arm is not yet within
``goal_tolerance``, for at most ``settle_time`` s), then ends: succeeded; aborted (settle
time over; preempted by a newer goal, a trajectory, a velocity command or a reset; the
simulation stopped); or canceled (a cancel brakes the reference within the limits, and the
goal is canceled once that is at rest). Every new motion starts from the current reference,
so a preemption keeps the reference smooth. Joint vectors are (rad, rad, m, rad).

The controller drives any :class:`SimulatedArm`: one :class:`ArmSimulation`, or one arm of a
fleet (``FleetArm``). A tick is two halves for the fleet's sake: ``start_tick`` hands the
arm its steps and ``finish_tick`` judges the goal from the state they reached. A single arm
integrates in the first half; a fleet's arm, inside ``FleetSimulation.batch()``, only
schedules its steps, and all arms are integrated together when the batch closes, between
the halves (:class:`~scara_ros.core.owner.fleet_controller.FleetController`). :meth:`tick`
runs both halves at once.
"""

from __future__ import annotations

import math
import queue
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from scara_ros.core.motion.joint_trajectory import SplineTrajectory, Tolerances, TrajectoryGoal
from scara_ros.core.motion.limits import MotionLimits
from scara_ros.core.motion.linear_move import LinearGoal
from scara_ros.core.motion.linear_path import LinearPath
from scara_ros.core.motion.plan import Plan, PlanResult
from scara_ros.core.motion.planner import plan_move, planner_for
from scara_ros.core.motion.reference import MotionSource
from scara_ros.core.motion.velocity_follower import VelocityFollower
from scara_ros.core.outcome import ErrorCode, Outcome, Verdict
from scara_ros.core.physics.computed_torque import ComputedTorqueGains
from scara_ros.core.physics.payload import Payload, check_payload
from scara_ros.core.physics.simulation import (
    Reference,
    SimulationSettings,
    fault_reason,
)
from scara_ros.core.sample import JointSample


class SimulatedArm(Protocol):
    """What the owner needs of a simulated arm (an ArmSimulation or a fleet's FleetArm).

    ``advance`` steps it ``steps`` times tracking a reference or holding its last command,
    and says '' or why it stopped (a fleet's arm inside a batch: once the batch closes);
    ``failure`` is that reason, set by the owner on a fault of its own; ``at_fixed_point``
    the steps of a batch that leave the held arm unchanged (0: unknown).
    """

    failure: str

    @property
    def settings(self) -> SimulationSettings: ...

    @property
    def time(self) -> float: ...

    @property
    def at_fixed_point(self) -> int: ...

    @property
    def state(self) -> tuple[list[float], list[float], list[float]]: ...

    @property
    def payload(self) -> Payload: ...

    def set_payload(self, payload: Payload) -> None: ...

    def reset(self) -> None: ...

    def reconfigure(self, gains: ComputedTorqueGains, settings: SimulationSettings) -> None: ...

    def advance(self, steps: int, reference: Reference | None = None) -> str: ...


class Ticket:
    """The outcome of one submitted command, once the controller has finished with it."""

    def __init__(self) -> None:
        self._done = threading.Event()
        self._lock = threading.Lock()  # guards the callbacks against a concurrent end
        self._callbacks: list[Callable[[Outcome], None]] = []
        self._outcome: Outcome | None = None

    @classmethod
    def ended(cls, outcome: Outcome) -> Ticket:
        """A ticket that has its outcome already."""
        ticket = cls()
        ticket._complete(outcome)
        return ticket

    def wait(self, timeout: float | None = None) -> Outcome | None:
        """The outcome, waiting up to ``timeout`` s (None: for ever); None if not yet."""
        return self._outcome if self._done.wait(timeout) else None

    def then(self, callback: Callable[[Outcome], None]) -> None:
        """Call ``callback(outcome)`` when the outcome comes (at once if it has come), in
        the thread that ends the ticket: keep it short."""
        with self._lock:
            if not self._done.is_set():
                self._callbacks.append(callback)
                return
        callback(self._outcome)

    def _complete(self, outcome: Outcome) -> None:
        with self._lock:
            if self._done.is_set():  # the first outcome is final
                return
            self._outcome = outcome
            self._done.set()
            callbacks, self._callbacks = self._callbacks, []
        for callback in callbacks:
            callback(outcome)


@dataclass(frozen=True, eq=False)
class MoveGoal:
    """A checked joint goal: ``target``, ``mode`` and ``scaling`` in (0, 1]."""

    target: np.ndarray
    mode: str
    scaling: float

    def plan_from(self, limits: MotionLimits, current: JointSample) -> PlanResult:
        return plan_move(limits, current, self.target, self.mode, self.scaling)

    def joint_tolerance(self, limits: MotionLimits) -> np.ndarray:
        """(4,) how close each joint must come to the target (rad or m)."""
        return np.full(4, limits.goal_tolerance)


@dataclass(frozen=True, eq=False)
class Planned:
    """A plan made from reference ``start`` by another thread; reused if that is still the
    reference when the command is applied, else planned again from there."""

    result: PlanResult
    start: JointSample


@dataclass(frozen=True, eq=False)
class GoalFeedback:
    """Progress of the active goal (``ticket``): reference and arm positions, the moving
    joint (1-4, sequential; -1: all), and the share of the plan's time gone (0 to 1)."""

    ticket: Ticket
    desired: tuple[float, ...]
    actual: tuple[float, ...]
    active_joint: int
    progress: float


@dataclass(frozen=True, eq=False)
class ArmSnapshot:
    """The arm after a tick: simulated ``time`` (s), joint state and efforts (N m, N m, N,
    N m), the motion ``reference`` (where new plans start), the limits in force, why the
    simulation stopped ('' while it runs), the active goal's feedback, the plan the
    reference follows with its start (simulated s), if any, the payload carried and the
    controller's model of it (``control.payload_model``)."""

    time: float
    position: tuple[float, ...]
    velocity: tuple[float, ...]
    effort: tuple[float, ...]
    reference: JointSample
    limits: MotionLimits
    integrator: str
    paused: bool
    failure: str
    goal: GoalFeedback | None
    plan: tuple[Plan | SplineTrajectory | LinearPath, float] | None  # the reference's, its start
    payload: Payload
    payload_model: str

    @property
    def stopped(self) -> str:
        """'' while the simulation runs; else why motion is refused until a reset."""
        return stopped_reason(self.failure)

    def at(self, time: float) -> ArmSnapshot:
        """This snapshot at simulated ``time`` (s): an arm holding still.

        A copy of the fields, not a call of ``__init__``: a frozen dataclass sets each field
        through ``object.__setattr__``, twice the cost, and a fleet makes one per held arm per
        tick."""
        held = object.__new__(ArmSnapshot)
        held.__dict__.update(self.__dict__, time=time)
        return held


def stopped_reason(failure: str) -> str:
    """Why motion is refused after ``failure`` ('' if there is none)."""
    return f"the simulation has stopped ({failure}); call scara/reset" if failure else ""


@dataclass(eq=False)
class _ActiveGoal:
    """A goal being executed: its reference from ``start_time`` (simulated s), the bounds
    on the arm's error along it (None: unchecked) and at its end, and how long after the end
    the arm may take to come within them (s; inf: no limit)."""

    ticket: Ticket
    plan: Plan | SplineTrajectory | LinearPath
    start_time: float
    path: Tolerances | None
    goal: Tolerances
    settle_time: float
    settle_name: str  # the parameter that set settle_time, for the reason
    canceling: bool = False


# the controller a command is for, its application, its ticket, its arguments
Command = tuple["ArmController", Callable[..., Outcome | None], Ticket, tuple]
Inbox = queue.SimpleQueue  # of Command, or None to wake the loop


class ArmController:
    """Owns one :class:`SimulatedArm` and its motion under ``limits``; see the module."""

    def __init__(
        self,
        simulation: SimulatedArm,
        limits: MotionLimits,
        inbox: Inbox | None = None,
    ) -> None:
        """``inbox``: shared by the controllers of a fleet's arms, one loop serving them."""
        self.simulation, self.limits = simulation, limits
        self.motion = MotionSource(
            VelocityFollower(limits, simulation.settings.dt), simulation.state[0]
        )
        self.paused = False
        # between a tick's halves: whether the arm was handed steps, and along a reference
        self._stepping = self._tracking = False
        self._inbox: Inbox = queue.SimpleQueue() if inbox is None else inbox
        self._active: _ActiveGoal | None = None
        self._publish()

    # --- commands: any thread ------------------------------------------------------------

    def start_goal(self, goal: MoveGoal | LinearGoal, planned: Planned | None = None) -> Ticket:
        """Move to ``goal`` (preempting the active goal); the ticket ends with the goal."""
        return self._submit(self._start_goal, goal, planned)

    def cancel(self, goal: Ticket) -> Ticket:
        """Brake the goal of ticket ``goal`` to rest; it ends canceled then."""
        return self._submit(self._cancel, goal)

    def follow_joint_trajectory(self, goal: TrajectoryGoal) -> Ticket:
        """Follow ``goal``'s spline through its points, as a trajectory controller does; the
        ticket ends with the goal (preempting the active one)."""
        return self._submit(self._follow_joint_trajectory, goal)

    def follow_trajectory(self, planned: Planned, times: Sequence[float] | None) -> Ticket:
        """Follow waypoints planned (with requested ``times``, s) from a recent reference."""
        return self._submit(self._follow_trajectory, planned, times)

    def command_velocity(self, velocity: Sequence[float]) -> Ticket:
        """Follow joint velocities (per s) until they time out; preempts the active goal."""
        return self._submit(self._command_velocity, velocity)

    def reset(self) -> Ticket:
        """Back to the initial positions at rest, time 0, running, holding them, with no
        payload."""
        return self._submit(self._reset)

    def pause(self, paused: bool) -> Ticket:
        """Stop (True) or resume (False) the physics; snapshots keep coming."""
        return self._submit(self._pause, paused)

    def step(self, steps: int) -> Ticket:
        """Advance the paused arm ``steps`` physics steps (1 to one simulated second)."""
        return self._submit(self._step, steps)

    def set_payload(self, payload: Payload) -> Ticket:
        """Carry ``payload`` from the next step on (mass 0: none), if within the bounds."""
        return self._submit(self._set_payload, payload)

    def reconfigure(
        self, gains: ComputedTorqueGains, settings: SimulationSettings, limits: MotionLimits
    ) -> Ticket:
        """Use checked ``gains``, ``settings`` (the same dt) and ``limits`` from the next step."""
        return self._submit(self._reconfigure, gains, settings, limits)

    def _submit(self, apply: Callable[..., Outcome | None], *args) -> Ticket:
        ticket = Ticket()
        self._inbox.put((self, apply, ticket, args))
        return ticket

    def wake(self) -> None:
        """End a :meth:`serve_until` now (to stop the loop)."""
        self._inbox.put(None)

    # --- the physics loop ----------------------------------------------------------------

    def tick(self, steps: int) -> ArmSnapshot:
        """Apply the commands waiting, step ``steps`` times unless paused, and publish."""
        self.apply_commands()
        self.start_tick(steps)
        return self.finish_tick()

    def start_tick(self, steps: int) -> None:
        """The first half of :meth:`tick`, after its commands: hand the arm ``steps`` steps
        unless paused (a fleet's arm integrates them with the others when the fleet's batch
        closes, before :meth:`finish_tick`; see the module)."""
        self._stepping = not self.paused and self._guarded(self._start_advance, steps) is None

    def finish_tick(self) -> ArmSnapshot:
        """The second half of :meth:`tick`: update the goal from the new state; publish."""
        if self._stepping:
            self._guarded(self._finish_advance)
        self._publish()
        return self.snapshot

    def holds_still(self, steps: int) -> bool:
        """True if a tick of ``steps`` would only advance this arm's time: it runs, holds a
        fixed point of its step batch, and has no reference to follow and no goal (whether
        a command waits is the caller's to know)."""
        return (
            self._active is None
            and not self.paused
            and not self.motion.active
            and not self.simulation.failure
            and self.simulation.at_fixed_point == steps
        )

    def time_passed(self) -> ArmSnapshot:
        """The snapshot after a tick of an arm that :meth:`holds_still`, its commands
        applied, in which only its simulation's time advanced (a fleet advances the time of
        all such arms at once)."""
        self.snapshot = self.snapshot.at(self.simulation.time)
        return self.snapshot

    def serve_until(self, deadline: float) -> ArmSnapshot:
        """Apply commands as they come, without stepping, until the wall-clock ``deadline``
        (``time.monotonic()``, s) or a :meth:`wake`; sleeps while none come."""
        while (timeout := deadline - time.monotonic()) > 0.0:
            try:
                command = self._inbox.get(timeout=timeout)
            except queue.Empty:
                break
            if command is None:
                break
            for owner in {_apply(command), *self.apply_commands()}:
                owner._publish()
        return self.snapshot

    def apply_commands(self) -> set[ArmController]:
        """Apply every command waiting (in a fleet, for any arm); the controllers they were
        for."""
        owners = set()
        while True:
            try:
                command = self._inbox.get_nowait()
            except queue.Empty:
                return owners
            if command is not None:
                owners.add(_apply(command))

    def _guarded(self, apply: Callable[..., Outcome | None], *args) -> Outcome | None:
        """``apply(*args)``; an exception stops the simulation (a fault, reported)."""
        try:
            return apply(*args)
        except Exception as error:
            simulation = self.simulation
            simulation.failure = simulation.failure or fault_reason(simulation.time, error)
            self._update_goal()
            return self._outcome(ErrorCode.STOPPED, stopped_reason(simulation.failure))

    def _advance(self, steps: int) -> None:
        self._start_advance(steps)
        self._finish_advance()

    def _start_advance(self, steps: int) -> None:
        self._tracking = self.motion.active
        self.simulation.advance(steps, self.motion if self._tracking else None)

    def _finish_advance(self) -> None:
        if self._tracking:
            self.motion.observe(self.simulation.state[0])
        self._update_goal()

    def _publish(self) -> None:
        simulation = self.simulation
        q, qd, effort = simulation.state
        self.snapshot = ArmSnapshot(
            simulation.time,
            tuple(q),
            tuple(qd),
            tuple(effort),
            self.motion.current(),
            self.limits,
            simulation.settings.integrator,
            self.paused,
            simulation.failure,
            self._feedback(q),
            (self.motion.plan, self.motion.start_time) if self.motion.plan else None,
            simulation.payload,
            simulation.settings.payload_model,
        )

    def _feedback(self, q: Sequence[float]) -> GoalFeedback | None:
        active = self._active
        if active is None:
            return None
        plan, elapsed = active.plan, self.simulation.time - active.start_time
        return GoalFeedback(
            active.ticket,
            tuple(self.motion.current().position.tolist()),
            tuple(q),
            plan.active_joint(elapsed),
            min(elapsed / plan.duration, 1.0) if plan.duration > 0 else 1.0,
        )

    # --- the goal state machine ----------------------------------------------------------

    def _update_goal(self) -> None:
        """End the active goal if it has succeeded, failed or come to rest canceled."""
        active = self._active
        if active is None:
            return
        if self.simulation.failure:
            self._end_goal(ErrorCode.STOPPED, stopped_reason(self.simulation.failure))
        elif active.canceling:
            if self.motion.at_rest:
                self._end_goal(ErrorCode.CANCELED, "canceled: the arm is at rest")
        else:
            self._judge(active)

    def _judge(self, active: _ActiveGoal) -> None:
        """Path tolerance while the reference runs; at its end success within the goal
        tolerance, failure when the settle time is over too."""
        q, qd = self.simulation.state[:2]
        elapsed = self.simulation.time - active.start_time
        plan = active.plan
        if elapsed < plan.duration:
            if active.path is not None and elapsed >= 0.0:
                violation = active.path.violation(self.motion.current(), q, qd, "path")
                if violation:
                    self.motion.brake()
                    self._end_goal(ErrorCode.PATH_TOLERANCE_VIOLATED, violation)
            return
        violation = active.goal.violation(plan.sample(plan.duration), q, qd, "goal")
        if not violation:
            self._end_goal(ErrorCode.SUCCESSFUL, "reached the target")
        elif elapsed >= plan.duration + active.settle_time:
            self._end_goal(
                ErrorCode.GOAL_TOLERANCE_VIOLATED,
                f"{violation} after {active.settle_name} = {active.settle_time:g} s",
            )

    def _end_goal(self, code: ErrorCode, reason: str) -> None:
        active, self._active = self._active, None
        motion = self.motion
        outcome = self._outcome(code, reason, motion.max_error, deviation=motion.max_deviation)
        active.ticket._complete(outcome)

    def _preempt(self, by: str) -> None:
        if self._active is not None:
            self._end_goal(ErrorCode.PREEMPTED, f"preempted by {by}")

    def _outcome(
        self, code: ErrorCode, reason: str, error: float = 0.0, late=(), deviation: float = 0.0
    ) -> Outcome:
        position = tuple(self.simulation.state[0])
        return Outcome(code, reason, self.simulation.time, position, error, late, deviation)

    def _refusal(self) -> Outcome | None:
        """The outcome of any motion command while the simulation is stopped."""
        reason = stopped_reason(self.simulation.failure)
        return self._outcome(ErrorCode.STOPPED, reason) if reason else None

    # --- what each command does (the physics loop) ---------------------------------------

    def _start_goal(self, ticket: Ticket, goal: MoveGoal | LinearGoal, planned: Planned | None):
        refusal = self._refusal()
        if refusal:
            return refusal
        current = self.motion.current()
        if planned is not None and planned.start is current:
            result = planned.result
        else:
            result = goal.plan_from(self.limits, current)
        if not result.success:
            return self._outcome(result.code, f"could not be planned: {result.reason}")
        limits = self.limits
        goal_tolerance = Tolerances(goal.joint_tolerance(limits), np.full(4, math.inf))
        self._start(
            ticket,
            result.plan,
            0.0,
            None,
            goal_tolerance,
            limits.settle_time,
            "motion.settle_time",
        )
        return None  # the ticket ends with the goal

    def _follow_joint_trajectory(self, ticket: Ticket, goal: TrajectoryGoal):
        refusal = self._refusal()
        if refusal:
            return refusal
        spline = goal.spline_from(self.motion.current())
        settle = goal.goal_time if goal.goal_time > 0.0 else math.inf
        path = goal.path if goal.path.checked else None
        self._start(ticket, spline, goal.start_delay, path, goal.goal, settle, "goal_time")
        return None

    def _start(
        self,
        ticket: Ticket,
        plan: Plan | SplineTrajectory | LinearPath,
        delay: float,
        path: Tolerances | None,
        goal: Tolerances,
        settle_time: float,
        settle_name: str,
    ) -> None:
        """Make ``plan`` the reference from ``delay`` s on, preempting the active goal."""
        self._preempt("a newer goal")
        start_time = self.simulation.time + delay
        self.motion.follow_plan(plan, start_time)
        self._active = _ActiveGoal(ticket, plan, start_time, path, goal, settle_time, settle_name)
        self._update_goal()  # a zero-length plan to where the arm is succeeds at once

    def _cancel(self, ticket: Ticket, goal: Ticket) -> Outcome:
        active = self._active
        if active is None or active.ticket is not goal:
            return self._outcome(ErrorCode.REFUSED, "the goal is not active")
        if not active.canceling:
            active.canceling = True
            self.motion.brake()
            self._update_goal()
        return self._outcome(ErrorCode.SUCCESSFUL, "canceling")

    def _follow_trajectory(
        self, ticket: Ticket, planned: Planned, times: Sequence[float] | None
    ) -> Outcome:
        refusal = self._refusal()
        if refusal:
            return refusal
        current, result = self.motion.current(), planned.result
        if planned.start is not current:
            result = planner_for(self.limits).restart(result, current, times)
        if not result.success:
            return self._outcome(result.code, result.reason)
        self._preempt("a joint_trajectory")
        self.motion.follow_plan(result.plan, self.simulation.time)
        return self._outcome(ErrorCode.SUCCESSFUL, "", late=result.late)

    def _command_velocity(self, ticket: Ticket, velocity: Sequence[float]) -> Outcome:
        refusal = self._refusal()
        if refusal:
            return refusal
        self._preempt("a joint velocity command")
        problem = self.motion.follow_velocity(velocity)
        return self._outcome(ErrorCode.REFUSED if problem else ErrorCode.SUCCESSFUL, problem)

    def _reset(self, ticket: Ticket) -> Outcome:
        self.simulation.reset()
        self._preempt("a reset")
        self.motion.hold(self.simulation.state[0])
        return self._outcome(ErrorCode.SUCCESSFUL, "reset to the initial state")

    def _pause(self, ticket: Ticket, paused: bool) -> Outcome:
        self.paused = paused
        return self._outcome(ErrorCode.SUCCESSFUL, "paused" if paused else "running")

    def _step(self, ticket: Ticket, steps: int) -> Outcome:
        most = round(1.0 / self.simulation.settings.dt)  # one simulated second per call
        if not self.paused:
            reason = "the simulation is running: pause it first (scara/pause)"
        elif not 1 <= steps <= most:
            reason = f"steps = {steps} must be from 1 to {most} (one simulated second)"
        else:
            self._advance(steps)
            reason = self.simulation.failure
        return self._outcome(ErrorCode.REFUSED if reason else ErrorCode.SUCCESSFUL, reason)

    def _set_payload(self, ticket: Ticket, payload: Payload) -> Outcome:
        verdict = check_payload(payload, self.simulation.settings.payload_limits)
        if verdict.success:
            self.simulation.set_payload(payload)
            verdict = Verdict(ErrorCode.SUCCESSFUL, f"carrying {payload.describe()}")
        return self._outcome(verdict.code, verdict.reason)

    def _reconfigure(
        self,
        ticket: Ticket,
        gains: ComputedTorqueGains,
        settings: SimulationSettings,
        limits: MotionLimits,
    ) -> Outcome:
        self.simulation.reconfigure(gains, settings)
        self.limits = limits
        self.motion.set_follower(VelocityFollower(limits, settings.dt))
        return self._outcome(ErrorCode.SUCCESSFUL, "")


def _apply(command: Command) -> ArmController:
    """Apply ``command`` in its controller and complete its ticket; that controller."""
    owner, apply, ticket, args = command
    outcome = owner._guarded(apply, ticket, *args)
    if outcome is not None:
        owner._guarded(ticket._complete, outcome)
    return owner
