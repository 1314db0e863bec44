"""Jacobian / velocity node: tool pose and twist from `joint_states`, resolved rates.

Entry point ``scara_jacobian``. Publishes ``scara/ee_pose`` and ``scara/ee_twist`` for each
``joint_states`` message, serves ``scara/compute_jacobian``, and turns Cartesian velocity
commands on ``scara/cartesian_velocity_cmd`` into joint velocities on
``scara/joint_velocity_cmd`` (damped near singularities, scaled to the joint speed limits).
The geometry is read-only (and ``ik.*``, which it does not use); ``velocity.*`` and
``frames.base`` apply live.
"""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import PoseStamped, TwistStamped
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState

from scara_interfaces.srv import ComputeJacobian
from scara_ros.core.arm.kinematics import (
    direct_jacobian,
    direct_jacobian_determinant,
    forward,
    geometric_jacobian,
    is_singular,
    joint_velocities_for_twist,
    manipulability,
    tool_jacobian,
    tool_quaternion,
)
from scara_ros.core.arm.model import JOINT_NAMES, ScaraModel
from scara_ros.core.outcome import Verdict
from scara_ros.ros.convert import joint_state_arrays, joint_vector
from scara_ros.ros.params import apply_live, declare, run
from scara_ros.ros.schema import JACOBIAN_PARAMS


class JacobianNode(Node):
    """Tool pose, twist and resolved-rate velocity commands for one arm."""

    def __init__(self) -> None:
        super().__init__("scara_jacobian")
        values = declare(self, JACOBIAN_PARAMS)
        self.configure(values)
        apply_live(self, JACOBIAN_PARAMS, values, self.configure)
        self.q: np.ndarray | None = None
        self.pose_pub = self.create_publisher(PoseStamped, "scara/ee_pose", 10)
        self.twist_pub = self.create_publisher(TwistStamped, "scara/ee_twist", 10)
        self.joint_cmd_pub = self.create_publisher(JointState, "scara/joint_velocity_cmd", 10)
        self.create_subscription(
            JointState, "joint_states", self.on_joint_state, qos_profile_sensor_data
        )
        self.create_subscription(
            TwistStamped, "scara/cartesian_velocity_cmd", self.on_cartesian_velocity, 10
        )
        self.create_service(ComputeJacobian, "scara/compute_jacobian", self.compute_jacobian)
        self.get_logger().info(
            "following joint_states into scara/ee_pose and scara/ee_twist;"
            " serving scara/compute_jacobian"
        )

    def configure(self, values: dict) -> None:
        """Take the model and the frame from parameter values (ConfigError if bad)."""
        self.model = ScaraModel.from_params(values)
        self.base_frame = values["frames.base"]

    def on_joint_state(self, msg: JointState) -> None:
        """Publish the tool pose and twist (base frame, at the tool point) of ``msg``."""
        arrays = joint_state_arrays(msg)
        if isinstance(arrays, Verdict):
            self.get_logger().warn(arrays.reason, throttle_duration_sec=5.0)
            return
        q, qd = arrays
        v = geometric_jacobian(self.model, q) @ qd
        if not np.isfinite(v).all():
            self.get_logger().warn(
                "joint_states velocities overflow the tool twist", throttle_duration_sec=5.0
            )
            return
        position, yaw = forward(self.model, q)
        if not (np.isfinite(position).all() and np.isfinite(yaw)):
            self.get_logger().warn(
                f"joint_states positions {q.tolist()} overflow the tool pose (q1 + q2 or"
                " q1 + q2 - q4 beyond the float range)",
                throttle_duration_sec=5.0,
            )
            return
        self.q = q
        pose = PoseStamped()
        pose.header.stamp = msg.header.stamp
        pose.header.frame_id = self.base_frame
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = position.tolist()
        o = pose.pose.orientation
        o.x, o.y, o.z, o.w = tool_quaternion(yaw).tolist()
        self.pose_pub.publish(pose)
        twist = TwistStamped()
        twist.header = pose.header
        twist.twist.linear.x, twist.twist.linear.y, twist.twist.linear.z = v[:3].tolist()
        twist.twist.angular.x, twist.twist.angular.y, twist.twist.angular.z = v[3:].tolist()
        self.twist_pub.publish(twist)

    def on_cartesian_velocity(self, msg: TwistStamped) -> None:
        """Publish the joint velocities that realise ``msg`` (vx, vy, vz, wz) from here."""
        if self.q is None:
            self.get_logger().warn(
                "no joint_states yet: cartesian velocity command ignored",
                throttle_duration_sec=5.0,
            )
            return
        t = msg.twist
        twist = np.array([t.linear.x, t.linear.y, t.linear.z, t.angular.z])
        result = joint_velocities_for_twist(self.model, self.q, twist)
        if not result.success:
            self.get_logger().warn(
                f"cartesian velocity command refused: {result.reasons[0]}",
                throttle_duration_sec=1.0,
            )
            return
        command = JointState(name=list(JOINT_NAMES), velocity=result.qdot.tolist())
        command.header.stamp = self.get_clock().now().to_msg()
        self.joint_cmd_pub.publish(command)

    def compute_jacobian(
        self, request: ComputeJacobian.Request, response: ComputeJacobian.Response
    ) -> ComputeJacobian.Response:
        """The seed's 6x4 Jacobian, its 3x3 direct block and measures of conditioning."""
        q = joint_vector(self.model, request.positions, "positions")
        if isinstance(q, Verdict):
            response.success = False
            response.message = q.reason
            return response
        response.success = True
        response.jacobian = tool_jacobian(self.model, q).ravel().tolist()
        response.direct_jacobian = direct_jacobian(self.model, q).ravel().tolist()
        response.determinant = float(direct_jacobian_determinant(self.model, q))
        response.manipulability = float(manipulability(self.model, q))
        response.singular = bool(is_singular(self.model, q))
        return response


def main(args: list[str] | None = None) -> None:
    run(JacobianNode, args)


if __name__ == "__main__":
    main()
