"""The recorder executable: complete bags that other readers open without ROS, SIGKILL recovery."""

import copy
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from flexlink_tools.bag_reader import accel_arrays, link_state_arrays, read_bag
from flexlink_tools.bag_recover import stream_counts
from flexlink_tools.errors import BagError

from tests.cli_runner import run_script

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = ROOT / 'scripts'
TIMEOUT_S = 30.0
NS = '/rec'
RATE_HZ = 500.0  # per topic
PUBLISHER_DEPTH = 10000  # the test's writers keep 20 s at RATE_HZ [messages]
# What a reader without ROS sees: run by the venv's python in isolated mode (-I: no
# PYTHONPATH, so no workspace), with no AMENT_PREFIX_PATH, and rclpy, the ament index and
# flexlink_msgs made unimportable. Types come from the bag's embedded definitions only.
NO_ROS_READER = r"""
import importlib.util, json, os, sys
assert 'AMENT_PREFIX_PATH' not in os.environ
assert importlib.util.find_spec('flexlink_msgs') is None, 'flexlink_msgs is importable'
for name in ('rclpy', 'ament_index_python', 'flexlink_msgs', 'flexlink_tools'):
    sys.modules[name] = None
from pathlib import Path
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

bag = Path(sys.argv[1])
out = {'rosbags': {}, 'mcap': {}}
with AnyReader([bag]) as reader:
    for conn, _, data in reader.messages():
        msg = reader.deserialize(data, conn.msgtype)
        value = msg.tip_deflection if hasattr(msg, 'tip_deflection') else msg.accel.linear.x
        out['rosbags'].setdefault(conn.topic, [conn.msgtype, []])[1].append(value)
with open(next(bag.glob('*.mcap')), 'rb') as f:
    for schema, channel, _, msg in make_reader(
            f, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
        value = msg.tip_deflection if hasattr(msg, 'tip_deflection') else msg.accel.linear.x
        out['mcap'].setdefault(channel.topic, [schema.name, []])[1].append(value)
print(json.dumps(out))
"""


class Publishers:
    """LinkState (reliable, as sim_node) and AccelStamped (a command) in NS.

    Both keep PUBLISHER_DEPTH messages for the recorder (sim_node's pipelines set such a depth
    through its QoS overrides): with the nodes' default of 100, a recorder starved for 0.2 s
    on a loaded machine would see the writer overwrite what it had not acknowledged, and
    this file tests the recorder, not that middleware limit.
    """

    def __init__(self, ros_node) -> None:
        from flexlink_common import ros_qos
        from flexlink_msgs.msg import LinkState
        from geometry_msgs.msg import AccelStamped

        self.ros_node = ros_node
        node = ros_node.node
        state_qos = copy.copy(ros_qos.STATE_QOS)
        state_qos.depth = PUBLISHER_DEPTH
        self.link = node.create_publisher(LinkState, f'{NS}/link_state', state_qos)
        self.accel = node.create_publisher(AccelStamped, f'{NS}/cmd_accel',
                                           ros_qos.command_qos(PUBLISHER_DEPTH))
        self.sent = 0

    def wait_for_recorder(self, proc) -> None:
        assert self.ros_node.spin_until(
            lambda: self.link.get_subscription_count() > 0
            and self.accel.get_subscription_count() > 0, TIMEOUT_S), proc.log()

    def wait_delivered(self, proc) -> None:
        """Wait until the recorder has acknowledged every message sent (its queues hold them)."""
        from rclpy.duration import Duration

        for pub in (self.link, self.accel):
            assert pub.wait_for_all_acked(Duration(seconds=TIMEOUT_S)), proc.log()

    def send(self, count: int) -> None:
        """Publish ``count`` pairs at RATE_HZ; message k carries k (tip deflection, accel)."""
        from flexlink_msgs.msg import LinkState
        from geometry_msgs.msg import AccelStamped

        start_s = time.monotonic()
        for i in range(count):
            k = self.sent
            state = LinkState(tip_deflection=float(k), natural_frequencies=[1.0, 6.0])
            state.header.stamp.sec, state.header.stamp.nanosec = 1, k
            command = AccelStamped()
            command.accel.linear.x = float(k)
            self.link.publish(state)
            self.accel.publish(command)
            self.sent += 1
            time.sleep(max(0.0, start_s + (i + 1) / RATE_HZ - time.monotonic()))


