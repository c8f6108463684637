"""Frequency schedule and the scheduled (phase-clocked, sag-domain) streaming shaper."""

import math

import numpy as np
import pytest
from flexlink_shaper.errors import SampleError, ShaperConfigError
from flexlink_shaper.fixed_filter import FixedFilter
from flexlink_shaper.frequency_schedule import (
    FrequencySchedule,
    fit_schedule,
    symmetric_accelerations_mps2,
)
from flexlink_shaper.scheduled_filter import ScheduledFilter, _ndarray_sum
from flexlink_shaper.shapers import design_multimode, design_shaper
from flexlink_shaper.shaping_stream import ShapingStream
from flexlink_shaper.velocity_trim import VelocityTrim
from numpy.testing import assert_allclose

# The paper's single-mode law (eq. 29, ω² linear in a) for its κ = 0.10 fork.
F0_HZ = 1.4606  # first mode at rest [Hz]
A_CR_MPS2 = 96.3  # critical acceleration [m/s^2]
RATE_HZ = 100.0  # command rate [Hz]


def law_hz(a):
    return F0_HZ * np.sqrt(1.0 - np.asarray(a, dtype=float) / A_CR_MPS2)


@pytest.fixture(scope='module')
def schedule() -> FrequencySchedule:
    grid = symmetric_accelerations_mps2(0.5 * A_CR_MPS2, 21)
    return FrequencySchedule(grid, law_hz(grid))


def trimmed(shaper, schedule, n_channels, *, trim=True, **options):
    """The scheduled filter with the velocity trim composed onto it, as the stream runs it."""
    return VelocityTrim(ScheduledFilter(shaper, schedule, n_channels, **options), enabled=trim)


def stream(f, stamps, samples):
    """Push every sample and output at its stamp, as shaper_node answers."""
    out = []
    for t, x in zip(stamps, samples, strict=True):
        f.push(float(t), np.atleast_1d(x))
        out.append(f.output(float(t)))
    return np.array(out)


# --------------------------------------------------------------------------- the table

def test_flat_table_is_row_major():
    sched = FrequencySchedule.from_flat([0.0, 10.0, 20.0], [1.5, 9.0, 1.4, 8.9, 1.3, 8.8])
    assert sched.n_modes == 2
    assert_allclose(sched.frequencies_hz[:, 1], [9.0, 8.9, 8.8])
    assert sched.flat_frequencies_hz == (1.5, 9.0, 1.4, 8.9, 1.3, 8.8)
    assert_allclose(sched.frequencies_at(10.0), [1.4, 8.9], rtol=1e-12)
    assert sched.range_mps2 == (0.0, 20.0)


@pytest.mark.parametrize(('accels', 'freqs', 'name'), [
    ([0.0], [1.0], 'schedule_accelerations_mps2'),
    ([0.0, 0.0], [1.0, 0.9], 'schedule_accelerations_mps2'),
    ([1.0, 0.0], [1.0, 0.9], 'schedule_accelerations_mps2'),
    ([0.0, math.nan], [1.0, 0.9], r'schedule_accelerations_mps2\[1\]'),
    ([0.0, 2000.0], [1.0, 0.9], r'schedule_accelerations_mps2\[1\]'),
    ([0.0, 1.0], [1.0, 0.9, 0.8], 'schedule_frequencies_hz'),
    ([0.0, 1.0], [1.0, -0.9], r'schedule_frequencies_hz\[1\]'),
    ([0.0, 1.0], [1.0, 1.0], 'schedule_frequencies_hz: mode 1 must strictly decrease'),
    ([0.0, 1.0], [], 'schedule_frequencies_hz'),
])
def test_bad_tables_are_refused_naming_the_parameter(accels, freqs, name):
    with pytest.raises(ShaperConfigError, match=f'^{name}'):
        FrequencySchedule.from_flat(accels, freqs)


def test_interpolation_is_smooth_and_exact_at_the_knots(schedule):
    knots = schedule.accelerations_mps2
    assert_allclose([schedule.first_frequency_hz(a) for a in knots], law_hz(knots), rtol=1e-12)
    between = 0.5 * (knots[1:] + knots[:-1])
    # monotone cubic through 21 points of a square-root law: far below any shaper's tolerance
    assert_allclose([schedule.first_frequency_hz(a) for a in between], law_hz(between),
                    rtol=3e-5)


