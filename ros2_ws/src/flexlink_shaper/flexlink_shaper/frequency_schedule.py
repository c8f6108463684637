"""Frequency schedule of a fork: each mode's natural frequency against the axial acceleration.

The fork softens when it accelerates toward its tip and stiffens when it decelerates (Shin &
Rhim 2015, sec. 3, eqs. 29-31, Fig. 4). A `FrequencySchedule` is that relation as a table,
``accelerations_mps2`` (n,) ascending and ``frequencies_hz`` (n, m), one column per mode, as
``scripts/flexlink modes --schedule-yaml`` computes it from the beam model or
``scripts/flexlink tune --schedule`` fits it to a recorded run (`fit_schedule`).

Between the table's points each mode's frequency is interpolated with a monotone cubic
(``scipy.interpolate.PchipInterpolator``: smooth, no overshoot, monotone data stay monotone).
For speed (the shaper evaluates it per sample at up to 1 kHz) the interpolant is tabulated on
`DENSE_POINTS` points and read with ``np.interp``; the table is made on the first reading (a
schedule built only to validate the parameters, as shaper_node's with ``schedule`` false, never
needs it, nor scipy.interpolate). Outside the table the frequencies are held
at the end values (clamped); `contains` tells callers when to warn.

The excitation transform
------------------------
In the paper's model the acceleration a excites the lateral vibration only through the
stiffness: the first mode obeys q'' + ω₁(a)² q = F (eq. 24 with the shape fixed, sec. 2.3),
so its equilibrium, the static sag, is q_e(a) = F / ω₁(a)² (the simulator's
``static_deflection_modal_m`` agrees: the level that halves the sag change of a move to half
the critical acceleration is the same within 1e-4 m/s², see the tests). A change of a moves the
equilibrium, and the fork rings about the new one with the size of the move. While the
frequency then drifts with the acceleration, the ringing's amplitude scales as ω^(-1/2) (the
action E/ω of a slowly varying oscillator is invariant: Landau & Lifshitz, *Mechanics*, §49),
so what a sag step dq_e made at frequency ω leaves at the end is ∝ ω^(1/2) dq_e ∝
ω^(1/2) d(ω^-2) ∝ d(ω^(-3/2)). `excitation` returns

    e(a) = (ω₁(0) / ω₁(a))^(3/2),

which a shaper must split into equal parts (it grows faster than linearly in a: by 9 % at
10.576 m/s² for κ = 0.10, 68 % at half the critical acceleration); `accel_from_excitation` is
its inverse. Measured on the paper's Fig. 7 with the phase-clocked ZV of
`flexlink_shaper.scheduled_filter` (residual / unshaped): exponent 2 (the sag itself) 0.155 %, 3/2
0.066 %, 1 0.28 %; with a payload of half the fork's mass 2.3 %, 1.2 %, 0.6 %; on a 0.25 s
ramp to a quarter of the critical acceleration 1.05 %, 0.62 %, 2.3 %. Both are read from the
same dense table (piecewise linear between its points), so
``accel_from_excitation(excitation(a)) == a`` to rounding; outside the table e continues along
the end slopes, so the transform is invertible everywhere. It needs mode 1 to soften strictly
with the acceleration, which the validation checks.
"""

import bisect
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Generic, TypeVar, overload

import numpy as np
import numpy.typing as npt

from flexlink_shaper.errors import ShaperConfigError
from flexlink_shaper.raw_command import interp_row
from flexlink_shaper.shapers import FREQUENCY_BOUNDS_HZ
from flexlink_shaper.validation import Bounds, checked_sequence

FloatArray = npt.NDArray[np.float64]
_T = TypeVar('_T')

