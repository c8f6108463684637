"""analysis: residual window, settling, identification of slow modes from short noisy decays."""

import math

import numpy as np
import pytest
from flexlink_shaper.shapers import design_multimode
from flexlink_sim.beam import BeamModel, BeamSpec
from flexlink_tools.analysis import (
    RunRecord,
    analyze_run,
    command_end_s,
    identify_modes,
    matrix_pencil_poles,
    motion_start_s,
    residual_p2p_m,
    run_metrics,
    settling_time_s,
)
from flexlink_tools.errors import AnalysisError
from flexlink_tools.profiles import Profile, ProfileKind
from flexlink_tools.simulation import run_pipeline

# the identification's goal: a known frequency within 0.5 % and damping within 10 %
FREQ_RTOL = 0.005
DAMPING_RTOL = 0.10
# kappa giving a first mode of about 1 Hz: f1 is proportional to 1/sqrt(kappa), 1.46 Hz at 0.10
KAPPA_1HZ = 0.10 * 1.4606**2


def damped(t_s, freq_hz, zeta, amplitude, phase=0.7):
    omega = 2.0 * math.pi * freq_hz
    return amplitude * np.exp(-zeta * omega * t_s) * np.cos(
        omega * math.sqrt(1.0 - zeta**2) * t_s + phase)


@pytest.mark.parametrize('noise', [0.02, 0.05])
@pytest.mark.parametrize('rate_hz', [100.0, 500.0])
@pytest.mark.parametrize('seed', range(4))
def test_synthetic_1hz_decay_with_noise_over_five_periods(noise, rate_hz, seed):
    rng = np.random.default_rng(seed)
    freq_hz, zeta, amplitude = 1.0, 0.02, 4e-3
    t = 3.0 + np.arange(0.0, 5.0, 1.0 / rate_hz)  # five periods, not starting at 0
    y = 0.2 + damped(t - t[0], freq_hz, zeta, amplitude)
    y += noise * amplitude * rng.standard_normal(t.size)
    fit = identify_modes(t, y, n_modes=1)
    (mode,) = fit.modes
    assert mode.frequency_hz == pytest.approx(freq_hz, rel=FREQ_RTOL)
    assert mode.damping_ratio == pytest.approx(zeta, rel=DAMPING_RTOL)
    assert mode.amplitude_m == pytest.approx(amplitude, rel=0.05)
    assert fit.offset_m == pytest.approx(0.2, abs=noise * amplitude)
    assert fit.rms_error_m == pytest.approx(noise * amplitude, rel=0.2)
    # the reported standard errors are honest: the error is within a few of them
    assert abs(mode.frequency_hz - freq_hz) < 5.0 * mode.frequency_std_hz + 1e-9


def test_two_synthetic_modes():
    rng = np.random.default_rng(7)
    t = np.arange(0.0, 6.0, 0.002)
    y = damped(t, 1.1, 0.01, 1e-2) + damped(t, 6.9, 0.015, 2e-3, phase=-1.2)
    y += 0.03 * 1e-2 * rng.standard_normal(t.size)
    fit = identify_modes(t, y, n_modes=2)
    assert [m.frequency_hz for m in fit.modes] == pytest.approx([1.1, 6.9], rel=FREQ_RTOL)
    assert [m.damping_ratio for m in fit.modes] == pytest.approx([0.01, 0.015],
                                                                  rel=DAMPING_RTOL)


def test_beam_free_decay_at_1hz_with_sensor_noise():
    """A trapezoid ends at a = 0, where the model's modes are its base modes, damping zeta."""
    zeta = 0.02
    model = BeamModel(BeamSpec(kappa=KAPPA_1HZ, modal_damping_ratios=(zeta,)))
    base_hz = model.base_frequencies_hz
    assert base_hz[0] == pytest.approx(1.0, rel=0.01)
    move = Profile(ProfileKind.TRAPEZOID, 5.0, ramp_s=0.2, hold_s=0.3)
    run = run_pipeline(model, move)
    t, tip = run.beam.time_s, run.beam.tip_deflection_m
    free = (t >= 0.7) & (t <= 5.7)  # five periods of free decay after the move
    amplitude = 0.5 * np.ptp(tip[free])
    rng = np.random.default_rng(3)
    noisy = tip[free] + 0.03 * amplitude * rng.standard_normal(int(free.sum()))
    fit = identify_modes(t[free], noisy, n_modes=1)
    first = fit.modes[0]
    err_f = first.frequency_hz / base_hz[0] - 1.0
    err_z = first.damping_ratio / zeta - 1.0
    print(f'beam decay at {base_hz[0]:.4f} Hz, 3 % noise: frequency error {err_f:.2e}, '
          f'damping error {err_z:.2e}')
    assert abs(err_f) <= FREQ_RTOL
    assert abs(err_z) <= DAMPING_RTOL
    assert fit.offset_m == pytest.approx(model.static_tip_deflection_m(0.0), abs=1e-4)


