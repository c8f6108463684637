"""record -> replay -> record again: the replayed payloads are the recorded bytes, on time."""

import os
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest
from flexlink_tools.bag_reader import read_raw
from flexlink_tools.bag_recover import stream_counts
from flexlink_tools.errors import BagError

ROOT = Path(__file__).resolve().parents[1]
TIMEOUT_S = 30.0
TOPICS = 'link_state cmd_accel_raw'
RATE = 2.0
SLOPE_POINTS = 200  # receive times the rate's slope is fitted to, per topic [-]
# Both streams at 100 Hz, 200 Hz each replayed at RATE: a recorder starved of CPU by other
# work keeps up with that, where at link_state's 500 Hz and 200 Hz commands (1.4 kHz replayed)
# it took the replay in late, at 0.8 of its rate, with six test workers on two cores.
STREAM_HZ = 100.0  # [Hz]
MIN_MESSAGES = 500  # per topic in the first recording: 5 s of either stream
CLOCK_HZ = 50.0  # /clock rate of the replay [Hz]


def long_baseline_slope(x: np.ndarray, y: np.ndarray) -> float:
    """Return the median of the slopes from each point to the one half the points later."""
    half = x.size // 2
    return float(np.median((y[half:2 * half] - y[:half]) / (x[half:2 * half] - x[:half])))


def test_long_baseline_slope_is_the_slope_and_shrugs_off_a_delayed_run() -> None:
    x = np.arange(200) * 0.01
    assert long_baseline_slope(x, 0.5 * x + 3.0) == pytest.approx(0.5, rel=1e-12)
    # an eighth of the points delivered late, at once at the run's end (a delay of 1/3 s in
    # a replayed span of 2.65 s, the test's: a quarter of 3.5 s is skipped)
    y = 0.5 * x + 3.0
    late = slice(120, 145)
    y[late] = y[late.stop]
    assert long_baseline_slope(x, y) == pytest.approx(0.5, rel=0.05)


def recorder(start_executable, ns: str, bag: Path):
    return start_executable('flexlink_tools', 'recorder', '-r', f'__ns:={ns}',
                            '-p', f'output_dir:={bag}', '-p', f'topics:={TOPICS}')


def counts(bag: Path) -> dict[str, int]:
    """Messages per topic flushed so far; none while the recorder has not created the bag."""
    try:
        return stream_counts(bag)
    except BagError:
        return {}


def run_cli(script: str, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, str(ROOT / 'scripts' / script), *args],
                          capture_output=True, text=True, timeout=60, check=False,
                          env=dict(os.environ))


def run_cli_spinning(ros_node, script: str, *args: str) -> tuple[int, str]:
    """Run a CLI while spinning ``ros_node``, so that it reads what the CLI publishes live.

    Returns the exit status and the CLI's output (stdout and stderr together).
    """
    with tempfile.TemporaryFile(mode='w+') as out:
        proc = subprocess.Popen([sys.executable, str(ROOT / 'scripts' / script), *args],
                                stdout=out, stderr=subprocess.STDOUT, text=True,
                                env=dict(os.environ), start_new_session=True)
        try:
            exited = ros_node.spin_until(lambda: proc.poll() is not None, 2 * TIMEOUT_S)
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        out.seek(0)
        text = out.read()
    assert exited, f'{script} still running after {2 * TIMEOUT_S} s: {text}'
    return proc.returncode, text


