"""Frequency-scheduled streaming shaper: impulses timed by the phase the fork actually turns.

What the fork rings at
----------------------
An input increment's impulses cancel its vibration if each leaves the same vibration amplitude
and they are spread over the phase the fork turns meanwhile: for ZV, two halves half a cycle
apart. With a fixed shaper "half a cycle" is π / ω at the design ω; but ω₁ moves with the
acceleration actually applied, a_s(t) (the shaped command itself, Shin & Rhim 2015 eq. 29), so
the second half of an increment arriving at t_k must come at the T with

    ∫_{t_k}^{t_k + T} ω₁(a_s(t)) dt = π,

i.e. the design frequency is the *time mean* of ω₁ over the impulse span (not ω₁ at the command
level when the increment arrives). a_s over the span depends on later inputs, so no design made
when the increment arrives can know it. The filter does not predict it: it runs the ordinary
(fixed) shaper on a *clock* s whose rate is ds/dt = ω₁(a_s(t)) / ω₁(0), advanced by the
commands it has put out (held from each output until the next, as sim_node and a drive apply
them). An impulse delayed by S clock seconds then fires when the fork has turned ω₁(0) S, the
phase the shaper was designed for, whatever the acceleration did meanwhile. That is causal: the
clock only integrates outputs already applied.

Equal parts of what
-------------------
The acceleration excites the lateral vibration only through the stiffness: each impulse of an
increment moves the fork's equilibrium (its static sag, ∝ 1/ω₁²), and the ringing that leaves
then scales with ω₁^(1/2) as the frequency drifts on. So the impulses must make equal parts of
the excitation e(a) = (ω₁(0)/ω₁(a))^(3/2) (`flexlink_shaper.frequency_schedule`, derivation there),
which grows faster than linearly in a. The axial channel (0, ``linear.x``) is shaped as
e = `FrequencySchedule.excitation` (a) and mapped back with
`FrequencySchedule.accel_from_excitation`; the other channels are shaped linearly on the same
clock.

Alternatives tried (Fig. 7: κ = 0.10, ramp to 10.576 m/s² in 1 s, modes 1 + 2, ZV with the
modal damping 0.01, ``run_pipeline`` with a ``shape=`` stage; residual / unshaped; fixed ZV at
the base frequencies 5.2 %, fixed EI2 (V = 0.001) 0.12 %):

========================================================================  ==========
per increment, design frequency at the raw level after the increment          1.21 %
... at the shaped level half-way through its impulses (hold prediction)       1.56 %
... the mean over its impulse span (hold prediction)                          1.51 %
... at the raw level, amplitudes weighted by the predicted sag gain           0.40 %
sag domain, design frequency at the raw level after the increment             0.54 %
sag domain, phase clock                                                       0.15 %
excitation domain, phase clock (this module)                                  0.066 %
non-causal reference: impulse times and sag gains from the final trajectory   0.06 %
========================================================================  ==========

(These residuals are without the velocity trim of "What holds", which costs some.) The first
rows stop at about 1 %: the gain of the sag, not the frequency, is what the fixed ZV
misses most. A prediction of a_s over the span fails at the end of a ramp (it cannot know the
ramp stops); the clock needs none. With an undamped shaper on the damped fork every row is
worse by about 1 %: the damping matters as much as the frequency at this level.

What holds
----------
- Final value: exact. Every impulse train has unit sum in the clock domain, the excitation
  transform is inverted exactly and the velocity trim returns to zero, so the output reaches
  the raw final value to rounding.
- Velocity: exact with the velocity trim (`flexlink_shaper.velocity_trim.VelocityTrim`, a stage
  composed onto this filter; shaper_node's ``schedule_velocity_trim``, on by default), off by a
  few % without it. Two effects cost velocity, both the price of the cancellation: equal
  excitation halves are unequal acceleration halves (e is convex, so the shaped command lies
  above the linearly split one whenever it moves: a *surplus*, for a step 0 -> A and back the
  plateau is above A/2 both ways), and a clock running slow stretches the shaped command. No
  positive shaper as short as ZV can avoid them: its two impulses within half a cycle must be
  equal parts of what rings. Without the trim (ZV, modes 1 + 2; tools tests) the velocity
  after a move back to rest is off by 0.066 m/s after the Fig. 7 trapezoid (0.31 % of its
  21 m/s), 0.40 m/s after a 1 s ramp to a quarter of the critical acceleration (0.8 % of
  48 m/s), 5.1 m/s after a 0.25 s ramp to half of it (8.5 % of 60 m/s).

  The trim takes them out in two steps. (1) The *split correction*
  (`flexlink_shaper.split_correction`, ``split_correction=True``), which lives here: the axial
  channel is also shaped linearly on the same clock (a second row group of the inner
  `FixedFilter`); the difference is the surplus S(t). A correction rate c, mapped to the
  excitation domain and shaped on the clock by a third filter, aims at the surplus made so far
  plus the surplus still to come if no sample changed (the filters evaluated ahead), so it is
  done by the raw command's end and its shaped form by the move's last impulse, and it returns
  to zero, so the final value stays exact. It needs this filter's row groups, its look-ahead
  and its excitation domain (the correction is added there, before the axial command is mapped
  back), so it cannot follow the filter as a stage. (2) The *settle trim*
  (`flexlink_shaper.velocity_trim`, the stage): once the move has settled, the velocity balance
  is what the correction left (the clock's stretch, second-order terms), delivered as a
  rectangle shaped with the impulses at the level. It needs only what this filter reports
  (`output_integral`, `settled`, `clock_shaper`, `rate_at`, `period_s`), so it is the stage.
  The stage's docstring has the trim's price in residual and the alternatives tried.
- Modes above the first are shaped on mode 1's clock, designed at their frequency at rest:
  they move less (mode 2: 9.15 -> 9.08 Hz at 10.576 m/s²) than mode 1's clock (-5.6 %), so
  their factor is a few % off there; a ramp of 0.25 s or longer hardly excites them.
- Cost: one `FixedFilter` of n + 1 channels (the n channels and the linear axial one, which
  share knots), the split correction's 1-channel one and a few table look-ups per sample,
  plus, for each sample that changes, the look-ahead (`HOLD_POINTS` times at once,
  `FixedFilter.evaluate_many`); the settle trim's stage adds a few Python calls. Once the
  command has rested longer than the shaper's span (and the correction is done), the output
  is kept until something changes it (`ScheduledFilter._at_rest`).
  ``scripts/bench_shaper_batch.py`` measures it against the fixed stream;
  docs/design/shaper_performance.md has the figures.

`flexlink_shaper.shaping_stream.ShapingStream` is what the node runs: a fixed shaper, or this
filter with the settle trim composed onto it, with the live changes between them.
"""