def test_outside_the_table_frequencies_clamp_and_the_excitation_stays_invertible(schedule):
    low, high = schedule.range_mps2
    assert not schedule.contains(high + 1.0) and schedule.contains(high)
    assert_allclose(schedule.frequencies_at(high + 5.0), schedule.frequencies_at(high))
    assert_allclose(schedule.frequencies_at(low - 5.0), schedule.frequencies_at(low))
    for a in (low - 30.0, low - 1e-3, -7.3, 0.0, 10.576, high, high + 12.0):
        assert schedule.accel_from_excitation(schedule.excitation(a)) == pytest.approx(
            a, rel=1e-12, abs=1e-12)
    values = [schedule.excitation(a) for a in np.linspace(low - 20.0, high + 20.0, 200)]
    assert np.all(np.diff(values) > 0.0)


def test_scalar_reads_equal_the_vector_reads_bit_for_bit(schedule):
    """The per-sample scalar look-ups give exactly np.interp's numbers (the vector forms)."""
    low, high = schedule.range_mps2
    rng = np.random.default_rng(4)
    accels = np.concatenate([rng.uniform(low - 5.0, high + 5.0, 3000),
                             schedule.accelerations_mps2, [low - 1.0, high + 1.0]])
    assert ([schedule.first_frequency_hz(a) for a in accels]
            == schedule.first_frequencies_hz(accels).tolist())
    excitations = np.array([schedule.excitation(a) for a in accels])
    assert ([schedule.accel_from_excitation(u) for u in excitations]
            == schedule.accels_from_excitations(excitations).tolist())
    # the vector forms call np.interp's kernel: np.interp's own numbers inside the table
    inside = accels[(accels >= low) & (accels <= high)]
    assert (schedule.first_frequencies_hz(inside).tolist()
            == np.interp(inside, schedule._dense_a, schedule._dense_f1).tolist())
    inside_u = np.array([schedule.excitation(a) for a in inside])
    assert (schedule.accels_from_excitations(inside_u).tolist()
            == np.interp(inside_u, schedule._dense_u, schedule._dense_a).tolist())


def test_look_ahead_sum_is_numpys_sum_bit_for_bit():
    """The look-ahead's Python sum gives ndarray.sum's double for every length."""
    rng = np.random.default_rng(11)
    for n in range(12):
        for _ in range(2000):
            values = rng.normal(size=n) * 10.0 ** rng.integers(-9, 9, size=n)
            values[rng.random(n) < 0.1] = -0.0
            assert (_ndarray_sum(values.tolist()).hex()
                    == float(np.add.reduce(values)).hex()), values.tolist()


def test_excitation_is_the_sag_weighted_by_the_ringing(schedule):
    # sag q_e = F / ω₁² = 1 / (1 - a / a_cr) with the square-root law; e = (ω₁(0)/ω₁)^(3/2)
    for a in (-20.0, 0.0, 10.576, 40.0):
        sag = 1.0 / (1.0 - a / A_CR_MPS2)
        assert schedule.excitation(a) == pytest.approx(sag**0.75, rel=1e-4)


def test_fit_recovers_a_linear_omega_squared_law():
    rng = np.random.default_rng(1)
    seen = rng.uniform(0.0, 12.0, 300)
    freqs = np.stack([law_hz(seen), 6.27 * law_hz(0.1 * seen)], axis=1)
    sched = fit_schedule(seen, freqs, np.linspace(-10.0, 30.0, 9))
    assert_allclose(sched.frequencies_hz[:, 0], law_hz(np.linspace(-10.0, 30.0, 9)), rtol=1e-9)
    assert sched.n_modes == 2
    with pytest.raises(ShaperConfigError, match=r'^schedule_accelerations_mps2 reaches'):
        fit_schedule(seen, freqs, [0.0, 100.0])
    with pytest.raises(ShaperConfigError, match='more than one acceleration'):
        fit_schedule([5.0, 5.0], [[1.0], [1.0]], [0.0, 1.0])


