"""Residual vibration (sensitivity) of an impulse sequence, and its insensitivity band.

One implementation, used by the shaper design, the EI-family solver, the tests, the CLI and its
plot (Klipper writes this formula twice, in klippy/extras/shaper_calibrate.py and
scripts/graph_shaper.py; we do not).

Model (Singer & Seering 1990, eq. 4-6; Singhose et al. 1994): a second-order mode of natural
frequency ω [rad/s] and damping ratio ζ [-] receives impulses of amplitude A_i at times t_i.
After the last impulse t_N, its vibration amplitude relative to that of a single unit impulse is

    V(ω, ζ) = e^(-ζ ω t_N) sqrt(C² + S²),
    C = Σ A_i e^(ζ ω t_i) cos(ω_d t_i),  S = Σ A_i e^(ζ ω t_i) sin(ω_d t_i),  ω_d = ω sqrt(1 - ζ²).

With q = ζ + i sqrt(1 - ζ²) this is the modulus of the phasor

    P(ω) = Σ A_i exp(ω q (t_i - t_N)),

which is what the code evaluates: every exponent has a non-positive real part (no overflow for
large ζ ω t), and P is analytic in ω, so its derivatives are P^(k)(ω) = Σ A_i (q Δt_i)^k e^(...).
"""

import math

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
ComplexArray = npt.NDArray[np.complex128]

#: Residual may exceed the tolerance by this relative amount and still count as within it, so
#: that an EI hump designed to equal the tolerance (to solver precision) touches, not breaks,
#: the band.
TOUCH_RTOL = 1e-9
#: The band search looks from f_design / BAND_SEARCH_RATIO to f_design * BAND_SEARCH_RATIO.
BAND_SEARCH_RATIO = 20.0
#: Log-spaced grid points per side of the band search; the curve's humps are far wider.
_BAND_GRID_POINTS = 2000


def vibration_phasor(
    amplitudes: npt.ArrayLike,
    times: npt.ArrayLike,
    omega: npt.ArrayLike,
    damping_ratio: float = 0.0,
    order: int = 0,
) -> ComplexArray:
    """Return the residual-vibration phasor P(ω) or its `order`-th derivative in ω.

    Units are free but must agree: `omega` [rad/s] with `times` [s], or a normalised frequency
    ratio with times in radians of the design frequency (as the EI solver uses it).

    Parameters
    ----------
    amplitudes : array_like, shape (n,)
        Impulse amplitudes A_i [-].
    times : array_like, shape (n,)
        Impulse times t_i [s or rad], ascending.
    omega : array_like, shape (m,) or scalar
        Natural frequencies of the mode [rad/s or normalised].
    damping_ratio : float, optional
        Damping ratio ζ of the mode [-], 0 <= ζ < 1; default 0.0.
    order : int, optional
        Derivative order k >= 0 with respect to `omega`; default 0.

    Returns
    -------
    ndarray of complex, shape of `omega`
        P^(k)(ω) = Σ A_i (q Δt_i)^k exp(ω q Δt_i), Δt_i = t_i - t_N, q = ζ + i sqrt(1 - ζ²);
        its modulus at order 0 is the residual vibration V(ω, ζ) [-].

    Raises
    ------
    ValueError
        If `amplitudes` and `times` differ in shape or are empty.
    """
    amps = np.asarray(amplitudes, dtype=np.float64)
    ts = np.asarray(times, dtype=np.float64)
    if amps.ndim != 1 or amps.shape != ts.shape or amps.size == 0:
        msg = f'amplitudes and times must be equal non-empty 1-D arrays, got {amps.shape = }, ' \
            f'{ts.shape = }'
        raise ValueError(msg)
    w = np.asarray(omega, dtype=np.float64)
    q = complex(damping_ratio, math.sqrt(1.0 - damping_ratio * damping_ratio))
    lag = q * (ts - ts[-1])  # shape (n,), real part <= 0
    terms = np.exp(np.multiply.outer(w, lag))  # shape w.shape + (n,)
    weights = amps if order == 0 else amps * lag**order
    result: ComplexArray = terms @ weights.astype(np.complex128)
    return result


