"""trajectory_shaper_node through real topics: built in the test's process, or the executable.

Most tests build the node in the test's own process and Context (conftest.py's
``start_in_process``); the one of bad trajectories starts the installed executable, whose
process must outlive them.
"""

import math
import re

import numpy as np
import pytest
from builtin_interfaces.msg import Duration
from flexlink_shaper.shapers import Shaper
from flexlink_shaper.trajectory_config import TrajectoryShaperConfig, build_shaper_of
from flexlink_shaper.trajectory_shaping import NS_PER_S, RawTrajectory, TrajectoryShaper

TIMEOUT_S = 30.0
JOINTS = ('shoulder', 'axial', 'wrist')


def _msg(points, names=JOINTS, stamp_ns=0, frame_id='base'):
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    msg = JointTrajectory()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, NS_PER_S)
    msg.header.frame_id = frame_id
    msg.joint_names = list(names)
    for p, v, a, t_ns in points:
        sec, nanosec = divmod(t_ns, NS_PER_S)
        msg.points.append(JointTrajectoryPoint(positions=list(p), velocities=list(v),
                                               accelerations=list(a),
                                               time_from_start=Duration(sec=sec,
                                                                        nanosec=nanosec)))
    return msg


def _move(scale=1.0, duration_s=4.0, n=5):
    """A rest-to-rest cubic move (positions and velocities), as a time parametrisation gives."""
    t = np.linspace(0.0, duration_s, n)
    s = 0.5 - 0.5 * np.cos(np.pi * t / duration_s)
    ds = 0.5 * np.pi / duration_s * np.sin(np.pi * t / duration_s)
    ds[[0, -1]] = 0.0
    gains = scale * np.array([0.5, 1.0, -0.3])
    return [(s[k] * gains, ds[k] * gains, [], round(t[k] * NS_PER_S)) for k in range(n)]


def _ns(stamp) -> int:
    return stamp.sec * NS_PER_S + stamp.nanosec


def _arrays(msg):
    tfs = np.array([_ns(p.time_from_start) for p in msg.points])
    return (tfs, np.array([p.positions for p in msg.points]),
            np.array([p.velocities for p in msg.points]),
            np.array([p.accelerations for p in msg.points]))


def _raw(points, start_ns):
    return RawTrajectory.from_points(JOINTS, start_ns, [(p, v, a, t) for p, v, a, t in points])


class Link:
    """The test's side of a running trajectory_shaper_node."""

    def __init__(self, ros_node, proc) -> None:
        from flexlink_msgs.msg import ShaperStatus
        from trajectory_msgs.msg import JointTrajectory

        self.ros, self.proc = ros_node, proc
        self.shaped: list = []
        self.status: list = []
        ros_node.node.create_subscription(JointTrajectory, 'joint_trajectory',
                                          self.shaped.append, 10)
        ros_node.node.create_subscription(ShaperStatus, 'trajectory_shaper_status',
                                          self.status.append, 100)
        self.pub = ros_node.node.create_publisher(JointTrajectory, 'joint_trajectory_raw', 10)
        self.wait_for(lambda: self.pub.get_subscription_count() > 0 and bool(self.status))

    def wait_for(self, condition) -> None:
        assert self.ros.spin_until(condition, TIMEOUT_S), self.proc.log()

    def send(self, msg) -> None:
        self.pub.publish(msg)


SHAPED = 'axial wrist'


ARGS = ('-p', f'shaped_joints:={SHAPED}', '-p', 'shaper_type:=zvd')


@pytest.fixture
def link(start_in_process, ros_node):
    """trajectory_shaper_node built in the test's process, with ARGS."""
    from flexlink_shaper.trajectory_shaper_node import TrajectoryShaperNode

    return Link(ros_node, start_in_process(TrajectoryShaperNode, *ARGS))


@pytest.fixture
def process_link(start_executable, ros_node):
    """The installed executable trajectory_shaper_node, with ARGS."""
    return Link(ros_node, start_executable('flexlink_shaper', 'trajectory_shaper_node', *ARGS))


def _config() -> TrajectoryShaperConfig:
    return TrajectoryShaperConfig(shaped_joints=SHAPED, shaper_type='zvd')