def start_recorder(start_executable, bag, *params: str):
    return start_executable('flexlink_tools', 'recorder', '-r', f'__ns:={NS}',
                            '-p', f'output_dir:={bag}', '-p', 'topics:=link_state cmd_accel',
                            *params)


def wait_streamed(ros_node, bag, count: int, proc) -> None:
    """Wait until the recording holds ``count`` messages on each topic (flushed to disk)."""
    def done() -> bool:
        counts = stream_counts(bag)
        return len(counts) == 2 and min(counts.values()) >= count
    assert ros_node.spin_until(done, TIMEOUT_S), f'{stream_counts(bag)}\n{proc.log()}'


def no_ros_read(bag) -> dict:
    env = {'PATH': os.environ['PATH'], 'HOME': os.environ.get('HOME', '/tmp')}
    out = subprocess.run([sys.executable, '-I', '-c', NO_ROS_READER, str(bag)], env=env,
                         capture_output=True, text=True, check=False, timeout=TIMEOUT_S)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


class RecordCli:
    """``scripts/record.py`` in its own session, as a user's terminal runs it."""

    def __init__(self, tmp_path, *args: str) -> None:
        self.log_path = tmp_path / 'record-cli.log'
        with self.log_path.open('wb') as log:
            self.popen = subprocess.Popen([sys.executable, str(SCRIPTS / 'record.py'), *args],
                                          stdout=log, stderr=subprocess.STDOUT,
                                          start_new_session=True, env=dict(os.environ))

    def log(self) -> str:
        return self.log_path.read_text(errors='replace')

    def interrupt(self) -> int:
        """Ctrl-C: SIGINT to the CLI's group only; the CLI forwards it to the recorder's."""
        os.killpg(self.popen.pid, signal.SIGINT)
        try:
            return self.popen.wait(TIMEOUT_S)
        except subprocess.TimeoutExpired:
            os.killpg(self.popen.pid, signal.SIGKILL)
            raise


def test_recorded_bag_reads_back_without_ros(tmp_path, ros_node) -> None:
    bag = tmp_path / 'run'
    cli = RecordCli(tmp_path, '-o', str(bag), '--namespace', NS,
                    '--topics', 'link_state', 'cmd_accel')
    try:
        pubs = Publishers(ros_node)
        pubs.wait_for_recorder(cli)
        n = 400
        pubs.send(n)
        # Every message in the recorder's queues; some may still wait there untaken (rclpy's
        # EventsExecutor can leave a stream's last ones): the recorder writes them on close.
        pubs.wait_delivered(cli)
    finally:
        status = cli.interrupt()
    assert status == 0, cli.log()
    assert 'closed' in cli.log()

    run = read_bag(bag)
    assert set(run) == {f'{NS}/link_state', f'{NS}/cmd_accel'}
    link = link_state_arrays(run[f'{NS}/link_state'])
    assert link['tip_deflection_m'].tolist() == [float(k) for k in range(n)]  # none lost
    assert accel_arrays(run[f'{NS}/cmd_accel'])['accel_mps2'][:, 0].tolist() == list(range(n))
    log_s = run[f'{NS}/link_state'].log_time_s
    assert (log_s[1:] >= log_s[:-1]).all()
    assert abs(log_s[0] - time.time()) < 120.0  # receive time on the (wall) node clock

    seen = no_ros_read(bag)
    for reader in ('rosbags', 'mcap'):
        assert seen[reader][f'{NS}/link_state'] == ['flexlink_msgs/msg/LinkState',
                                                   [float(k) for k in range(n)]], reader
        assert seen[reader][f'{NS}/cmd_accel'] == ['geometry_msgs/msg/AccelStamped',
                                                  [float(k) for k in range(n)]], reader


