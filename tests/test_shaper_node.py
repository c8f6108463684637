"""shaper_node through real topics: built in the test's process, or the installed executable.

Most tests build the node in the test's own process and Context (conftest.py's
``start_in_process``); those of what only a process shows start the installed executable: its
``--params-file``, its exit status after bad input, its default executor.
"""

import math
import time
from pathlib import Path

import numpy as np
import pytest
from ament_index_python.packages import get_package_share_directory
from flexlink_shaper.batch import shape_batch
from flexlink_shaper.config import ShaperConfig, build_shaper
from rclpy.parameter import Parameter

NS_PER_S = 1_000_000_000
TIMEOUT_S = 30.0
RATE_HZ = 100.0  # input rate of the test's command stream [Hz]


def _command(stamp_ns: int, values: tuple[float, ...]):
    from geometry_msgs.msg import AccelStamped

    msg = AccelStamped()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, NS_PER_S)
    msg.header.frame_id = 'fork_base'
    lin, ang = msg.accel.linear, msg.accel.angular
    lin.x, lin.y, lin.z, ang.x, ang.y, ang.z = values
    return msg


def _ns(msg) -> int:
    return msg.header.stamp.sec * NS_PER_S + msg.header.stamp.nanosec


def _vector(msg) -> list[float]:
    lin, ang = msg.accel.linear, msg.accel.angular
    return [lin.x, lin.y, lin.z, ang.x, ang.y, ang.z]


class Link:
    """The test's side of a running shaper_node: raw publisher, shaped and status readers."""

    def __init__(self, ros_node, proc) -> None:
        from flexlink_msgs.msg import ShaperStatus
        from geometry_msgs.msg import AccelStamped

        self.ros, self.proc = ros_node, proc
        self.shaped: list = []
        self.status: list = []
        ros_node.node.create_subscription(AccelStamped, 'cmd_accel', self.shaped.append, 1000)
        ros_node.node.create_subscription(ShaperStatus, 'shaper_status', self.status.append, 10)
        self.pub = ros_node.node.create_publisher(AccelStamped, 'cmd_accel_raw', 1000)
        assert ros_node.spin_until(
            lambda: self.pub.get_subscription_count() > 0 and bool(self.status), TIMEOUT_S), \
            proc.log()

    def stream(self, stamps_ns, samples) -> None:
        """Publish samples paced at RATE_HZ of wall time, as a controller does."""
        period_s = 1.0 / RATE_HZ
        due = time.monotonic()
        for stamp_ns, sample in zip(stamps_ns, samples, strict=True):
            self.pub.publish(_command(int(stamp_ns), tuple(float(v) for v in sample)))
            due += period_s
            while (left := due - time.monotonic()) > 0.0:
                self.ros.executor.spin_once(timeout_sec=left)

    def wait_for(self, condition) -> None:
        assert self.ros.spin_until(condition, TIMEOUT_S), self.proc.log()

    def now_ns(self) -> int:
        """The clock both nodes stamp with (wall time): commands are stamped near it."""
        return self.ros.node.get_clock().now().nanoseconds


# The test paces its stream on the wall clock and stamps it on a grid from the start: a loaded
# machine can run that grid more than the default 1 s behind. The tests of stamps send them
# hours off.
LOADED_MACHINE_ARGS = ('-p', 'stamp_tolerance_s:=10.0')


@pytest.fixture
def link(start_in_process, ros_node, request):
    """shaper_node built in the test's process; ``request.param``: its ``--ros-args``."""
    from flexlink_shaper.shaper_node import ShaperNode

    args = getattr(request, 'param', ())
    return Link(ros_node, start_in_process(ShaperNode, *LOADED_MACHINE_ARGS, *args))


@pytest.fixture
def process_link(start_executable, ros_node, request):
    """The installed executable shaper_node; ``request.param``: its ``--ros-args``."""
    args = getattr(request, 'param', ())
    proc = start_executable('flexlink_shaper', 'shaper_node', *LOADED_MACHINE_ARGS, *args)
    return Link(ros_node, proc)


