"""flexlink bench-recorder: does the recorder keep up with 2 topics at 1 kHz? Per executor.

Examples
--------
    scripts/flexlink bench-recorder                              # 2 x 1 kHz, 20 s, both
    scripts/flexlink bench-recorder --rate-hz 1000 2500 --duration-s 10

Real processes over DDS, as in a run: two command_generator nodes publish AccelStamped on
/bench/a/cmd_accel_raw and /bench/b/cmd_accel_raw at ``--rate-hz`` each (reliable, writer depth
raised to 1000 so that only the recorder can lose messages) for ``--duration-s``, and the
recorder records both, once per executor. Printed per run: messages expected and recorded, the
loss, the sustained rate, the recorder's CPU use (over the run, and per recorded message from
the motion's start on, which leaves its start-up out), and the lag of each message's receive time
behind its stamp (it grows without bound when the recorder falls behind). "holes" are the
messages missing between the first and the last one received on a topic: what the recorder
dropped while it was subscribed; the rest of a loss is at the ends (a subscription later than
the generators' start). No assertion: a benchmark reports, the tests check correctness.
The lag includes the generators' own lateness (their timers compete for the same cores).

Measured on 2 cores (rclpy 7.1.6, Fast DDS), 20 s per run:

    executor         rate/topic  expected  recorded  lost   msg/s  CPU   lag p99
    single_threaded  1000 Hz       40002     40002      0    1998  36 %    19 ms
    events           1000 Hz       40002     40002      0    1998  14 %   396 ms
    single_threaded  2500 Hz      100002     83273  16729    4122  30 %   536 ms
    events           2500 Hz      100002    100002      0    4997  25 %    52 ms
    single_threaded  4000 Hz      160002    106070  53932    5280  33 %   467 ms
    events           4000 Hz      160002    160002      0    7974  25 %   273 ms
"""

import os
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from cli_common import OneLineArgumentParser, cpu_time_s
from flexlink_common.executor_names import EXECUTORS
from flexlink_tools.bag_reader import read_bag
from flexlink_tools.bag_recover import stream_counts
from flexlink_tools.errors import BagError
from flexlink_tools.processes import RosProcess

PROG = 'flexlink bench-recorder'
NS = '/bench'
PUBLISHERS = ('a', 'b')
# The generators start their motion this long after starting [s]: DDS discovery of their
# publishers took up to 3.5 s on 2 loaded cores, and a late subscription would count as loss.
START_DELAY_S = 8.0
WRITER_DEPTH = 1000  # generator history: a slow reader, not the writer, decides the loss
STALL_S = 3.0  # after the expected end, stop when nothing new arrived for this long [s]
POLL_S = 0.5


@dataclass(frozen=True)
class Result:
    """One run of the benchmark (both topics together)."""

    executor: str
    rate_hz: float
    expected: int
    recorded: int
    missing_inside: int
    sustained_msgps: float
    cpu_fraction: float
    cpu_per_message_us: float
    lag_p50_ms: float
    lag_p99_ms: float
    lag_max_ms: float

    @property
    def lost(self) -> int:
        """Messages lost [-]."""
        return self.expected - self.recorded


def bench(executor: str, rate_hz: float, duration_s: float, work: Path) -> Result:
    """Record 2 generators at ``rate_hz`` for ``duration_s`` with ``executor``."""
    bag = work / f'{executor}-{rate_hz:g}'
    topics = ' '.join(f'{NS}/{p}/cmd_accel_raw' for p in PUBLISHERS)
    procs = [RosProcess('flexlink_tools', 'recorder', [
        '-p', f'output_dir:={bag}', '-p', f'topics:={topics}', '-p', f'executor:={executor}'],
        work / f'{bag.name}-recorder.log')]
    n_samples = int(duration_s * rate_hz) + 1  # as command_generator counts them
    try:
        for p in PUBLISHERS:
            topic = f'{NS}/{p}/cmd_accel_raw'
            procs.append(RosProcess('flexlink_tools', 'command_generator', [
                '-r', f'__ns:={NS}/{p}', '-p', f'rate_hz:={float(rate_hz)!r}',
                '-p', f'duration_s:={float(duration_s)!r}',
                '-p', f'start_delay_s:={START_DELAY_S!r}',
                '-p', f'qos_overrides.{topic}.publisher.depth:={WRITER_DEPTH}'],
                work / f'{bag.name}-generator-{p}.log'))
        started_s = time.monotonic()
        cpu_start_s = cpu_time_s(procs[0].popen.pid)
        # The recorder's CPU from the motion's start on: per message, without its start-up.
        time.sleep(max(0.0, started_s + START_DELAY_S - time.monotonic()))
        cpu_motion_s = cpu_time_s(procs[0].popen.pid)
        _wait_for(bag, 2 * n_samples, started_s + START_DELAY_S + duration_s, procs)
        cpu_end_s = cpu_time_s(procs[0].popen.pid)
        wall_s = time.monotonic() - started_s
    finally:
        for proc in reversed(procs):
            proc.stop()
    return _result(executor, rate_hz, bag, 2 * n_samples, (cpu_end_s - cpu_start_s) / wall_s,
                   cpu_end_s - cpu_motion_s)