# --------------------------------------------------------------------------- the filter

def test_a_step_plateaus_at_the_excitation_midpoint_for_half_a_cycle_there(schedule):
    """ZV on the excitation: level m with e(m) = mean e, for 1 / (2 f₁(m)) of real time."""
    accel = 40.0
    shaper = design_shaper('zv', schedule.reference_frequencies_hz[0])
    f = ScheduledFilter(shaper, schedule, 1, max_interp_gap_s=0.0)
    f.push(0.0, [accel])
    dt = 1e-4
    times = np.arange(1, 8000) * dt
    out = np.array([f.output(t)[0] for t in times])
    mid = schedule.accel_from_excitation(0.5 * (schedule.excitation(0.0)
                                                + schedule.excitation(accel)))
    assert mid > 0.5 * accel + 4.0  # the excitation grows faster than the acceleration
    assert f.output(times[-1] + dt)[0] == pytest.approx(accel, rel=1e-14)
    switch_s = times[np.argmax(np.isclose(out, accel, rtol=1e-14, atol=0.0))]
    assert switch_s == pytest.approx(0.5 / schedule.first_frequency_hz(mid), abs=dt)
    assert_allclose(out[times < switch_s - dt], mid, rtol=1e-12)


def test_without_axial_motion_it_is_the_fixed_shaper(schedule):
    """Clock rate 1, constant excitation: the other channels see exactly the fixed filter."""
    shaper = design_multimode('zvd', schedule.reference_frequencies_hz[:1])
    stamps = np.arange(300) / RATE_HZ
    samples = np.zeros((300, 3))
    samples[:, 1] = np.clip(stamps / 0.7, 0.0, 1.0) * 2.0
    samples[:, 2] = np.sin(3.0 * stamps)
    got = stream(trimmed(shaper, schedule, 3), stamps, samples)
    want = stream_fixed(FixedFilter(shaper, 3), stamps, samples)
    assert_allclose(got, want, rtol=0.0, atol=1e-12)


def stream_fixed(f, stamps, samples):
    out = []
    for t, x in zip(stamps, samples, strict=True):
        f.push(float(t), x)
        out.append(f.evaluate(float(t)))
    return np.array(out)


class Fork:
    """q'' + ω₁(a)² (q - q_e(a)) = 0 with q_e = 1 / ω₁(a)²: the paper's first mode, undamped.

    Stepped exactly over each zero-order-hold interval of the applied command.
    """

    def __init__(self):
        self.q = 1.0 / (2.0 * math.pi * F0_HZ) ** 2
        self.v = 0.0

    def step(self, accel, dt):
        w = 2.0 * math.pi * float(law_hz(accel))
        d = self.q - 1.0 / w**2
        c, s = math.cos(w * dt), math.sin(w * dt)
        self.q, self.v = 1.0 / w**2 + d * c + self.v / w * s, -d * w * s + self.v * c

    def amplitude(self, accel):
        w = 2.0 * math.pi * float(law_hz(accel))
        return math.hypot(self.q - 1.0 / w**2, self.v / w)


def residual(commands, final, dt):
    fork = Fork()
    for a in commands:
        fork.step(a, dt)
    for _ in range(50):  # the command holds its final value
        fork.step(final, dt)
    return fork.amplitude(final)


@pytest.mark.parametrize(('accel', 'ramp_s'), [(10.576, 1.0), (40.0, 0.5)])
def test_scheduled_zv_cancels_what_the_fixed_zv_leaves(schedule, accel, ramp_s):
    """On the single-mode fork, scheduled ZV leaves under a tenth of fixed ZV's residual."""
    dt = 1.0 / RATE_HZ
    stamps = np.arange(int((ramp_s + 2.0) * RATE_HZ)) * dt
    raw = np.clip(stamps / ramp_s, 0.0, 1.0) * accel
    shaper = design_shaper('zv', F0_HZ)
    fixed = stream_fixed(FixedFilter(shaper, 1), stamps, raw[:, None])[:, 0]
    # the split and the clock alone (the velocity trim is tested below)
    scheduled = stream(ScheduledFilter(shaper, schedule, 1), stamps, raw)[:, 0]
    assert scheduled[-1] == pytest.approx(accel, rel=1e-12)  # final value exact
    none_r, fixed_r = residual(raw, accel, dt), residual(fixed, accel, dt)
    sched_r = residual(scheduled, accel, dt)
    print(f'a {accel} ramp {ramp_s}: fixed ZV {fixed_r / none_r:.3%}, scheduled ZV '
          f'{sched_r / none_r:.3%} of unshaped')
    assert sched_r <= 0.1 * fixed_r