import bisect
import math

import numpy as np
import numpy.typing as npt

from flexlink_shaper.errors import SampleError
from flexlink_shaper.fixed_filter import FixedFilter
from flexlink_shaper.frequency_schedule import FrequencySchedule
from flexlink_shaper.raw_command import (
    DEFAULT_MAX_INTERP_GAP_S,
    FEW_TERMS,
    MAX_TERMS,
    RawCommandState,
    checked_sample_values,
    checked_stamp,
    checked_time,
)
from flexlink_shaper.shapers import Shaper
from flexlink_shaper.split_correction import HOLD_POINTS, ROUNDING, SplitCorrection, SplitOutput
from flexlink_shaper.validation import finite_float

FloatArray = npt.NDArray[np.float64]


#: The channel whose acceleration sets the fork's frequencies: linear.x, the fork's axis
#: (LinkState.msg's frame; sim_node applies it).
AXIAL_CHANNEL = 0


class _Tick:
    """From `time_s` on, the clock reads `clock_s` + `rate` (t - `time_s`).

    The filter's own output is `value` from then on; `out_integral` is that output's integral
    from the first sample to `time_s` [unit · s]: given (zeros at the first sample), or that of
    the tick before, `parent`, carried to `time_s` when first asked for (`_settle_integrals`).
    Only the trim asks, and mostly once a move has settled, so a move's ticks are summed then,
    at once. Immutable but for that.
    """

    __slots__ = ('_integral', '_parent', 'clock_s', 'depth', 'rate', 'time_s', 'value')

    def __init__(self, time_s: float, clock_s: float, rate: float,
                 integral: FloatArray | None, parent: '_Tick | None', value: FloatArray) -> None:
        self.time_s, self.clock_s, self.rate, self.value = time_s, clock_s, rate, value
        self._integral, self._parent = integral, parent
        self.depth: int = 0 if parent is None else parent.depth + 1  # ticks without one
        if self.depth >= MAX_TERMS:  # memory stays bounded without the trim
            _settle_integrals(self)

    @property
    def out_integral(self) -> FloatArray:
        """The output's integral from the first sample to `time_s` [unit · s]."""
        if self._integral is None:
            _settle_integrals(self)
        return self._integral  # type: ignore[return-value]

    def out_integral_at(self, t_s: float) -> FloatArray:
        """Return the output's integral up to `t_s` >= `time_s` [unit · s]."""
        result: FloatArray = self.out_integral + self.value * (t_s - self.time_s)
        return result


