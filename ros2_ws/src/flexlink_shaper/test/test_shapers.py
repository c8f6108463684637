"""Unit tests of the shaper design core: invariants, defining conditions, closed forms."""

import math
import time

import numpy as np
import pytest
from flexlink_shaper import config, ei
from flexlink_shaper.errors import ShaperConfigError
from flexlink_shaper.sensitivity import insensitivity_range, residual_vibration, vibration_phasor
from flexlink_shaper.shapers import (
    MAX_FREQUENCY_HZ,
    MAX_IMPULSES,
    SHAPER_TABLE,
    Shaper,
    ShaperType,
    convolve,
    design_multimode,
    design_shaper,
    insensitivity_band_hz,
)
from numpy.testing import assert_allclose

FREQ_HZ = 1.46
ZETAS = (0.0, 0.05, 0.2)
TOLERANCES = (0.01, 0.05, 0.1)
EI_HUMPS = {ShaperType.EI: 1, ShaperType.EI2: 2, ShaperType.EI3: 3}
#: residual at the design frequency by definition: 0, V (a hump sits there) or 1 (no shaping)
AT_DESIGN = {ShaperType.NONE: 'one', ShaperType.EI: 'tolerance', ShaperType.EI3: 'tolerance'}
#: how many derivatives of the phasor vanish at the design frequency besides the value
FLAT_ORDERS = {ShaperType.ZVD: 1, ShaperType.ZVDD: 2}


def _omega(freq_hz: float) -> float:
    return 2.0 * math.pi * freq_hz


@pytest.mark.parametrize('v_tol', TOLERANCES)
@pytest.mark.parametrize('zeta', ZETAS)
@pytest.mark.parametrize('kind', list(ShaperType))
def test_invariants(kind, zeta, v_tol):
    """Unit gain, times from 0 ascending, positive impulses."""
    shaper = design_shaper(kind, FREQ_HZ, zeta, v_tol)
    assert_allclose(np.sum(shaper.amplitudes), 1.0, rtol=0, atol=1e-12)
    assert shaper.times_s[0] == 0.0
    assert np.all(np.diff(shaper.times_s) > 0.0)
    assert np.all(shaper.amplitudes > 0.0)
    assert shaper.duration_s == shaper.times_s[-1]


@pytest.mark.parametrize('v_tol', TOLERANCES)
@pytest.mark.parametrize('zeta', ZETAS)
@pytest.mark.parametrize('kind', list(ShaperType))
def test_residual_at_design_frequency(kind, zeta, v_tol):
    """Zero residual at the design frequency, V for EI/EI3 (a hump), 1 without shaping."""
    shaper = design_shaper(kind, FREQ_HZ, zeta, v_tol)
    at_design = float(shaper.residual(FREQ_HZ, zeta))
    expected = {'one': 1.0, 'tolerance': v_tol}.get(AT_DESIGN.get(kind, ''), 0.0)
    assert abs(at_design - expected) <= 1e-9
    omega = _omega(FREQ_HZ)
    if AT_DESIGN.get(kind) == 'tolerance':  # the hump is a maximum: zero slope
        p0 = vibration_phasor(shaper.amplitudes, shaper.times_s, omega, zeta)
        p1 = vibration_phasor(shaper.amplitudes, shaper.times_s, omega, zeta, order=1)
        slope = float(np.real(np.conj(p0) * p1)) / abs(p0) * omega  # d|P|/d ln ω
        assert abs(slope) <= 1e-9
    for order in range(1, FLAT_ORDERS.get(kind, 0) + 1):  # ZVD, ZVDD: derivatives vanish
        derivative = vibration_phasor(shaper.amplitudes, shaper.times_s, omega, zeta, order)
        assert abs(derivative) * omega**order <= 1e-9


def _extrema_in_band(shaper, zeta, v_tol):
    """Locate the residual's local maxima and minima inside the band numerically."""
    from scipy.optimize import minimize_scalar
    low_hz, high_hz = insensitivity_range(shaper.amplitudes, shaper.times_s, FREQ_HZ, zeta,
                                          v_tol * (1 + 1e-6))
    # with heavy damping the residual may stay below V at all high frequencies (high_hz = inf)
    grid = np.linspace(low_hz, min(high_hz, 4.0 * FREQ_HZ), 4001)
    values = shaper.residual(grid, zeta)
    maxima, minima = [], []
    for k in range(1, grid.size - 1):
        neighbours = values[k - 1], values[k + 1]
        for sign, found in ((-1.0, maxima), (1.0, minima)):
            if all(sign * values[k] <= sign * v for v in neighbours):
                res = minimize_scalar(lambda f, s=sign: s * float(shaper.residual(f, zeta)),
                                      bounds=(grid[k - 1], grid[k + 1]), method='bounded',
                                      options={'xatol': 1e-12})
                found.append(float(shaper.residual(res.x, zeta)))
    return np.array(maxima), np.array(minima)


