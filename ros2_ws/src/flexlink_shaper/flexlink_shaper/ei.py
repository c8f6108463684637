"""Extra-insensitive (EI) shapers with 1, 2 or 3 humps, solved from their defining conditions.

Firmware (Klipper's ``shaper_defs.py``) uses polynomial curve fits in ζ that are valid for a
5 % tolerance only. Here the design is exact for any tolerance V and damping ratio ζ: the
shaper is the solution of its defining equations (Singhose, Seering & Singer 1994 for EI;
Singhose, Porter, Tuttle & Singer 1997 for the multi-hump EI shapers), found with
``scipy.optimize.fsolve`` and seeded from the undamped closed forms.

Normalised units: the design frequency is ω = 1, so impulse times τ are in radians of the
design frequency (t [s] = τ / ω_design [rad/s]) and frequencies are ratios r = ω / ω_design.

Defining conditions of an n-hump EI shaper (n + 2 positive impulses, amplitudes summing to 1).
Its residual-vibration curve V(r) alternates zeros and humps,

    zero, hump, zero, ..., hump, zero     (n humps, n + 1 zeros),

every hump a local maximum equal to the tolerance V, every zero exact. The middle of that
pattern sits at the design frequency r = 1:

- n odd (EI, EI3): a hump at r = 1, i.e. V(1) = V and dV/dr(1) = 0. The residual at the design
  frequency is V, not 0: this is what makes EI insensitive (Singhose et al. 1994, eq. 12; the
  undamped EI is A = [(1+V)/4, (1-V)/2, (1+V)/4], whose residual at r = 1 is exactly V).
- n even (EI2): a zero at r = 1, i.e. P(1) = 0 (paper eq. 32-35 at the design frequency).

The other humps and zeros sit at unknown ratios r that are solved for together with the
amplitudes and times. Counting: 2(n + 1) unknown amplitudes and times, plus one unknown ratio
per free hump or zero; each free hump gives two equations (value, slope), each free zero two
(real and imaginary part of the phasor), the middle point two: a square system of 4n + 2.

With ζ = 0 the solution is the symmetric closed form (half-period spacing); with damping the
impulse spacing and the hump positions shift, which the curve fits only approximate (at
V = 5 %, ζ = 0.2 Singhose's fit, as copied by Klipper, puts its hump at 0.989 of the design
frequency with 4.95 % and its zeros at 3e-4; this design has them exactly).

Shin & Rhim 2015, eqs. 32-35, as used here
------------------------------------------
The paper quotes the undamped two-hump EI shaper of Singhose et al. 1997. Its coefficients
(eq. 33 and the second eq. 34) are right as printed; `_seed_undamped` derives them. Fixed or
made explicit:

- Eq. (32) writes H(e^(j ω_n,b)): a discrete-time notation with the design frequency in the
  exponent, which is identically the zero at the design frequency. The sensitivity curve is
  the continuous-time H(jω) = Σ c_k e^(-j k ΔT ω) at the actual mode frequency ω (the phasor
  of `flexlink_shaper.sensitivity`).
- Eq. (34) is numbered twice (Σ c_i = 1 and X).
- Eq. (35) ΔT = π / ω_n,b is the undamped half period. The paper's model has modal damping
  (eq. 27) but designs undamped; with damping ΔT becomes the damped half period and the
  amplitudes change, which the solver here does (ζ = 0 reproduces eqs. 33-35 to 1e-10).
- The text calls EI "extra-intensity" (it is extra-insensitive) and refers to Fig. 7 for the
  sensitivity curves (they are Fig. 5).
"""

import math
from functools import lru_cache

import numpy as np
import numpy.typing as npt

from flexlink_shaper.errors import ShaperConfigError
from flexlink_shaper.sensitivity import vibration_phasor

FloatArray = npt.NDArray[np.float64]

#: Damping is reached by continuation from ζ = 0 in steps of at most this size [-].
_ZETA_STEP = 0.05
#: Largest residual of the defining equations accepted as a solution [-].
_EQUATION_TOL = 1e-10
#: A failed continuation step is halved at most this many times.
_MAX_HALVINGS = 6


