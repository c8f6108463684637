"""identifier_node through ROS topics and the parameter service.

In-process: synthetic moves (cmd_accel) and free decays (link_state, or a tip Imu) go to the
node; a stand-in shaper_node holds the parameters it may set. Bad input of every kind is named
in the estimate, counted, and retunes nothing. Through the whole closed loop (the demo's
scenario, ``flexlink demo --auto-retune --in-process``: every node in a thread of the demo's
process, over DDS): after a panel goes on the fork, the residual is back within 2x of a shaper
tuned on the true frequency within 3 moves, and nothing changes while the fork does not.
"""

import json
import math
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from flexlink_common.ros_executor import make_executor
from flexlink_msgs.msg import LinkState, ModalEstimate, ShaperStatus
from flexlink_tools import ros_retune_demo as demo
from flexlink_tools.identifier_node import IdentifierNode
from geometry_msgs.msg import AccelStamped
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu

RATE_HZ = 100.0  # synthetic command and signal rate [Hz]
FORK_HZ, ZETA = 0.9, 0.03  # the synthetic fork after the change [Hz], [-]
DESIGN_HZ = 1.46  # the stand-in shaper's design frequency [Hz]
MOVE_S, PERIOD_S, WINDOW_S = 1.0, 8.0, 5.0  # synthetic moves [s]
TIMEOUT_S = 60.0  # wall time for the node to answer [s]
GIVE_UP_S = 2.0  # the identifier's retune_timeout_s in the test of an unanswered request: an
# answered request is answered far sooner, also on a loaded machine [s]
NOISE_M = 1e-5  # sensor noise on the synthetic tip deflection [m]
ROOT = Path(__file__).resolve().parents[1]
DEPTH = 10000  # queues deeper than any synthetic run: nothing is dropped on the way
SPIN_POLL_S = 0.002  # longest wait of one spin while waiting for an answer [s]
ESTIMATE_POLL = 100  # the test's node takes the estimates every this many samples [-]


def stamp(t_s: float):
    """A header stamp of t_s [s]."""
    from rclpy.time import Time
    return Time(nanoseconds=round(t_s * 1e9)).to_msg()


def decay(since_s: float, fork_hz: float = FORK_HZ) -> float:
    """Tip deflection of a synthetic fork `since_s` after a move's end [m]."""
    omega = 2.0 * math.pi * fork_hz
    return 0.02 * math.exp(-ZETA * omega * since_s) * math.cos(
        omega * math.sqrt(1.0 - ZETA ** 2) * since_s)


