"""Modes of one free-vibration window, and whether to trust them (pure).

`fit_window` is the one place where the online identifier calls the offline modal
identification (`flexlink_tools.analysis.identify_modes`: matrix pencil seed, then nonlinear
least squares of damped sinusoids plus a constant); everything else here works on its result.

Quality is the coefficient of determination of that fit, R² = 1 - σ_e² / var(y) [-], with σ_e
the fit's root-mean-square misfit: 1 for an exact decay, near 0 for noise that the model cannot
follow (a fit to pure noise still returns "modes", with a small R²).
"""

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from flexlink_tools.analysis import identify_modes
from flexlink_tools.errors import AnalysisError


@dataclass(frozen=True)
class WindowFit:
    """Modes identified in one window, ascending in frequency.

    Attributes
    ----------
    frequencies_hz, frequency_std_hz : tuple of float
        Undamped natural frequencies [Hz] and their standard errors [Hz].
    damping_ratios, damping_std : tuple of float
        Damping ratios [-] and their standard errors [-].
    quality : float
        R² of the fit [-], <= 1.
    """

    frequencies_hz: tuple[float, ...]
    damping_ratios: tuple[float, ...]
    frequency_std_hz: tuple[float, ...]
    damping_std: tuple[float, ...]
    quality: float


def fit_window(time_s: npt.ArrayLike, values: npt.ArrayLike, n_modes: int) -> WindowFit:
    """Identify up to `n_modes` modes of a free decay [s, any unit].

    Raises
    ------
    AnalysisError
        If the samples are invalid or hold no oscillation (from the identification).
    """
    y = np.asarray(values, dtype=np.float64)
    fit = identify_modes(time_s, y, n_modes)
    variance = float(np.var(y))
    quality = 1.0 - fit.rms_error_m ** 2 / variance if variance > 0.0 else 0.0
    return WindowFit(tuple(m.frequency_hz for m in fit.modes),
                     tuple(m.damping_ratio for m in fit.modes),
                     tuple(m.frequency_std_hz for m in fit.modes),
                     tuple(m.damping_std for m in fit.modes), float(quality))


def judge(fit: WindowFit, min_quality: float, max_frequency_rel_std: float) -> str:
    """Return why `fit` is not to be trusted, '' if it is.

    Refused: no mode; R² below `min_quality` [-]; a frequency whose standard error exceeds
    `max_frequency_rel_std` [-] of it, or that is not finite.
    """
    if not fit.frequencies_hz:
        return 'no mode identified above the noise'
    if not fit.quality >= min_quality:
        return (f'fit quality R^2 = {fit.quality:.3f} below min_quality = {min_quality}: '
                'noise, not a free decay')
    for f_hz, std_hz in zip(fit.frequencies_hz, fit.frequency_std_hz, strict=True):
        if not (np.isfinite(f_hz) and np.isfinite(std_hz) and std_hz <= max_frequency_rel_std
                * f_hz):
            return (f'frequency {f_hz:.4g} Hz uncertain: standard error {std_hz:.3g} Hz above '
                    f'max_frequency_rel_std = {max_frequency_rel_std} of it')
    return ''


def identify(time_s: npt.ArrayLike, values: npt.ArrayLike, n_modes: int, min_quality: float,
             max_frequency_rel_std: float) -> tuple[WindowFit | None, str]:
    """Return (fit, '') for a trusted fit, else (fit or None, why not)."""
    try:
        fit = fit_window(time_s, values, n_modes)
    except (AnalysisError, ValueError, ArithmeticError, np.linalg.LinAlgError) as err:
        # not only AnalysisError: a numerical failure inside the fit (an overflow that reaches
        # a least-squares solve as inf) is a window that cannot be identified, not a crash
        return None, f'identification failed: {err}'
    return fit, judge(fit, min_quality, max_frequency_rel_std)
