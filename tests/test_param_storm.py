"""shaper_node under a parameter storm: 100 mixed live changes per second, 1 kHz commands.

The installed node gets a 1 kHz command stream from this process while another process (its
own rclpy client, as a second ``ros2 param`` user would be) sends 100 parameter requests per
second: frequencies, shaper type, schedule on and off, bypass, damping, tolerance, rates, gap,
some atomically, some of them invalid. Nothing may be lost: every input answered at its own
stamp, every output finite, the node alive, its counters agreeing with what was sent.
"""

import json
import math
import os
import subprocess
import sys
import time

import pytest

NS_PER_S = 1_000_000_000
RATE_HZ = 1000.0  # the command stream [Hz]
STREAM_S = 6.0  # its length [s]
CHANGES_HZ = 100.0  # parameter requests per second [Hz]
STORM_S = 5.0  # the storm's length, inside the stream [s]
TIMEOUT_S = 60.0  # for discovery, and at most this long without progress [s]
MAX_WAIT_S = 600.0  # for the backlog of a loaded machine, in all [s]
READER_DEPTH = 10000  # the test's readers: only the node under test may lose [messages]

# The storm client: its own process and node. It waits for the node's parameter services,
# prints 'ready', sends its requests paced at CHANGES_HZ (catching up when late, as a busy
# client does), and prints a JSON summary: requests sent and answered, entries refused.
STORM = r'''
import json, random, sys, time
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import qos_profile_parameters

rate_hz, duration_s = float(sys.argv[1]), float(sys.argv[2])
rng = random.Random(7)

def change():
    """One request: (entries, atomically). Valid ones keep the shaper within max_delay_s."""
    kind = rng.randrange(12)
    if kind == 0:
        return [Parameter('frequencies_hz', value=[rng.uniform(1.0, 2.5)])], False
    if kind == 1:
        return [Parameter('shaper_type', value=rng.choice(['zv', 'zvd', 'ei', 'ei2', 'mzv',
                                                            'none']))], False
    if kind == 2:
        return [Parameter('schedule', value=rng.random() < 0.5)], False
    if kind == 3:
        return [Parameter('enabled', value=rng.random() < 0.7)], False
    if kind == 4:
        return [Parameter('damping_ratios', value=[rng.uniform(0.0, 0.05)])], False
    if kind == 5:
        return [Parameter('vibration_tolerance', value=rng.uniform(0.03, 0.1))], False
    if kind == 6:
        return [Parameter('schedule_velocity_trim', value=rng.random() < 0.5)], False
    if kind == 7:
        return [Parameter('output_rate_hz', value=rng.choice([50.0, 100.0, 200.0])),
                Parameter('status_rate_hz', value=rng.choice([1.0, 5.0]))], False
    if kind == 8:
        return [Parameter('max_interp_gap_s', value=rng.uniform(0.02, 0.1)),
                Parameter('time_base_reset_count', value=rng.randrange(5, 20))], False
    if kind == 9:  # two modes, fixed: atomically (refused while the schedule is on)
        return [Parameter('schedule', value=False),
                Parameter('frequencies_hz', value=[rng.uniform(1.0, 2.0), rng.uniform(3, 9)]),
                Parameter('shaper_type', value=rng.choice(['zv', 'ei']))], True
    if kind == 10:  # back to one mode on the schedule, atomically
        return [Parameter('frequencies_hz', value=[1.46]), Parameter('schedule', value=True),
                Parameter('damping_ratios', value=[0.0])], True
    return [Parameter('vibration_tolerance', value=1.5)], False  # refused: out of range

rclpy.init()
node = rclpy.create_node('storm_client')
executor = SingleThreadedExecutor()
executor.add_node(node)
# the parameter services' own depth (1000): responses that come in a burst all wait here
client = AsyncParameterClient(node, 'shaper_node', qos_profile=qos_profile_parameters)
deadline = time.monotonic() + 60.0
while not client.services_are_ready() and time.monotonic() < deadline:
    executor.spin_once(timeout_sec=0.05)
print('ready', flush=True)
futures = []
n = int(rate_hz * duration_s)
start = due = time.monotonic()
for _ in range(n):
    entries, atomically = change()
    futures.append((client.set_parameters_atomically(entries) if atomically
                    else client.set_parameters(entries), atomically, len(entries)))
    due += 1.0 / rate_hz
    while (left := due - time.monotonic()) > 0.0:
        executor.spin_once(timeout_sec=left)
    executor.spin_once(timeout_sec=0.0)
end = time.monotonic() + 60.0
while not all(f.done() for f, _, _ in futures) and time.monotonic() < end:
    executor.spin_once(timeout_sec=0.05)
refused = answered = 0
for future, atomically, size in futures:
    if not future.done():
        continue
    answered += 1
    result = future.result()
    results = [result.result] if atomically else result.results
    refused += sum(not r.successful for r in results)
print(json.dumps({'sent': n, 'answered': answered, 'refused': refused,
                  'span_s': round(time.monotonic() - start, 3)}), flush=True)
node.destroy_node()
rclpy.try_shutdown()
'''


