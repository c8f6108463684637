"""Clamped-free (cantilever) Euler-Bernoulli mode shapes, evaluated stably for high modes.

Shin and Rhim (2015), eq. (21), write the mode shape as
``A_r [sin βx - sinh βx - h_r (cos βx - cosh βx)]`` with ``cos βL cosh βL + 1 = 0``. That form
subtracts numbers of size ``e^{βL}/2`` that agree to within ``e^{-βL}``: in double precision
it loses all digits from mode ~6 on (``e^{βL} ~ 1e10`` at mode 7). Here the same function is
written with ``σ = 1/h_r`` in the classical cantilever normalisation (Blevins, *Formulas for
natural frequency and mode shape*, table 8-1)

    φ(x) = cosh βx - cos βx - σ (sinh βx - sin βx),
    σ = (cosh βL + cos βL) / (sinh βL + sin βL),

and the growing part ``cosh βx - σ sinh βx`` is rewritten exactly with ``ε = e^{-βL}``:

    (1 - σ) e^{βx} / 2 = B e^{β(x-L)},   B = (sin βL - cos βL - ε) / D,
    D = 1 - ε^2 + 2 ε sin βL,            σ = (1 + ε^2 + 2 ε cos βL) / D,

so that ``φ(x) = (1 + σ)/2 e^{-βx} + B e^{β(x-L)} - cos βx + σ sin βx``: every term is
bounded by a few units for ``0 <= x <= L``, for any mode.

Normalisation and orientation: with exact roots, ``(1/L) ∫_0^L φ² dx = 1`` and
``|φ(L)| = 2`` hold exactly for this form, so modal coordinates multiplying φ carry the unit of
the deflection [m]. The sign of each mode is flipped where needed so that ``φ_n(L) = +2``.
"""

import math

import numpy as np
from flexlink_common.validation import Bounds, checked, checked_int
from numpy.typing import ArrayLike, NDArray

from flexlink_sim.errors import BeamConfigError

# The k-th root of cos x cosh x + 1 = 0 lies in ((k-1)π, kπ): g(x) = cos x + sech x is
# positive at 0 and alternates in sign at multiples of π because |sech kπ| < 1 for k >= 1.
# brentq's absolute tolerance on the root [-]; roots are O(1..100), so this is ~1 ulp.
_ROOT_XTOL = 1e-15
_ROOT_RTOL = 4.0 * np.finfo(float).eps

#: `solved_beta_l` (12): the first 12 cantilever roots βₙL [-] as the solver returned them where
#: they were tabulated (the package's tests hold them within 4 ulp of the solver wherever they
#: run, whose libm may round cos and exp otherwise); the first five are Blevins' table 8-1 to
#: 1e-6. Every machine's model of up to 12 modes uses these same roots.
TABULATED_BETA_L = tuple(map(float.fromhex, (
    '0x1.e006d1fbb6e39p+0', '0x1.2c6bfd372454bp+2', '0x1.f6b4588acf91ep+2',
    '0x1.5fdb783e4407bp+3', '0x1.c463aef732dd7p+3', '0x1.1475cc8e1c46ap+4',
    '0x1.46b9c348305acp+4', '0x1.78fdb9eff69a1p+4', '0x1.ab41b09887579p+4',
    '0x1.dd85a7410f54fp+4', '0x1.07e4cef4cbd99p+5', '0x1.2106ca4910069p+5')))

#: Highest derivative order of a mode shape that `cantilever_mode_shapes` evaluates.
MAX_DERIVATIVE = 4
_MODE_COUNT = Bounds.of('-', at_least=1)
_DERIVATIVE_ORDER = Bounds.of('-', at_least=0, at_most=MAX_DERIVATIVE)
_LENGTH_M = Bounds.of('m', above=0.0)


def _characteristic(x: float) -> float:
    """Return ``cos x + sech x`` [-], whose zeros are the cantilever roots βL.

    ``cos x cosh x + 1 = 0`` divided by ``cosh x``; sech is written as
    ``2 e^{-x} / (1 + e^{-2x})`` so that it underflows to 0 instead of overflowing cosh.
    """
    decay = math.exp(-x)
    return math.cos(x) + 2.0 * decay / (1.0 + decay * decay)


