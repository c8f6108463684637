"""cdr_accel against rclpy's own serialization of geometry_msgs/AccelStamped."""

import struct

import pytest
from flexlink_shaper import cdr_accel
from geometry_msgs.msg import AccelStamped
from rclpy.serialization import deserialize_message, serialize_message

VALUES = (1.5, -2.25, 1e-300, -0.0, 7e12, float('nan'))


def _message(frame_id: str, sec: int, nanosec: int) -> AccelStamped:
    msg = AccelStamped()
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
    msg.header.frame_id = frame_id
    lin, ang = msg.accel.linear, msg.accel.angular
    lin.x, lin.y, lin.z, ang.x, ang.y, ang.z = VALUES
    return msg


@pytest.mark.parametrize('frame_id', ['', 'a', 'fork', 'fork_base', 'x' * 11, 'äöü', 'y' * 300])
def test_reads_and_writes_what_rclpy_does(frame_id: str) -> None:
    sec, nanosec = 2**31 - 1, 999_999_999
    parsed = cdr_accel.parse(serialize_message(_message(frame_id, sec, nanosec)))
    assert parsed is not None
    assert parsed[:3] == (sec, nanosec, frame_id.encode())
    assert struct.pack('<6d', *parsed[3]) == struct.pack('<6d', *VALUES)  # NaN and -0.0 too
    raw = frame_id.encode()
    back = deserialize_message(
        cdr_accel.serialize(-5, 7, cdr_accel.string_block(raw), list(VALUES)), AccelStamped)
    assert (back.header.stamp.sec, back.header.stamp.nanosec) == (-5, 7)
    assert back.header.frame_id == frame_id
    lin, ang = back.accel.linear, back.accel.angular
    assert struct.pack('<6d', lin.x, lin.y, lin.z, ang.x, ang.y, ang.z) == \
        struct.pack('<6d', *VALUES)


def test_big_endian_is_read() -> None:
    frame = b'base'
    data = (b'\x00\x00\x00\x00' + struct.pack('>iII', 3, 4, len(frame) + 1) + frame + b'\x00'
            + b'\x00' * 7 + struct.pack('>6d', *range(6)))
    assert cdr_accel.parse(data) == (3, 4, frame, tuple(float(v) for v in range(6)))


@pytest.mark.parametrize('data', [b'', b'\x00\x01\x00\x00', b'\x01\x02\x00\x00' + bytes(60),
                                  serialize_message(_message('fork', 1, 2))[:-1],
                                  b'\x00\x01\x00\x00' + struct.pack('<iII', 1, 2, 0) + bytes(48),
                                  b'\x00\x01\x00\x00' + struct.pack('<iII', 1, 2, 4) + b'abcd'
                                  + bytes(48)],
                         # named: rclpy leaves the string's padding bytes uninitialised, and
                         # the id of a test must be the same in every process that collects it
                         ids=['empty', 'header_only', 'unknown_encapsulation', 'truncated',
                              'zero_frame_length', 'frame_without_nul'])
def test_what_is_not_a_command_is_refused(data: bytes) -> None:
    assert cdr_accel.parse(data) is None
