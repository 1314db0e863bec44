"""What an independent fuzzer found, each as a user meets it: requests to the running nodes.

A far-off trajectory time and a very slow goal used to kill the simulator, a long trajectory
made it deaf, huge yaws gave wrong answers marked success, and the arm passed its limits.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from arm import Arm
from builtin_interfaces.msg import Duration
from exact import angle_gap, tracking_bound
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from watch import StateWatcher

from scara_interfaces.action import MoveJoints, MoveToPose
from scara_interfaces.srv import SolveIK
from scara_ros.client import spin_until_done
from scara_ros.core.arm.model import JOINT_NAMES, load_model

pytestmark = pytest.mark.ros

MODEL = load_model()
PERIOD = 0.01  # s: joint_states at the default 100 Hz
SCHEDULING_NOISE = 0.03  # s: what a busy 2-core machine adds to a gap between two messages
# s: what taking and planning 10 000 points on other threads of the simulator's process adds
# (measured gaps 18-26 ms in all, alone)
PLANNING_NOISE = 0.03
BOUND = tracking_bound()
REFERENCE_PRECISION = 1e-8  # rad or m: how far ruckig may place a reference past a limit


@pytest.fixture(scope="module")
def arm(ros_client, simulator) -> Arm:
    return Arm(ros_client)


def trajectory(points, times) -> JointTrajectory:
    msg = JointTrajectory(joint_names=list(JOINT_NAMES))
    for positions, t in zip(points, times, strict=True):
        seconds = int(t)
        duration = Duration(sec=seconds, nanosec=round((t - seconds) * 1e9))
        msg.points.append(
            JointTrajectoryPoint(positions=list(positions), time_from_start=duration)
        )
    return msg


def assert_alive_and_unmoved(arm: Arm, simulator, start: np.ndarray) -> None:
    arm.wait(0.3)
    assert simulator.process.poll() is None, simulator.log()
    np.testing.assert_allclose(arm.positions()[-1], start, rtol=0, atol=1e-9)


def test_a_far_off_trajectory_time_is_refused_and_the_simulator_lives(arm, simulator):
    arm.reset()
    start = arm.positions()[-1]
    arm.trajectory.publish(trajectory([[0.2, 0.7, 0.1, 0.1]], [10000.0]))
    refusal = "times_from_start [0] = 10000 s is beyond motion.max_duration = 3600 s"
    assert arm.ros.spin_until(lambda: refusal in simulator.log(), 5.0), simulator.log()
    assert_alive_and_unmoved(arm, simulator, start)


@pytest.mark.parametrize("scaling", [1e-5, 1e-300])
def test_a_goal_slower_than_the_bound_is_refused_on_arrival(arm, simulator, scaling):
    arm.reset()
    start = arm.positions()[-1]
    goal = MoveJoints.Goal(positions=[0.3, 0.8, 0.1, 0.2], velocity_scaling=scaling)
    assert not arm.send(arm.move_joints, goal).accepted
    assert_alive_and_unmoved(arm, simulator, start)
    assert "goal rejected: ruckig " in simulator.log()


def test_a_slow_goal_within_the_bound_runs_and_cancels(arm, simulator):
    arm.reset()
    goal = MoveJoints.Goal(positions=[0.3, 0.8, 0.1, 0.2], velocity_scaling=1e-4)
    handle = arm.send(arm.move_joints, goal)
    assert handle.accepted
    arm.wait(0.5)
    assert spin_until_done(arm.ros.executor, handle.cancel_goal_async(), 10.0)
    assert "canceled" in arm.result(handle).message
    assert simulator.process.poll() is None


def test_a_long_trajectory_stalls_neither_the_states_nor_the_services(arm, simulator):
    arm.reset()
    times = 0.02 * np.arange(1, 10_001)
    points = np.column_stack(
        [0.3 * np.sin(0.5 * times), 0.5 + 0.3 * np.sin(0.3 * times), 0.05 + 0.0 * times, times * 0]
    )
    with StateWatcher() as watcher:
        arm.trajectory.publish(trajectory(points, times))
        arm.wait(1.5)
        sent = time.monotonic()
        assert arm.ros.call(Trigger, "/scara/reset", Trigger.Request(), timeout=2.0).success
        assert time.monotonic() - sent < 0.5
        target = [0.4, 0.9, 0.1, -0.3]
        arm.trajectory.publish(trajectory([target], [1.0]))
        arm.wait(2.0)
    np.testing.assert_allclose(arm.positions()[-1], target, atol=1e-3)
    assert watcher.max_gap() < 2 * PERIOD + PLANNING_NOISE
    assert simulator.log().count("points arrive after their time_from_start") == 1


@pytest.mark.parametrize("yaw", [1e10, 1e15, -1e300, 1e308])
def test_huge_yaws_are_solved_on_the_circle(ros_client, ik_node, yaw):
    request = SolveIK.Request(yaw=yaw, elbow="right")
    request.position.x, request.position.y, request.position.z = 0.8, 0.2, 0.6
    response = ros_client.call(SolveIK, "/scara/solve_ik", request)
    assert response.success, response.message
    q1, q2, _, q4 = response.solution.position
    assert angle_gap(q1 + q2 - q4, yaw) < 1e-12


def test_move_to_pose_with_a_huge_yaw_ends_at_that_yaw(arm):
    arm.reset()
    goal = MoveToPose.Goal(yaw=1e15, elbow="right")
    goal.position.x, goal.position.y, goal.position.z = 0.8, 0.2, 0.6
    result = arm.result(arm.send(arm.move_to_pose, goal))
    assert result.success, result.message
    q1, q2, _, q4 = result.final_positions
    assert angle_gap(q1 + q2 - q4, 1e15) < 3e-3  # three joints within the goal tolerance


def assert_within_limits(positions: np.ndarray, margin) -> None:
    assert np.all(positions >= MODEL.lower - margin), (positions.min(0) - MODEL.lower).tolist()
    assert np.all(positions <= MODEL.upper + margin), (positions.max(0) - MODEL.upper).tolist()


def test_velocity_commands_stop_the_arm_at_its_limits(arm):
    arm.reset()
    arm.command_velocity([2.6, 3.5, 0.0, 0.0], 1.5)
    arm.wait(0.5)
    positions = arm.positions()
    assert positions[-1][1] > MODEL.upper[1] - 1e-3  # it got to the joint-2 limit
    assert_within_limits(positions, BOUND)


@pytest.mark.parametrize("corner", ["upper", "lower"])
def test_goals_to_a_corner_of_the_limits_stay_within_them(arm, corner):
    arm.reset()
    target = getattr(MODEL, corner)
    feedback = []
    future = arm.move_joints.send_goal_async(
        MoveJoints.Goal(positions=target.tolist()), feedback_callback=feedback.append
    )
    assert spin_until_done(arm.ros.executor, future, 10.0)
    assert arm.result(future.result()).success
    arm.wait(0.5)
    assert_within_limits(np.array([f.feedback.desired for f in feedback]), REFERENCE_PRECISION)
    assert_within_limits(arm.positions(), BOUND)
