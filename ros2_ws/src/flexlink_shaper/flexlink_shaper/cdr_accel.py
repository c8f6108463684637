"""Commands in their serialized form (CDR), read and written without rclpy.

geometry_msgs/AccelStamped and geometry_msgs/TwistStamped share one layout (a header, then
two Vector3), read by `parse` and written by `serialize`; geometry_msgs/Twist (`parse_twist`,
`serialize_twist`) is the six float64 alone; std_msgs/Float64MultiArray (`parse_array`,
`serialize_array`) is its layout, then the data sequence.

shaper_node takes and publishes its commands serialized: rclpy's conversion between the wire
bytes and a Python message object (every field through a validating property setter) cost
more per command than the shaping itself (docs/design/shaper_performance.md).

The layout is plain CDR (OMG CDR, as DDS-XTypes calls it XCDR version 1; what rmw_fastrtps
writes for ROS 2 messages): a 4-byte encapsulation header (0x00 0x01 little-endian, 0x00 0x00
big-endian, then 2 option bytes), then, aligned relative to the end of that header,

- ``header.stamp.sec`` int32, ``header.stamp.nanosec`` uint32,
- ``header.frame_id``: uint32 length n (the bytes plus a terminating NUL), the n bytes,
- padding to a multiple of 8, then ``accel.linear.x, y, z, accel.angular.x, y, z``: 6 float64.

geometry_msgs/Twist: the 6 float64 right after the encapsulation header. std_msgs/
Float64MultiArray: ``layout.dim`` (uint32 count, then per dimension a string ``label``, uint32
``size``, uint32 ``stride``), uint32 ``layout.data_offset``, uint32 count n of ``data``,
padding to a multiple of 8, n float64. The strings and byte orders are read by
`flexlink_common.cdr`, as are trajectory_msgs/JointTrajectory's point counts.
"""

import struct

from flexlink_common.cdr import HEADER_BYTES, aligned4, string_end, uint_of

#: Encapsulation header of little-endian plain CDR; the option bytes are zero.
CDR_LE = b'\x00\x01\x00\x00'
_LE = (struct.Struct('<iII'), struct.Struct('<6d'))
_BE = (struct.Struct('>iII'), struct.Struct('>6d'))
_LENGTH = struct.Struct('<I')
_STAMP = struct.Struct('<iI')
_VALUES = struct.Struct('<6d')
_FIXED_BYTES = 12  # sec, nanosec, frame_id length
_DOUBLE_ALIGN = 8
#: Latest stamp a header can carry [ns]: builtin_interfaces/Time's sec is an int32 and its
#: nanosec below 1 s (ROS time, which rclpy and rclcpp hold, lies in [0, this])
MAX_STAMP_NS = (2**31 - 1) * 1_000_000_000 + 999_999_999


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
    if len(data) < HEADER_BYTES + _FIXED_BYTES:
        return None
    sec, nanosec, n = fixed.unpack_from(data, HEADER_BYTES)
    start = HEADER_BYTES + _FIXED_BYTES
    at = HEADER_BYTES + _aligned(_FIXED_BYTES + n)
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


_TWIST = (struct.Struct('<6d'), struct.Struct('>6d'))
_TWIST_BYTES = HEADER_BYTES + 48


def parse_twist(data: bytes) -> tuple[float, ...] | None:
    """Return the 6 components of a serialized geometry_msgs/Twist; None if it is not one."""
    if data[:2] == b'\x00\x01':
        values = _TWIST[0]
    elif data[:2] == b'\x00\x00':
        values = _TWIST[1]
    else:
        return None
    if len(data) < _TWIST_BYTES:
        return None
    return values.unpack_from(data, HEADER_BYTES)


def serialize_twist(values: list[float]) -> bytes:
    """Return a little-endian serialized geometry_msgs/Twist."""
    return CDR_LE + _VALUES.pack(*values)


def parse_array(data: bytes) -> tuple[bytes, tuple[float, ...]] | None:
    """Return (the bytes before ``data``'s count, the values) of a Float64MultiArray.

    The first item is the encapsulation header and the layout, which `serialize_array` writes
    back unchanged. None if ``data`` is not a serialized Float64MultiArray: every length in it
    is checked against the bytes there are, so no input raises.
    """
    uint = uint_of(data)
    if uint is None:
        return None
    order = uint.format[0]
    try:
        at = HEADER_BYTES
        (n_dims,) = uint.unpack_from(data, at)
        at += 4
        if n_dims > len(data):
            return None
        for _ in range(n_dims):
            end = string_end(data, at, uint)  # label
            if end is None:
                return None
            at = aligned4(end) + 8  # size, stride
        at += 4  # data_offset
        prefix_end = at
        (n,) = uint.unpack_from(data, at)
        start = HEADER_BYTES + _aligned(at + 4 - HEADER_BYTES)
        if len(data) < start + 8 * n:
            return None
        return data[:prefix_end], struct.unpack_from(f'{order}{n}d', data, start)
    except struct.error:
        return None


def serialize_array(prefix: bytes, values: list[float]) -> bytes:
    """Return a serialized Float64MultiArray: ``prefix`` from `parse_array`, then ``values``."""
    order = '<' if prefix[:2] == b'\x00\x01' else '>'
    at = len(prefix) - HEADER_BYTES + 4
    pad = _aligned(at) - at
    n = len(values)
    return prefix + struct.pack(f'{order}I{pad}x{n}d', n, *values)