class Harness:
    """The identifier and a stand-in shaper_node on the identifier's executor; the publishers.

    The executor is the one the identifier's executable spins it with (its ``executor``
    parameter: the EventsExecutor by default), spun from the test's thread. Nodes of one Context
    share one DDS participant, which hands a message to its readers inside ``publish``: each
    message, service request and response is an event queued by the time the call that sent it
    returns, and each ``spin_once(timeout_sec=0.0)`` handles one. :meth:`run` spins once more
    per sample than it publishes, so the node handles the stream, and its requests to the
    shaper, in the order they were sent, a sample behind the publisher at most.
    """

    def __init__(self, ros_node, *, answering: bool = True, **params: object) -> None:
        ctx = ros_node.node.context
        overrides = {'auto_retune': True, 'window_s': WINDOW_S, 'min_window_s': 3.0,
                     'queue_depth': DEPTH, **params}
        self.identifier = IdentifierNode(context=ctx, parameter_overrides=[
            Parameter(k, value=v) for k, v in overrides.items()])
        self.shaper = Node('shaper_node', context=ctx)
        self.shaper.declare_parameter('frequencies_hz', [DESIGN_HZ])
        self.shaper.declare_parameter('damping_ratios', [0.0])
        self.ros = ros_node
        self.executor = make_executor(self.identifier.executor_name, context=ctx)
        self.executor.add_node(self.identifier)
        self.answering = False
        if answering:
            self.answer()
        qos = QoSProfile(depth=DEPTH, reliability=ReliabilityPolicy.RELIABLE)
        node = ros_node.node
        self.cmd = node.create_publisher(AccelStamped, 'cmd_accel', qos)
        self.link = node.create_publisher(LinkState, 'link_state', qos)
        self.imu = node.create_publisher(Imu, 'tip_imu', qos)
        self.status = node.create_publisher(ShaperStatus, 'shaper_status', 10)
        self.estimates: list[ModalEstimate] = []
        node.create_subscription(ModalEstimate, 'modal_estimate', self.estimates.append, 100)
        assert self.spin_until(lambda: self.cmd.get_subscription_count() >= 1
                               and self.status.get_subscription_count() >= 1
                               and self.identifier.count_publishers('modal_estimate') >= 1
                               and node.count_publishers('modal_estimate') >= 1, TIMEOUT_S)
        self.status.publish(ShaperStatus(shaper_type='zv', enabled=True,
                                         design_frequencies=[DESIGN_HZ], damping_ratios=[0.0],
                                         vibration_tolerance=0.05))
        assert self.spin_until(lambda: self.identifier._design is not None, TIMEOUT_S)

    def answer(self) -> None:
        """Spin the stand-in shaper from now on (without it, its services answer nothing)."""
        self.executor.add_node(self.shaper)
        self.answering = True

    def spin_until(self, condition: Callable[[], bool], timeout_s: float) -> bool:
        """Spin the nodes and the test's node until condition() holds or timeout_s passes."""
        deadline = time.monotonic() + timeout_s
        while not condition():
            if time.monotonic() >= deadline:
                return False
            self.executor.spin_once(timeout_sec=SPIN_POLL_S)
            self.ros.executor.spin_once(timeout_sec=0.0)
        return True

    def spin_sample(self, published: int) -> None:
        """Handle the `published` messages of one sample, and a request or response of before."""
        for _ in range(published + 1):
            self.executor.spin_once(timeout_sec=0.0)

    def run(self, moves: int, signal=lambda k, t, y: y, command=lambda t, a: a,
            imu: bool = False, fork_hz: float = FORK_HZ,
            before=lambda t: None) -> list[ModalEstimate]:
        """Publish `moves` moves and their decays; return the estimates of their windows.

        ``before(t)`` is called before the sample of time t [s] is published.
        """
        per_period, per_move = round(PERIOD_S * RATE_HZ), round(MOVE_S * RATE_HZ)
        rng = np.random.default_rng(1)
        for k in range(round((moves * PERIOD_S + WINDOW_S) * RATE_HZ)):
            t_s, phase = k / RATE_HZ, k % per_period  # integer phase: exact move edges
            moving = phase < per_move and k < moves * per_period
            before(t_s)
            self.cmd.publish(AccelStamped(header=_header(t_s),
                                          accel=_accel(command(t_s, 1.0 if moving else 0.0))))
            since = (phase - per_move) / RATE_HZ
            clean = decay(since, fork_hz) if since >= 0.0 else 0.0
            y = signal(k, t_s, clean + float(rng.normal(0.0, NOISE_M)))
            if y is not None and imu:
                msg = Imu(header=_header(t_s))
                msg.linear_acceleration.z = y
                self.imu.publish(msg)
            elif y is not None:
                self.link.publish(LinkState(header=_header(t_s), tip_deflection=y))
            self.spin_sample(1 if y is None else 2)
            if k % ESTIMATE_POLL == 0:
                self.ros.executor.spin_once(timeout_sec=0.0)  # the estimates so far
        assert self.spin_until(lambda: len(self.estimates) >= moves, TIMEOUT_S), \
            f'{len(self.estimates)} estimates for {moves} moves'
        return self.estimates

    def shaper_frequencies(self) -> list[float]:
        return list(self.shaper.get_parameter('frequencies_hz').value)

    def close(self) -> None:
        for node in (self.identifier, self.shaper):
            if node is self.identifier or self.answering:
                self.executor.remove_node(node)
            node.destroy_node()
        self.executor.shutdown()


def _header(t_s: float):
    from std_msgs.msg import Header
    return Header(stamp=stamp(t_s), frame_id='fork_base')


def _accel(a: float):
    from geometry_msgs.msg import Accel
    out = Accel()
    out.linear.x = a
    return out


@pytest.fixture
def harness(ros_node):
    made: list[Harness] = []

    def make(answering: bool = True, **params: object) -> Harness:
        made.append(Harness(ros_node, answering=answering, **params))
        return made[-1]
    yield make
    for h in made:
        h.close()


@pytest.mark.parametrize('imu', [False, True])
def test_a_lasting_change_retunes_the_shaper_atomically_once(harness, imu):
    h = harness(**({'imu_topic': 'tip_imu'} if imu else {}))
    estimates = h.run(3, imu=imu)
    assert all(e.accepted for e in estimates), [e.rejection for e in estimates]
    for e in estimates:
        assert e.frequencies[0] == pytest.approx(FORK_HZ, rel=1e-3)
        assert e.damping_ratios[0] == pytest.approx(ZETA, rel=0.05)
        assert e.window_end.sec + e.window_end.nanosec * 1e-9 - (
            e.window_start.sec + e.window_start.nanosec * 1e-9) == pytest.approx(WINDOW_S)
    assert [e.retuned for e in estimates] == [False, True, False]
    assert h.spin_until(lambda: h.shaper_frequencies()[0] != DESIGN_HZ, TIMEOUT_S)
    assert h.shaper_frequencies()[0] == pytest.approx(FORK_HZ, rel=1e-3)
    assert h.shaper.get_parameter('damping_ratios').value[0] == pytest.approx(ZETA, rel=0.05)
    assert estimates[-1].signal == ('imu.linear_acceleration.z' if imu else 'tip_deflection')


