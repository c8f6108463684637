"""The velocity trim as a stage composed onto the scheduled filter: the settle trim.

`flexlink_shaper.scheduled_filter.ScheduledFilter` costs velocity (its module docstring, "What
holds"): the excitation split's surplus and the clock's stretch. Its split correction
(`flexlink_shaper.split_correction`) gives most of it back while the move runs, inside the
filter, where the surplus is. `VelocityTrim` is the rest: a stage that follows the same
streaming protocol (`flexlink_shaper.shaping_stream.StreamingShaper`) and adds the *settle
trim* to the filter's output. It switches the filter's split correction with itself, so
``VelocityTrim(ScheduledFilter(...))`` is the velocity-exact scheduled shaper and
``enabled=False`` the filter alone.

The settle trim: once the move has settled (the filter's `settled`), the velocity balance
(`VelocityTrim.velocity_balance`: the raw command's integral less the output's, less the lag
τ ∫₀^a du / r(u) a slow move to the level a has, `FrequencySchedule.lag_integral`, τ the
centroid) is what the correction left (the clock's stretch, second-order terms); a rectangle of
that area, one period of mode 1 at the level long (no component at its frequency), shaped with
the impulses stretched to the level, delivers it (`Trim`), each output holding its mean over
one output period, so on a uniform output grid the area is exact to rounding. Back at rest the
velocity is then the fixed shaper's to 1e-12 (tests); at a held acceleration a the output lags
the raw velocity by τ ∫₀^a du / r(u) (a fixed shaper: τ a), which the return to rest gives back.

The price is residual: the tip follows the acceleration (its sag), so the settle trim moves it
after the move's last impulse, where the residual window starts. Measured (mode-1 ZV, residual
/ unshaped, without -> with the trim): Fig. 7 ramp-hold 0.062 -> 0.11 %, Fig. 7 trapezoid
0.034 -> 0.086 %, trapezoid 0.5 s to half the critical acceleration 1.31 -> 1.37 %, ramp-hold
0.25 s to a quarter of it 0.73 -> 1.04 %; the command is final 1.4-1.5 s after the raw one
instead of 0.36 s. ZVD leaves the settle trim more (its span is twice as long): Fig. 7 0.013 ->
0.92 %. Alternatives tried on the four mode-1 rows: the settle trim alone 1.1, 0.88, 4.0, 2.5 %
(it then takes all the surplus); correcting the surplus as it comes (c = S, no look-ahead)
0.37, 0.27, 1.8, 3.1 % (a shaper duration of correction after the move); that correction added
in the acceleration domain, not the excitation's: 7.0 % on the third row; a trim aimed at the
fixed shaper's lag τ a: 2.4 % on the Fig. 7 trapezoid. Sparse input (a step, then only the
node's tail) gets the correction at a bounded rate (`split_correction.RATE_LIMIT`), so it then
lasts beyond the move.

State: the stage keeps the raw command's integral (`flexlink_shaper.raw_command.RawIntegral`),
the level it started from and the trim in force; the output's integral is the filter's
(`ScheduledFilter.output_integral`: its clock records every output applied, and a late sample
supersedes both alike). Reading is pure: `evaluate`, `settled`, `tail_end_s` and
`velocity_balance` change nothing but a cache of the trim due at the time last asked (a
function of the state, dropped at every change of it).
"""

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Generic, TypeVar, cast

import numpy as np
import numpy.typing as npt

from flexlink_shaper.errors import ShaperConfigError
from flexlink_shaper.frequency_schedule import FrequencySchedule
from flexlink_shaper.raw_command import FloatArray, RawIntegral
from flexlink_shaper.scheduled_filter import AXIAL_CHANNEL, ScheduledFilter
from flexlink_shaper.shapers import Shaper

#: Velocity balance left untrimmed, per channel [unit of the command · s]: 1 um/s on the axial
#: channel, below what a drive resolves.
TRIM_TOLERANCE = 1e-6

_T = TypeVar('_T')


