"""geometry_msgs/AccelStamped in its serialized form (CDR), read and written without rclpy.

shaper_node takes and publishes its commands serialized: rclpy's conversion between the wire
bytes and a Python message object (every field through a validating property setter) cost
more per command than the shaping itself (docs/design/shaper_performance.md).

The layout is plain CDR (OMG CDR, as DDS-XTypes calls it XCDR version 1; what rmw_fastrtps
writes for ROS 2 messages): a 4-byte encapsulation header (0x00 0x01 little-endian, 0x00 0x00
big-endian, then 2 option bytes), then, aligned relative to the end of that header,

- ``header.stamp.sec`` int32, ``header.stamp.nanosec`` uint32,
- ``header.frame_id``: uint32 length n (the bytes plus a terminating NUL), the n bytes,
- padding to a multiple of 8, then ``accel.linear.x, y, z, accel.angular.x, y, z``: 6 float64.
"""

import struct

#: Encapsulation header of little-endian plain CDR; the option bytes are zero.
CDR_LE = b'\x00\x01\x00\x00'
_LE = (struct.Struct('<iII'), struct.Struct('<6d'))
_BE = (struct.Struct('>iII'), struct.Struct('>6d'))
_LENGTH = struct.Struct('<I')
_STAMP = struct.Struct('<iI')
_VALUES = struct.Struct('<6d')
_HEADER_BYTES = 4  # encapsulation
_FIXED_BYTES = 12  # sec, nanosec, frame_id length
_DOUBLE_ALIGN = 8


def _aligned(offset: int) -> int:
    """Return ``offset`` (from the end of the encapsulation header) rounded up to 8."""
    return (offset + _DOUBLE_ALIGN - 1) // _DOUBLE_ALIGN * _DOUBLE_ALIGN


def parse(data: bytes) -> tuple[int, int, bytes, tuple[float, ...]] | None:
    """Return (sec, nanosec, frame_id bytes, the 6 components) of a serialized command.

    None if ``data`` is not a serialized AccelStamped (unknown encapsulation, too short, a
    frame_id without its NUL): the caller drops it.
    """
    if data[:2] == b'\x00\x01':
        fixed, values = _LE
    elif data[:2] == b'\x00\x00':
        fixed, values = _BE
    else:
        return None
    if len(data) < _HEADER_BYTES + _FIXED_BYTES:
        return None
    sec, nanosec, n = fixed.unpack_from(data, _HEADER_BYTES)
    start = _HEADER_BYTES + _FIXED_BYTES
    at = _HEADER_BYTES + _aligned(_FIXED_BYTES + n)
    if n < 1 or len(data) < at + values.size or data[start + n - 1] != 0:
        return None
    return sec, nanosec, data[start:start + n - 1], values.unpack_from(data, at)


def string_block(frame_id: bytes) -> bytes:
    """Return the serialized frame_id of an outgoing command, padded for the doubles."""
    n = len(frame_id) + 1
    pad = _aligned(_FIXED_BYTES + n) - (_FIXED_BYTES + n)
    return _LENGTH.pack(n) + frame_id + b'\x00' * (1 + pad)


def serialize(sec: int, nanosec: int, frame_block: bytes, values: list[float]) -> bytes:
    """Return a little-endian serialized AccelStamped; ``frame_block`` from `string_block`."""
    return CDR_LE + _STAMP.pack(sec, nanosec) + frame_block + _VALUES.pack(*values)