def test_an_unanswered_retune_is_given_up_and_the_next_estimate_retunes(harness, ros_node):
    """The middleware can lose a service's answer: the retunes must not wait for it forever.

    The stand-in shaper answers nothing until the request of the second move's estimate has
    been given up (a warning, after ``retune_timeout_s``); the policy then needs its two
    agreeing moves again, so the fourth move's estimate sends another, which is answered and
    taken.
    """
    from rcl_interfaces.msg import Log
    lines: list[str] = []
    ros_node.node.create_subscription(Log, '/rosout', lambda m: lines.append(m.msg), 1000)
    h = harness(answering=False, retune_timeout_s=GIVE_UP_S)

    def given_up() -> bool:
        return any('given up: no answer in' in line for line in lines)

    def between_moves_2_and_3(t_s: float) -> None:
        if t_s == 2 * PERIOD_S - 1.0:  # move 2's window is reported, move 3 not begun
            assert h.spin_until(lambda: len(h.estimates) >= 2, TIMEOUT_S)
            assert len(h.estimates) == 2 and h.estimates[1].retuned
            assert h.spin_until(given_up, TIMEOUT_S), lines
            h.answer()  # it answers the request given up too: that answer is dropped

    estimates = h.run(4, before=between_moves_2_and_3)
    assert h.answering, 'the hook never ran'
    assert [e.retuned for e in estimates] == [False, True, False, True]
    assert h.spin_until(lambda: any('retuned shaper_node' in line for line in lines), TIMEOUT_S)
    assert h.shaper_frequencies()[0] == pytest.approx(FORK_HZ, rel=1e-3)
    assert sum('given up' in line for line in lines) == 1
    assert sum('retuned shaper_node' in line for line in lines) == 1
    assert not any('refused' in line for line in lines), lines


def test_no_change_no_retune(harness):
    h = harness()
    estimates = h.run(3, fork_hz=DESIGN_HZ * 1.003)  # well inside ZV's 3 % half band
    assert all(e.accepted and not e.retuned for e in estimates)
    assert estimates[-1].retunes == 0
    assert h.shaper_frequencies() == [DESIGN_HZ]


BAD = {
    'nan samples': (lambda k, t, y: math.nan if 3.0 < t % PERIOD_S < 3.05 else y, None,
                    'non-finite sample'),
    'gap (dropped messages)': (lambda k, t, y: None if 3.0 < t % PERIOD_S < 3.5 else y, None,
                               'gap of'),
    'clipped': (lambda k, t, y: max(min(y, 0.01), -0.01), None, 'clipped signal'),
    'no free vibration': (lambda k, t, y: 1e-8 * y, None, 'no free vibration'),
    'pure noise': (lambda k, t, y: 1e-3 * math.sin(1e4 * k * k), None, 'noise'),
    'nan command': (None, lambda t, a: math.nan if 0.5 < t % PERIOD_S < 0.52 else a,
                    'non-finite command'),
}


@pytest.mark.parametrize('case', list(BAD))
def test_bad_input_is_named_counted_and_retunes_nothing(harness, case):
    signal, command, words = BAD[case]
    h = harness()
    estimates = h.run(2, **({'signal': signal} if signal else {}),
                      **({'command': command} if command else {}))
    assert len(estimates) == 2
    for e in estimates:
        assert not e.accepted and words in e.rejection, e.rejection
        assert '\n' not in e.rejection and len(e.rejection) < 300
        assert list(e.frequencies) == [] and math.isfinite(e.peak_to_peak)
    assert estimates[-1].rejected_windows == estimates[-1].windows == 2
    if 'nan' in case:
        assert estimates[-1].bad_samples > 0
    assert estimates[-1].retunes == 0
    assert h.shaper_frequencies() == [DESIGN_HZ]


def test_invalid_override_stops_the_node(ros_node):
    from flexlink_tools.errors import ToolConfigError
    with pytest.raises(ToolConfigError, match=r'^min_window_s'):
        IdentifierNode(context=ros_node.node.context, parameter_overrides=[
            Parameter('window_s', value=2.0), Parameter('min_window_s', value=3.0)])


