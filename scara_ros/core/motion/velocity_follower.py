"""Joint velocity commands followed within the joint limits: online ruckig (no ROS)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import ruckig

from scara_ros.core.motion.limits import MotionLimits
from scara_ros.core.motion.ruckig_calls import (
    DOFS,
    ZEROS,
    checked_state,
    joint_list,
    set_current,
    velocity_input,
    with_nudged_jerk,
)
from scara_ros.core.outcome import RefusedError
from scara_ros.core.params import ConfigError
from scara_ros.core.sample import JointSample


class VelocityFollower:
    """Tracks commanded joint velocities in steps of ``dt`` (s): online ruckig, velocity mode.

    Commands are scaled down as a whole, keeping their direction, until every |qdot_i| <=
    max_velocity_i. Each joint changes speed as fast as its acceleration and jerk limits
    allow (no synchronisation, so that no joint brakes later than it could). Limit rule: a
    joint's target velocity towards a position limit becomes 0 whenever, after this step,
    braking at full acceleration and jerk would no longer stop it inside that limit; so a
    joint that starts where it can stop always stops at or before its limits. Commands away
    from a limit always pass. ``velocity_command_timeout`` s after the last command the
    target becomes 0 and the arm comes to rest. ``time`` (s) counts the steps since reset.
    Starts at rest at the origin, clipped into the limits; not thread-safe.
    """

    def __init__(self, limits: MotionLimits, dt: float) -> None:
        if not (math.isfinite(dt) and dt > 0.0):
            raise ConfigError(f"velocity follower step dt = {dt} s must be finite and > 0")
        self.limits, self.dt = limits, dt
        self._ruckig = ruckig.Ruckig(DOFS, dt)
        self._input = velocity_input(limits)
        self._output = ruckig.OutputParameter(DOFS)
        self._stop_ruckig = ruckig.Ruckig(DOFS)
        self._stop_input = velocity_input(limits)
        self._stop_trajectory = ruckig.Trajectory(DOFS)
        self._max_velocity = limits.max_velocity.tolist()
        self.reset(JointSample.at_rest(np.clip(0.0, limits.lower, limits.upper)))

    def reset(self, state: JointSample) -> str:
        """Continue from ``state`` with target velocity 0 at time 0; '' or why refused."""
        try:
            start = checked_state("", state)
        except RefusedError as refusal:
            return str(refusal)
        set_current(self._input, start)
        self._ruckig.reset()
        self.time, self._command, self._command_time = 0.0, list(ZEROS), 0.0
        return ""

    def set_target_velocity(self, qdot: Any) -> str:
        """Command joint velocities (rad/s, rad/s, m/s, rad/s) from now; '' or why refused.

        A refused command changes nothing (nor does it restart the timeout).
        """
        try:
            velocity = joint_list("target velocity", qdot)
        except RefusedError as refusal:
            return str(refusal)
        excess = max(abs(v) / limit for v, limit in zip(velocity, self._max_velocity, strict=True))
        scale = 1.0 / max(excess, 1.0)
        self._command, self._command_time = [scale * v for v in velocity], self.time
        return ""

    def step(self) -> JointSample:
        """Advance ``dt`` towards the target velocity within the limits; the new state."""
        timed_out = self.time - self._command_time > self.limits.velocity_command_timeout
        target = list(ZEROS) if timed_out else self._command
        self._advance(target)
        limited = self._limited(target)
        if limited != target:
            self._advance(limited)
        self._output.pass_to_input(self._input)
        self.time += self.dt
        output = self._output
        return JointSample(
            np.array(output.new_position),
            np.array(output.new_velocity),
            np.array(output.new_acceleration),
        )

    def _advance(self, target: list[float]) -> None:
        self._input.target_velocity = target
        with_nudged_jerk(self._input, lambda: self._ruckig.update(self._input, self._output))

    def _limited(self, target: list[float]) -> list[float]:
        """``target`` with 0 for each joint that could no longer stop before the limit it
        heads for, braking from the state after this step."""
        output, stop = self._output, self._stop_input
        stop.current_position = output.new_position
        stop.current_velocity = output.new_velocity
        stop.current_acceleration = output.new_acceleration
        with_nudged_jerk(stop, lambda: self._stop_ruckig.calculate(stop, self._stop_trajectory))
        extrema = self._stop_trajectory.position_extrema
        return [
            0.0 if (v > 0.0 and e.max > upper) or (v < 0.0 and e.min < lower) else v
            for v, e, (lower, upper) in zip(target, extrema, self.limits.model.bounds, strict=True)
        ]
