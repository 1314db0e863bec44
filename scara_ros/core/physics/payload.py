"""A payload held by the tool, as a grasp attaches it, and the bounds a request must keep.

The payload is a rigid body fixed to the tool frame (``tool0`` of the URDF: z along the tool
axis, pointing down, x along the tool's yaw): its ``mass`` (kg), its ``center_of_mass`` (m,
in the tool frame, from the tool point) and its ``inertia`` (kg m^2) about the axis through
the centre of mass parallel to the tool axis (the only one that matters: the wrist turns
about a vertical axis and the quill only translates). It comes on top of the nominal arm,
whose configured ``dynamics.payload_mass`` is the tool's own load; mass 0 is no payload.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from scara_ros.core.outcome import ACCEPTED, ErrorCode, Verdict
from scara_ros.core.params import ParamSpec, read_params

PAYLOAD_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec(
        "payload.max_mass", "heaviest payload scara/set_payload accepts (kg)", float, 0.0, 1e3
    ),
    ParamSpec(
        "payload.max_offset",
        "farthest centre of mass from the tool point scara/set_payload accepts (m)",
        float,
        0.0,
        10.0,
    ),
    ParamSpec(
        "payload.max_inertia",
        "largest payload inertia about the tool axis through its centre of mass (kg m^2)",
        float,
        0.0,
        100.0,
    ),
)


@dataclass(frozen=True)
class Payload:
    """``mass`` (kg), ``center_of_mass`` (m, tool frame) and ``inertia`` (kg m^2, about the
    axis through the centre of mass parallel to the tool axis); see the module."""

    mass: float = 0.0
    center_of_mass: tuple[float, float, float] = (0.0, 0.0, 0.0)
    inertia: float = 0.0

    @property
    def attached(self) -> bool:
        """Whether there is anything to carry (mass or inertia)."""
        return self.mass > 0.0 or self.inertia > 0.0

    @property
    def radius(self) -> float:
        """Distance (m) of the centre of mass from the tool axis."""
        return math.hypot(self.center_of_mass[0], self.center_of_mass[1])

    @property
    def angle(self) -> float:
        """Direction (rad) of the centre of mass about the tool axis, from the tool's x axis,
        counter-clockwise seen from above (the tool frame's y axis points the other way)."""
        return math.atan2(-self.center_of_mass[1], self.center_of_mass[0])

    def describe(self) -> str:
        """The payload in words, SI units."""
        if not self.attached:
            return "no payload"
        x, y, z = self.center_of_mass
        return (
            f"{self.mass:g} kg at ({x:g}, {y:g}, {z:g}) m in the tool frame,"
            f" {self.inertia:g} kg m^2 about the tool axis"
        )


NO_PAYLOAD = Payload()


@dataclass(frozen=True)
class PayloadLimits:
    """The bounds of an attached payload: ``max_mass`` (kg), ``max_offset`` (m, centre of
    mass from the tool point), ``max_inertia`` (kg m^2)."""

    max_mass: float
    max_offset: float
    max_inertia: float

    @classmethod
    def from_params(cls, values: Mapping[str, Any]) -> PayloadLimits:
        """From ``payload.*`` parameters (PAYLOAD_PARAMS); ConfigError if one is bad."""
        return cls(**read_params(PAYLOAD_PARAMS, values, {}))


def check_payload(payload: Payload, limits: PayloadLimits) -> Verdict:
    """ACCEPTED, or REFUSED naming the field, its value and the bound it breaks."""
    x, y, z = payload.center_of_mass
    fields = (
        ("mass", payload.mass, "kg"),
        ("center_of_mass.x", x, "m"),
        ("center_of_mass.y", y, "m"),
        ("center_of_mass.z", z, "m"),
        ("inertia", payload.inertia, "kg m^2"),
    )
    for name, value, unit in fields:
        if not math.isfinite(value):
            return _refused(f"{name} = {value} {unit} must be finite")
    bounded = (
        ("mass", payload.mass, "kg", limits.max_mass),
        ("inertia", payload.inertia, "kg m^2", limits.max_inertia),
    )
    for name, value, unit, bound in bounded:
        if value < 0.0:
            return _refused(f"{name} = {value:g} {unit} must not be negative")
        if value > bound:
            return _refused(
                f"{name} = {value:g} {unit} is above payload.max_{name} = {bound:g} {unit}"
            )
    offset = math.sqrt(x * x + y * y + z * z)
    if offset > limits.max_offset:
        return _refused(
            f"center_of_mass = ({x:g}, {y:g}, {z:g}) m is {offset:g} m from the tool point,"
            f" beyond payload.max_offset = {limits.max_offset:g} m"
        )
    return ACCEPTED


def _refused(reason: str) -> Verdict:
    return Verdict(ErrorCode.REFUSED, f"payload refused: {reason}")
