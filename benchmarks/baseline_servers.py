"""Transport-floor processes for the benchmarks (benchmark only, not installed).

``python baseline_servers.py fixed``: a SolveIK server that answers every request with one
fixed solution, building its response like the real node. ``... trigger``: a std_srvs
Trigger server. ``... bare RATE``: a bare Python loop publishing JointState at RATE Hz.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from scara_interfaces.srv import SolveIK
from scara_ros.core.arm.model import JOINT_NAMES

FIXED_SOLUTION = [0.1, 0.2, 0.05, 0.3]


class FixedIKServer(Node):
    def __init__(self) -> None:
        super().__init__("bench_fixed_ik")
        self.create_service(SolveIK, "bench/fixed_ik", self.answer)

    def answer(self, request: SolveIK.Request, response: SolveIK.Response):
        response.success = True
        response.solution = JointState(name=list(JOINT_NAMES), position=FIXED_SOLUTION)
        response.solution.header.stamp = self.get_clock().now().to_msg()
        return response


class TriggerServer(Node):
    def __init__(self) -> None:
        super().__init__("bench_trigger")
        self.create_service(Trigger, "bench/trigger", self.answer)

    def answer(self, request: Trigger.Request, response: Trigger.Response):
        response.success = True
        return response


@contextmanager
def running(make_node: Callable[[], Node]) -> Iterator[Node]:
    """A node in the default context, stopped cleanly on Ctrl-C or shutdown."""
    rclpy.init()
    node = make_node()
    try:
        yield node
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def publish_bare(node: Node, rate_hz: float) -> None:
    """Publish JointState on bench/bare_joint_states at ``rate_hz`` until shutdown."""
    publisher = node.create_publisher(JointState, "bench/bare_joint_states", 10)
    period, deadline = 1.0 / rate_hz, time.monotonic()
    while rclpy.ok():
        msg = JointState(name=list(JOINT_NAMES), position=[0.0] * 4, velocity=[0.0] * 4)
        msg.header.stamp = node.get_clock().now().to_msg()
        publisher.publish(msg)
        deadline += period
        time.sleep(max(0.0, deadline - time.monotonic()))


def main() -> None:
    kind = sys.argv[1]
    if kind == "bare":
        with running(lambda: rclpy.create_node("bench_bare_publisher")) as node:
            publish_bare(node, float(sys.argv[2]))
        return
    servers = {"fixed": FixedIKServer, "trigger": TriggerServer}
    with running(servers[kind]) as node:
        rclpy.spin(node)


if __name__ == "__main__":
    main()
