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


def _trajectory(names: list[str], frame_id: str, n_points: int):
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    msg = JointTrajectory(joint_names=names)
    msg.header.frame_id = frame_id
    msg.header.stamp.sec, msg.header.stamp.nanosec = 3, 4
    msg.points = [JointTrajectoryPoint(positions=[0.5] * len(names)) for _ in range(n_points)]
    return msg


@pytest.mark.parametrize('names', [[], ['a'], ['shoulder', 'axial', 'wrist'], ['x' * 13] * 4])
@pytest.mark.parametrize('frame_id', ['', 'ab', 'fork_base'])
@pytest.mark.parametrize('n_points', [0, 1, 7])
def test_a_trajectory_point_count_is_read_as_rclpy_writes_it(names, frame_id, n_points) -> None:
    assert cdr_accel.trajectory_points(
        serialize_message(_trajectory(names, frame_id, n_points))) == n_points


def test_a_huge_point_count_is_read_without_the_points() -> None:
    """The count alone, as a publisher of serialized bytes can claim it."""
    wire = serialize_message(_trajectory(['axial'], 'base', 0))
    claimed = wire[:-4] + struct.pack('<I', 10**6)  # the points count is the last field
    assert cdr_accel.trajectory_points(claimed) == 10**6


def test_a_big_endian_trajectory_count_is_read() -> None:
    def string(text: bytes) -> bytes:
        raw = struct.pack('>I', len(text) + 1) + text + b'\x00'
        return raw + b'\x00' * (-len(raw) % 4)

    wire = (b'\x00\x00\x00\x00' + struct.pack('>iI', 3, 4) + string(b'base')
            + struct.pack('>I', 2) + string(b'axial') + string(b'w') + struct.pack('>I', 9))
    assert cdr_accel.trajectory_points(wire) == 9


def test_no_bytes_make_the_trajectory_reader_raise() -> None:
    rng = np.random.default_rng(8)
    for data in _corrupted(serialize_message(_trajectory(['axial', 'w'], 'base', 2)), rng):
        result = cdr_accel.trajectory_points(data)
        assert result is None or (isinstance(result, int) and 0 <= result < 2**32), data
