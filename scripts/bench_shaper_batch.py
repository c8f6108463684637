"""Benchmark the shaper core: batch shaping against FFT convolution, and streaming cost.

1. Batch: 1e6 samples at 1 kHz (1 and 6 channels) shaped by a 2-mode shaper (two-hump EI
   at the κ = 0.10 fork's first two modes, 1.46 Hz and 9.15 Hz, ζ = 0.02) with
   `shape_batch`, against the baseline ``scipy.signal.oaconvolve`` of the same samples with
   the impulses rounded to the sample grid. Goal: batch <= 1.5 x baseline. On a uniform grid
   `shape_batch` convolves with the exact fractional-delay kernel (same cost, no rounding);
   the general ``method='interp'`` path, needed for irregular stamps, is timed too.
2. Streaming: `FixedFilter.push` + `evaluate` per sample for a 6-channel stream (the six
   components of geometry_msgs/Accel) at 1 kHz with the same 2-mode shaper.
3. Scheduled streaming: shaper_node's `ShapingStream` (push + output per sample, 6 channels,
   1 kHz, trapezoid moves to 10.576 m/s² on the axial channel) fixed, and on the κ = 0.10
   fork's frequency schedule with and without the velocity trim; ratios against the fixed
   stream of the same run; goal <= 2 x fixed either way.
4. Schedule toggles: the CPU cost of one toggle (schedule on or off mid-move) on that stream,
   against the fixed stream of the same run.
5. Shaper length (``--lengths``): the node stream's CPU per sample and that of one live change
   against the shaper's impulse count, ZV on 2 to 10 modes (4 to 1024 impulses), as ratios to
   the 4-impulse row of the same run: why `flexlink_shaper.shapers.MAX_IMPULSES` is where it is.

Times are the best of several repeats (``time.perf_counter``; the node stream's in CPU time,
``time.process_time``); nothing is estimated.

    PYTHONPATH=ros2_ws/src/flexlink_shaper .venv/bin/python scripts/bench_shaper_batch.py
"""

import argparse
import statistics
import sys
import time
from collections.abc import Callable, Sequence

import numpy as np
from flexlink_shaper.batch import shape_batch
from flexlink_shaper.fixed_filter import FixedFilter
from flexlink_shaper.frequency_schedule import FrequencySchedule, symmetric_accelerations_mps2
from flexlink_shaper.shapers import MAX_IMPULSES, Shaper, convolve, design_multimode, design_shaper
from flexlink_shaper.shaping_stream import ShapingStream
from scipy.signal import oaconvolve

RATE_HZ = 1000.0
#: First two bending modes of the κ = 0.10 fork [Hz] (f2 / f1 = (4.6941 / 1.8751)²).
MODES_HZ = (1.46, 9.15)
DAMPING = 0.02
GOAL_RATIO = 1.5
#: Goal for the scheduled stream's cost per sample, with and without the trim [x fixed].
SCHEDULED_GOAL_RATIO = 2.0


