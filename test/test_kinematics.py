"""Kinematics properties: FK/IK round trips, closed forms, finite differences, resolved rates."""

from __future__ import annotations

import math
import re
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from scara_ros.core.arm.kinematics import (
    ARRAY_PRIMITIVES,
    ELBOWS,
    FLOAT_PRIMITIVES,
    IK_METHODS,
    damping_squared,
    direct_jacobian,
    direct_jacobian_determinant,
    forward,
    forward_transform,
    geometric_jacobian,
    is_singular,
    joint_velocities_for_twist,
    manipulability,
    solve_ik,
    task_jacobian,
    tool_configuration,
    tool_jacobian,
    tool_quaternion,
    wrap_angle,
)
from scara_ros.core.arm.model import ScaraModel, load_model
from scara_ros.core.params import config_path, load_params_file

pytestmark = pytest.mark.core

ARM = load_model()
BRANCHES = [("right", 1.0), ("left", -1.0)]
POSE_TOLERANCE = 1e-9  # m and rad
STEP = 1e-6  # finite-difference step (rad, m)
PI = math.pi


def make_model(**overrides: object) -> ScaraModel:
    """config/arm.yaml with some values replaced (keyword '__' stands for '.')."""
    values = load_params_file(config_path("arm.yaml"))
    values.update({name.replace("__", "."): value for name, value in overrides.items()})
    return ScaraModel.from_params(values)


def wide_model(l1: float, l2: float) -> ScaraModel:
    """Links l1, l2 (m) with joints 1 and 2 free over a whole turn, to reach every quadrant."""
    return make_model(
        geometry__l1=l1,
        geometry__l2=l2,
        joints__lower=[-PI, -PI, 0.0, -1.5 * PI],
        joints__upper=[PI, PI, 0.305, 1.5 * PI],
    )


def random_q(model: ScaraModel, rng: np.random.Generator, count: int, sign: float) -> np.ndarray:
    """Random joint vectors within the limits with sign(q2) = sign."""
    q = rng.uniform(model.lower, model.upper, (count, 4))
    q[:, 1] = sign * np.abs(q[:, 1])
    return q


def assert_reaches(model: ScaraModel, q: np.ndarray, position: np.ndarray, yaw: np.ndarray):
    reached, reached_yaw = forward(model, q)
    np.testing.assert_allclose(reached, position, rtol=0, atol=POSE_TOLERANCE)
    assert np.abs(wrap_angle(reached_yaw - yaw)).max() <= POSE_TOLERANCE


