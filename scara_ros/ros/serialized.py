"""Joint states written straight into their serialized (CDR) form, for a raw publish.

Publishing a message object makes rclpy convert it to C and serialize it: half of a
publish's cost, measured with a subscriber in another process (55 us against 28 us for the
same bytes). A publisher takes serialized bytes as well, and an arm's joint names never
change, so all its states have one layout: the stamp and the 12 floats are packed into a
template at offsets found by serializing a message of marker values with rclpy's own
serializer (no CDR layout written here). Subscribers receive the same ``JointState``.
"""

from __future__ import annotations

import struct
from array import array
from collections.abc import Sequence

from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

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


def _offset(template: bytes, packed: bytes) -> int:
    """Where ``packed`` occurs in ``template``, which has it exactly once."""
    at = template.find(packed)
    if at < 0 or template.find(packed, at + 1) >= 0:
        raise ValueError("a marker value is not found exactly once in the serialized message")
    return at
