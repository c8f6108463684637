"""Measures of a run's vibration, and modal identification from its free decay (pure).

One implementation serves ``scripts/flexlink simulate`` (a `flexlink_tools.simulation` run) and
``scripts/flexlink analyze`` (a recorded bag): both describe the run as a `RunRecord` of arrays
and call `run_metrics` / `analyze_run`, so "residual" means the same number in both.

Definitions (time from the same clock as the record, e.g. header stamps [s]):

- Motion start: the stamp of the raw command sample from which the first change ramps (the
  sample before the first changed one; the first sample itself if it already differs from
  the rest level 0), see `motion_start_s`.
- Command end: the stamp from which the raw command holds its final value, `command_end_s`.
- Residual window: the `RESIDUAL_WINDOW_S` = 10 s that start when the *shaped* command has
  reached its final value, i.e. command end + shaper duration.
- Residual vibration `residual_p2p_m`: the peak-to-peak of the tip deflection minus its final
  quasi-static value over that window.
- Settling time `settling_time_s`: from the motion start to the instant after which
  |tip - final static| stays within a band of `SETTLING_BAND_FRACTION` (5 %) of the run's peak
  excursion max |tip - final static| (the 5 % criterion of control textbooks, e.g. Ogata,
  *Modern Control Engineering*, sec. 5-3, applied to the deflection instead of a step).

Identification (`identify_modes`): the free vibration after the shaped command has settled is
a sum of damped sinusoids about a constant (the quasi-static deflection). Near 1 Hz a record
holds only a few periods, too few for the frequency resolution of a PSD peak (Klipper's method
resolves 1/T, i.e. 10 % at 1 Hz over 10 s), so the model is fitted in the time domain:

1. Matrix pencil (Hua & Sarkar 1990, IEEE Trans. ASSP 38(5) 814-824; Sarkar & Pereira 1995,
   IEEE Antennas Propag. Mag. 37(1) 48-55) on a block-averaged copy of the record gives the
   poles z_i = exp(s_i Δt). Block averaging is an FIR filter followed by decimation, so it
   keeps the poles (only their complex amplitudes change) and lowers the noise.
2. Nonlinear least squares (``scipy.optimize.least_squares``, Levenberg-Marquardt) of
   y(t) = c + Σ_i exp(-ζ_i ω_i τ) (a_i cos(ω_i √(1-ζ_i²) τ) + b_i sin(...)), τ = t - t_0,
   on every sample, seeded by the pencil, refines frequency ω_i and damping ratio ζ_i.
"""

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.linalg import lstsq, svd
from scipy.optimize import least_squares

from flexlink_tools.errors import AnalysisError

FloatArray = npt.NDArray[np.float64]
ComplexArray = npt.NDArray[np.complex128]

#: Length of the residual-vibration window: the 10 s after the shaped command is final [s].
RESIDUAL_WINDOW_S = 10.0
#: Settling band, as a fraction of the peak excursion from the final static deflection [-].
SETTLING_BAND_FRACTION = 0.05
#: Command samples within this fraction of the command's largest |value| count as equal [-].
HOLD_RTOL = 1e-9
#: A record "covers" an instant if it reaches it within this much: float noise of stamps [s].
COVER_TOL_S = 1e-6
#: The pencil runs on at most this many block averages: the SVD costs O(n^3), and a few
#: hundred samples over a handful of periods fix the poles far better than the NLS needs.
PENCIL_MAX_SAMPLES = 600
#: Extra pencil poles beyond the model's, to absorb noise (Sarkar & Pereira 1995, sec. IV).
PENCIL_EXTRA_POLES = 4
#: Modes with damping ratios at or above this are noise poles, not vibration [-].
MAX_IDENTIFIED_DAMPING = 0.5
#: A mode needs at least this many periods in the record to count as identified [-].
MIN_PERIODS = 1.0
#: ...and an amplitude at least this many standard errors above zero [-].
MIN_AMPLITUDE_SNR = 5.0
#: Fewest samples the identification accepts [-].
MIN_SAMPLES = 20


# --------------------------------------------------------------------------- windows