def test_a_trajectory_comes_back_shaped_and_a_replacement_splices_in(link) -> None:
    config = _config()
    shaper = build_shaper_of(config)
    link.send(_msg(_move()))  # zero stamp: start now
    link.wait_for(lambda: len(link.shaped) == 1)
    out = link.shaped[0]
    assert tuple(out.joint_names) == JOINTS and out.header.frame_id == 'base'
    start_ns = _ns(out.header.stamp)  # "now", as the node resolved the zero stamp
    assert abs(start_ns - link.ros.node.get_clock().now().nanoseconds) < 10 * NS_PER_S
    tfs, pos, vel, acc = _arrays(out)
    # the end: the last waypoint, exactly, later by the shaper's duration
    last_ns = round(4.0 * NS_PER_S)
    assert tfs[-1] == last_ns + math.ceil(shaper.duration_s * NS_PER_S)
    assert np.array_equal(pos[-1], _move()[-1][0])
    assert np.all(np.diff(tfs[:-1]) == round(config.sample_period_s * NS_PER_S))
    # the node's numbers are the core's for the same start
    core = TrajectoryShaper()
    want = core.shape(_raw(_move(), start_ns), start_ns, shaper,
                      np.array([False, True, True]), round(config.sample_period_s * NS_PER_S))
    np.testing.assert_array_equal(tfs, want.times_from_start_ns)
    np.testing.assert_allclose(pos, want.positions, rtol=0, atol=1e-12)
    np.testing.assert_allclose(vel, want.velocities, rtol=0, atol=1e-12)
    np.testing.assert_allclose(acc, want.accelerations, rtol=0, atol=1e-12)
    # shoulder is not shaped: it arrives at its last waypoint 4 s in, the others later
    done = tfs >= last_ns
    assert np.all(pos[done, 0] == pos[-1, 0]) and not np.any(vel[done, 0])
    assert not np.isclose(pos[np.argmax(done), 1], pos[-1, 1], rtol=0, atol=1e-3)
    # a replacement while it runs (4.7 s long: a loaded machine delivers within that): spliced
    # at its arrival, continuous, exact at its end
    link.send(_msg(_move(scale=-0.5, duration_s=1.0)))
    link.wait_for(lambda: len(link.shaped) == 2)
    second = link.shaped[1]
    now_ns = _ns(second.header.stamp)
    assert start_ns < now_ns < start_ns + tfs[-1]  # arrived while the first ran
    got = core.shape(_raw(_move(scale=-0.5, duration_s=1.0), now_ns), now_ns, shaper,
                     np.array([False, True, True]), round(config.sample_period_s * NS_PER_S))
    assert got.spliced
    _, pos2, vel2, _ = _arrays(second)
    np.testing.assert_allclose(pos2, got.positions, rtol=0, atol=1e-12)
    np.testing.assert_allclose(vel2, got.velocities, rtol=0, atol=1e-12)
    assert np.array_equal(pos2[-1], _move(scale=-0.5, duration_s=1.0)[-1][0])
    link.wait_for(lambda: link.status[-1].accepted_inputs == 2)
    status = link.status[-1]
    assert status.rejected_inputs == 0
    assert status.shaper_type == 'zvd'


BAD = [
    ('empty', lambda: _msg([]), '^dropped trajectory: points must hold at least one'),
    ('lengths', lambda: _msg([([0.0, 0.0], [], [], 0)]),
     r'^dropped trajectory: points\[0\]\.positions must have 3 entries'),
    ('velocities', lambda: _msg([([0.0] * 3, [0.0], [], 0)]),
     r'^dropped trajectory: points\[0\]\.velocities must have 0 or 3'),
    ('time', lambda: _msg([([0.0] * 3, [], [], 5), ([1.0] * 3, [], [], 5)]),
     r'^dropped trajectory: points\[1\]\.time_from_start must be later'),
    ('nan', lambda: _msg([([0.0, math.nan, 0.0], [], [], 0)]),
     r'^dropped trajectory: points\[0\]\.positions must be finite'),
    ('unknown joint', lambda: _msg([([0.0] * 3, [], [], 0)], names=('a', 'b', 'wrist')),
     r"^dropped trajectory: shaped_joints names \['axial'\]"),
    ('huge', lambda: _msg([([0.0] * 3, [], [], 0), ([1e308] * 3, [], [], 1)]),
     r'^dropped trajectory: points\[\]\.\w+: values too large'),
]


def test_bad_trajectories_are_dropped_counted_and_the_node_goes_on(process_link) -> None:
    link = process_link
    for k, (_, make, match) in enumerate(BAD, start=1):
        link.send(make())
        link.wait_for(lambda k=k: bool(link.status) and link.status[-1].rejected_inputs == k)
        assert re.match(match, link.status[-1].last_rejection), \
            link.status[-1].last_rejection
    assert not link.shaped
    assert link.proc.running()
    link.send(_msg(_move()))  # still shaping
    link.wait_for(lambda: len(link.shaped) == 1 and link.status[-1].accepted_inputs == 1)
    assert link.status[-1].rejected_inputs == len(BAD)