def _ramp_stream(n: int, start_ns: int) -> tuple[np.ndarray, np.ndarray]:
    """A 6-channel trapezoid-like stream at RATE_HZ: ramps up, holds, one channel negative."""
    stamps_ns = start_ns + np.arange(n) * round(NS_PER_S / RATE_HZ)
    t = np.arange(n) / RATE_HZ
    base = np.clip(t / 0.5, 0.0, 1.0) * 2.0  # [m/s^2]
    samples = np.stack([base, -0.5 * base, 0.1 * base, 0.0 * base, 0.2 * base, base], axis=1)
    return stamps_ns, samples


# After max_interp_gap_s of silence the node starts its provisional tail, by design; a stall
# of this test's process longer than the default gap (seen with two test workers on one core)
# put tail samples mid-stream. The gap here is far above any stall: the order checked is the
# steady stream's, and the tail still follows the last input.
STEADY_STREAM_ARGS = ('-p', 'max_interp_gap_s:=1.0')


@pytest.mark.parametrize('link', [STEADY_STREAM_ARGS], indirect=True)
def test_output_matches_the_batch_shaper_and_the_tail_completes(link) -> None:
    start_ns = link.now_ns()
    stamps_ns, samples = _ramp_stream(80, start_ns)
    link.stream(stamps_ns, samples)
    shaper = build_shaper(ShaperConfig())  # the node runs its defaults
    # The tail: the output must reach the raw final value after the input stopped.
    link.wait_for(lambda: bool(link.shaped) and np.allclose(_vector(link.shaped[-1]),
                                                            samples[-1], atol=1e-12))
    got = {_ns(m): _vector(m) for m in link.shaped}
    answered = [s for s in stamps_ns if s in got]
    assert len(answered) == len(stamps_ns)
    # shaping is time-invariant: compute on seconds since the start (float64 seconds since
    # 1970 resolve only 0.2 us)
    rel_s = (stamps_ns - start_ns) / NS_PER_S
    want = shape_batch(rel_s, samples, shaper)
    np.testing.assert_allclose([got[s] for s in stamps_ns], want, rtol=1e-9, atol=1e-12)
    tail = sorted(s for s in got if s > stamps_ns[-1])
    assert tail, 'no tail after the input stopped'
    # The raw ramp ends 0.5 s after the start: the shaped one a shaper duration later.
    assert (tail[-1] - start_ns) / NS_PER_S >= 0.5 + shaper.duration_s - 1.0 / RATE_HZ
    want_tail = shape_batch(rel_s, samples, shaper,
                            times_s=(np.array(tail) - start_ns) / NS_PER_S)
    np.testing.assert_allclose([got[s] for s in tail], want_tail, rtol=1e-9, atol=1e-12)
    stamps_out = [_ns(m) for m in link.shaped]
    assert stamps_out == sorted(stamps_out)


