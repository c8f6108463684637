"""The split correction: the velocity the scheduled filter's excitation split gains, given back.

`flexlink_shaper.scheduled_filter` splits the axial channel into equal parts of the excitation
e(a), which grows faster than a, so the shaped command lies above the linearly split one whenever
it moves: its *surplus* S(t) (the linearly split command is the same shaper on the same clock
applied to a itself). Integrated, the surplus is velocity the fork gains and the raw command
does not have. `SplitCorrection` gives it back while the move runs (module docstring of
`flexlink_shaper.scheduled_filter`, "What holds", has the numbers); what it leaves goes to the
settle trim, a stage of its own (`flexlink_shaper.velocity_trim`).

`SplitCorrection` subtracts a correction rate c(t) from the command, shaped on the clock like
every increment (so it rings no more than they do). It aims at the surplus already made plus
the surplus still to come if no sample changed again, R(t) = ∫ S_hold dt over the rest of the
shaper's span (`HOLD_POINTS` evaluations of the filters ahead): c = d/dt (∫S + R). Once the raw
command stops changing, ∫S + R no longer changes, so c returns to zero by the raw command's end
and its shaped form by the move's last impulse: no tail after the move. The target ∫S + R is
therefore set only at outputs after a sample that changed (at others the look-ahead's rounding
would only add jitter), and c is bounded (`RATE_LIMIT`). Correcting the surplus as it comes
(c = S) instead left a shaper duration of tail whose sag moved the tip: Fig. 7 residual 0.37 %
against 0.11 % (mode-1 ZV).

Why it lives inside the scheduled filter, not in a stage after it: the surplus is the
difference of two row groups of the filter's own state (the excitation-split axial channel and
the same channel split linearly, on the same knots), the surplus still to come is that filter
evaluated ahead of its newest sample, and the correction enters in the excitation domain,
``e(a - c) - e(a)``, before the axial command is mapped back to an acceleration: a stage that
sees only the filter's output (an acceleration) has none of the three.
"""

import math
from typing import NamedTuple, Protocol

import numpy as np
import numpy.typing as npt

from flexlink_shaper.fixed_filter import FixedFilter
from flexlink_shaper.frequency_schedule import FrequencySchedule
from flexlink_shaper.shapers import Shaper

FloatArray = npt.NDArray[np.float64]

#: A surplus or correction below this fraction of the command is float rounding [-].
ROUNDING = 1e-12
#: Evaluations of the filters ahead for the surplus still to come [-]: the trapezoid rule's
#: error only shifts correction from the move to the settle trim (the totals stay exact).
HOLD_POINTS = 8
#: The correction rate is held within this factor of the larger of the surplus now and the
#: surplus to come spread over a span [-]: a sparse step would otherwise ask for all of it in
#: one output period.
RATE_LIMIT = 2.0


class _Books(NamedTuple):
    """The correction's accounts after an output (all axial, real time)."""

    surplus_area: float = 0.0  # ∫ S dt of the outputs so far [m/s]
    delivered: float = 0.0  # ∫ c dt of the correction so far [m/s]
    surplus: float = 0.0  # S of the newest output, held until the next [m/s²]
    rate: float = 0.0  # c of the newest output, held likewise [m/s²]
    target: float = 0.0  # what ∫ c dt aims at: ∫ S dt + the surplus to come [m/s]
    limit: float = 0.0  # bound of |c| [m/s²]
    stale: bool = False  # a sample changed since the target was set


#: The books of a correction at rest (nothing owed, nothing under way).
_FRESH = _Books()

class SplitOutput(NamedTuple):
    """One output as `SplitCorrection.commit` accounts for it.

    Attributes
    ----------
    t_s, clock_s : float
        The output's time and clock time [s].
    period_s : float
        The interval since the previous output [s] (0 for the first).
    surplus : float
        The split's surplus in this output [m/s²].
    accel : float
        The uncorrected axial command [m/s²] (where the correction maps to excitation).
    provisional : bool
        The output is later than the newest sample: logged, so that `rewind` can undo it.
    """

    t_s: float
    clock_s: float
    period_s: float
    surplus: float
    accel: float
    provisional: bool


class SurplusAhead(Protocol):
    """What knows the surplus still to come (the scheduled filter evaluated ahead)."""

    def surplus_to_come(self, clock_s: float, surplus: float) -> tuple[float, float]:
        """Return the surplus to come if no sample changed [m/s] and its span [s] (real time)."""