def chapter_arcsin_joint1(model: ScaraModel, position: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """q1 = alpha - beta with the chapter's beta = arcsin(l2 sin q2 / r) (eqs. 20-21)."""
    x, y = position[:, 0], position[:, 1]
    return np.arctan2(y, x) - np.arcsin(model.l2 * np.sin(q2) / np.hypot(x, y))


def rotation_of_quaternion(quaternion: np.ndarray) -> np.ndarray:
    x, y, z, w = quaternion
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def tool_rotation(yaw: float) -> np.ndarray:
    """Rz(yaw) Rx(pi), built from elementary rotations."""
    c, s = math.cos(yaw), math.sin(yaw)
    rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return rz @ np.diag([1.0, -1.0, -1.0])


def central_difference(function, q: np.ndarray) -> np.ndarray:
    """(..., 4) derivative columns of ``function`` at q, stacked on the last axis."""
    columns = []
    for joint in range(4):
        step = np.zeros(4)
        step[joint] = STEP
        columns.append((function(q + step) - function(q - step)) / (2 * STEP))
    return np.stack(columns, axis=-1)


lengths = st.floats(0.2, 1.0)
seeds = st.integers(0, 2**32 - 1)


# --- forward kinematics -------------------------------------------------------------------------


@given(lengths, lengths, seeds)
@settings(max_examples=20)
def test_forward_transform_agrees_with_closed_form(l1: float, l2: float, seed: int) -> None:
    model = make_model(geometry__l1=l1, geometry__l2=l2)
    q = random_q(model, np.random.default_rng(seed), 50, 1.0)
    transform = forward_transform(model, q)
    position, yaw = forward(model, q)
    np.testing.assert_allclose(transform[:, :3, 3], position, atol=1e-12)
    np.testing.assert_allclose(transform[:, 3], np.tile([0.0, 0.0, 0.0, 1.0], (50, 1)))
    for matrix, angle, quaternion in zip(transform, yaw, tool_quaternion(yaw), strict=True):
        np.testing.assert_allclose(matrix[:3, :3], tool_rotation(angle), atol=1e-12)
        np.testing.assert_allclose(
            rotation_of_quaternion(quaternion), tool_rotation(angle), atol=1e-12
        )
        np.testing.assert_allclose(matrix[:3, 2], [0.0, 0.0, -1.0], atol=1e-12)


def test_forward_matches_hand_computed_poses() -> None:
    l1, l2, height = ARM.l1, ARM.l2, ARM.d1 - ARM.d4
    cases = [
        ([0.0, 0.0, 0.0, 0.0], [l1 + l2, 0.0, height], 0.0),
        ([PI / 2, 0.0, 0.1, 0.0], [0.0, l1 + l2, height - 0.1], PI / 2),
        ([0.0, PI / 2, 0.0, 0.3], [l1, l2, height], PI / 2 - 0.3),
        ([PI / 2, -PI / 2, 0.305, -1.0], [l2, l1, height - 0.305], 1.0),
    ]
    for q, position, yaw in cases:
        reached, reached_yaw = forward(ARM, q)
        np.testing.assert_allclose(reached, position, atol=1e-15)
        assert reached_yaw == pytest.approx(yaw, abs=1e-15)


def test_forward_keeps_batch_shape_and_wraps_yaw() -> None:
    q = np.zeros((2, 3, 4))
    q[..., 3] = 7.0
    position, yaw = forward(ARM, q)
    assert position.shape == (2, 3, 3) and yaw.shape == (2, 3)
    np.testing.assert_allclose(yaw, -7.0 + 2 * PI)
    assert np.all(np.abs(forward(ARM, np.full((100, 4), 3.0))[1]) <= PI)


def test_tool_quaternion_is_unit_and_in_xyzw_order() -> None:
    yaw = np.linspace(-10.0, 10.0, 101)
    quaternion = tool_quaternion(yaw)
    np.testing.assert_allclose(np.linalg.norm(quaternion, axis=-1), 1.0)
    np.testing.assert_allclose(tool_quaternion(0.0), [1.0, 0.0, 0.0, 0.0], atol=1e-16)


# --- inverse kinematics -------------------------------------------------------------------------


@pytest.mark.parametrize("method", IK_METHODS)
@pytest.mark.parametrize(("elbow", "sign"), BRANCHES)
@given(l1=lengths, l2=lengths, seed=seeds)
@settings(max_examples=15, deadline=None)
def test_ik_reaches_random_poses_in_every_quadrant(
    method: str, elbow: str, sign: float, l1: float, l2: float, seed: int
) -> None:
    model = wide_model(l1, l2)
    q = random_q(model, np.random.default_rng(seed), 2000, sign)
    position, yaw = forward(model, q)
    result = solve_ik(model, position, yaw, elbow=elbow, method=method)
    assert result.success.all(), next(reason for reason in result.reasons if reason)
    assert_reaches(model, result.q, position, yaw)
    assert np.all(sign * result.q[:, 1] >= 0.0)
    quadrants = np.floor(np.arctan2(position[:, 1], position[:, 0]) / (PI / 2))
    assert set(quadrants.tolist()) == {-2.0, -1.0, 0.0, 1.0}


@pytest.mark.parametrize("method", IK_METHODS)
@pytest.mark.parametrize(("elbow", "sign"), BRANCHES)
def test_ik_handles_beta_beyond_90_degrees(method: str, elbow: str, sign: float) -> None:
    # With l2 > l1 the angle beta at joint 1 exceeds 90 deg where r^2 < l2^2 - l1^2.
    model = wide_model(0.3, 0.8)
    rng = np.random.default_rng(7)
    radius = rng.uniform(0.51, math.sqrt(0.8**2 - 0.3**2) - 0.01, 400)
    angle = rng.uniform(-PI, PI, 400)
    position = np.stack([radius * np.cos(angle), radius * np.sin(angle), np.full(400, 0.6)], -1)
    yaw = rng.uniform(-PI, PI, 400)
    result = solve_ik(model, position, yaw, elbow=elbow, method=method)
    assert result.success.all()
    assert_reaches(model, result.q, position, yaw)
    assert np.all(np.abs(wrap_angle(result.q[:, 0] - angle)) > PI / 2)  # link 1 points away
    arcsin_q1 = chapter_arcsin_joint1(model, position, result.q[:, 1])
    arcsin_q = np.column_stack([arcsin_q1, result.q[:, 1:]])
    assert np.abs(forward(model, arcsin_q)[0] - position).max() > 0.1  # arcsin loses beta


@given(lengths, lengths, seeds)
@settings(max_examples=20, deadline=None)
def test_geometric_and_algebraic_methods_agree(l1: float, l2: float, seed: int) -> None:
    model = wide_model(l1, l2)
    q = random_q(model, np.random.default_rng(seed), 1000, 1.0)
    position, yaw = forward(model, q)
    for elbow in ELBOWS:
        geometric = solve_ik(model, position, yaw, elbow=elbow, method="geometric")
        algebraic = solve_ik(model, position, yaw, elbow=elbow, method="algebraic")
        # all True, not a rounding race: q1 spans a whole turn here, q4 more, so every pose
        # made by FK within the limits is solved by either method
        assert (geometric.success == algebraic.success).all()
        gap = wrap_angle(geometric.q - algebraic.q)[geometric.success]
        assert np.abs(gap).max() <= 1e-9


def test_ik_returns_the_generating_configuration_with_it_as_seed() -> None:
    rng = np.random.default_rng(3)
    q = rng.uniform(ARM.lower, ARM.upper, (5000, 4))
    q = q[np.abs(np.sin(q[:, 1])) > 1e-3]  # away from the folded or stretched arm
    position, yaw = forward(ARM, q)
    result = solve_ik(ARM, position, yaw, seed=q)
    assert result.success.all()
    np.testing.assert_allclose(result.q, q, atol=1e-9)


@pytest.mark.parametrize("method", IK_METHODS)
def test_outer_boundary_is_reachable_and_beyond_fails(method: str) -> None:
    angle = np.linspace(-PI, PI, 73)
    ring = np.stack([np.cos(angle), np.sin(angle), np.zeros_like(angle)], -1)
    position = ring * ARM.reach_max + [0.0, 0.0, 0.6]
    inside = np.abs(angle) <= ARM.upper[0]
    result = solve_ik(ARM, position[inside], 0.0, elbow="right", method=method)
    assert result.success.all()
    np.testing.assert_allclose(result.q[:, 1], 0.0, atol=1e-7)
    assert_reaches(ARM, result.q, position[inside], np.zeros(inside.sum()))
    limit = ARM.reach_max + ARM.reach_tolerance
    outside = solve_ik(ARM, [[limit * 1.000001, 0.0, 0.6]], 0.0, method=method)
    assert not outside.success[0]
    assert np.isnan(outside.q).all()
    assert "beyond the reach l1 + l2 = 1.0668 m" in outside.reasons[0]


def test_points_within_the_reach_tolerance_are_clipped_onto_the_boundary() -> None:
    position = [[ARM.reach_max + 0.5 * ARM.reach_tolerance, 0.0, 0.6]]
    result = solve_ik(ARM, position, 0.0)
    assert result.success[0]
    assert forward(ARM, result.q)[0][0, 0] == pytest.approx(ARM.reach_max, abs=1e-12)


def test_inner_boundary_is_reachable_and_nearer_fails() -> None:
    model = wide_model(0.3, 0.8)
    result = solve_ik(model, [[0.0, -0.5, 0.6]], 0.0)
    assert result.success[0]
    assert abs(result.q[0, 1]) == pytest.approx(PI, abs=1e-7)
    assert_reaches(model, result.q, np.array([[0.0, -0.5, 0.6]]), np.zeros(1))
    nearer = solve_ik(model, [[0.0, -0.49, 0.6]], 0.0)
    assert not nearer.success[0]
    assert "inside the inner reach |l1 - l2| = 0.5 m" in nearer.reasons[0]


@pytest.mark.parametrize(
    ("z", "bound"),
    [(ARM.z_max + 0.01, "joint3 = -0.01 m"), (ARM.z_min - 0.01, "joint3 = 0.315 m")],
)
def test_z_outside_the_stroke_fails(z: float, bound: str) -> None:
    result = solve_ik(ARM, [[0.8, 0.0, z]], 0.0)
    assert not result.success[0]
    assert "outside the stroke z_min .. z_max = 0.472 .. 0.777 m" in result.reasons[0]
    assert bound in result.reasons[0]


def test_joint_limits_fail_with_the_joint_and_limit_named() -> None:
    behind = solve_ik(ARM, [[-1.06, 0.0, 0.6]], 0.0)  # needs |q1| ~ 174 deg on both branches
    assert not behind.success[0]
    assert "right elbow: joint1 = 3.0" in behind.reasons[0]
    assert "left elbow: joint1 = -3.0" in behind.reasons[0]
    assert "limit 2.618 rad" in behind.reasons[0]
    narrow_wrist = make_model(
        joints__lower=[-2.6, -2.6, 0.0, -0.5], joints__upper=[2.6, 2.6, 0.305, 0.5]
    )
    position, yaw = forward(narrow_wrist, [[0.3, 1.0, 0.1, PI]])  # needs q4 = pi + 2 pi k
    wrist = solve_ik(narrow_wrist, position, yaw, elbow="right")
    assert not wrist.success[0]
    pattern = r"^right elbow: joint4 = -?3\.142 rad is (above|below) its \w+ limit -?0\.5 rad$"
    assert re.match(pattern, wrist.reasons[0]), wrist.reasons[0]


def test_any_yaw_is_reached_with_the_wrist_within_its_limits() -> None:
    yaw = np.linspace(-20.0, 20.0, 401)
    position = np.tile([0.6, 0.4, 0.6], (401, 1))
    result = solve_ik(ARM, position, yaw)
    assert result.success.all()
    assert_reaches(ARM, result.q, position, yaw)


@pytest.mark.parametrize(
    ("position", "yaw", "seed"),
    [
        ([math.nan, 0.0, 0.6], 0.0, None),
        ([0.8, math.inf, 0.6], 0.0, None),
        ([0.8, 0.0, 0.6], math.nan, None),
        ([0.8, 0.0, 0.6], 0.0, [0.0, math.nan, 0.0, 0.0]),
    ],
)
def test_non_finite_input_fails(position: list[float], yaw: float, seed: list | None) -> None:
    result = solve_ik(ARM, [position], yaw, seed=seed)
    assert not result.success[0]
    assert "is not finite" in result.reasons[0]


@pytest.mark.parametrize(
    ("elbow", "method", "message"),
    [
        ("up", "geometric", "elbow 'up' is not one of 'right', 'left', ''"),
        ("right", "numeric", "method 'numeric' is not one of 'geometric', 'algebraic'"),
    ],
)
def test_unknown_options_fail(elbow: str, method: str, message: str) -> None:
    result = solve_ik(ARM, [[0.8, 0.0, 0.6], [0.7, 0.1, 0.6]], 0.0, elbow=elbow, method=method)
    assert not result.success.any()
    assert result.reasons == (message, message)


@pytest.mark.parametrize("count", [1, 3])  # one pose: the float path; three: the batch
def test_a_refusal_quotes_the_request_as_sent(count: int) -> None:
    seed = [0.5, -0.25, 0.1, 7.0]
    for yaw, shown in ((3.49, "3.49"), (-1e15, "-1000000000000000.0")):  # both beyond pi
        position = np.tile([math.nan, 0.2, 0.6], (count, 1))
        result = solve_ik(ARM, position, yaw, seed=np.tile(seed, (count, 1)))
        expected = f"target [nan, 0.2, 0.6] m, yaw {shown} rad or seed {seed} is not finite"
        assert result.reasons == (expected,) * count
    far = solve_ik(ARM, np.tile([0.8, 0.0, ARM.z_max + 0.0123], (count, 1)), 3.49)
    assert all(f"target z = {ARM.z_max + 0.0123:.6g} m" in reason for reason in far.reasons)


def test_failures_leave_the_good_rows_alone() -> None:
    position = np.array([[0.8, 0.0, 0.6], [2.0, 0.0, 0.6], [0.7, 0.2, 0.6]])
    result = solve_ik(ARM, position, 0.0)
    assert result.success.tolist() == [True, False, True]
    assert result.reasons[0] == result.reasons[2] == ""
    assert_reaches(ARM, result.q[[0, 2]], position[[0, 2]], np.zeros(2))


@given(seeds)
@settings(max_examples=20, deadline=None)
def test_empty_elbow_picks_the_branch_nearest_the_seed(seed: int) -> None:
    rng = np.random.default_rng(seed)
    q = random_q(ARM, rng, 500, 1.0)
    position, yaw = forward(ARM, q)
    start = rng.uniform(ARM.lower, ARM.upper, (500, 4))
    chosen = solve_ik(ARM, position, yaw, elbow="", seed=start)
    options = [solve_ik(ARM, position, yaw, elbow=side, seed=start) for side, _ in BRANCHES]
    distance = np.stack([np.linalg.norm((o.q - start)[:, [0, 1, 3]], axis=1) for o in options])
    distance[~np.stack([o.success for o in options])] = np.inf
    nearest = np.argmin(distance, axis=0)
    expected = np.where(nearest[:, None] == 0, options[0].q, options[1].q)
    ok = np.isfinite(distance.min(axis=0))
    assert (chosen.success == ok).all()  # exact: the same numpy calls on the same 500 rows
    np.testing.assert_allclose(chosen.q[ok], expected[ok], atol=1e-12)


def test_empty_elbow_without_seed_is_nearest_the_zero_configuration() -> None:
    position, yaw = forward(ARM, [[0.2, 1.5, 0.1, 0.4], [0.3, -1.0, 0.1, 0.0]])
    result = solve_ik(ARM, position, yaw)
    assert result.q[0, 1] > 0 and result.q[1, 1] < 0
    assert_reaches(ARM, result.q, position, yaw)


def test_mirror_branches_at_equal_distance_tie_to_the_right_elbow() -> None:
    # l1 = l2, yaw 0, no seed: the branches (a - b, 2 b, a + b), (a + b, -2 b, a - b) in
    # (q1, q2, q4) are equally far from zero; rounding alone must not pick one.
    assert ARM.l1 == ARM.l2
    angle, radius = np.meshgrid(np.linspace(-0.5, 0.5, 11), np.linspace(0.3, 1.0, 8))
    position = np.stack([radius * np.cos(angle), radius * np.sin(angle), 0.6 + 0 * angle], -1)
    batch = solve_ik(ARM, position.reshape(-1, 3), 0.0)
    assert batch.success.all() and np.all(batch.q[:, 1] > 0.0)
    assert all(solve_ik(ARM, p, 0.0).q[0, 1] > 0.0 for p in position.reshape(-1, 3))


def test_wrist_turn_nearest_the_seed_is_chosen() -> None:
    position, yaw = forward(ARM, [[0.3, 1.0, 0.1, 4.0]])
    for seed_q4 in (-4.0, 0.0, 4.0):
        result = solve_ik(ARM, position, yaw, elbow="right", seed=[0.3, 1.0, 0.1, seed_q4])
        assert abs(result.q[0, 3] - seed_q4) <= PI
        assert_reaches(ARM, result.q, position, yaw)


def test_position_shape_is_checked() -> None:
    with pytest.raises(ValueError, match="expected"):
        solve_ik(ARM, np.zeros((3, 2)), 0.0)
    with pytest.raises(ValueError, match="expected"):
        solve_ik(ARM, np.zeros(2), 0.0)  # one pose takes the float path
    with pytest.raises(ValueError):
        solve_ik(ARM, np.zeros(3), [0.0, 1.0])  # two yaws for one pose do not broadcast


# --- one pose (Python floats) against the batch (numpy) ---------------------------------------

SPECIAL_VALUES = (math.nan, math.inf, -math.inf, 1e300, -1e300, 1e-300, 0.0, -0.0)
ALL_ELBOWS, ALL_METHODS = (*ELBOWS, "up"), (*IK_METHODS, "numeric")
FAILURE_KINDS = ("not finite", "beyond the reach", "outside the stroke", "elbow: joint")


def mixed_requests(
    model: ScaraModel, rng: np.random.Generator, count: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Targets (count, 3), yaws and seeds (count, 4) of every kind: reachable, out of reach
    (both sides), z outside the stroke, beyond joint limits, and about 1 value in 30 replaced
    by NaN, an infinity, a huge, a tiny or a signed zero."""
    reach, stroke = 1.2 * model.reach_max, (model.z_min - 0.05, model.z_max + 0.05)
    position = rng.uniform([-reach, -reach, stroke[0]], [reach, reach, stroke[1]], (count, 3))
    yaw = rng.uniform(-10.0, 10.0, count)
    seed = rng.uniform(model.lower - 1.0, model.upper + 1.0, (count, 4))
    for values in (position, yaw, seed):
        special = rng.random(values.shape) < 1 / 30
        values[special] = rng.choice(SPECIAL_VALUES, special.sum())
    return position, yaw, seed


NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*(?:e[-+]?\d+)?|inf|nan)")


def assert_reasons_agree(one_by_one: tuple[str, ...], batch: tuple[str, ...]) -> None:
    """The two paths' reasons are equal, but for the joint values that a joint-limit reason
    quotes: those come from atan2 and acos, which libm (one pose) and numpy's SIMD kernels
    (the batch) may round an ulp apart, so they must agree to the >= 4 digits shown. The rest
    is exact on both paths: the request's values as sent, its radius (IEEE +, * and sqrt,
    correctly rounded in either) and the configuration's limits."""
    for one, other in zip(one_by_one, batch, strict=True):
        if "elbow: joint" not in one:
            assert one == other
            continue
        assert NUMBER.split(one) == NUMBER.split(other), (one, other)
        for a, b in zip(NUMBER.findall(one), NUMBER.findall(other), strict=True):
            assert math.isclose(float(a), float(b), rel_tol=1e-3), (one, other)


def solve_one_by_one(model: ScaraModel, position, yaw, seed, elbow: str, method: str):
    """solve_ik per pose, alternating the node's (1, 3) / (1,) / (1, 4) arrays and the
    (3,) / () / (4,) shapes of a loop over a batch; q (N, 4), success (N,), reasons."""
    results = []
    for i in range(len(position)):
        rows = slice(i, i + 1) if i % 2 else i
        one_seed = None if seed is None else seed[rows]
        results.append(solve_ik(model, position[rows], yaw[rows], elbow, method, one_seed))
    assert all(r.q.shape == (1, 4) and r.success.shape == (1,) for r in results)
    q = np.vstack([r.q for r in results])
    return q, np.concatenate([r.success for r in results]), tuple(r.reasons[0] for r in results)


@pytest.mark.parametrize("model", [ARM, make_model(geometry__l1=0.3, geometry__l2=0.8)])
@given(seed=seeds)
@settings(max_examples=4, deadline=None)
def test_one_pose_path_agrees_with_the_batch_path(model: ScaraModel, seed: int) -> None:
    position, yaw, start = mixed_requests(model, np.random.default_rng(seed), 300)
    seen = []
    for elbow in ALL_ELBOWS:
        for method in ALL_METHODS:
            for seed_q in (None, start):
                batch = solve_ik(model, position, yaw, elbow, method, seed_q)
                q, success, reasons = solve_one_by_one(model, position, yaw, seed_q, elbow, method)
                # whether a pose succeeds is decided by comparisons of values that agree to a
                # few ulp (and exactly for reach and stroke): these can differ only for a joint
                # value within a few ulp of a limit, which these uniform draws never give
                assert success.tolist() == batch.success.tolist()
                assert_reasons_agree(reasons, batch.reasons)
                np.testing.assert_allclose(q, batch.q, rtol=0, atol=1e-12)
                seen += reasons
    assert "" in seen and any("is not one of" in reason for reason in seen)
    kinds = (*FAILURE_KINDS, "inside the inner reach") if model.reach_min else FAILURE_KINDS
    for kind in kinds:
        assert any(kind in reason for reason in seen), kind


def test_float_primitives_match_the_array_primitives() -> None:
    rng = np.random.default_rng(5)
    values = np.concatenate(
        [SPECIAL_VALUES, [0.5, -0.5, 1.5, 2.5, -2.5, 1.0, -1.0], rng.uniform(-9.0, 9.0, 40)]
    )
    other = rng.permutation(values)
    finite = np.where(np.isfinite(values), values, 0.0)
    arguments = {
        "sqrt": (np.abs(values),),
        "sin": (finite,),  # the formulas pass them finite values
        "cos": (finite,),
        "arccos": (np.clip(values, -1.0, 1.0),),  # the domain the formulas give it
        "arctan2": (values, other),
        "rint": (values,),
        "ceil": (values,),
        "maximum": (values, other),
        "clip": (values, -1.0, 1.0),
        "isfinite": (values,),
        "where": (values > other, values, other),
    }
    with np.errstate(invalid="ignore"):
        for name, args in arguments.items():
            expected = getattr(ARRAY_PRIMITIVES, name)(*args)
            rows = zip(*(np.broadcast_to(a, values.shape).tolist() for a in args), strict=True)
            got = np.array([getattr(FLOAT_PRIMITIVES, name)(*row) for row in rows])
            if name in ("sin", "cos", "arccos", "arctan2"):  # numpy's SIMD code vs libm
                np.testing.assert_allclose(got, expected, rtol=1e-15, atol=1e-300, err_msg=name)
            else:  # correctly rounded (sqrt) or exact (the rest): the same bits in any kernel
                np.testing.assert_array_equal(got.astype(expected.dtype), expected, name)


def test_apply_where_evaluates_the_function_only_where_the_mask_is_set() -> None:
    def double(value):
        assert np.all(np.asarray(value) > 0.0)
        return 2.0 * value

    values = np.array([1.0, -1.0, 3.0])
    mask = values > 0.0
    np.testing.assert_array_equal(
        ARRAY_PRIMITIVES.apply_where(mask, values.copy(), double), [2, -1, 6]
    )
    floats = [
        FLOAT_PRIMITIVES.apply_where(m, v, double)
        for m, v in zip(mask, values.tolist(), strict=True)
    ]
    assert floats == [2.0, -1.0, 6.0]


# --- Jacobians ----------------------------------------------------------------------------------


@given(seeds)
@settings(max_examples=20)
def test_tool_jacobian_matches_finite_differences(seed: int) -> None:
    q = random_q(ARM, np.random.default_rng(seed), 30, 1.0)
    numeric = central_difference(lambda p: tool_configuration(ARM, p), q)
    np.testing.assert_allclose(tool_jacobian(ARM, q), numeric, atol=1e-8)
    configuration = tool_configuration(ARM, q)
    np.testing.assert_allclose(configuration[:, :3], forward(ARM, q)[0])
    np.testing.assert_allclose(configuration[:, 3:5], 0.0)
    np.testing.assert_allclose(configuration[:, 5], np.exp(q[:, 3] / PI))


def angular_velocity_columns(model: ScaraModel, q: np.ndarray) -> np.ndarray:
    """(3, 4) omega per unit joint rate, from the D-H rotations: dR/dq R^T = [omega]x."""
    rotation = forward_transform(model, q)[:3, :3]
    rotation_rate = central_difference(lambda p: forward_transform(model, p)[:3, :3], q)
    columns = []
    for joint in range(4):
        skew = rotation_rate[..., joint] @ rotation.T
        columns.append([skew[2, 1], skew[0, 2], skew[1, 0]])
    return np.array(columns).T


@given(seeds)
@settings(max_examples=20)
def test_geometric_jacobian_matches_finite_differences_of_the_dh_product(seed: int) -> None:
    q = random_q(ARM, np.random.default_rng(seed), 1, 1.0)[0]
    linear = central_difference(lambda p: forward_transform(ARM, p)[:3, 3], q)
    jacobian = geometric_jacobian(ARM, q)
    np.testing.assert_allclose(jacobian[:3], linear, atol=1e-8)
    np.testing.assert_allclose(jacobian[3:], angular_velocity_columns(ARM, q), atol=1e-8)
    np.testing.assert_allclose(task_jacobian(ARM, q), jacobian[[0, 1, 2, 5]])


@given(lengths, lengths, seeds)
@settings(max_examples=20)
def test_direct_jacobian_determinant(l1: float, l2: float, seed: int) -> None:
    model = make_model(geometry__l1=l1, geometry__l2=l2)
    q = random_q(model, np.random.default_rng(seed), 100, 1.0)
    direct = direct_jacobian(model, q)
    np.testing.assert_allclose(direct, tool_jacobian(model, q)[:, :3, :3])
    determinant = direct_jacobian_determinant(model, q)
    np.testing.assert_allclose(determinant, np.linalg.det(direct), atol=1e-12)
    np.testing.assert_allclose(determinant, -l1 * l2 * np.sin(q[:, 1]), atol=1e-12)


@given(seeds)
@settings(max_examples=20)
def test_manipulability_is_yoshikawas_measure(seed: int) -> None:
    q = random_q(ARM, np.random.default_rng(seed), 100, 1.0)
    jacobian = task_jacobian(ARM, q)
    gram_determinant = np.linalg.det(jacobian @ np.swapaxes(jacobian, 1, 2))
    measure = manipulability(ARM, q)  # sqrt(det(J J^T)), compared squared: sqrt amplifies
    np.testing.assert_allclose(measure**2, gram_determinant, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(measure, np.abs(np.linalg.det(jacobian)), atol=1e-12)


def test_stretched_and_folded_arm_is_singular() -> None:
    q = np.array([[0.3, 0.0, 0.1, 0.2], [0.3, PI, 0.1, 0.2], [0.3, PI / 2, 0.1, 0.2]])
    assert is_singular(ARM, q).tolist() == [True, True, False]
    assert manipulability(ARM, q[0]) == pytest.approx(0.0, abs=1e-15)
    assert np.linalg.matrix_rank(direct_jacobian(ARM, q[0])) == 2


# --- resolved rates -----------------------------------------------------------------------------

FAST = make_model(joints__max_velocity=[1e9, 1e9, 1e9, 1e9])


@given(seeds)
@settings(max_examples=20, deadline=None)
def test_resolved_rates_realise_the_twist_away_from_singularities(seed: int) -> None:
    rng = np.random.default_rng(seed)
    q = random_q(ARM, rng, 200, 1.0)
    q = q[np.abs(np.sin(q[:, 1])) > 0.1]
    twist = rng.uniform(-1.0, 1.0, (len(q), 4))
    result = joint_velocities_for_twist(ARM, q, twist)
    assert result.success.all() and not result.damped.any()
    realised = np.einsum("nij,nj->ni", task_jacobian(ARM, q), result.qdot)
    np.testing.assert_allclose(realised, result.scale[:, None] * twist, atol=1e-9)
    assert np.all(np.abs(result.qdot) <= ARM.max_velocity * (1 + 1e-12))
    assert np.any(result.scale < 1.0) and np.all((result.scale > 0.0) & (result.scale <= 1.0))


@given(seeds)
@settings(max_examples=20, deadline=None)
def test_speed_limits_scale_the_whole_vector(seed: int) -> None:
    rng = np.random.default_rng(seed)
    q = random_q(ARM, rng, 100, 1.0)
    twist = rng.uniform(-5.0, 5.0, (100, 4))
    limited = joint_velocities_for_twist(ARM, q, twist)
    free = joint_velocities_for_twist(FAST, q, twist)
    np.testing.assert_allclose(limited.qdot, limited.scale[:, None] * free.qdot, atol=1e-9)
    peak = np.max(np.abs(limited.qdot) / ARM.max_velocity, axis=1)
    np.testing.assert_allclose(peak[limited.scale < 1.0], 1.0)
    assert np.all(peak <= 1.0 + 1e-12)


@pytest.mark.parametrize("q2", [0.0, 1e-9, 1e-4, PI])
def test_resolved_rates_stay_finite_and_bounded_at_singularities(q2: float) -> None:
    q = np.array([0.2, q2, 0.1, 0.0])
    twist = np.array([0.3, -0.2, 0.05, 0.4])  # radial component: unrealisable when stretched
    result = joint_velocities_for_twist(ARM, q, twist)
    assert result.success and result.damped
    assert np.isfinite(result.qdot).all()
    assert np.all(np.abs(result.qdot) <= ARM.max_velocity * (1 + 1e-12))
    free = joint_velocities_for_twist(FAST, q, twist)
    jacobian = task_jacobian(FAST, q)
    normal = jacobian.T @ jacobian + damping_squared(FAST, q) * np.eye(4)
    np.testing.assert_allclose(normal @ free.qdot, jacobian.T @ twist, atol=1e-12)


def test_damping_grows_from_zero_at_the_threshold_to_its_maximum_at_the_singularity() -> None:
    q2 = np.arcsin(np.linspace(0.0, 1.0, 201)).reshape(-1, 1)
    q = np.hstack([np.zeros_like(q2), q2, np.zeros_like(q2), np.zeros_like(q2)])
    damping = damping_squared(ARM, q)
    assert damping[0] == pytest.approx(ARM.damping**2)
    assert np.all(np.diff(damping) <= 0.0)
    above = manipulability(ARM, q) >= ARM.manipulability_threshold
    assert np.all(damping[above] == 0.0) and np.all(damping[~above] > 0.0)
    # exact: for doubles w, w0 > 0, fl(w / w0) < 1 exactly when w < w0 (rounding is monotone)
    assert (damping > 0.0).tolist() == is_singular(ARM, q).tolist()


def test_non_finite_rates_input_fails_with_zero_rates() -> None:
    q = np.array([[0.2, 1.0, 0.1, 0.0], [math.nan, 1.0, 0.1, 0.0], [0.2, 1.0, 0.1, 0.0]])
    twist = np.array([[0.1, 0.0, 0.0, 0.0], [0.1, 0.0, 0.0, 0.0], [0.0, math.inf, 0.0, 0.0]])
    result = joint_velocities_for_twist(ARM, q, twist)
    assert result.success.tolist() == [True, False, False]
    assert result.reasons[0] == "" and "not finite" in result.reasons[1]
    np.testing.assert_array_equal(result.qdot[1:], 0.0)


def test_rates_that_overflow_fail_with_zero_rates() -> None:
    q = np.array([[0.2, 1.0, 0.1, 0.0]] * 2)
    twist = np.array([[sys.float_info.max] * 4, [0.1, 0.0, 0.0, 0.0]])
    result = joint_velocities_for_twist(ARM, q, twist)
    assert result.success.tolist() == [False, True]
    assert "overflow" in result.reasons[0] and result.reasons[1] == ""
    np.testing.assert_array_equal(result.qdot[0], 0.0)
    assert np.isfinite(result.qdot).all()


@pytest.mark.parametrize("q1", [1e17, -3e16, 1e300])
def test_rates_at_an_angle_too_large_for_its_sum_are_those_of_the_angle(q1: float) -> None:
    """q1 + q2 rounds to q1 here; the rates are still the ones at q1 on the circle."""
    q = np.array([[q1, 1.0, 0.1, 0.0], [0.2, 1.0, 0.1, 0.0]])
    twist = np.array([[0.1, 0.0, 0.0, 0.0]] * 2)
    result = joint_velocities_for_twist(ARM, q, twist)
    assert result.success.all() and not result.damped.any()
    on_the_circle = q.copy()
    on_the_circle[0, 0] = math.atan2(math.sin(q1), math.cos(q1))
    np.testing.assert_allclose(
        result.qdot, joint_velocities_for_twist(ARM, on_the_circle, twist).qdot, atol=1e-9
    )