@dataclass(frozen=True)
class Trim:
    """A settle trim: height · Σ_i A_i [start + d_i <= t < start + d_i + width].

    Attributes
    ----------
    start_s : float
        Start [s].
    height : ndarray, shape (n_channels,)
        Rectangle height [unit of the command]: the balance / `width_s`.
    width_s : float
        Rectangle length [s]: one period of mode 1 at the level, so it has no component at
        that frequency.
    amplitudes, delays_s : ndarray
        The shaper's impulses, their times stretched to the level's clock rate [s].
    """

    start_s: float
    height: FloatArray
    width_s: float
    amplitudes: FloatArray
    delays_s: FloatArray

    @cached_property
    def _delays(self) -> list[float]:
        """`delays_s` as Python floats."""
        values: list[float] = self.delays_s.tolist()
        return values

    @cached_property
    def end_s(self) -> float:
        """Time from which the trim is zero [s]."""
        return self.start_s + float(np.max(self.delays_s)) + self.width_s

    def mean(self, t_s: float, period_s: float) -> FloatArray:
        """Return the mean over [t_s, t_s + period_s), or the value if `period_s` is 0.

        Held for one output period, as the command is, the trim then delivers its area exactly.
        """
        if period_s > 0.0:
            # the integral of the unit-height trim from -inf to each end: each impulse's span
            # clip(end - start - d_i, 0, width), in Python floats (`_clipped`)
            width, delays = self.width_s, self._delays
            late, early = t_s + period_s - self.start_s, t_s - self.start_s
            amplitudes = self.amplitudes
            areas = (float(amplitudes @ np.array([_clipped(late - d, width) for d in delays])),
                     float(amplitudes @ np.array([_clipped(early - d, width) for d in delays])))
            result: FloatArray = self.height * ((areas[0] - areas[1]) / period_s)
            return result
        active = (t_s >= self.start_s + self.delays_s) & (
            t_s < self.start_s + self.delays_s + self.width_s)
        result = self.height * float(self.amplitudes @ active)
        return result


def _clipped(x: float, width: float) -> float:
    """Return ``np.minimum(np.maximum(x, 0.0), width)`` for one double, the same bits.

    numpy's maximum and minimum return the second operand unless the first is larger
    (smaller) or NaN: so for zeros of either sign as well.
    """
    x = x if x > 0.0 or x != x else 0.0
    return x if x < width or x != x else width


class _OfFilter(Generic[_T]):
    """An attribute of `VelocityTrim` that is its filter's, read through."""

    def __init__(self, name: str) -> None:
        self._name = name

    def __get__(self, stage: 'VelocityTrim', owner: object = None) -> _T:
        return cast(_T, getattr(stage.filter, self._name))