def best_of(run: Callable[[], object], repeats: int) -> tuple[float, float]:
    """Return the best and the median wall time of `repeats` runs [s]."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        run()
        times.append(time.perf_counter() - start)
    return min(times), statistics.median(times)


def cpu_time(run: Callable[[], object]) -> float:
    """Return the CPU time of one call of `run` [s] (``time.process_time``)."""
    start = time.process_time()
    run()
    return time.process_time() - start


def grid_kernel(shaper: Shaper, period_s: float) -> np.ndarray:
    """Return the baseline FIR kernel: each impulse rounded to the nearest sample."""
    taps = np.round(shaper.times_s / period_s).astype(np.int64)
    kernel = np.zeros(int(taps[-1]) + 1)
    np.add.at(kernel, taps, shaper.amplitudes)
    return kernel


def bench_batch(shaper: Shaper, n_samples: int, channels: int, repeats: int) -> bool:
    """Print batch against baseline timings; return True if the goal is met."""
    period_s = 1.0 / RATE_HZ
    stamps_s = np.arange(n_samples) * period_s
    rng = np.random.default_rng(1)
    samples = np.cumsum(rng.normal(scale=0.01, size=(n_samples, channels)), axis=0)
    kernel = grid_kernel(shaper, period_s)[:, None]
    base, base_med = best_of(lambda: oaconvolve(samples, kernel, axes=0)[:n_samples], repeats)
    batch, batch_med = best_of(lambda: shape_batch(stamps_s, samples, shaper), repeats)
    interp, interp_med = best_of(
        lambda: shape_batch(stamps_s, samples, shaper, method='interp'), max(1, repeats // 2))
    ratio = batch / base
    print(f'  {channels} channel(s): baseline oaconvolve {1e3 * base:7.1f} ms '
          f'(median {1e3 * base_med:.1f}), shape_batch {1e3 * batch:7.1f} ms '
          f'(median {1e3 * batch_med:.1f}), ratio {ratio:.2f} '
          f'-> goal <= {GOAL_RATIO} {"met" if ratio <= GOAL_RATIO else "NOT met"}')
    print(f'               general interp path (irregular stamps) {1e3 * interp:7.1f} ms '
          f'(median {1e3 * interp_med:.1f}), {interp / base:.1f} x baseline')
    return ratio <= GOAL_RATIO


def bench_stream(shaper: Shaper, n_samples: int) -> float:
    """Print and return the streaming cost per sample [µs] (push + evaluate, 6 channels)."""
    period_s = 1.0 / RATE_HZ
    rng = np.random.default_rng(2)
    samples = rng.normal(size=(n_samples, 6))
    state = FixedFilter(shaper, 6)
    warmup = int(shaper.duration_s * RATE_HZ) + 10  # fill the history first
    for k in range(warmup):
        state.push(k * period_s, samples[k])
    start = time.perf_counter()
    for k in range(warmup, n_samples):
        stamp_s = k * period_s
        state.push(stamp_s, samples[k])
        state.evaluate(stamp_s)
    per_sample_us = 1e6 * (time.perf_counter() - start) / (n_samples - warmup)
    print(f'  6 channels at {RATE_HZ:g} Hz, {shaper.amplitudes.size} impulses, '
          f'{state.n_pending} pending knots: {per_sample_us:.1f} us/sample '
          f'({100 * per_sample_us * 1e-6 * RATE_HZ:.1f} % of one core at {RATE_HZ:g} Hz)')
    return per_sample_us


def fork_schedule() -> FrequencySchedule:
    """Return the κ = 0.10 fork's two modes against the acceleration (eq. 29, ω² linear in a)."""
    accels = symmetric_accelerations_mps2(48.0, 21)
    # where each mode's ω² reaches zero [m/s²], on the line through the beam model's
    # frequencies at 0 and 40 m/s² (flexlink_sim.beam, κ = 0.10: 1.4606 -> 1.1173 Hz,
    # 9.1533 -> 8.8835 Hz); mode 1's is the fork's critical acceleration (96.3 m/s²)
    critical_mps2 = (96.4, 689.0)
    freqs = np.stack([f * np.sqrt(1.0 - accels / c) for f, c in zip(MODES_HZ, critical_mps2,
                                                                      strict=True)], axis=1)
    return FrequencySchedule(accels, freqs)


