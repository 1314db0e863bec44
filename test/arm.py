"""A test process's view of one simulated arm: its action clients, publishers and states."""

from __future__ import annotations

import time

import numpy as np
from rclpy.action import ActionClient
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from scara_interfaces.action import MoveJoints, MoveToPose
from scara_ros.client import spin_until_done
from scara_ros.core.arm.model import JOINT_NAMES


class Arm:
    """Action clients, publishers and the joint states seen by this process."""

    def __init__(self, ros_client, depth: int = 100) -> None:
        """``depth``: the joint states kept while this process does not spin (a test that
        needs every one of a move's states on a loaded machine asks for a few seconds')."""
        self.ros = ros_client
        node = ros_client.node
        self.states: list[JointState] = []
        node.create_subscription(JointState, "/joint_states", self.states.append, depth)
        self.move_joints = ActionClient(node, MoveJoints, "/scara/move_joints")
        self.move_to_pose = ActionClient(node, MoveToPose, "/scara/move_to_pose")
        self.trajectory = node.create_publisher(JointTrajectory, "/scara/joint_trajectory", 10)
        self.velocity = node.create_publisher(JointState, "/scara/joint_velocity_cmd", 10)
        assert self.move_joints.wait_for_server(timeout_sec=15)
        assert self.move_to_pose.wait_for_server(timeout_sec=15)
        assert ros_client.spin_until(
            lambda: (
                self.trajectory.get_subscription_count() > 0
                and self.velocity.get_subscription_count() > 0
            ),
            15,
        ), "the simulator did not subscribe to its motion topics"

    def reset(self, home: np.ndarray | None = None) -> None:
        """Reset the arm; return once joint states of the reset arm have come (with ``home``,
        the initial positions: once this process has taken every state before the reset,
        however many a deep history kept)."""
        assert self.ros.call(Trigger, "/scara/reset", Trigger.Request()).success
        self.wait(0.2)
        if home is not None:
            assert self.ros.spin_until(lambda: self.at(home), 10.0), "no state of the reset arm"
        self.states.clear()
        self.wait(0.1)
        assert self.ros.spin_until(lambda: len(self.states) >= 3, 10.0), "no /joint_states"

    def at(self, position: np.ndarray) -> bool:
        """Whether the latest joint state is at ``position``."""
        return bool(self.states) and np.allclose(self.positions()[-1], position)

    def command_velocity(self, velocity: list[float], seconds: float) -> None:
        """Publish joint ``velocity`` every 50 ms for ``seconds``."""
        command = JointState(name=list(JOINT_NAMES), velocity=velocity)
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.velocity.publish(command)
            self.wait(0.05)

    def wait(self, seconds: float) -> None:
        self.ros.spin_until(lambda: False, timeout=seconds)

    def send(self, client: ActionClient, goal):
        future = client.send_goal_async(goal)
        assert spin_until_done(self.ros.executor, future, 10.0)
        return future.result()

    def result(self, handle, timeout: float = 30.0):
        future = handle.get_result_async()
        assert spin_until_done(self.ros.executor, future, timeout)
        return future.result().result

    def positions(self) -> np.ndarray:
        return np.array([m.position for m in self.states])

    def velocities(self) -> np.ndarray:
        return np.array([m.velocity for m in self.states])
