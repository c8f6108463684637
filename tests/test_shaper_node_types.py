"""shaper_node's command types (command_type, shaped_channels), through real topics.

The node is built in the test's own process and Context (conftest.py's ``start_in_process``).
"""

import math
import re
import time

import numpy as np
import pytest
from flexlink_shaper.batch import shape_batch
from flexlink_shaper.config import ShaperConfig, build_shaper

NS_PER_S = 1_000_000_000
TIMEOUT_S = 30.0
RATE_HZ = 50.0  # input rate of the test's command stream [Hz]
# An unstamped command is stamped on arrival: the gap that makes the filter step instead of
# ramp is set far beyond a loaded machine's delivery jitter, and the batch uses the same one.
GAP_S = 1.0
N_SAMPLES = 40


def _ns(msg) -> int:
    return msg.header.stamp.sec * NS_PER_S + msg.header.stamp.nanosec


def _vector(part) -> list[float]:
    lin, ang = part.linear, part.angular
    return [lin.x, lin.y, lin.z, ang.x, ang.y, ang.z]


def _set_vector(part, values) -> None:
    lin, ang = part.linear, part.angular
    lin.x, lin.y, lin.z, ang.x, ang.y, ang.z = (float(v) for v in values)


class Kind:
    """How the test builds and reads one command type."""

    def __init__(self, name: str) -> None:
        from geometry_msgs.msg import AccelStamped, Twist, TwistStamped
        from std_msgs.msg import Float64MultiArray

        self.name = name
        self.type, self.topic = {
            'accel_stamped': (AccelStamped, 'cmd_accel'),
            'twist_stamped': (TwistStamped, 'cmd_vel'),
            'twist': (Twist, 'cmd_vel'),
            'float64_multi_array': (Float64MultiArray, 'commands')}[name]
        self.stamped = name.endswith('_stamped')

    def make(self, stamp_ns: int, values) -> object:
        msg = self.type()
        if self.name == 'float64_multi_array':
            msg.data = [float(v) for v in values]
            return msg
        if self.stamped:
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, NS_PER_S)
            msg.header.frame_id = 'fork_base'
        _set_vector(msg.accel if self.name == 'accel_stamped' else
                    msg.twist if self.stamped else msg, values)
        return msg

    def values(self, msg) -> list[float]:
        if self.name == 'float64_multi_array':
            return list(msg.data)
        return _vector(msg.accel if self.name == 'accel_stamped' else
                       msg.twist if self.stamped else msg)


class Link:
    """The test's side of a running shaper_node of one command type."""

    def __init__(self, ros_node, proc, kind: Kind) -> None:
        from flexlink_msgs.msg import ShaperStatus

        self.ros, self.proc, self.kind = ros_node, proc, kind
        self.shaped: list = []
        self.arrived_s: list[float] = []
        self.status: list = []

        def on_shaped(msg) -> None:
            self.shaped.append(msg)
            self.arrived_s.append(time.monotonic())

        ros_node.node.create_subscription(kind.type, kind.topic, on_shaped, 1000)
        ros_node.node.create_subscription(ShaperStatus, 'shaper_status', self.status.append, 10)
        self.pub = ros_node.node.create_publisher(kind.type, kind.topic + '_raw', 1000)
        self.wait_for(lambda: self.pub.get_subscription_count() > 0 and bool(self.status))

    def stream(self, stamps_ns, samples) -> list[float]:
        """Publish samples paced at RATE_HZ of wall time; return their send times [s]."""
        period_s = 1.0 / RATE_HZ
        due = time.monotonic()
        sent_s = []
        for stamp_ns, sample in zip(stamps_ns, samples, strict=True):
            sent_s.append(time.monotonic())
            self.pub.publish(self.kind.make(int(stamp_ns), sample))
            due += period_s
            while (left := due - time.monotonic()) > 0.0:
                self.ros.executor.spin_once(timeout_sec=left)
        return sent_s

    def wait_for(self, condition) -> None:
        assert self.ros.spin_until(condition, TIMEOUT_S), self.proc.log()


def _start(start_in_process, ros_node, name: str, *params: str) -> Link:
    from flexlink_shaper.shaper_node import ShaperNode

    args = ['-p', f'command_type:={name}', '-p', f'max_interp_gap_s:={GAP_S}',
            '-p', 'stamp_tolerance_s:=10.0']
    for p in params:
        args += ['-p', p]
    proc = start_in_process(ShaperNode, *args)
    return Link(ros_node, proc, Kind(name))


def _ramp(n: int, width: int) -> np.ndarray:
    """Ramps up over 0.4 s and hold, one channel per column with its own gain."""
    t = np.arange(n) / RATE_HZ
    base = np.clip(t / 0.4, 0.0, 1.0) * 2.0
    gains = np.array([1.0, -0.5, 0.1, 0.3, 0.2, 1.5, -1.0, 0.7])[:width]
    return base[:, None] * gains[None, :]