def _checked_series(
    time_s: npt.ArrayLike, values: npt.ArrayLike, name: str
) -> tuple[FloatArray, FloatArray]:
    """Return finite, equally long 1-D arrays with strictly ascending times, or raise.

    Raises
    ------
    AnalysisError
        If the arrays are empty, differ in length, hold non-finite values, or the times do not
        strictly ascend.
    """
    t = np.asarray(time_s, dtype=np.float64).reshape(-1)
    y = np.asarray(values, dtype=np.float64).reshape(-1)
    if t.size == 0 or t.shape != y.shape:
        msg = f'{name}: needs equally long, non-empty time and value arrays, got {t.size} ' \
              f'and {y.size} samples'
        raise AnalysisError(msg)
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(y))):
        msg = f'{name}: times and values must be finite'
        raise AnalysisError(msg)
    if np.any(np.diff(t) <= 0.0):
        msg = f'{name}: times must strictly ascend'
        raise AnalysisError(msg)
    return t, y


def command_end_s(stamps_s: npt.ArrayLike, values: npt.ArrayLike) -> float:
    """Return the stamp from which a sampled command holds its final value [s].

    Parameters
    ----------
    stamps_s : array_like, shape (m,)
        Sample stamps [s], strictly ascending.
    values : array_like, shape (m,)
        Command samples [any unit], e.g. acceleration [m/s²].

    Returns
    -------
    float
        Stamp of the first sample after which every sample equals the last one [s], within
        `HOLD_RTOL` of the largest |value| (a shaped command computed by FFT convolution
        carries rounding noise of about 1e-15 of it).

    Raises
    ------
    AnalysisError
        If the arrays are empty, non-finite, of different lengths or not ascending.
    """
    t, y = _checked_series(stamps_s, values, 'command')
    changed = np.flatnonzero(np.abs(y - y[-1]) > HOLD_RTOL * float(np.max(np.abs(y))))
    return float(t[0] if changed.size == 0 else t[changed[-1] + 1])


def motion_start_s(stamps_s: npt.ArrayLike, values: npt.ArrayLike) -> float:
    """Return the stamp at which a sampled command starts to move away from rest [s].

    The rest level before the first sample is 0 (as in the shaper and the simulator). If the
    first sample already differs from it, the motion starts there (a step); otherwise at the
    sample before the first one that changes (the start of the first ramp).

    Parameters
    ----------
    stamps_s : array_like, shape (m,)
        Sample stamps [s], strictly ascending.
    values : array_like, shape (m,)
        Command samples [any unit].

    Returns
    -------
    float
        Motion start [s]; the first stamp if the command never changes.

    Raises
    ------
    AnalysisError
        If the arrays are empty, non-finite, of different lengths or not ascending.
    """
    t, y = _checked_series(stamps_s, values, 'command')
    if y[0] != 0.0:
        return float(t[0])
    changed = np.flatnonzero(np.diff(y) != 0.0)
    return float(t[changed[0]] if changed.size else t[0])


def _window(
    time_s: FloatArray, start_s: float, length_s: float, what: str
) -> npt.NDArray[np.bool_]:
    """Return the mask of samples in [start_s, start_s + length_s], or raise if not covered.

    Raises
    ------
    AnalysisError
        If the record starts after `start_s` or ends before `start_s + length_s`.
    """
    end_s = start_s + length_s
    if time_s[0] > start_s + COVER_TOL_S or time_s[-1] < end_s - COVER_TOL_S:
        msg = (f'{what}: the record ({time_s[0]:.6g} s to {time_s[-1]:.6g} s) does not cover '
               f'the window {start_s:.6g} s to {end_s:.6g} s; record at least '
               f'{end_s - time_s[0]:.6g} s')
        raise AnalysisError(msg)
    mask: npt.NDArray[np.bool_] = ((time_s >= start_s - COVER_TOL_S)
                                   & (time_s <= end_s + COVER_TOL_S))
    return mask


def residual_p2p_m(
    time_s: npt.ArrayLike,
    tip_deflection_m: npt.ArrayLike,
    window_start_s: float,
    final_static_tip_m: float = 0.0,
    window_s: float = RESIDUAL_WINDOW_S,
) -> float:
    """Return the residual vibration: peak-to-peak of tip - final static over the window [m].

    The project's one definition, shared by ``simulate`` and ``analyze``. Inside the window the
    shaped command holds its final value, so the quasi-static deflection is one constant and only
    shifts the signal: it is subtracted for the definition's sake, the peak-to-peak does not
    depend on it.

    Parameters
    ----------
    time_s : array_like, shape (n,)
        Sample times [s], strictly ascending.
    tip_deflection_m : array_like, shape (n,)
        Lateral tip deflection [m], positive along gravity.
    window_start_s : float
        Start of the window [s]: the raw command's end plus the shaper duration.
    final_static_tip_m : float, optional
        Quasi-static tip deflection at the final command [m]; default 0.0.
    window_s : float, optional
        Window length [s]; default `RESIDUAL_WINDOW_S`.

    Returns
    -------
    float
        max - min of tip - final static over [start, start + window] [m], >= 0.

    Raises
    ------
    AnalysisError
        If the arrays are invalid, or the record does not cover the window.
    """
    t, tip = _checked_series(time_s, tip_deflection_m, 'tip deflection')
    inside = _window(t, float(window_start_s), float(window_s), 'residual vibration')
    return float(np.ptp(tip[inside] - final_static_tip_m))


