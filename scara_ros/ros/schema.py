"""Each node entry point's parameters as ParamSpec rows, without ROS imports: the nodes
declare them, and ``--help`` lists them without starting rclpy."""

from __future__ import annotations

import dataclasses

from scara_ros.core.arm.model import model_params
from scara_ros.core.motion.joint_trajectory import CONTROLLER_PARAMS
from scara_ros.core.motion.limits import MOTION_PARAMS
from scara_ros.core.params import ParamSpec, StringList
from scara_ros.core.physics.computed_torque import CONTROL_PARAMS
from scara_ros.core.physics.dynamics import DYNAMICS_PARAMS
from scara_ros.core.physics.payload import PAYLOAD_PARAMS
from scara_ros.core.physics.simulation import SIMULATION_PARAMS

IK_SERVICE_PARAMS = model_params("ik.")
FRAME_PARAMS = (
    ParamSpec("frames.base", "frame of the published pose and twist (REP 103 base)", kind=str),
)
JACOBIAN_PARAMS = model_params("velocity.") + FRAME_PARAMS
PUBLISH_PARAMS = (
    ParamSpec(
        "publish_rate", "joint_states rate in simulated time (Hz)", minimum=1.0, maximum=1000.0
    ),
    ParamSpec(
        "publish_clock", "publish /clock with the simulated time and stamp with it", kind=bool
    ),
    ParamSpec(
        "publish_tf",
        "publish each link's transform on /tf with each joint state and the fixed ones on"
        " /tf_static, as robot_state_publisher does (frames prefixed by the arm's namespace)",
        kind=bool,
    ),
    ParamSpec(
        "real_time_factor",
        "simulated seconds per wall second; 0: as fast as possible",
        minimum=0.0,
        maximum=1000.0,
    ),
)
SIMULATOR_PARAMS = (
    model_params("ik.")  # for MoveToPose; velocity.* are the Jacobian node's
    + DYNAMICS_PARAMS
    + CONTROL_PARAMS
    + PAYLOAD_PARAMS
    + SIMULATION_PARAMS
    + PUBLISH_PARAMS
    + MOTION_PARAMS
    + CONTROLLER_PARAMS
)
PER_ARM_PREFIX = "initial_positions_of."  # + an arm's namespace, dots for slashes: the fleet's
ARMS = ParamSpec(
    "arms", "namespaces of the arms, relative to the node's", kind=StringList, read_only=True
)


def initial_spec(name: str) -> ParamSpec:
    """The optional parameter with the initial positions of arm ``name``."""
    return ParamSpec(
        f"{PER_ARM_PREFIX}{name.replace('/', '.')}",
        f"joint positions of {name} at start and reset (rad, rad, m, rad)",
        list,
        read_only=True,
    )


FLEET_PARAMS = (
    ARMS,
    *(
        dataclasses.replace(spec, read_only=True) if spec.name == "initial_positions" else spec
        for spec in SIMULATOR_PARAMS
        if spec.name != "publish_clock"
    ),
)
PANEL_PARAMS = (
    *model_params(),
    ParamSpec(
        "host",
        "address the page is served on (127.0.0.1: this machine only; 0.0.0.0: every interface)",
        kind=str,
        read_only=True,
    ),
    ParamSpec("port", "TCP port of the page", kind=int, minimum=1, maximum=65535, read_only=True),
)
