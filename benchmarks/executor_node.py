"""A node entry point spun by a chosen executor (benchmark only, not installed).

``python executor_node.py ik|simulator single|pool|events [--ros-args ...]``: the IK service
or the joint simulator, exactly as its entry point starts it, but spun by rclpy's
SingleThreadedExecutor, the simulator's PoolExecutor, or rclpy.experimental.EventsExecutor.
"""

from __future__ import annotations

import sys

from rclpy.executors import SingleThreadedExecutor
from rclpy.experimental import EventsExecutor

from scara_ros.nodes import ik_service, joint_simulator
from scara_ros.ros.params import run

NODES = {
    "ik": ik_service.IKServiceNode,
    "simulator": joint_simulator.JointSimulatorNode,
}
EXECUTORS = {
    "single": SingleThreadedExecutor,
    "pool": joint_simulator.executor,
    "events": EventsExecutor,
}

if __name__ == "__main__":
    node, executor = sys.argv[1:3]
    run(NODES[node], [sys.argv[0], *sys.argv[3:]], executor=EXECUTORS[executor])
