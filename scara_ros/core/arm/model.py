"""AdeptThree SCARA model: frozen geometry, joint limits and kinematics settings from config.

Joint vector q = (q1, q2, d3, q4) in (rad, rad, m, rad); d3 = 0 at the top of the stroke and
grows downwards. The values live in ``config/arm.yaml``; :data:`MODEL_PARAMS` is their schema.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from scara_ros.core.names import JOINT_NAMES, JOINT_UNITS
from scara_ros.core.params import (
    ConfigError,
    ParamSpec,
    check_params,
    config_path,
    load_params_file,
)

MODEL_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec(
        "geometry.l1",
        "link 1 length, joint-1 axis to joint-2 axis (m), > 0",
        minimum=0.0,
        read_only=True,
    ),
    ParamSpec(
        "geometry.l2",
        "link 2 length, joint-2 axis to joint-3/4 axis (m), > 0",
        minimum=0.0,
        read_only=True,
    ),
    ParamSpec(
        "geometry.d1",
        "height of the link-2 plane above the floor, D-H d1 (m)",
        minimum=0.0,
        read_only=True,
    ),
    ParamSpec(
        "geometry.d4",
        "tool point below the joint-3 carriage, D-H d4 (m)",
        minimum=0.0,
        read_only=True,
    ),
    ParamSpec(
        "joints.lower",
        "lower joint limits (rad, rad, m, rad), joint-3 >= 0",
        kind=list,
        read_only=True,
    ),
    ParamSpec(
        "joints.upper",
        "upper joint limits (rad, rad, m, rad), above lower",
        kind=list,
        read_only=True,
    ),
    ParamSpec(
        "joints.max_velocity", "joint speed limits (rad/s, rad/s, m/s, rad/s), > 0", kind=list
    ),
    ParamSpec(
        "ik.reach_tolerance",
        "targets this far outside the reachable annulus are clipped onto it (m)",
        minimum=0.0,
    ),
    ParamSpec(
        "velocity.manipulability_threshold",
        "Yoshikawa manipulability below which resolved rates are damped"
        " and the pose counts as singular (m^2), > 0",
        minimum=0.0,
    ),
    ParamSpec(
        "velocity.damping",
        "damped-least-squares factor lambda_max reached at zero manipulability (m), > 0",
        minimum=0.0,
    ),
)


def model_params(*used: str) -> tuple[ParamSpec, ...]:
    """MODEL_PARAMS for a node that uses the tunables under the prefixes ``used`` ("ik.",
    "velocity."): the others are read-only there, so a set is refused, not ignored."""
    return tuple(
        spec if spec.read_only or spec.name.startswith(used) else replace(spec, read_only=True)
        for spec in MODEL_PARAMS
    )


_FIELD_PARAMS = {
    "l1": "geometry.l1",
    "l2": "geometry.l2",
    "d1": "geometry.d1",
    "d4": "geometry.d4",
    "lower": "joints.lower",
    "upper": "joints.upper",
    "max_velocity": "joints.max_velocity",
    "reach_tolerance": "ik.reach_tolerance",
    "manipulability_threshold": "velocity.manipulability_threshold",
    "damping": "velocity.damping",
}
_STRICTLY_POSITIVE = ("l1", "l2", "manipulability_threshold", "damping")
_JOINT_VECTORS = ("lower", "upper", "max_velocity")


@dataclass(frozen=True, eq=False)
class ScaraModel:
    """Geometry (m), joint limits (rad, rad, m, rad), speed limits and kinematics settings.

    Construction checks consistency and raises :class:`ConfigError`; the joint vectors are
    read-only float arrays of shape (4,). Equality is identity (the fields hold arrays).
    """

    l1: float
    l2: float
    d1: float
    d4: float
    lower: np.ndarray
    upper: np.ndarray
    max_velocity: np.ndarray
    reach_tolerance: float
    manipulability_threshold: float
    damping: float

    def __post_init__(self) -> None:
        for field in _JOINT_VECTORS:
            object.__setattr__(self, field, _joint_vector(field, getattr(self, field)))
        _check_consistency(self)

    @classmethod
    def from_params(cls, values: Mapping[str, Any]) -> ScaraModel:
        """Build from dotted parameter values (``MODEL_PARAMS``); raise ConfigError if bad."""
        checked = check_params(MODEL_PARAMS, values)
        return cls(**{field: checked[name] for field, name in _FIELD_PARAMS.items()})

    @cached_property
    def bounds(self) -> tuple[tuple[float, float], ...]:
        """(lower, upper) limits of each joint as Python floats (rad, rad, m, rad)."""
        return tuple(zip(self.lower.tolist(), self.upper.tolist(), strict=True))

    @property
    def reach_max(self) -> float:
        """Outer radius of the reachable annulus around the joint-1 axis, l1 + l2 (m)."""
        return self.l1 + self.l2

    @property
    def reach_min(self) -> float:
        """Inner radius of the reachable annulus, |l1 - l2| (m), ignoring joint limits."""
        return abs(self.l1 - self.l2)

    @property
    def z_max(self) -> float:
        """Highest tool-point height, at the top of the joint-3 stroke (m, base frame)."""
        return self.d1 - self.d4 - float(self.lower[2])

    @property
    def z_min(self) -> float:
        """Lowest tool-point height, at the bottom of the joint-3 stroke (m, base frame)."""
        return self.d1 - self.d4 - float(self.upper[2])


def _joint_vector(field: str, value: Any) -> np.ndarray:
    name = _FIELD_PARAMS[field]
    try:
        vector = np.array(value, dtype=float)
    except (TypeError, ValueError) as error:
        raise ConfigError(f"{name} = {value!r} must be a list of 4 numbers") from error
    if vector.shape != (4,):
        raise ConfigError(f"{name} = {value!r} must be a list of 4 numbers")
    if not np.isfinite(vector).all():
        raise ConfigError(f"{name} = {value!r} must be finite")
    vector.setflags(write=False)
    return vector


def _check_consistency(model: ScaraModel) -> None:
    """Raise ConfigError naming the parameter and the bound that a cross check violates."""
    for field in _STRICTLY_POSITIVE:
        if not getattr(model, field) > 0.0:
            raise ConfigError(f"{_FIELD_PARAMS[field]} = {getattr(model, field)} must be > 0")
    for joint, (low, high) in enumerate(zip(model.lower, model.upper, strict=True)):
        if not low < high:
            raise ConfigError(
                f"joints.lower[{joint}] = {low} must be below joints.upper[{joint}] = {high}"
                f" ({JOINT_NAMES[joint]})"
            )
    if model.lower[2] < 0.0:
        raise ConfigError(
            f"joints.lower[2] = {model.lower[2]} must be >= 0 (joint3: d3 = 0 is the top)"
        )
    for joint, speed in enumerate(model.max_velocity):
        if not speed > 0.0:
            raise ConfigError(f"joints.max_velocity[{joint}] = {speed} must be > 0")


def load_model(path: str | Path | None = None) -> ScaraModel:
    """Read the model from a ROS 2 params file, by default ``config/arm.yaml``."""
    return ScaraModel.from_params(load_params_file(path or config_path("arm.yaml")))


def in_limits(model: ScaraModel, joint: int, value: Any) -> Any:
    """True where ``value`` of joint ``joint`` (0-based) is in [lower, upper]; False for NaN.

    ``value`` is a float (the result is a bool) or an array (the result is a bool array).
    """
    lower, upper = model.bounds[joint]
    return (value >= lower) & (value <= upper)


def columns_within_limits(model: ScaraModel, columns: Sequence[Any]) -> Any:
    """True where the four joint columns (q1, q2, d3, q4), floats or arrays, are in limits."""
    q1, q2, d3, q4 = columns
    return (
        in_limits(model, 0, q1)
        & in_limits(model, 1, q2)
        & in_limits(model, 2, d3)
        & in_limits(model, 3, q4)
    )


def within_limits(model: ScaraModel, q: np.ndarray) -> np.ndarray:
    """(...,) True where every joint of the (..., 4) vector is in limits (False for NaN)."""
    return columns_within_limits(model, np.moveaxis(np.asarray(q, dtype=float), -1, 0))


def joint_error(model: ScaraModel, joint: int, value: float) -> str:
    """Describe one joint value: '' if in limits, else which limit it breaks and by what."""
    if in_limits(model, joint, value):
        return ""
    name, unit = JOINT_NAMES[joint], JOINT_UNITS[joint]
    if not math.isfinite(value):
        return f"{name} = {value} {unit} is not finite"
    lower, upper = model.bounds[joint]
    limit, side = (lower, "below its lower") if value < lower else (upper, "above its upper")
    shown, bound = distinct_numbers(value, limit)
    return f"{name} = {shown} {unit} is {side} limit {bound} {unit}"


def joint_vector_error(model: ScaraModel, q: Sequence[float]) -> str:
    """Every limit that the joint values (q1, q2, d3, q4) break, joined by '; '; '' if none."""
    messages = (joint_error(model, joint, value) for joint, value in enumerate(q))
    return "; ".join(message for message in messages if message)


def joint_errors(model: ScaraModel, q: Any) -> list[str]:
    """One message per row of an (N, 4) joint array: '' where fine, else every violation.

    A value that is not an (N, 4) numeric array yields a single message saying so. One row is
    checked in Python floats; more rows are screened with numpy first.
    """
    try:
        array = np.asarray(q, dtype=float)
    except (TypeError, ValueError):
        return [f"joint array {q!r} is not numeric"]
    if array.ndim != 2 or array.shape[1] != len(JOINT_NAMES):
        return [f"joint array has shape {array.shape}, expected (N, {len(JOINT_NAMES)})"]
    if len(array) == 1:
        return [joint_vector_error(model, array[0].tolist())]
    errors = [""] * len(array)
    for row in np.flatnonzero(~within_limits(model, array)):
        errors[row] = joint_vector_error(model, array[row].tolist())
    return errors


def distinct_numbers(value: float, limit: float) -> tuple[str, str]:
    """Format a value and the limit it breaks with the fewest digits (>= 4) that differ."""
    for digits in range(4, 18):
        shown, bound = f"{value:.{digits}g}", f"{limit:.{digits}g}"
        if shown != bound:
            return shown, bound
    return repr(value), repr(limit)