@pytest.mark.parametrize('v_tol', TOLERANCES)
@pytest.mark.parametrize('zeta', ZETAS)
@pytest.mark.parametrize('kind', list(EI_HUMPS))
def test_ei_humps_equal_tolerance(kind, zeta, v_tol):
    """Inside the band: n humps, each equal to V; n + 1 exact zeros between and around them."""
    shaper = design_shaper(kind, FREQ_HZ, zeta, v_tol)
    maxima, minima = _extrema_in_band(shaper, zeta, v_tol)
    humps = maxima[np.abs(maxima - v_tol) <= 1e-7 * v_tol]
    assert humps.size == EI_HUMPS[kind]
    # other lobes only exist when damping keeps the band open above (all below V)
    assert np.all(maxima <= v_tol * (1 + 1e-7))
    assert np.sum(minima <= 1e-6 * v_tol) == EI_HUMPS[kind] + 1


@pytest.mark.parametrize('zeta', ZETAS)
def test_zv_zvd_zvdd_closed_forms(zeta):
    """Singer & Seering 1990 with damping: K = exp(-ζπ/√(1-ζ²)), half damped periods."""
    k = math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))
    half_s = 0.5 / (FREQ_HZ * math.sqrt(1 - zeta**2))
    for kind, amps in ((ShaperType.ZV, [1, k]), (ShaperType.ZVD, [1, 2 * k, k**2]),
                       (ShaperType.ZVDD, [1, 3 * k, 3 * k**2, k**3])):
        shaper = design_shaper(kind, FREQ_HZ, zeta)
        assert_allclose(shaper.amplitudes, np.array(amps) / np.sum(amps), rtol=1e-13)
        assert_allclose(shaper.times_s, half_s * np.arange(len(amps)), rtol=1e-13)


@pytest.mark.parametrize('zeta', ZETAS)
def test_mzv_matches_klipper_form(zeta):
    """MZV: A = [1 - 1/√2, (√2 - 1) K, (1 - 1/√2) K²], T = [0, 3/8, 3/4] t_d (Klipper)."""
    df = math.sqrt(1 - zeta**2)
    k = math.exp(-0.75 * zeta * math.pi / df)
    a1 = 1 - 1 / math.sqrt(2)
    amps = np.array([a1, (math.sqrt(2) - 1) * k, a1 * k * k])
    shaper = design_shaper('mzv', FREQ_HZ, zeta)
    assert_allclose(shaper.amplitudes, amps / amps.sum(), rtol=1e-13)
    assert_allclose(shaper.times_s, np.array([0, 0.375, 0.75]) / (FREQ_HZ * df), rtol=1e-13)


@pytest.mark.parametrize('v_tol', (0.001, 0.01, 0.05, 0.1))
def test_ei2_undamped_matches_paper_eq_33_35(v_tol):
    """Shin & Rhim 2015 eq. 33-35 (typos fixed, see ei._seed_undamped): the ζ = 0 design."""
    x = (v_tol**2 * (math.sqrt(1 - v_tol**2) + 1)) ** (1 / 3)
    c0 = (3 * x**2 + 2 * x + 3 * v_tol**2) / (16 * x)
    c1 = 0.5 - c0
    delta_t_s = math.pi / _omega(FREQ_HZ)  # eq. 35
    shaper = design_shaper('ei2', FREQ_HZ, 0.0, v_tol)
    assert_allclose(shaper.amplitudes, [c0, c1, c1, c0], rtol=1e-10)
    assert_allclose(shaper.times_s, delta_t_s * np.arange(4), rtol=1e-10, atol=1e-14)


@pytest.mark.parametrize('n_humps', (1, 2, 3))
@pytest.mark.parametrize('v_tol', (1e-4, 0.05, 0.1))
def test_undamped_closed_forms_satisfy_defining_equations(n_humps, v_tol):
    """The closed-form seeds (EI 1994, EI2/EI3 1997) already solve the ζ = 0 conditions."""
    amps, times, ratios = ei._seed_undamped(n_humps, v_tol)
    x = np.concatenate([amps[:-1], times[1:], ratios])
    assert np.max(np.abs(ei._equations(x, n_humps, 0.0, v_tol))) < 1e-12
    assert ei._is_valid(x, n_humps)