def test_live_parameter_change_and_rejections(link) -> None:
    ros = link.ros
    # Invalid changes: refused with a reason naming the parameter; nothing changes.
    cases = [([Parameter('shaper_type', value='zz')], 'shaper_type'),
             ([Parameter('frequencies_hz', value=[1.0, -2.0])], 'frequencies_hz'),
             ([Parameter('damping_ratios', value=[0.1, 0.2, 0.3])], 'damping_ratios'),
             ([Parameter('vibration_tolerance', value=1.5)], 'vibration_tolerance'),
             ([Parameter('frequencies_hz', value=[0.01])], 'max_delay_s')]
    for params, name in cases:
        result = ros.set_remote('shaper_node', params)[0]
        assert result.successful is False, name
        assert name in result.reason or 'range' in result.reason, result.reason
    assert ros.get_remote('shaper_node', ['shaper_type', 'frequencies_hz']) == \
        ['ei2', [1.46]]
    # Wrong type: rclpy's descriptor refuses it; an integer for a double is that double.
    assert ros.set_remote('shaper_node', [Parameter('vibration_tolerance', value='high')])[0] \
        .successful is False
    assert ros.set_remote('shaper_node', [Parameter('vibration_tolerance', value=1)])[0] \
        .successful is False  # 1.0 is outside (0, 1)
    # A valid change of several parameters at once, atomically.
    ok = ros.set_remote('shaper_node', [Parameter('shaper_type', value='zv'),
                                        Parameter('frequencies_hz', value=[1.0, 3.0]),
                                        Parameter('damping_ratios', value=[0.02])],
                        atomically=True)
    assert ok[0].successful is True, ok[0].reason
    want = build_shaper(ShaperConfig(shaper_type='zv', frequencies_hz=(1.0, 3.0),
                                     damping_ratios=(0.02,)))
    link.wait_for(lambda: link.status[-1].shaper_type == 'zv')
    np.testing.assert_allclose(link.status[-1].amplitudes, want.amplitudes, rtol=1e-12)
    np.testing.assert_allclose(link.status[-1].times, want.times_s, rtol=1e-12)
    # Every refusal counts, rclpy's own (range, type) too.
    assert link.status[-1].rejected_parameter_changes == 7
    assert 'vibration_tolerance' in link.status[-1].last_rejection
    # Rates and QoS depth change live too (timers and topics are re-created).
    ok = ros.set_remote('shaper_node', [Parameter('output_rate_hz', value=50),
                                        Parameter('qos_depth', value=20)], atomically=True)
    assert ok[0].successful is True, ok[0].reason
    link.wait_for(lambda: link.pub.get_subscription_count() > 0)
    # The new shaper is what shapes a step now.
    t0 = link.now_ns()
    link.stream([t0], [(1.0, 0, 0, 0, 0, 0)])
    link.wait_for(lambda: any(_ns(m) == t0 for m in link.shaped))
    first = next(m for m in link.shaped if _ns(m) == t0)
    assert first.accel.linear.x == pytest.approx(want.amplitudes[0], rel=1e-9)


def test_bad_input_is_dropped_counted_and_the_node_lives(process_link) -> None:
    """Through the executable: after the bad input it still runs, and exits 0 on SIGINT."""
    link = process_link
    t0 = link.now_ns()
    link.stream([t0], [(1.0, 0, 0, 0, 0, 0)])
    bad = [(t0 + 10_000_000, (math.nan, 0, 0, 0, 0, 0)),
           (t0 + 20_000_000, (0, 0, 0, 0, math.inf, 0)),
           (t0, (2.0, 0, 0, 0, 0, 0)),  # duplicate stamp
           (t0 - 10_000_000, (2.0, 0, 0, 0, 0, 0))]  # out of order
    for stamp_ns, values in bad:
        link.stream([stamp_ns], [values])
    link.stream([t0 + 30_000_000], [(1.0, 0, 0, 0, 0, 0)])
    link.wait_for(lambda: link.status[-1].rejected_inputs >= 4)
    assert link.status[-1].accepted_inputs == 2
    assert 'dropped command' in link.status[-1].last_rejection
    assert all(all(math.isfinite(v) for v in _vector(m)) for m in link.shaped)
    assert link.proc.running()
    assert link.proc.stop() == 0, link.proc.log()


PARAMS_FILE = str(Path(get_package_share_directory('flexlink_shaper')) / 'config'
                  / 'shaper_node.yaml')


@pytest.mark.parametrize('process_link',
                         [('--params-file', PARAMS_FILE, '-p', 'shaper_type:=zvd')],
                         indirect=True)
def test_params_file_and_override_load(process_link) -> None:
    link = process_link
    assert link.ros.get_remote('shaper_node', ['shaper_type', 'vibration_tolerance']) == \
        ['zvd', ShaperConfig().vibration_tolerance]
    assert link.status[-1].shaper_type == 'zvd'


def _quiet_for(link, seconds: float):
    """A condition: no shaped output has arrived for ``seconds`` of wall time."""
    seen = {'count': -1, 'since': time.monotonic()}

    def quiet() -> bool:
        if len(link.shaped) != seen['count']:
            seen['count'], seen['since'] = len(link.shaped), time.monotonic()
        return time.monotonic() - seen['since'] > seconds
    return quiet