def _increment(samples: np.ndarray) -> float:
    """The largest change between consecutive input samples, over every channel."""
    return float(np.max(np.abs(np.diff(samples, axis=0))))


@pytest.mark.parametrize('name', ['accel_stamped', 'twist_stamped'])
def test_stamped_types_shape_the_named_channels_and_pass_the_others(
        start_in_process, ros_node, name) -> None:
    link = _start(start_in_process, ros_node, name, 'shaped_channels:=linear.x angular.z')
    start_ns = ros_node.node.get_clock().now().nanoseconds
    stamps_ns = start_ns + np.arange(N_SAMPLES) * round(NS_PER_S / RATE_HZ)
    samples = _ramp(N_SAMPLES, 6)
    link.stream(stamps_ns, samples)
    link.wait_for(lambda: bool(link.shaped) and np.allclose(
        link.kind.values(link.shaped[-1]), samples[-1], atol=1e-12))
    shaper = build_shaper(ShaperConfig())
    got = {_ns(m): link.kind.values(m) for m in link.shaped}
    assert all(s in got for s in stamps_ns)
    rel_s = (stamps_ns - start_ns) / NS_PER_S
    tail = sorted(s for s in got if s > stamps_ns[-1])
    times_ns = list(stamps_ns) + tail
    out = np.array([got[s] for s in times_ns])
    want = shape_batch(rel_s, samples, shaper, max_interp_gap_s=GAP_S,
                       times_s=(np.array(times_ns) - start_ns) / NS_PER_S)
    shaped = [0, 5]  # linear.x, angular.z
    np.testing.assert_allclose(out[:, shaped], want[:, shaped], rtol=1e-9, atol=1e-12)
    # the others: the raw value at each answer, the last one held in the tail
    held = np.vstack([samples, np.repeat(samples[-1:], len(tail), axis=0)])
    np.testing.assert_array_equal(out[:, 1:5], held[:, 1:5])
    assert (tail[-1] - start_ns) / NS_PER_S >= 0.4 + shaper.duration_s - 1.0 / RATE_HZ
    assert link.shaped[-1].header.frame_id == 'fork_base'


def _answers(link: Link, n: int, sent_s: list[float]) -> np.ndarray:
    """The node's answers to the n inputs: the first n outputs (no tail within GAP_S)."""
    assert len(link.shaped) >= n
    # every answer arrived after its input was sent, and before the tail could start
    assert all(a >= s for a, s in zip(link.arrived_s, sent_s, strict=False))
    return np.array([link.kind.values(m) for m in link.shaped[:n]])


@pytest.mark.parametrize('name', ['twist', 'float64_multi_array'])
def test_unstamped_types_are_shaped_on_arrival_time(start_in_process, ros_node, name) -> None:
    width = 6 if name == 'twist' else 3
    link = _start(start_in_process, ros_node, name)
    samples = _ramp(N_SAMPLES, width)
    sent_s = link.stream([0] * N_SAMPLES, samples)
    link.wait_for(lambda: len(link.shaped) > N_SAMPLES and np.allclose(
        link.kind.values(link.shaped[-1]), samples[-1], atol=1e-12))
    got = _answers(link, N_SAMPLES, sent_s)
    # Stamped on arrival: the answers are the shaper's convolution at the arrival times a_k,
    # which are the send times s_k plus a delivery delay in [0, D], D the largest time from a
    # send to its answer's return. Against the convolution at the send times, the model's
    # knots and the evaluation times move by at most D relative to each other, which moves a
    # shaped value by at most 2 D times the steepest input slope times the shaper's total
    # |amplitude|, on top of one input sample's increment (the ramp's own discretisation).
    shaper = build_shaper(ShaperConfig())
    rel_s = np.array(sent_s) - sent_s[0]
    want = shape_batch(rel_s, samples, shaper, max_interp_gap_s=GAP_S)
    delay_s = max(a - s for a, s in zip(link.arrived_s, sent_s, strict=False))
    steepest = _increment(samples) * RATE_HZ  # [unit/s]
    bound = _increment(samples) + 2.0 * delay_s * steepest * float(np.sum(np.abs(
        shaper.amplitudes)))
    assert np.max(np.abs(got - want)) <= bound, (np.max(np.abs(got - want)), delay_s)
    assert not np.allclose(got, samples), 'the output is not shaped'
    tail = np.array([link.kind.values(m) for m in link.shaped[N_SAMPLES:]])
    assert np.all(np.isfinite(tail))
    assert link.status[-1].accepted_inputs == N_SAMPLES