def test_ei_close_to_singhose_curve_fit():
    """EI at V = 5 %: within the accuracy of Singhose's damped curve fit (Klipper's copy)."""
    v = 0.05
    for zeta in (0.05, 0.1, 0.2):
        a1 = (0.24968 + 0.24961 * v) + ((0.80008 + 1.23328 * v)
                                        + (0.49599 + 3.17316 * v) * zeta) * zeta
        a3 = (0.25149 + 0.21474 * v) + ((-0.83249 + 1.41498 * v)
                                        + (0.85181 - 4.90094 * v) * zeta) * zeta
        shaper = design_shaper('ei', 1.0, zeta, v)
        assert_allclose(shaper.amplitudes, [a1, 1 - a1 - a3, a3], atol=3e-3)
        # The fit pins the last impulse at one damped period; it is only approximate there
        # (at ζ = 0.2 its hump sits at 0.989 f with 4.95 %, its zeros at 3e-4): the exact
        # design is 1.1 % shorter.
        assert_allclose(shaper.duration_s, 1 / math.sqrt(1 - zeta**2), rtol=1.5e-2)


@pytest.mark.parametrize('kind', list(EI_HUMPS))
def test_table_limits_are_reachable(kind):
    """Every corner of the table's (ζ, V) rectangle solves; beyond it the design is refused."""
    spec = SHAPER_TABLE[kind]
    assert spec.tolerance_range is not None
    for v_tol in spec.tolerance_range:
        for zeta in (0.0, spec.max_damping_ratio):
            design_shaper(kind, FREQ_HZ, zeta, v_tol)
    with pytest.raises(ShaperConfigError, match=r'^damping_ratio must be <= '):
        design_shaper(kind, FREQ_HZ, spec.max_damping_ratio + 0.01, 0.05)
    with pytest.raises(ShaperConfigError, match=r'^vibration_tolerance must be in'):
        design_shaper(kind, FREQ_HZ, 0.0, spec.tolerance_range[1] * 1.5)


def test_design_is_fast():
    """A fresh design near the damping limit stays well within a parameter callback's budget."""
    ei._root.cache_clear()
    start = time.perf_counter()
    design_shaper('ei3', FREQ_HZ, 0.2, 0.1)
    assert time.perf_counter() - start < 0.2  # typically ~15 ms; cached afterwards


@pytest.mark.parametrize(('kwargs', 'match'), [
    ({'frequency_hz': 0.0}, '^frequency_hz must be in'),
    ({'frequency_hz': -1.0}, '^frequency_hz must be in'),
    ({'frequency_hz': math.nan}, '^frequency_hz must be finite'),
    ({'frequency_hz': math.inf}, '^frequency_hz must be finite'),
    # 1e12 Hz used to pass and collapse every impulse into one (an identity shaper)
    ({'frequency_hz': 1e12}, r'^frequency_hz must be in \(0.0, 1000.0\] \[Hz\], got 1'),
    ({'damping_ratio': 1.0}, '^damping_ratio must be in'),
    ({'damping_ratio': -0.1}, '^damping_ratio must be in'),
    ({'vibration_tolerance': 0.0}, '^vibration_tolerance must be in'),
    ({'vibration_tolerance': 1.0}, '^vibration_tolerance must be in'),
    ({'shaper_type': 'foo'}, "^shaper_type must be one of \\('none', 'zv'"),
])
def test_design_rejects_bad_values(kwargs, match):
    args = {'shaper_type': 'zv', 'frequency_hz': 1.0, 'damping_ratio': 0.0,
            'vibration_tolerance': 0.05, **kwargs}
    with pytest.raises(ShaperConfigError, match=match):
        design_shaper(**args)


@pytest.mark.parametrize('kind', [k for k in ShaperType if k is not ShaperType.NONE])
def test_frequency_bound_keeps_every_impulse_resolvable(kind):
    """At MAX_FREQUENCY_HZ the closest impulses are >= one sample of the fastest output rate.

    Over the whole (ζ, V) range the table accepts, so raising the bound or shaper_node's
    output_rate_hz limit without the other fails here; no impulse merges at the bound either.
    """
    spec = SHAPER_TABLE[kind]
    sample_s = 1.0 / config.PARAMS_BY_NAME['output_rate_hz'].max_value
    zetas = np.linspace(0.0, min(spec.max_damping_ratio, 0.99), 9)
    tolerances = ((0.05,) if spec.tolerance_range is None
                  else np.geomspace(*spec.tolerance_range, 5))
    for zeta in zetas:
        for v_tol in tolerances:
            at_bound = design_shaper(kind, MAX_FREQUENCY_HZ, zeta, v_tol)
            assert np.min(np.diff(at_bound.times_s)) >= sample_s, (zeta, v_tol)
            at_1_hz = design_shaper(kind, 1.0, zeta, v_tol)
            assert at_bound.amplitudes.size == at_1_hz.amplitudes.size
    with pytest.raises(ShaperConfigError, match=r'^frequency_hz must be in \(0.0, 1000.0\]'):
        design_shaper(kind, np.nextafter(MAX_FREQUENCY_HZ, math.inf))