def test_a_change_during_silence_sends_no_stale_command(link) -> None:
    link.stream([link.now_ns()], [(1.0, 0, 0, 0, 0, 0)])
    link.wait_for(lambda: bool(link.shaped) and link.shaped[-1].accel.linear.x == 1.0)
    link.wait_for(_quiet_for(link, 2.0))  # the tail is over and the input silent for 2 s
    before, changed_ns = len(link.shaped), link.now_ns()
    assert link.ros.set_remote('shaper_node', [Parameter('frequencies_hz', value=[1.2])])[0] \
        .successful
    link.wait_for(lambda: link.status[-1].design_frequencies[0] == 1.2)
    link.wait_for(_quiet_for(link, 1.0))
    after = [_ns(m) for m in link.shaped[before:]]
    # nothing stamped before the change (the tail used to restart from the last output, 2 s
    # back); 50 ms: the node's time is the input's stamp plus the clock time since it arrived
    assert after and min(after) >= changed_ns - 50_000_000, (min(after) - changed_ns) / 1e9
    # the tail on its grid from the change on, not a burst of catching up
    period_ns = round(NS_PER_S / ShaperConfig().output_rate_hz)
    assert np.all(np.diff(after) == period_ns)
    # the handover (the old shaper plays out, the new one takes over) ends at the raw value
    assert _vector(link.shaped[-1])[0] == pytest.approx(1.0, abs=1e-12)


def test_commands_held_up_past_the_gap_are_answered_at_their_stamps_after_the_tail(link) -> None:
    """A middleware stall upstream (a participant joining holds a stream for 1/3 s) delivers
    commands late and at once: each is taken and answered at its own stamp, although the tail
    the silence started has already gone out with later stamps (the output steps back once).
    """
    start_ns = link.now_ns()
    link.stream([start_ns], [(1.0, 0, 0, 0, 0, 0)])
    held_ns = start_ns + round(0.3 * NS_PER_S)  # past max_interp_gap_s (0.05 s)
    link.wait_for(lambda: any(_ns(m) >= held_ns for m in link.shaped))
    # off the tail's 10 ms grid, so that only the late commands' answers carry these stamps
    late_ns = [start_ns + k * 7_000_000 + 500_000 for k in range(1, 11)]
    for k, stamp_ns in enumerate(late_ns, 1):  # at once, as a stalled writer sends them
        link.pub.publish(_command(stamp_ns, (1.0 + 0.1 * k, 0, 0, 0, 0, 0)))
    link.wait_for(lambda: set(late_ns) <= {_ns(m) for m in link.shaped})
    link.wait_for(lambda: link.status[-1].accepted_inputs == 11)
    assert link.status[-1].rejected_inputs == 0
    stamps = [_ns(m) for m in link.shaped]
    first = stamps.index(late_ns[0])
    assert max(stamps[:first]) >= held_ns  # the tail went out first, stamped later
    # then every late command once, in order (a starved node may resume its tail in between)
    late = set(late_ns)
    assert [s for s in stamps[first:] if s in late] == late_ns
    link.wait_for(lambda: link.shaped[-1].accel.linear.x == pytest.approx(2.0, abs=1e-12))


def test_an_idle_node_runs_no_tail_or_change_timer_and_an_input_wakes_it(link) -> None:
    """Each timer call wakes the process: once the tail is out, neither timer runs."""
    node = link.proc.node
    for level in (1.0, 2.0):  # the second step comes to a node whose tail timer was stopped
        link.stream([link.now_ns()], [(level, 0, 0, 0, 0, 0)])
        link.wait_for(lambda level=level: bool(link.shaped)
                      and link.shaped[-1].accel.linear.x == level)
        link.wait_for(node._tail_timer.is_canceled)
        assert node._change_timer.is_canceled()
    assert link.ros.set_remote('shaper_node', [Parameter('frequencies_hz', value=[1.2])])[0] \
        .successful
    link.wait_for(lambda: link.status[-1].design_frequencies[0] == 1.2)
    link.wait_for(node._tail_timer.is_canceled)  # the handover's tail, then idle again
    assert node._change_timer.is_canceled()
    # the tail's last output went out just before its timer stopped: it may still be on its way
    link.wait_for(lambda: _vector(link.shaped[-1])[0] == pytest.approx(2.0, abs=1e-12))


