"""flexlink_common.cdr against rclpy's serialization, and against corrupt bytes."""

import struct

import numpy as np
import pytest
from flexlink_common import cdr
from rclpy.serialization import serialize_message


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
    assert cdr.trajectory_points(
        serialize_message(_trajectory(names, frame_id, n_points))) == n_points


def test_a_huge_point_count_is_read_without_the_points() -> None:
    """The count alone, as a publisher of serialized bytes can claim it."""
    wire = serialize_message(_trajectory(['axial'], 'base', 0))
    claimed = wire[:-4] + struct.pack('<I', 10**6)  # the points count is the last field
    assert cdr.trajectory_points(claimed) == 10**6


def test_a_big_endian_trajectory_count_is_read() -> None:
    def string(text: bytes) -> bytes:
        raw = struct.pack('>I', len(text) + 1) + text + b'\x00'
        return raw + b'\x00' * (-len(raw) % 4)

    wire = (b'\x00\x00\x00\x00' + struct.pack('>iI', 3, 4) + string(b'base')
            + struct.pack('>I', 2) + string(b'axial') + string(b'w') + struct.pack('>I', 9))
    assert cdr.trajectory_points(wire) == 9


def test_no_bytes_make_the_trajectory_reader_raise() -> None:
    """Every cut, random changes, every field set to extreme lengths, random bytes."""
    rng = np.random.default_rng(8)
    valid = serialize_message(_trajectory(['axial', 'w'], 'base', 2))
    cuts = [valid[:k] for k in range(len(valid))]
    changed = []
    for at in rng.integers(0, len(valid), size=(400, 3)):
        data = bytearray(valid)
        data[at[0]], data[at[1]] = int(rng.integers(256)), int(rng.integers(256))
        changed.append(bytes(data))
    extremes = [valid[:at] + value.to_bytes(4, 'little') + valid[at + 4:]
                for at in range(4, len(valid) - 3) for value in (0, 1, 2**31, 2**32 - 1)]
    noise = [rng.integers(0, 256, size=int(rng.integers(0, 96)), dtype=np.uint8).tobytes()
             for _ in range(400)]
    for data in cuts + changed + extremes + noise:
        result = cdr.trajectory_points(data)
        assert result is None or (isinstance(result, int) and 0 <= result < 2**32), data
