"""/tf and /tf_static of simulated arms, as robot_state_publisher would publish them.

For machines without robot_state_publisher (the simulators' ``publish_tf``): each arm's
moving joints' transforms (:mod:`scara_ros.core.arm.frames`) on ``/tf`` with every joint
state, in one message for all arms (while subscribed: a volatile topic), and the fixed
joints' once on the latched ``/tf_static``. Both topics exist only while the publisher is
on. Each arm's frames carry its prefix (robot_state_publisher's ``frame_prefix``), ``""``
for an arm in the root namespace.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from tf2_msgs.msg import TFMessage

from scara_ros.core.arm.frames import ChainJoint, fixed_joints, joint_transforms, moving_joints
from scara_ros.ros.listened import Listened
from scara_ros.ros.serialized import SerializedTransforms

TF_TOPIC, TF_STATIC_TOPIC = "/tf", "/tf_static"
TF_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)  # tf2's broadcaster's
TF_STATIC_QOS = QoSProfile(  # tf2's static broadcaster's: a late subscriber gets it
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)


def frame_prefix(namespace: str) -> str:
    """The frame prefix of an arm in ROS ``namespace``: ``""`` in the root, else the
    namespace without its leading slash and with a trailing one (``cell1/arm1/``)."""
    stripped = namespace.strip("/")
    return f"{stripped}/" if stripped else ""


def prefixed_frames(joints: Sequence[ChainJoint], prefixes: Sequence[str]) -> list[tuple]:
    """(parent, child) frame names of ``joints`` for each arm's prefix, arm by arm."""
    return [(p + joint.parent, p + joint.child) for p in prefixes for joint in joints]


class TfPublisher:
    """The transforms of arms with the kinematic ``chain`` and frame ``prefixes`` on
    ``node``'s /tf and /tf_static, while on (:meth:`switch`)."""

    def __init__(self, node: Node, chain: Sequence[ChainJoint], prefixes: Sequence[str]) -> None:
        self.node, self.arms = node, len(prefixes)
        self.moving, self.fixed = moving_joints(chain), fixed_joints(chain)
        self.moving_bytes = SerializedTransforms(prefixed_frames(self.moving, prefixes))
        self.fixed_bytes = SerializedTransforms(prefixed_frames(self.fixed, prefixes))
        self.publishers: tuple = ()  # (tf, tf_static) while on
        self.listened: Listened | None = None

    @property
    def on(self) -> bool:
        return bool(self.publishers)

    def switch(self, on: bool, stamp_ns: int) -> None:
        """Make both topics and latch the fixed transforms stamped ``stamp_ns`` (ns), or
        destroy them; nothing if already so."""
        if on == self.on:
            return
        if not on:
            for publisher in self.publishers:
                self.node.destroy_publisher(publisher)
            self.publishers, self.listened = (), None
            return
        tf = self.node.create_publisher(TFMessage, TF_TOPIC, TF_QOS)
        tf_static = self.node.create_publisher(TFMessage, TF_STATIC_TOPIC, TF_STATIC_QOS)
        self.publishers, self.listened = (tf, tf_static), Listened(tf)
        no_motion = np.zeros((self.arms, 4))  # the fixed joints' transforms need no position
        tf_static.publish(self._serialized(self.fixed, self.fixed_bytes, no_motion, stamp_ns))

    def publish(self, positions: Sequence[Sequence[float]], stamp_ns: int) -> None:
        """The moving joints' transforms at each arm's joint ``positions`` (rad, rad, m, rad)
        on /tf, stamped ``stamp_ns`` (ns), if on and subscribed."""
        if self.listened is not None and self.listened():
            q = np.asarray(positions, dtype=float)
            data = self._serialized(self.moving, self.moving_bytes, q, stamp_ns)
            self.publishers[0].publish(data)

    @staticmethod
    def _serialized(
        joints: Sequence[ChainJoint],
        message: SerializedTransforms,
        positions: np.ndarray,
        stamp_ns: int,
    ) -> bytes:
        translations, quaternions = joint_transforms(joints, positions)
        return message.serialized(
            stamp_ns, translations.reshape(-1, 3), quaternions.reshape(-1, 4)
        )