def test_a_bag_folder_of_any_name_is_recorded(tmp_path, ros_node) -> None:
    """The CLI passes the folder as a parameter override, which rcl reads as YAML.

    Unquoted, a name like this one was a YAML mapping and the recorder died at start with
    rcl's traceback; ``123`` or ``true`` would have been a number or a bool.
    """
    bag = tmp_path / "run: 1 {a} it's"
    cli = RecordCli(tmp_path, '-o', str(bag), '--namespace', NS, '--topics', 'link_state',
                    'cmd_accel')
    try:
        pubs = Publishers(ros_node)
        pubs.wait_for_recorder(cli)
        pubs.send(10)
        pubs.wait_delivered(cli)
    finally:
        status = cli.interrupt()
    assert status == 0, cli.log()
    link = link_state_arrays(read_bag(bag)[f'{NS}/link_state'])
    assert link['tip_deflection_m'].tolist() == [float(k) for k in range(10)]


def test_a_topic_name_rcl_refuses_ends_the_start_in_one_line(tmp_path, ros_domain) -> None:
    from ament_index_python.packages import get_package_prefix

    exe = Path(get_package_prefix('flexlink_tools')) / 'lib' / 'flexlink_tools' / 'recorder'
    bag = tmp_path / 'never'
    done = subprocess.run([str(exe), '--ros-args', '-p', f"output_dir:='{bag}'",
                           '-p', "topics:='link_state bad!'"], capture_output=True, text=True,
                          timeout=TIMEOUT_S, check=False)
    assert done.returncode == 1, done.stderr
    assert 'Traceback' not in done.stderr, done.stderr
    assert re.search(r"\[FATAL\] .*topics: 'bad!' is not a topic name \(failed to resolve name: "
                     r'topic name must not contain', done.stderr.strip().splitlines()[-1])
    assert not bag.exists()


def test_sigkilled_recording_is_recovered(tmp_path, start_executable, ros_node) -> None:
    bag = tmp_path / 'killed'
    proc = start_recorder(start_executable, bag, '-p', 'flush_period_s:=0.5')
    pubs = Publishers(ros_node)
    pubs.wait_for_recorder(proc)
    first = round(2.0 * RATE_HZ)
    pubs.send(first)
    # every message of the first 2 s reaches the disk while the recorder runs: the periodic
    # flush, not the close, puts it there
    wait_streamed(ros_node, bag, first, proc)
    pubs.send(round(0.6 * RATE_HZ))
    on_disk = stream_counts(bag)  # what a SIGKILL now may not take away
    proc.signal(signal.SIGKILL)
    proc.popen.wait(TIMEOUT_S)
    sent = pubs.sent
    assert not (bag / 'metadata.yaml').exists()

    done = run_script('record.py', '--recover', str(bag))
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith('recovered ')
    recovered = read_bag(tmp_path / 'killed-recovered')
    for topic in (f'{NS}/link_state', f'{NS}/cmd_accel'):
        kept = len(recovered[topic])
        print(f'{topic}: sent {sent}, on disk before the kill {on_disk[topic]}, recovered '
              f'{kept}, lost {(sent - kept) / RATE_HZ:.3f} s')
        assert first <= on_disk[topic] <= kept <= sent, topic
    values = link_state_arrays(recovered[f'{NS}/link_state'])['tip_deflection_m']
    assert values.tolist() == [float(k) for k in range(len(values))]  # a prefix, no gaps


@pytest.mark.parametrize(('params', 'error'), [
    ((), 'exists already'),
    (('-p', 'flush_period_s:=5.0'), 'flush_period_s'),
])
def test_bad_parameters_stop_the_recorder(tmp_path, start_executable, params, error) -> None:
    bag = tmp_path / 'taken'
    bag.mkdir()
    (bag / 'mine.txt').write_text('keep')
    proc = start_recorder(start_executable, bag, *params)
    assert proc.popen.wait(TIMEOUT_S) != 0
    assert error in proc.log()
    assert [p.name for p in bag.iterdir()] == ['mine.txt']


def test_cli_bad_input_is_one_line(tmp_path) -> None:
    taken = tmp_path / 'taken'
    taken.mkdir()
    empty = tmp_path / 'empty'
    empty.mkdir()
    (empty / 'empty.mcap').write_bytes(b'')
    cases = [
        ('record.py', ('-o', str(taken)), 'exists already'),
        ('record.py', ('--recover', str(tmp_path / 'nothing')), 'no such bag'),
        ('bag_recover.py', (str(tmp_path / 'nothing'),), 'no such bag'),
        ('bag_recover.py', (str(empty),), 'is empty'),
        ('bag_recover.py', (str(taken),), 'no .mcap file'),
    ]
    for script, args, text in cases:
        done = run_script(script, *args)
        assert done.returncode != 0, (script, args)
        assert 'Traceback' not in done.stderr
        lines = done.stderr.strip().splitlines()
        assert len(lines) == 1 and text in lines[0], (script, args, done.stderr)
    assert not list(taken.iterdir())
    assert not (tmp_path / 'empty-recovered').exists()