class StormLink:
    """The test's side: a 1 kHz publisher and readers of the shaped output and the status.

    Spun by the EventsExecutor so that the test process, not only the node, keeps up.
    """

    def __init__(self, ctx, proc) -> None:
        import rclpy
        from flexlink_msgs.msg import ShaperStatus
        from geometry_msgs.msg import AccelStamped
        from rclpy.experimental import EventsExecutor

        self.proc = proc
        self.node = rclpy.create_node('storm_link', context=ctx)
        self.executor = EventsExecutor(context=ctx)
        self.executor.add_node(self.node)
        self.shaped: list[tuple[int, tuple[float, ...]]] = []
        self.status: list = []
        self.sent: list[int] = []  # the stamps published [ns]
        self.node.create_subscription(AccelStamped, 'cmd_accel', self._on_shaped, READER_DEPTH)
        self.node.create_subscription(ShaperStatus, 'shaper_status', self.status.append, 100)
        self.pub = self.node.create_publisher(AccelStamped, 'cmd_accel_raw', READER_DEPTH)
        self.msg = AccelStamped()
        self.wait_for(lambda: self.pub.get_subscription_count() > 0 and bool(self.status))

    def _on_shaped(self, msg) -> None:
        a = msg.accel
        self.shaped.append((msg.header.stamp.sec * NS_PER_S + msg.header.stamp.nanosec,
                            (a.linear.x, a.linear.y, a.linear.z,
                             a.angular.x, a.angular.y, a.angular.z)))

    def spin(self, timeout_s: float) -> None:
        self.executor.spin_once(timeout_sec=timeout_s)

    def wait_for(self, condition, timeout_s: float = TIMEOUT_S) -> None:
        """Spin until `condition()`; fail after `timeout_s` [s] without a new output or status.

        A loaded machine may take the node minutes to work off the backlog; it fails only when
        it stops making progress, or after MAX_WAIT_S in all.
        """
        start = seen_at = time.monotonic()
        seen = self._progress()
        while not condition():
            now = time.monotonic()
            if (progress := self._progress()) != seen:
                seen, seen_at = progress, now
            assert now < seen_at + timeout_s and now < start + MAX_WAIT_S, self.report()
            self.spin(0.05)

    def _progress(self) -> tuple[int, int]:
        """Outputs received, and inputs the node has accepted by its newest status."""
        return len(self.shaped), self.status[-1].accepted_inputs if self.status else -1

    def stream(self, duration_s: float) -> list[int]:
        """Publish a 6-channel sawtooth at RATE_HZ of wall time, stamped now; the stamps [ns]."""
        msg, clock = self.msg, self.node.get_clock()
        lin, ang = msg.accel.linear, msg.accel.angular
        stamps = self.sent
        due = time.monotonic()
        for k in range(int(RATE_HZ * duration_s)):
            stamp_ns = max(clock.now().nanoseconds, stamps[-1] + 1 if stamps else 0)
            stamps.append(stamp_ns)
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, NS_PER_S)
            x = 0.05 * (k % 200)  # a sawtooth up to 10 m/s^2, on the schedule's table
            lin.x, lin.y, lin.z, ang.x, ang.y, ang.z = x, -0.5 * x, 0.1 * x, 0.0, 0.2, -x
            self.pub.publish(msg)
            due += 1.0 / RATE_HZ
            while (left := due - time.monotonic()) > 0.0:
                self.spin(left)
        return stamps

    def report(self) -> str:
        """What the test saw, for a failure message."""
        last = self.status[-1] if self.status else None
        counters = (f'accepted {last.accepted_inputs}, rejected {last.rejected_inputs}, lost '
                    f'{last.lost_inputs}, refused changes {last.rejected_parameter_changes}, '
                    f'last rejection: {last.last_rejection}'
                    if last else 'no status')
        answered = {s for s, _ in self.shaped}
        missing = [k for k, stamp in enumerate(self.sent) if stamp not in answered]
        unanswered = (f'{len(missing)} of {len(self.sent)} inputs unanswered (numbers '
                      f'{missing[0]} to {missing[-1]})' if missing else 'every input answered')
        return (f'{len(self.shaped)} outputs, {unanswered}; node status: {counters}; node '
                f'running: {self.proc.popen.poll() is None}\n{self.proc.log()[-2000:]}')

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()