def test_a_huge_or_broken_serialized_trajectory_is_dropped_before_it_is_built(link) -> None:
    """A publisher of serialized bytes can claim any point count, or send any bytes.

    rclpy would build every claimed point as an object before a check of ours (10 s of CPU
    for a million): the node reads the count from the bytes first.
    """
    import struct

    from flexlink_common.cdr import MAX_TRAJECTORY_POINTS
    from rclpy.serialization import serialize_message

    empty = serialize_message(_msg([]))  # the points count is its last field
    cases = [
        (empty[:-4] + struct.pack('<I', 10**6),
         rf'^dropped trajectory: points must hold at most {MAX_TRAJECTORY_POINTS} waypoints, got '
         r'1000000 \(refused before the message was built\)$'),
        (b'\x00\x01\x00\x00' + b'\xff' * 40,
         r'^dropped trajectory: not a serialized JointTrajectory \(44 bytes: its header'),
        (empty[:-4] + struct.pack('<I', 2) + b'\x01\x02\x03',  # the points cut short
         r'^dropped trajectory: not a serialized JointTrajectory \(\d+ bytes\): '),
    ]
    for k, (data, match) in enumerate(cases, start=1):
        link.send(data)
        link.wait_for(lambda k=k: link.status[-1].rejected_inputs == k)
        assert re.match(match, link.status[-1].last_rejection), link.status[-1].last_rejection
    assert not link.shaped
    link.send(_msg(_move()))  # still shaping
    link.wait_for(lambda: len(link.shaped) == 1 and link.status[-1].accepted_inputs == 1)
    assert link.proc.running()


def test_a_parameter_change_applies_to_the_next_trajectory(link) -> None:
    from rclpy.parameter import Parameter

    results = link.ros.set_remote('trajectory_shaper_node', [
        Parameter('shaper_type', Parameter.Type.STRING, 'zv'),
        Parameter('frequencies_hz', Parameter.Type.DOUBLE_ARRAY, [2.0])])
    assert all(r.successful for r in results), results
    refused = link.ros.set_remote('trajectory_shaper_node', [
        Parameter('shaped_joints', Parameter.Type.STRING, 'axial axial')])
    assert not refused[0].successful and 'shaped_joints' in refused[0].reason
    link.send(_msg(_move(duration_s=1.0)))
    link.wait_for(lambda: len(link.shaped) == 1)
    tfs, pos, _, _ = _arrays(link.shaped[0])
    zv = build_shaper_of(TrajectoryShaperConfig(shaper_type='zv', frequencies_hz=(2.0,)))
    assert tfs[-1] == NS_PER_S + math.ceil(zv.duration_s * NS_PER_S)  # 0.25 s: ZV at 2 Hz
    assert np.array_equal(pos[-1], _move(duration_s=1.0)[-1][0])
    link.wait_for(lambda: link.status[-1].shaper_type == 'zv'
                  and link.status[-1].rejected_parameter_changes == 1)


def test_a_custom_shaper_set_in_one_request_shapes_the_next_trajectory(link) -> None:
    """Type and both arrays in one non-atomic request, as ros2 param load sends a file."""
    from rclpy.parameter import Parameter

    amplitudes, times_s = [0.6, -0.2, 0.6], [0.0, 0.17, 0.41]  # [-], [s]
    results = link.ros.set_remote('trajectory_shaper_node', [
        Parameter('shaper_type', Parameter.Type.STRING, 'custom'),
        Parameter('custom_amplitudes', Parameter.Type.DOUBLE_ARRAY, amplitudes),
        Parameter('custom_times_s', Parameter.Type.DOUBLE_ARRAY, times_s)])
    assert all(r.successful for r in results), [r.reason for r in results]
    link.wait_for(lambda: link.status[-1].shaper_type == 'custom')
    status = link.status[-1]
    assert list(status.amplitudes) == amplitudes and list(status.times) == times_s
    assert list(status.design_frequencies) == []
    link.send(_msg(_move(duration_s=1.0)))
    link.wait_for(lambda: len(link.shaped) == 1)
    out = link.shaped[0]
    tfs, pos, _, _ = _arrays(out)
    assert tfs[-1] == NS_PER_S + math.ceil(times_s[-1] * NS_PER_S)
    assert np.array_equal(pos[-1], _move(duration_s=1.0)[-1][0])
    # the core's numbers with the given sequence, for the node's start
    start_ns = _ns(out.header.stamp)
    want = TrajectoryShaper().shape(
        _raw(_move(duration_s=1.0), start_ns), start_ns, Shaper.given(amplitudes, times_s),
        np.array([False, True, True]), round(_config().sample_period_s * NS_PER_S))
    np.testing.assert_array_equal(tfs, want.times_from_start_ns)
    np.testing.assert_allclose(pos, want.positions, rtol=0, atol=1e-12)
    refused = link.ros.set_remote('trajectory_shaper_node', [
        Parameter('custom_amplitudes', Parameter.Type.DOUBLE_ARRAY, [0.5, 0.6, 0.1])])
    assert not refused[0].successful and refused[0].reason.startswith('custom_amplitudes')
