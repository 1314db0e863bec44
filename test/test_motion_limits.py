"""Motion limits: from config, checked, and the velocity scaling and duration bounds."""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np
import pytest
from motion_cases import LIMITS, MODEL

from scara_ros.core.motion.limits import (
    MOTION_PARAMS,
    MotionLimits,
    effective_velocity_scaling,
)
from scara_ros.core.outcome import ErrorCode
from scara_ros.core.params import ConfigError, config_path, load_params_file

pytestmark = pytest.mark.core

VALUES = load_params_file(config_path("motion.yaml"))


# --- limits from config ---------------------------------------------------------------------


def test_limits_come_from_motion_yaml_and_the_model() -> None:
    assert LIMITS.max_acceleration.tolist() == VALUES["motion.max_acceleration"]
    assert LIMITS.max_jerk.tolist() == VALUES["motion.max_jerk"]
    assert LIMITS.goal_tolerance == VALUES["motion.goal_tolerance"]
    assert LIMITS.velocity_command_timeout == VALUES["motion.velocity_command_timeout"]
    assert LIMITS.max_velocity is MODEL.max_velocity and LIMITS.upper is MODEL.upper
    assert set(VALUES) == {spec.name for spec in MOTION_PARAMS}
    assert "motion.max_velocity" not in VALUES
    for value in VALUES.values():
        assert all(isinstance(item, float) for item in np.atleast_1d(value).tolist())


@pytest.mark.parametrize(
    ("name", "value", "message"),
    [
        ("motion.max_jerk", [100.0, 150.0, 0.0, 300.0], "motion.max_jerk[2] (joint3) = 0.0"),
        ("motion.max_acceleration", [1.0, 1.0, 1.0], "motion.max_acceleration"),
        ("motion.max_acceleration", [1.0, math.nan, 1.0, 1.0], "[1] (joint2) = nan"),
        ("motion.goal_tolerance", 0.0, "motion.goal_tolerance = 0.0 must be finite and > 0"),
        ("motion.velocity_command_timeout", -1.0, "below its minimum 0.0"),
        ("motion.goal_tolerance", "a", "must be of type float"),
    ],
)
def test_bad_limits_raise_config_error_naming_parameter_and_bound(
    name: str, value: object, message: str
) -> None:
    with pytest.raises(ConfigError, match=re.escape(message)):
        MotionLimits.from_params({**VALUES, name: value}, MODEL)


def test_missing_limit_is_a_config_error() -> None:
    values = {k: v for k, v in VALUES.items() if k != "motion.max_jerk"}
    with pytest.raises(ConfigError, match=r"motion\.max_jerk is not set"):
        MotionLimits.from_params(values, MODEL)


def test_velocity_scaling_helper_maps_zero_to_one_and_refuses_the_rest() -> None:
    assert effective_velocity_scaling(0.0) == 1.0
    assert effective_velocity_scaling(0.25) == 0.25
    assert effective_velocity_scaling(1.0) == 1.0
    for bad in (-0.5, 1.01, math.nan, math.inf):
        refusal = effective_velocity_scaling(bad)
        assert refusal.code == ErrorCode.INVALID_GOAL
        reason = refusal.reason
        assert reason == f"velocity_scaling = {bad} must be in (0, 1] (or 0 for 1.0)"


def test_a_duration_bound_beyond_ruckigs_is_a_configuration_error() -> None:
    with pytest.raises(
        ConfigError, match=re.escape("motion.max_duration = 8000.0 s is above ruckig")
    ):
        dataclasses.replace(LIMITS, max_duration=8000.0)
