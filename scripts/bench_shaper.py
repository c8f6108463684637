"""flexlink bench-shaper: shaper_node against a plain relay through DDS, then the batch shaper.

Examples
--------
    scripts/flexlink bench-shaper                          # 1 and 4 kHz, 10 s, 3 runs, sweep
    scripts/flexlink bench-shaper --duration-s 5 --sweep-hz 2000 4000 --skip-batch

1. Latency and loss, three processes per run, none of them this one: a publisher sends
   ``AccelStamped`` on ``cmd_accel_raw`` at a fixed rate, each stamped with its own send time
   (unique, wall clock); the node under test (shaper_node with its default executor and
   parameters, or the baseline: a plain rclpy relay that republishes every message unchanged,
   spun by ``rclpy.experimental.EventsExecutor``) turns it into ``cmd_accel``; a receiver
   records the stamp and receive time of every output. Outputs are matched to inputs one to
   one by their stamps (shaper_node answers each input with its header; its shaped tail has
   other stamps and is left out). Loss = inputs sent that never came back; latency = receive
   time - stamp. Each run gets its own ROS domain (domain_coordinator) and keeps discovery on
   the loopback. Each stream starts ``--settle-s`` after a warm-up message came back through
   the node: by then the middleware has reacted to the publisher joining the domain, which
   would stall the stream once by 1/3 s (``SETTLE_S``). Ratios are against the relay
   measured in the same run of this script: the
   two nodes run alternately, ``--repeats`` times each, and the row ``all`` pools each node's
   runs (one pair of runs differs by more than the ratios it is read for).
   With ``--joins N`` a participant joins the run's domain N times during each stream, evenly
   spread (a node in a process of its own, alive ``JOINER_LIFE_S``, as a ``ros2`` command
   line tool or a visualizer would be): the column ``max`` shows what a join costs a running
   stream, the relay's as much as the node's (1/3 s over Fast DDS's shared memory).
2. A sweep of the input rate, ascending, until each node first loses a message: the highest
   rate with 0 loss is its limit (publisher and receiver cap what can be seen: a limit equal
   to the sweep's top is a lower bound).
3. Batch shaping against scipy.signal.oaconvolve and the streaming cost per sample:
   ``bench_shaper_batch.py``.

Rates above ``MAX_RATE_HZ``, durations beyond ``MAX_DURATION_S`` and runs of fewer than
``MIN_SAMPLES`` messages are refused with one line: the Python publisher cannot pace them, or
they give no p99. The publisher's achieved rate is printed in the sweep ("sent at").

This benchmark measures nodes, so unlike the other scripts it uses rclpy (in its child
processes only). It prints figures and asserts nothing; the figures measured, and what the
node's time goes to, are in docs/design/shaper_performance.md (sections 2 and 4).
"""

import argparse
import contextlib
import os
import select
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from cli_common import OneLineArgumentParser, cpu_time_s
from ros_isolation import loopback_domain_env

SCRIPT = Path(__file__).resolve()
NS_PER_S = 1_000_000_000
DISCOVERY_TIMEOUT_S = 30.0  # DDS discovery took up to 3.5 s on 2 loaded cores [s]
#: After the warm-up, before the stream [s]: past the node's shaped tail of the warm-up, and
#: past the middleware's reaction to the publisher joining the domain. Over Fast DDS's shared
#: memory a node joining stalls a running stream once, for 1/3 s, 1.3 to 3.2 s later, in
#: about half the joins, through any node (``--joins`` measures it; the project's loopback
#: profile keeps shared memory); with 0.5 s, about one run in four held the publisher's own
#: stall, with 4 s none in 16 (docs/design/shaper_performance.md). ``--settle-s`` sets it.
SETTLE_S = 4.0
WARMUP_PERIOD_S = 0.05  # one warm-up message per this, until one comes back [s]
DRAIN_S = 1.0  # after the last input, for the stragglers [s]
STOP_TIMEOUT_S = 10.0
#: Publisher and receiver queues: only the node under test may lose (2.5 s at 4 kHz; a stall
#: of one of them for 0.33 s was seen on the 2-core machine) [messages]
WRITER_DEPTH = 10000
#: Fastest rate the Python publisher paces: one publish took 25 to 80 us on the loaded
#: 2-core machine (docs/design/shaper_performance.md), and the sleep between them more [Hz]
MAX_RATE_HZ = 10000.0
MAX_DURATION_S = 600.0  # the stamps and receive times are kept in memory: 6 M at 10 kHz [s]
MIN_SAMPLES = 100  # a p99 of fewer messages is their maximum [messages]
JOINER_LIFE_S = 2.0  # how long each joining participant stays (``--joins``) [s]
MAX_JOINS = 100  # joins per run: each is a Python process starting rclpy [-]
RELAY = 'relay (events)'
SHAPER = 'shaper_node (default)'


