"""Steppers: closed forms, measured orders, the parallel stage call, geometric-mean rules."""

from __future__ import annotations

import numpy as np
import pytest

from scara_ros import paper
from scara_ros.core.chapter.linear_model import CHAPTER_MODEL
from scara_ros.core.params import ConfigError
from scara_ros.core.physics.integrators import (
    MEASURED_ORDER,
    STEPPERS,
    get_stepper,
    integrate,
    sign_aware_geometric_mean,
)

pytestmark = pytest.mark.core

METHODS = tuple(STEPPERS)
# Bound on the max-norm error over e1..e4 on [0, 1 s] at h = 1/128 s: about 3x what each
# stepper gave when the test was written (6e-7, 1.8e-6, 5.6e-6, 4e-13, 5.7e-4).
TOLERANCE_AT_H_128 = {"rkam": 2e-6, "rkgm1": 5e-6, "rkgm2": 2e-5, "rk4": 2e-12, "euler": 2e-3}


@pytest.mark.parametrize("method", METHODS)
def test_stepper_follows_the_closed_form(method: str) -> None:
    h = 1.0 / 128.0
    numeric = paper.linear_trajectory(method, CHAPTER_MODEL, h, 1.0)
    exact = paper.closed_form(CHAPTER_MODEL, h * np.arange(len(numeric)))
    assert np.abs(numeric - exact).max() < TOLERANCE_AT_H_128[method]


@pytest.mark.parametrize("method", METHODS)
def test_order_on_the_linear_model(method: str) -> None:
    slope = paper.convergence_order(paper.LINEAR_STEPS, paper.linear_errors(method))
    assert abs(slope - MEASURED_ORDER[method]["linear"]) <= 0.3


@pytest.mark.parametrize("method", METHODS)
def test_order_on_the_nonlinear_arm(method: str) -> None:
    slope = paper.convergence_order(paper.NONLINEAR_STEPS, paper.nonlinear_errors(method))
    assert abs(slope - MEASURED_ORDER[method]["nonlinear"]) <= 0.3


@pytest.mark.parametrize("method", METHODS)
def test_constant_rate_and_constant_acceleration_are_exact(method: str) -> None:
    stepper = STEPPERS[method]
    y, v, h = np.array([0.3, -2.0]), np.array([1.5, -0.25]), 0.1
    y1, v1 = stepper(lambda t, y, v: np.zeros_like(y), 0.0, y, v, h)
    np.testing.assert_allclose(y1, y + h * v, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(v1, v)
    acceleration = np.array([2.0, -3.0])
    _, v1 = stepper(lambda t, y, v: np.broadcast_to(acceleration, y.shape), 0.0, y, v, h)
    np.testing.assert_allclose(v1, v + h * acceleration, rtol=1e-15, atol=1e-15)


@pytest.mark.parametrize(("method", "stages"), [("rkam", 2), ("rkgm1", 1), ("rkgm2", 1)])
def test_further_stages_are_one_vectorised_call(method: str, stages: int) -> None:
    shapes = []

    def recording(t, y, v):
        shapes.append(np.shape(y))
        return CHAPTER_MODEL.acceleration(t, y, v)

    STEPPERS[method](recording, 0.0, np.full((3, 2), -1.0), np.zeros((3, 2)), 0.25)
    assert shapes == [(3, 2), (stages, 3, 2)]


@pytest.mark.parametrize("method", METHODS)
def test_a_batch_steps_like_its_rows(method: str) -> None:
    rng = np.random.default_rng(3)
    y, v = rng.uniform(-1, 1, (5, 2)), rng.uniform(0.1, 1, (5, 2))
    batch = STEPPERS[method](CHAPTER_MODEL.acceleration, 0.0, y, v, 0.1)
    for row in range(5):
        single = STEPPERS[method](CHAPTER_MODEL.acceleration, 0.0, y[row], v[row], 0.1)
        np.testing.assert_allclose(batch[0][row], single[0], rtol=1e-14, atol=1e-15)
        np.testing.assert_allclose(batch[1][row], single[1], rtol=1e-14, atol=1e-15)


@pytest.mark.parametrize(
    ("values", "expected"),
    [
        ((1.0, 16.0), 8.0),  # 1^(1/4) 16^(3/4)
        ((-1.0, -16.0), -8.0),  # same sign: the sign times the mean of the magnitudes
        ((1.0, -16.0), 0.25 - 12.0),  # signs differ: arithmetic mean
        ((0.0, 16.0), 12.0),  # a zero: arithmetic mean
        ((5.0, 5.0), 5.0),
    ],
)
def test_sign_aware_geometric_mean(values: tuple[float, float], expected: float) -> None:
    weights = (0.25, 0.75)
    stacked = np.array(values)[:, None]
    fallback = np.array([weights[0] * values[0] + weights[1] * values[1]])
    assert sign_aware_geometric_mean(weights, stacked, fallback)[0] == pytest.approx(expected)


def test_geometric_means_pass_the_chapter_start_from_rest() -> None:
    """e2(0) = e4(0) = 0: the first geometric step must fall back, not give NaN or inf."""
    for method in ("rkgm1", "rkgm2"):
        assert np.isfinite(paper.linear_trajectory(method, CHAPTER_MODEL, 0.25, 1.0)).all()


def test_integrate_returns_the_trajectory() -> None:
    times, y, v = integrate(
        get_stepper("rk4"), CHAPTER_MODEL.acceleration, 0.0, [-1, -1], [0, 0], 0.25, 4
    )
    assert times.tolist() == [0.0, 0.25, 0.5, 0.75, 1.0]
    assert y.shape == v.shape == (5, 2)
    np.testing.assert_array_equal(y[0], [-1.0, -1.0])


def test_unknown_stepper_names_the_valid_ones() -> None:
    with pytest.raises(ConfigError, match="rkam, rkgm1, rkgm2, rk4, euler"):
        get_stepper("rk45")