def test_final_value_is_exact_on_every_channel(schedule):
    shaper = design_multimode('zv', schedule.reference_frequencies_hz[:1])
    stamps = np.arange(250) / RATE_HZ
    up = np.clip(stamps / 0.4, 0.0, 1.0) - np.clip((stamps - 0.9) / 0.4, 0.0, 1.0)
    samples = np.stack([30.0 * up, -2.0 * up, 0.5 * up + 1.0], axis=1)
    f = trimmed(shaper, schedule, 3)
    stream(f, stamps, samples)
    t = stamps[-1]
    while t < f.tail_end_s + 0.5:  # keep outputting, as the node's tail does
        t += 1.0 / RATE_HZ
        y = f.output(t)
    assert f.settled(t)
    assert_allclose(y, samples[-1], rtol=0.0, atol=1e-12)


@pytest.mark.parametrize('trim', [False, True])
def test_tail_end_is_where_the_output_stops_changing(schedule, trim):
    shaper = design_shaper('zv', schedule.reference_frequencies_hz[0])
    f = trimmed(shaper, schedule, 1, trim=trim)
    stamps = np.arange(60) / RATE_HZ
    stream(f, stamps, np.clip(stamps / 0.5, 0.0, 1.0) * 30.0)
    t, outputs = stamps[-1], []
    while t < f.tail_end_s:  # asked again after every output, as shaper_node does
        t += 1.0 / RATE_HZ
        outputs.append(f.output(t)[0])
    assert outputs[-1] == pytest.approx(30.0, rel=1e-12)
    assert f.settled(t) and f.output(t + 0.3)[0] == outputs[-1]
    # like the fixed filter's, the move's tail ends a shaper duration (real time at the final
    # level) after the last change of the raw command (0.5 s; constant samples follow), and
    # the split correction with it; with the trim, the settle trim follows: one period of
    # mode 1 at the level, shaped likewise
    real_s = shaper.duration_s * schedule.reference_frequencies_hz[0] / law_hz(30.0)
    trim_s = (1.0 / law_hz(30.0) + real_s) if trim else 0.0
    assert f.n_trims == int(trim)
    assert t == pytest.approx(0.5 + real_s + trim_s, abs=2.0 / RATE_HZ)


def test_a_late_input_rewinds_provisional_outputs(schedule):
    shaper = design_shaper('zv', schedule.reference_frequencies_hz[0])
    stamps = np.arange(40) / RATE_HZ
    raw = np.clip(stamps / 0.3, 0.0, 1.0) * 20.0
    a, b = trimmed(shaper, schedule, 1), trimmed(shaper, schedule, 1)
    stream(a, stamps, raw)
    stream(b, stamps, raw)
    a.output(stamps[-1] + 0.01)  # both applied the output stamped before the late sample
    for k in range(1, 6):  # b: a stalled node's tail, then the late sample
        b.output(stamps[-1] + 0.01 * k)
    late = stamps[-1] + 0.02  # supersedes b's outputs stamped at or after it
    for f in (a, b):
        f.push(late, [25.0])
    assert_allclose([b.output(late + 0.01 * k) for k in range(60)],
                    [a.output(late + 0.01 * k) for k in range(60)], rtol=1e-12)