def _seed_undamped(n_humps: int, v_tol: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Return the undamped closed-form shaper and its free hump and zero ratios.

    Parameters
    ----------
    n_humps : int
        1 (EI), 2 (two-hump EI) or 3 (three-hump EI).
    v_tol : float
        Vibration tolerance V [-], 0 < V < 1.

    Returns
    -------
    amplitudes : ndarray, shape (n_humps + 2,)
        Amplitudes [-], sum 1.
    times : ndarray, shape (n_humps + 2,)
        Times [rad], k * π (half-period spacing).
    ratios : ndarray
        Free hump ratios, then free zero ratios [-], each ascending (see `_split`).

    Notes
    -----
    EI (Singhose, Seering & Singer 1994): A = [(1+V)/4, (1-V)/2, (1+V)/4]; V(θ) =
    |(1-V)/2 + (1+V)/2 cos θ| with θ = π r, zero where cos θ = -(1-V)/(1+V).

    Two-hump EI (Singhose et al. 1997, quoted by Shin & Rhim 2015 eqs. 33-35):
    A = [c0, 1/2 - c0, 1/2 - c0, c0], c0 = (3X² + 2X + 3V²) / (16 X),
    X = (V² (sqrt(1 - V²) + 1))^(1/3), spacing ΔT = π / ω. With u = cos(θ/2) the residual is
    |8 c0 u³ + (1 - 8 c0) u|: zeros at u = 0 (the design frequency) and u² = (8c0 - 1)/(8c0),
    humps at u² = (8c0 - 1)/(24 c0). Derivation check: the hump value (2/3)(8c0 - 1)^(3/2) /
    sqrt(3 · 8c0) = V gives 4a³ = 27 V² (a + 1) with a = 8 c0 - 1, whose root is
    a = 3 (X² + V²) / (2 X), i.e. the paper's c0.

    Three-hump EI (Singhose et al. 1997): A1 = A5 = (1 + 3V + 2 sqrt(2V(V+1))) / 16,
    A2 = A4 = (1 - V)/4, A3 = 1 - 2 (A1 + A2). With c = cos θ the residual is
    |4 A1 c² + 2 A2 c + A3 - 2 A1|: a hump V at c = -1 (θ = π, the design frequency), humps at
    the vertex c = -A2 / (4 A1), zeros at the two roots of the quadratic.
    """
    v = v_tol
    if n_humps == 1:
        amps = np.array([(1 + v) / 4, (1 - v) / 2, (1 + v) / 4])
        r_lo = math.acos(-(1 - v) / (1 + v)) / math.pi
        ratios = np.array([r_lo, 2.0 - r_lo])
    elif n_humps == 2:
        x = (v * v * (math.sqrt(1 - v * v) + 1)) ** (1.0 / 3.0)
        c0 = (3 * x * x + 2 * x + 3 * v * v) / (16 * x)
        amps = np.array([c0, 0.5 - c0, 0.5 - c0, c0])
        r_hump = 2.0 / math.pi * math.acos(math.sqrt((8 * c0 - 1) / (24 * c0)))
        r_zero = 2.0 / math.pi * math.acos(math.sqrt((8 * c0 - 1) / (8 * c0)))
        ratios = np.array([r_hump, 2.0 - r_hump, r_zero, 2.0 - r_zero])
    elif n_humps == 3:
        a1 = (1 + 3 * v + 2 * math.sqrt(2 * v * (v + 1))) / 16
        a2 = (1 - v) / 4
        a3 = 1 - 2 * (a1 + a2)
        amps = np.array([a1, a2, a3, a2, a1])
        # 4 a1 c² + 2 a2 c + (a3 - 2 a1) = 0; the larger root is nearer r = 0.
        disc = math.sqrt(4 * a2 * a2 - 16 * a1 * (a3 - 2 * a1))
        c_hi, c_lo = (-2 * a2 + disc) / (8 * a1), (-2 * a2 - disc) / (8 * a1)
        r_z1, r_z2 = math.acos(c_hi) / math.pi, math.acos(c_lo) / math.pi
        r_h1 = math.acos(-a2 / (4 * a1)) / math.pi
        ratios = np.array([r_h1, 2.0 - r_h1, r_z1, r_z2, 2.0 - r_z2, 2.0 - r_z1])
    else:
        msg = f'n_humps must be 1, 2 or 3, got {n_humps!r}'
        raise ValueError(msg)
    times = math.pi * np.arange(n_humps + 2, dtype=np.float64)
    return amps, times, ratios


def _n_free_humps(n_humps: int) -> int:
    """Return how many humps are not pinned to the design frequency."""
    return n_humps - n_humps % 2


def _unpack(x: FloatArray, n_imp: int) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Split the unknown vector into amplitudes (sum 1), times (first 0) and ratios."""
    amps = np.append(x[: n_imp - 1], 1.0 - np.sum(x[: n_imp - 1]))
    times = np.append(0.0, x[n_imp - 1 : 2 * n_imp - 2])
    return amps, times, x[2 * n_imp - 2 :]


def _equations(x: FloatArray, n_humps: int, zeta: float, v_tol: float) -> FloatArray:
    """Return the 4 n_humps + 2 defining equations of the EI shaper; all zero at a solution.

    Hump equations are scaled by 1/V so that, near a solution, they read V(r) - V and dV/dr:
    well conditioned for small tolerances too.
    """
    n_imp = n_humps + 2
    amps, times, ratios = _unpack(x, n_imp)
    n_free = _n_free_humps(n_humps)
    humps = ratios[:n_free]
    zeros = ratios[n_free:]
    if n_humps % 2:
        humps = np.append(humps, 1.0)
    else:
        zeros = np.append(zeros, 1.0)
    # trial points with r < 0 overflow the exponentials; fsolve then just rejects the step
    with np.errstate(over='ignore', invalid='ignore'):
        p_hump = vibration_phasor(amps, times, humps, zeta)
        dp_hump = vibration_phasor(amps, times, humps, zeta, order=1)
        p_zero = vibration_phasor(amps, times, zeros, zeta)
    return np.concatenate([
        (np.abs(p_hump) ** 2 - v_tol * v_tol) / (2.0 * v_tol),
        np.real(np.conj(p_hump) * dp_hump) / v_tol,
        p_zero.real,
        p_zero.imag,
    ])


def _is_valid(x: FloatArray, n_humps: int) -> bool:
    """Return True if a root is a positive EI shaper whose humps and zeros interleave."""
    n_imp = n_humps + 2
    amps, times, ratios = _unpack(x, n_imp)
    n_free = _n_free_humps(n_humps)
    humps, zeros = np.sort(ratios[:n_free]), np.sort(ratios[n_free:])
    if n_humps % 2:
        humps = np.sort(np.append(humps, 1.0))
    else:
        zeros = np.sort(np.append(zeros, 1.0))
    # zero, hump, zero, ..., hump, zero: interleaved, strictly ascending
    pattern = np.empty(2 * n_humps + 1)
    pattern[0::2] = zeros
    pattern[1::2] = humps
    return bool(np.all(amps > 0.0) and np.all(np.diff(times) > 0.0)
                and pattern[0] > 0.0 and np.all(np.diff(pattern) > 0.0))


def _solve(x0: FloatArray, n_humps: int, zeta: float, v_tol: float) -> FloatArray | None:
    """Run the root finder from `x0`; return the root, or None if it is not a valid shaper."""
    # deferred: scipy.optimize costs ~0.7 s of start-up, and only an EI design needs it
    from scipy.optimize import fsolve

    x, _info, ier, _mesg = fsolve(_equations, x0, args=(n_humps, zeta, v_tol),
                                  full_output=True, xtol=1e-13)
    root = np.asarray(x, dtype=np.float64)
    residual = float(np.max(np.abs(_equations(root, n_humps, zeta, v_tol))))
    if ier != 1 and residual > _EQUATION_TOL:
        return None
    if residual > _EQUATION_TOL or not _is_valid(root, n_humps):
        return None
    return root


def _reseed(x: FloatArray, n_humps: int, zeta_from: float, zeta_to: float) -> FloatArray:
    """Map a root at damping `zeta_from` to a seed at `zeta_to`.

    Exact for zero-vibration conditions and a good guess for the EI ones: impulse phases on the
    damped period, amplitudes weighted by the decay e^(-ζ τ) (Singer & Seering 1990), so the
    undamped shape is first recovered and then re-damped. Hump and zero ratios are kept.
    """
    n_imp = n_humps + 2
    amps, times, ratios = _unpack(x, n_imp)
    phases = times * math.sqrt(1.0 - zeta_from * zeta_from)
    new_times = phases / math.sqrt(1.0 - zeta_to * zeta_to)
    new_amps = amps * np.exp(zeta_from * times - zeta_to * new_times)
    new_amps /= np.sum(new_amps)
    return np.concatenate([new_amps[:-1], new_times[1:], ratios])


def _continue(
    x: FloatArray, n_humps: int, zeta_from: float, zeta_to: float, v_tol: float, depth: int = 0
) -> FloatArray | None:
    """Follow the root from `zeta_from` to `zeta_to`, halving the step where it fails."""
    root = _solve(_reseed(x, n_humps, zeta_from, zeta_to), n_humps, zeta_to, v_tol)
    if root is not None or depth >= _MAX_HALVINGS:
        return root
    zeta_mid = 0.5 * (zeta_from + zeta_to)
    mid = _continue(x, n_humps, zeta_from, zeta_mid, v_tol, depth + 1)
    if mid is None:
        return None
    return _continue(mid, n_humps, zeta_mid, zeta_to, v_tol, depth + 1)


@lru_cache(maxsize=256)
def _root(n_humps: int, zeta: float, v_tol: float) -> tuple[float, ...]:
    """Return the solved unknown vector (cached: a design depends only on type, ζ and V).

    Damping is reached by continuation: the nearest grid point of `_ZETA_STEP` below ζ is
    solved first (itself cached, recursively down to ζ = 0, which the closed form seeds) and
    seeds this one.

    Raises
    ------
    ShaperConfigError
        If no valid root is found.
    """
    if zeta == 0.0:
        amps, times, ratios = _seed_undamped(n_humps, v_tol)
        root = _solve(np.concatenate([amps[:-1], times[1:], ratios]), n_humps, 0.0, v_tol)
    else:
        # largest grid point strictly below ζ; the 1e-9 guards against ζ/step rounding up
        prev_zeta = max(_ZETA_STEP * (math.ceil(zeta / _ZETA_STEP - 1e-9) - 1), 0.0)
        prev = np.array(_root(n_humps, prev_zeta, v_tol))
        root = _continue(prev, n_humps, prev_zeta, zeta, v_tol)
    if root is None:
        msg = (f'damping_ratio={zeta!r} with vibration_tolerance={v_tol!r}: the {n_humps}-hump '
               'EI equations have no valid solution by continuation from zeta = 0')
        raise ShaperConfigError(msg)
    return tuple(float(v) for v in root)


def ei_shaper(n_humps: int, zeta: float, v_tol: float) -> tuple[FloatArray, FloatArray]:
    """Return the n-hump EI shaper in normalised units.

    Parameters
    ----------
    n_humps : int
        1 (EI), 2 (two-hump EI) or 3 (three-hump EI).
    zeta : float
        Damping ratio of the mode [-], 0 <= ζ < 1 (the shaper table limits it further).
    v_tol : float
        Vibration tolerance V [-], 0 < V < 1: the height of every hump.

    Returns
    -------
    amplitudes : ndarray, shape (n_humps + 2,)
        Positive amplitudes [-], sum 1.
    times : ndarray, shape (n_humps + 2,)
        Times [rad of the design frequency], times[0] == 0, ascending.

    Raises
    ------
    ShaperConfigError
        If the root finder finds no valid shaper (outside the table's damping limit).
    """
    x = np.array(_root(n_humps, float(zeta), float(v_tol)))
    amps, times, _ratios = _unpack(x, n_humps + 2)
    return amps, times


def ei_features(n_humps: int, zeta: float, v_tol: float) -> tuple[FloatArray, FloatArray]:
    """Return the hump and zero frequency ratios of the solved EI shaper (for tests and plots).

    Parameters
    ----------
    n_humps, zeta, v_tol
        As in `ei_shaper`.

    Returns
    -------
    humps : ndarray, shape (n_humps,)
        Ratios r = ω/ω_design [-] of the humps, ascending (1.0 included for odd n_humps).
    zeros : ndarray, shape (n_humps + 1,)
        Ratios [-] of the exact zeros, ascending (1.0 included for even n_humps).

    Raises
    ------
    ShaperConfigError
        As `ei_shaper`.
    """
    x = np.array(_root(n_humps, float(zeta), float(v_tol)))
    ratios = _unpack(x, n_humps + 2)[2]
    n_free = _n_free_humps(n_humps)
    humps, zeros = ratios[:n_free], ratios[n_free:]
    if n_humps % 2:
        humps = np.append(humps, 1.0)
    else:
        zeros = np.append(zeros, 1.0)
    return np.sort(humps), np.sort(zeros)
