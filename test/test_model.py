"""ScaraModel: config loading, validation messages, derived values and joint-limit checks."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import yaml
from hypothesis import given
from hypothesis import strategies as st

from scara_ros.core.arm.model import (
    JOINT_NAMES,
    MODEL_PARAMS,
    ScaraModel,
    joint_errors,
    load_model,
    within_limits,
)
from scara_ros.core.params import ConfigError, config_path, load_params_file

pytestmark = pytest.mark.core

CONFIG = config_path("arm.yaml")


def config_values(**overrides: object) -> dict[str, object]:
    """The dotted values of config/arm.yaml with some replaced (keys use '__' for '.')."""
    values = load_params_file(CONFIG)
    values.update({name.replace("__", "."): value for name, value in overrides.items()})
    return values


def with_joint(name: str, joint: int, value: float) -> dict[str, object]:
    values = config_values()
    vector = list(values[name])
    vector[joint] = value
    values[name] = vector
    return values


def test_load_model_reads_config_arm_yaml() -> None:
    section = yaml.safe_load(CONFIG.read_text())["/**"]["ros__parameters"]
    model = load_model()
    assert model.l1 == section["geometry"]["l1"]
    assert model.d4 == section["geometry"]["d4"]
    assert model.upper.tolist() == section["joints"]["upper"]
    assert model.damping == section["velocity"]["damping"]
    assert load_model(CONFIG).reach_tolerance == section["ik"]["reach_tolerance"]


def test_config_holds_exactly_the_model_parameters_as_floats() -> None:
    values = load_params_file(CONFIG)
    assert set(values) == {spec.name for spec in MODEL_PARAMS}
    for value in values.values():
        items = value if isinstance(value, list) else [value]
        assert all(isinstance(item, float) for item in items)


def test_every_parameter_has_a_unit_and_geometry_is_read_only() -> None:
    for spec in MODEL_PARAMS:
        assert "(" in spec.description and ")" in spec.description, spec.name
        assert spec.read_only or not spec.name.startswith("geometry."), spec.name


def test_config_matches_the_chapter_figures() -> None:
    model = load_model()
    ranges = np.degrees(model.upper - model.lower)
    assert ranges[0] == pytest.approx(300.0)
    assert ranges[1] == pytest.approx(300.0)
    assert model.upper[2] - model.lower[2] == pytest.approx(0.305)
    assert ranges[3] == pytest.approx(540.0)
    assert model.reach_max == pytest.approx(1.067, abs=5e-4)


def test_model_is_frozen_and_its_arrays_read_only() -> None:
    model = load_model()
    with pytest.raises(dataclasses.FrozenInstanceError):
        model.l1 = 1.0  # type: ignore[misc]
    for vector in (model.lower, model.upper, model.max_velocity):
        assert vector.shape == (4,)
        with pytest.raises(ValueError):
            vector[0] = 0.0


@given(
    st.floats(0.05, 2.0),
    st.floats(0.05, 2.0),
    st.floats(0.0, 2.0),
    st.floats(0.0, 0.5),
    st.floats(0.01, 1.0),
)
def test_derived_reach_and_height(
    l1: float, l2: float, d1: float, d4: float, stroke: float
) -> None:
    values = with_joint("joints.upper", 2, stroke)
    values.update({"geometry.l1": l1, "geometry.l2": l2, "geometry.d1": d1, "geometry.d4": d4})
    model = ScaraModel.from_params(values)
    assert model.reach_max == pytest.approx(l1 + l2)
    assert model.reach_min == pytest.approx(abs(l1 - l2))
    assert model.z_max == pytest.approx(d1 - d4 - model.lower[2])
    assert model.z_max - model.z_min == pytest.approx(stroke - model.lower[2])


@pytest.mark.parametrize("name", ["geometry.l1", "geometry.l2"])
@pytest.mark.parametrize("value", [0.0, -0.1])
def test_from_params_refuses_non_positive_lengths(name: str, value: float) -> None:
    values = config_values()
    values[name] = value
    with pytest.raises(ConfigError, match=rf"{name} = {value}.*(> 0|minimum 0)"):
        ScaraModel.from_params(values)


@pytest.mark.parametrize("joint", range(4))
def test_from_params_refuses_inverted_limits(joint: int) -> None:
    values = with_joint("joints.lower", joint, float(load_model().upper[joint]) + 0.1)
    pattern = rf"joints\.lower\[{joint}\] = .* must be below joints\.upper\[{joint}\]"
    with pytest.raises(ConfigError, match=pattern):
        ScaraModel.from_params(values)


def test_from_params_refuses_a_stroke_above_the_top() -> None:
    with pytest.raises(ConfigError, match=r"joints\.lower\[2\] = -0\.01 must be >= 0"):
        ScaraModel.from_params(with_joint("joints.lower", 2, -0.01))


@pytest.mark.parametrize("joint", range(4))
def test_from_params_refuses_non_positive_speed_limits(joint: int) -> None:
    with pytest.raises(ConfigError, match=rf"joints\.max_velocity\[{joint}\] = 0\.0 must be > 0"):
        ScaraModel.from_params(with_joint("joints.max_velocity", joint, 0.0))


@pytest.mark.parametrize(
    ("name", "value", "pattern"),
    [
        ("velocity.damping", 0.0, r"velocity\.damping = 0\.0 must be > 0"),
        ("velocity.manipulability_threshold", -1.0, r"threshold = -1\.0 is below its minimum"),
        ("ik.reach_tolerance", -1e-3, r"ik\.reach_tolerance = -0\.001 is below its minimum 0"),
        ("joints.upper", [1.0, 2.0], r"joints\.upper = \[1\.0, 2\.0\] must be a list of 4"),
        ("joints.lower", [0.0, 0.0, 0.0, math.nan], r"joints\.lower = .* must be finite"),
        ("geometry.d1", "high", r"geometry\.d1 = 'high' must be of type float"),
    ],
)
def test_from_params_names_the_bad_parameter(name: str, value: object, pattern: str) -> None:
    values = config_values()
    values[name] = value
    with pytest.raises(ConfigError, match=pattern):
        ScaraModel.from_params(values)


def test_from_params_names_a_missing_parameter() -> None:
    values = config_values()
    del values["geometry.d4"]
    with pytest.raises(ConfigError, match=r"parameter geometry\.d4 is not set"):
        ScaraModel.from_params(values)


def test_bounds_are_the_limits_as_python_floats() -> None:
    model = load_model()
    assert model.bounds == tuple(zip(model.lower.tolist(), model.upper.tolist(), strict=True))
    assert all(type(limit) is float for pair in model.bounds for limit in pair)


def test_joint_errors_name_joint_value_and_limit() -> None:
    model = load_model()
    q = np.zeros((4, 4))
    q[1, 1] = 2.8
    q[2, 2] = -0.01
    q[3, 0], q[3, 3] = math.nan, -5.0
    errors = joint_errors(model, q)
    assert errors[0] == ""
    assert errors[1] == "joint2 = 2.8 rad is above its upper limit 2.618 rad"
    assert errors[2] == "joint3 = -0.01 m is below its lower limit 0 m"
    assert errors[3].startswith("joint1 = nan rad is not finite; joint4 = -5 rad is below")


def test_joint_errors_tell_a_barely_broken_limit_apart() -> None:
    model = load_model()
    value = float(np.nextafter(model.upper[0], np.inf))
    shown, limit = joint_errors(model, [[value, 0, 0, 0]])[0].split(" rad is above its upper")
    assert float(shown.split(" = ")[1]) > float(limit.removeprefix(" limit ").split()[0])


@pytest.mark.parametrize("q", [np.zeros(4), np.zeros((3, 3)), np.zeros((2, 4, 1)), "joint"])
def test_joint_errors_report_wrong_shapes(q: object) -> None:
    (error,) = joint_errors(load_model(), q)
    assert "shape" in error or "not numeric" in error


@given(st.lists(st.tuples(*[st.floats(-6.0, 6.0)] * 4), min_size=1, max_size=20))
def test_limit_checks_agree_with_plain_comparisons(rows: list[tuple[float, ...]]) -> None:
    model = load_model()
    q = np.array(rows)
    inside = [
        all(
            low <= value <= high
            for low, value, high in zip(model.lower, row, model.upper, strict=True)
        )
        for row in rows
    ]
    assert within_limits(model, q).tolist() == inside  # comparisons: exact in any kernel
    errors = joint_errors(model, q)
    assert [error == "" for error in errors] == inside
    for row, error in zip(rows, errors, strict=True):
        for name, low, value, high in zip(JOINT_NAMES, model.lower, row, model.upper, strict=True):
            assert (f"{name} = " in error) == (not low <= value <= high)


@given(
    st.lists(
        st.tuples(*[st.floats(-6.0, 6.0) | st.sampled_from([math.nan, math.inf, -math.inf])] * 4),
        min_size=2,
        max_size=20,
    )
)
def test_one_row_is_checked_as_in_a_batch(rows: list[tuple[float, ...]]) -> None:
    model = load_model()
    single = [joint_errors(model, [row]) for row in rows]  # one row: the float path
    assert all(len(errors) == 1 for errors in single)
    # exact: both paths compare the values and format them as given, no arithmetic
    assert [errors[0] for errors in single] == joint_errors(model, np.array(rows))