def record_on_sim_time(tmp_path, start_executable, ros_node, ns: str, count: int,
                       *sim_params: str):
    """Record ``count`` link_state messages of sim_node, the time source, on its /clock."""
    bag = tmp_path / ns.strip('/')
    rec = start_executable('flexlink_tools', 'recorder', '-r', f'__ns:={ns}',
                           '-p', f'output_dir:={bag}', '-p', 'topics:=link_state',
                           '-p', 'use_sim_time:=true')
    sim = start_executable('flexlink_sim', 'sim_node', '-r', f'__ns:={ns}',
                           '-p', 'publish_clock:=true', *sim_params)

    def enough() -> bool:
        try:
            return stream_counts(bag).get(f'{ns}/link_state', 0) >= count
        except BagError:
            return False
    assert ros_node.spin_until(enough, TIMEOUT_S), rec.log() + sim.log()
    sim.stop()
    assert rec.stop() == 0, rec.log()
    return read_bag(bag)[f'{ns}/link_state']


def test_use_sim_time_logs_on_the_simulated_clock(tmp_path, start_executable, ros_node) -> None:
    # sim_node as the time source, 5x faster than the wall clock; /clock starts at 1 s.
    states = record_on_sim_time(tmp_path, start_executable, ros_node, '/simrec', 500,
                                '-p', 'real_time_factor:=5.0')
    assert states.log_time_s.max() < 1e6  # simulated seconds, not the wall clock's epoch
    behind_s = states.log_time_s - states.stamp_s  # receive time on /clock minus the stamp
    assert np.all(behind_s > -0.1) and np.median(behind_s) < 0.5, behind_s


def test_sim_time_log_times_are_not_a_staircase(tmp_path, start_executable, ros_node) -> None:
    """A 500 Hz topic on a 50 Hz /clock: log times advance between the ticks."""
    clock_hz = 50.0
    states = record_on_sim_time(tmp_path, start_executable, ros_node, '/smooth', 1500,
                                '-p', f'clock_rate_hz:={clock_hz}')
    log_s, stamp_s = states.log_time_s[200:], states.stamp_s[200:]  # past the start-up
    assert np.all(np.diff(log_s) >= 0)
    # The node's clock alone repeats each /clock reading for ~10 messages (90 % repeats).
    repeats = np.mean(np.diff(log_s) == 0)
    assert repeats < 0.2, repeats
    # sim_node publishes link_state in bursts of wall-clock ticks, so log minus stamp varies
    # with its bursts, not with the /clock ticks; it stays within a tick or so of the clock.
    behind_s = log_s - stamp_s
    print(f'repeated log times {repeats:.3f}, log - stamp median '
          f'{1e3 * np.median(behind_s):.2f} ms, p1 {1e3 * np.percentile(behind_s, 1):.2f} ms, '
          f'p99 {1e3 * np.percentile(behind_s, 99):.2f} ms')
    assert np.percentile(behind_s, 1) > -0.5 / clock_hz, behind_s.min()
    assert np.median(behind_s) < 1.0 / clock_hz, np.median(behind_s)