def test_copies_are_independent_and_bad_samples_change_nothing(schedule):
    shaper = design_shaper('zv', schedule.reference_frequencies_hz[0])
    f = trimmed(shaper, schedule, 1)
    stream(f, [0.0, 0.01], [5.0, 6.0])
    snapshot = f.copy()
    for stamp, sample in ((0.01, [1.0]), (math.nan, [1.0]), (0.02, [math.inf]),
                          (0.02, [1.0, 2.0])):
        with pytest.raises(SampleError):
            f.push(stamp, sample)
    stream(f, [0.02, 0.03], [7.0, 8.0])
    assert snapshot.level[0] == 6.0 and f.level[0] == 8.0
    assert snapshot.output(0.05)[0] != f.output(0.05)[0]
    with pytest.raises(SampleError, match=r'^t_s'):
        f.output(0.02)


def test_clamped_inputs_are_counted(schedule):
    f = trimmed(design_shaper('zv', F0_HZ), schedule, 1)
    stream(f, [0.0, 0.01, 0.02], [10.0, 60.0, 10.0])
    assert f.n_clamped >= 1
    clean = trimmed(design_shaper('zv', F0_HZ), schedule, 1)
    stream(clean, [0.0, 0.01], [10.0, 20.0])
    assert clean.n_clamped == 0


# --------------------------------------------------------------------------- the stream

def test_stream_switches_to_the_schedule_at_rest_like_a_fresh_filter(schedule):
    fixed = design_shaper('zv', F0_HZ)
    s = ShapingStream(fixed, 1)
    stream(s, [0.0, 0.01], [0.0, 0.0])
    s.change(fixed, schedule, 0.01)
    assert s.scheduled
    stamps = 0.02 + np.arange(150) / RATE_HZ
    raw = np.clip((stamps - 0.02) / 0.5, 0.0, 1.0) * 10.576
    fresh = trimmed(fixed, schedule, 1)
    fresh.commit(0.01, [0.0])
    assert_allclose(stream(s, stamps, raw), stream(fresh, stamps, raw), rtol=0.0, atol=1e-12)


def test_stream_switch_mid_move_is_continuous_and_reaches_the_final_value(schedule):
    fixed = design_shaper('zv', F0_HZ)
    s = ShapingStream(fixed, 1)
    stamps = np.arange(400) / RATE_HZ
    raw = 20.0 * np.clip(stamps / 1.0, 0.0, 1.0)
    out = []
    for t, x in zip(stamps, raw, strict=True):
        if t == 0.5:
            s.change(fixed, schedule, t)
        if t == 2.0:
            s.change(design_shaper('zvd', F0_HZ), None, t)
        s.push(t, [x])
        out.append(s.output(t)[0])
    steps = np.abs(np.diff(out))
    assert steps.max() <= 1.5 * np.abs(np.diff(raw)).max()  # no jump at either change
    assert out[-1] == pytest.approx(20.0, rel=1e-12)
    assert not s.scheduled


def test_stream_keeps_the_velocity_exact_handover_between_fixed_shapers():
    old, new = design_shaper('zv', 1.0), design_shaper('zvd', 1.6)
    s, f = ShapingStream(old, 1), FixedFilter(old, 1)
    stamps = np.arange(300) / RATE_HZ
    raw = np.clip(stamps, 0.0, 1.0) - np.clip(stamps - 1.5, 0.0, 1.0)
    got, want = [], []
    for t, x in zip(stamps, raw, strict=True):
        if t == 0.7:
            s.change(new, None, t)
            f.change_shaper(new, t)
        s.push(t, [x])
        f.push(t, [x])
        got.append(s.output(t)[0])
        want.append(f.evaluate(t)[0])
    assert_allclose(got, want, rtol=0.0, atol=0.0)
    with pytest.raises(SampleError, match=r'^stamp_s'):
        s.push(stamps[-1], [0.0])


def test_copies_rewind_independently(schedule):
    """Two snapshots that take the same late sample give the same answers."""
    shaper = design_shaper('zv', F0_HZ)
    f = trimmed(shaper, schedule, 1)
    stamps = np.arange(40) / RATE_HZ
    stream(f, stamps, np.clip(stamps / 0.3, 0.0, 1.0) * 20.0)
    for k in range(1, 6):  # a provisional tail, then two snapshots of it
        f.output(stamps[-1] + 0.01 * k)
    a, b = f.copy(), f.copy()
    late = stamps[-1] + 0.02
    for g in (a, b):
        g.push(late, [25.0])
    assert_allclose([a.output(late + 0.01 * k) for k in range(80)],
                    [b.output(late + 0.01 * k) for k in range(80)], rtol=0.0, atol=0.0)