def test_far_stamps_are_dropped_without_locking_the_stream_out(link) -> None:
    hour_ns = 3600 * NS_PER_S
    for stamp_ns in (link.now_ns() + hour_ns, (2**31 - 1) * NS_PER_S, link.now_ns() - hour_ns):
        link.stream([stamp_ns], [(5.0, 0, 0, 0, 0, 0)])
    link.wait_for(lambda: link.status[-1].far_stamped_inputs == 3)
    assert 'from the node clock' in link.status[-1].last_rejection
    stamps_ns, samples = _ramp_stream(30, link.now_ns())
    link.stream(stamps_ns, samples)
    link.wait_for(lambda: set(stamps_ns) <= {_ns(m) for m in link.shaped})
    link.wait_for(lambda: link.status[-1].accepted_inputs == 30)
    assert link.status[-1].rejected_inputs == 3
    assert max(_ns(m) for m in link.shaped) < stamps_ns[-1] + 10 * NS_PER_S
    link.wait_for(lambda: 'stamp_tolerance_s' in link.proc.log())


@pytest.mark.parametrize('link', [('-p', 'stamp_tolerance_s:=0.0')], indirect=True)
def test_a_stamp_no_output_could_carry_is_dropped(link) -> None:
    """With the tolerance off any stamp is taken, but not one after the last header second.

    A nanosec field of 1 s or more in the last second an int32 sec holds: its output's stamp
    would not fit the message. The last second itself is taken.
    """
    last_s = 2**31 - 1
    command = _command(last_s * NS_PER_S, (1.0, 0, 0, 0, 0, 0))
    command.header.stamp.nanosec = 2**32 - 1
    link.pub.publish(command)
    link.wait_for(lambda: link.status[-1].rejected_inputs == 1)
    assert 'nanosec field is 1 s or more' in link.status[-1].last_rejection
    link.stream([last_s * NS_PER_S + 999_999_999], [(1.0, 0, 0, 0, 0, 0)])
    link.wait_for(lambda: link.status[-1].accepted_inputs == 1)
    link.wait_for(lambda: any(m.header.stamp.sec == last_s for m in link.shaped))
    assert link.status[-1].rejected_inputs == 1

@pytest.mark.parametrize('link', [('-p', 'use_sim_time:=true')], indirect=True)
def test_use_sim_time_without_clock_is_reported_not_silent(link) -> None:
    from rosgraph_msgs.msg import Clock

    assert link.status[-1].clock_waiting is True  # the status comes on the steady clock
    link.stream([0], [(1.0, 0, 0, 0, 0, 0)])
    link.wait_for(lambda: link.status[-1].rejected_inputs == 1)
    assert '/clock' in link.status[-1].last_rejection
    clock = link.ros.node.create_publisher(Clock, '/clock', 10)
    tick = Clock()
    tick.clock.sec = 100

    def ticking() -> bool:
        clock.publish(tick)
        return link.status[-1].clock_waiting is False
    link.wait_for(ticking)
    link.stream([100 * NS_PER_S], [(1.0, 0, 0, 0, 0, 0)])
    link.wait_for(lambda: any(_ns(m) == 100 * NS_PER_S for m in link.shaped))


@pytest.mark.parametrize('link', [('-p', 'use_sim_time:=true', '-p', 'stamp_tolerance_s:=1.0')],
                         indirect=True)