@pytest.fixture
def storm_link(start_executable, ros_context):
    # The stream is stamped with the wall clock at publication; a loaded machine may take
    # the node more than the default 1 s behind it while the backlog is worked off. And the
    # queue holds the whole stream: on one core shared by two test workers the node took
    # fewer than 1000 inputs/s, and 994 inputs of the middle of the stream never reached it
    # while no lost event came (Fast DDS's keep-last queue full at the default 4000): the
    # queue's limit, not the storm's.
    proc = start_executable('flexlink_shaper', 'shaper_node', '--ros-args',
                            '-p', 'stamp_tolerance_s:=30.0',
                            '-p', f'qos_depth:={round(RATE_HZ * STREAM_S)}')
    link = StormLink(ros_context, proc)
    try:
        yield link
    finally:
        link.close()


@pytest.mark.long_running(14)  # its wall time on 2 cores [s]
def test_a_storm_of_live_changes_loses_no_command(storm_link) -> None:
    link = storm_link
    storm = subprocess.Popen([sys.executable, '-c', STORM, str(CHANGES_HZ), str(STORM_S)],
                             stdout=subprocess.PIPE, text=True, env=dict(os.environ),
                             start_new_session=True)
    try:
        assert storm.stdout is not None
        assert storm.stdout.readline().strip() == 'ready', 'the storm client never started'
        stamps = link.stream(STREAM_S)
        wanted = set(stamps)
        link.wait_for(lambda: link.shaped and link.shaped[-1][0] >= stamps[-1])
        link.wait_for(lambda: wanted <= {s for s, _ in link.shaped})
        out, _ = storm.communicate(timeout=TIMEOUT_S)
    finally:
        if storm.poll() is None:
            storm.kill()
            storm.wait()
    summary = json.loads(out.strip().splitlines()[-1])
    stranded = [line for line in link.proc.log().splitlines() if 'by the periodic look' in line]
    print(f'storm: {summary}; inputs {len(stamps)}, outputs {len(link.shaped)}; '
          f'{stranded[-1:] or "no input taken by the periodic look"}')
    assert summary['answered'] == summary['sent'] == int(CHANGES_HZ * STORM_S)
    assert 0 < summary['refused'] < summary['sent']  # the invalid ones, the valid ones went in
    # every output finite; every input answered once, at its stamp, in order
    assert all(math.isfinite(v) for _, values in link.shaped for v in values)
    answers = [s for s, _ in link.shaped if s in wanted]
    assert answers == stamps
    # the node's own counters: every input accepted, none rejected or lost, every refusal
    # of the storm counted
    n = len(stamps)
    link.wait_for(lambda: link.status[-1].accepted_inputs == n
                  and link.status[-1].rejected_parameter_changes == summary['refused'])
    last = link.status[-1]
    assert (last.rejected_inputs, last.far_stamped_inputs, last.lost_inputs) == (0, 0, 0)
    assert link.proc.popen.poll() is None
    assert link.proc.stop() == 0, link.proc.log()
