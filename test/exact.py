"""Oracles in exact arithmetic, sharing no code with what they check."""

from __future__ import annotations

import mpmath
import numpy as np

from scara_ros.core.params import config_path, load_params_file

# bits: a double's exponent reaches 2^1024, its mantissa 53 bits below; 2 pi to this many bits
# reduces any double on the circle with room to spare
_ANGLE_BITS = 1300


def angle_gap(a: float, b: float) -> float:
    """Distance (rad) from angle ``a`` to angle ``b`` on the circle, exact for any doubles."""
    with mpmath.workprec(_ANGLE_BITS):
        difference = mpmath.mpf(a) - mpmath.mpf(b)
        turn = 2 * mpmath.pi
        return abs(float(difference - turn * mpmath.nint(difference / turn)))


def tracking_bound() -> np.ndarray:
    """How far (rad, rad, m, rad) the simulated arm may lag its jerk-limited reference.

    The torque is held over each step of dt while the reference's acceleration changes by up
    to max_jerk dt: a mean acceleration error of at most max_jerk dt / 2. Under computed
    torque the error obeys e'' + Kd e' + Kp e = that forcing; with damping ratio >= 1 the
    impulse response t exp(-omega t) is positive with integral 1 / omega^2 = 1 / Kp, so
    |e| <= max_jerk dt / (2 omega^2). A reference that stays within a limit is followed to
    within this of it.
    """
    values = {}
    for name in ("dynamics.yaml", "simulator.yaml", "motion.yaml"):
        values |= load_params_file(config_path(name))
    assert min(values["control.damping_ratio"]) >= 1.0, "the bound needs damping ratio >= 1"
    omega = np.array(values["control.natural_frequency"])
    return np.array(values["motion.max_jerk"]) * values["dt"] / (2.0 * omega**2)
