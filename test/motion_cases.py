"""What the motion tests share: the configured limits, joint positions to draw, checks."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

from scara_ros.core.motion.limits import load_motion_limits
from scara_ros.core.sample import JointSample

LIMITS = load_motion_limits()
MODEL = LIMITS.model
SLACK = 1e-9  # relative and absolute slack of limit checks (float rounding)


@st.composite
def positions(draw: st.DrawFn) -> np.ndarray:
    """Joint positions within the limits, now and then exactly on one."""
    return np.array([draw(st.floats(low, high)) for low, high in MODEL.bounds])


def moving(sample: JointSample) -> np.ndarray:
    """(..., 4) True where a joint has a velocity or acceleration (beyond rounding)."""
    return (np.abs(sample.velocity) > 1e-12) | (np.abs(sample.acceleration) > 1e-12)
