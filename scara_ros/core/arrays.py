"""Helpers for the core's two kinds of numbers: Python floats (one arm, one pose) and numpy
arrays (a batch), with the joint axis last (no ROS)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

Scalar = Any  # a Python float (or bool), or a numpy array of them: a batch of one component
_TAN_HALF_ANGLE_MIN_SIZE = 2048  # below this, np.cos and np.sin are faster (equal at 2000)


def cos_sin(angle: Any) -> tuple[np.ndarray, np.ndarray]:
    """cos and sin of ``angle`` (rad); for batches as (1 - t^2, 2 t) / (1 + t^2), t = tan(angle/2).

    numpy's float64 tan is SIMD-vectorised where its cos and sin are not (about 7x faster on
    x86-64); the results match np.cos and np.sin to a few 1e-16 for any finite angle. Small
    inputs, where call overhead dominates, use np.cos and np.sin.
    """
    if np.size(angle) < _TAN_HALF_ANGLE_MIN_SIZE:
        return np.cos(angle), np.sin(angle)
    shape = np.shape(angle)
    t = np.multiply(angle, 0.5, out=np.empty(shape))
    np.tan(t, out=t)
    t_squared = np.multiply(t, t, out=np.empty(shape))
    inverse = np.add(t_squared, 1.0, out=np.empty(shape))
    np.divide(1.0, inverse, out=inverse)
    cosine = np.subtract(1.0, t_squared, out=t_squared)
    cosine *= inverse
    t += t
    t *= inverse
    return cosine, t


def columns(x: Any, axis: int = -1) -> tuple[np.ndarray, ...]:
    """The joint components of an array whose joint axis is ``axis``: views."""
    x = np.asarray(x, dtype=float)
    leading = (slice(None),) * (axis % x.ndim)
    return tuple(x[(*leading, joint)] for joint in range(x.shape[axis]))


def stacked(components: Sequence[Scalar], axis: int = -1) -> np.ndarray:
    """Array with joint axis ``axis`` from joint components (broadcast if shapes differ);
    stored joint-major (a transposed view unless ``axis`` is 0)."""
    if len({np.shape(c) for c in components}) > 1:
        components = np.broadcast_arrays(*components)
    joint_major = np.array(components)
    order = list(range(1, joint_major.ndim))
    order.insert(axis % joint_major.ndim, 0)
    return joint_major.transpose(order)