def _settle_integrals(tick: _Tick) -> None:
    """Set the output integral of `tick` and of the ticks before it that have none.

    Each is its parent's carried on, ``parent.out_integral + parent.value * (time_s -
    parent.time_s)``; a long chain adds them with ``np.cumsum`` in the same order, so the same
    numbers bit for bit.
    """
    chain = []
    node: _Tick | None = tick
    while node is not None and node._integral is None:
        chain.append(node)
        node = node._parent
    if node is None:  # never: the first tick has its integral
        msg = 'tick chain without an integral'
        raise AssertionError(msg)
    chain.reverse()
    if len(chain) <= FEW_TERMS:
        previous = node
        for current in chain:
            current._integral = previous.out_integral_at(current.time_s)
            previous = current
    else:
        parents = [node, *chain[:-1]]
        rows = np.empty((len(chain) + 1, node.value.size))
        rows[0] = node._integral
        np.multiply(np.array([p.value for p in parents]),
                    np.array([c.time_s - p.time_s for c, p in zip(chain, parents, strict=True)]
                             )[:, None], out=rows[1:])
        integrals = np.cumsum(rows, axis=0)
        for current, integral in zip(chain, integrals[1:], strict=True):
            current._integral = integral
    for current in chain:
        current._parent, current.depth = None, 0


#: `FixedFilter._evaluate_many_valid`'s one-by-one flags of the two row groups, no handover.
_NO_HANDOVERS = (False, False)

#: What the newest evaluation found: its time [s] and `_shaped`'s triple.
_Memo = tuple[float, tuple[FloatArray, float, float]]


_FLOAT64 = np.dtype(np.float64)


def _flat(values: npt.ArrayLike) -> FloatArray:
    """Return `values` as a 1-D float64 array: itself if it is one (a node's output is)."""
    if type(values) is np.ndarray and values.dtype is _FLOAT64 and values.ndim == 1:
        return values
    result: FloatArray = np.asarray(values, dtype=np.float64).reshape(-1)
    return result


#: Terms numpy's float sum adds one by one, in order, from 0.0 [-] (its pairwise summation
#: splits only longer runs).
_SEQUENTIAL_SUM_TERMS = 7


def _ndarray_sum(values: list[float]) -> float:
    """Return ``np.add.reduce(np.array(values))`` (what ``ndarray.sum`` calls), the same double."""
    if len(values) > _SEQUENTIAL_SUM_TERMS:
        return float(np.add.reduce(np.array(values)))
    total = 0.0
    for value in values:
        total += value
    return total


def _time_of(tick: _Tick) -> float:
    return tick.time_s


def _clock_of(tick: _Tick) -> float:
    return tick.clock_s