def bench_scheduled(kind: str, n_samples: int, repeats: int) -> None:
    """Print the per-sample cost of the node's stream, fixed and scheduled [µs]."""
    period_s = 1.0 / RATE_HZ
    schedule = fork_schedule()
    shaper = design_multimode(kind, MODES_HZ, [DAMPING], 0.05)
    t = np.arange(n_samples) * period_s
    cycle = np.mod(t, 4.0)  # a trapezoid every 4 s: ramps of 1 s, 1 s plateau
    axial = 10.576 * (np.clip(cycle, 0.0, 1.0) - np.clip(cycle - 2.0, 0.0, 1.0))
    samples = np.zeros((n_samples, 6))
    samples[:, 0] = axial

    def run(schedule_in: FrequencySchedule | None, trim: bool) -> Callable[[], None]:
        def go() -> None:
            stream = ShapingStream(shaper, 6, schedule=schedule_in, velocity_trim=trim)
            for k in range(n_samples):
                stream.push(t[k], samples[k])
                stream.output(t[k])
        return go

    # interleaved, best of each: on a shared machine a burst of other load then costs one
    # repeat of every variant, not all repeats of one; CPU time, so that the time the process
    # waits for a core is not counted
    fixed = free = trimmed = float('inf')
    for _ in range(repeats):
        fixed = min(fixed, cpu_time(run(None, False)))
        free = min(free, cpu_time(run(schedule, False)))
        trimmed = min(trimmed, cpu_time(run(schedule, True)))
    us = 1e6 / n_samples
    met = max(free, trimmed) / fixed <= SCHEDULED_GOAL_RATIO
    print(f'  {kind} x 2 modes: fixed {us * fixed:.1f} us/sample, scheduled '
          f'{us * free:.1f} ({free / fixed:.2f} x fixed), scheduled with the velocity trim '
          f'{us * trimmed:.1f} ({trimmed / fixed:.2f} x fixed, '
          f'{100 * trimmed / n_samples * RATE_HZ:.1f} % of one core at {RATE_HZ:g} Hz) '
          f'-> goal <= {SCHEDULED_GOAL_RATIO} {"met" if met else "NOT met"}')


def bench_toggles(n_samples: int, every: int) -> None:
    """Print the CPU cost of schedule toggles every `every` samples on the node's stream.

    The stream (EI2 x 2 modes, 6 channels, 1 kHz, the trapezoid moves of `bench_scheduled`)
    runs once fixed and once with the schedule switched on and off every `every` samples; the
    difference of their CPU times over the number of toggles is what one toggle costs,
    including the parts it keeps in play (``time.process_time``).
    """
    schedule = fork_schedule()
    shaper = design_multimode('ei2', MODES_HZ, [DAMPING], 0.05)
    t = np.arange(n_samples) / RATE_HZ
    cycle = np.mod(t, 4.0)
    samples = np.zeros((n_samples, 6))
    samples[:, 0] = 10.576 * (np.clip(cycle, 0.0, 1.0) - np.clip(cycle - 2.0, 0.0, 1.0))

    def run(toggle: bool) -> float:
        stream = ShapingStream(shaper, 6)
        start = time.process_time()
        on = False
        for k in range(n_samples):
            if toggle and k and k % every == 0:
                on = not on
                stream.change(shaper, schedule if on else None, t[k])
            stream.push(t[k], samples[k])
            stream.output(t[k])
        return time.process_time() - start

    toggles = (n_samples - 1) // every
    if not toggles:
        print(f'  no toggle in {n_samples} samples (--toggle-every {every})')
        return
    fixed, toggled = run(False), run(True)
    print(f'  {toggles} toggles in {n_samples} samples: fixed {fixed:.2f} s CPU, toggled '
          f'{toggled:.2f} s ({toggled / fixed:.1f} x fixed), '
          f'{1e3 * (toggled - fixed) / toggles:.2f} ms CPU per toggle')