def test_no_tail_sample_is_stamped_after_the_clock_that_lagged_its_input(link) -> None:
    """An input stamped ahead of the node's clock, then silence: the tail stays at the clock.

    On simulated time a starved node can take a backlog of inputs before the /clock messages
    queued with them: it reads a clock that lags their stamps (within stamp_tolerance_s). The
    tail's stamps are the last input's plus the clock time since it arrived, counted from its
    stamp then, not from the lagging clock, or the tail would run ahead of time by the lag
    (docs/design/demo_interfaces.md).
    """
    from rosgraph_msgs.msg import Clock

    clock = link.ros.node.create_publisher(Clock, '/clock', 10)
    tick = Clock()

    def clock_at(t_ns: int):
        tick.clock.sec, tick.clock.nanosec = divmod(t_ns, NS_PER_S)

        def ticking() -> bool:
            clock.publish(tick)
            return link.status[-1].clock_waiting is False
        return ticking

    base_ns = 100 * NS_PER_S
    link.wait_for(clock_at(base_ns))
    ahead = base_ns + 500_000_000 + np.arange(5) * round(NS_PER_S / RATE_HZ)  # 0.5 s ahead
    link.stream(ahead, [(1.0, 0, 0, 0, 0, 0)] * len(ahead))
    link.wait_for(lambda: set(ahead) <= {_ns(m) for m in link.shaped})
    caught_up_ns = int(ahead[-1]) + 60_000_000  # the clock passes the stamps: then silence
    publish = clock_at(caught_up_ns)

    def tail_came() -> bool:
        publish()
        return any(_ns(m) >= caught_up_ns for m in link.shaped)
    link.wait_for(tail_came)  # the tail has gone up to the clock
    # a tail that ran ahead goes out in the same burst: its samples after the clock would be
    # here by now; wait a little for one all the same
    link.ros.spin_until(lambda: any(_ns(m) > caught_up_ns for m in link.shaped), 0.5)
    assert max(_ns(m) for m in link.shaped) == caught_up_ns
    assert link.status[-1].rejected_inputs == 0


def test_the_periodic_look_times_the_inputs_on_the_newest_clock(ros_node) -> None:
    """Inputs the executor left in the queue are timed on the /clock queued with them.

    The node is built but not spun: a /clock message and a command wait in its queues, as when
    its executor lags or leaves them there. Its periodic look takes the clock first, then the
    command, which is answered at its stamp: on the stale clock (none yet) it was dropped.
    """
    from flexlink_shaper.shaper_node import ShaperNode
    from geometry_msgs.msg import AccelStamped
    from rosgraph_msgs.msg import Clock

    node = ShaperNode(context=ros_node.node.context,
                      parameter_overrides=[Parameter('use_sim_time', value=True)])
    try:
        shaped: list = []
        ros_node.node.create_subscription(AccelStamped, 'cmd_accel', shaped.append, 10)
        clock = ros_node.node.create_publisher(Clock, '/clock', 10)
        raw = ros_node.node.create_publisher(AccelStamped, 'cmd_accel_raw', 10)
        assert ros_node.spin_until(lambda: clock.get_subscription_count() >= 1
                                   and raw.get_subscription_count() >= 1
                                   and ros_node.node.count_publishers('cmd_accel') >= 1,
                                   TIMEOUT_S)
        tick = Clock()
        tick.clock.sec = 100
        clock.publish(tick)
        raw.publish(_command(100 * NS_PER_S, (1.0, 0, 0, 0, 0, 0)))
        node._take_stranded()
        assert ros_node.spin_until(lambda: bool(shaped), TIMEOUT_S)
        assert _ns(shaped[0]) == 100 * NS_PER_S
        assert node.get_clock().now().nanoseconds == 100 * NS_PER_S
    finally:
        node.destroy_node()


def test_huge_inputs_are_dropped_and_nothing_non_finite_goes_out(link) -> None:
    t0 = link.now_ns()
    link.stream([t0, t0 + 10_000_000, t0 + 20_000_000],
                [(1e307, 0, 0, 0, 0, 0), (0, 0, 0, 0, 0, -1e7), (1e6, 0, 0, 0, 0, -1e6)])
    link.wait_for(lambda: link.status[-1].rejected_inputs == 2)
    assert 'max_abs_command' in link.status[-1].last_rejection
    link.wait_for(lambda: bool(link.shaped) and _vector(link.shaped[-1])[0] == 1e6)
    assert all(all(math.isfinite(v) for v in _vector(m)) for m in link.shaped)