class ScheduledFilter(RawCommandState):
    """Streaming shaper on the fork's phase clock, axial channel in the excitation domain.

    Parameters
    ----------
    shaper : Shaper
        The design at the schedule's frequencies at rest (`reference_frequencies_hz`); its
        times are clock seconds.
    schedule : FrequencySchedule
        The fork's frequencies against the acceleration.
    n_channels : int
        Channels per sample, >= 1; channel `AXIAL_CHANNEL` is the axial acceleration [m/s²].
    max_interp_gap_s : float, optional
        Largest sample gap [s] (real time) interpolated linearly; default
        `DEFAULT_MAX_INTERP_GAP_S`.
    level : array_like, shape (n_channels,), optional
        Raw level before the first sample, held forever; default zeros.
    split_correction : bool, optional
        Correct the excitation split's surplus (module docstring, "What holds"); default
        False. The velocity is exact only with the settle trim composed on as well
        (`flexlink_shaper.velocity_trim.VelocityTrim`, which switches this with it).

    Raises
    ------
    ShaperConfigError
        If `n_channels` < 1 or `max_interp_gap_s` is invalid.
    SampleError
        If `level` has the wrong shape or is not finite.
    """

    def __init__(
        self,
        shaper: Shaper,
        schedule: FrequencySchedule,
        n_channels: int,
        *,
        max_interp_gap_s: float = DEFAULT_MAX_INTERP_GAP_S,
        level: npt.ArrayLike | None = None,
        split_correction: bool = False,
    ) -> None:
        self._schedule = schedule
        start = self._start_raw(n_channels, max_interp_gap_s, level)
        # channels 0 .. n - 1 in the excitation domain, and channel n: the axial
        # channel shaped linearly on the same clock, whose difference is the split's surplus
        # (velocity trim, module docstring). They share knots and epochs, so one filter holds
        # both, its two row groups summed apart (the rounding of two filters).
        self._inner = FixedFilter(shaper, n_channels + 1, max_interp_gap_s=self._max_gap_s,
                                  level=self._to_inner(start.tolist()))
        self._inner._split = n_channels
        self._split = SplitCorrection(shaper, schedule)
        # what the newest evaluation found, for the commit that follows it; every change of
        # the state drops it (`_changed`)
        self._memo: _Memo | None = None
        # `_shaped`'s triple at rest (`_at_rest`), until a new level, a push or rewind of the
        # correction, a shaper change or the correction switched
        self._rest: tuple[FloatArray, float, float] | None = None
        self._level = start
        self._level_values = start.tolist()  # the same as Python floats (never mutated)
        self._last_stamp_s = -math.inf
        self._clock = _PhaseClock(schedule, start)
        self.n_clamped = 0  # samples and outputs whose axial value lay outside the table
        self._split_on = bool(split_correction)
        self._last_commit_s = -math.inf
        self._period_s = 0.0  # interval between the last two commits
        # clock time from which the move's own output is constant if no sample changes again
        # (a raw command streamed at a constant value keeps pushing samples)
        self._quiet_clock_s = -math.inf
        # `surplus_to_come`'s clock steps: (shaper, its span [s], step [s], steps [s])
        self._hold_steps: tuple[Shaper | None, float, float, FloatArray] = (
            None, 0.0, 0.0, np.zeros(0))

    # ------------------------------------------------------------------ properties
    @property
    def schedule(self) -> FrequencySchedule:
        """The frequency schedule the clock follows."""
        return self._schedule

    @property
    def split_correction(self) -> bool:
        """Correct the excitation split's surplus (module docstring); may change at any time."""
        return self._split_on

    @split_correction.setter
    def split_correction(self, value: bool) -> None:
        self._split_on = bool(value)
        self._rest = None
        self._changed()

    @property
    def period_s(self) -> float:
        """Interval between the last two commits [s] (0 before the second)."""
        return self._period_s

    @property
    def clock_shaper(self) -> Shaper:
        """The shaper in force for new samples, its times in clock seconds (as designed)."""
        return self._inner.shaper

    @property
    def rate(self) -> float:
        """Clock rate now, ω₁(applied command) / ω₁(0) [-]."""
        return self._clock.rate

    @property
    def frequencies_now_hz(self) -> FloatArray:
        """The schedule's frequencies at the command applied now [Hz], shape (m,)."""
        return self._schedule.frequencies_at(float(self._clock.applied[AXIAL_CHANNEL]))

    @property
    def shaper(self) -> Shaper:
        """The shaper in force for new samples, its times in real seconds at the current rate."""
        inner = self._inner.shaper
        return Shaper(inner.amplitudes, inner.times_s / self.rate)

    @property
    def n_pending(self) -> int:
        """Stored records: the filter's (both row groups at once), ticks, the correction's."""
        return self._inner.n_pending + self._split.n_pending + len(self._clock.ticks)

    @property
    def tail_end_s(self) -> float:
        """Time after which the output is constant [s], at the current clock rate.

        The rate changes while the output still moves, so this is an estimate; a caller that
        keeps evaluating until it (as shaper_node's tail does) asks again and goes on.
        """
        return self.tail_end_until(-math.inf)

    def tail_end_until(self, until_s: float) -> float:
        """Return `tail_end_s` of the output and a part that moves until `until_s` [s].

        For a stage composed onto the filter (the settle trim): `until_s`, no earlier than the
        newest sample's stamp, is read on the clock with the rest, so the two ends are compared
        and converted back to real time together.
        """
        end_s = max(min(self._inner.tail_end_s, self._quiet_clock_s),
                    self._split.tail_end_s)  # clock seconds
        if until_s > -math.inf:
            end_s = max(end_s, self._clock.clock_at(until_s))  # in force after the stamp
        if end_s == -math.inf or not self._clock.ticks:
            return end_s
        tick = self._clock.ticks[-1]
        if end_s <= tick.clock_s:
            end_s = max(self._last_stamp_s, self._clock.time_at(end_s))
        else:
            end_s = tick.time_s + (end_s - tick.clock_s) / tick.rate
        return end_s

    # ------------------------------------------------------------------ operations
    def copy(self) -> 'ScheduledFilter':
        """Return an independent snapshot."""
        other = object.__new__(ScheduledFilter)
        other.__dict__.update(self.__dict__)
        other._inner = self._inner.copy()
        other._level = self._level.copy()
        other._split = self._split.copy()
        other._clock = self._clock.copy()
        return other

    def push(self, stamp_s: float, sample: npt.ArrayLike) -> None:
        """Add one raw sample at clock time s(stamp_s); see `FixedFilter.push`.

        A stamp earlier than outputs already made (a stalled node's provisional tail) rewinds
        the clock to it: those outputs are superseded, as sim_node supersedes queued commands.

        Raises
        ------
        SampleError
            If the stamp is not finite or not later than the previous one, or the sample is
            invalid; the state is left unchanged.
        """
        stamp = checked_stamp(stamp_s, self._last_stamp_s)
        # and as Python floats: the axial one, and == as numpy's without arrays
        x, values = checked_sample_values(sample, self._n_channels, 'sample')
        axial = values[AXIAL_CHANNEL]
        clock_s = self._clock.clock_at(stamp)
        first = self._last_stamp_s == -math.inf
        inner_filter = self._inner
        gap_s = inner_filter._max_gap_s
        if not first:
            # the gap test runs on clock time: scale the limit by the clock's mean rate over it
            previous_s = inner_filter._last_stamp_s
            span_s = stamp - self._last_stamp_s
            gap_s = (self._max_gap_s if math.isinf(self._max_gap_s) else
                     self._max_gap_s * (clock_s - previous_s) / span_s)
            if not gap_s >= 0.0:  # a clock that stood still: refused as the setter refuses it
                self._inner.max_interp_gap_s = gap_s
        # the linear channel is fed with or without the correction: it may change live
        inner = self._to_inner(values)
        if not clock_s > inner_filter._last_stamp_s:  # the clock stood still: refused
            inner_filter.push(clock_s, inner)
        changed = values != self._level_values
        # x is valid and the clock later than the filter's newest sample: no checks again
        inner_filter._push_valid(clock_s, inner, gap_s, changed)
        split = self._split
        if changed or split._log:  # a new level, or a rewind of the correction
            self._rest = None
        split.note_sample(stamp, changed)
        if changed:
            self._quiet_clock_s = max(self._quiet_clock_s,
                                      clock_s + inner_filter._spans[-1][1])  # its duration
        self.n_clamped += not self._schedule.contains(axial)
        # outputs at or after the stamp are superseded; the integrals start at the first sample
        ticks = self._clock.ticks
        index = (len(ticks) if not ticks or stamp > ticks[-1].time_s  # the usual case
                 else bisect.bisect_left(ticks, stamp, key=_time_of))  # the tick before it
        tick = ticks[index - 1] if index else None
        start = first or tick is None
        self._clock.ticks = [_Tick(stamp, clock_s, self.rate if tick is None else tick.rate,
                                   np.zeros(self._n_channels) if start else None,
                                   None if start else tick,
                                   self._level if tick is None else tick.value)]
        self._level, self._level_values, self._last_stamp_s = x, values, stamp
        self._memo = None  # `_changed`, inline on the per-sample path

    def evaluate(self, t_s: float) -> FloatArray:
        """Return the shaped output at `t_s` [s] without advancing the clock.

        Raises
        ------
        SampleError
            If `t_s` is not finite or earlier than `last_stamp_s`.
        """
        return self._shaped(checked_time(t_s, self._last_stamp_s))[0].copy()

    def commit(self, t_s: float, applied: npt.ArrayLike, own: npt.ArrayLike | None = None) -> None:
        """Record that `applied` [unit of the command] is the command in force from `t_s` [s].

        Outputs already made at or after `t_s` are superseded.

        Parameters
        ----------
        t_s : float
            Time from which `applied` is in force [s].
        applied : array_like, shape (n_channels,)
            The command the fork gets: it sets the clock rate.
        own : array_like, shape (n_channels,), optional
            This filter's share of it, ``evaluate(t_s)`` (default `applied`): what
            `output_integral` integrates when several filters are summed (`ShapingStream`,
            which then counts the clamped outputs itself, once).
        """
        t = float(t_s)
        value = _flat(applied)
        mine = value if own is None else _flat(own)
        clock = self._clock
        ticks = clock.ticks
        tick: _Tick | None
        if ticks and t >= ticks[-1].time_s:  # the usual case: `tick_at` and `clock_at` at once
            newest = tick = ticks[-1]
            clock_s = newest.clock_s + newest.rate * (t - newest.time_s)
        else:
            clock_s, tick = clock.clock_at(t), clock.tick_at(t)
        if t > self._last_commit_s:
            self._period_s = t - self._last_commit_s if self._last_commit_s > -math.inf else 0.0
        self._last_commit_s = t
        _, surplus, main = self._shaped(t)
        split = self._split
        provisional = t > self._last_stamp_s
        # an idle correction takes a sample's own output without a surplus as it is
        if provisional or (surplus and self._split_on) or not split.idle:
            output = SplitOutput(t, clock_s, self._period_s, surplus, main, provisional)
            if split.commit(output, self, enabled=self._split_on):
                self._quiet_clock_s = max(self._quiet_clock_s,
                                          clock_s + self._inner._spans[-1][1])
                self._rest = None
        rate = clock.rate_at(value)
        if ticks and not t > ticks[-1].time_s:  # supersede ticks at or after t
            # usually only the newest (the sample's own tick): bisect_left's answer at once
            keep = (len(ticks) - 1 if len(ticks) == 1 or t > ticks[-2].time_s
                    else bisect.bisect_left(ticks, t, key=_time_of))
            ticks = clock.ticks = ticks[:keep]
        last = ticks[-1] if ticks else None
        if last is None or last.rate != rate or last.value.tolist() != mine.tolist():
            # a tick like the last one would change nothing: the tail at rest adds none
            ticks.append(_Tick(t, clock_s, rate,
                               np.zeros(self._n_channels) if tick is None else None,
                               tick, mine.copy()))
        clock.applied = value.copy()
        if own is None:
            self.n_clamped += not self._schedule.contains(float(value[AXIAL_CHANNEL]))
        self._memo = None  # `_changed`, inline on the per-sample path

    def output(self, t_s: float) -> FloatArray:
        """Return ``evaluate(t_s)`` after committing it: the value the fork gets from then on.

        For a filter run alone (flexlink_tools' simulation); `ShapingStream` calls the two
        steps itself, since what the fork gets is the sum of its parts.

        Raises
        ------
        SampleError
            If `t_s` is not finite or earlier than `last_stamp_s`.
        """
        y = self.evaluate(t_s)
        self.commit(t_s, y)
        return y

    def settled(self, t_s: float) -> bool:
        """Return True if the output is constant from `t_s` [s] on (exact, unlike the tail).

        That is the move's own output and its split correction.
        """
        clock_s = self._clock.clock_at(float(t_s))
        return (clock_s >= min(self._inner.tail_end_s, self._quiet_clock_s)
                and self._split.settled(clock_s))

    def output_integral(self, t_s: float) -> FloatArray:
        """Return the integral of the committed outputs from the first sample to `t_s` [unit · s].

        Each commit's share (``own``, default ``applied``) held until the next commit; commits
        superseded by a later sample or commit are not counted. `t_s` at or after the newest
        sample's stamp.
        """
        tick = self._clock.tick_at(float(t_s))
        if tick is None:
            return np.zeros(self._n_channels)
        return tick.out_integral_at(float(t_s))

    def rate_at(self, command: FloatArray) -> float:
        """Return the clock rate ω₁(a) / ω₁(0) at the command `command` [-] (axial channel a)."""
        return self._clock.rate_at(command)

    def velocity_lag(self, level: FloatArray) -> FloatArray:
        """Return the velocity the output lags the raw command by at rest at `level` [unit · s].

        With the trim, once settled ∫ (raw - output) dt = L(level) - L(initial level) (less the
        output's zero-order hold, which every shaper has alike): L = τ · `level` on the linear
        channels and τ · `FrequencySchedule.lag_integral` on the axial one, τ the centroid
        (clock seconds). This is L(`level`).
        """
        lag = self._inner.shaper.centroid_s * np.asarray(level, dtype=np.float64)
        lag[AXIAL_CHANNEL] = self._inner.shaper.centroid_s * self._schedule.lag_integral(
            float(level[AXIAL_CHANNEL]))
        return lag

    def change_shaper(self, shaper: Shaper, stamp_s: float) -> None:
        """Put `shaper` (clock seconds) in force, with `FixedFilter.change_shaper`'s handover.

        Raises
        ------
        SampleError
            If `stamp_s` is not finite or earlier than `last_stamp_s`.
        """
        stamp = finite_float('stamp_s', stamp_s, 's', SampleError)
        at_s = max(self._inner.last_stamp_s, self._clock.clock_at(stamp))
        self._inner.change_shaper(shaper, at_s)
        self._split.change_shaper(shaper, at_s)
        self._quiet_clock_s = max(self._quiet_clock_s, self._inner.tail_end_s)
        self._rest = None
        self._changed()

    # ------------------------------------------------------------------ internals
    def _changed(self) -> None:
        """Drop what the newest evaluation found: the state it was found in has changed."""
        self._memo = None

    def _shaped(self, t_s: float) -> tuple[FloatArray, float, float]:
        """Return the output at `t_s` [s] without the trim, its surplus and main part [m/s²].

        Cached: commit asks for what evaluate computed a moment before.
        """
        memo = self._memo
        if memo is not None and memo[0] == t_s:
            return memo[1]
        clock_s = self._clock.clock_at(t_s)
        if not (math.isfinite(clock_s) and clock_s >= self._inner._last_stamp_s):
            self._inner.evaluate(clock_s)  # raises the SampleError that names it
        rest = self._rest
        if rest is not None and self._at_rest(clock_s):
            triple = (rest[0].copy(), rest[1], rest[2])
            self._memo = (t_s, triple)
            return triple
        # the linear axial row only for the trim's surplus
        if self._split_on:
            y, linear = self._inner._evaluate_groups_valid(clock_s)
        else:
            y = self._inner._evaluate_valid(clock_s, first_rows=True)
        excitation = float(y[AXIAL_CHANNEL])
        main = self._schedule.accel_from_excitation(excitation)
        surplus = 0.0
        if self._split_on:
            surplus = main - linear
            # rounding once the move has settled must not keep feeding changes
            if abs(surplus) <= ROUNDING * max(1.0, abs(main)):
                surplus = 0.0
        correction = self._split.value(clock_s)
        # no correction (the usual case): e + 0 is e, so the command is `main` again
        y[AXIAL_CHANNEL] = (self._schedule.accel_from_excitation(excitation + correction)
                            if correction else main)
        self._memo = (t_s, (y, surplus, main))
        if rest is None and self._at_rest(clock_s):
            self._rest = (y.copy(), surplus, main)
        return y, surplus, main

    def _at_rest(self, clock_s: float) -> bool:
        """Return True if `_shaped` gives at `clock_s` what it gives later, bit for bit.

        Until the next sample that changes the level, push or rewind of the correction,
        shaper change or switch of the correction (each drops `_rest`): the inner filter's
        output is constant (`FixedFilter._constant_at`) and so is the correction (its newest
        value, `SplitCorrection.value`, from its tail's end on); the rest of `_shaped` is a
        function of the two.
        """
        inner = self._inner
        return (clock_s - inner._t_max_s >= inner._run_start_s  # fails at once while moving
                and inner._constant_at(clock_s) and clock_s >= self._split.tail_end_s)

    def surplus_to_come(self, clock_s: float, surplus: float) -> tuple[float, float]:
        """Return the surplus still to come if no sample changed [m/s], and its span [s].

        (`SurplusAhead`: what `SplitCorrection.commit` asks when a sample changed.)

        The split's surplus at `HOLD_POINTS` clock times over the shaper's span ahead (the
        filters hold their newest sample), each clock step taken at the rate of the command
        there, by the trapezoid rule from the `surplus` now.
        """
        inner = self._inner
        shaper = inner.shaper
        steps = self._hold_steps
        if steps[0] is not shaper:  # the clock steps of this shaper's span, made once
            span_s = shaper.duration_s
            step_s = span_s / HOLD_POINTS
            steps = self._hold_steps = (shaper, span_s, step_s, np.asarray(
                step_s * np.arange(1, HOLD_POINTS + 1), dtype=np.float64))
        _, span_s, step_s, offsets_s = steps
        if span_s <= 0.0:
            return 0.0, math.inf
        # later than the newest sample (commit evaluated the filters at clock_s already)
        ahead_s = clock_s + offsets_s
        # each row group one time at a time while a handover of its own is in play, as two
        # filters would do it (the linear one has none while the command is zero)
        handovers = inner._handovers
        excitations, linear = inner._evaluate_many_valid(
            ahead_s, (AXIAL_CHANNEL, self._n_channels),
            (bool(handovers), any(h.level[self._n_channels] != 0.0 for h in handovers))
            if handovers else _NO_HANDOVERS)
        schedule = self._schedule
        accels = schedule.accels_from_excitations(excitations)
        # the surplus per real second: clock steps last 1 / rate of the command there; in
        # Python floats, each the same IEEE operations as numpy's elementwise ones
        ref_hz = self._clock.ref_hz
        ahead = [(a - x) * ref_hz / f for a, x, f in zip(
            accels.tolist(), linear.tolist(), schedule.first_frequencies_hz(accels).tolist(),
            strict=True)]
        rate = self._clock.rate
        inner_sum = _ndarray_sum(ahead[:-1])
        total = 0.5 * surplus / rate + inner_sum + 0.5 * ahead[-1]
        return total * step_s, span_s / rate

    def _to_inner(self, values: list[float]) -> FloatArray:
        """Return the inner filter's sample: `values` with its axial channel as excitation, and it.

        `values` is a sample as Python floats (``x.tolist()``, which the caller has): one
        array made from floats holds the same doubles as the sample's.
        """
        axial = values[AXIAL_CHANNEL]
        u = values.copy()
        u[AXIAL_CHANNEL] = self._schedule.excitation(axial)
        u.append(axial)
        return np.array(u)