def test_matrix_pencil_finds_exact_poles():
    z = np.array([0.99 * np.exp(0.3j), 0.99 * np.exp(-0.3j), 1.0])
    k = np.arange(60)
    y = (2.0 * z[0]**k + 2.0 * z[1]**k + 0.5).real
    poles = matrix_pencil_poles(y, 3)
    np.testing.assert_allclose(np.sort_complex(poles), np.sort_complex(z), atol=1e-9)


def test_noise_alone_is_not_a_mode():
    rng = np.random.default_rng(0)
    t = np.arange(0.0, 5.0, 0.01)
    try:
        fit = identify_modes(t, 1e-3 * rng.standard_normal(t.size), n_modes=2)
    except AnalysisError:
        return
    assert fit.modes == ()


@pytest.mark.parametrize(('t', 'y', 'match'), [
    (np.arange(5.0), np.zeros(5), 'at least'),
    (np.arange(50.0), np.full(50, np.nan), 'finite'),
    (np.zeros(50), np.zeros(50), 'ascend'),
])
def test_identification_refuses_bad_records(t, y, match):
    with pytest.raises(AnalysisError, match=match):
        identify_modes(t, y)


def test_residual_is_the_peak_to_peak_inside_the_window():
    t = np.arange(0.0, 20.0, 0.001)
    y = 0.3 + np.where(t < 2.0, 5.0, 1e-3 * np.sin(2 * np.pi * t))  # big before the window
    assert residual_p2p_m(t, y, 2.0, 0.3) == pytest.approx(2e-3, rel=1e-6)
    assert residual_p2p_m(t, y, 2.0, 0.3) == residual_p2p_m(t, y, 2.0)  # a constant shift
    with pytest.raises(AnalysisError, match='does not cover the window 12 s to 22 s'):
        residual_p2p_m(t, y, 12.0)
    with pytest.raises(AnalysisError, match='does not cover'):
        residual_p2p_m(t + 3.0, y, 2.0)


def test_settling_time_of_an_exponential_decay():
    t = np.arange(0.0, 10.0, 0.001)
    y = 1.0 + np.exp(-t)  # excursion 1 at t = 0, band 0.05: settles at ln(20) s
    assert settling_time_s(t, y, 1.0, 0.0) == pytest.approx(math.log(20.0), abs=2e-3)
    assert settling_time_s(t, np.ones_like(t), 1.0, 0.0) == 0.0
    assert settling_time_s(t, 1.0 + np.cos(t), 1.0, 0.0) is None  # still outside at the end


def test_command_end_and_motion_start():
    t = np.arange(8) * 0.01
    ramp = np.array([0.0, 0.0, 1.0, 2.0, 3.0, 3.0, 3.0, 3.0])
    assert motion_start_s(t, ramp) == pytest.approx(0.01)  # the ramp starts at that knot
    assert command_end_s(t, ramp) == pytest.approx(0.04)
    step = np.full(8, 3.0)
    assert motion_start_s(t, step) == 0.0
    assert command_end_s(t, step) == 0.0


def test_analyze_run_matches_the_simulation_and_identifies_the_final_frequency():
    model = BeamModel(BeamSpec())
    move = Profile(ProfileKind.RAMP_HOLD, 10.576, ramp_s=1.0)
    shaper = design_multimode('zv', model.base_frequencies_hz)
    run = run_pipeline(model, move, shaper)
    record = RunRecord(run.command_time_s, run.raw_accel_mps2, run.beam.time_s,
                       run.beam.tip_deflection_m, run.beam.natural_frequencies_hz,
                       model.base_frequencies_hz, shaper.duration_s)  # no static: estimated
    analysis = analyze_run(record, n_modes=2)
    assert analysis.metrics.residual_p2p_m == run.residual_p2p_m
    assert analysis.metrics.final_static_tip_m == pytest.approx(
        run.metrics.final_static_tip_m, abs=1e-6)
    final_hz = model.natural_frequencies_hz(move.accel_mps2)
    first = analysis.fit.modes[0]
    # at constant a != 0 the damping is not classical; the frequency is the model's
    assert first.frequency_hz == pytest.approx(final_hz[0], rel=1e-3)
    assert analysis.metrics.final_frequencies_hz == pytest.approx(tuple(final_hz))
    assert run_metrics(record).residual_p2p_m == run.residual_p2p_m
