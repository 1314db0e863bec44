"""IK service node: `scara/solve_ik` and `scara/solve_fk` for the AdeptThree.

Entry point ``scara_ik_service``. Requests are checked and solved by the core; a refused
request gets ``success = false`` and a message naming the problem and the limit. The
geometry is read-only (and ``velocity.*``, which it does not use); ``ik.reach_tolerance``
applies live.
"""

from __future__ import annotations

from rclpy.node import Node
from sensor_msgs.msg import JointState

from scara_interfaces.srv import SolveFK, SolveIK
from scara_ros.core.arm.kinematics import forward
from scara_ros.core.arm.model import JOINT_NAMES, ScaraModel
from scara_ros.core.outcome import Verdict
from scara_ros.ros.convert import joint_vector, solve_pose
from scara_ros.ros.params import apply_live, declare, run
from scara_ros.ros.schema import IK_SERVICE_PARAMS


class IKServiceNode(Node):
    """Serves inverse and forward kinematics of one arm model."""

    def __init__(self) -> None:
        super().__init__("scara_ik_service")
        values = declare(self, IK_SERVICE_PARAMS)
        self.model = ScaraModel.from_params(values)
        apply_live(self, IK_SERVICE_PARAMS, values, self.set_model)
        self.create_service(SolveIK, "scara/solve_ik", self.solve_ik)
        self.create_service(SolveFK, "scara/solve_fk", self.solve_fk)
        self.get_logger().info("serving scara/solve_ik and scara/solve_fk")

    def set_model(self, values: dict) -> None:
        self.model = ScaraModel.from_params(values)

    def solve_ik(self, request: SolveIK.Request, response: SolveIK.Response) -> SolveIK.Response:
        """Joint values that put the tool at the requested position and yaw."""
        seed = joint_vector(self.model, request.seed, "seed", allow_empty=True)
        if isinstance(seed, Verdict):
            return _refuse(response, seed.reason)
        q = solve_pose(
            self.model, request.position, request.yaw, request.elbow, request.method, seed
        )
        if isinstance(q, Verdict):
            return _refuse(response, q.reason)
        response.success = True
        response.solution = JointState(name=list(JOINT_NAMES), position=q)
        response.solution.header.stamp = self.get_clock().now().to_msg()
        return response

    def solve_fk(self, request: SolveFK.Request, response: SolveFK.Response) -> SolveFK.Response:
        """Tool position and yaw of the requested joint values."""
        q = joint_vector(self.model, request.positions, "positions")
        if isinstance(q, Verdict):
            return _refuse(response, q.reason)
        position, yaw = forward(self.model, q)
        response.success = True
        response.position.x, response.position.y, response.position.z = position.tolist()
        response.yaw = float(yaw)
        return response


def _refuse(response, message: str):
    response.success = False
    response.message = message
    return response


def main(args: list[str] | None = None) -> None:
    run(IKServiceNode, args)


if __name__ == "__main__":
    main()