def test_a_time_base_that_jumps_back_is_taken_over_bumplessly(link) -> None:
    period_ns = round(NS_PER_S / RATE_HZ)
    n_first = 150  # a 0.3 s ramp to 1, held until the shaped output has settled there
    first = link.now_ns() + np.arange(n_first) * period_ns
    link.stream(first, [(min(k / 30.0, 1.0), 0, 0, 0, 0, 0) for k in range(n_first)])
    link.wait_for(lambda: set(first) <= {_ns(m) for m in link.shaped})
    assert _vector(link.shaped[-1])[0] == pytest.approx(1.0, abs=1e-12)
    # the controller restarts on a time base 0.4 s earlier, holds 1 m/s^2, then steps to 2
    # (half a period off the first grid: the answers are told apart by their stamps)
    second = first[-1] - 400_000_000 + period_ns // 2 + np.arange(1, 51) * period_ns
    link.stream(second, [(1.0 if k < 20 else 2.0, 0, 0, 0, 0, 0) for k in range(50)])
    count = ShaperConfig().time_base_reset_count
    link.wait_for(lambda: link.status[-1].accepted_inputs == n_first + 50 - (count - 1))
    assert link.status[-1].rejected_inputs == count - 1
    answers = {_ns(m): _vector(m)[0] for m in link.shaped}
    taken = [answers[s] for s in second[count - 1:]]
    # no bump at the jump: the output holds 1 until the step, then rises to 2 without a dip
    assert taken[:20 - (count - 1)] == pytest.approx([1.0] * (20 - (count - 1)), abs=1e-12)
    assert np.all(np.diff(taken) >= -1e-12) and taken[-1] > 1.0
    link.wait_for(lambda: 'time base jumped back' in link.proc.log())
    link.wait_for(lambda: _vector(link.shaped[-1])[0] == pytest.approx(2.0, abs=1e-12))


BEST_EFFORT_INPUT = ('-p', 'qos_overrides./cmd_accel_raw.subscription.reliability:=best_effort')
MAX_BURSTS = 10  # bursts of 2000 32 kB commands sent before the loss must be counted [-]


@pytest.mark.parametrize('process_link', [BEST_EFFORT_INPUT], indirect=True)
def test_inputs_the_middleware_loses_are_counted(process_link) -> None:
    """A best-effort burst of large commands the middleware drops: lost_inputs counts it.

    Through the node's default executor (the events executor), which never serves the
    message-lost event (flexlink_common.ros_loss): the node polls the total into its status.
    """
    from geometry_msgs.msg import AccelStamped
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    link = process_link
    pub = link.ros.node.create_publisher(
        AccelStamped, 'cmd_accel_raw',
        QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
    link.wait_for(lambda: pub.get_subscription_count() > 0)
    msg = _command(0, (0.5, 0, 0, 0, 0, 0))
    msg.header.frame_id = 'f' * 32000  # 32 kB: fragments, overflows the middleware's buffers
    sent, last_ns = 0, 0

    def counted() -> bool:
        return bool(link.status) and link.status[-1].lost_inputs > 0 \
            and link.status[-1].accepted_inputs > 0

    # Bursts, until a status counts a loss: Fast DDS reports the gaps it sees between them, and
    # a node that keeps up with one burst (a machine that gives it a core) loses nothing of it.
    for _ in range(MAX_BURSTS):
        for _ in range(2000):
            last_ns = max(link.now_ns(), last_ns + 1)
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(last_ns, NS_PER_S)
            pub.publish(msg)
            sent += 1
        if link.ros.spin_until(counted, 0.3):
            break
    link.wait_for(counted)
    last = link.status[-1]
    print(f'sent {sent}, accepted {last.accepted_inputs}, reported lost {last.lost_inputs}')
    assert last.accepted_inputs + last.rejected_inputs + last.lost_inputs <= sent
    assert link.proc.running()
