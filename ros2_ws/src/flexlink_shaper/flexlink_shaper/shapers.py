"""Input-shaper design: ZV, ZVD, ZVDD, MZV and the EI family, single- and multi-mode.

A shaper is a sequence of impulses (amplitudes A_i [-] summing to 1, times t_i [s] from 0,
ascending); convolving a command with it cancels the residual vibration of a mode at the design
frequency. Designs are exact for any damping ratio ζ and, where a shaper has one, any vibration
tolerance V:

- ZV, ZVD (Singer & Seering 1990): impulses at half damped periods, A ∝ binomial coefficients
  times K^i, K = exp(-ζ π / sqrt(1 - ζ²)); ZVDD is the next member of that family (the
  residual's second derivative in ω also vanishes at the design frequency).
- MZV: three impulses spaced by 3/8 of the damped period (phases 0, 135°, 270°), the
  vector-diagram construction of Singhose, Seering & Singer (1990) that Klipper calls MZV.
- EI, two-hump EI, three-hump EI (Singhose et al. 1994, 1997; Shin & Rhim 2015 eqs. 32-35):
  solved numerically from their defining conditions in `flexlink_shaper.ei`.

Designs are computed in normalised time (design frequency 1 rad per time unit) and cached on
(type, ζ, V), so a new frequency costs one multiplication; a new ζ or V at most one EI solve
(a few ms; tens of ms near the table's damping limit).
"""

import enum
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import numpy.typing as npt

from flexlink_shaper.ei import ei_shaper
from flexlink_shaper.errors import ShaperConfigError
from flexlink_shaper.sensitivity import insensitivity_range, residual_vibration
from flexlink_shaper.validation import Bounds, broadcast, checked, checked_sequence

FloatArray = npt.NDArray[np.float64]

#: Highest natural frequency a shaper is designed for [Hz]. Rule: every impulse of a
#: single-mode design must stay resolvable at the fastest output rate, i.e. its closest
#: impulses at least one sample apart at 10 kHz (the upper bound of shaper_node's
#: ``output_rate_hz``, and of sim_node's and the command generator's rates): a shaped stream
#: cannot represent impulses closer than its sample period (Nyquist-Shannon). The closest
#: pair is 0.12 of the design period for EI at its widest tolerance and damping (MZV 3/8, the
#: ZV family 1/2; tests/test_shapers.py checks every type against this rule), so the rule allows
#: 0.12 x 10 kHz = 1.2 kHz; 1 kHz rounds it down. It is four times the 8th mode of the paper's
#: fork (231 Hz, ``scripts/flexlink modes --modes 8``). Above it, e.g. at 1e12 Hz, the impulses
#: would fall within `MERGE_TOL_S` of each other and merge into an identity.
MAX_FREQUENCY_HZ = 1000.0
#: Natural frequency of a mode to cancel [Hz].
FREQUENCY_BOUNDS_HZ = Bounds(0.0, MAX_FREQUENCY_HZ, low_open=True, unit='Hz')
#: Damping ratio of a mode [-]; ζ = 1 is critically damped, which no shaper needs.
DAMPING_RATIO_BOUNDS = Bounds(0.0, 1.0, high_open=True)
#: Residual-vibration tolerance V of the EI family [-].
VIBRATION_TOLERANCE_BOUNDS = Bounds(0.0, 1.0, low_open=True, high_open=True)
#: Impulses of a convolved shaper closer than this are merged into one [s]: 1 ns is far below
#: any command sample period, and floating-point sums of equal delays differ by far less.
MERGE_TOL_S = 1e-9
#: Most impulses a shaper may have [-]: a multi-mode design's product of its factors' impulse
#: counts (ZV x 8 modes, EI2 x 4, EI3 x 3), a given sequence's length. A stream's cost per
#: sample grows with it, and a live change's handover with its square: at this bound a change
#: costs about 0.1 s of CPU once and 0.15 ms per output while its handover lasts, at 1024
#: impulses 1.2 s and 6.5 ms (more than a 1 kHz stream's period), and 24 ZV modes (16.8 million
#: impulses) would take seconds to design and gigabytes to hold (figures and the command:
#: docs/design/shaper_performance.md, "The longest shaper").
MAX_IMPULSES = 256