class _PhaseClock:
    """The phase clock s(t) and the output's integral, from the outputs applied (ticks).

    The ticks since the newest sample (and the one in force at it); none: the clock reads real
    time. `applied` is the newest command applied.
    """

    def __init__(self, schedule: FrequencySchedule, applied: FloatArray) -> None:
        self._schedule = schedule
        self.ref_hz = float(schedule.reference_frequencies_hz[0])
        self.applied = applied.copy()
        self.ticks: list[_Tick] = []
        self._rate_memo = (math.nan, math.nan)  # (axial command, its rate), `rate_at`

    def copy(self) -> '_PhaseClock':
        """Return an independent snapshot (ticks are immutable)."""
        other = object.__new__(_PhaseClock)
        other.__dict__.update(self.__dict__)
        other.applied = self.applied.copy()
        other.ticks = list(self.ticks)
        return other

    @property
    def rate(self) -> float:
        """Clock rate now [-]."""
        return self.ticks[-1].rate if self.ticks else self.rate_at(self.applied)

    def tick_at(self, t_s: float) -> _Tick | None:
        """Return the newest tick at or before `t_s` [s], or None."""
        ticks = self.ticks
        if ticks and t_s >= ticks[-1].time_s:  # the usual case: the newest tick
            return ticks[-1]
        index = bisect.bisect_right(ticks, t_s, key=_time_of)
        return ticks[index - 1] if index else None

    def rate_at(self, applied: FloatArray) -> float:
        """Clock rate ω₁(`applied`) / ω₁(0) [-].

        The newest answer is kept: a held command (a plateau, the rest after a move) asks for
        the same axial value at every output.
        """
        axial = float(applied[AXIAL_CHANNEL])
        if axial == self._rate_memo[0]:  # never for NaN: looked up, as before
            return self._rate_memo[1]
        rate = self._schedule.first_frequency_hz(axial) / self.ref_hz
        self._rate_memo = (axial, rate)
        return rate

    def clock_at(self, t_s: float) -> float:
        """Clock reading at `t_s` [s] (>= the newest sample's stamp, or before any tick)."""
        ticks = self.ticks
        if not ticks:
            return t_s  # nothing happened yet: clock and real time agree
        tick = ticks[-1]
        if t_s < tick.time_s:
            tick = ticks[max(0, bisect.bisect_right(ticks, t_s, key=_time_of) - 1)]
        return tick.clock_s + tick.rate * (t_s - tick.time_s)

    def time_at(self, clock_s: float) -> float:
        """Real time [s] at which the clock reads `clock_s` (inverse of `clock_at`)."""
        index = bisect.bisect_right(self.ticks, clock_s, key=_clock_of)
        tick = self.ticks[max(0, index - 1)]
        return tick.time_s + (clock_s - tick.clock_s) / tick.rate
