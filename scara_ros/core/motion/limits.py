"""Joint limits for motion: the model's position and speed limits and ``motion.*``, and the
tool's limits of straight-line moves, ``linear.*`` (no ROS).

Vectors are (q1, q2, d3, q4) in (rad, rad, m, rad); their rates are per s, s^2 and s^3.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from scara_ros.core.arm.model import JOINT_NAMES, ScaraModel, load_model
from scara_ros.core.outcome import ErrorCode, Verdict
from scara_ros.core.params import (
    ConfigError,
    ParamSpec,
    check_params,
    config_path,
    load_params_file,
)

RUCKIG_MAX_DURATION = 7.6e3  # s: ruckig's numerical limit of a trajectory's duration


LINEAR_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec(
        "linear.max_speed",
        "tool point speed limit of straight-line moves (m/s), > 0, times velocity_scaling",
        minimum=0.0,
    ),
    ParamSpec(
        "linear.max_acceleration",
        "tool point acceleration limit of straight-line moves (m/s^2), > 0",
        minimum=0.0,
    ),
    ParamSpec(
        "linear.max_jerk", "tool point jerk limit of straight-line moves (m/s^3), > 0", minimum=0.0
    ),
    ParamSpec(
        "linear.max_yaw_rate",
        "tool yaw rate limit of straight-line moves (rad/s), > 0, times velocity_scaling",
        minimum=0.0,
    ),
    ParamSpec(
        "linear.position_tolerance",
        "a straight-line move has arrived when the tool point is this close to the target"
        " (m), > 0",
        minimum=0.0,
    ),
    ParamSpec(
        "linear.yaw_tolerance",
        "... and the tool yaw this close to the target yaw (rad), > 0",
        minimum=0.0,
    ),
)

MOTION_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec(
        "motion.max_acceleration",
        "joint acceleration limits (rad/s^2, rad/s^2, m/s^2, rad/s^2), > 0",
        kind=list,
    ),
    ParamSpec(
        "motion.max_jerk", "joint jerk limits (rad/s^3, rad/s^3, m/s^3, rad/s^3), > 0", kind=list
    ),
    ParamSpec(
        "motion.goal_tolerance",
        "a final joint value this close to its target counts as arrived (rad or m), > 0",
        minimum=0.0,
    ),
    ParamSpec(
        "motion.velocity_command_timeout",
        "the arm comes to rest when velocity commands stop for longer than this (s), > 0",
        minimum=0.0,
    ),
    ParamSpec(
        "motion.max_duration",
        "longest motion accepted (s): a goal or trajectory that needs longer is refused",
        minimum=0.0,
        maximum=RUCKIG_MAX_DURATION,
    ),
    ParamSpec(
        "motion.settle_time",
        "time after a goal's plan ends for the arm to come within goal_tolerance (s), > 0",
        minimum=0.0,
        maximum=RUCKIG_MAX_DURATION,
    ),
    *LINEAR_PARAMS,
)


@dataclass(frozen=True)
class LinearLimits:
    """The tool's limits along a straight-line move (``linear.*``), each finite and > 0:
    speed (m/s), acceleration (m/s^2), jerk (m/s^3), yaw rate (rad/s), and the arrival
    tolerances of the tool point (m) and yaw (rad)."""

    max_speed: float
    max_acceleration: float
    max_jerk: float
    max_yaw_rate: float
    position_tolerance: float
    yaw_tolerance: float

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            _check_positive(f"linear.{field.name}", getattr(self, field.name))

    @classmethod
    def from_checked(cls, checked: Mapping[str, Any]) -> LinearLimits:
        """From checked dotted values (``LINEAR_PARAMS``)."""
        names = (spec.name for spec in LINEAR_PARAMS)
        return cls(**{name.removeprefix("linear."): checked[name] for name in names})


_LIMIT_PARAMS = {
    "max_acceleration": "motion.max_acceleration",
    "max_jerk": "motion.max_jerk",
    "goal_tolerance": "motion.goal_tolerance",
    "velocity_command_timeout": "motion.velocity_command_timeout",
    "max_duration": "motion.max_duration",
    "settle_time": "motion.settle_time",
}


@dataclass(frozen=True, eq=False)
class MotionLimits:
    """Joint limits for motion: the model's position and speed limits and ``motion.*``.

    ``max_acceleration`` (rad/s^2, rad/s^2, m/s^2, rad/s^2) and ``max_jerk`` (per s^3) are
    read-only float arrays of shape (4,); ``goal_tolerance`` (rad or m),
    ``velocity_command_timeout`` (s), ``max_duration`` (s, at most ruckig's 7.6e3 s) and
    ``settle_time`` (s) are > 0; ``linear`` the tool's limits of straight-line moves.
    Construction raises :class:`ConfigError`.
    """

    model: ScaraModel
    max_acceleration: np.ndarray
    max_jerk: np.ndarray
    goal_tolerance: float
    velocity_command_timeout: float
    max_duration: float
    settle_time: float
    linear: LinearLimits

    def __post_init__(self) -> None:
        for field in ("max_acceleration", "max_jerk"):
            vector = _positive_vector(_LIMIT_PARAMS[field], getattr(self, field))
            object.__setattr__(self, field, vector)
        for field in ("goal_tolerance", "velocity_command_timeout", "max_duration", "settle_time"):
            _check_positive(_LIMIT_PARAMS[field], getattr(self, field))
        if self.max_duration > RUCKIG_MAX_DURATION:
            raise ConfigError(
                f"motion.max_duration = {self.max_duration} s is above ruckig's limit"
                f" {RUCKIG_MAX_DURATION:g} s"
            )

    @classmethod
    def from_params(cls, values: Mapping[str, Any], model: ScaraModel) -> MotionLimits:
        """Build from dotted parameter values (``MOTION_PARAMS``); raise ConfigError if bad."""
        checked = check_params(MOTION_PARAMS, values)
        fields = {field: checked[name] for field, name in _LIMIT_PARAMS.items()}
        return cls(model, **fields, linear=LinearLimits.from_checked(checked))

    @property
    def lower(self) -> np.ndarray:
        """Lower position limits (rad, rad, m, rad), from the model."""
        return self.model.lower

    @property
    def upper(self) -> np.ndarray:
        """Upper position limits (rad, rad, m, rad), from the model."""
        return self.model.upper

    @property
    def max_velocity(self) -> np.ndarray:
        """Speed limits (rad/s, rad/s, m/s, rad/s), from the model."""
        return self.model.max_velocity


def _check_positive(name: str, value: float) -> None:
    if not (math.isfinite(value) and value > 0.0):
        raise ConfigError(f"{name} = {value} must be finite and > 0")


def _positive_vector(name: str, value: Any) -> np.ndarray:
    try:
        vector = np.array(value, dtype=float)
    except (TypeError, ValueError) as error:
        raise ConfigError(f"{name} = {value!r} must be a list of 4 numbers") from error
    if vector.shape != (len(JOINT_NAMES),):
        raise ConfigError(f"{name} = {value!r} must be a list of 4 numbers")
    for joint, limit in enumerate(vector.tolist()):
        _check_positive(f"{name}[{joint}] ({JOINT_NAMES[joint]})", limit)
    vector.setflags(write=False)
    return vector


def load_motion_limits(
    path: str | Path | None = None, model: ScaraModel | None = None
) -> MotionLimits:
    """Read the limits from a params file, by default ``config/motion.yaml`` and arm.yaml."""
    values = load_params_file(path or config_path("motion.yaml"))
    return MotionLimits.from_params(values, model or load_model())


def scaling_error(velocity_scaling: float) -> str:
    """'' if ``velocity_scaling`` is in (0, 1], else why it is refused."""
    if 0.0 < velocity_scaling <= 1.0:
        return ""
    return f"velocity_scaling = {velocity_scaling} must be in (0, 1]"


def effective_velocity_scaling(requested: float) -> float | Verdict:
    """The scaling to plan with (0, unset in a ROS message, means 1.0), or the INVALID_GOAL
    Verdict that refuses it."""
    if requested == 0.0:
        return 1.0
    reason = scaling_error(requested)
    return Verdict(ErrorCode.INVALID_GOAL, f"{reason} (or 0 for 1.0)") if reason else requested