def test_lost_messages_are_counted(tmp_path, start_executable, ros_node) -> None:
    """A best-effort burst of large messages the middleware drops: the loss is reported."""
    from flexlink_msgs.msg import LinkState
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    bag = tmp_path / 'lossy'
    proc = start_recorder(start_executable, bag)
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
    pub = ros_node.node.create_publisher(LinkState, f'{NS}/link_state', qos)
    assert ros_node.spin_until(lambda: pub.get_subscription_count() > 0, TIMEOUT_S), proc.log()
    big = LinkState(natural_frequencies=[1.0] * 4000)  # 32 kB: fragments, overflows buffers
    sent = 0
    for _ in range(3):  # bursts: Fast DDS reports the gaps it sees between them
        for _ in range(2000):
            pub.publish(big)
            sent += 1
        ros_node.spin_until(lambda: False, 0.3)
    assert ros_node.spin_until(lambda: sum(stream_counts(bag).values()) > 0, TIMEOUT_S)
    # its stop takes in and writes the queued burst (32 kB each), after the hand-over
    assert proc.stop(TIMEOUT_S) == 0, proc.log()
    summary = [line for line in proc.log().splitlines() if 'closed' in line][-1]
    match = re.search(r'\((\d+) lost before reaching the recorder: (\S+) (\d+)\)', summary)
    assert match, summary
    lost = int(match.group(1))
    assert match.group(2) == f'{NS}/link_state' and int(match.group(3)) == lost
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['custom_data']['messages_lost'] == str(lost)
    assert json.loads(info['custom_data']['messages_lost_by_topic']) == {
        f'{NS}/link_state': lost}
    recorded = info['message_count']
    print(f'sent {sent}, recorded {recorded}, reported lost {lost}')
    assert 0 < lost and recorded + lost <= sent


def recorder_pid(cli_pid: int, timeout_s: float = TIMEOUT_S) -> int:
    """The recorder started by the record CLI: its child running with ``--ros-args``.

    The CLI has other, short-lived children before it (the environment probe of
    scripts/flexlink), which must not be taken for the recorder.
    """
    deadline = time.monotonic() + timeout_s
    path = Path(f'/proc/{cli_pid}/task/{cli_pid}/children')
    while time.monotonic() < deadline:
        for child in path.read_text().split():
            try:
                argv = Path(f'/proc/{child}/cmdline').read_bytes().split(b'\0')
            except FileNotFoundError:
                continue
            if b'--ros-args' in argv:
                return int(child)
        time.sleep(0.05)
    msg = f'record CLI {cli_pid} started no recorder in {timeout_s} s'
    raise AssertionError(msg)


def gone(pid: int) -> bool:
    """True once ``pid`` has exited (a zombie waiting for its new parent counts as gone)."""
    try:
        status = Path(f'/proc/{pid}/status').read_text()
    except FileNotFoundError:
        return True
    return '\nState:\tZ' in status


@pytest.mark.parametrize('signum', [signal.SIGKILL, signal.SIGHUP])
def test_the_recorder_dies_with_its_wrapper(tmp_path, ros_node, signum) -> None:
    bag = tmp_path / 'orphan'
    cli = RecordCli(tmp_path, '-o', str(bag), '--namespace', NS,
                    '--topics', 'link_state', 'cmd_accel')
    child = recorder_pid(cli.popen.pid)
    try:
        pubs = Publishers(ros_node)
        pubs.wait_for_recorder(cli)
        pubs.send(200)
        wait_streamed(ros_node, bag, 200, cli)
        os.kill(cli.popen.pid, signum)  # the wrapper alone: the recorder is in its own session
        cli.popen.wait(TIMEOUT_S)
        assert ros_node.spin_until(lambda: gone(child), TIMEOUT_S), cli.log()
    finally:
        if not gone(child):
            os.kill(child, signal.SIGKILL)
    # The recorder got SIGINT (from the kernel, or forwarded): a complete bag, nothing lost.
    try:
        run = read_bag(bag)
    except BagError as err:
        msg = f'{err}\n{cli.log()}'
        raise AssertionError(msg) from None
    link = link_state_arrays(run[f'{NS}/link_state'])
    assert link['tip_deflection_m'].tolist() == [float(k) for k in range(200)], cli.log()