class VelocityTrim:
    """The settle trim composed onto a `ScheduledFilter` (module docstring).

    Follows `flexlink_shaper.shaping_stream.StreamingShaper`: `push` and `commit` go to the
    filter and keep the stage's books; `evaluate` is the filter's output plus the trim in
    force.

    Parameters
    ----------
    scheduled : ScheduledFilter
        The filter, before its first sample; the stage owns it from then on (its split
        correction is switched with `velocity_trim`).
    enabled : bool, optional
        Keep the velocity exact (the split correction and the settle trim); default True.
        False: the filter alone, to the bit.

    Raises
    ------
    ShaperConfigError
        If `scheduled` has taken a sample already.
    """

    def __init__(self, scheduled: ScheduledFilter, *, enabled: bool = True) -> None:
        if scheduled.last_stamp_s != -math.inf:
            msg = (f'the scheduled filter must not have taken a sample yet, got one at '
                   f'{scheduled.last_stamp_s!r} s')
            raise ShaperConfigError(msg)
        self._filter = scheduled
        self.schedule: FrequencySchedule = scheduled.schedule  #: the table the clock follows
        self._enabled = bool(enabled)
        scheduled.split_correction = self._enabled
        start = scheduled.level
        self._level = start  # the newest sample, never mutated (replaced)
        self._origin = start
        self._origin_lag = scheduled.schedule.lag_integral(float(start[AXIAL_CHANNEL]))
        self._raw = RawIntegral(scheduled.n_channels)
        self._trim: Trim | None = None
        self.n_trims = 0  # settle trims started
        # the trim due at the time last asked (`_trim_at`); every change of the state drops it
        self._due: tuple[float, Trim | None] | None = None
        # `_lag`'s answer: (shaper, output period [s], the level's bytes, the lag)
        self._lag_kept: tuple[Shaper, float, bytes, FloatArray] | None = None

    # ------------------------------------------------------------------ properties
    @property
    def filter(self) -> ScheduledFilter:
        """The scheduled filter the trim is composed onto (read it; change it through here)."""
        return self._filter

    @property
    def velocity_trim(self) -> bool:
        """Keep the velocity exact (module docstring); may change at any time."""
        return self._enabled

    @velocity_trim.setter
    def velocity_trim(self, value: bool) -> None:
        self._enabled = bool(value)
        self._filter.split_correction = self._enabled
        self._due = None

    # the filter's, read through
    n_clamped = _OfFilter[int]('n_clamped')  #: samples and outputs outside the table
    n_channels = _OfFilter[int]('n_channels')  #: channels per sample
    level = _OfFilter[FloatArray]('level')  #: raw level: the newest sample (a copy)
    last_stamp_s = _OfFilter[float]('last_stamp_s')  #: stamp of the newest sample [s]
    shaper = _OfFilter[Shaper]('shaper')  #: in force for new samples, real seconds now
    frequencies_now_hz = _OfFilter[FloatArray]('frequencies_now_hz')  #: at the command now
    n_pending = _OfFilter[int]('n_pending')  #: stored records

    @property
    def max_interp_gap_s(self) -> float:
        """Largest sample gap interpolated linearly [s] (real time)."""
        return self._filter.max_interp_gap_s

    @max_interp_gap_s.setter
    def max_interp_gap_s(self, value: float) -> None:
        self._filter.max_interp_gap_s = value

    @property
    def tail_end_s(self) -> float:
        """Time after which the output is constant [s]: the filter's, or the trim's end."""
        return self._filter.tail_end_until(-math.inf if self._trim is None else self._trim.end_s)

    # ------------------------------------------------------------------ operations
    def copy(self) -> 'VelocityTrim':
        """Return an independent snapshot (levels and trims are never mutated)."""
        other = object.__new__(VelocityTrim)
        other.__dict__.update(self.__dict__)
        other._filter = self._filter.copy()
        other._raw = self._raw.copy()
        return other

    def push(self, stamp_s: float, sample: npt.ArrayLike) -> None:
        """Add one raw sample (`ScheduledFilter.push`); a trim not yet started is dropped.

        Raises
        ------
        SampleError
            As `ScheduledFilter.push`; nothing changes then.
        """
        scheduled = self._filter
        previous, previous_s = self._level, scheduled._last_stamp_s
        scheduled.push(stamp_s, sample)
        # the filter's own arrays: replaced at every sample, never mutated
        stamp, x = scheduled._last_stamp_s, scheduled._level
        if previous_s != -math.inf:  # the integral of the filter's model: a ramp, or a step
            span_s = stamp - previous_s
            self._raw.add(previous, x, span_s, span_s > scheduled._max_gap_s)
        self._level = x
        if self._trim is not None and self._trim.start_s >= stamp:
            self._trim = None
        self._due = None

    def evaluate(self, t_s: float) -> FloatArray:
        """Return the output at `t_s` [s]: the filter's plus the trim in force; pure.

        Raises
        ------
        SampleError
            If `t_s` is not finite or earlier than `last_stamp_s`.
        """
        y = self._filter.evaluate(t_s)
        if self._trim is None and not self._enabled:  # off: `_trim_at` would find none
            return y
        t = float(t_s)
        trim = self._trim_at(t)
        if trim is not None:
            y += trim.mean(t, self._filter.period_s)
        return y

    def commit(self, t_s: float, applied: npt.ArrayLike, own: npt.ArrayLike | None = None) -> None:
        """Start the trim due at `t_s` [s], if any, and commit to the filter.

        See `ScheduledFilter.commit`; `own` defaults to `applied` there (and then the
        filter counts a clamped output itself).
        """
        t = float(t_s)
        if self._trim is not None or self._enabled:  # off: `_trim_at` would find none
            trim = self._trim_at(t)
            if trim is not None and trim is not self._trim:
                self._trim, self.n_trims = trim, self.n_trims + 1
        self._filter.commit(t, applied, own)
        self._due = None

    def output(self, t_s: float) -> FloatArray:
        """Return ``evaluate(t_s)`` after committing it (a stage run alone).

        Raises
        ------
        SampleError
            If `t_s` is not finite or earlier than `last_stamp_s`.
        """
        y = self.evaluate(t_s)
        self.commit(t_s, y)
        return y

    def settled(self, t_s: float) -> bool:
        """Return True if the output is constant from `t_s` [s] on: the filter's, no trim."""
        t = float(t_s)
        return self._filter.settled(t) and self._trim_at(t) is None

    def change_shaper(self, shaper: Shaper, stamp_s: float) -> None:
        """Put `shaper` (clock seconds) in force (`ScheduledFilter.change_shaper`).

        Raises
        ------
        SampleError
            If `stamp_s` is not finite or earlier than `last_stamp_s`.
        """
        self._filter.change_shaper(shaper, stamp_s)
        self._due = None

    def velocity_lag(self, level: FloatArray) -> FloatArray:
        """Return L(`level`) (`ScheduledFilter.velocity_lag`), exact once the trim settled."""
        return self._filter.velocity_lag(level)

    def velocity_balance(self, t_s: float) -> FloatArray:
        """Return what the output owes the raw command in velocity at `t_s` [unit · s].

        That is ∫ (raw - output) dt from the first sample to `t_s` (the raw held after the
        newest sample, the output held from each commit) less the lag the same shaper would
        have at rest frequencies, (x - x0) (τ + period / 2): its centroid τ and the zero-order
        hold of the output, x0 the level the filter started from, and on the axial channel the
        clock's slowing, τ (∫₀^x du / r(u) - x) from x0. A fixed shaper's balance is zero
        whenever its output has settled; the trim makes this one's so.
        """
        t = float(t_s)
        scheduled = self._filter
        out = scheduled.output_integral(t)
        level = self._level
        raw = self._raw.total() + level * (t - scheduled.last_stamp_s)
        result: FloatArray = raw - out - self._lag()
        return result

    def _lag(self) -> FloatArray:
        """Return the lag `velocity_balance` subtracts (do not mutate it).

        A function of the level's bits, the shaper and the output period only, so it is kept
        for the next call until one of them changes (at rest it is asked at every output).
        """
        scheduled = self._filter
        level, shaper, period_s = self._level, scheduled.clock_shaper, scheduled.period_s
        key = level.tobytes()
        kept = self._lag_kept
        if kept is not None and kept[0] is shaper and kept[1] == period_s and kept[2] == key:
            return kept[3]
        centroid_s = shaper.centroid_s
        lag = (level - self._origin) * (centroid_s + 0.5 * period_s)
        lag[AXIAL_CHANNEL] += centroid_s * (
            scheduled.schedule.lag_integral(float(level[AXIAL_CHANNEL])) - self._origin_lag
            - float(level[AXIAL_CHANNEL] - self._origin[AXIAL_CHANNEL]))
        self._lag_kept = (shaper, period_s, key, lag)
        return lag

    # ------------------------------------------------------------------ internals
    def _trim_at(self, t_s: float) -> Trim | None:
        """Return the trim in force at `t_s` [s]: the current one, one due now, or None.

        Cached: commit asks for what evaluate found a moment before.
        """
        trim = self._trim
        if trim is not None and t_s < trim.end_s:
            return trim
        due = self._due
        if due is not None and due[0] == t_s:
            return due[1]
        found = self._trim_due(t_s)
        self._due = (t_s, found)
        return found

    def _trim_due(self, t_s: float) -> Trim | None:
        """Return the trim due at `t_s` [s], or None.

        A trim is due when the filter has settled (its last impulse is past, its split
        correction done) and the velocity balance exceeds `TRIM_TOLERANCE`; it starts at `t_s`.
        """
        scheduled = self._filter
        if (not self._enabled or scheduled.last_stamp_s == -math.inf
                or not scheduled.settled(t_s)):
            return None
        balance = self.velocity_balance(t_s)
        # the test on Python floats: the same comparisons (NaN fails both) without arrays
        if not any(abs(value) > TRIM_TOLERANCE for value in balance.tolist()):
            return None
        # one period of mode 1 at the level: a rectangle that long has no component at its
        # frequency, and the impulses (stretched to the level) cancel it once more and take
        # the other modes
        accel = float(self._level[AXIAL_CHANNEL])
        width_s = 1.0 / scheduled.schedule.first_frequency_hz(accel)
        inner = scheduled.clock_shaper
        return Trim(t_s, balance / width_s, width_s, inner.amplitudes,
                    inner.times_s / scheduled.rate_at(self._level))
