"""Parameter schema shared by the core models and the ROS nodes (no ROS imports).

A model module lists its parameters as :class:`ParamSpec` rows; a node turns them into ROS
parameter descriptors, and ``load_params_file`` reads the same values from a ROS 2
``--params-file`` YAML for use outside ROS (tests, benchmarks, scripts).
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, replace
from functools import cache
from pathlib import Path
from typing import Any

import yaml

ParamValue = float | int | str | bool | list[float] | list[str]


class ConfigError(ValueError):
    """A configuration value is missing, of the wrong type or outside its bound."""


class StringList(list):
    """The ``kind`` of a parameter that is a list of strings (a ROS string array)."""


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: its dotted name, meaning (with unit), type and closed bounds."""

    name: str
    description: str
    kind: type = float
    minimum: float | None = None
    maximum: float | None = None
    read_only: bool = False
    choices: tuple[str, ...] = ()

    def check(self, value: Any) -> ParamValue:
        """Return ``value`` converted to this parameter's type, or raise ConfigError."""
        if self.kind is StringList:
            if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
                raise ConfigError(f"{self.name} = {value!r} must be a list of strings")
            return StringList(value)
        if self.kind is list:
            if not isinstance(value, list) or not all(map(_is_number, value)):
                raise ConfigError(f"{self.name} = {value!r} must be a list of numbers")
            return [float(v) for v in value]
        if self.kind is float and _is_number(value):
            value = float(value)
        if not isinstance(value, self.kind) or (self.kind is int and isinstance(value, bool)):
            raise ConfigError(f"{self.name} = {value!r} must be of type {self.kind.__name__}")
        if self.kind in (float, int):
            self._check_bounds(value)
        if self.choices and value not in self.choices:
            raise ConfigError(f"{self.name} = {value!r} must be one of {', '.join(self.choices)}")
        return value

    def _check_bounds(self, value: float) -> None:
        if not math.isfinite(value):
            raise ConfigError(f"{self.name} = {value} must be finite")
        if self.minimum is not None and value < self.minimum:
            raise ConfigError(f"{self.name} = {value} is below its minimum {self.minimum}")
        if self.maximum is not None and value > self.maximum:
            raise ConfigError(f"{self.name} = {value} is above its maximum {self.maximum}")


def _is_number(value: Any) -> bool:
    """An int or a float (not a bool): what a float parameter accepts."""
    return isinstance(value, int | float) and not isinstance(value, bool)


def check_params(specs: Iterable[ParamSpec], values: Mapping[str, Any]) -> dict[str, ParamValue]:
    """Check every spec'd value of ``values``; raise ConfigError naming the first bad one."""
    checked = {}
    for spec in specs:
        if spec.name not in values:
            raise ConfigError(f"parameter {spec.name} is not set ({spec.description})")
        checked[spec.name] = spec.check(values[spec.name])
    return checked


def read_params(
    specs: Sequence[ParamSpec], values: Mapping[str, Any], sizes: Mapping[str, int]
) -> dict[str, Any]:
    """Checked values by short name (after the last dot); a list parameter becomes a tuple of
    ``sizes[short]`` floats, each element checked against the spec's bounds."""
    checked = check_params(specs, values)
    result = {}
    for spec in specs:
        short = spec.name.rsplit(".", 1)[-1]
        value = checked[spec.name]
        result[short] = _vector(spec, value, sizes[short]) if spec.kind is list else value
    return result


def _vector(spec: ParamSpec, value: list, size: int) -> tuple[float, ...]:
    if len(value) != size:
        raise ConfigError(f"{spec.name} = {value!r} must have {size} elements")
    return tuple(
        replace(spec, name=f"{spec.name}[{i}]", kind=float).check(element)
        for i, element in enumerate(value)
    )


def flatten(tree: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Flatten nested YAML mappings into ROS-style dotted parameter names."""
    flat: dict[str, Any] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat.update(flatten(value, f"{name}."))
        else:
            flat[name] = value
    return flat


def load_params_file(path: str | Path, node_name: str = "/**") -> dict[str, Any]:
    """Read a ROS 2 parameter file: the ``/**`` section, then ``node_name``'s on top."""
    document = yaml.safe_load(Path(path).read_text()) or {}
    values: dict[str, Any] = {}
    for section in ("/**", node_name):
        params = document.get(section, {}).get("ros__parameters", {})
        values.update(flatten(params))
    return values


def config_path(name: str) -> Path:
    """Locate ``config/<name>``: source tree, then each ament prefix, then ``sys.prefix``."""
    candidates = [Path(__file__).resolve().parents[2] / "config" / name]
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    for prefix in [*prefixes, sys.prefix]:
        candidates.append(Path(prefix) / "share" / "scara_ros" / "config" / name)
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    raise ConfigError(f"config file {name} not found in {', '.join(map(str, candidates))}")


@cache
def config_values() -> dict[str, tuple[Any, str]]:
    """Every parameter the package's ``config/*.yaml`` files set: its value and file name.

    These are the nodes' defaults; raises ConfigError if the folder is missing or two files
    set one parameter.
    """
    values: dict[str, tuple[Any, str]] = {}
    for path in sorted(config_path("arm.yaml").parent.glob("*.yaml")):
        for name, value in load_params_file(path).items():
            if name in values:
                raise ConfigError(f"{name} is set in both {values[name][1]} and {path.name}")
            values[name] = value, path.name
    return values
