"""The simulators' settings, shared by both entry points: the parameters of one simulated arm
(``scara_joint_simulator``'s; the fleet's are these for every arm), their files, and what is
built from them (no ROS imports)."""

from __future__ import annotations

from dataclasses import dataclass

from scara_ros.core.arm.model import ScaraModel, joint_errors
from scara_ros.core.motion.joint_trajectory import ControllerSettings
from scara_ros.core.motion.limits import MotionLimits
from scara_ros.core.params import ConfigError
from scara_ros.core.physics.computed_torque import ComputedTorqueGains
from scara_ros.core.physics.dynamics import ScaraDynamics
from scara_ros.core.physics.simulation import SimulationSettings

# s: how long a thread may hold the interpreter while another waits for it (Python's default
# is 5 ms); the physics thread wakes at its deadlines and must not wait behind a busy thread
GIL_SWITCH_INTERVAL = 0.001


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
    publish_tf: bool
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
            values["publish_tf"],
            values["real_time_factor"],
        )

    def period(self, paused: bool) -> float:
        """Wall s to the next tick; paused and unpaced, one message period (no spinning)."""
        if paused and self.wall_period == 0.0:
            return self.steps_per_tick * self.settings.dt
        return self.wall_period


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