class SplitCorrection:
    """Correction of the excitation split's surplus, shaped on the phase clock.

    Its filter holds the correction in the excitation domain, ``e(a - c) - e(a)`` at the
    command a, so that its halves are equal parts of what rings like every increment's. Its
    samples are the outputs (clock seconds, held between them); those of outputs superseded by
    a late sample are rewound (`rewind`).

    Parameters
    ----------
    shaper : Shaper
        The scheduled filter's design (clock seconds).
    schedule : FrequencySchedule
        Its schedule (the excitation transform).
    """

    def __init__(self, shaper: Shaper, schedule: FrequencySchedule) -> None:
        self._schedule = schedule
        self._filter = FixedFilter(shaper, 1, max_interp_gap_s=0.0)
        self._books = _FRESH
        # the state before the first provisional output (later than the newest sample, so a
        # late sample may supersede it) and every one since: (time [s], clock time of a push
        # or None, value pushed, books after)
        self._base: tuple[FixedFilter, _Books] | None = None
        self._log: list[tuple[float, float | None, float, _Books]] = []

    # ------------------------------------------------------------------ state
    @property
    def tail_end_s(self) -> float:
        """Clock time from which the correction is constant [s]."""
        return self._filter.tail_end_s

    @property
    def n_pending(self) -> int:
        """Stored records: the filter's and the log's."""
        return self._filter.n_pending + len(self._log)

    @property
    def idle(self) -> bool:
        """True if nothing is owed or under way and the correction is zero.

        A `commit` then changes nothing unless its output is provisional or has a surplus
        with the correction enabled: the books stay fresh and nothing is pushed.
        """
        return self._books is _FRESH and self._filter._level[0] == 0.0

    def value(self, clock_s: float) -> float:
        """Return the correction at `clock_s` [-] (excitation domain)."""
        if clock_s >= self._filter.tail_end_s:  # at rest: skip the sum
            return float(self._filter._level[0])
        # finite (the scheduled filter checked it) and no earlier than the newest sample
        return self._filter._channel_valid(max(clock_s, self._filter._last_stamp_s), 0)

    def settled(self, clock_s: float) -> bool:
        """Return True if the correction is zero from `clock_s` [s] on."""
        return self._filter._level[0] == 0.0 and clock_s >= self._filter.tail_end_s

    def copy(self) -> 'SplitCorrection':
        """Return an independent snapshot (books and log entries are immutable)."""
        other = object.__new__(SplitCorrection)
        other.__dict__.update(self.__dict__)
        other._filter = self._filter.copy()
        other._log = list(self._log)
        return other

    # ------------------------------------------------------------------ operations
    def note_sample(self, stamp_s: float, changed: bool) -> None:
        """Take a raw sample at `stamp_s` [s]: rewind superseded outputs, mark a change."""
        if self._log or self._base is not None:  # else nothing to rewind
            self.rewind(stamp_s)
        if changed and not self._books.stale:  # already stale: the same books
            b = self._books
            self._books = _Books(b.surplus_area, b.delivered, b.surplus, b.rate, b.target,
                                 b.limit, stale=True)

    def rewind(self, stamp_s: float) -> None:
        """Drop what the outputs at or after `stamp_s` [s] did (a late sample supersedes them)."""
        if self._log and self._log[-1][0] >= stamp_s and self._base is not None:
            state, books = self._base[0].copy(), self._base[1]  # copies may share the base
            for t_s, clock_s, value, after in self._log:
                if t_s >= stamp_s:
                    break
                if clock_s is not None:
                    state.push(clock_s, [value])
                books = after
            self._filter, self._books = state, books
        self._base, self._log = None, []

    def change_shaper(self, shaper: Shaper, clock_s: float) -> None:
        """Put `shaper` in force at `clock_s` [s] (`FixedFilter.change_shaper`)."""
        self._filter.change_shaper(shaper, max(clock_s, self._filter.last_stamp_s))

    def commit(self, output: SplitOutput, ahead: SurplusAhead, *, enabled: bool) -> bool:
        """Account for `output` and set the correction from it on.

        Parameters
        ----------
        output : SplitOutput
            The output, its surplus and the command it corrects.
        ahead : SurplusAhead
            Asked for the surplus still to come only when a sample changed since the target
            was last set (at ``output.clock_s``, from ``output.surplus``).
        enabled : bool
            False: no correction (it returns to zero) and fresh books when switched on again.

        Returns
        -------
        bool
            True if the correction changed here (its impulses then play out).
        """
        t_s, clock_s, period_s = output.t_s, output.clock_s, output.period_s
        surplus, accel, provisional = output.surplus, output.accel, output.provisional
        books = self._books
        if (not provisional and (not enabled or (books is _FRESH and not surplus))
                and self._filter._level[0] == 0.0):
            # what the rest does then: fresh books, nothing pushed (0 is the level), no log
            self._books = _FRESH
            return False
        if provisional and self._base is None:
            self._base = (self._filter.copy(), books)
        rate = 0.0
        if not enabled or (books is _FRESH and not surplus):
            after = _FRESH  # off, or at rest: nothing to account
        else:
            area = books.surplus_area + books.surplus * period_s
            delivered = books.delivered + books.rate * period_s
            target, limit, stale = books.target, books.limit, books.stale
            if period_s > 0.0:
                if stale:
                    to_come, span_s = ahead.surplus_to_come(clock_s, surplus)
                    target, stale = area + to_come, False
                    limit = RATE_LIMIT * max(abs(surplus), abs(to_come) / span_s)
                rate = (target - delivered) / period_s
                rate = max(-limit, min(limit, rate))
                if abs(rate) <= ROUNDING * max(1.0, abs(accel)):
                    rate = 0.0
            # settled: fresh books, no float drift
            after = (_Books(area, delivered, surplus, rate, target, limit, stale)
                     if surplus or rate or stale else _FRESH)
        value = 0.0
        if rate:
            value = self._schedule.excitation(accel - rate) - self._schedule.excitation(accel)
        pushed = clock_s > self._filter._last_stamp_s and value != self._filter._level[0]
        if pushed and math.isfinite(value):  # valid: no checks again
            self._filter._push_valid(clock_s, np.array([value]))
        elif pushed:
            self._filter.push(clock_s, [value])  # raises the SampleError that names it
        if provisional:
            self._log.append((t_s, clock_s if pushed else None, value, after))
        self._books = after
        return pushed

