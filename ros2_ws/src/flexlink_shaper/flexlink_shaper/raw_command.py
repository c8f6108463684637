"""The raw command model: a stream of timestamped vector samples as a function of time.

The raw command x(t) (any number of channels) is defined by its samples (t_k, x_k):

- Between two samples closer than ``max_interp_gap_s`` it is the straight line between them.
- After a larger gap (or before the first sample) it holds the old value and steps to x_k at
  t_k: a controller that publishes only on change gets a staircase, not a ramp from a stale
  sample. The step is represented exactly by an extra knot (nextafter(t_k, -inf), x_{k-1}):
  no float lies between that knot and t_k.
- Before the first sample x(t) is the initial ``level`` (default 0).

The streaming filters (`flexlink_shaper.fixed_filter`, `flexlink_shaper.scheduled_filter`) and
the batch function (`flexlink_shaper.batch`) evaluate this one model with the same primitives
below, so they compute the same numbers.
"""

import math

import numpy as np
import numpy.typing as npt

# np.interp's kernel: np.interp only converts its arguments and picks the real or the complex
# kernel, then calls this one with them, so for float64 arrays the result is the same bit for
# bit; the streaming evaluation calls it once per channel per sample, where the wrapper's
# checks cost more than the interpolation.
try:  # numpy >= 2
    from numpy._core.multiarray import interp as interp_row
except ImportError:  # numpy 1.x (Ubuntu 24.04's 1.26)
    from numpy.core.multiarray import interp as interp_row  # type: ignore[no-redef, unused-ignore]

from flexlink_shaper.errors import SampleError, ShaperConfigError
from flexlink_shaper.validation import finite_float

__all__ = [
    'DEFAULT_MAX_INTERP_GAP_S',
    'FEW_TERMS',
    'MAX_TERMS',
    'UNIFORM_RTOL',
    'FloatArray',
    'RawCommandState',
    'RawIntegral',
    'check_interp_gap',
    'checked_sample',
    'checked_sample_values',
    'checked_stamp',
    'checked_time',
    'interp_knots',
    'interp_row',
    'step_knot_time',
]

FloatArray = npt.NDArray[np.float64]

#: Default largest gap between samples that is still interpolated linearly [s].
DEFAULT_MAX_INTERP_GAP_S = 0.05
#: Stamps whose gaps equal their mean within this relative amount form a uniform grid: float
#: stamps t = k dt of a 1 kHz stream over 1000 s jitter by 2e-10 dt.
UNIFORM_RTOL = 1e-9


def interp_knots(knot_t: FloatArray, knot_x: FloatArray, taus: FloatArray) -> FloatArray:
    """Evaluate the piecewise-linear raw command at `taus`.

    Shared by the streaming filter and the batch function, so both compute the same numbers.

    Parameters
    ----------
    knot_t : ndarray, shape (k,)
        Knot times [s], strictly ascending, k >= 1.
    knot_x : ndarray, shape (c, k)
        Knot values per channel [unit of the command].
    taus : ndarray, shape (m,)
        Query times [s]; queries outside the knots take the end values.

    Returns
    -------
    ndarray, shape (c, m)
        Raw command at `taus` [unit of the command].
    """
    out = np.empty((knot_x.shape[0], taus.size))
    for channel in range(knot_x.shape[0]):
        out[channel] = interp_row(taus, knot_t, knot_x[channel])
    return out


def step_knot_time(stamp_s: float) -> float:
    """Return the time of the hold knot of a step at `stamp_s`: the float just below it [s]."""
    return math.nextafter(stamp_s, -math.inf)


def checked_sample(sample: npt.ArrayLike, n_channels: int, name: str) -> FloatArray:
    """Return `sample` as a finite float array of shape (n_channels,).

    Raises
    ------
    SampleError
        If `sample` is not numbers, has another shape or a non-finite value.
    """
    return checked_sample_values(sample, n_channels, name)[0]


