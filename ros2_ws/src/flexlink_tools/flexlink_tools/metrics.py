"""Measures of a run's vibration: residual, settling, peaks, frequency range (pure).

One implementation serves ``scripts/flexlink simulate`` (a `flexlink_tools.simulation` run) and
``scripts/flexlink analyze`` (a recorded bag): both describe the run as a `RunRecord` of arrays
and call `run_metrics` (for a bag through `flexlink_tools.analysis.analyze_run`), so
"residual" means the same number in both.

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
- Short records (`run_metrics` with ``short_ok``): a record that ends before the 10 s do
  gives the residual over the part of the window it holds, with a note saying so, as long
  as that part holds `MIN_WINDOW_PERIODS` periods of the lowest reported frequency.
"""

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from flexlink_tools.errors import AnalysisError

FloatArray = npt.NDArray[np.float64]

#: Length of the residual-vibration window: the 10 s after the shaped command is final [s].
RESIDUAL_WINDOW_S = 10.0
#: Settling band, as a fraction of the peak excursion from the final static deflection [-].
SETTLING_BAND_FRACTION = 0.05
#: Command samples within this fraction of the command's largest |value| count as equal [-].
HOLD_RTOL = 1e-9
#: A record "covers" an instant if it reaches it within this much: float noise of stamps [s].
COVER_TOL_S = 1e-6
#: A short record's window must hold this many periods of the lowest reported mode [-].
MIN_WINDOW_PERIODS = 2.0


# --------------------------------------------------------------------------- windows


def checked_series(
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
    bad = ~(np.isfinite(t) & np.isfinite(y))
    if bad.any():
        first = int(np.flatnonzero(bad)[0])
        msg = (f'{name}: times and values must be finite; {int(bad.sum())} of {t.size} samples '
               f'are NaN or infinite, the first at sample {first} (t = {t[first]:.6g} s)')
        raise AnalysisError(msg)
    steps = np.flatnonzero(np.diff(t) <= 0.0)
    if steps.size:
        msg = (f'{name}: times must strictly ascend; {steps.size} stamps repeat or go back, '
               f'the first at t = {t[steps[0] + 1]:.6g} s')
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
    t, y = checked_series(stamps_s, values, 'command')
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
    t, y = checked_series(stamps_s, values, 'command')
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
    t, tip = checked_series(time_s, tip_deflection_m, 'tip deflection')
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
    t, tip = checked_series(time_s, tip_deflection_m, 'tip deflection')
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
        Residual window [s]; shorter than `RESIDUAL_WINDOW_S` only for a short record.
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
    window_note : str
        Empty for the full window; else why the window is shorter (a short record).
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
    window_note: str = ''




def _available_window_s(
    t: FloatArray, window_start_s: float, record: RunRecord
) -> tuple[float, str]:
    """Return the residual window's length a short record allows [s] and the note saying so.

    Raises
    ------
    AnalysisError
        If the record holds less than `MIN_WINDOW_PERIODS` periods of the lowest reported
        final frequency after the window start (or nothing at all, without frequencies).
    """
    held_s = float(t[-1]) - window_start_s
    if held_s >= RESIDUAL_WINDOW_S - COVER_TOL_S:
        return RESIDUAL_WINDOW_S, ''
    freqs = record.natural_frequencies_hz
    lowest_hz = float(np.min(freqs[-1])) if freqs is not None and freqs.size else 0.0
    needed_s = MIN_WINDOW_PERIODS / lowest_hz if lowest_hz > 0.0 else COVER_TOL_S
    if t[0] > window_start_s + COVER_TOL_S or held_s < needed_s - COVER_TOL_S:
        msg = (f'residual vibration: the record ({t[0]:.6g} s to {t[-1]:.6g} s) does not cover '
               f'the window from {window_start_s:.6g} s for even {MIN_WINDOW_PERIODS:g} periods '
               f'of the lowest reported mode ({needed_s:.3g} s); record at least '
               f'{window_start_s + needed_s - t[0]:.6g} s')
        raise AnalysisError(msg)
    note = (f'the record ends {held_s:.3g} s after the window start: the residual is over those '
            f'{held_s:.3g} s, not the full {RESIDUAL_WINDOW_S:g} s window')
    return held_s, note


def run_metrics(
    record: RunRecord, final_static_tip_m: float | None = None, short_ok: bool = False
) -> RunMetrics:
    """Return the vibration measures of a run.

    Parameters
    ----------
    record : RunRecord
        The run.
    final_static_tip_m : float, optional
        Quasi-static tip deflection at the final command [m] if `record` does not carry one;
        default: the mean tip deflection over the residual window.
    short_ok : bool, optional
        Accept a record that ends inside the residual window if it holds
        `MIN_WINDOW_PERIODS` periods of the lowest reported final frequency after the window
        start: the window is cut to what it holds and ``window_note`` says so. Default False:
        the full window is required.

    Returns
    -------
    RunMetrics

    Raises
    ------
    AnalysisError
        If an array is invalid or the record does not cover the residual window (with
        `short_ok`: not even the minimum part of it).
    """
    raw_t, raw = checked_series(record.raw_time_s, record.raw_accel_mps2, 'raw command')
    t, tip = checked_series(record.time_s, record.tip_deflection_m, 'tip deflection')
    start = motion_start_s(raw_t, raw)
    end = command_end_s(raw_t, raw)
    window_start = end + record.shaper_duration_s
    length_s, note = (_available_window_s(t, window_start, record) if short_ok
                      else (RESIDUAL_WINDOW_S, ''))
    inside = _window(t, window_start, length_s, 'residual vibration')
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
        window_end_s=window_start + length_s,
        residual_p2p_m=residual_p2p_m(t, tip, window_start, static, length_s),
        final_static_tip_m=static, peak_tip_deflection_m=float(np.max(tip[moving])),
        peak_excursion_m=excursion, settling_time_s=settling_time_s(t, tip, static, start),
        settling_band_m=SETTLING_BAND_FRACTION * excursion, frequency_range_hz=ranges,
        final_frequencies_hz=finals, freq_ratio_min=ratio_min, freq_ratio_max=ratio_max,
        window_note=note)
