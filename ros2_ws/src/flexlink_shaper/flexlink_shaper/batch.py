"""Shaping a whole sampled trajectory at once: y(t) = Σ_i A_i x(t - T_i) with one shaper.

The raw command is the model of `flexlink_shaper.raw_command`; the result equals the streaming
`flexlink_shaper.fixed_filter.FixedFilter` without shaper changes, to rounding.
"""

import math
from typing import Literal

import numpy as np
import numpy.typing as npt

from flexlink_shaper.errors import SampleError
from flexlink_shaper.raw_command import (
    DEFAULT_MAX_INTERP_GAP_S,
    UNIFORM_RTOL,
    FloatArray,
    check_interp_gap,
    interp_knots,
)
from flexlink_shaper.shapers import Shaper


def _checked_trajectory(
    stamps_s: npt.ArrayLike, samples: npt.ArrayLike, level: npt.ArrayLike | None
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Return stamps (m,), samples (m, c), the initial level (c,) and the gaps (m - 1,) [s].

    Raises
    ------
    SampleError
        If stamps are not finite or not strictly ascending, values are not finite, or shapes
        do not match.
    """
    stamps = np.asarray(stamps_s, dtype=np.float64).reshape(-1)
    values = np.asarray(samples, dtype=np.float64)
    values = values.reshape(values.shape[0], -1) if values.ndim else values.reshape(1, 1)
    if stamps.size == 0 or values.shape[0] != stamps.size:
        msg = f'samples must have one row per stamp, got {values.shape} for {stamps.size} stamps'
        raise SampleError(msg)
    if not (np.all(np.isfinite(stamps)) and np.all(np.isfinite(values))):
        msg = 'stamps_s and samples must be finite'
        raise SampleError(msg)
    gaps = np.diff(stamps)
    if np.any(gaps <= 0.0):
        k = int(np.argmax(gaps <= 0.0)) + 1
        msg = f'stamps_s must strictly ascend, got {stamps[k]!r} after {stamps[k - 1]!r} s'
        raise SampleError(msg)
    start = (np.zeros(values.shape[1]) if level is None
             else np.asarray(level, dtype=np.float64).reshape(-1))
    if start.shape != (values.shape[1],) or not np.all(np.isfinite(start)):
        msg = f'level must be {values.shape[1]} finite values, got {level!r}'
        raise SampleError(msg)
    return stamps, values, start, gaps


def _knots(
    stamps: FloatArray, values: FloatArray, start: FloatArray, gaps: FloatArray, gap_s: float
) -> tuple[FloatArray, FloatArray]:
    """Return the knots (times (k,), values (c, k)) of validated samples; see `raw_knots`."""
    hold_t = np.nextafter(stamps, -math.inf)
    previous_t = np.concatenate([[-math.inf], stamps[:-1]])
    is_step = np.concatenate([[True], gaps > gap_s]) & (hold_t > previous_t)
    previous_x = np.vstack([start, values[:-1]])
    # sample k's knot sits after the k samples and the hold knots of the steps up to k
    position = np.arange(stamps.size) + np.cumsum(is_step)
    knot_t = np.empty(stamps.size + int(np.sum(is_step)))
    knot_x = np.empty((values.shape[1], knot_t.size))
    knot_t[position] = stamps
    knot_x[:, position] = values.T
    knot_t[position[is_step] - 1] = hold_t[is_step]
    knot_x[:, position[is_step] - 1] = previous_x[is_step].T
    return knot_t, knot_x


def raw_knots(
    stamps_s: npt.ArrayLike,
    samples: npt.ArrayLike,
    *,
    max_interp_gap_s: float = DEFAULT_MAX_INTERP_GAP_S,
    level: npt.ArrayLike | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Return the knots of the raw command model for a whole sampled trajectory.

    Parameters
    ----------
    stamps_s : array_like, shape (m,)
        Sample times [s], finite, strictly ascending, m >= 1.
    samples : array_like, shape (m,) or (m, c)
        Raw command [unit of the command], finite.
    max_interp_gap_s : float, optional
        Largest gap interpolated linearly [s], >= 0; default `DEFAULT_MAX_INTERP_GAP_S`.
    level : array_like, shape (c,), optional
        Raw level before the first sample [unit]; default zeros.

    Returns
    -------
    knot_t : ndarray, shape (k,)
        Knot times [s], strictly ascending: every stamp, plus a hold knot just below each
        stamp that ends a gap (and below the first).
    knot_x : ndarray, shape (c, k)
        Knot values [unit of the command].

    Raises
    ------
    SampleError
        If stamps are not finite or not strictly ascending, values are not finite, or shapes
        do not match.
    ShaperConfigError
        If `max_interp_gap_s` is negative or not finite.
    """
    gap_s = check_interp_gap(max_interp_gap_s)
    return _knots(*_checked_trajectory(stamps_s, samples, level), gap_s)


def uniform_period_s(gaps_s: FloatArray, max_interp_gap_s: float) -> float | None:
    """Return the sample period if the stamps form a uniform grid of ramps, else None.

    Uniform means every gap equals the mean period within `UNIFORM_RTOL` (float noise of the
    stamps) and no gap is a step (period <= `max_interp_gap_s`).

    Parameters
    ----------
    gaps_s : ndarray, shape (m - 1,)
        Gaps between validated, ascending sample times [s].
    max_interp_gap_s : float
        Largest gap interpolated linearly [s].

    Returns
    -------
    float or None
        The period [s], or None (also for fewer than 3 samples).
    """
    if gaps_s.size < 2:
        return None
    period_s = float(np.mean(gaps_s))
    if period_s > max_interp_gap_s:
        return None
    low, high = float(np.min(gaps_s)), float(np.max(gaps_s))
    return period_s if high - low <= UNIFORM_RTOL * period_s else None


def fractional_delay_kernel(shaper: Shaper, period_s: float) -> FloatArray:
    """Return the FIR kernel of `shaper` on a uniform grid, with exact fractional delays.

    Impulse i at T_i = (m_i + φ_i) · period, 0 <= φ_i < 1, becomes the taps A_i (1 - φ_i) at
    m_i and A_i φ_i at m_i + 1: evaluating the linearly interpolated command at t_k - T_i,
    not a delay rounded to m_i or m_i + 1.

    Parameters
    ----------
    shaper : Shaper
        The shaper.
    period_s : float
        Sample period [s], > 0.

    Returns
    -------
    ndarray, shape (m_N + 2,)
        Kernel [-], sums to 1.
    """
    q = shaper.times_s / period_s
    m = np.floor(q).astype(np.int64)
    phi = q - m
    kernel = np.zeros(int(m[-1]) + 2)
    np.add.at(kernel, m, shaper.amplitudes * (1.0 - phi))
    np.add.at(kernel, m + 1, shaper.amplitudes * phi)
    return kernel


def _fir_batch(
    values: FloatArray, start: FloatArray, shaper: Shaper, period_s: float
) -> FloatArray:
    """Shape samples on a uniform grid of ramps by FFT convolution; returns shape (c, m)."""
    level_is_zero = not np.any(start)
    # zero before the first sample, so the convolution's zero padding is the level
    increments = values if level_is_zero else values - start
    # deferred: scipy.signal costs ~1 s of start-up, and only whole-trajectory runs need it
    from scipy.signal import oaconvolve

    kernel = fractional_delay_kernel(shaper, period_s)
    n = values.shape[0]
    y = oaconvolve(increments, kernel[:, None], axes=0)[:n]
    if not level_is_zero:
        y += start
    # The first sample is a step from the level: a query between the (virtual) previous stamp
    # and t_0 sees the level, where the kernel interpolated (1 - φ) of the way to x_0.
    q = shaper.times_s / period_s
    m = np.floor(q).astype(np.int64)
    phi = q - m
    for i in np.flatnonzero((phi > 0.0) & (m < n)):
        y[m[i]] -= shaper.amplitudes[i] * (1.0 - phi[i]) * increments[0]
    result: FloatArray = y.T
    return result


def shape_batch(
    stamps_s: npt.ArrayLike,
    samples: npt.ArrayLike,
    shaper: Shaper,
    *,
    max_interp_gap_s: float = DEFAULT_MAX_INTERP_GAP_S,
    level: npt.ArrayLike | None = None,
    times_s: npt.ArrayLike | None = None,
    method: Literal['auto', 'interp', 'fir'] = 'auto',
) -> FloatArray:
    """Shape a whole sampled trajectory with one shaper: y(t) = Σ_i A_i x(t - T_i).

    Same model as the streaming filter (module docstring) without shaper changes, and causal
    like it: at an evaluation time t only samples stamped <= t count (the raw command holds the
    newest of them).

    Two methods compute it:

    - ``'interp'``: Σ_i A_i np.interp(t - T_i) on the knots of the raw command, any stamps and
      evaluation times. Agrees with the streaming filter to rounding (1e-12).
    - ``'fir'``: on a uniform grid of ramps (`uniform_period_s`) the same sum is a convolution
      with `fractional_delay_kernel`, done by ``scipy.signal.oaconvolve``: as fast as an FFT
      convolution with delays rounded to the grid, but exact. It treats the stamps as the
      ideal grid, so it differs from ``'interp'`` by at most ``UNIFORM_RTOL`` times the
      per-sample increments, plus FFT rounding (about 1e-15 of the signal).

    ``'auto'`` picks ``'fir'`` when the grid is uniform and `times_s` is None.

    Parameters
    ----------
    stamps_s : array_like, shape (m,)
        Sample times [s], strictly ascending.
    samples : array_like, shape (m,) or (m, c)
        Raw command [unit of the command].
    shaper : Shaper
        The shaper.
    max_interp_gap_s : float, optional
        Largest gap interpolated linearly [s]; default `DEFAULT_MAX_INTERP_GAP_S`.
    level : array_like, shape (c,), optional
        Raw level before the first sample [unit]; default zeros.
    times_s : array_like, shape (p,), optional
        Evaluation times [s]; default `stamps_s`.
    method : {'auto', 'interp', 'fir'}, optional
        Computation method (see above); default ``'auto'``.

    Returns
    -------
    ndarray, shape (p,) or (p, c)
        Shaped command [unit of the command]; 1-D if `samples` is 1-D.

    Raises
    ------
    SampleError
        As `raw_knots`, if `times_s` is not finite, or ``method='fir'`` is asked for stamps
        that are not a uniform grid of ramps, or together with `times_s`.
    ShaperConfigError
        If `max_interp_gap_s` is negative or not finite.
    """
    gap_s = check_interp_gap(max_interp_gap_s)
    stamps, values, start, gaps = _checked_trajectory(stamps_s, samples, level)
    period_s = uniform_period_s(gaps, gap_s) if times_s is None else None
    if method == 'fir' and period_s is None:
        msg = ("method='fir' needs stamps on a uniform grid of ramps (gaps equal within "
               f'{UNIFORM_RTOL} relative and <= max_interp_gap_s) and no times_s')
        raise SampleError(msg)
    if period_s is not None and method != 'interp':
        y = _fir_batch(values, start, shaper, period_s)
    else:
        knot_t, knot_x = _knots(stamps, values, start, gaps, gap_s)
        if times_s is None:
            t_eval, known_s = stamps, stamps  # at a stamp, every query t - T_i <= t is known
        else:
            t_eval = np.asarray(times_s, dtype=np.float64).reshape(-1)
            if not np.all(np.isfinite(t_eval)):
                msg = 'times_s must be finite'
                raise SampleError(msg)
            # newest stamp <= t: the ramp towards a later sample is not known yet at t
            newest = np.searchsorted(stamps, t_eval, side='right') - 1
            known_s = np.where(newest >= 0, stamps[np.maximum(newest, 0)], -math.inf)
        y = np.zeros((knot_x.shape[0], t_eval.size))
        for amplitude, delay_s in zip(shaper.amplitudes, shaper.times_s, strict=True):
            y += amplitude * interp_knots(knot_t, knot_x, np.minimum(t_eval - delay_s, known_s))
    result: FloatArray = y[0] if np.ndim(samples) == 1 else y.T
    return result