def residual_vibration(
    amplitudes: npt.ArrayLike,
    times_s: npt.ArrayLike,
    freq_hz: npt.ArrayLike,
    damping_ratio: float = 0.0,
) -> FloatArray:
    """Return the residual vibration V(f, ζ) of an impulse sequence, vectorised over f.

    Parameters
    ----------
    amplitudes : array_like, shape (n,)
        Impulse amplitudes [-]; for a unit-gain shaper they sum to 1.
    times_s : array_like, shape (n,)
        Impulse times [s], ascending.
    freq_hz : array_like, shape (m,) or scalar
        Natural frequencies of the mode [Hz], >= 0.
    damping_ratio : float, optional
        Damping ratio of the mode [-], 0 <= ζ < 1; default 0.0.

    Returns
    -------
    ndarray, shape of `freq_hz`
        Residual vibration [-] relative to an unshaped unit impulse: 1 for no shaping, 0 where
        the sequence cancels the mode (Singer & Seering 1990, eq. 6).

    Raises
    ------
    ValueError
        If `amplitudes` and `times_s` differ in shape or are empty.
    """
    omega_rad_s = 2.0 * math.pi * np.asarray(freq_hz, dtype=np.float64)
    result: FloatArray = np.abs(vibration_phasor(amplitudes, times_s, omega_rad_s, damping_ratio))
    return result


def insensitivity_range(
    amplitudes: npt.ArrayLike,
    times_s: npt.ArrayLike,
    design_freq_hz: float,
    damping_ratio: float,
    tolerance: float,
) -> tuple[float, float]:
    """Return the frequency band around `design_freq_hz` where the residual stays <= tolerance.

    The band is the connected interval containing the design frequency; for the EI family with
    ``tolerance`` equal to its design tolerance it spans all humps (Singhose et al. 1997, fig. 3).

    Parameters
    ----------
    amplitudes : array_like, shape (n,)
        Impulse amplitudes [-].
    times_s : array_like, shape (n,)
        Impulse times [s], ascending.
    design_freq_hz : float
        Frequency the band is grown from [Hz], > 0.
    damping_ratio : float
        Damping ratio of the mode [-], 0 <= ζ < 1.
    tolerance : float
        Residual-vibration limit [-], 0 < tolerance < 1; exceeding it by a relative `TOUCH_RTOL`
        still counts as within.

    Returns
    -------
    low_hz, high_hz : float
        Band edges [Hz], refined by root finding. ``high_hz`` is ``math.inf`` if the residual
        stays within the tolerance up to ``BAND_SEARCH_RATIO * design_freq_hz`` (possible with
        heavy damping); ``low_hz`` is 0.0 if it does so down to
        ``design_freq_hz / BAND_SEARCH_RATIO`` (only for a tolerance near 1). Both are NaN if
        the residual at the design frequency already exceeds the tolerance (an empty band,
        e.g. for the identity shaper).

    Raises
    ------
    ValueError
        If `amplitudes` and `times_s` differ in shape or are empty.
    """
    # deferred: scipy.optimize costs ~0.7 s of start-up, and residuals alone do not need it
    from scipy.optimize import brentq

    limit = tolerance * (1.0 + TOUCH_RTOL)

    def excess(freq_hz: float) -> float:
        value = residual_vibration(amplitudes, times_s, freq_hz, damping_ratio)
        return float(value) - limit

    if excess(design_freq_hz) > 0.0:
        return math.nan, math.nan
    edges = []
    for end_ratio in (1.0 / BAND_SEARCH_RATIO, BAND_SEARCH_RATIO):
        grid_hz = design_freq_hz * np.geomspace(1.0, end_ratio, _BAND_GRID_POINTS)
        above = residual_vibration(amplitudes, times_s, grid_hz, damping_ratio) > limit
        if not above.any():
            edges.append(math.inf if end_ratio > 1.0 else 0.0)
            continue
        k = int(np.argmax(above))  # first grid point outside the band, k >= 1
        edges.append(float(brentq(excess, grid_hz[k - 1], grid_hz[k], xtol=1e-12, rtol=1e-14)))
    return edges[0], edges[1]
