"""The linear model's closed form: it solves its ODE, meets its initial values, every regime."""

from __future__ import annotations

import numpy as np
import pytest

from scara_ros.core.chapter.linear_model import (
    CHAPTER_MODEL,
    INITIAL_ERROR,
    INITIAL_RATE,
    LITERAL_MODEL,
    PRINTED_PARAMETERS,
    PRINTED_TABLES,
    TABLE_TIMES,
    DampedJoint,
    printed_closed_form,
)

pytestmark = pytest.mark.core

REGIMES = {
    "underdamped": DampedJoint(0.214, 0.173, 0.0265),
    "overdamped": DampedJoint(0.3610**2, 0.0438**2, 0.0967**2),
    "critical": DampedJoint(2.0, 1.0, 0.5),
    "growing": DampedJoint(-0.214, 0.173, 0.0265),
}


def derivative(function, t: np.ndarray, step: float = 1e-3) -> np.ndarray:
    """Five-point central difference."""
    return (
        function(t - 2 * step)
        - 8 * function(t - step)
        + 8 * function(t + step)
        - function(t + 2 * step)
    ) / (12 * step)


@pytest.mark.parametrize("regime", REGIMES)
def test_closed_form_solves_its_equation(regime: str) -> None:
    joint = REGIMES[regime]
    t = np.linspace(0.5, 20.0, 40)
    e, rate = joint.solution(t, -1.0, 0.3)
    scale = 1.0 + np.abs(e).max()
    np.testing.assert_allclose(
        rate, derivative(lambda s: joint.solution(s, -1.0, 0.3)[0], t), atol=1e-9 * scale
    )
    acceleration = derivative(lambda s: joint.solution(s, -1.0, 0.3)[1], t)
    residual = acceleration + joint.damping * rate + joint.stiffness * e - joint.forcing
    np.testing.assert_allclose(residual, 0.0, atol=1e-9 * scale)


@pytest.mark.parametrize("regime", REGIMES)
def test_closed_form_meets_its_initial_values(regime: str) -> None:
    e, rate = REGIMES[regime].solution(0.0, -1.0, 0.3)
    assert (float(e), float(rate)) == pytest.approx((-1.0, 0.3), abs=1e-15)


def test_nearly_critical_damping_is_continuous() -> None:
    t = np.linspace(0.0, 5.0, 11)
    critical = DampedJoint(2.0, 1.0, 0.5).solution(t, -1.0, 0.3)
    for stiffness in (1.0 - 1e-9, 1.0 + 1e-9):
        near = DampedJoint(2.0, stiffness, 0.5).solution(t, -1.0, 0.3)
        np.testing.assert_allclose(near, critical, atol=1e-6)


def test_chapter_model_is_eq5_with_eq6s_signs() -> None:
    p = PRINTED_PARAMETERS
    joint1, joint2 = CHAPTER_MODEL.joints
    assert (joint1.damping, joint1.stiffness) == (-p["A11"], p["A10"])
    assert (joint2.damping, joint2.stiffness) == (p["A21"] ** 2, p["A20"] ** 2)
    assert LITERAL_MODEL.joints[0].damping == p["A11"]
    assert LITERAL_MODEL.joints[1] == joint2


def test_solution_and_acceleration_agree() -> None:
    """The integrators' right-hand side is the closed form's e''."""
    t, step = np.array([0.3, 1.7, 4.0]), 1e-4
    solution = CHAPTER_MODEL.solution(t)
    later = CHAPTER_MODEL.solution(t + step)
    earlier = CHAPTER_MODEL.solution(t - step)
    y = np.stack([solution["e1"], solution["e3"]], axis=-1)
    v = np.stack([solution["e2"], solution["e4"]], axis=-1)
    numeric = np.stack([(later[n] - earlier[n]) / (2 * step) for n in ("e2", "e4")], axis=-1)
    np.testing.assert_allclose(CHAPTER_MODEL.acceleration(t, y, v), numeric, atol=1e-9)
    start = CHAPTER_MODEL.solution(0.0)
    assert [float(start[n]) for n in ("e1", "e3")] == list(INITIAL_ERROR)
    assert [float(start[n]) for n in ("e2", "e4")] == pytest.approx(INITIAL_RATE, abs=1e-15)


def test_printed_data_is_complete_and_consistent() -> None:
    assert set(PRINTED_TABLES) == {"e1", "e2", "e3", "e4"}
    for rows in PRINTED_TABLES.values():
        assert tuple(row[0] for row in rows) == TABLE_TIMES
        assert all(len(row) == 4 for row in rows)
    start = printed_closed_form(0.0)  # signs restored from the initial values
    assert [float(start[n]) for n in ("e1", "e2", "e3", "e4")] == pytest.approx(
        [-1.0, 0.0, -1.0, 0.0], abs=1e-8
    )