@pytest.mark.long_running(50)  # its wall time on 2 cores [s]
def test_through_the_nodes_the_retune_brings_the_residual_back(tmp_path: Path, ros_domain):
    out = tmp_path / 'demo'
    done = subprocess.run([sys.executable, str(ROOT / 'scripts' / 'demo.py'), '-o', str(out),
                           '--auto-retune', '--real-time-factor', '3', '--in-process'],
                          capture_output=True, text=True, timeout=900, check=False)
    assert done.returncode == 0, done.stdout + done.stderr
    summary = json.loads((out / 'summary.json').read_text())
    rows, reference = summary['moves'], summary['reference_p2p_m']
    assert len(rows) == demo.MOVES
    before = [r for r in rows if r['payload_kg'] == 0.0]
    after = [r for r in rows if r['payload_kg'] > 0.0]
    assert len(before) == demo.CHANGE_AFTER_MOVE
    # the fork does not change: no parameter change, the shaper stays at the bare frequency
    assert not any(r['retuned'] for r in before)
    assert all(r['design_hz'] == pytest.approx(summary['bare_hz']) for r in before + after[:1])
    # the fixed shaper's residual grows on the loaded fork
    assert after[1]['residual_p2p_m'] > 5.0 * reference
    # back within 2x of a shaper tuned on the true frequency within 3 moves
    assert min(r['residual_p2p_m'] for r in after[:3]) <= 2.0 * reference
    assert after[2]['design_hz'] == pytest.approx(summary['loaded_hz'], rel=0.01)
    # one retune, no chatter afterwards
    assert sum(r['retuned'] for r in rows) == 1
    assert all(r['design_hz'] == after[-1]['design_hz'] for r in after[2:])
    assert all(c['held'] for c in summary['claims'])
    assert 'residual [mm]' in done.stdout


def test_without_a_shaper_node_the_retune_is_skipped_and_the_node_goes_on(harness):
    h = harness(shaper_node='no_such_shaper')
    estimates = h.run(3)
    assert all(e.accepted and not e.retuned for e in estimates)
    assert estimates[-1].retunes == 0 and estimates[-1].moves_used == 1


# (sec, nanosec) of the k-th input 10 ms apart: before the epoch, or past the last second an
# int32 sec holds (a nanosec field of 1 s or more there)
STAMPS_NO_TIME_HOLDS = {
    'before the epoch': lambda k: divmod(-100 * 10**9 + k * 10**7, 10**9),
    'after the last second': lambda k: (2**31 - 1, 10**9 + k * 10**7),
}


@pytest.mark.parametrize('case', list(STAMPS_NO_TIME_HOLDS))
def test_inputs_stamped_where_ros_time_cannot_be_are_dropped_and_counted(harness, case):
    """ROS time lies in [0, 2^31) s (rclpy and rclcpp refuse others), a stamp's fields need not.

    A window cut from such inputs could not be reported: they are bad inputs, counted, and the
    node goes on with the good moves after them.
    """
    from builtin_interfaces.msg import Time as TimeMsg
    from std_msgs.msg import Header

    h = harness()
    header = Header(stamp=TimeMsg(), frame_id='fork_base')
    n_bad = 0
    for k in range(3 * round(RATE_HZ)):  # a move and its decay
        header.stamp.sec, header.stamp.nanosec = STAMPS_NO_TIME_HOLDS[case](k)
        h.cmd.publish(AccelStamped(header=header, accel=_accel(1.0 if k < 50 else 0.0)))
        h.link.publish(LinkState(header=header, tip_deflection=decay(k / RATE_HZ)))
        n_bad += 2
        h.spin_sample(2)
    estimates = h.run(2)
    assert all(e.accepted for e in estimates), [e.rejection for e in estimates]
    assert estimates[-1].bad_samples == n_bad
    assert estimates[-1].windows == 2


UNUSABLE_STATUSES = {
    'no damping for two modes': dict(shaper_type='zv', design_frequencies=[1.0, 2.0],
                                     damping_ratios=[], vibration_tolerance=0.05),
    'non-finite design': dict(shaper_type='zv', design_frequencies=[math.inf],
                              damping_ratios=[2.0], vibration_tolerance=-1.0),
    'unknown type': dict(shaper_type='bogus', design_frequencies=[1.0], damping_ratios=[0.0],
                         vibration_tolerance=0.05),
    'more impulses than a shaper may have': dict(
        shaper_type='ei3', design_frequencies=[2.0] * 20_000, damping_ratios=[0.01],
        vibration_tolerance=0.05),
}


@pytest.mark.parametrize('case', list(UNUSABLE_STATUSES))
def test_a_status_the_policy_cannot_weigh_is_not_used(harness, case):
    """Anything may publish on shaper_status: a design no shaper can have weighs nothing."""
    h = harness()
    h.status.publish(ShaperStatus(enabled=True, **UNUSABLE_STATUSES[case]))
    assert h.spin_until(lambda: h.identifier._design is None, TIMEOUT_S)
    estimates = h.run(2)
    assert all(e.accepted and not e.retuned for e in estimates), [e.rejection for e in estimates]
    assert estimates[-1].retunes == 0
    assert h.shaper_frequencies() == [DESIGN_HZ]