#: Parameter names of the table (shaper_node's); messages start with them.
ACCELERATIONS_NAME = 'schedule_accelerations_mps2'
FREQUENCIES_NAME = 'schedule_frequencies_hz'
#: Accelerations a table may hold [m/s²]: 100 g, far beyond any fork (the paper's critical
#: acceleration for κ = 0.10 is 96 m/s²).
ACCELERATION_BOUNDS_MPS2 = Bounds(-1000.0, 1000.0, unit='m/s^2')
#: Points (at least) of the dense table the interpolant is read from [-]: spacing about 1/2048
#: of the table's span, where the linear reading's error (h² f''/8) is below 1e-7 of f for the
#: paper's fork.
DENSE_POINTS = 2049
#: Fewest table rows: an interpolation needs two.
MIN_ROWS = 2
#: e(a) = (ω₁(0) / ω₁(a))^EXCITATION_EXPONENT: the sag's 2 less the ringing's 1/2 (module
#: docstring).
EXCITATION_EXPONENT = 1.5


def _frozen(array: FloatArray) -> FloatArray:
    array.setflags(write=False)
    return array


class _Tabulated(Generic[_T]):
    """An attribute of a `FrequencySchedule` made, with its other dense tables, when first read.

    A non-data descriptor: reading it runs the schedule's ``_tabulate``, which stores every
    table in the instance's ``__dict__``; from then on the instance's own attribute is read, as
    fast as a plain one.
    """

    def __set_name__(self, owner: type, name: str) -> None:
        self._name = name

    @overload
    def __get__(self, instance: None, owner: type) -> '_Tabulated[_T]': ...
    @overload
    def __get__(self, instance: 'FrequencySchedule', owner: type) -> _T: ...
    def __get__(self, instance: 'FrequencySchedule | None', owner: type) -> '_T | _Tabulated[_T]':
        if instance is None:
            return self
        instance._tabulate()
        value: _T = instance.__dict__[self._name]
        return value


class _ScalarTable:
    """A piecewise-linear table read at one point with Python floats, as ``np.interp`` reads it.

    Same interval search (the last knot <= x), the same formula (the slope of the interval
    times the distance from its left knot, plus its left value) and the same end values, in
    the same IEEE double arithmetic, so the result equals ``float(np.interp(x, xs, ys))``
    bit for bit; without numpy's per-call conversions it costs a fifth (the schedule is read
    several times per sample).
    """

    __slots__ = ('_last', '_slopes', '_xs', '_ys')

    def __init__(self, xs: FloatArray, ys: FloatArray) -> None:
        self._xs: list[float] = xs.tolist()
        self._ys: list[float] = ys.tolist()
        self._last = len(self._xs) - 1
        # each interval's slope, the same double as computed at each reading
        self._slopes: list[float] = [(y1 - y0) / (x1 - x0) for x0, x1, y0, y1 in zip(
            self._xs[:-1], self._xs[1:], self._ys[:-1], self._ys[1:], strict=True)]

    def __call__(self, x: float) -> float:
        """Return the table's value at `x`, the end values outside it."""
        xs, ys = self._xs, self._ys
        j = bisect.bisect_right(xs, x) - 1
        if j < 0:
            return ys[0]
        if j == self._last or xs[j] == x:
            return ys[j]
        if x != x:  # NaN, as np.interp
            return x
        return self._slopes[j] * (x - xs[j]) + ys[j]