def test_node_config_shares_the_frequency_bound():
    """shaper_node's parameters take the design's bound: descriptors, table and validation."""
    for name in ('frequencies_hz', 'schedule_frequencies_hz'):
        assert config.PARAMS_BY_NAME[name].max_value == MAX_FREQUENCY_HZ
    config.ShaperConfig(frequencies_hz=(MAX_FREQUENCY_HZ,), shaper_type='zv')
    with pytest.raises(ShaperConfigError, match=r'^frequencies_hz\[0\] must be in \(0.0, 1000.0'):
        config.ShaperConfig(frequencies_hz=(1e12,))
    with pytest.raises(ShaperConfigError, match=r'^schedule_frequencies_hz\[4\] must be in'):
        config.ShaperConfig(schedule_frequencies_hz=(1.787, 1.632, 1.461, 1.266, 2e3))
    # the paper's fork with 8 modes (scripts/flexlink modes --modes 8): its 8th is 231 Hz
    config.ShaperConfig(shaper_type='zv', frequencies_hz=(1.46, 9.15, 25.6, 50.2, 83.0, 124.0,
                                                          173.2, 230.6))


@pytest.mark.parametrize('kinds', (['zv'], ['zvd'], ['ei2'], ['ei2', 'zv'], ['mzv', 'zvdd']))
def test_multimode_cancels_each_mode(kinds):
    freqs = [1.46, 9.15]
    zetas = [0.02, 0.05]
    shaper = design_multimode(kinds, freqs, zetas, 0.05)
    assert_allclose(np.sum(shaper.amplitudes), 1.0, atol=1e-12)
    assert shaper.times_s[0] == 0.0 and np.all(np.diff(shaper.times_s) > 0)
    for f, z in zip(freqs, zetas, strict=True):
        assert float(shaper.residual(f, z)) <= 1e-9


def test_multimode_merges_equal_times():
    """ZV(1 Hz) * ZV(1 Hz) = ZVD(1 Hz): the two middle impulses (both at 0.5 s) merge."""
    shaper = design_multimode('zv', [1.0, 1.0])
    assert_allclose(shaper.amplitudes, [0.25, 0.5, 0.25], rtol=1e-14)
    assert_allclose(shaper.times_s, [0.0, 0.5, 1.0], rtol=1e-14)
    assert_allclose(shaper.amplitudes, design_shaper('zvd', 1.0).amplitudes, rtol=1e-14)
    mixed = convolve([design_shaper('zv', 1.0), design_shaper('zvd', 1.0)])
    assert_allclose(mixed.times_s, [0.0, 0.5, 1.0, 1.5])  # 6 products at 4 distinct times
    assert_allclose(mixed.amplitudes, [1 / 8, 3 / 8, 3 / 8, 1 / 8], rtol=1e-14)


@pytest.mark.parametrize(('kwargs', 'match'), [
    ({'damping_ratios': [0.0, 0.0, 0.0]},
     r'^damping_ratios must have 1 or len\(frequencies_hz\)=2 entries, got 3'),
    ({'shaper_types': ['zv', 'zv', 'zv']},
     r'^shaper_type must have 1 or len\(frequencies_hz\)=2 entries, got 3'),
    ({'frequencies_hz': [1.0, -2.0]},
     r'^frequencies_hz\[1\] must be in \(0.0, 1000.0\] \[Hz\]'),
    ({'frequencies_hz': [1.0, 1e12]}, r'^frequencies_hz\[1\] must be in \(0.0, 1000.0\]'),
    ({'frequencies_hz': []}, '^frequencies_hz must have at least one entry'),
    ({'damping_ratios': [0.0, 0.5], 'shaper_types': 'ei3'},
     r'^damping_ratios\[1\] must be <= 0.2'),
    ({'shaper_types': ['zv', 'bogus']}, r'^shaper_type\[1\] must be one of'),
])
def test_multimode_rejects_bad_values(kwargs, match):
    args = {'shaper_types': 'zv', 'frequencies_hz': [1.0, 2.0], 'damping_ratios': [0.0],
            'vibration_tolerance': 0.05, **kwargs}
    with pytest.raises(ShaperConfigError, match=match):
        design_multimode(**args)