@pytest.mark.long_running(17)  # its wall time on 2 cores [s]
def test_replay_re_records_identical_payloads(tmp_path, start_executable, ros_node) -> None:
    first, again = tmp_path / 'first', tmp_path / 'again'
    rec1 = recorder(start_executable, '/rec1', first)
    # Real publishers: sim_node (link_state, custom type) and command_generator.
    sim = start_executable('flexlink_sim', 'sim_node', '-r', '__ns:=/rec1',
                           '-p', f'publish_rate_hz:={STREAM_HZ}')
    gen = start_executable('flexlink_tools', 'command_generator', '-r', '__ns:=/rec1',
                           '-p', f'rate_hz:={STREAM_HZ}', '-p', 'start_delay_s:=0.0',
                           '-p', 'duration_s:=30.0', '-p', 'ramp_s:=0.5',
                           '-p', 'accel_mps2:=2.0')

    def recorded_enough() -> bool:
        seen = counts(first)
        return len(seen) == 2 and min(seen.values()) >= MIN_MESSAGES
    assert ros_node.spin_until(recorded_enough, TIMEOUT_S), rec1.log() + sim.log() + gen.log()
    gen.stop()
    sim.stop()
    assert rec1.stop() == 0, rec1.log()
    recorded = read_raw(first)

    rec2 = recorder(start_executable, '/again', again)
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    ticks: list[int] = []
    ros_node.node.create_subscription(
        Clock, '/clock', lambda m: ticks.append(m.clock.sec * 10**9 + m.clock.nanosec),
        QoSProfile(depth=10000, history=HistoryPolicy.KEEP_LAST,
                   reliability=ReliabilityPolicy.BEST_EFFORT))
    # Spin while the replay runs: /clock is best effort and not queued for a late reader.
    status, output = run_cli_spinning(ros_node, 'replay.py', str(first), '--rate', str(RATE),
                                      '--namespace', '/again', '--topics', *TOPICS.split(),
                                      '--clock', str(CLOCK_HZ))
    assert status == 0, output

    def all_replayed() -> bool:
        return sum(counts(again).values()) >= len(recorded.messages)
    assert ros_node.spin_until(all_replayed, TIMEOUT_S), rec2.log()
    assert rec2.stop() == 0, rec2.log()
    replayed = read_raw(again)

    assert set(replayed.msgtypes) == {'/again/link_state', '/again/cmd_accel_raw'}
    for name in TOPICS.split():
        sent = [m for m in recorded.messages if m.topic == f'/rec1/{name}']
        got = [m for m in replayed.messages if m.topic == f'/again/{name}']
        assert len(got) == len(sent), name
        # Raw subscriptions and publish(bytes) forward the CDR unchanged, padding included.
        assert [m.data for m in got] == [m.data for m in sent], name
        # The slope of the replayed receive times against the recorded ones is 1 / RATE:
        # the rate was applied. Receive times jitter by milliseconds, a recorder starved of
        # CPU takes a run of messages late, and Fast DDS's shared-memory transport, where a
        # machine's profile has it, holds a stream for 1/3 s after a node joins
        # (docs/design/shaper_performance.md), in either recording. So the slope is the median
        # of slopes over long baselines (each point to the one half the points later): a
        # delay of d moves such a slope by at most
        # d over half the span, and only for the pairs with an end in the delayed run, while
        # short pairs (Theil-Sen's, the two ends' span) can be moved by far more. It starts a
        # quarter into the run: a reliable reader that matched the writer late gets the first
        # messages in a burst, on a heartbeat (up to a few 100 ms).
        picked = np.unique(np.linspace(len(sent) // 4, len(sent) - 1, SLOPE_POINTS).astype(int))
        slope = long_baseline_slope(np.array([sent[k].log_time_ns for k in picked]),
                                    np.array([got[k].log_time_ns for k in picked]))
        assert slope == pytest.approx(1.0 / RATE, rel=0.1), (name, output)
    # /clock: the recorded time the replay reached, every 1 / CLOCK_HZ of wall time
    first_ns = min(m.log_time_ns for m in recorded.messages)
    last_ns = max(m.log_time_ns for m in recorded.messages)
    sent_ticks = int(np.ceil((last_ns - first_ns) / 1e9 / RATE * CLOCK_HZ - 1e-9)) + 1
    # the replay waited for this reader and the test spun throughout; best effort may still
    # lose a tick to a full socket buffer on a loaded machine, not many
    assert ros_node.spin_until(lambda: len(ticks) >= 0.8 * sent_ticks, TIMEOUT_S), len(ticks)
    ros_node.spin_until(lambda: len(ticks) >= sent_ticks, 1.0)
    step_ns = round(RATE * 1e9 / CLOCK_HZ)  # each tick: RATE / CLOCK_HZ of bag time
    assert ticks[0] >= first_ns and ticks[-1] <= last_ns + step_ns
    assert ticks[-1] >= last_ns - 5 * step_ns  # best effort: a tick may be lost, not many
    steps = np.diff(ticks)
    assert np.all(steps > 0) and np.all(steps % step_ns == 0)


def test_replay_bad_input_is_one_line(tmp_path) -> None:
    for args, text in (((str(tmp_path / 'nothing'),), 'no such bag'),
                       ((str(tmp_path),), 'not a rosbag2 bag'),
                       ((str(tmp_path), '--rate', '0'), 'rate must be'),
                       ((str(tmp_path), '--clock', '0.5'), 'clock_rate_hz must be')):
        done = run_cli('replay.py', *args)
        assert done.returncode != 0
        assert 'Traceback' not in done.stderr
        lines = done.stderr.strip().splitlines()
        assert len(lines) == 1 and text in lines[0], done.stderr