@dataclass(frozen=True, eq=False)
class FrequencySchedule:
    """Natural frequency of each mode against the axial acceleration (module docstring).

    Attributes
    ----------
    accelerations_mps2 : ndarray, shape (n,)
        Table accelerations [m/s²], strictly ascending, n >= 2, read-only.
    frequencies_hz : ndarray, shape (n, m)
        Natural frequency of mode j at acceleration i [Hz], > 0, read-only; mode 1 (column 0)
        strictly decreases with the acceleration.

    Raises
    ------
    ShaperConfigError
        On construction, if a value is not finite or out of range, the shapes do not match, the
        accelerations do not ascend, or mode 1 does not soften strictly; messages start with
        `ACCELERATIONS_NAME` or `FREQUENCIES_NAME`.
    """

    accelerations_mps2: FloatArray
    frequencies_hz: FloatArray
    # the dense table (accelerations, frequencies, excitations) and e's end slopes [1/(m/s²)],
    # made on the first reading of any of them (`_tabulate`)
    # (class attributes, not annotated: descriptors, not dataclass fields)
    _dense_a = _Tabulated[FloatArray]()
    _dense_f = _Tabulated[FloatArray]()
    _dense_f1 = _Tabulated[FloatArray]()  # mode 1's column, contiguous (no copy per reading)
    _dense_u = _Tabulated[FloatArray]()
    _dense_lag = _Tabulated[FloatArray]()
    _slopes = _Tabulated[tuple[float, float]]()
    _u_range = _Tabulated[tuple[float, float]]()  # the excitation's range [-], Python floats
    # the same tables read at scalars (`_ScalarTable`) and the frequency at rest
    _read = _Tabulated[dict[str, _ScalarTable]]()
    _ref_hz = _Tabulated[float]()
    # the table's range [m/s²]
    _range: tuple[float, float] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        """Validate and freeze (the dense tables are made on their first reading)."""
        accels = np.array(checked_sequence(ACCELERATIONS_NAME, np.ravel(self.accelerations_mps2),
                                           ACCELERATION_BOUNDS_MPS2))
        freqs = np.array(self.frequencies_hz, dtype=np.float64)
        freqs = freqs.reshape(-1, 1) if freqs.ndim == 1 else freqs
        if accels.size < MIN_ROWS:
            msg = f'{ACCELERATIONS_NAME} must have at least {MIN_ROWS} entries, got {accels.size}'
            raise ShaperConfigError(msg)
        if np.any(np.diff(accels) <= 0.0):
            msg = f'{ACCELERATIONS_NAME} must strictly ascend [m/s^2], got {accels.tolist()}'
            raise ShaperConfigError(msg)
        if freqs.ndim != 2 or freqs.shape[0] != accels.size or freqs.shape[1] < 1:
            msg = (f'{FREQUENCIES_NAME} must hold one row of mode frequencies per entry of '
                   f'{ACCELERATIONS_NAME} ({accels.size}), got shape {freqs.shape}')
            raise ShaperConfigError(msg)
        freqs = np.array(checked_sequence(FREQUENCIES_NAME, freqs.ravel(), FREQUENCY_BOUNDS_HZ)
                         ).reshape(freqs.shape)
        if np.any(np.diff(freqs[:, 0]) >= 0.0):
            msg = (f'{FREQUENCIES_NAME}: mode 1 must strictly decrease as the acceleration '
                   'increases (the fork softens under its axial inertia load, Shin & Rhim '
                   f'2015 eq. 29), got {freqs[:, 0].tolist()} Hz')
            raise ShaperConfigError(msg)
        object.__setattr__(self, 'accelerations_mps2', _frozen(accels))
        object.__setattr__(self, 'frequencies_hz', _frozen(freqs))
        object.__setattr__(self, '_range', (float(accels[0]), float(accels[-1])))

    def _tabulate(self) -> None:
        """Tabulate the interpolant and what is read from it (once, on the first reading)."""
        if '_read' in self.__dict__:
            return
        # deferred: scipy.interpolate costs ~0.8 s of start-up, and only a schedule in use
        # needs it (a table is validated without it)
        from scipy.interpolate import PchipInterpolator

        accels, freqs = self.accelerations_mps2, self.frequencies_hz
        # each table interval gets the same number of dense steps, so the knots are dense points
        per = math.ceil((DENSE_POINTS - 1) / (accels.size - 1))
        fractions = np.arange(per) / per
        dense_a = np.append((accels[:-1, None] + np.multiply.outer(np.diff(accels), fractions)
                             ).ravel(), accels[-1])
        dense_f = np.asarray(PchipInterpolator(accels, freqs, axis=0)(dense_a), dtype=np.float64)
        ref_hz = float(np.interp(0.0, dense_a, dense_f[:, 0]))
        dense_u = (ref_hz / dense_f[:, 0]) ** EXCITATION_EXPONENT
        # ∫ ω₁(0)/ω₁(u) du from 0 (`lag_integral`), by the trapezoid rule on the dense table
        inverse_rate = ref_hz / dense_f[:, 0]
        steps = 0.5 * (inverse_rate[1:] + inverse_rate[:-1]) * np.diff(dense_a)
        cumulative = np.concatenate([[0.0], np.cumsum(steps)])
        dense_lag = cumulative - float(np.interp(0.0, dense_a, cumulative))
        for name, value in (('_dense_a', dense_a), ('_dense_f', dense_f), ('_dense_u', dense_u),
                            ('_dense_f1', np.ascontiguousarray(dense_f[:, 0])),
                            ('_dense_lag', dense_lag)):
            object.__setattr__(self, name, _frozen(value))
        # end slopes of the excitation, for its linear continuation outside the table
        object.__setattr__(self, '_slopes', (float((dense_u[1] - dense_u[0])
                                                   / (dense_a[1] - dense_a[0])),
                                             float((dense_u[-1] - dense_u[-2])
                                                   / (dense_a[-1] - dense_a[-2]))))
        object.__setattr__(self, '_ref_hz', ref_hz)
        object.__setattr__(self, '_u_range', (float(dense_u[0]), float(dense_u[-1])))
        # last: its presence says the tables are made
        object.__setattr__(self, '_read', {
            'f1': _ScalarTable(dense_a, dense_f[:, 0]), 'u': _ScalarTable(dense_a, dense_u),
            'a': _ScalarTable(dense_u, dense_a), 'lag': _ScalarTable(dense_a, dense_lag)})

    @classmethod
    def from_flat(
        cls, accelerations_mps2: Sequence[float], frequencies_hz: Sequence[float]
    ) -> 'FrequencySchedule':
        """Build a schedule from the shaper_node parameters (flat, row-major table).

        Parameters
        ----------
        accelerations_mps2 : sequence of float
            `ACCELERATIONS_NAME`: n accelerations [m/s²], strictly ascending.
        frequencies_hz : sequence of float
            `FREQUENCIES_NAME`: n x m frequencies [Hz], row-major: entry ``i * m + j`` is mode
            j + 1 at acceleration i (all modes of the first acceleration, then the next).

        Returns
        -------
        FrequencySchedule

        Raises
        ------
        ShaperConfigError
            If the length of `frequencies_hz` is not a multiple of n, or a value is invalid.
        """
        n = len(accelerations_mps2)
        count = len(frequencies_hz)
        if n == 0 or count == 0 or count % n:
            msg = (f'{FREQUENCIES_NAME} must hold len({ACCELERATIONS_NAME}) = {n} times the '
                   f'number of modes entries (row-major, one row per acceleration), got {count}')
            raise ShaperConfigError(msg)
        return cls(np.asarray(accelerations_mps2, dtype=np.float64),
                   np.asarray(frequencies_hz, dtype=np.float64).reshape(n, count // n))

    # ------------------------------------------------------------------ description
    @property
    def n_modes(self) -> int:
        """Number of modes m [-]."""
        return int(self.frequencies_hz.shape[1])

    @property
    def range_mps2(self) -> tuple[float, float]:
        """Lowest and highest table acceleration [m/s²]."""
        return self._range

    @property
    def flat_frequencies_hz(self) -> tuple[float, ...]:
        """The table as the ``schedule_frequencies_hz`` parameter (row-major) [Hz]."""
        return tuple(float(f) for f in self.frequencies_hz.ravel())

    @property
    def reference_frequencies_hz(self) -> FloatArray:
        """Frequencies at rest, a = 0 (clamped into the table) [Hz], shape (m,)."""
        return self.frequencies_at(0.0)

    @property
    def lowest_first_frequency_hz(self) -> float:
        """Mode 1 at the highest table acceleration, its lowest value [Hz]."""
        return float(self._dense_f[-1, 0])

    def contains(self, accel_mps2: float) -> bool:
        """Return True if `accel_mps2` [m/s²] lies within the table (no clamping)."""
        low, high = self._range
        return low <= accel_mps2 <= high

    # ------------------------------------------------------------------ evaluation
    def frequencies_at(self, accel_mps2: float) -> FloatArray:
        """Return every mode's frequency at `accel_mps2` [m/s²], clamped to the table [Hz]."""
        result: FloatArray = np.array([np.interp(accel_mps2, self._dense_a, self._dense_f[:, j])
                                       for j in range(self.n_modes)])
        return result

    def first_frequency_hz(self, accel_mps2: float) -> float:
        """Return mode 1's frequency at `accel_mps2` [m/s²], clamped to the table [Hz]."""
        return self._read['f1'](float(accel_mps2))

    def excitation(self, accel_mps2: float) -> float:
        """Return e(a) = (ω₁(0) / ω₁(a))^(3/2) [-], what a shaper splits (module docstring)."""
        low, high = self._range
        if accel_mps2 < low:
            return float(self._dense_u[0] + self._slopes[0] * (accel_mps2 - low))
        if accel_mps2 > high:
            return float(self._dense_u[-1] + self._slopes[1] * (accel_mps2 - high))
        return self._read['u'](float(accel_mps2))

    def accel_from_excitation(self, excitation: float) -> float:
        """Return the acceleration [m/s²] whose `excitation` [-] it is: its inverse."""
        low, high = self._u_range
        if excitation < low:
            return float(self._dense_a[0] + (excitation - low) / self._slopes[0])
        if excitation > high:
            return float(self._dense_a[-1] + (excitation - high) / self._slopes[1])
        return self._read['a'](float(excitation))

    def lag_integral(self, accel_mps2: float) -> float:
        """Return ∫₀^a ω₁(0)/ω₁(u) du [m/s²], the clock's slowing summed over a move to `a`.

        A scheduled shaper whose impulses have the centroid τ (clock seconds) lags a slow ramp
        by τ / r(u) at the level u, r = ω₁(u)/ω₁(0) the clock rate; so on reaching a and
        holding it, it has given τ · `lag_integral` (a) less velocity than the raw command
        (what `flexlink_shaper.scheduled_filter`'s velocity trim aims at). Outside the table the
        frequencies are clamped, so the integrand is constant there.
        """
        low, high = self._range
        ref_hz = self._ref_hz
        if accel_mps2 < low:
            return float(self._dense_lag[0]
                         + (accel_mps2 - low) * ref_hz / float(self._dense_f[0, 0]))
        if accel_mps2 > high:
            return float(self._dense_lag[-1]
                         + (accel_mps2 - high) * ref_hz / float(self._dense_f[-1, 0]))
        return self._read['lag'](float(accel_mps2))

    def accels_from_excitations(self, excitations: FloatArray) -> FloatArray:
        """Return `accel_from_excitation` of each of `excitations` [-] at once [m/s²]."""
        low, high = self._u_range
        # np.interp's kernel (`flexlink_shaper.raw_command.interp_row`): the same numbers
        inside: FloatArray = interp_row(excitations, self._dense_u, self._dense_a)
        values = excitations.tolist()  # a few: Python's min and max cost less than numpy's
        if not values or (low <= min(values) and max(values) <= high):
            return inside  # the common case: no continuation outside the table
        result: FloatArray = np.where(
            excitations < low, self._dense_a[0] + (excitations - low) / self._slopes[0],
            np.where(excitations > high,
                     self._dense_a[-1] + (excitations - high) / self._slopes[1], inside))
        return result

    def first_frequencies_hz(self, accels_mps2: FloatArray) -> FloatArray:
        """Return `first_frequency_hz` of each of `accels_mps2` [m/s²] at once [Hz]."""
        result: FloatArray = interp_row(accels_mps2, self._dense_a, self._dense_f1)
        return result

    def __eq__(self, other: object) -> bool:
        """Return True if both tables are identical."""
        if not isinstance(other, FrequencySchedule):
            return NotImplemented
        return bool(np.array_equal(self.accelerations_mps2, other.accelerations_mps2)
                    and np.array_equal(self.frequencies_hz, other.frequencies_hz))

    def __hash__(self) -> int:
        """Hash the table."""
        return hash((self.accelerations_mps2.tobytes(), self.frequencies_hz.tobytes()))


def fit_schedule(
    accels_mps2: npt.ArrayLike,
    frequencies_hz: npt.ArrayLike,
    table_accelerations_mps2: npt.ArrayLike,
) -> FrequencySchedule:
    """Fit a schedule to measured (acceleration, frequencies) samples, e.g. a run's link_state.

    Each mode's ω² is fitted as a straight line in a by least squares: the paper's eq. (29),
    ω_n² = ω_n,b² + a ∫ ρA {(L - x) φ'' - φ'} φ dx, is linear in a (and so is the Rayleigh
    quotient of the simulator's K(a) = K_E - a K_G). The line is then tabulated at
    `table_accelerations_mps2`, which may reach beyond the measured range (extrapolated along
    the line; a point where the line reaches ω² <= 0 is refused).

    Parameters
    ----------
    accels_mps2 : array_like, shape (k,)
        Accelerations at which the frequencies were seen [m/s²].
    frequencies_hz : array_like, shape (k, m)
        Natural frequencies seen there [Hz].
    table_accelerations_mps2 : array_like, shape (n,)
        Accelerations of the table to write [m/s²], strictly ascending.

    Returns
    -------
    FrequencySchedule

    Raises
    ------
    ShaperConfigError
        If the samples are not finite, too few or span a single acceleration, or the table
        would hold a non-positive frequency or a mode 1 that does not soften.
    """
    a = np.asarray(accels_mps2, dtype=np.float64).reshape(-1)
    f = np.asarray(frequencies_hz, dtype=np.float64).reshape(a.size, -1)
    table = np.asarray(table_accelerations_mps2, dtype=np.float64).reshape(-1)
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(f))) or a.size < MIN_ROWS:
        msg = f'samples must be at least {MIN_ROWS} finite (acceleration, frequencies) pairs'
        raise ShaperConfigError(msg)
    if float(np.ptp(a)) <= 0.0:
        msg = (f'samples must span more than one acceleration to fit a schedule, got only '
               f'{a[0]!r} m/s^2')
        raise ShaperConfigError(msg)
    design = np.stack([np.ones_like(a), a], axis=1)
    coeffs, *_ = np.linalg.lstsq(design, f**2, rcond=None)  # shape (2, m): ω² = c0 + c1 a
    omega_sq = coeffs[0] + np.multiply.outer(table, coeffs[1])
    if np.any(omega_sq <= 0.0) or not np.all(np.isfinite(omega_sq)):
        worst = float(table[np.argmin(omega_sq.min(axis=1))])
        msg = (f'{ACCELERATIONS_NAME} reaches {worst!r} m/s^2, where the fitted frequency of '
               'a mode falls to zero (the critical acceleration): shorten the table')
        raise ShaperConfigError(msg)
    return FrequencySchedule(table, np.sqrt(omega_sq))


def symmetric_accelerations_mps2(max_abs_mps2: float, points: int) -> FloatArray:
    """Return `points` accelerations evenly spaced over [-max_abs_mps2, max_abs_mps2] [m/s²].

    Raises
    ------
    ShaperConfigError
        If `max_abs_mps2` is not finite and > 0 or `points` < `MIN_ROWS`.
    """
    if not (math.isfinite(max_abs_mps2) and max_abs_mps2 > 0.0) or points < MIN_ROWS:
        msg = (f'a schedule needs max_abs_mps2 > 0 [m/s^2] and at least {MIN_ROWS} points, got '
               f'{max_abs_mps2!r} and {points!r}')
        raise ShaperConfigError(msg)
    result: FloatArray = np.linspace(-max_abs_mps2, max_abs_mps2, points)
    return result