def settling_time_s(
    time_s: npt.ArrayLike,
    tip_deflection_m: npt.ArrayLike,
    final_static_tip_m: float,
    start_s: float,
    band_fraction: float = SETTLING_BAND_FRACTION,
) -> float | None:
    """Return how long after `start_s` the tip stays within the settling band [s].

    Parameters
    ----------
    time_s : array_like, shape (n,)
        Sample times [s], strictly ascending.
    tip_deflection_m : array_like, shape (n,)
        Tip deflection [m].
    final_static_tip_m : float
        Quasi-static tip deflection at the final command [m].
    start_s : float
        Motion start [s]; only samples from it on count.
    band_fraction : float, optional
        Band half-width as a fraction of the peak excursion |tip - final static| after
        `start_s` [-], 0 < fraction < 1; default `SETTLING_BAND_FRACTION`.

    Returns
    -------
    float or None
        Time from `start_s` to the first sample after which every sample lies within the band
        [s] (0.0 if all do); None if the last sample is still outside (not settled in the
        record).

    Raises
    ------
    AnalysisError
        If the arrays are invalid, `band_fraction` is not in (0, 1), or no sample follows
        `start_s`.
    """
    if not 0.0 < band_fraction < 1.0:
        msg = f'band_fraction must be in (0, 1) [-], got {band_fraction!r}'
        raise AnalysisError(msg)
    t, tip = _checked_series(time_s, tip_deflection_m, 'tip deflection')
    after = t >= start_s
    if not after.any():
        msg = f'settling time: no sample at or after the motion start {start_s:.6g} s'
        raise AnalysisError(msg)
    excursion = np.abs(tip[after] - final_static_tip_m)
    outside = np.flatnonzero(excursion > band_fraction * float(excursion.max()))
    if outside.size == 0:
        return 0.0
    if outside[-1] == excursion.size - 1:
        return None
    return float(t[after][outside[-1] + 1] - start_s)


# --------------------------------------------------------------------------- identification


@dataclass(frozen=True)
class IdentifiedMode:
    """One mode identified from a free decay.

    Attributes
    ----------
    frequency_hz : float
        Undamped natural frequency ω / 2π [Hz].
    damping_ratio : float
        Damping ratio ζ [-].
    amplitude_m : float
        Amplitude of the mode at the start of the fitted segment [m].
    frequency_std_hz : float
        Standard error of `frequency_hz` from the fit's Jacobian [Hz].
    damping_std : float
        Standard error of `damping_ratio` [-].
    """

    frequency_hz: float
    damping_ratio: float
    amplitude_m: float
    frequency_std_hz: float
    damping_std: float


@dataclass(frozen=True)
class ModalFit:
    """A fit of damped sinusoids plus a constant to a free decay.

    Attributes
    ----------
    modes : tuple of IdentifiedMode
        Identified modes, ascending in frequency; may hold fewer than asked for.
    offset_m : float
        The constant c: the quasi-static deflection the decay settles to [m].
    rms_error_m : float
        Root-mean-square misfit [m] (the sensor noise, for a good fit).
    start_s, end_s : float
        The fitted segment [s].
    """

    modes: tuple[IdentifiedMode, ...]
    offset_m: float
    rms_error_m: float
    start_s: float
    end_s: float