# ------------------------------------------------------------------- with the trim composed on
# (the trim stage's own tests: test_velocity_trim.py)

def closed_move(accel, ramp_s, rest_s=4.0):
    """Trapezoid 0 -> accel -> 0 (ramps of ramp_s, 0.5 s plateau), then rest: stamps, raw."""
    stamps = np.arange(int((2.0 * ramp_s + 0.5 + rest_s) * RATE_HZ)) / RATE_HZ
    up = np.clip(stamps / ramp_s, 0.0, 1.0) - np.clip((stamps - ramp_s - 0.5) / ramp_s, 0.0, 1.0)
    return stamps, accel * up


@pytest.mark.parametrize(('accel', 'ramp_s'), [(10.576, 1.0), (40.0, 0.5)])
def test_the_trim_makes_a_closed_move_velocity_exact(schedule, accel, ramp_s):
    """Back at rest the velocity is the fixed shaper's to rounding; without the trim it is not."""
    dt = 1.0 / RATE_HZ
    stamps, raw = closed_move(accel, ramp_s)
    shaper = design_shaper('zv', F0_HZ)
    fixed = stream_fixed(FixedFilter(shaper, 1), stamps, raw[:, None])[:, 0]
    trimmed = VelocityTrim(ScheduledFilter(shaper, schedule, 1))
    out = stream(trimmed, stamps, raw)[:, 0]
    free = stream(ScheduledFilter(shaper, schedule, 1), stamps, raw)[:, 0]
    speed = float(np.sum(raw) * dt)
    error, free_error = (float(np.sum(y - fixed) * dt) for y in (out, free))
    print(f'a {accel} ramp {ramp_s}: velocity off by {free_error:.3g} m/s without the trim, '
          f'{error:.2g} with it ({trimmed.n_trims} trims), of {speed:.1f} m/s')
    assert abs(free_error) >= 1e-3 * speed  # the split and the clock do cost velocity
    assert abs(error) <= 1e-10 * speed
    assert trimmed.n_trims >= 1 and trimmed.settled(stamps[-1])
    assert out[-1] == pytest.approx(0.0, abs=1e-12)
    assert abs(trimmed.velocity_balance(stamps[-1])[0]) <= 1e-9
    # the trim costs residual, but the scheduled ZV still beats the fixed one by far
    fixed_r, trimmed_r = residual(fixed, 0.0, dt), residual(out, 0.0, dt)
    assert trimmed_r <= 0.3 * fixed_r


def test_the_stream_switches_the_trim_live(schedule):
    stamps, raw = closed_move(20.0, 0.5)
    s = ShapingStream(design_shaper('zv', F0_HZ), 1, schedule=schedule)
    assert s.velocity_trim
    s.velocity_trim = False
    out = stream(s, stamps, raw)
    assert s.n_trims == 0 and out[-1, 0] == pytest.approx(0.0, abs=1e-12)
    s.velocity_trim = True
    more = stamps[-1] + np.arange(1, 400) / RATE_HZ
    stream(s, more, np.zeros(more.size))
    assert s.n_trims >= 1  # the balance left is trimmed once it is on again


def test_the_stream_counts_a_clamped_output_once_while_parts_overlap(schedule):
    shaper = design_shaper('zv', F0_HZ)
    s = ShapingStream(shaper, 1, schedule=schedule, velocity_trim=False)
    stamps = np.arange(100) / RATE_HZ
    out = stream(s, stamps, np.full(100, 60.0))  # beyond the table's 48.15 m/s^2
    assert out[-1, 0] == pytest.approx(60.0)
    before = s.n_clamped
    other = FrequencySchedule(schedule.accelerations_mps2, schedule.frequencies_hz * 1.01)
    s.change(design_shaper('zv', F0_HZ * 1.01), other, stamps[-1])  # a new table: parts overlap
    stream(s, stamps[-1] + np.arange(1, 11) / RATE_HZ, np.full(10, 60.0))
    assert s.n_clamped - before == 20  # ten samples, ten outputs, each counted once
