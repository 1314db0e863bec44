"""The cost of one /tf message (publish_tf) as the simulators make it, against the message
built and serialized by rclpy, for 1, 10 and 100 arms.

Run: ``python benchmarks/bench_tf.py [--repeats N]``. Both make the same bytes from the same
joint positions: the simulators' way computes every moving joint's transform in one numpy
pass (``core/arm/frames.py``) and writes them into a serialized template
(``ros/serialized.py``); the baseline fills a ``TFMessage`` of ``TransformStamped`` and
serializes it. Prints microseconds per message (best of the repeats, the least disturbed by
other processes) and the ratio. Targets: at most half the baseline's time for one arm, and
one arm's message at most 5 % of a 100 Hz tick (500 us).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from geometry_msgs.msg import TransformStamped
from rclpy.serialization import serialize_message
from tf2_msgs.msg import TFMessage

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # measure this source tree

from scara_ros.core.arm.frames import ChainJoint, joint_transforms, moving_joints, robot_chain
from scara_ros.core.arm.model import load_model
from scara_ros.ros.serialized import SerializedTransforms
from scara_ros.ros.tf_publisher import prefixed_frames

STAMP_NS = 1_797_000_000_123_456_789
MAX_RATIO, MAX_ONE_ARM_US = 0.5, 500.0


def best_us(run: Callable[[], bytes], repeats: int) -> float:
    """Shortest time of one call among ``repeats`` (us)."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        run()
        times.append(time.perf_counter() - start)
    return min(times) * 1e6


def as_message(joints: tuple[ChainJoint, ...], prefixes: list[str], q: np.ndarray) -> bytes:
    """The baseline: a TFMessage filled field by field, serialized by rclpy."""
    translations, quaternions = joint_transforms(joints, q)
    message = TFMessage()
    sec, nanosec = divmod(STAMP_NS, 1_000_000_000)
    for arm, prefix in enumerate(prefixes):
        for k, joint in enumerate(joints):
            transform = TransformStamped(child_frame_id=prefix + joint.child)
            transform.header.frame_id = prefix + joint.parent
            transform.header.stamp.sec, transform.header.stamp.nanosec = sec, nanosec
            t, r = transform.transform.translation, transform.transform.rotation
            t.x, t.y, t.z = translations[arm, k].tolist()
            r.x, r.y, r.z, r.w = quaternions[arm, k].tolist()
            message.transforms.append(transform)
    return serialize_message(message)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=200)
    args = parser.parse_args()
    model = load_model()
    joints = moving_joints(robot_chain(model))
    rng = np.random.default_rng(7)
    print(f"{'arms':>5} {'bytes us':>9} {'message us':>11} {'ratio':>6}  targets")
    for arms in (1, 10, 100):
        prefixes = [f"arm{i}/" if arms > 1 else "" for i in range(arms)]
        q = rng.uniform(model.lower, model.upper, (arms, 4))
        template = SerializedTransforms(prefixed_frames(joints, prefixes))

        def as_bytes(q=q, template=template) -> bytes:
            translations, quaternions = joint_transforms(joints, q)
            return template.serialized(
                STAMP_NS, translations.reshape(-1, 3), quaternions.reshape(-1, 4)
            )

        assert as_bytes() == as_message(joints, prefixes, q), "the two ways differ"
        fast = best_us(as_bytes, args.repeats)
        slow = best_us(lambda q=q, p=prefixes: as_message(joints, p, q), args.repeats)
        verdict = ""
        if arms == 1:
            met = fast / slow <= MAX_RATIO and fast <= MAX_ONE_ARM_US
            verdict = "met" if met else "MISSED"
        print(f"{arms:5} {fast:9.1f} {slow:11.1f} {fast / slow:6.3f}  {verdict}")


if __name__ == "__main__":
    main()