def matrix_pencil_poles(samples: npt.ArrayLike, n_poles: int) -> ComplexArray:
    """Return the `n_poles` discrete poles z_i of a sum of exponentials y_k = Σ c_i z_i^k.

    Matrix pencil method (Hua & Sarkar 1990; Sarkar & Pereira 1995, eqs. 12-19): the Hankel
    matrix Y of the samples, pencil parameter L = n / 3, is truncated to its `n_poles`
    dominant right singular vectors V'; the poles are the eigenvalues of V2' pinv(V1'), with
    V1', V2' its first and last L columns.

    Parameters
    ----------
    samples : array_like, shape (n,)
        Uniformly spaced samples [any unit], n >= 3 `n_poles`.
    n_poles : int
        Model order M >= 1 (2 per real damped sinusoid, 1 per constant).

    Returns
    -------
    ndarray of complex, shape (n_poles,)
        Poles z_i [-]; s_i = ln(z_i) / Δt [1/s] for a sample period Δt.

    Raises
    ------
    AnalysisError
        If there are fewer than 3 `n_poles` samples.
    """
    y = np.asarray(samples, dtype=np.float64).reshape(-1)
    if n_poles < 1 or y.size < 3 * n_poles:
        msg = f'matrix pencil: needs at least {3 * n_poles} samples, got {y.size}'
        raise AnalysisError(msg)
    pencil = y.size // 3
    rows = y.size - pencil
    hankel = y[np.arange(rows)[:, None] + np.arange(pencil + 1)[None, :]]
    _, _, vt = svd(hankel, full_matrices=False)
    basis = vt[:n_poles]
    poles: ComplexArray = np.linalg.eigvals(basis[:, 1:] @ np.linalg.pinv(basis[:, :-1]))
    return poles


def _uniform(time_s: FloatArray, values: FloatArray) -> tuple[FloatArray, float]:
    """Return `values` on a uniform grid over the record and its period [s] (linear interp)."""
    period_s = float(np.median(np.diff(time_s)))
    grid = time_s[0] + period_s * np.arange(int((time_s[-1] - time_s[0]) / period_s + 1e-9) + 1)
    return np.interp(grid, time_s, values), period_s


def _model(params: FloatArray, tau_s: FloatArray) -> FloatArray:
    """Evaluate c + Σ exp(-ζω τ)(a cos(ω_d τ) + b sin(ω_d τ)); params [c, (f, ζ, a, b)...]."""
    out = np.full(tau_s.shape, params[0])
    for f_hz, zeta, a, b in params[1:].reshape(-1, 4):
        omega = 2.0 * math.pi * f_hz
        omega_d = omega * math.sqrt(max(1.0 - zeta * zeta, 0.0))
        out += np.exp(-zeta * omega * tau_s) * (a * np.cos(omega_d * tau_s)
                                                 + b * np.sin(omega_d * tau_s))
    return out


