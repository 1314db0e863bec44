"""The one joint-state sample type of the core: position, velocity, acceleration (no ROS)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from scara_ros.core.arrays import columns


@dataclass(frozen=True, eq=False)
class JointSample:
    """Joint position (rad, rad, m, rad), velocity (per s), acceleration (per s^2): (..., 4)."""

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray

    @classmethod
    def at_rest(cls, position: Any) -> JointSample:
        """The arm standing still at ``position`` (rad, rad, m, rad)."""
        position = np.array(position, dtype=float)
        return cls(position, np.zeros_like(position), np.zeros_like(position))

    def components(self) -> tuple[tuple[Any, ...], ...]:
        """Positions, rates and accelerations, each per joint: arrays of shape (...)."""
        return tuple(
            columns(np.broadcast_to(x, np.shape(self.position)))
            for x in (self.position, self.velocity, self.acceleration)
        )
