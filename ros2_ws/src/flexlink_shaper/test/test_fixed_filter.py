"""Unit tests of the streaming scatter-form filter and the batch shaper."""

import math

import numpy as np
import pytest
from flexlink_shaper.batch import raw_knots, shape_batch
from flexlink_shaper.errors import SampleError, ShaperConfigError
from flexlink_shaper.fixed_filter import FixedFilter, apply, handover_impulses
from flexlink_shaper.sensitivity import residual_vibration, vibration_phasor
from flexlink_shaper.shapers import Shaper, design_multimode, design_shaper
from numpy.testing import assert_allclose

EI2_TWO_MODES = design_multimode('ei2', [1.46, 9.15], [0.02], 0.05)


def _irregular_trajectory(n, channels, seed=3):
    """Random-ish multi-channel samples with irregular stamps and two gaps beyond 0.05 s."""
    rng = np.random.default_rng(seed)
    stamps = np.cumsum(rng.uniform(0.001, 0.03, n))
    stamps[n // 3:] += 0.4
    stamps[2 * n // 3:] += 2.0
    samples = np.cumsum(rng.normal(size=(n, channels)), axis=0)
    return stamps, samples


@pytest.mark.parametrize('shaper', [EI2_TWO_MODES, design_shaper('zvd', 3.3, 0.1),
                                    Shaper.identity()])
def test_streaming_equals_batch(shaper):
    stamps, samples = _irregular_trajectory(1500, 4)
    level = np.array([0.5, -1.0, 2.0, 0.0])
    state = FixedFilter(shaper, 4, max_interp_gap_s=0.05, level=level)
    y_stream, _ = apply(stamps, samples, state)
    y_batch = shape_batch(stamps, samples, shaper, max_interp_gap_s=0.05, level=level)
    scale = np.max(np.abs(samples))
    assert_allclose(y_stream, y_batch, rtol=0, atol=1e-12 * scale)


def test_streaming_equals_batch_between_samples_and_in_the_tail():
    stamps, samples = _irregular_trajectory(400, 2, seed=8)
    state = FixedFilter(EI2_TWO_MODES, 2)
    t_eval, y_stream = [], []
    for k in range(stamps.size):
        state.push(stamps[k], samples[k])
        nxt = stamps[k + 1] if k + 1 < stamps.size else state.tail_end_s + 0.5
        for t in np.linspace(stamps[k], nxt, 4, endpoint=False):
            t_eval.append(t)
            y_stream.append(state.evaluate(t))
    y_batch = shape_batch(stamps, samples, EI2_TWO_MODES, times_s=t_eval)
    assert_allclose(np.array(y_stream), y_batch, rtol=0,
                    atol=1e-12 * np.max(np.abs(samples)))


@pytest.mark.parametrize('shaper', [EI2_TWO_MODES, design_shaper('zv', 1.37),
                                    design_shaper('ei3', 7.0, 0.1), Shaper.identity()])
def test_fir_batch_equals_interp_batch_and_stream_on_a_uniform_grid(shaper):
    """The FFT fractional-delay kernel computes the same model (level and first step too)."""
    stamps = 3.0 + np.arange(4000) * 0.001
    rng = np.random.default_rng(11)
    samples = np.cumsum(rng.normal(scale=0.01, size=(4000, 3)), axis=0) + 1.0
    level = [0.2, 0.0, -0.3]
    fir = shape_batch(stamps, samples, shaper, level=level, method='fir')
    interp = shape_batch(stamps, samples, shaper, level=level, method='interp')
    stream, _ = apply(stamps, samples, FixedFilter(shaper, 3, level=level))
    assert_allclose(fir, interp, rtol=0, atol=1e-12)
    assert_allclose(stream, interp, rtol=0, atol=1e-12)
    assert_allclose(shape_batch(stamps, samples, shaper, level=level), fir, rtol=0, atol=0)


def test_fir_batch_needs_a_uniform_grid_of_ramps():
    stamps, samples = _irregular_trajectory(100, 1)
    with pytest.raises(SampleError, match=r"^method='fir' needs stamps on a uniform grid"):
        shape_batch(stamps, samples, EI2_TWO_MODES, method='fir')
    with pytest.raises(SampleError, match=r"^method='fir'"):  # 0.1 s gaps are steps
        shape_batch(np.arange(10) * 0.1, np.ones(10), EI2_TWO_MODES, method='fir')


def test_batch_keeps_one_dimensional_input():
    stamps = np.arange(50) * 0.01
    y = shape_batch(stamps, np.ones(50), design_shaper('zv', 5.0))
    assert y.shape == (50,)
    assert_allclose(y[-1], 1.0)


def _effective_residual(stamps, output, freq_hz):
    """Residual at freq_hz of the sampled output treated as impulses of its increments."""
    increments = np.diff(output, prepend=0.0)
    return float(residual_vibration(increments / np.sum(increments), stamps - stamps[0],
                                    freq_hz))


def test_fractional_delays_are_honoured():
    """ZV at 1.37 Hz: T = 0.36496 s falls between 100 Hz samples; interpolation keeps it."""
    freq_hz, dt_s = 1.37, 0.01
    stamps = np.arange(200) * dt_s
    command = (stamps >= 0.1).astype(float)  # a one-sample ramp between 0.09 s and 0.10 s
    exact = design_shaper('zv', freq_hz)
    assert (exact.times_s[1] / dt_s) % 1.0 == pytest.approx(0.496, abs=1e-3)
    y, _ = apply(stamps, command, FixedFilter(exact, 1))
    assert _effective_residual(stamps, y[:, 0], freq_hz) <= 0.005  # measured 0.05 %
    # the same delay rounded to the sample grid leaves 2.1 % at the design frequency
    rounded = Shaper(exact.amplitudes, np.round(exact.times_s / dt_s) * dt_s)
    y_rounded, _ = apply(stamps, command, FixedFilter(rounded, 1))
    assert _effective_residual(stamps, y_rounded[:, 0], freq_hz) > 0.005


#: 400 Hz: every impulse and handover delay of the shapers below is a multiple of 2.5 ms, so
#: the output sampled at the stamps is the piecewise-linear scatter model with all its kinks,
#: and the trapezoid rule integrates it exactly (velocity to rounding, not to O(dt²)).
MOTION_DT_S = 0.0025
MOTION_STAMPS_S = np.arange(0.0, 14.0, MOTION_DT_S)
#: accel ramp up 1 s, hold 1 s, ramp down 1 s, then zeros; the raw velocity ends at 2.0 m/s
MOTION_ACCEL = np.interp(MOTION_STAMPS_S, [0.0, 1.0, 2.0, 3.0], [0.0, 1.0, 1.0, 0.0])
GRID_ALIGNED = {
    'zv1.0': design_shaper('zv', 1.0),  # T = 0.5 s
    'zv1.6': design_shaper('zv', 1.6),  # T = 0.3125 s
    'ei2_1.6': design_shaper('ei2', 1.6),  # T = k 0.3125 s (undamped: half periods)
    'ei2_1.6+zv2.0': design_multimode(['ei2', 'zv'], [1.6, 2.0]),
    'mzv1.5': design_shaper('mzv', 1.5),  # T = k 0.25 s
    'none': Shaper.identity(),
}


def _stream_with_change(old, new, switch_s, handover_s=None):
    """Stream the motion, change the shaper right after the sample at switch_s."""
    state = FixedFilter(old, 1)
    y = np.empty(MOTION_STAMPS_S.size)
    for k, stamp in enumerate(MOTION_STAMPS_S):
        state.push(stamp, [MOTION_ACCEL[k]])
        if abs(stamp - switch_s) < 0.5 * MOTION_DT_S:
            before = state.evaluate(stamp)
            state.change_shaper(new, stamp, handover_s)
            assert_allclose(state.evaluate(stamp), before, atol=1e-15)  # no jump
        y[k] = state.evaluate(stamp)[0]
    # settled long before the stream ends, so the integrals below are final values
    assert np.all(y[MOTION_STAMPS_S > 10.0] == y[-1])
    return y


@pytest.mark.parametrize('switch_s', [0.905, 1.505])
def test_mid_motion_change_keeps_velocity(switch_s):
    """ZV 1.0 Hz -> 1.6 Hz mid-motion: final accel and velocity exact with the handover."""
    from scipy.integrate import trapezoid
    old, new = GRID_ALIGNED['zv1.0'], GRID_ALIGNED['zv1.6']
    y = _stream_with_change(old, new, switch_s)
    v_raw = trapezoid(MOTION_ACCEL, MOTION_STAMPS_S)  # the raw command is piecewise linear
    assert v_raw == pytest.approx(2.0)
    assert y[-1] == pytest.approx(MOTION_ACCEL[-1], abs=1e-12)
    assert abs(trapezoid(y, MOTION_STAMPS_S) - v_raw) <= 1e-9 * v_raw

    # Without the handover (pure scatter) the velocity error is (τ_new - τ_old) x_s exactly:
    # -0.094 s x 0.905 = -4.2 % of 2 m/s (switch at 0.905 s), -0.094 s x 1.0 = -4.7 % (1.505 s)
    b = int(np.argmin(np.abs(MOTION_STAMPS_S - switch_s)))
    x_s = MOTION_ACCEL[b]
    scatter = (shape_batch(MOTION_STAMPS_S[:b + 1], MOTION_ACCEL[:b + 1], old,
                           times_s=MOTION_STAMPS_S)
               + shape_batch(MOTION_STAMPS_S[b:], MOTION_ACCEL[b:], new, level=[x_s],
                             times_s=MOTION_STAMPS_S) - x_s)
    scatter_error = trapezoid(scatter, MOTION_STAMPS_S) - v_raw
    assert scatter_error == pytest.approx((new.centroid_s - old.centroid_s) * x_s, abs=1e-9)
    assert abs(scatter_error) > 0.04 * v_raw

    # The usual gather form y = Σ A_i x(t - T_i) with the shaper swapped jumps at the swap and
    # leaves -2.3 % (0.905 s) or -4.7 % (1.505 s) of the final velocity; the issue's "about
    # 9 %" is the same 0.094 s lag for a motion whose final velocity is 1 s x the peak accel.
    gather = np.where(MOTION_STAMPS_S < MOTION_STAMPS_S[b],
                      shape_batch(MOTION_STAMPS_S, MOTION_ACCEL, old),
                      shape_batch(MOTION_STAMPS_S, MOTION_ACCEL, new))
    gather_error = trapezoid(gather, MOTION_STAMPS_S) - v_raw
    assert abs(gather_error) > 0.02 * v_raw
    if switch_s < 1.0:  # during the ramp the swap also jumps, by 0.096 m/s² here
        assert np.max(np.abs(np.diff(gather))) > 0.05  # elsewhere samples differ by <= 0.0025


@pytest.mark.parametrize(('old', 'new'), [
    ('none', 'ei2_1.6'),  # enable
    ('zv1.0', 'none'),  # bypass
    ('ei2_1.6+zv2.0', 'mzv1.5'),  # type change
])
def test_bypass_and_type_switch_are_bumpless_and_velocity_exact(old, new):
    from scipy.integrate import trapezoid
    y = _stream_with_change(GRID_ALIGNED[old], GRID_ALIGNED[new], 1.2)
    # continuous: the raw command changes by at most 0.0025 per sample; a jump of the size
    # the step handover would make (x_s A_0 (A_0 - A_0,old) ~ 0.1) would stand out
    assert np.max(np.abs(np.diff(y))) < 4 * MOTION_DT_S
    assert y[-1] == pytest.approx(0.0, abs=1e-12)
    v_raw = trapezoid(MOTION_ACCEL, MOTION_STAMPS_S)
    assert abs(trapezoid(y, MOTION_STAMPS_S) - v_raw) <= 1e-9 * v_raw


@pytest.mark.parametrize(('old', 'new', 'modes'), [
    (design_shaper('zv', 1.0), design_shaper('zv', 1.6), [(1.6, 0.0)]),
    (Shaper.identity(), EI2_TWO_MODES, [(1.46, 0.02), (9.15, 0.02)]),
])
def test_handover_does_not_excite_the_new_modes(old, new, modes):
    """S_new * (S_new - S_old) sums to 0 (no level change), its first moment is τ_new - τ_old
    (the velocity fix), and it has the new shaper's zeros (no vibration at the new modes)."""
    amps, delays = handover_impulses(old, new)
    assert abs(np.sum(amps)) <= 1e-14
    assert amps @ delays == pytest.approx(new.centroid_s - old.centroid_s, abs=1e-14)
    for freq_hz, zeta in modes:
        phasor = vibration_phasor(amps, delays, 2 * math.pi * freq_hz, zeta)
        assert abs(phasor) <= 1e-12


def test_handover_with_steps_jumps_as_derived():
    """handover_s = 0: the output jumps by x_s A0_new (A0_new - A0_old), as documented."""
    new = design_shaper('zv', 1.6, 0.1)
    state = FixedFilter(Shaper.identity(), 1)
    state.push(0.0, [0.0])
    state.push(0.01, [2.0])
    before = state.evaluate(0.02)[0]
    state.change_shaper(new, 0.02, handover_s=0.0)
    a0 = new.amplitudes[0]
    assert state.evaluate(0.02)[0] - before == pytest.approx(2.0 * a0 * (a0 - 1.0))


def test_pending_memory_stays_bounded():
    """Pending increments are dropped once their impulses pass, also across shaper changes."""
    dt_s = 0.001
    shapers = [EI2_TWO_MODES, design_shaper('zv', 2.0), Shaper.identity()]
    state = FixedFilter(shapers[0], 6)
    rng = np.random.default_rng(5)
    longest_s = 2 * EI2_TWO_MODES.duration_s + EI2_TWO_MODES.duration_s  # handover span
    sizes = []
    for k in range(20000):
        t = k * dt_s
        state.push(t, rng.normal(size=6))
        if k % 700 == 0:
            state.change_shaper(shapers[(k // 700) % 3], t)
        sizes.append(state.n_pending)
    assert max(sizes) <= longest_s / dt_s
    assert max(sizes[10000:]) <= 1.2 * max(sizes[:10000])
    quiet = FixedFilter(design_shaper('zv', 2.0), 1)
    for k in range(5000):
        quiet.push(k * dt_s, [math.sin(k)])
    assert quiet.n_pending <= 0.25 / dt_s + 2  # ZV at 2 Hz lasts 0.25 s


@pytest.mark.parametrize(('stamp', 'sample', 'match'), [
    (1.0, [math.nan, 0.0], '^sample must be finite'),
    (1.0, [math.inf, 0.0], '^sample must be finite'),
    (math.nan, [0.0, 0.0], '^stamp_s must be finite'),
    (0.5, [0.0, 0.0], '^stamp_s must be later than the previous sample'),  # duplicate
    (0.4, [0.0, 0.0], '^stamp_s must be later than the previous sample'),  # out of order
    (1.0, [0.0, 0.0, 0.0], '^sample must have 2 channels'),
    (1.0, ['a', 0.0], '^sample must be numbers'),
])
def test_bad_samples_leave_state_unchanged(stamp, sample, match):
    state = FixedFilter(design_shaper('zvd', 2.0), 2)
    for t in (0.3, 0.4, 0.5):
        state.push(t, [t, -t])
    snapshot = (state.evaluate(0.6), state.n_pending, state.last_stamp_s, state.tail_end_s)
    with pytest.raises(SampleError, match=match):
        state.push(stamp, sample)
    assert_allclose(state.evaluate(0.6), snapshot[0], rtol=0, atol=0)
    assert (state.n_pending, state.last_stamp_s, state.tail_end_s) == snapshot[1:]
    state.push(0.6, [1.0, 1.0])  # and the stream goes on


def test_bad_times_and_config_are_rejected():
    state = FixedFilter(design_shaper('zv', 2.0), 1)
    state.push(1.0, [1.0])
    with pytest.raises(SampleError, match=r'^t_s must be >= the newest sample stamp'):
        state.evaluate(0.9)
    with pytest.raises(SampleError, match=r'^stamp_s must be >= the newest sample stamp'):
        state.change_shaper(Shaper.identity(), 0.9)
    with pytest.raises(ShaperConfigError, match=r'^max_interp_gap_s must be in'):
        FixedFilter(Shaper.identity(), 1, max_interp_gap_s=-1.0)
    with pytest.raises(ShaperConfigError, match=r'^n_channels must be >= 1'):
        FixedFilter(Shaper.identity(), 0)
    with pytest.raises(SampleError, match=r'^stamps_s must strictly ascend'):
        shape_batch([0.0, 1.0, 1.0], [0.0, 1.0, 2.0], Shaper.identity())


def test_big_gap_is_a_step():
    """After a gap > max_interp_gap_s the command holds and steps; within it, it ramps."""
    zv = design_shaper('zv', 1.0)  # impulses at 0 s and 0.5 s
    stamps = [0.0, 0.01, 5.0]
    values = [0.0, 0.0, 1.0]
    ramp = (np.array([4.5, 4.75]) - 0.01) / 4.99  # the delayed ramp of the interpolated case
    for gap_s, expected in ((0.05, [0.5, 0.5]), (math.inf, 0.5 + 0.5 * ramp)):
        state = FixedFilter(zv, 1, max_interp_gap_s=gap_s)
        for t, v in zip(stamps, values, strict=True):
            state.push(t, [v])
        assert_allclose([state.evaluate(5.0)[0], state.evaluate(5.25)[0]], expected)
        assert state.evaluate(5.5)[0] == pytest.approx(1.0)
    knot_t, knot_x = raw_knots(stamps, values, max_interp_gap_s=0.05)
    assert_allclose(np.interp([2.0, 4.999999], knot_t, knot_x[0]), [0.0, 0.0])
    assert np.interp(5.0, knot_t, knot_x[0]) == 1.0


def test_tail_end_initial_level_and_copies():
    state = FixedFilter(EI2_TWO_MODES, 1, level=[2.0])
    assert state.tail_end_s == -math.inf
    assert_allclose(state.evaluate(0.0), [2.0])
    state.push(1.0, [3.0])
    assert state.tail_end_s == pytest.approx(1.0 + EI2_TWO_MODES.duration_s)
    end = state.tail_end_s
    assert state.evaluate(end - 0.01)[0] != pytest.approx(3.0)
    assert state.evaluate(end)[0] == pytest.approx(3.0, abs=1e-12)
    assert state.evaluate(end + 10.0)[0] == pytest.approx(3.0, abs=1e-12)
    snapshot = state.copy()
    state.push(1.01, [5.0])
    state.change_shaper(Shaper.identity(), 1.02)
    assert snapshot.last_stamp_s == 1.0 and snapshot.shaper == EI2_TWO_MODES
    y, out = apply([1.1, 1.2], [[0.0], [0.0]], snapshot)
    assert snapshot.last_stamp_s == 1.0 and out.last_stamp_s == 1.2
    assert y.shape == (2, 1)


def test_evaluate_many_is_evaluate_at_each_time():
    shaper = design_multimode('zvd', [1.0, 4.0])
    f = FixedFilter(shaper, 2)
    for k in range(50):
        f.push(0.01 * k, [math.sin(0.1 * k), 0.5 * k])
    times = 0.49 + np.linspace(0.0, 2.0, 17)
    for channel in (0, 1):
        want = [f.evaluate(float(t))[channel] for t in times]
        np.testing.assert_allclose(f.evaluate_many(times, channel), want, rtol=0.0, atol=1e-12)
    f.change_shaper(design_multimode('zv', [1.2]), 0.49)  # a handover in play
    np.testing.assert_allclose(f.evaluate_many(times, 0),
                               [f.evaluate(float(t))[0] for t in times], rtol=0.0, atol=0.0)
    with pytest.raises(SampleError, match=r'^times_s'):
        f.evaluate_many(np.array([0.1]), 0)


def test_a_split_filter_sums_its_row_groups_as_two_filters_do():
    """Rows [0, 2) and [2, 3) of one filter, summed apart, equal two filters bit for bit."""
    stamps, samples = _irregular_trajectory(300, 3)
    both = FixedFilter(EI2_TWO_MODES, 3, level=[1.0, 0.0, 2.0])
    both._split = 2  # package-private: ScheduledFilter's excitation and linear rows
    first = FixedFilter(EI2_TWO_MODES, 2, level=[1.0, 0.0])
    second = FixedFilter(EI2_TWO_MODES, 1, level=[2.0])
    got, want = [], []
    for k, (t, x) in enumerate(zip(stamps, samples, strict=True)):
        if k == 150:  # a handover in play for both groups
            for f in (both, first, second):
                f.change_shaper(design_shaper('zv', 1.3), t)
        both.push(t, x)
        first.push(t, x[:2])
        second.push(t, x[2:])
        got.append(both.evaluate(t))
        want.append(np.concatenate([first.evaluate(t), second.evaluate(t)]))
        ahead = t + np.array([0.01, 0.2])
        got.append(np.concatenate([both.evaluate_many(ahead, c) for c in range(3)]))
        want.append(np.concatenate([first.evaluate_many(ahead, 0), first.evaluate_many(ahead, 1),
                                    second.evaluate_many(ahead, 0)]))
    assert_allclose(np.concatenate(got), np.concatenate(want), rtol=0.0, atol=0.0)
