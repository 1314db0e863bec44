"""What the simulated arm tracks: a held position, a planned trajectory (a joint plan, a
JTC spline or a straight line), or joint velocities.

:class:`MotionSource` is the reference input of a simulated arm's ``advance``: called at
every physics step with the simulated time, it returns (position, velocity, acceleration).
Replanning starts from :meth:`MotionSource.current`, the reference now, so a new goal
continues the motion smoothly. A straight line brakes along itself.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from scara_ros.core.motion.linear_path import LinearPath
from scara_ros.core.motion.plan import Plan
from scara_ros.core.motion.velocity_follower import VelocityFollower
from scara_ros.core.sample import JointSample

ZERO = np.zeros(4)
REST_SPEED = 1e-6  # rad/s or m/s: below this on every joint the velocity follower has stopped


class MotionSource:
    """The reference of one arm over simulated time; used by its owner's thread alone
    (:class:`~scara_ros.core.owner.arm_controller.ArmController`), so it takes no lock."""

    def __init__(self, follower: VelocityFollower, position: Sequence[float]) -> None:
        self.follower = follower
        self.hold(position)

    def hold(self, position: Sequence[float]) -> None:
        """Stand still at ``position`` (rad, rad, m, rad)."""
        self.plan: Plan | LinearPath | None = None
        self.following = False
        self.held = JointSample.at_rest(position)
        self.last = self.held
        self.elapsed = 0.0  # plan time (s) of the last sample
        self.max_error = self.max_deviation = 0.0

    def follow_plan(self, plan: Plan | LinearPath, start_time: float) -> None:
        """Track ``plan`` from simulated time ``start_time`` (s), then hold its end."""
        self.plan, self.start_time, self.following = plan, start_time, False
        self.elapsed = self.max_error = self.max_deviation = 0.0

    def follow_velocity(self, qdot: Sequence[float]) -> str:
        """Track joint velocities from the current reference on; '' or why refused."""
        if not self.following:
            self.follower.reset(self.last)
            self.plan, self.following = None, True
        return self.follower.set_target_velocity(qdot)

    def set_follower(self, follower: VelocityFollower) -> None:
        """Follow joint velocities with ``follower`` (new limits) from now on; one that is
        following carries on from the current reference, braking until the next command."""
        self.follower = follower
        if self.following:
            follower.reset(self.last)

    def brake(self) -> None:
        """Come to rest as fast as the limits allow, from the current reference: along the
        line if it follows one, else each joint within its limits."""
        if isinstance(self.plan, LinearPath):
            self.plan = self.plan.braked(self.elapsed)
        else:
            self.follow_velocity(ZERO)

    @property
    def active(self) -> bool:
        """Whether the reference changes over time (a plan or velocity following runs)."""
        return self.plan is not None or self.following

    @property
    def at_rest(self) -> bool:
        """No plan runs, and the velocity follower, if it follows, has stopped."""
        if self.plan is not None:
            return False
        return not self.following or bool(np.all(np.abs(self.last.velocity) < REST_SPEED))

    def current(self) -> JointSample:
        """The reference at the last sampled time: where a new plan starts."""
        return self.last

    def observe(self, position: Sequence[float]) -> None:
        """Record how far the arm at ``position`` is from the last reference, and its tool
        from the line if it follows one (m)."""
        error = float(np.max(np.abs(np.asarray(position) - self.last.position)))
        self.max_error = max(self.max_error, error)
        if isinstance(self.plan, LinearPath):
            deviation = self.plan.deviation(self.elapsed, position)
            self.max_deviation = max(self.max_deviation, deviation)

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The reference at simulated time ``t`` (s); advances the follower by one step."""
        if self.plan is not None:
            self.elapsed = t - self.start_time
            self.last = self.plan.sample(self.elapsed)
            if self.elapsed >= self.plan.duration:
                self.held, self.plan = JointSample.at_rest(self.plan.final), None
        elif self.following:
            self.last = self.follower.step()
            if self.at_rest:
                self.held, self.following = JointSample.at_rest(self.last.position), False
        else:
            self.last = self.held
        return self.last.position, self.last.velocity, self.last.acceleration