def test_an_array_of_another_length_is_dropped_and_named(start_in_process, ros_node) -> None:
    link = _start(start_in_process, ros_node, 'float64_multi_array', 'shaped_channels:=0 2')
    samples = _ramp(N_SAMPLES, 3)
    sent_s = link.stream([0] * N_SAMPLES, samples)
    link.wait_for(lambda: len(link.shaped) >= N_SAMPLES)
    got = _answers(link, N_SAMPLES, sent_s)
    np.testing.assert_array_equal(got[:, 1], samples[:, 1])  # unshaped: the raw values
    assert not np.allclose(got[:, 0], samples[:, 0])
    n_before = len(link.shaped)
    link.pub.publish(link.kind.make(0, [1.0, 2.0]))  # too short
    link.pub.publish(link.kind.make(0, [1.0] * 4))  # too long
    link.pub.publish(link.kind.make(0, [1.0, math.nan, 1.0]))  # not finite
    link.wait_for(lambda: link.status[-1].rejected_inputs == 3)
    assert 'data[1]' in link.status[-1].last_rejection
    link.pub.publish(link.kind.make(0, [1.0, 2.0]))
    link.wait_for(lambda: link.status[-1].rejected_inputs == 4)
    assert 'data has 2 entries' in link.status[-1].last_rejection
    assert 'fixed 3' in link.status[-1].last_rejection
    # alive: a good array is still shaped; nothing non-finite or of another length went out
    link.pub.publish(link.kind.make(0, samples[-1]))
    link.wait_for(lambda: link.status[-1].accepted_inputs == N_SAMPLES + 1)
    link.wait_for(lambda: np.allclose(link.kind.values(link.shaped[-1]), samples[-1]))
    out = [link.kind.values(m) for m in link.shaped[n_before:]]
    assert all(len(v) == 3 and all(math.isfinite(x) for x in v) for v in out)


def test_bytes_that_only_look_like_an_array_are_dropped_and_counted(start_in_process,
                                                                    ros_node) -> None:
    """A corrupt Float64MultiArray (a label longer than the message) is one rejection.

    The subscription takes the wire bytes as they come, so a publisher that writes serialized
    bytes can send anything; the node goes on shaping the next good array.
    """
    import struct

    from flexlink_shaper.cdr_accel import CDR_LE

    link = _start(start_in_process, ros_node, 'float64_multi_array')
    link.pub.publish(link.kind.make(0, [0.0, 0.0, 0.0]))
    link.wait_for(lambda: link.status[-1].accepted_inputs == 1)
    for label_bytes in (2**32 - 1, 100):  # one layout.dim whose label runs past the end
        link.pub.publish(CDR_LE + struct.pack('<II', 1, label_bytes) + bytes(16))
    link.wait_for(lambda: link.status[-1].rejected_inputs == 2)
    assert 'not a serialized std_msgs/Float64MultiArray' in link.status[-1].last_rejection
    link.pub.publish(link.kind.make(0, [1.0, 2.0, 3.0]))
    link.wait_for(lambda: link.status[-1].accepted_inputs == 2)
    link.wait_for(lambda: bool(link.shaped) and link.kind.values(link.shaped[-1]) != [0.0] * 3)


def test_a_first_array_longer_than_the_node_shapes_does_not_fix_the_length(start_in_process,
                                                                            ros_node) -> None:
    """One huge first array would size the filter (its memory and cost per message) for good."""
    from flexlink_shaper.config import MAX_ARRAY_LENGTH

    link = _start(start_in_process, ros_node, 'float64_multi_array')
    link.pub.publish(link.kind.make(0, [0.0] * (MAX_ARRAY_LENGTH + 1)))
    link.wait_for(lambda: link.status[-1].rejected_inputs == 1)
    assert f'more than the {MAX_ARRAY_LENGTH} the node shapes' in link.status[-1].last_rejection
    link.pub.publish(link.kind.make(0, [1.0] * MAX_ARRAY_LENGTH))  # the most it takes
    link.wait_for(lambda: link.status[-1].accepted_inputs == 1)
    link.wait_for(lambda: bool(link.shaped) and len(link.kind.values(link.shaped[-1]))
                  == MAX_ARRAY_LENGTH)


def test_an_array_message_too_big_for_any_command_is_dropped_unread(start_in_process,
                                                                    ros_node) -> None:
    """A million values: refused by the message's size, before any value is read."""
    from flexlink_shaper.config import MAX_ARRAY_BYTES

    link = _start(start_in_process, ros_node, 'float64_multi_array')
    huge = link.kind.make(0, [0.0] * 1_000_000)
    link.pub.publish(huge)
    link.wait_for(lambda: link.status[-1].rejected_inputs == 1)
    assert re.search(rf'dropped command: \d+ bytes, more than the {MAX_ARRAY_BYTES} a '
                     r'Float64MultiArray of at most 1024 entries may have',
                     link.status[-1].last_rejection), link.status[-1].last_rejection
    link.pub.publish(link.kind.make(0, [1.0, 2.0]))
    link.wait_for(lambda: link.status[-1].accepted_inputs == 1)