# ---------------------------------------------------------------------------- child processes

def run_relay() -> None:
    """Run the baseline: republish every message unchanged, spun by the EventsExecutor."""
    import rclpy
    from flexlink_common import ros_qos
    from flexlink_common.ros_executor import run_node, spin
    from geometry_msgs.msg import AccelStamped

    def make() -> rclpy.node.Node:
        node = rclpy.create_node('relay')
        pub = node.create_publisher(AccelStamped, 'cmd_accel', ros_qos.command_qos())
        node.create_subscription(AccelStamped, 'cmd_accel_raw', pub.publish,
                                 ros_qos.command_qos())
        return node

    run_node(make, 'relay', run=lambda node: spin(node, 'events'))


def run_publisher(rate_hz: float, duration_s: float, out: str, settle_s: float) -> None:
    """Act as the controller: wait for the node, publish, save the stamps sent [ns]."""
    import rclpy
    from flexlink_common import ros_qos
    from geometry_msgs.msg import AccelStamped
    from rclpy.executors import SingleThreadedExecutor

    rclpy.init()
    node = rclpy.create_node('bench_publisher')
    pub = node.create_publisher(AccelStamped, 'cmd_accel_raw', ros_qos.command_qos(WRITER_DEPTH))
    # Discovery matches each side on its own time: until a warm-up message has come back
    # through the node, the stream's first messages could be lost before any node saw them.
    back: list[bool] = []
    sub = node.create_subscription(AccelStamped, 'cmd_accel', lambda _: back.append(True),
                                   ros_qos.command_qos())
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    msg = AccelStamped()
    deadline = time.monotonic() + DISCOVERY_TIMEOUT_S
    while not back and time.monotonic() < deadline:
        msg.header.stamp = node.get_clock().now().to_msg()  # not a stamp of the stream
        pub.publish(msg)
        executor.spin_once(timeout_sec=WARMUP_PERIOD_S)
    node.destroy_subscription(sub)
    time.sleep(settle_s)  # the warm-up's tail and the publisher's discovery pass
    print('streaming', flush=True)  # the parent times the node's CPU from here
    n = int(rate_hz * duration_s)
    stamps = np.zeros(n, dtype=np.int64)
    period_s = 1.0 / rate_hz
    due = time.perf_counter()
    for k in range(n):
        msg.accel.linear.x = 0.01 * (k % 100)  # a sawtooth keeps the shaper busy [m/s^2]
        stamp = time.time_ns()
        stamp = max(stamp, int(stamps[k - 1]) + 1) if k else stamp  # unique: matched by it
        stamps[k] = stamp
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, NS_PER_S)
        pub.publish(msg)
        due += period_s
        if (left := due - time.perf_counter()) > 0.0:
            time.sleep(left)
    np.save(out, stamps)
    node.destroy_node()
    rclpy.try_shutdown()


def run_joiner(life_s: float) -> None:
    """Join the domain with a node for `life_s`, then leave, as a command line tool does."""
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    rclpy.init()
    node = rclpy.create_node('bench_joiner')
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    deadline = time.monotonic() + life_s
    with contextlib.suppress(KeyboardInterrupt, ExternalShutdownException):
        while time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
    node.destroy_node()
    rclpy.try_shutdown()