@pytest.mark.parametrize(('kinds', 'count'), [
    (['zv'] * 8, 256), (['ei3'] * 3, 125), (['ei2'] * 4, 256), (['ei3'] * 4, 625),
    (['zvd', 'ei2', 'zvd', 'ei2', 'zv'], 288)])
def test_multimode_designs_up_to_the_impulse_bound(kinds, count):
    """A design has the product of its factors' impulses; more than MAX_IMPULSES is refused."""
    freqs = [1.0 + 1.37 * i for i in range(len(kinds))]
    if count <= MAX_IMPULSES:
        assert design_multimode(kinds, freqs, [0.01]).amplitudes.size == count
    else:
        types = ', '.join(sorted(set(kinds)))
        with pytest.raises(ShaperConfigError, match=(
                rf'^frequencies_hz must make at most {MAX_IMPULSES} impulses in all .*, '
                rf'got {len(kinds)} modes of shaper_type {types}, the first {len(kinds)} of '
                rf'which make {count}$')):
            design_multimode(kinds, freqs, [0.01])


def test_multimode_refuses_a_design_beyond_the_bound_before_convolving_it(monkeypatch):
    """24 ZV modes would be 16.8 million impulses: refused from the modes' counts alone."""
    from flexlink_shaper import shapers

    freqs = [1.0 + 0.5 * i for i in range(24)]

    def never(factors):  # the convolution alone would take seconds and gigabytes
        msg = f'convolved {len(factors)} factors'
        raise AssertionError(msg)

    monkeypatch.setattr(shapers, 'convolve', never)
    with pytest.raises(ShaperConfigError, match=(
            rf'^frequencies_hz must make at most {MAX_IMPULSES} impulses in all .*, got 24 '
            rf'modes of shaper_type zv, the first 9 of which make {2 * MAX_IMPULSES}$')):
        design_multimode('zv', freqs, [0.01])
    # the count stops at the bound: 20,000 EI3 modes would make a number of 14,000 digits
    with pytest.raises(ShaperConfigError, match=r'got 20000 modes of shaper_type ei3, the '
                                                r'first 4 of which make 625$'):
        design_multimode('ei3', [2.0] * 20_000, [0.01])
    monkeypatch.undo()
    assert design_multimode('none', freqs, [0.01]) == Shaper.identity()


def test_a_frequency_whose_impulse_times_overflow_is_refused_naming_it(recwarn):
    with pytest.raises(ShaperConfigError, match=(
            r'^frequency_hz = 1e-320 Hz is too low: its impulse times overflow float64$')):
        design_multimode('ei2', [1.0, 1e-320], [0.01])
    assert not recwarn.list  # no numpy overflow warning either


def test_shaper_normalises_and_validates():
    shaper = Shaper(np.array([1.0, 3.0]), np.array([0.0, 0.5]))
    assert_allclose(shaper.amplitudes, [0.25, 0.75])
    assert not shaper.amplitudes.flags.writeable
    assert_allclose(shaper.centroid_s, 0.375)
    assert Shaper.identity().is_identity and Shaper.identity().duration_s == 0.0
    for amps, times in (([1.0], [0.1]), ([1.0, 1.0], [0.0, 0.0]), ([1.0, -1.0], [0.0, 1.0]),
                        ([], []), ([1.0, math.nan], [0.0, 1.0]), ([1.0], [0.0, 1.0])):
        with pytest.raises(ShaperConfigError):
            Shaper(np.array(amps), np.array(times))


def test_sensitivity_vectorised_and_zv_band_analytic():
    """ZV undamped: V(r) = |cos(π r / 2)|, so the 5 % band is r in [2/π acos V, 2 - 2/π acos V]."""
    shaper = design_shaper('zv', 2.0)
    freqs = np.linspace(0.1, 6.0, 50)
    assert_allclose(shaper.residual(freqs), np.abs(np.cos(np.pi * freqs / 4.0)), atol=1e-14)
    assert residual_vibration([1.0], [0.0], freqs).shape == freqs.shape
    assert_allclose(residual_vibration([1.0], [0.0], freqs, 0.3), 1.0)
    r_lo = 2 / math.pi * math.acos(0.05)
    assert_allclose(insensitivity_band_hz(shaper, 2.0, 0.0, 0.05), (2 * r_lo, 2 * (2 - r_lo)),
                    rtol=1e-10)
    assert all(math.isnan(edge) for edge in insensitivity_band_hz(Shaper.identity(), 2.0, 0.0,
                                                                   0.05))
