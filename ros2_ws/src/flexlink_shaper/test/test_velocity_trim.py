"""VelocityTrim: the settle trim as a stage composed onto the scheduled filter."""

import math

import numpy as np
import pytest
from flexlink_shaper.errors import SampleError, ShaperConfigError
from flexlink_shaper.scheduled_filter import ScheduledFilter
from flexlink_shaper.shapers import design_shaper
from flexlink_shaper.velocity_trim import Trim, VelocityTrim
from numpy.testing import assert_allclose

# The κ = 0.10 fork of the paper (the `schedule` fixture: conftest.py).
F0_HZ = 1.4606  # first mode at rest [Hz]
RATE_HZ = 100.0  # command rate [Hz]


def ramp_and_hold(f, level=20.0, ramp_s=0.3, rest_s=3.0):
    """Push a ramp to `level` and answer every sample, then answer the tail; return outputs."""
    out = []
    stamps = np.arange(int((ramp_s + rest_s) * RATE_HZ)) / RATE_HZ
    for t in stamps:
        f.push(float(t), [level * min(1.0, t / ramp_s)])
        out.append(f.output(float(t)))
    return np.array(out)


def test_a_step_is_trimmed_in_the_tail_to_the_lag_at_its_level(schedule):
    """Sparse input (one step, then only the node's tail): the balance ends at zero."""
    shaper = design_shaper('zv', F0_HZ)
    f = VelocityTrim(ScheduledFilter(shaper, schedule, 1))
    f.push(0.0, [30.0])
    t = 0.0
    while t < f.tail_end_s:
        t += 1.0 / RATE_HZ
        y = f.output(t)[0]
    assert y == pytest.approx(30.0, rel=1e-12) and f.n_trims >= 1
    # the lag is the one a slow move to 30 m/s^2 has: centroid x the clock's slowing
    lag = shaper.centroid_s * schedule.lag_integral(30.0) + 30.0 * 0.5 / RATE_HZ
    assert lag > shaper.centroid_s * 30.0  # slower than at rest
    assert abs(f.velocity_balance(t)[0]) <= 1e-9
    assert 30.0 * t - sum_held_outputs(f, t) == pytest.approx(lag, rel=1e-9)


def sum_held_outputs(f, t):
    """The output's integral from the first sample to t (what the balance integrates)."""
    return float(f.filter.output_integral(t)[0])


def test_a_late_input_supersedes_a_trim_in_the_provisional_tail(schedule):
    shaper = design_shaper('zv', F0_HZ)
    f = VelocityTrim(ScheduledFilter(shaper, schedule, 1))
    f.push(0.0, [20.0])
    t = 0.0
    while not f.n_trims:
        t += 1.0 / RATE_HZ
        f.output(t)
    late = t + 0.5 / RATE_HZ
    quick = f.copy()  # the late sample came in time: no provisional outputs after the trim
    for k in range(1, 11):  # the trim runs in the provisional tail
        f.output(t + k / RATE_HZ)
    for g in (f, quick):
        g.push(late, [5.0])
    assert_allclose([f.output(late + k / RATE_HZ) for k in range(300)],
                    [quick.output(late + k / RATE_HZ) for k in range(300)], rtol=1e-12)


def test_disabled_it_is_the_scheduled_filter_alone_to_the_bit(schedule):
    """enabled=False adds nothing: no split correction, no trim, the same numbers."""
    shaper = design_shaper('zv', F0_HZ)
    alone, staged = ScheduledFilter(shaper, schedule, 1), VelocityTrim(
        ScheduledFilter(shaper, schedule, 1), enabled=False)
    for f in (alone, staged):
        ramp_and_hold(f)
        f.push(3.3, [5.0])  # and a late sample after a provisional tail
        for k in range(1, 5):
            f.output(3.3 + k / RATE_HZ)
        f.push(3.32, [6.0])
    np.testing.assert_array_equal([staged.output(3.33 + k / RATE_HZ) for k in range(300)],
                                  [alone.output(3.33 + k / RATE_HZ) for k in range(300)])
    assert staged.n_trims == 0 and staged.tail_end_s == alone.tail_end_s


def test_it_switches_the_filters_split_correction_with_itself(schedule):
    shaper = design_shaper('zv', F0_HZ)
    f = VelocityTrim(ScheduledFilter(shaper, schedule, 1))
    assert f.velocity_trim and f.filter.split_correction
    f.velocity_trim = False
    assert not f.filter.split_correction
    assert not VelocityTrim(ScheduledFilter(shaper, schedule, 1),
                            enabled=False).filter.split_correction