def test_analyze_and_bag_recover_agree_on_a_corrupt_metadata_yaml(tmp_path) -> None:
    from flexlink_tools import bag_types
    from flexlink_tools.bag_writer import BagWriter, qos_dict

    bag = tmp_path / 'meta'
    writer = BagWriter(bag)
    channel = writer.add_topic(f'{NS}/cmd_accel', bag_types.type_info('geometry_msgs/msg/'
                                                                      'AccelStamped'),
                               [qos_dict()])
    store = bag_types.typestore()
    for k in range(50):
        msg = bag_types.new_message('geometry_msgs/msg/AccelStamped',
                                    accel={'linear': {'x': float(k)}})
        writer.write(channel, 10**9 + k, bytes(store.serialize_cdr(
            msg, 'geometry_msgs/msg/AccelStamped')))
    writer.close()
    (bag / 'metadata.yaml').write_text('rosbag2_bagfile_information: {version: 9}\n')

    analyzed = run_script('analyze.py', str(bag))
    assert analyzed.returncode != 0 and 'Traceback' not in analyzed.stderr
    line = analyzed.stderr.strip()
    assert '\n' not in line and 'corrupt metadata.yaml' in line, line
    assert f'run scripts/flexlink bag-recover {bag}' in line
    problem = line.split(f'{bag}: ', 1)[1].split('; run ')[0]

    repaired = run_script('bag_recover.py', str(bag), '--in-place')
    assert repaired.returncode == 0, repaired.stderr
    assert f'(was: {problem})' in repaired.stdout
    values = accel_arrays(read_bag(bag)[f'{NS}/cmd_accel'])['accel_mps2'][:, 0]
    assert values.tolist() == [float(k) for k in range(50)]  # nothing lost
    again = run_script('bag_recover.py', str(bag))
    assert again.returncode != 0 and 'nothing to do' in again.stderr
    analyzed = run_script('analyze.py', str(bag))  # now a bag error of content, not of files
    assert 'needs a raw command with messages (cmd_accel_raw' in analyzed.stderr, \
        analyzed.stderr


def test_closing_writes_what_the_executor_left_in_the_queue(tmp_path, ros_context) -> None:
    """Messages delivered but not taken yet when the recorder closes go into the bag.

    rclpy's EventsExecutor can leave the last messages of a stream in a subscription's queue;
    SIGINT can come before any executor takes them. Here no executor spins the recorder
    after it subscribed: the bag must still hold every message the middleware delivered.
    """
    import rclpy
    from flexlink_common import ros_qos
    from flexlink_msgs.msg import LinkState
    from flexlink_tools.recorder_node import Recorder
    from rclpy.duration import Duration
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    bag = tmp_path / 'queued'
    recorder = Recorder(context=ros_context, namespace=NS, parameter_overrides=[
        Parameter('output_dir', value=str(bag)), Parameter('topics', value='link_state')])
    peer = rclpy.create_node('queued_peer', namespace=NS, context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    try:
        pub = peer.create_publisher(LinkState, 'link_state', ros_qos.STATE_QOS)
        executor.add_node(recorder)
        deadline = time.monotonic() + TIMEOUT_S
        while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)  # its discovery timer subscribes
        assert pub.get_subscription_count() == 1, 'the recorder did not subscribe'
        executor.remove_node(recorder)  # from here on nothing takes from its queue
        n = 50
        for k in range(n):
            pub.publish(LinkState(tip_deflection=float(k)))
        assert pub.wait_for_all_acked(Duration(seconds=TIMEOUT_S))  # all in its queue
        recorder.close()
    finally:
        executor.shutdown()
        peer.destroy_node()
        recorder.destroy_node()
    link = link_state_arrays(read_bag(bag)[f'{NS}/link_state'])
    assert link['tip_deflection_m'].tolist() == [float(k) for k in range(n)]


