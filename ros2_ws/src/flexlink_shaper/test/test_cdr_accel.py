"""cdr_accel against rclpy's serialization of the command types, and against corrupt bytes."""

import struct

import numpy as np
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


def _array_message(labels: tuple[str, ...], data: list[float]):
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=label, size=i + 1, stride=2 * i + 1)
                      for i, label in enumerate(labels)]
    msg.layout.data_offset = 3
    msg.data = data
    return msg


@pytest.mark.parametrize('labels', [(), ('',), ('x',), ('rows', 'columns'), ('abc', '', 'y' * 9)])
@pytest.mark.parametrize('n', [0, 1, 3, 8])
def test_arrays_are_read_and_written_as_rclpy_does(labels, n) -> None:
    from std_msgs.msg import Float64MultiArray

    data = [0.5 * i - 1.0 for i in range(n)]
    wire = serialize_message(_array_message(labels, data))
    prefix, values = cdr_accel.parse_array(wire)
    assert values == tuple(data)
    back = deserialize_message(cdr_accel.serialize_array(prefix, [2.0 * v for v in data]),
                               Float64MultiArray)
    assert list(back.data) == [2.0 * v for v in data]
    assert [d.label for d in back.layout.dim] == list(labels)
    assert back.layout.data_offset == 3


def test_twists_are_read_and_written_as_rclpy_does() -> None:
    from geometry_msgs.msg import Twist

    msg = Twist()
    lin, ang = msg.linear, msg.angular
    lin.x, lin.y, lin.z, ang.x, ang.y, ang.z = (1.0, -2.0, 3.5, 0.0, 1e-9, 7.0)
    values = cdr_accel.parse_twist(serialize_message(msg))
    assert values == (1.0, -2.0, 3.5, 0.0, 1e-9, 7.0)
    back = deserialize_message(cdr_accel.serialize_twist(list(values)), Twist)
    assert (back.linear.x, back.angular.z) == (1.0, 7.0)


def _corrupted(valid: bytes, rng) -> list[bytes]:
    """Every truncation of ``valid``, random byte changes, and lengths set to the extremes."""
    out = [valid[:k] for k in range(len(valid))]
    for _ in range(300):
        data = bytearray(valid)
        for at in rng.integers(0, len(data), size=int(rng.integers(1, 4))):
            data[at] = int(rng.integers(0, 256))
        out.append(bytes(data))
    for at in range(4, len(valid) - 3):  # a uint32 length field wherever one may be
        for value in (0, 1, 2**31, 2**32 - 1):
            data = bytearray(valid)
            data[at:at + 4] = value.to_bytes(4, 'little')
            out.append(bytes(data))
    out += [bytes(rng.integers(0, 256, size=int(rng.integers(0, 80)), dtype=np.uint8))
            for _ in range(300)]
    return out


def test_no_bytes_make_a_parser_raise() -> None:
    """Whatever arrives, each parser answers None or the fields: a callback never raises."""
    from geometry_msgs.msg import Twist

    rng = np.random.default_rng(7)
    cases = [(cdr_accel.parse, serialize_message(_message('fork', 1, 2))),
             (cdr_accel.parse_twist, serialize_message(Twist())),
             (cdr_accel.parse_array,
              serialize_message(_array_message(('rows', 'c'), [1.0, 2.0, 3.0])))]
    for parse, valid in cases:
        for data in _corrupted(valid, rng):
            result = parse(data)
            assert result is None or isinstance(result, tuple), (parse.__name__, data)