class ShaperType(enum.Enum):
    """Shaper kinds; the values are the ``shaper_type`` parameter strings."""

    NONE = 'none'
    ZV = 'zv'
    ZVD = 'zvd'
    ZVDD = 'zvdd'
    MZV = 'mzv'
    EI = 'ei'
    EI2 = 'ei2'
    EI3 = 'ei3'


#: Largest deviation of a given shaper's amplitude sum from 1 [-]: float64 sums of a few
#: decimal amplitudes written to a file round off by ~1e-16 each, far below it, while a
#: sequence off by more changes the command's final value (`Shaper.given`).
UNITY_GAIN_TOL = 1e-9


def checked_impulses(
    amplitudes: npt.ArrayLike, times_s: npt.ArrayLike,
    names: tuple[str, str] = ('amplitudes', 'times_s'),
) -> tuple[FloatArray, FloatArray]:
    """Return an impulse sequence as two float64 arrays after checking its shape and times.

    Parameters
    ----------
    amplitudes : array_like, shape (n,)
        Impulse amplitudes [-].
    times_s : array_like, shape (n,)
        Impulse times [s].
    names : (str, str), optional
        Names of the two arrays in messages; default ``('amplitudes', 'times_s')``.

    Returns
    -------
    amplitudes, times_s : ndarray, shape (n,)
        New (writable) copies.

    Raises
    ------
    ShaperConfigError
        If the arrays are empty, differ in length, hold non-finite values, or the times do not
        start at 0 and strictly ascend; the message starts with the name of the array at fault.
    """
    amps_name, times_name = names
    try:
        amps = np.array(amplitudes, dtype=np.float64).reshape(-1)
        times = np.array(times_s, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        msg = (f'{amps_name} and {times_name} must be sequences of numbers, got '
               f'{amplitudes!r} and {times_s!r}')
        raise ShaperConfigError(msg) from None
    if amps.size == 0 or amps.shape != times.shape:
        msg = (f'{times_name} must have as many entries as {amps_name}, both at least one, '
               f'got {times.size} and {amps.size}')
        raise ShaperConfigError(msg)
    for name, array, unit in ((amps_name, amps, '-'), (times_name, times, 's')):
        if not np.all(np.isfinite(array)):
            msg = f'{name} must be finite [{unit}], got {array.tolist()!r}'
            raise ShaperConfigError(msg)
    if times[0] != 0.0 or np.any(np.diff(times) <= 0.0):
        msg = f'{times_name} must start at 0 and strictly ascend [s], got {times.tolist()!r}'
        raise ShaperConfigError(msg)
    return amps, times


@dataclass(frozen=True, eq=False)
class Shaper:
    """An impulse sequence, normalised to unit gain.

    Attributes
    ----------
    amplitudes : ndarray, shape (n,)
        Impulse amplitudes [-], read-only; they sum to 1 (normalised on construction, so
        consumers never divide by their sum).
    times_s : ndarray, shape (n,)
        Impulse times [s], read-only; ``times_s[0] == 0``, strictly ascending.

    Raises
    ------
    ShaperConfigError
        On construction, if the arrays are empty, differ in shape, hold non-finite values, the
        amplitudes do not have a positive sum, or the times do not start at 0 and ascend.
    """

    amplitudes: FloatArray
    times_s: FloatArray

    def __post_init__(self) -> None:
        """Validate, normalise and freeze the arrays."""
        amps, times = checked_impulses(self.amplitudes, self.times_s)
        total = float(np.sum(amps))
        if not total > 0.0:
            msg = f'amplitudes must have a positive sum [-], got {total!r}'
            raise ShaperConfigError(msg)
        amps /= total
        for name, array in (('amplitudes', amps), ('times_s', times)):
            array.setflags(write=False)
            object.__setattr__(self, name, array)

    @classmethod
    def given(cls, amplitudes: npt.ArrayLike, times_s: npt.ArrayLike,
              names: tuple[str, str] = ('amplitudes', 'times_s')) -> 'Shaper':
        """Return an impulse sequence designed elsewhere, used as is: unity gain required.

        A shaper whose amplitudes do not sum to 1 would scale the command's final value;
        `Shaper` itself normalises a designed sequence, but a given one is the user's own
        numbers, so a sum off by more than `UNITY_GAIN_TOL` is refused instead (one within it
        is normalised as every `Shaper` is, a change at the tolerance's level).

        Parameters
        ----------
        amplitudes : array_like, shape (n,)
            Impulse amplitudes [-], any sign, summing to 1 within `UNITY_GAIN_TOL`;
            n <= `MAX_IMPULSES`.
        times_s : array_like, shape (n,)
            Impulse times [s], ``times_s[0] == 0``, strictly ascending.
        names : (str, str), optional
            Names of the two arrays in messages (a parameter, an option).

        Raises
        ------
        ShaperConfigError
            As `checked_impulses`, if there are more than `MAX_IMPULSES` impulses, or if the
            amplitudes do not sum to 1 within `UNITY_GAIN_TOL`; the message starts with the
            name of the array at fault.
        """
        amps, times = checked_impulses(amplitudes, times_s, names)
        if amps.size > MAX_IMPULSES:
            msg = (f'{names[0]} must have at most {MAX_IMPULSES} entries (impulses; the cost of '
                   f'each output and of a live change grows with them), got {amps.size}')
            raise ShaperConfigError(msg)
        total = float(np.sum(amps))
        if not abs(total - 1.0) <= UNITY_GAIN_TOL:
            msg = (f'{names[0]} must sum to 1 within {UNITY_GAIN_TOL:g} (unity gain keeps the '
                   f'final value of a command) [-], got a sum of {total!r}')
            raise ShaperConfigError(msg)
        return cls(amps, times)

    @classmethod
    def identity(cls) -> 'Shaper':
        """Return the pass-through shaper: one unit impulse at 0 s (type 'none', bypass)."""
        return cls(np.ones(1), np.zeros(1))

    @property
    def duration_s(self) -> float:
        """Time of the last impulse [s]: how long a command step takes to pass through."""
        return float(self.times_s[-1])

    @property
    def centroid_s(self) -> float:
        """Mean delay τ = Σ A_i t_i [s]: the shaped velocity lags the raw one by τ · accel."""
        return float(self.amplitudes @ self.times_s)

    @property
    def is_identity(self) -> bool:
        """True for the pass-through shaper."""
        return self.amplitudes.size == 1

    def residual(self, freq_hz: npt.ArrayLike, damping_ratio: float = 0.0) -> FloatArray:
        """Return the residual vibration [-] at `freq_hz` [Hz]; see `residual_vibration`."""
        return residual_vibration(self.amplitudes, self.times_s, freq_hz, damping_ratio)

    def __eq__(self, other: object) -> bool:
        """Return True if both impulse sequences are identical."""
        if not isinstance(other, Shaper):
            return NotImplemented
        return bool(np.array_equal(self.amplitudes, other.amplitudes)
                    and np.array_equal(self.times_s, other.times_s))

    def __hash__(self) -> int:
        """Hash the impulse sequence."""
        return hash((self.amplitudes.tobytes(), self.times_s.tobytes()))


# --------------------------------------------------------------------------- closed forms
# Each returns (amplitudes, times) in normalised time: times in radians of the design
# frequency; amplitudes need not be normalised (Shaper does it).

def _half_period(zeta: float) -> float:
    """Half the damped period in normalised time, π / sqrt(1 - ζ²) [rad]."""
    return math.pi / math.sqrt(1.0 - zeta * zeta)


def _binomial(order: int, zeta: float) -> tuple[FloatArray, FloatArray]:
    """ZV (order 1), ZVD (2), ZVDD (3): A_i ∝ C(order, i) K^i at half damped periods.

    Singer & Seering (1990): (1 + K z)^order with z a half-period delay; K = e^(-ζπ/sqrt(1-ζ²))
    is the decay of the mode over half a damped period.
    """
    k = math.exp(-zeta * _half_period(zeta))
    i = np.arange(order + 1, dtype=np.float64)
    amps = np.array([math.comb(order, j) * k**j for j in range(order + 1)], dtype=np.float64)
    return amps, i * _half_period(zeta)


def _mzv(zeta: float) -> tuple[FloatArray, FloatArray]:
    """MZV: impulses at phases 0, 3π/4, 3π/2 of the damped period, A ∝ [1, √2 K, K²].

    The undamped vectors 1 + √2 e^(i3π/4) + e^(i3π/2) sum to zero; each amplitude carries the
    decay over its delay, K = exp(-ζ (3π/4) / sqrt(1 - ζ²)), so the sum vanishes with damping
    too (the same construction as Singer & Seering's K factor).
    """
    step = 0.75 * _half_period(zeta)
    k = math.exp(-zeta * step)
    return np.array([1.0, math.sqrt(2.0) * k, k * k]), step * np.arange(3, dtype=np.float64)


def _ei_family(n_humps: int) -> Callable[[float, float], tuple[FloatArray, FloatArray]]:
    """Return the normalised design function of the n-hump EI shaper."""
    def design(zeta: float, v_tol: float) -> tuple[FloatArray, FloatArray]:
        return ei_shaper(n_humps, zeta, v_tol)
    return design


@dataclass(frozen=True)
class ShaperSpec:
    """One row of the shaper table: the design and its validity limits (Klipper's idea, A4).

    Attributes
    ----------
    design : callable
        ``design(zeta, v_tol) -> (amplitudes, times)`` in normalised time.
    max_damping_ratio : float
        Largest damping ratio [-] accepted (the design is exact up to it).
    tolerance_range : (float, float) or None
        Inclusive range of vibration tolerance V [-] accepted, or None if the shaper has no
        tolerance. For the EI family both limits were found by scanning the solver
        (tests/test_shapers.py checks the corners), with a margin.
    citation : str
        Source of the definition.
    """

    design: Callable[[float, float], tuple[FloatArray, FloatArray]]
    max_damping_ratio: float
    tolerance_range: tuple[float, float] | None
    citation: str


#: The shaper table. Limits that depend on the shaper live here, not in the node config.
SHAPER_TABLE: dict[ShaperType, ShaperSpec] = {
    ShaperType.NONE: ShaperSpec(lambda z, v: (np.ones(1), np.zeros(1)), math.inf, None,
                                'identity (bypass)'),
    ShaperType.ZV: ShaperSpec(lambda z, v: _binomial(1, z), math.inf, None,
                              'Singer & Seering 1990'),
    ShaperType.ZVD: ShaperSpec(lambda z, v: _binomial(2, z), math.inf, None,
                               'Singer & Seering 1990'),
    ShaperType.ZVDD: ShaperSpec(lambda z, v: _binomial(3, z), math.inf, None,
                                'Singer & Seering 1990 (third member)'),
    ShaperType.MZV: ShaperSpec(lambda z, v: _mzv(z), math.inf, None,
                               'Singhose, Seering & Singer 1990 (vector diagrams)'),
    # EI-family limits from a scan of the solver in steps of ζ 0.025: the continuation from
    # ζ = 0 solves EI up to ζ 0.45 at V = 0.2 (0.9 at V = 0.001), EI2 up to 0.35 at V = 0.1,
    # EI3 up to 0.225 at V = 0.1; EI3 fails below V = 1e-8. Beyond, with damping, the outer
    # zero of the residual runs off to infinite frequency: the exact-zero family ends.
    ShaperType.EI: ShaperSpec(_ei_family(1), 0.4, (1e-6, 0.2),
                              'Singhose, Seering & Singer 1994'),
    ShaperType.EI2: ShaperSpec(_ei_family(2), 0.3, (1e-6, 0.1),
                               'Singhose et al. 1997; Shin & Rhim 2015 eqs. 32-35'),
    ShaperType.EI3: ShaperSpec(_ei_family(3), 0.2, (1e-6, 0.1), 'Singhose et al. 1997'),
}


def parse_shaper_type(value: object, name: str = 'shaper_type') -> ShaperType:
    """Return the `ShaperType` whose value is the string `value` (or `value` itself).

    Parameters
    ----------
    value : str or ShaperType
        A ``shaper_type`` parameter string such as ``'ei2'``.
    name : str, optional
        Field name for the message; default ``'shaper_type'``.

    Returns
    -------
    ShaperType

    Raises
    ------
    ShaperConfigError
        If `value` is not one of the `ShaperType` values.
    """
    if isinstance(value, ShaperType):
        return value
    try:
        return ShaperType(value)
    except ValueError:
        choices = tuple(t.value for t in ShaperType)
        msg = f'{name} must be one of {choices}, got {value!r}'
        raise ShaperConfigError(msg) from None


def _check_limits(
    shaper_type: ShaperType, zeta: float, v_tol: float, zeta_name: str, v_name: str
) -> None:
    """Check ζ and V against the shaper table's limits for `shaper_type`."""
    spec = SHAPER_TABLE[shaper_type]
    if zeta > spec.max_damping_ratio:
        msg = (f'{zeta_name} must be <= {spec.max_damping_ratio!r} [-] for shaper_type '
               f'{shaper_type.value!r}, got {zeta!r}')
        raise ShaperConfigError(msg)
    if spec.tolerance_range is not None:
        low, high = spec.tolerance_range
        if not low <= v_tol <= high:
            msg = (f'{v_name} must be in [{low!r}, {high!r}] [-] for shaper_type '
                   f'{shaper_type.value!r}, got {v_tol!r}')
            raise ShaperConfigError(msg)


@lru_cache(maxsize=512)
def _normalised(shaper_type: ShaperType, zeta: float, v_tol: float) -> Shaper:
    """Design in normalised time (cached); times are in radians of the design frequency."""
    amps, times = SHAPER_TABLE[shaper_type].design(zeta, v_tol)
    return Shaper(amps, times)


def _scaled(shaper: Shaper, freq_hz: float) -> Shaper:
    """Return a normalised shaper with its times converted to seconds at `freq_hz`.

    Raises
    ------
    ShaperConfigError
        If `freq_hz` is so low (a subnormal number) that the times overflow.
    """
    with np.errstate(over='ignore'):
        times = shaper.times_s / (2.0 * math.pi * freq_hz)
    if not np.isfinite(times).all():
        msg = f'frequency_hz = {freq_hz!r} Hz is too low: its impulse times overflow float64'
        raise ShaperConfigError(msg)
    return Shaper(shaper.amplitudes, times)


def design_shaper(
    shaper_type: ShaperType | str,
    frequency_hz: float,
    damping_ratio: float = 0.0,
    vibration_tolerance: float = 0.05,
) -> Shaper:
    """Design a single-mode shaper.

    Parameters
    ----------
    shaper_type : ShaperType or str
        Kind of shaper, e.g. ``'ei2'``.
    frequency_hz : float
        Natural frequency of the mode to cancel [Hz], 0 < f <= `MAX_FREQUENCY_HZ`.
    damping_ratio : float, optional
        Damping ratio of the mode [-], 0 <= ζ < 1 and at most the table's limit for the
        type; default 0.0.
    vibration_tolerance : float, optional
        Residual-vibration tolerance V [-] of the EI family (the hump height), 0 < V < 1 and
        within the table's range; ignored by the other types; default 0.05.

    Returns
    -------
    Shaper
        amplitudes [-], shape (n,), sum to 1; times_s [s], ascending, times_s[0] == 0.

    Raises
    ------
    ShaperConfigError
        If a value is out of range, names an unknown type, or the EI solve fails.
    """
    kind = parse_shaper_type(shaper_type)
    freq = checked('frequency_hz', frequency_hz, FREQUENCY_BOUNDS_HZ)
    zeta = checked('damping_ratio', damping_ratio, DAMPING_RATIO_BOUNDS)
    v_tol = checked('vibration_tolerance', vibration_tolerance, VIBRATION_TOLERANCE_BOUNDS)
    _check_limits(kind, zeta, v_tol, 'damping_ratio', 'vibration_tolerance')
    if SHAPER_TABLE[kind].tolerance_range is None:
        # V only matters for the EI family; a fixed key keeps one cache entry per (type, ζ)
        v_tol = VIBRATION_TOLERANCE_BOUNDS.low
    return _scaled(_normalised(kind, zeta, v_tol), freq)


def convolve(shapers: Sequence[Shaper], merge_tol_s: float = MERGE_TOL_S) -> Shaper:
    """Return the convolution of shapers (a multi-mode shaper), merging coincident impulses.

    Parameters
    ----------
    shapers : sequence of Shaper
        Factors, at least one.
    merge_tol_s : float, optional
        Impulses whose times differ from the first of their group by at most this much are
        merged: amplitudes added, time of the group's first [s]; default `MERGE_TOL_S`.

    Returns
    -------
    Shaper
        n = product of factor lengths, fewer after merging; sums to 1, starts at 0 s.

    Raises
    ------
    ShaperConfigError
        If `shapers` is empty.
    """
    if len(shapers) == 0:
        msg = 'shapers must contain at least one Shaper, got none'
        raise ShaperConfigError(msg)
    amps = np.ones(1)
    times = np.zeros(1)
    for factor in shapers:
        amps = np.multiply.outer(amps, factor.amplitudes).ravel()
        times = np.add.outer(times, factor.times_s).ravel()
    return Shaper(*merge_impulses(amps, times, merge_tol_s))


def merge_impulses(
    amplitudes: FloatArray, times_s: FloatArray, merge_tol_s: float = MERGE_TOL_S
) -> tuple[FloatArray, FloatArray]:
    """Sort impulses by time and merge those within `merge_tol_s` of their group's first.

    Parameters
    ----------
    amplitudes : ndarray, shape (n,)
        Impulse amplitudes [-], any sign.
    times_s : ndarray, shape (n,)
        Impulse times [s], any order.
    merge_tol_s : float, optional
        Merge tolerance [s]; default `MERGE_TOL_S`.

    Returns
    -------
    amplitudes, times_s : ndarray, shape (m,)
        Merged impulses, times strictly ascending by more than `merge_tol_s`.
    """
    order = np.argsort(times_s, kind='stable')
    amps, times = amplitudes[order], times_s[order]
    starts = [0]
    for i in range(1, times.size):
        if times[i] - times[starts[-1]] > merge_tol_s:
            starts.append(i)
    idx = np.array(starts)
    return np.add.reduceat(amps, idx), times[idx]


def design_multimode(
    shaper_types: ShaperType | str | Sequence[ShaperType | str],
    frequencies_hz: Sequence[float],
    damping_ratios: Sequence[float] = (0.0,),
    vibration_tolerance: float = 0.05,
) -> Shaper:
    """Design a shaper for several modes: the convolution of one shaper per mode.

    Parameters
    ----------
    shaper_types : ShaperType, str or sequence of them
        One type for all modes, or one per mode.
    frequencies_hz : sequence of float
        Natural frequencies of the modes [Hz], each in (0, `MAX_FREQUENCY_HZ`], shape (m,),
        m >= 1.
    damping_ratios : sequence of float, optional
        Damping ratios [-], one for all modes or one per mode, each 0 <= ζ < 1 and within the
        table's limit for its type; default (0.0,).
    vibration_tolerance : float, optional
        Tolerance V [-] of the EI-family factors, 0 < V < 1; default 0.05.

    Returns
    -------
    Shaper
        Zero residual at every design frequency for which its factor has one (V for EI and
        EI3); coincident impulses merged.

    Raises
    ------
    ShaperConfigError
        If a value is out of range, the lengths do not match, or the design would have more
        than `MAX_IMPULSES` impulses; messages name the parameter (``frequencies_hz[1]``,
        ``damping_ratios``, ``shaper_type``, ``frequencies_hz``).
    """
    freqs = checked_sequence('frequencies_hz', frequencies_hz, FREQUENCY_BOUNDS_HZ)
    zetas = broadcast('damping_ratios',
                      checked_sequence('damping_ratios', damping_ratios, DAMPING_RATIO_BOUNDS),
                      'frequencies_hz', len(freqs))
    raw_types = ((shaper_types,) if isinstance(shaper_types, str | ShaperType)
                 else tuple(shaper_types))
    kinds = broadcast('shaper_type',
                      tuple(parse_shaper_type(t, f'shaper_type[{i}]')
                            for i, t in enumerate(raw_types)),
                      'frequencies_hz', len(freqs))
    v_tol = checked('vibration_tolerance', vibration_tolerance, VIBRATION_TOLERANCE_BOUNDS)
    for i, (kind, zeta) in enumerate(zip(kinds, zetas, strict=True)):
        _check_limits(kind, zeta, v_tol, f'damping_ratios[{i}]', 'vibration_tolerance')
    # the count before merging (convolve holds that many impulses before it merges any), from
    # the cached normalised designs, up to the first mode that takes it past the bound
    count = 1
    for i, (kind, zeta) in enumerate(zip(kinds, zetas, strict=True)):
        count *= _normalised(kind, zeta, v_tol).amplitudes.size
        if count > MAX_IMPULSES:
            msg = (f"frequencies_hz must make at most {MAX_IMPULSES} impulses in all (the "
                   f"product of each mode's; the cost of each output and of a live change grows "
                   f'with them), got {len(freqs)} modes of shaper_type '
                   f'{", ".join(sorted({k.value for k in kinds}))}, the first {i + 1} of which '
                   f'make {count}')
            raise ShaperConfigError(msg)
    return convolve([design_shaper(k, f, z, v_tol)
                     for k, f, z in zip(kinds, freqs, zetas, strict=True)])


def insensitivity_band_hz(
    shaper: Shaper, design_freq_hz: float, damping_ratio: float, tolerance: float
) -> tuple[float, float]:
    """Return the band around `design_freq_hz` where `shaper` leaves residual <= `tolerance`.

    Thin wrapper of `flexlink_shaper.sensitivity.insensitivity_range` for a `Shaper`.

    Parameters
    ----------
    shaper : Shaper
        The impulse sequence.
    design_freq_hz : float
        Frequency to grow the band from [Hz], > 0.
    damping_ratio : float
        Damping ratio of the mode [-], 0 <= ζ < 1.
    tolerance : float
        Residual limit [-], 0 < tolerance < 1.

    Returns
    -------
    low_hz, high_hz : float
        Band edges [Hz]; NaN if the band is empty, ``inf`` if unbounded above.

    Raises
    ------
    ValueError
        Never for a valid `Shaper`.
    """
    return insensitivity_range(shaper.amplitudes, shaper.times_s, design_freq_hz,
                               damping_ratio, tolerance)
