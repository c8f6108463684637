"""shaper_node with ``schedule`` against the pure core, live changes.

The node is built in the test's own process and Context (conftest.py's ``start_in_process``).
"""

import time

import numpy as np
import pytest
from flexlink_shaper.config import ShaperConfig, build_schedule, build_shaper
from flexlink_shaper.shaping_stream import ShapingStream
from rclpy.parameter import Parameter

NS_PER_S = 1_000_000_000
TIMEOUT_S = 30.0
RATE_HZ = 100.0  # the test's command stream [Hz]
# The paper's fork, mode 1 (eq. 29 form): f = 1.4606 sqrt(1 - a / 96.3) at five accelerations.
TABLE_MPS2 = [-48.0, -24.0, 0.0, 24.0, 48.0]
TABLE_HZ = [float(1.4606 * np.sqrt(1.0 - a / 96.3)) for a in TABLE_MPS2]
SCHEDULED = {'shaper_type': 'zv', 'frequencies_hz': [1.4606], 'damping_ratios': [0.01],
             'schedule': True, 'schedule_accelerations_mps2': TABLE_MPS2,
             'schedule_frequencies_hz': TABLE_HZ,
             # the tail starts after 0.5 s of silence only, so a busy machine's late sample
             # never lets a provisional tail into the comparison below
             'max_interp_gap_s': 0.5}


def _param_args(params: dict) -> list[str]:
    def text(v):
        if isinstance(v, bool):
            return 'true' if v else 'false'
        if isinstance(v, list):
            return '[' + ', '.join(repr(float(x)) for x in v) + ']'
        return repr(v) if isinstance(v, float) else str(v)
    return [arg for name, v in params.items() for arg in ('-p', f'{name}:={text(v)}')]


class Link:
    """Raw publisher, shaped and status readers of a running shaper_node."""

    def __init__(self, ros_node, proc) -> None:
        from flexlink_msgs.msg import ShaperStatus
        from geometry_msgs.msg import AccelStamped

        self.ros, self.proc, self.shaped, self.status = ros_node, proc, [], []
        ros_node.node.create_subscription(AccelStamped, 'cmd_accel', self.shaped.append, 1000)
        ros_node.node.create_subscription(ShaperStatus, 'shaper_status', self.status.append, 10)
        self.pub = ros_node.node.create_publisher(AccelStamped, 'cmd_accel_raw', 1000)
        self.wait_for(lambda: self.pub.get_subscription_count() > 0 and bool(self.status))

    def wait_for(self, condition) -> None:
        assert self.ros.spin_until(condition, TIMEOUT_S), self.proc.log()

    def send(self, stamps_ns, accels) -> None:
        """Publish axial commands paced at RATE_HZ of wall time."""
        from geometry_msgs.msg import AccelStamped

        due = time.monotonic()
        for stamp_ns, accel in zip(stamps_ns, accels, strict=True):
            msg = AccelStamped()
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(stamp_ns), NS_PER_S)
            msg.accel.linear.x = float(accel)
            self.pub.publish(msg)
            due += 1.0 / RATE_HZ
            while (left := due - time.monotonic()) > 0.0:
                self.ros.executor.spin_once(timeout_sec=left)

    def now_ns(self) -> int:
        """The clock both nodes stamp with (wall time): commands are stamped near it."""
        return self.ros.node.get_clock().now().nanoseconds

    def answers(self) -> dict[int, float]:
        return {m.header.stamp.sec * NS_PER_S + m.header.stamp.nanosec: m.accel.linear.x
                for m in self.shaped}


@pytest.fixture
def link(start_in_process, ros_node):
    from flexlink_shaper.shaper_node import ShaperNode

    # a loaded machine can run the test's paced stamp grid more than the default 1 s behind
    return Link(ros_node, start_in_process(ShaperNode, *_param_args(SCHEDULED), '-p',
                                           'stamp_tolerance_s:=10.0'))


def test_the_node_answers_what_the_scheduled_core_computes(link) -> None:
    status = link.status[-1]
    assert status.scheduled is True
    assert list(status.scheduled_frequencies) == pytest.approx([1.4606], rel=1e-9)
    stamps_ns = link.now_ns() + np.arange(150) * round(NS_PER_S / RATE_HZ)
    ramp = np.clip(np.arange(150) / RATE_HZ / 1.0, 0.0, 1.0) * 30.0  # [m/s^2]
    link.send(stamps_ns, ramp)
    link.wait_for(lambda: set(stamps_ns) <= set(link.answers()))
    config = ShaperConfig(**{k: tuple(v) if isinstance(v, list) else v
                             for k, v in SCHEDULED.items()})
    twin = ShapingStream(build_shaper(config), 6, schedule=build_schedule(config),
                         max_interp_gap_s=config.max_interp_gap_s)
    want = []
    for stamp_ns, accel in zip(stamps_ns, ramp, strict=True):
        twin.push((stamp_ns - stamps_ns[0]) / NS_PER_S, [accel, 0, 0, 0, 0, 0])
        want.append(twin.output((stamp_ns - stamps_ns[0]) / NS_PER_S)[0])
    got = link.answers()
    np.testing.assert_allclose([got[s] for s in stamps_ns], want, rtol=1e-9, atol=1e-12)
    # the tail reaches the raw final value, and the status follows the command
    link.wait_for(lambda: link.shaped[-1].accel.linear.x == pytest.approx(30.0, rel=1e-12))
    link.wait_for(lambda: link.status[-1].scheduled_frequencies[0]
                  == pytest.approx(1.4606 * np.sqrt(1.0 - 30.0 / 96.3), rel=1e-3))
    assert link.status[-1].clamped_commands == 0


