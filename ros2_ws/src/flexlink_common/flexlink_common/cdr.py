"""Serialized ROS messages (plain CDR) read without rclpy: what every layout starts with.

A message on the wire (what rmw_fastrtps writes; OMG CDR, XCDR version 1 as DDS-XTypes calls
it) is a 4-byte encapsulation header (0x00 0x01 little-endian, 0x00 0x00 big-endian, then two
option bytes), then the fields in order, each aligned to its size relative to the end of that
header. A string is a uint32 length n, then n bytes ending in a NUL; a sequence is a uint32
count, then its elements.

Everything here is read with every length checked against the bytes there are, so that no
input raises; a node's own layouts are read on the same pieces. `trajectory_points` reads how
many points a trajectory_msgs/JointTrajectory has (the header, ``joint_names``, then the count
of ``points``), so that a node refuses a huge one before rclpy builds it: rclpy builds every
point as a message object before a subscription's callback runs, with the executor blocked
meanwhile (docs/design/trajectory_shaping.md has the cost).
"""

import struct

#: Length of the encapsulation header [bytes].
HEADER_BYTES = 4
#: uint32 little-endian and big-endian.
_UINT32 = (struct.Struct('<I'), struct.Struct('>I'))
#: Most points a JointTrajectory a flexlink node takes may have [points]: 1000 s of waypoints
#: 10 ms apart (trajectory_shaper_node's output; what a point costs: module docstring).
MAX_TRAJECTORY_POINTS = 100_000


def uint_of(data: bytes) -> struct.Struct | None:
    """Return the uint32 of ``data``'s byte order (its encapsulation header), None if unknown."""
    if data[:2] == b'\x00\x01':
        return _UINT32[0]
    if data[:2] == b'\x00\x00':
        return _UINT32[1]
    return None


def aligned4(offset: int) -> int:
    """Return the offset in the message at or after ``offset`` where a 4-byte field starts.

    Fields align relative to the end of the encapsulation header (module docstring).
    """
    return HEADER_BYTES + (offset - HEADER_BYTES + 3) // 4 * 4


def string_end(data: bytes, at: int, uint: struct.Struct) -> int | None:
    """Return the end of the string whose length field is at ``at``; None if it is broken.

    Broken: shorter than its NUL, longer than the bytes there are, or without its NUL.

    Raises
    ------
    struct.error
        If ``data`` ends before the length field.
    """
    (n,) = uint.unpack_from(data, at)
    end: int = at + 4 + n
    if n < 1 or end > len(data) or data[end - 1] != 0:
        return None
    return end


def trajectory_points(data: bytes) -> int | None:
    """Return how many points a serialized trajectory_msgs/JointTrajectory has.

    Only the header and ``joint_names`` are read (every length checked against the bytes
    there are, so no input raises): None if ``data`` is not a serialized JointTrajectory as
    far as they go. The points themselves are left to rclpy.
    """
    uint = uint_of(data)
    if uint is None:
        return None
    try:
        end = string_end(data, HEADER_BYTES + 8, uint)  # after the stamp: frame_id
        if end is None:
            return None
        at = aligned4(end)
        (n_names,) = uint.unpack_from(data, at)
        at += 4
        if n_names > len(data):
            return None
        for _ in range(n_names):
            end = string_end(data, at, uint)
            if end is None:
                return None
            at = aligned4(end)
        (n_points,) = uint.unpack_from(data, at)
    except struct.error:
        return None
    return int(n_points)