def test_log_times_follow_use_sim_time_switched_while_recording(tmp_path, ros_context) -> None:
    """use_sim_time set and unset while recording: log times go over to /clock and back."""
    import rclpy
    from builtin_interfaces.msg import Time
    from flexlink_common import ros_qos
    from flexlink_msgs.msg import LinkState
    from flexlink_tools.recorder_node import Recorder
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rosgraph_msgs.msg import Clock

    bag = tmp_path / 'switched'
    recorder = Recorder(context=ros_context, namespace=NS, parameter_overrides=[
        Parameter('output_dir', value=str(bag)), Parameter('topics', value='link_state')])
    peer = rclpy.create_node('switch_peer', namespace=NS, context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    sim_s = 1000  # the /clock reading [s]

    def spin_until(done) -> bool:
        deadline = time.monotonic() + TIMEOUT_S
        while not done() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        return bool(done())

    def record(k: int) -> None:  # one message, then until it is flushed to the bag
        pub.publish(LinkState(tip_deflection=float(k)))
        assert spin_until(lambda: sum(stream_counts(bag).values()) == k + 1), k

    try:
        pub = peer.create_publisher(LinkState, 'link_state', ros_qos.STATE_QOS)
        clock_pub = peer.create_publisher(Clock, '/clock', 10)
        executor.add_node(recorder)
        assert spin_until(lambda: pub.get_subscription_count() == 1), 'not subscribed'
        record(0)  # on system time
        recorder.set_parameters([Parameter('use_sim_time', value=True)])

        def on_clock() -> bool:
            clock_pub.publish(Clock(clock=Time(sec=sim_s)))
            return recorder.get_clock().now().nanoseconds == sim_s * 1_000_000_000
        assert spin_until(on_clock), 'the recorder did not take /clock'
        record(1)  # on /clock
        recorder.set_parameters([Parameter('use_sim_time', value=False)])
        record(2)  # on system time again
        recorder.close()
    finally:
        executor.shutdown()
        peer.destroy_node()
        recorder.destroy_node()
    series = read_bag(bag)[f'{NS}/link_state']
    log_s = dict(zip(link_state_arrays(series)['tip_deflection_m'].tolist(),
                     series.log_time_s.tolist(), strict=True))
    wall_s = time.time()
    assert abs(log_s[0.0] - wall_s) < 2 * TIMEOUT_S, log_s
    assert log_s[1.0] == sim_s, log_s  # the one /clock reading: nothing to extrapolate from
    assert abs(log_s[2.0] - wall_s) < 2 * TIMEOUT_S, log_s


# A reader of /parameter_events that says so for each event of the recorder's; SIGSTOPped,
# it acknowledges nothing, and holds the recorder's hand-over for its whole bound.
EVENTS_READER = r"""
import sys
import rclpy
from rcl_interfaces.msg import ParameterEvent
from rclpy.qos import QoSProfile, ReliabilityPolicy

rclpy.init()
node = rclpy.create_node('events_reader')
node.create_subscription(
    ParameterEvent, '/parameter_events',
    lambda e: e.node == sys.argv[1] and print('event', flush=True),
    QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
rclpy.spin(node)
"""


def test_the_bag_is_complete_before_the_stop_hands_over(tmp_path, start_executable,
                                                         ros_node) -> None:
    """A kill during the hand-over (a reader that does not acknowledge) loses nothing."""
    import select

    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    bag = tmp_path / 'handed'
    proc = start_recorder(start_executable, bag)
    pubs = Publishers(ros_node)
    pubs.wait_for_recorder(proc)
    n = 200
    pubs.send(n)
    pubs.wait_delivered(proc)
    reader = subprocess.Popen([sys.executable, '-c', EVENTS_READER, f'{NS}/recorder'],
                              stdout=subprocess.PIPE, text=True)
    try:
        client = AsyncParameterClient(ros_node.node, f'{NS}/recorder')
        assert client.wait_for_services(TIMEOUT_S), proc.log()
        assert reader.stdout is not None

        def set_parameter() -> None:  # a change the recorder publishes an event of
            future = client.set_parameters([Parameter('use_sim_time', value=False)])
            assert ros_node.spin_until(future.done, TIMEOUT_S), proc.log()

        def reader_has_one() -> bool:
            set_parameter()
            return bool(select.select([reader.stdout], [], [], 0.1)[0])

        assert ros_node.spin_until(reader_has_one, TIMEOUT_S), proc.log()
        os.kill(reader.pid, signal.SIGSTOP)
        set_parameter()  # an event the stopped reader cannot acknowledge
        proc.signal(signal.SIGINT)
        assert ros_node.spin_until((bag / 'metadata.yaml').exists, TIMEOUT_S), proc.log()
        handing_over = 'had not acknowledged' not in proc.log()
        proc.signal(signal.SIGKILL)
    finally:
        reader.kill()
        os.kill(reader.pid, signal.SIGCONT)
        reader.wait()
    assert handing_over, proc.log()  # the bag was closed before the hand-over ran out
    run = read_bag(bag)
    link = link_state_arrays(run[f'{NS}/link_state'])
    assert link['tip_deflection_m'].tolist() == [float(k) for k in range(n)]
    assert accel_arrays(run[f'{NS}/cmd_accel'])['accel_mps2'][:, 0].tolist() == list(range(n))