def test_schedule_changes_live_and_bad_tables_are_refused(link) -> None:
    ros = link.ros
    cases = [
        ([Parameter('frequencies_hz', value=[1.46, 9.15])], 'schedule_frequencies_hz'),
        ([Parameter('schedule_accelerations_mps2', value=[0.0, -1.0, 2.0, 3.0, 4.0])],
         'schedule_accelerations_mps2'),
        ([Parameter('schedule_frequencies_hz', value=[1.0, 1.1, 1.2, 1.3, 1.4])],
         'schedule_frequencies_hz'),
    ]
    for params, name in cases:
        result = ros.set_remote('shaper_node', params)[0]
        assert result.successful is False
        assert result.reason.startswith(name), result.reason
    assert ros.get_remote('shaper_node', ['schedule_frequencies_hz']) == [TABLE_HZ]
    # two modes and their table in one atomic change, then the schedule off
    two = [Parameter('frequencies_hz', value=[1.46, 9.15]),
           Parameter('schedule_accelerations_mps2', value=[0.0, 20.0]),
           Parameter('schedule_frequencies_hz', value=[1.46, 9.15, 1.30, 9.02])]
    assert ros.set_remote('shaper_node', two, atomically=True)[0].successful is True
    link.wait_for(lambda: len(link.status[-1].scheduled_frequencies) == 2)
    assert ros.set_remote('shaper_node', [Parameter('schedule', value=False)])[0].successful
    link.wait_for(lambda: link.status[-1].scheduled is False)
    assert list(link.status[-1].design_frequencies) == [1.46, 9.15]
    # back on, and a command beyond the table is shaped with clamped frequencies, and counted
    assert ros.set_remote('shaper_node', [Parameter('schedule', value=True)])[0].successful
    link.wait_for(lambda: link.status[-1].scheduled is True)
    link.send([link.now_ns()], [25.0])
    link.wait_for(lambda: link.status[-1].clamped_commands >= 1)
    link.wait_for(lambda: link.shaped[-1].accel.linear.x == pytest.approx(25.0, rel=1e-12))
    assert link.proc.running()


def closed_move_velocity(link, start_s: float) -> tuple[float, float]:
    """Send 0 -> 20 -> 0 m/s^2 (0.5 s ramps) at start_s; return raw and shaped velocity [m/s].

    Both are the held commands' integrals: the outputs come on the 100 Hz grid of the input
    and of the tail (output_rate_hz), so each holds for 1 / RATE_HZ.
    """
    n = 250
    stamps_ns = round(start_s * NS_PER_S) + np.arange(n) * round(NS_PER_S / RATE_HZ)
    t = np.arange(n) / RATE_HZ
    raw = 20.0 * (np.clip(t / 0.5, 0.0, 1.0) - np.clip((t - 0.7) / 0.5, 0.0, 1.0))
    before = len(link.shaped)
    link.send(stamps_ns, raw)
    # the tail ends once the move, its split correction and the trim have played out: no
    # output for a second (the tail publishes at 100 Hz while it runs)
    seen = {'count': -1, 'since': time.monotonic()}

    def quiet() -> bool:  # at rest again (a stall mid-trim leaves the output off zero)
        if len(link.shaped) != seen['count']:
            seen['count'], seen['since'] = len(link.shaped), time.monotonic()
        return (len(link.shaped) >= before + n and time.monotonic() - seen['since'] > 1.0
                and abs(link.shaped[-1].accel.linear.x) <= 1e-12)

    link.wait_for(quiet)
    answers = {s: a for s, a in link.answers().items() if s >= stamps_ns[0]}
    return float(np.sum(raw)) / RATE_HZ, sum(answers.values()) / RATE_HZ


def test_the_velocity_trim_through_the_node(link) -> None:
    raw, shaped = closed_move_velocity(link, link.now_ns() / NS_PER_S)
    assert shaped == pytest.approx(raw, rel=1e-9)  # exact, as a fixed shaper's
    link.wait_for(lambda: link.status[-1].velocity_trims >= 1)
    ros = link.ros
    bad = ros.set_remote('shaper_node', [Parameter('schedule_velocity_trim', value=1.0)])[0]
    assert bad.successful is False and 'BOOL' in bad.reason  # rclpy's type check
    off = [Parameter('schedule_velocity_trim', value=False)]
    assert ros.set_remote('shaper_node', off)[0].successful is True
    raw, shaped = closed_move_velocity(link, link.now_ns() / NS_PER_S)
    assert abs(shaped - raw) >= 1e-3 * raw  # the split's surplus stays
    assert link.proc.running()