def bench_lengths(n_samples: int) -> None:
    """Print the node stream's cost and a live change's against the shaper's impulse count.

    ZV on 2, 4, ... 10 modes between 1.4 and 12 Hz (4 to 1024 impulses; those beyond
    `MAX_IMPULSES` convolved directly, as `design_multimode` refuses them), 6 channels at
    1 kHz, random samples. A third of the way in, the stream changes to the same modes 7 %
    higher (`ShapingStream.change`, the node's live change): the CPU of that one sample (the
    change is designed before, as the node does when it validates it), and the median over
    the handover that follows, against the steady median before the change.
    """
    rng = np.random.default_rng(1)
    samples = rng.normal(size=(n_samples, 6))
    t = np.arange(n_samples) / RATE_HZ
    change_at = n_samples // 3
    base: tuple[float, float, float] | None = None
    for n_modes in (2, 4, 6, 8, 10):
        freqs = np.linspace(1.4, 12.0, n_modes)
        old, new = (convolve([design_shaper('zv', float(f), DAMPING) for f in freqs * factor])
                    for factor in (1.0, 1.07))
        stream = ShapingStream(old, 6)
        costs = np.empty(n_samples)
        for k in range(n_samples):
            start = time.process_time()
            if k == change_at:
                stream.change(new, None, float(t[k]))
            stream.push(float(t[k]), samples[k])
            stream.output(float(t[k]))
            costs[k] = time.process_time() - start
        handover = slice(change_at + 1, change_at + 1 + int(new.duration_s * RATE_HZ))
        row = (float(np.median(costs[:change_at])), float(np.median(costs[handover])),
               float(costs[change_at]))
        base = base or row
        refused = ' (refused: > MAX_IMPULSES)' if old.amplitudes.size > MAX_IMPULSES else ''
        print(f'  {old.amplitudes.size:5d} impulses{refused}: steady {1e6 * row[0]:.0f} us/sample '
              f'({row[0] / base[0]:.1f} x), during the handover {1e6 * row[1]:.0f} us/sample '
              f'({row[1] / base[1]:.1f} x), the change itself {1e3 * row[2]:.1f} ms '
              f'({row[2] / base[2]:.0f} x)')


def main(argv: Sequence[str] | None = None) -> int:
    """Run both benchmarks; return 0 (the numbers are the result, not a pass/fail)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--samples', type=int, default=1_000_000,
                        help='batch length [samples] (default 1e6)')
    parser.add_argument('--stream-samples', type=int, default=20_000,
                        help='streamed samples (default 20000)')
    parser.add_argument('--toggle-every', type=int, default=10,
                        help='samples between schedule toggles (default 10: 100 per second)')
    parser.add_argument('--repeats', type=int, default=5, help='timing repeats (default 5)')
    parser.add_argument('--stream-only', action='store_true',
                        help='skip the batch benchmark (1.)')
    parser.add_argument('--lengths', action='store_true',
                        help='only the shaper-length benchmark (5.), --stream-samples long')
    args = parser.parse_args(argv)
    if args.lengths:
        if args.stream_samples < 3000:
            parser.error(f'--lengths needs --stream-samples >= 3000 (a change a third of the '
                         f'way in and its handover of up to 1.2 s at 1 kHz), got '
                         f'{args.stream_samples}')
        print(f'shaper length, {args.stream_samples} samples, a change at sample '
              f'{args.stream_samples // 3}, MAX_IMPULSES {MAX_IMPULSES}:')
        bench_lengths(args.stream_samples)
        return 0
    shaper = design_multimode('ei2', MODES_HZ, [DAMPING], 0.05)
    print(f'shaper: ei2 x 2 modes at {MODES_HZ} Hz, damping {DAMPING}, '
          f'{shaper.amplitudes.size} impulses, {shaper.duration_s:.3f} s long')
    if not args.stream_only:
        print(f'batch, {args.samples:.0e} samples at {RATE_HZ:g} Hz:')
        met = [bench_batch(shaper, args.samples, channels, args.repeats) for channels in (1, 6)]
        print(f'  goal batch <= {GOAL_RATIO} x oaconvolve: {"met" if all(met) else "NOT met"}')
    print('streaming filter:')
    bench_stream(shaper, args.stream_samples)
    print(f'node stream (ShapingStream), {args.stream_samples} samples, best of '
          f'{max(1, args.repeats // 2)}:')
    for kind in ('zv', 'ei2'):
        bench_scheduled(kind, args.stream_samples, max(1, args.repeats // 2))
    print(f'schedule toggles on the node stream, every {args.toggle_every} samples:')
    bench_toggles(args.stream_samples, args.toggle_every)
    return 0


if __name__ == '__main__':
    sys.exit(main())
