"""The `scara_ik_service` entry point as a real process, called over Fast DDS."""

from __future__ import annotations

import math
import subprocess

import numpy as np
import pytest
from conftest import BIN, start_node

from scara_interfaces.srv import SolveFK, SolveIK
from scara_ros.core.arm.kinematics import forward
from scara_ros.core.arm.model import JOINT_NAMES, load_model

pytestmark = pytest.mark.ros

MODEL = load_model()


@pytest.fixture(scope="module", autouse=True)
def ik_node():
    yield from start_node("scara_ik_service")


def ik_request(x, y, z, yaw=0.0, elbow="", method="", seed=()) -> SolveIK.Request:
    request = SolveIK.Request(yaw=float(yaw), elbow=elbow, method=method, seed=list(seed))
    request.position.x, request.position.y, request.position.z = float(x), float(y), float(z)
    return request


def solve(ros_client, **kwargs) -> SolveIK.Response:
    return ros_client.call(SolveIK, "/scara/solve_ik", ik_request(**kwargs))


def random_configurations(count: int, seed: int = 7) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(MODEL.lower, MODEL.upper, size=(count, 4))


@pytest.mark.parametrize("method", ["geometric", "algebraic", ""])
def test_solution_reaches_target_on_requested_branch(ros_client, method):
    for q in random_configurations(20):
        (x, y, z), yaw = (v.tolist() for v in forward(MODEL, q))
        elbow = "right" if q[1] > 0 else "left"
        response = solve(ros_client, x=x, y=y, z=z, yaw=yaw, elbow=elbow, method=method)
        assert response.success, response.message
        assert list(response.solution.name) == list(JOINT_NAMES)
        solution = np.array(response.solution.position)
        position, solved_yaw = forward(MODEL, solution)
        np.testing.assert_allclose(position, [x, y, z], atol=1e-9)
        assert abs(math.remainder(float(solved_yaw) - yaw, 2 * math.pi)) < 1e-9
        assert np.sign(solution[1]) == np.sign(q[1])


def test_empty_elbow_follows_the_seed(ros_client):
    q = np.array([0.3, 1.0, 0.1, 0.2])
    (x, y, z), yaw = (v.tolist() for v in forward(MODEL, q))
    mirrored_seed = [0.0, -1.0, 0.0, 0.0]
    for seed, sign in (([0.3, 1.0, 0.1, 0.2], 1.0), (mirrored_seed, -1.0)):
        response = solve(ros_client, x=x, y=y, z=z, yaw=yaw, seed=seed)
        assert response.success, response.message
        assert np.sign(response.solution.position[1]) == sign


@pytest.mark.parametrize(
    ("kwargs", "expected"),
    [
        ({"x": math.nan, "y": 0.0, "z": 0.5}, "finite"),
        ({"x": math.inf, "y": 0.0, "z": 0.5}, "finite"),
        ({"x": 1.2, "y": 0.0, "z": 0.5}, f"{MODEL.reach_max:.4g}"),
        ({"x": 0.8, "y": 0.0, "z": MODEL.z_max + 0.05}, "stroke"),
        ({"x": 0.8, "y": 0.0, "z": 0.5, "elbow": "up"}, "elbow"),
        ({"x": 0.8, "y": 0.0, "z": 0.5, "method": "newton"}, "method"),
        ({"x": 0.8, "y": 0.0, "z": 0.5, "seed": [0.0, 1.0]}, "expected 4"),
        ({"x": 0.8, "y": 0.0, "z": 0.5, "seed": [0.0, math.nan, 0.0, 0.0]}, "finite"),
    ],
)
def test_bad_requests_are_refused_and_the_node_keeps_serving(ros_client, kwargs, expected):
    response = solve(ros_client, **kwargs)
    assert not response.success
    assert expected in response.message
    assert solve(ros_client, x=0.8, y=0.1, z=0.5).success


def test_fk_matches_the_core(ros_client):
    for q in random_configurations(10, seed=3):
        response = ros_client.call(SolveFK, "/scara/solve_fk", SolveFK.Request(positions=q))
        assert response.success, response.message
        position, yaw = forward(MODEL, q)
        p = response.position
        np.testing.assert_allclose([p.x, p.y, p.z], position, atol=1e-12)
        assert response.yaw == pytest.approx(float(yaw), abs=1e-12)


@pytest.mark.parametrize(
    ("positions", "expected"),
    [
        ([0.0, 0.0, 0.1], "expected 4"),
        ([0.0, 0.0, 0.1, 0.0, 0.0], "expected 4"),
        ([math.nan, 0.0, 0.1, 0.0], "joint1"),
        ([0.0, 3.0, 0.1, 0.0], "joint2"),
        ([0.0, 0.0, 0.5, 0.0], "joint3"),
    ],
)
def test_bad_fk_requests_are_refused(ros_client, positions, expected):
    response = ros_client.call(SolveFK, "/scara/solve_fk", SolveFK.Request(positions=positions))
    assert not response.success
    assert expected in response.message


@pytest.mark.parametrize(
    ("override", "parameter"),
    [("geometry.l1:=-0.5", "geometry.l1"), ("joints.upper:=[-3.0,1.0,0.3,1.0]", "joints.upper")],
)
def test_impossible_geometry_stops_the_node_at_start(override, parameter):
    command = [str(BIN / "scara_ik_service"), "--ros-args", "-p", override]
    result = subprocess.run(command, capture_output=True, text=True, timeout=30)
    assert result.returncode != 0
    assert parameter in result.stderr