def test_it_is_composed_onto_a_fresh_filter_only(schedule):
    scheduled = ScheduledFilter(design_shaper('zv', F0_HZ), schedule, 1)
    scheduled.push(0.0, [1.0])
    with pytest.raises(ShaperConfigError, match=r'^the scheduled filter must not have taken'):
        VelocityTrim(scheduled)


def test_reading_changes_nothing(schedule):
    """evaluate, settled, tail_end_s and the balance, asked anywhere, leave the outputs alone."""
    shaper = design_shaper('zv', F0_HZ)
    plain, probed = (VelocityTrim(ScheduledFilter(shaper, schedule, 1)) for _ in range(2))
    got, want = [], []
    stamps = np.arange(400) / RATE_HZ
    for t in stamps:
        x = [20.0 * min(1.0, t / 0.3)]
        for f in (plain, probed):
            f.push(float(t), x)
        for ahead_s in (0.7, 0.004, 0.0):
            first = probed.evaluate(t + ahead_s)
            np.testing.assert_array_equal(probed.evaluate(t + ahead_s), first)
            probed.settled(t + ahead_s)
            probed.velocity_balance(t + ahead_s)
        assert probed.tail_end_s == plain.tail_end_s
        want.append(plain.output(float(t)))
        got.append(probed.output(float(t)))
    np.testing.assert_array_equal(got, want)
    assert probed.n_trims == plain.n_trims >= 1


def test_the_tail_end_covers_the_trim_in_force(schedule):
    f = VelocityTrim(ScheduledFilter(design_shaper('zv', F0_HZ), schedule, 1))
    f.push(0.0, [30.0])
    t = 0.0
    while not f.n_trims:
        t += 1.0 / RATE_HZ
        f.output(t)
    assert not f.settled(t) and f.filter.settled(t)  # the filter is done, the trim is not
    end_s = f.tail_end_s
    assert end_s > t
    while t < f.tail_end_s:
        t += 1.0 / RATE_HZ
        y = f.output(t)
    assert f.settled(t) and f.output(t + 1.0)[0] == y[0]
    assert t == pytest.approx(end_s, abs=1.0 / RATE_HZ)


def test_bad_times_are_refused_like_the_filters(schedule):
    f = VelocityTrim(ScheduledFilter(design_shaper('zv', F0_HZ), schedule, 1))
    f.push(1.0, [1.0])
    for bad in (math.nan, 0.5):
        with pytest.raises(SampleError, match=r'^t_s'):
            f.evaluate(bad)
    with pytest.raises(SampleError, match=r'^stamp_s'):
        f.push(1.0, [2.0])
    assert_allclose(f.level, [1.0])
    assert f.last_stamp_s == 1.0


def test_trim_mean_is_numpys_clipped_spans_bit_for_bit():
    """The held trim's mean: each span clip(end - start - d_i, 0, width) as numpy clips it."""
    rng = np.random.default_rng(8)
    for _ in range(3000):
        k = int(rng.integers(1, 10))
        delays = np.sort(rng.choice([0.0, -0.0, 0.25, 0.5], k) + rng.uniform(0.0, 0.5, k)
                         * (rng.random(k) < 0.7))
        width = float(rng.choice([0.5, 0.25, 0.7259]))
        trim = Trim(float(rng.uniform(0.0, 2.0)), rng.normal(size=3), width,
                    rng.dirichlet(np.ones(k)), delays)
        # times on, just before and after the impulses' edges, and far from them
        edges = trim.start_s + np.concatenate([delays, delays + width])
        t_s = float(rng.choice(np.concatenate([edges, np.nextafter(edges, -np.inf),
                                               rng.uniform(-1.0, 4.0, 4)])))
        period_s = float(rng.choice([1e-3, 4e-3, 0.25, width]))
        spans = np.minimum(np.maximum(
            np.array([[t_s + period_s - trim.start_s], [t_s - trim.start_s]]) - delays, 0.0),
            width)
        expected = trim.height * ((float(trim.amplitudes @ spans[0])
                                   - float(trim.amplitudes @ spans[1])) / period_s)
        assert trim.mean(t_s, period_s).tobytes() == expected.tobytes()