def _seed_modes(tau_s: FloatArray, y: FloatArray, n_modes: int) -> list[tuple[float, float]]:
    """Return (frequency [Hz], ζ [-]) seeds of the strongest modes from the matrix pencil."""
    uniform, period_s = _uniform(tau_s, y)
    block = max(1, uniform.size // PENCIL_MAX_SAMPLES)
    n_blocks = uniform.size // block
    averaged = uniform[:n_blocks * block].reshape(n_blocks, block).mean(axis=1)
    dt_s = block * period_s
    order = min(2 * n_modes + 1 + PENCIL_EXTRA_POLES, averaged.size // 3)
    poles = matrix_pencil_poles(averaged, order)
    s = np.log(poles.astype(np.complex128)) / dt_s
    # complex amplitudes of every pole by linear least squares, to rank them
    k = np.arange(averaged.size)
    basis = np.exp(np.outer(k * dt_s, s))
    amplitudes = lstsq(basis, averaged.astype(np.complex128))[0]
    span_s = float(tau_s[-1] - tau_s[0])
    seeds: list[tuple[float, float]] = []
    for i in np.argsort(-np.abs(amplitudes)):
        omega_n = abs(s[i])
        zeta = -s[i].real / omega_n if omega_n > 0.0 else 1.0
        f_hz = omega_n / (2.0 * math.pi)
        # one pole of each conjugate pair; no constants, noise poles or unresolved periods
        if (s[i].imag <= 0.0 or not 0.0 <= zeta < MAX_IDENTIFIED_DAMPING
                or f_hz * span_s < MIN_PERIODS):
            continue
        if any(abs(f_hz - f) < 0.02 * f for f, _ in seeds):
            continue
        seeds.append((float(f_hz), float(zeta)))
        if len(seeds) == n_modes:
            break
    return sorted(seeds)


def identify_modes(
    time_s: npt.ArrayLike, deflection_m: npt.ArrayLike, n_modes: int = 1
) -> ModalFit:
    """Identify frequency and damping of up to `n_modes` modes from a free decay.

    Parameters
    ----------
    time_s : array_like, shape (n,)
        Sample times of the free-vibration segment [s], strictly ascending, nearly uniform
        (e.g. header stamps of link_state).
    deflection_m : array_like, shape (n,)
        Tip deflection [m] (noise allowed), e.g. after the shaped command has settled.
    n_modes : int, optional
        How many modes to look for, >= 1; default 1.

    Returns
    -------
    ModalFit
        Modes ascending in frequency. A mode is kept only if the record holds at least
        `MIN_PERIODS` of it, ζ < `MAX_IDENTIFIED_DAMPING` and its amplitude is at least
        `MIN_AMPLITUDE_SNR` standard errors; so fewer than `n_modes` may come back.

    Raises
    ------
    AnalysisError
        If the arrays are invalid, there are fewer than `MIN_SAMPLES` samples, or no
        oscillation is found at all.
    """
    t, y = _checked_series(time_s, deflection_m, 'free vibration')
    if n_modes < 1:
        msg = f'n_modes must be >= 1, got {n_modes!r}'
        raise AnalysisError(msg)
    if t.size < max(MIN_SAMPLES, 3 * (2 * n_modes + 1)):
        msg = f'free vibration: needs at least {MIN_SAMPLES} samples, got {t.size}'
        raise AnalysisError(msg)
    tau = t - t[0]
    scale = float(np.ptp(y)) or 1.0  # work in units of the signal's size: LM scales well
    seeds = _seed_modes(tau, (y - float(np.mean(y))) / scale, n_modes)
    if not seeds:
        msg = (f'free vibration: no oscillation found in {t[-1] - t[0]:.3g} s of record '
               f'(needs at least {MIN_PERIODS:g} period of a mode with zeta < '
               f'{MAX_IDENTIFIED_DAMPING})')
        raise AnalysisError(msg)
    params = _fit(tau, y / scale, seeds)
    return _modal_fit(tau, y, scale, params, t)


def _linear_coefficients(
    tau_s: FloatArray, y: FloatArray, seeds: Sequence[tuple[float, float]]
) -> FloatArray:
    """Return [c, a_1, b_1, ...] by linear least squares for fixed frequencies and dampings."""
    columns = [np.ones_like(tau_s)]
    for f_hz, zeta in seeds:
        omega = 2.0 * math.pi * f_hz
        envelope = np.exp(-zeta * omega * tau_s)
        omega_d = omega * math.sqrt(1.0 - zeta * zeta)
        columns += [envelope * np.cos(omega_d * tau_s), envelope * np.sin(omega_d * tau_s)]
    coefficients: FloatArray = lstsq(np.column_stack(columns), y)[0]
    return coefficients


def _fit(tau_s: FloatArray, y: FloatArray, seeds: Sequence[tuple[float, float]]) -> FloatArray:
    """Return the least-squares parameters [c, (f, ζ, a, b)...], seeded by the pencil."""
    linear = _linear_coefficients(tau_s, y, seeds)
    start = [linear[0]]
    for i, (f_hz, zeta) in enumerate(seeds):
        start += [f_hz, zeta, linear[1 + 2 * i], linear[2 + 2 * i]]
    result = least_squares(lambda p: _model(p, tau_s) - y, np.asarray(start), method='lm',
                           x_scale='jac')
    params: FloatArray = result.x
    return params


def _modal_fit(
    tau_s: FloatArray, y: FloatArray, scale: float, params: FloatArray, t: FloatArray
) -> ModalFit:
    """Turn fitted (scaled) parameters into a `ModalFit` with standard errors."""
    residual = _model(params, tau_s) - y / scale
    dof = max(tau_s.size - params.size, 1)
    sigma = math.sqrt(float(residual @ residual) / dof)
    jac = _jacobian(params, tau_s)
    try:
        covariance = np.linalg.inv(jac.T @ jac) * sigma * sigma
        std = np.sqrt(np.abs(np.diag(covariance)))
    except np.linalg.LinAlgError:
        std = np.full(params.size, math.inf)
    modes = []
    span_s = float(tau_s[-1])
    for i, (f_hz, zeta, a, b) in enumerate(params[1:].reshape(-1, 4)):
        f_std, z_std, a_std, b_std = std[1 + 4 * i: 5 + 4 * i]
        amplitude = math.hypot(a, b)
        amplitude_std = math.hypot(a_std, b_std)
        if (not 0.0 <= zeta < MAX_IDENTIFIED_DAMPING or f_hz * span_s < MIN_PERIODS
                or amplitude < MIN_AMPLITUDE_SNR * amplitude_std):
            continue
        modes.append(IdentifiedMode(float(f_hz), float(zeta), amplitude * scale,
                                    float(f_std), float(z_std)))
    modes.sort(key=lambda m: m.frequency_hz)
    return ModalFit(tuple(modes), float(params[0]) * scale, sigma * scale, float(t[0]),
                    float(t[-1]))


def _jacobian(params: FloatArray, tau_s: FloatArray) -> FloatArray:
    """Return the model's Jacobian in its parameters by central differences, shape (n, p)."""
    jac = np.empty((tau_s.size, params.size))
    for j in range(params.size):
        step = 1e-6 * max(abs(params[j]), 1e-3)
        up, down = params.copy(), params.copy()
        up[j] += step
        down[j] -= step
        jac[:, j] = (_model(up, tau_s) - _model(down, tau_s)) / (2.0 * step)
    return jac


# --------------------------------------------------------------------------- runs


@dataclass(frozen=True, eq=False)
class RunRecord:
    """The arrays of one run that the analysis needs, from a simulation or a bag.

    Attributes
    ----------
    raw_time_s, raw_accel_mps2 : ndarray, shape (m,)
        Stamps [s] and values [m/s²] of the raw controller command (cmd_accel_raw).
    time_s : ndarray, shape (n,)
        Stamps of the link states [s], ascending.
    tip_deflection_m : ndarray, shape (n,)
        Tip deflection [m], positive along gravity.
    natural_frequencies_hz : ndarray, shape (n, N) or None
        Instantaneous natural frequencies ωₙ(a)/2π reported with each state [Hz].
    base_frequencies_hz : ndarray, shape (N,) or None
        ωₙ,b / 2π at a = 0 [Hz], for the frequency ratio.
    shaper_duration_s : float
        Duration of the shaper in force [s] (0 for none).
    final_static_tip_m : float or None
        Quasi-static tip deflection at the final command [m]; None: estimate it (the offset
        of the free-decay fit, else the window mean).
    """

    raw_time_s: FloatArray
    raw_accel_mps2: FloatArray
    time_s: FloatArray
    tip_deflection_m: FloatArray
    natural_frequencies_hz: FloatArray | None
    base_frequencies_hz: FloatArray | None
    shaper_duration_s: float
    final_static_tip_m: float | None = None


@dataclass(frozen=True)
class RunMetrics:
    """Vibration measures of a run (see the module docstring for the definitions).

    Attributes
    ----------
    motion_start_s, command_end_s : float
        Motion start and raw command end [s].
    window_start_s, window_end_s : float
        Residual window [s].
    residual_p2p_m : float
        Residual vibration [m].
    final_static_tip_m : float
        Quasi-static tip deflection at the final command [m].
    peak_tip_deflection_m : float
        Largest tip deflection from the motion start on [m].
    peak_excursion_m : float
        Largest |tip - final static| from the motion start on [m].
    settling_time_s : float or None
        Settling time from the motion start [s]; None if not settled in the record.
    settling_band_m : float
        Half-width of the settling band [m].
    frequency_range_hz : tuple of (float, float)
        Per mode, min and max of the instantaneous natural frequency over the run [Hz];
        empty if the record has none.
    final_frequencies_hz : tuple of float
        Instantaneous natural frequencies at the end of the record [Hz] (where the free decay
        is identified); empty if none.
    freq_ratio_min, freq_ratio_max : float or None
        Min and max of ω₁(a)/ω₁,b over the run [-]; None without frequencies.
    """

    motion_start_s: float
    command_end_s: float
    window_start_s: float
    window_end_s: float
    residual_p2p_m: float
    final_static_tip_m: float
    peak_tip_deflection_m: float
    peak_excursion_m: float
    settling_time_s: float | None
    settling_band_m: float
    frequency_range_hz: tuple[tuple[float, float], ...]
    final_frequencies_hz: tuple[float, ...]
    freq_ratio_min: float | None
    freq_ratio_max: float | None


@dataclass(frozen=True)
class RunAnalysis:
    """`RunMetrics` plus the modes identified from the free decay.

    Attributes
    ----------
    metrics : RunMetrics
        Residual, settling, peaks, frequency range.
    fit : ModalFit or None
        Free-decay fit over the residual window; None if it failed.
    fit_error : str
        Why the identification failed ('' if it did not).
    """

    metrics: RunMetrics
    fit: ModalFit | None
    fit_error: str


def run_metrics(record: RunRecord, final_static_tip_m: float | None = None) -> RunMetrics:
    """Return the vibration measures of a run.

    Parameters
    ----------
    record : RunRecord
        The run.
    final_static_tip_m : float, optional
        Quasi-static tip deflection at the final command [m] if `record` does not carry one;
        default: the mean tip deflection over the residual window.

    Returns
    -------
    RunMetrics

    Raises
    ------
    AnalysisError
        If an array is invalid or the record does not cover the residual window.
    """
    raw_t, raw = _checked_series(record.raw_time_s, record.raw_accel_mps2, 'raw command')
    t, tip = _checked_series(record.time_s, record.tip_deflection_m, 'tip deflection')
    start = motion_start_s(raw_t, raw)
    end = command_end_s(raw_t, raw)
    window_start = end + record.shaper_duration_s
    inside = _window(t, window_start, RESIDUAL_WINDOW_S, 'residual vibration')
    static = record.final_static_tip_m
    if static is None:
        static = float(np.mean(tip[inside])) if final_static_tip_m is None else final_static_tip_m
    moving = t >= start
    if not moving.any():
        msg = f'tip deflection: no sample after the motion start {start:.6g} s'
        raise AnalysisError(msg)
    excursion = float(np.max(np.abs(tip[moving] - static)))
    ranges: tuple[tuple[float, float], ...] = ()
    finals: tuple[float, ...] = ()
    ratio_min = ratio_max = None
    freqs = record.natural_frequencies_hz
    if freqs is not None and freqs.size:
        ranges = tuple((float(lo), float(hi))
                       for lo, hi in zip(freqs.min(axis=0), freqs.max(axis=0), strict=True))
        finals = tuple(float(f) for f in freqs[-1])
        if record.base_frequencies_hz is not None and record.base_frequencies_hz.size:
            base = float(record.base_frequencies_hz[0])
            ratio_min, ratio_max = ranges[0][0] / base, ranges[0][1] / base
    return RunMetrics(
        motion_start_s=start, command_end_s=end, window_start_s=window_start,
        window_end_s=window_start + RESIDUAL_WINDOW_S,
        residual_p2p_m=residual_p2p_m(t, tip, window_start, static),
        final_static_tip_m=static, peak_tip_deflection_m=float(np.max(tip[moving])),
        peak_excursion_m=excursion, settling_time_s=settling_time_s(t, tip, static, start),
        settling_band_m=SETTLING_BAND_FRACTION * excursion, frequency_range_hz=ranges,
        final_frequencies_hz=finals, freq_ratio_min=ratio_min, freq_ratio_max=ratio_max)


def analyze_run(record: RunRecord, n_modes: int = 2) -> RunAnalysis:
    """Measure a run and identify its modes from the free decay after the window start.

    Parameters
    ----------
    record : RunRecord
        The run. The free decay is the residual window: the shaped command holds its final
        value there, and a record that goes on may hold something else (e.g. sim_node's
        command timeout after the controller has stopped publishing).
    n_modes : int, optional
        Modes to look for, >= 1; default 2 (the paper's first two).

    Returns
    -------
    RunAnalysis
        If the identification fails, ``fit`` is None and ``fit_error`` says why; the metrics
        use the fit's offset as the final static deflection when the record has none.

    Raises
    ------
    AnalysisError
        If an array is invalid or the record does not cover the residual window.
    """
    metrics = run_metrics(record)  # validates the record and the window first
    t = np.asarray(record.time_s, dtype=np.float64)
    tip = np.asarray(record.tip_deflection_m, dtype=np.float64)
    decay = ((t >= metrics.window_start_s - COVER_TOL_S)
             & (t <= metrics.window_end_s + COVER_TOL_S))
    fit: ModalFit | None = None
    error = ''
    try:
        fit = identify_modes(t[decay], tip[decay], n_modes)
    except AnalysisError as err:
        error = str(err)
    if fit is not None and record.final_static_tip_m is None:
        metrics = run_metrics(record, fit.offset_m)
    return RunAnalysis(metrics, fit, error)
