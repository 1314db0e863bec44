"""A /joint_states watcher that spins in a thread of its own, whatever the test is doing."""

from __future__ import annotations

import threading

import numpy as np
import rclpy
from rclpy.context import Context
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from sensor_msgs.msg import JointState


class StateWatcher:
    """Every /joint_states message's send stamp (s) and positions, from its own executor.

    The stamps are the simulator's, so the gaps between them are its own, not the delays of
    a test process busy elsewhere; messages with the frame id ``ignored_frame`` (a test's
    own) are left out. Use as a context manager.
    """

    def __init__(self, topic: str = "/joint_states", ignored_frame: str | None = None) -> None:
        self.ignored_frame = ignored_frame
        self.stamps: list[float] = []
        self.positions: list[list[float]] = []
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("scara_state_watcher", context=self.context)
        self.node.create_subscription(JointState, topic, self.receive, 1000)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self.spin, daemon=True)

    def spin(self) -> None:
        try:
            while self.context.ok():
                self.executor.spin_once(timeout_sec=0.05)
        except ExternalShutdownException:
            pass  # the context shut down while waiting: the watcher is closing

    def receive(self, msg: JointState) -> None:
        if msg.header.frame_id == self.ignored_frame:
            return
        self.stamps.append(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)
        self.positions.append(list(msg.position))

    def max_gap(self) -> float:
        """The longest time (s) between two consecutive states."""
        return float(np.diff(self.stamps).max())

    def __enter__(self) -> StateWatcher:
        self.thread.start()
        return self

    def __exit__(self, *_) -> None:
        self.context.try_shutdown()
        self.thread.join(timeout=5.0)
        self.executor.shutdown()
        self.node.destroy_node()