def cantilever_beta_l(num_modes: int) -> NDArray[np.float64]:
    """Return the first roots βₙL of the cantilever equation ``cos βL cosh βL + 1 = 0``.

    The first 12 are the solver's roots (`solved_beta_l`) kept as constants
    (`TABULATED_BETA_L`), so that a model of 12 modes or fewer needs no scipy.optimize (a
    quarter of a second of CPU at every sim_node start); more are solved.

    Parameters
    ----------
    num_modes : int
        Number of roots N [-], >= 1.

    Returns
    -------
    numpy.ndarray
        βₙL [-], shape (N,), ascending: 1.875104, 4.694091, 7.854757, ...; they approach the
        asymptote (2n - 1)π/2.

    Raises
    ------
    BeamConfigError
        If `num_modes` is not an integer >= 1.
    """
    count = checked_int('num_modes', num_modes, _MODE_COUNT, BeamConfigError)
    if count <= len(TABULATED_BETA_L):
        return np.array(TABULATED_BETA_L[:count])
    return solved_beta_l(count)


def solved_beta_l(num_modes: int) -> NDArray[np.float64]:
    """Return `cantilever_beta_l` (`num_modes`) found by ``scipy.optimize.brentq``.

    The k-th root is bracketed in ((k-1)π, kπ) and solved to about 1 ulp
    (`_ROOT_XTOL`, `_ROOT_RTOL`).

    Raises
    ------
    BeamConfigError
        If `num_modes` is not an integer >= 1.
    """
    # deferred: scipy.optimize costs ~0.25 s of start-up beside scipy.linalg, which a model
    # of up to len(TABULATED_BETA_L) modes does without
    from scipy.optimize import brentq

    count = checked_int('num_modes', num_modes, _MODE_COUNT, BeamConfigError)
    roots = np.empty(count)
    for index in range(count):
        lower = index * math.pi
        upper = (index + 1) * math.pi
        roots[index] = brentq(_characteristic, lower, upper, xtol=_ROOT_XTOL, rtol=_ROOT_RTOL)
    return roots


def _shape_in_z(z: NDArray[np.float64], beta_l: float, derivative: int) -> NDArray[np.float64]:
    """Return ``d^k φ / dz^k`` [-] of the classical (unoriented) mode at ``z = βx``.

    Uses the bounded form of the module docstring; the k-th derivative of the trigonometric
    part is a phase shift by kπ/2.
    """
    decay = math.exp(-beta_l)
    denominator = 1.0 - decay * decay + 2.0 * decay * math.sin(beta_l)
    sigma = (1.0 + decay * decay + 2.0 * decay * math.cos(beta_l)) / denominator
    decaying_coeff = 0.5 * (1.0 + sigma) * (-1.0) ** derivative
    growing_coeff = (math.sin(beta_l) - math.cos(beta_l) - decay) / denominator
    phase = z + 0.5 * math.pi * derivative
    return (
        decaying_coeff * np.exp(-z)
        + growing_coeff * np.exp(z - beta_l)
        - np.cos(phase)
        + sigma * np.sin(phase)
    )


def cantilever_mode_shapes(
    x_m: ArrayLike, length_m: float, num_modes: int, derivative: int = 0
) -> NDArray[np.float64]:
    """Evaluate the normalised cantilever mode shapes (or a derivative) at positions `x_m`.

    Parameters
    ----------
    x_m : array_like
        Positions along the beam from the clamped base [m], shape (P,), 0 <= x <= L (values
        outside are evaluated by the same formula but have no physical meaning).
    length_m : float
        Beam length L [m], > 0.
    num_modes : int
        Number of modes N [-], >= 1.
    derivative : int, optional
        Derivative order k [-], 0 <= k <= 4; default 0 (the shape itself).

    Returns
    -------
    numpy.ndarray
        ``d^k φₙ / dx^k`` [1/m^k], shape (P, N); φ itself is dimensionless, normalised to
        ``(1/L) ∫ φ² dx = 1`` and oriented so that ``φₙ(L) = +2``.

    Raises
    ------
    BeamConfigError
        If `length_m` is not finite and > 0, `num_modes` is not an integer >= 1, or
        `derivative` is outside 0..4.
    """
    length_m = checked('length_m', length_m, _LENGTH_M, BeamConfigError)
    derivative = checked_int('derivative', derivative, _DERIVATIVE_ORDER, BeamConfigError)
    positions_m = np.atleast_1d(np.asarray(x_m, dtype=float))
    beta_l = cantilever_beta_l(num_modes)
    shapes = np.empty((positions_m.size, beta_l.size))
    xi = positions_m.ravel() / length_m
    tip = np.ones(1)
    for index, root in enumerate(beta_l):
        # Orientation: flip modes whose classical tip value is -2 (the even ones).
        sign = math.copysign(1.0, float(_shape_in_z(tip * root, float(root), 0)[0]))
        scale = sign * (float(root) / length_m) ** derivative
        shapes[:, index] = scale * _shape_in_z(xi * root, float(root), derivative)
    return shapes