def _wait_for(bag: Path, total: int, end_s: float, procs: list[RosProcess]) -> None:
    """Poll the flushed recording until it holds ``total`` messages or stops growing."""
    last, last_change_s = -1, time.monotonic()
    while True:
        # The generators exit 0 once their profile is done; the recorder must not exit.
        for proc in procs:
            if not proc.running() and (proc is procs[0] or proc.popen.returncode != 0):
                msg = f'{proc.name} exited:\n{proc.log_path.read_text()[-2000:]}'
                raise SystemExit(msg)
        try:
            seen = sum(stream_counts(bag).values())
        except BagError:
            seen = 0  # not created yet
        now_s = time.monotonic()
        if seen != last:
            last, last_change_s = seen, now_s
        if seen >= total or (now_s > end_s and now_s - last_change_s > STALL_S):
            return
        time.sleep(POLL_S)


def _result(executor: str, rate_hz: float, bag: Path, expected: int,
            cpu_fraction: float, motion_cpu_s: float) -> Result:
    series = read_bag(bag).values()
    log_s = np.concatenate([s.log_time_s for s in series])
    # Holes between the first and last stamp received (the rest of a loss is at the ends).
    period_s = 1.0 / rate_hz
    inside = sum(int(np.sum(np.round(np.diff(s.stamp_s) / period_s) - 1)) for s in series)
    lag_ms = 1e3 * np.concatenate([s.log_time_s - s.stamp_s for s in series])
    recorded = int(log_s.size)
    span_s = float(log_s.max() - log_s.min()) if recorded > 1 else float('nan')
    p50, p99 = (np.percentile(lag_ms, [50, 99]) if recorded else (np.nan, np.nan))
    return Result(executor, rate_hz, expected, recorded, inside, recorded / span_s, cpu_fraction,
                  1e6 * motion_cpu_s / recorded if recorded else np.nan,
                  float(p50), float(p99), float(lag_ms.max()) if recorded else np.nan)


def report(results: Sequence[Result]) -> str:
    """Return the results as a table, then each executor's ratios to the first one."""
    lines = [f'{"executor":<16} {"rate/topic":>10} {"expected":>9} {"recorded":>9} {"lost":>6} '
             f'{"(holes)":>7} {"msg/s":>8} {"CPU":>6} {"CPU/msg":>8} {"lag p50":>8} {"p99":>8} '
             f'{"max":>8}',
             f'{"":<16} {"[Hz]":>10} {"[-]":>9} {"[-]":>9} {"[-]":>6} {"[-]":>7} {"[1/s]":>8} '
             f'{"[%]":>6} {"[us]":>8} {"[ms]":>8} {"[ms]":>8} {"[ms]":>8}']
    for r in results:
        lines.append(f'{r.executor:<16} {r.rate_hz:>10g} {r.expected:>9} {r.recorded:>9} '
                     f'{r.lost:>6} {r.missing_inside:>7} {r.sustained_msgps:>8.0f} '
                     f'{100 * r.cpu_fraction:>6.1f} {r.cpu_per_message_us:>8.1f} '
                     f'{r.lag_p50_ms:>8.2f} {r.lag_p99_ms:>8.2f} {r.lag_max_ms:>8.1f}')
    for rate in sorted({r.rate_hz for r in results}):
        same = [r for r in results if r.rate_hz == rate]
        base = same[0]
        for r in same[1:]:
            lines.append(f'{rate:g} Hz: {r.executor} / {base.executor}: CPU x'
                         f'{r.cpu_fraction / base.cpu_fraction:.2f}, lag p99 x'
                         f'{r.lag_p99_ms / base.lag_p99_ms:.2f}, lost {r.lost} vs {base.lost}')
    return '\n'.join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark and print the table."""
    parser = OneLineArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument('--rate-hz', type=float, nargs='+', default=[1000.0],
                        help='publication rate of each of the 2 topics [Hz] (default 1000)')
    parser.add_argument('--duration-s', type=float, default=20.0,
                        help='publishing time per run [s] (default 20)')
    parser.add_argument('--executors', nargs='+', choices=EXECUTORS, default=list(EXECUTORS))
    parser.add_argument('--keep', type=Path, help='keep bags and logs in this new folder')
    args = parser.parse_args(argv)
    if not 1.0 <= args.duration_s <= 600.0:
        parser.error(f'--duration-s must be in [1, 600] s, got {args.duration_s}')
    if args.keep is not None and args.keep.exists():
        parser.error(f'{args.keep} exists already')
    with tempfile.TemporaryDirectory(prefix='flexlink-bench-') as tmp:
        work = args.keep or Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        results = []
        for rate_hz in args.rate_hz:
            for executor in args.executors:
                print(f'{executor}: 2 x {rate_hz:g} Hz for {args.duration_s:g} s ...',
                      file=sys.stderr, flush=True)
                results.append(bench(executor, rate_hz, args.duration_s, work))
    print(f'{os.cpu_count()} CPUs; 2 topics (AccelStamped), reliable, '
          f'{args.duration_s:g} s per run')
    print(report(results))
    return 0


if __name__ == '__main__':
    sys.exit(main())