def checked_sample_values(sample: npt.ArrayLike, n_channels: int,
                          name: str) -> tuple[FloatArray, list[float]]:
    """Return `checked_sample` and the same values as Python floats (``tolist``).

    Raises
    ------
    SampleError
        As `checked_sample`.
    """
    try:
        x = np.array(sample, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        msg = f'{name} must be numbers, got {sample!r}'
        raise SampleError(msg) from None
    if x.shape != (n_channels,):
        msg = f'{name} must have {n_channels} channels, got shape {np.shape(sample)}'
        raise SampleError(msg)
    values: list[float] = x.tolist()
    if not all(map(math.isfinite, values)):  # np.isfinite's test, without an array per sample
        msg = f'{name} must be finite, got {x!r}'
        raise SampleError(msg)
    return x, values


def check_interp_gap(max_interp_gap_s: object) -> float:
    """Return `max_interp_gap_s` [s] as a float >= 0 (inf: never a step), or raise."""
    if max_interp_gap_s == math.inf:
        return math.inf
    gap = finite_float('max_interp_gap_s', max_interp_gap_s, 's', ShaperConfigError)
    if gap < 0.0:
        msg = f'max_interp_gap_s must be in [0.0, inf) [s], got {max_interp_gap_s!r}'
        raise ShaperConfigError(msg)
    return gap



def checked_stamp(stamp_s: object, last_stamp_s: float) -> float:
    """Return the stamp of a new sample as a float: finite, later than `last_stamp_s` [s].

    Raises
    ------
    SampleError
        If `stamp_s` is not a finite number or not later than `last_stamp_s`.
    """
    if isinstance(stamp_s, float) and last_stamp_s < stamp_s < math.inf:
        return float(stamp_s)  # the usual case (NaN fails the comparison): what is checked below
    stamp = finite_float('stamp_s', stamp_s, 's', SampleError)
    if not stamp > last_stamp_s:
        msg = (f'stamp_s must be later than the previous sample ({last_stamp_s!r} s), '
               f'got {stamp_s!r}')
        raise SampleError(msg)
    return stamp


def checked_time(t_s: object, last_stamp_s: float) -> float:
    """Return an evaluation time as a float: finite, no earlier than `last_stamp_s` [s].

    Raises
    ------
    SampleError
        If `t_s` is not a finite number or earlier than `last_stamp_s`.
    """
    if isinstance(t_s, float) and last_stamp_s <= t_s < math.inf:
        return float(t_s)  # the usual case (NaN fails the comparison): what is checked below
    t = finite_float('t_s', t_s, 's', SampleError)
    if t < last_stamp_s:
        msg = f't_s must be >= the newest sample stamp ({last_stamp_s!r} s), got {t_s!r}'
        raise SampleError(msg)
    return t


class RawCommandState:
    """What a streaming filter holds of its raw command: channels, gap rule, newest sample.

    The attributes the model above needs (`n_channels`, `max_interp_gap_s`, the newest sample
    `level` and its stamp `last_stamp_s`), validated once (`_start_raw`), for the filters that
    evaluate the model (`flexlink_shaper.fixed_filter.FixedFilter`,
    `flexlink_shaper.scheduled_filter.ScheduledFilter`).
    """

    _n_channels: int
    _max_gap_s: float
    _level: FloatArray
    _last_stamp_s: float

    def _start_raw(self, n_channels: int, max_interp_gap_s: float,
                   level: npt.ArrayLike | None) -> FloatArray:
        """Set the state before the first sample and return the initial level.

        Raises
        ------
        ShaperConfigError
            If `n_channels` < 1 or `max_interp_gap_s` is negative or not finite.
        SampleError
            If `level` has the wrong shape or is not finite.
        """
        if n_channels < 1:
            msg = f'n_channels must be >= 1, got {n_channels!r}'
            raise ShaperConfigError(msg)
        self._n_channels = int(n_channels)
        self._max_gap_s = check_interp_gap(max_interp_gap_s)
        start = checked_sample(np.zeros(n_channels) if level is None else level,
                               self._n_channels, 'level')
        self._level = start
        self._last_stamp_s = -math.inf
        return start

    @property
    def n_channels(self) -> int:
        """Number of channels per sample."""
        return self._n_channels

    @property
    def max_interp_gap_s(self) -> float:
        """Largest sample gap interpolated linearly [s] (real time); larger gaps are steps."""
        return self._max_gap_s

    @max_interp_gap_s.setter
    def max_interp_gap_s(self, value: float) -> None:
        # applies to gaps ending at future samples; raises ShaperConfigError if < 0
        self._max_gap_s = check_interp_gap(value)

    @property
    def last_stamp_s(self) -> float:
        """Stamp of the newest sample [s]; -inf before the first."""
        return self._last_stamp_s

    @property
    def level(self) -> FloatArray:
        """Raw level: the newest sample (or the initial level) [unit], shape (n_channels,)."""
        return self._level.copy()


#: Integral terms added one at a time up to this many, at once above [-]; and most kept before
#: they are added regardless (memory stays bounded when nothing asks).
FEW_TERMS = 4
MAX_TERMS = 4096


class RawIntegral:
    """The raw command's integral from the first sample to the newest [unit · s].

    Each gap between two samples adds the mean of the model over it (the previous level after
    a step, the two samples' mean over a ramp) times the gap, in sample order. The terms are
    kept until `total` is asked for and then added one at a time when there are few, otherwise
    with ``np.cumsum``, which adds in the same order (the same numbers bit for bit, a few array
    operations for a whole move instead of four per sample).

    Parameters
    ----------
    n_channels : int
        Channels per sample, >= 1.
    """

    __slots__ = ('_terms', '_total')

    def __init__(self, n_channels: int) -> None:
        self._total: FloatArray = np.zeros(n_channels)
        # (previous level, sample, gap [s], a step) since the total was last added up
        self._terms: list[tuple[FloatArray, FloatArray, float, bool]] = []

    def add(self, previous: FloatArray, sample: FloatArray, span_s: float, step: bool) -> None:
        """Add the gap of `span_s` [s] from `previous` to `sample` (a step if `step`).

        Neither array may be mutated afterwards (they are kept, not copied).
        """
        self._terms.append((previous, sample, span_s, step))
        if len(self._terms) >= MAX_TERMS:
            self.total()

    def total(self) -> FloatArray:
        """Return the integral up to the newest sample added [unit · s] (do not mutate it)."""
        terms = self._terms
        if not terms:
            return self._total
        raw = self._total
        if len(terms) <= FEW_TERMS:
            for previous, x, span_s, step in terms:
                raw = raw + (previous if step else 0.5 * (previous + x)) * span_s
        else:
            previous_rows = np.array([term[0] for term in terms])
            means = np.where(np.array([term[3] for term in terms])[:, None], previous_rows,
                             0.5 * (previous_rows + np.array([term[1] for term in terms])))
            rows = np.empty((len(terms) + 1, raw.size))
            rows[0] = raw
            np.multiply(means, np.array([term[2] for term in terms])[:, None], out=rows[1:])
            raw = np.cumsum(rows, axis=0)[-1]
        self._total = raw
        self._terms = []
        return raw

    def copy(self) -> 'RawIntegral':
        """Return an independent snapshot (the kept arrays are never mutated)."""
        other = object.__new__(RawIntegral)
        other._total = self._total.copy()
        other._terms = list(self._terms)
        return other
