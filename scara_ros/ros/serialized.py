"""Joint states and transforms written straight into their serialized (CDR) form, for a raw
publish.

Publishing a message object makes rclpy convert it to C and serialize it: half of a
publish's cost, measured with a subscriber in another process (55 us against 28 us for the
same bytes). A publisher takes serialized bytes as well, and an arm's joint names never
change, so all its states have one layout: the stamp and the 12 floats are packed into a
template at offsets found by serializing a message of marker values with rclpy's own
serializer (no CDR layout written here). Subscribers receive the same ``JointState``. The
transforms between fixed frames (/tf) have one layout too: their bytes, transforms included,
take 0.37 of the time of building and serializing the ``TFMessage`` for one arm (29 against
78 us) and 0.013 for 100 arms (68 us against 5.3 ms: ``benchmarks/bench_tf.py``,
docs/benchmarks.md).
"""

from __future__ import annotations

import struct
from array import array
from collections.abc import Sequence

import numpy as np
from geometry_msgs.msg import TransformStamped
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState
from tf2_msgs.msg import TFMessage

_STAMP_MARK = (0x1EADBEEF, 0x2BADF00D)  # sec, nanosec
_FIELDS = ("position", "velocity", "effort")


class SerializedJointState:
    """A ``JointState`` of ``names`` as bytes: the frame ``frame_id``, one value per name in
    each of position, velocity and effort."""

    def __init__(self, names: Sequence[str], frame_id: str = "") -> None:
        count = len(names)
        marker = JointState(name=list(names))
        marker.header.frame_id = frame_id
        marker.header.stamp.sec, marker.header.stamp.nanosec = _STAMP_MARK
        marks = {
            field: [float(1000 * (k + 1) + joint + 0.5) for joint in range(count)]
            for k, field in enumerate(_FIELDS)
        }
        for field, values in marks.items():
            setattr(marker, field, array("d", values))
        template = serialize_message(marker)
        order = "<" if template[1] == 1 else ">"  # the CDR encapsulation's byte order
        self._stamp = struct.Struct(f"{order}iI")
        self._vector = struct.Struct(f"{order}{count}d")
        self._stamp_at = _offset(template, self._stamp.pack(*_STAMP_MARK))
        self._vector_at = [_offset(template, self._vector.pack(*marks[f])) for f in _FIELDS]
        self._buffer = bytearray(template)
        self._packed: tuple = (None, None, None)  # the sequences in the buffer

    def serialized(
        self,
        stamp_ns: int,
        position: Sequence[float],
        velocity: Sequence[float],
        effort: Sequence[float],
    ) -> bytes:
        """The message stamped ``stamp_ns`` (ns) with these values (one per name; sequences
        not changed in place, such as tuples: those of the last call are not packed again)."""
        buffer = self._buffer
        self._stamp.pack_into(buffer, self._stamp_at, *divmod(stamp_ns, 1_000_000_000))
        packed = self._packed
        if position is not packed[0] or velocity is not packed[1] or effort is not packed[2]:
            pack, (position_at, velocity_at, effort_at) = self._vector.pack_into, self._vector_at
            pack(buffer, position_at, *position)
            pack(buffer, velocity_at, *velocity)
            pack(buffer, effort_at, *effort)
            self._packed = position, velocity, effort
        return bytes(buffer)


class SerializedTransforms:
    """A ``TFMessage`` as bytes: one transform per (parent, child) of ``frames``, all stamped
    alike; the values are written through numpy views of the template's CDR body."""

    def __init__(self, frames: Sequence[tuple[str, str]]) -> None:
        marker = TFMessage(transforms=[_marked(k, *pair) for k, pair in enumerate(frames)])
        template = serialize_message(marker)
        order = "<" if template[1] == 1 else ">"  # the CDR encapsulation's byte order
        self._buffer = bytearray(template)
        body = memoryview(self._buffer)[_ENCAPSULATION:]  # CDR aligns from the body's start
        self._words = np.frombuffer(body[: len(body) // 4 * 4], dtype=f"{order}u4")
        self._doubles = np.frombuffer(body[: len(body) // 8 * 8], dtype=f"{order}f8")
        stamps = [struct.pack(f"{order}iI", *_stamp_marks(k)) for k in range(len(frames))]
        values = [struct.pack(f"{order}7d", *_value_marks(k)) for k in range(len(frames))]
        self._stamp_at = np.array([_body_index(template, mark, 4) for mark in stamps])
        value_at = np.array([_body_index(template, mark, 8) for mark in values])
        self._values_at = value_at[:, None] + np.arange(7)

    def serialized(
        self, stamp_ns: int, translations: np.ndarray, quaternions: np.ndarray
    ) -> bytes:
        """The message stamped ``stamp_ns`` (ns): per frame pair a translation (m, (F, 3)) and
        a quaternion (x, y, z, w, (F, 4))."""
        self._words[self._stamp_at], self._words[self._stamp_at + 1] = divmod(
            stamp_ns, 1_000_000_000
        )
        self._doubles[self._values_at] = np.concatenate([translations, quaternions], axis=-1)
        return bytes(self._buffer)


_ENCAPSULATION = 4  # bytes of the CDR encapsulation header before the body


def _marked(k: int, parent: str, child: str) -> TransformStamped:
    """Transform ``k`` of a marker message: values found once each in its bytes."""
    marker = TransformStamped(child_frame_id=child)
    marker.header.frame_id = parent
    marker.header.stamp.sec, marker.header.stamp.nanosec = _stamp_marks(k)
    translation, rotation = marker.transform.translation, marker.transform.rotation
    values = _value_marks(k)
    translation.x, translation.y, translation.z = values[:3]
    rotation.x, rotation.y, rotation.z, rotation.w = values[3:]
    return marker


def _stamp_marks(k: int) -> tuple[int, int]:
    return _STAMP_MARK[0] + k, _STAMP_MARK[1] + k


def _value_marks(k: int) -> list[float]:
    return [float(1000 * (k + 1) + i + 0.5) for i in range(7)]


def _body_index(template: bytes, packed: bytes, size: int) -> int:
    """Index of ``packed`` in the template's body read as items of ``size`` bytes."""
    at = _offset(template, packed) - _ENCAPSULATION
    if at % size:
        raise ValueError(f"a marker value is not aligned to {size} bytes in the CDR body")
    return at // size


def _offset(template: bytes, packed: bytes) -> int:
    """Where ``packed`` occurs in ``template``, which has it exactly once."""
    at = template.find(packed)
    if at < 0 or template.find(packed, at + 1) >= 0:
        raise ValueError("a marker value is not found exactly once in the serialized message")
    return at