def run_receiver(out: str) -> None:
    """Act as the robot: record (stamp, receive time) of every output [ns] until SIGINT."""
    import rclpy
    from flexlink_common import ros_qos
    from geometry_msgs.msg import AccelStamped
    from rclpy.executors import ExternalShutdownException
    from rclpy.experimental import EventsExecutor

    rclpy.init()
    node = rclpy.create_node('bench_receiver')
    got: list[tuple[int, int]] = []

    def on_output(msg: AccelStamped) -> None:
        got.append((msg.header.stamp.sec * NS_PER_S + msg.header.stamp.nanosec, time.time_ns()))

    sub = node.create_subscription(AccelStamped, 'cmd_accel', on_output,
                                   ros_qos.command_qos(WRITER_DEPTH))
    executor = EventsExecutor()
    executor.add_node(node)
    ready = False
    try:
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.05)
            if not ready and sub.get_publisher_count() >= 1:
                ready = True
                print('ready', flush=True)
    except (KeyboardInterrupt, ExternalShutdownException, RuntimeError):
        pass  # SIGINT ends the recording (RuntimeError: rclpy 7.1.6 mid-take at shutdown)
    finally:
        np.save(out, np.array(got, dtype=np.int64).reshape(-1, 2))
        node.destroy_node()
        rclpy.try_shutdown()


# ---------------------------------------------------------------------------- the benchmark

@dataclass(frozen=True)
class Result:
    """One stream through one node, or several pooled (`pooled`)."""

    sent: int
    latency_us: np.ndarray  # of every input that came back [us]
    send_rate_hz: float
    node_cpu_s: float  # the node's CPU time while the stream ran [s]

    @property
    def cpu_us(self) -> float:
        """The node's CPU time per input [us]."""
        return 1e6 * self.node_cpu_s / self.sent if self.sent else float('nan')

    @property
    def matched(self) -> int:
        """Inputs that came back [-]."""
        return int(self.latency_us.size)

    @property
    def lost(self) -> int:
        """Inputs that never came back [-]."""
        return self.sent - self.matched

    @property
    def p50_us(self) -> float:
        """Median latency [us] (NaN if nothing came back)."""
        return float(np.percentile(self.latency_us, 50)) if self.matched else float('nan')

    @property
    def p99_us(self) -> float:
        """99th percentile of the latency [us] (NaN if nothing came back)."""
        return float(np.percentile(self.latency_us, 99)) if self.matched else float('nan')

    @property
    def max_us(self) -> float:
        """Largest latency [us] (NaN if nothing came back)."""
        return float(self.latency_us.max()) if self.matched else float('nan')


def pooled(results: Sequence[Result]) -> Result:
    """Return the runs as one: inputs and latencies of all of them, the slowest send rate."""
    return Result(sum(r.sent for r in results),
                  np.concatenate([r.latency_us for r in results]),
                  min(r.send_rate_hz for r in results), sum(r.node_cpu_s for r in results))


def start(argv: list[str], env: dict[str, str], stdout: int, text: bool = False,
          log: Path | None = None) -> subprocess.Popen[Any]:
    """Start a child in its own process group (a background child ignores SIGINT otherwise).

    Its stderr goes to ``log`` (for `child_state`), or nowhere.
    """
    with open(log, 'w') if log else contextlib.nullcontext(subprocess.DEVNULL) as stderr:
        return subprocess.Popen(argv, env=env, start_new_session=True, stderr=stderr,
                                stdout=stdout, text=text)


def child_state(name: str, proc: subprocess.Popen[Any], log: Path) -> str:
    """Return one phrase on a child for a failure line: running or its status, its last line."""
    status = proc.poll()
    lines = log.read_text(errors='replace').strip().splitlines() if log.exists() else []
    return (f'{name} {"running" if status is None else f"exited {status}"}'
            + (f' ({lines[-1].strip()})' if lines else ''))


def stop(proc: subprocess.Popen[Any]) -> None:
    """SIGINT the child's group, then SIGKILL it if it does not end; always reap it."""
    with contextlib.suppress(ProcessLookupError):
        os.killpg(proc.pid, signal.SIGINT)
    try:
        proc.wait(timeout=STOP_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()


def ready(receiver: subprocess.Popen[Any]) -> bool:
    """Wait until the receiver has matched the node's output, within the discovery timeout."""
    if receiver.stdout is None:
        return False
    readable, _, _ = select.select([receiver.stdout], [], [], DISCOVERY_TIMEOUT_S)
    return bool(readable) and receiver.stdout.readline().strip() == 'ready'


def node_command(target: str, params: Sequence[str] = ()) -> list[str]:
    """Return the node's command line; `params` (``NAME:=VALUE``) go to shaper_node."""
    if target == RELAY:
        return [sys.executable, str(SCRIPT), '--child', 'relay']
    from ament_index_python.packages import get_package_prefix

    ros_args = [arg for param in params for arg in ('-p', param)]
    return [str(Path(get_package_prefix('flexlink_shaper')) / 'lib' / 'flexlink_shaper'
                 / 'shaper_node'), *(['--ros-args', *ros_args] if ros_args else [])]


@dataclass(frozen=True)
class Setup:
    """What every run of one invocation shares besides its node, rate and length."""

    params: Sequence[str] = ()  # shaper_node's ``NAME:=VALUE`` parameters
    settle_s: float = SETTLE_S  # wait after the warm-up, before the stream [s]
    joins: int = 0  # participants joining the domain during the stream [-]


class NeverMatchedError(Exception):
    """The receiver never saw the node's output: the run did not start, nothing was measured."""


def measure(target: str, rate_hz: float, duration_s: float, setup: Setup = Setup()) -> Result:
    """Run publisher -> node -> receiver once, each in its own process; match the stamps.

    ``setup.joins`` participants join the domain during the stream, at k / (joins + 1) of its
    length (k = 1 ... joins), each for `JOINER_LIFE_S`. A run whose receiver never saw the
    node (no stream was sent yet) is started once more, in a domain of its own, after one
    line on stderr naming the children's states; a second such failure ends the benchmark.
    """
    try:
        return measure_once(target, rate_hz, duration_s, setup)
    except NeverMatchedError as err:
        print(f'{err}; starting the run again', file=sys.stderr, flush=True)
    try:
        return measure_once(target, rate_hz, duration_s, setup)
    except NeverMatchedError as err:
        raise SystemExit(str(err)) from None


def measure_once(target: str, rate_hz: float, duration_s: float, setup: Setup) -> Result:
    """One attempt of `measure`; NeverMatchedError if the receiver never saw the node's output."""
    settle_s, joins = setup.settle_s, setup.joins
    with loopback_domain_env() as env, tempfile.TemporaryDirectory() as tmp:
        sent_file, got_file = str(Path(tmp) / 'sent.npy'), str(Path(tmp) / 'got.npy')
        node_log, receiver_log = Path(tmp) / 'node.log', Path(tmp) / 'receiver.log'
        procs = [start(node_command(target, setup.params), env, stdout=subprocess.DEVNULL,
                       log=node_log)]
        try:
            receiver = start([sys.executable, str(SCRIPT), '--child', 'receive', got_file],
                             env, stdout=subprocess.PIPE, text=True, log=receiver_log)
            procs.append(receiver)
            if not ready(receiver):
                msg = (f"{target}: the receiver never saw the node's cmd_accel (waited up to "
                       f"{DISCOVERY_TIMEOUT_S:g} s): {child_state('node', procs[0], node_log)}, "
                       f"{child_state('receiver', receiver, receiver_log)}")
                raise NeverMatchedError(msg)
            publisher = start([sys.executable, str(SCRIPT), '--child', 'publish', str(rate_hz),
                               str(duration_s), sent_file, str(settle_s)], env,
                              stdout=subprocess.PIPE, text=True)
            procs.append(publisher)
            said = publisher.stdout
            streaming = said is not None and bool(select.select(
                [said], [], [], DISCOVERY_TIMEOUT_S + settle_s)[0])
            cpu_before_s = cpu_time_s(procs[0].pid)
            if said is None or not streaming or said.readline().strip() != 'streaming':
                msg = f'{target}: the publisher never started its stream'
                raise SystemExit(msg)
            start_s = time.monotonic()
            for k in range(1, joins + 1):
                with contextlib.suppress(subprocess.TimeoutExpired):  # the join is due
                    publisher.wait(timeout=max(0.0, start_s + duration_s * k / (joins + 1)
                                               - time.monotonic()))
                if publisher.poll() is not None:
                    break
                procs.append(start([sys.executable, str(SCRIPT), '--child', 'join',
                                    str(JOINER_LIFE_S)], env, stdout=subprocess.DEVNULL))
            publisher.wait(timeout=2.0 * duration_s + 30.0)
            time.sleep(DRAIN_S)
            node_cpu_s = cpu_time_s(procs[0].pid) - cpu_before_s
        finally:
            for proc in reversed(procs):
                stop(proc)
        sent = np.load(sent_file)
        got = np.load(got_file)
    received = dict(zip(got[:, 0].tolist(), got[:, 1].tolist(), strict=True))
    latency_us = np.array([received[s] - s for s in sent.tolist() if s in received]) / 1e3
    span_s = (sent[-1] - sent[0]) / NS_PER_S if sent.size > 1 else float('nan')
    return Result(int(sent.size), latency_us, (sent.size - 1) / span_s, node_cpu_s)


def print_rates(rates_hz: Sequence[float], duration_s: float, repeats: int,
                setup: Setup = Setup()) -> None:
    """Both nodes at each rate: loss, p50, p99, max and the ratios to the relay.

    The two nodes run alternately, `repeats` times each: each run's row has the ratios to the
    relay run just before it; the row ``all`` pools every run of the node (all inputs, all
    latencies) against the relay's pooled runs. The machine's state drifts between runs: the
    relay's own p99 varied by a quarter from one run to the next on the 2-core machine, more
    than the 1.1 x the node is judged by, so one pair of runs cannot show it.
    """
    print(f'# latency and loss: {duration_s:g} s per run, relay and shaper_node alternately, '
          f'{repeats} runs each; publisher -> node -> receiver, three processes')
    if setup.params:
        print(f'# shaper_node runs with -p {" -p ".join(setup.params)}, not its defaults')
    if joins := setup.joins:
        print(f'# a participant joins the domain {joins} time{"s" * (joins > 1)} during each '
              f'stream, {JOINER_LIFE_S:g} s each')
    print(f'{"node":<24}{"run":>5}{"rate [Hz]":>10}{"sent":>8}{"lost":>7}{"p50 [us]":>10}'
          f'{"p99 [us]":>10}{"max [us]":>10}{"p50/relay":>11}{"p99/relay":>11}'
          f'{"CPU/input [us]":>16}')

    def row(target: str, run: str, rate: float, r: Result, relay: Result) -> None:
        print(f'{target:<24}{run:>5}{rate:>10.0f}{r.sent:>8}{r.lost:>7}{r.p50_us:>10.0f}'
              f'{r.p99_us:>10.0f}{r.max_us:>10.0f}{r.p50_us / relay.p50_us:>11.2f}'
              f'{r.p99_us / relay.p99_us:>11.2f}{r.cpu_us:>16.0f}', flush=True)

    for rate in rates_hz:
        runs: dict[str, list[Result]] = {RELAY: [], SHAPER: []}
        for k in range(repeats):
            for target in (RELAY, SHAPER):
                runs[target].append(measure(target, rate, duration_s, setup))
                row(target, str(k + 1), rate, runs[target][-1], runs[RELAY][-1])
        relay = pooled(runs[RELAY])
        for target in (RELAY, SHAPER):
            row(target, 'all', rate, pooled(runs[target]), relay)


def print_sweep(rates_hz: Sequence[float], duration_s: float, setup: Setup = Setup()) -> None:
    """Raise the rate until each node loses a message; print its 0-loss limit."""
    print(f'# 0-loss limit: {duration_s:g} s per rate, ascending until the first loss')
    limits = {}
    for target in (RELAY, SHAPER):
        limit = 0.0
        for rate in sorted(rates_hz):
            r = measure(target, rate, duration_s, setup)
            print(f'{target:<24}{rate:>10.0f} Hz: lost {r.lost} of {r.sent} (sent at '
                  f'{r.send_rate_hz:.0f} Hz), p99 {r.p99_us:.0f} us', flush=True)
            if r.lost:
                break
            limit = rate
        limits[target] = limit
    top = max(rates_hz)
    for target, limit in limits.items():
        if not limit:
            print(f'{target}: 0 loss up to none of the rates (lost messages already at '
                  f"{min(rates_hz):.0f} Hz, the sweep's lowest)")
            continue
        bound = " (the sweep's top: a lower bound)" if limit == top else ''
        print(f'{target}: 0 loss up to {limit:.0f} Hz{bound}; '
              f'{limit / limits[RELAY] if limits[RELAY] else float("nan"):.2f} x the relay')


def unfit(rates_hz: Sequence[float], duration_s: float) -> str:
    """Why runs of ``duration_s`` at ``rates_hz`` cannot be honoured, or '' if they can."""
    for rate in rates_hz:
        if not 0.0 < rate <= MAX_RATE_HZ:
            return (f'rate {rate:g} Hz: must be in (0, {MAX_RATE_HZ:g}] Hz (the publisher is '
                    'Python and cannot pace a faster one)')
        if not 0.0 < duration_s <= MAX_DURATION_S:
            return f'duration {duration_s:g} s: must be in (0, {MAX_DURATION_S:g}] s'
        if rate * duration_s < MIN_SAMPLES:
            return (f'{rate:g} Hz for {duration_s:g} s sends {rate * duration_s:g} messages: '
                    f'a p99 needs at least {MIN_SAMPLES}')
    return ''


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmarks; return the batch benchmark's status."""
    parser = OneLineArgumentParser(prog='flexlink bench-shaper',
                                   description=__doc__.splitlines()[0])
    parser.add_argument('--child', nargs='+', help=argparse.SUPPRESS)
    parser.add_argument('--rates-hz', type=float, nargs='+', default=[1000.0, 4000.0],
                        help='input rates of the latency table [Hz] (default 1000 4000)')
    parser.add_argument('--duration-s', type=float, default=10.0,
                        help='stream length of each latency run [s] (default 10)')
    parser.add_argument('--repeats', type=int, default=3,
                        help='runs of each node per rate of the latency table, alternately '
                             '(default 3)')
    parser.add_argument('--sweep-hz', type=float, nargs='*',
                        default=[250.0, 500.0, 1000.0, 2000.0, 4000.0, 6000.0, 8000.0],
                        help='rates of the 0-loss sweep [Hz]; none to skip it')
    parser.add_argument('--sweep-duration-s', type=float, default=3.0,
                        help='stream length of each sweep run [s] (default 3)')
    parser.add_argument('--shaper-param', action='append', default=[], metavar='NAME:=VALUE',
                        help="a parameter of shaper_node instead of its default (-p's form; "
                             'repeatable), e.g. qos_depth:=10')
    parser.add_argument('--settle-s', type=float, default=SETTLE_S,
                        help='wait after the warm-up, before each stream [s] (default '
                             f"{SETTLE_S:g}: past the publisher's discovery)")
    parser.add_argument('--joins', type=int, default=0,
                        help='participants that join the domain during each latency run, '
                             f'evenly spread, {JOINER_LIFE_S:g} s each (default 0)')
    parser.add_argument('--skip-batch', action='store_true',
                        help='leave out bench_shaper_batch.py')
    args = parser.parse_args(argv)
    if args.child:
        role, *rest = args.child
        if role == 'relay':
            run_relay()
        elif role == 'join':
            run_joiner(float(rest[0]))
        elif role == 'publish':
            run_publisher(float(rest[0]), float(rest[1]), rest[2], float(rest[3]))
        else:
            run_receiver(rest[0])
        return 0
    refusal = unfit(args.rates_hz, args.duration_s) or unfit(args.sweep_hz,
                                                            args.sweep_duration_s)
    if not refusal and args.repeats < 1:
        refusal = f'--repeats {args.repeats}: must be at least 1'
    if not refusal and not 0.0 <= args.settle_s <= MAX_DURATION_S:
        refusal = f'--settle-s {args.settle_s:g}: must be in [0, {MAX_DURATION_S:g}] s'
    if not refusal and not 0 <= args.joins <= MAX_JOINS:
        refusal = f'--joins {args.joins}: must be in [0, {MAX_JOINS}]'
    bad = [p for p in args.shaper_param if ':=' not in p or not p.partition(':=')[0]]
    if not refusal and bad:
        refusal = f'--shaper-param {bad[0]!r}: must be NAME:=VALUE'
    if refusal:
        parser.error(refusal)
    print_rates(args.rates_hz, args.duration_s, args.repeats,
                Setup(args.shaper_param, args.settle_s, args.joins))
    if args.sweep_hz:
        print_sweep(args.sweep_hz, args.sweep_duration_s, Setup(args.shaper_param, args.settle_s))
    if args.skip_batch:
        return 0
    print(flush=True)
    return subprocess.call([sys.executable, str(SCRIPT.parent / 'bench_shaper_batch.py')])


if __name__ == '__main__':
    sys.exit(main())
