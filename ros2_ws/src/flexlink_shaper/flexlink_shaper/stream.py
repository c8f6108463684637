"""The node's shaper: a fixed `FilterState` or a frequency-scheduled `ScheduledFilter`.

`ShapingStream` holds one or, while a change plays out, several parts and keeps the output
continuous across live changes (see its docstring); shaper_node runs one.
"""

import math

import numpy as np
import numpy.typing as npt

from flexlink_shaper.errors import SampleError
from flexlink_shaper.filter import DEFAULT_MAX_INTERP_GAP_S, FilterState
from flexlink_shaper.schedule import FrequencySchedule
from flexlink_shaper.scheduled import AXIAL_CHANNEL, ScheduledFilter
from flexlink_shaper.shapers import Shaper
from flexlink_shaper.validation import finite_float

FloatArray = npt.NDArray[np.float64]

Part = FilterState | ScheduledFilter


def _settled(part: Part, t_s: float) -> bool:
    """Return True if `part`'s output is constant from `t_s` [s] on."""
    return part.settled(t_s) if isinstance(part, ScheduledFilter) else t_s >= part.tail_end_s


class ShapingStream:
    """The node's shaper: a fixed `FilterState` or a `ScheduledFilter`, changed live.

    Changes keep the output continuous and the final value exact:

    - fixed -> fixed: `FilterState.change_shaper` (bumpless and velocity-exact handover);
    - scheduled -> scheduled with the same schedule: the same handover, on the clock;
    - anything else (schedule switched on or off, a new table): the current part stops taking
      samples and plays out its impulses, which settle at the raw level x_s of the change; a new
      part starts at x_s, as if held forever, and takes the new samples. The output is their
      sum minus x_s. The velocity then keeps the difference of the two parts' lags on x_s
      (none when the change comes at rest, x_s = 0, e.g. between moves).

    Parameters
    ----------
    shaper : Shaper
        Shaper in force from the start (clock seconds if `schedule` is given).
    n_channels : int
        Channels per sample, >= 1.
    schedule : FrequencySchedule, optional
        Schedule the shaper follows; None for a fixed shaper.
    max_interp_gap_s : float, optional
        Largest sample gap interpolated linearly [s]; default `DEFAULT_MAX_INTERP_GAP_S`.
    velocity_trim : bool, optional
        `ScheduledFilter`'s velocity trim for scheduled parts; default True.

    Raises
    ------
    ShaperConfigError
        If `n_channels` < 1 or `max_interp_gap_s` is invalid.
    """

    def __init__(
        self,
        shaper: Shaper,
        n_channels: int,
        *,
        schedule: FrequencySchedule | None = None,
        max_interp_gap_s: float = DEFAULT_MAX_INTERP_GAP_S,
        velocity_trim: bool = True,
    ) -> None:
        self._velocity_trim = velocity_trim
        self._parts: list[Part] = [self._part(shaper, schedule, n_channels, max_interp_gap_s,
                                              None)]
        self._levels: list[FloatArray] = []  # x_s of each superposed change, oldest first
        self._last_stamp_s = -math.inf
        self._clamped_before = 0  # clamped counts of parts already dropped
        self._trims_before = 0  # and their trim counts
        self._clamped_outputs = 0  # outputs outside the table of the schedule in play

    def _part(self, shaper: Shaper, schedule: FrequencySchedule | None, n_channels: int,
              gap_s: float, level: FloatArray | None) -> Part:
        if schedule is None:
            return FilterState(shaper, n_channels, max_interp_gap_s=gap_s, level=level)
        return ScheduledFilter(shaper, schedule, n_channels, max_interp_gap_s=gap_s, level=level,
                               velocity_trim=self._velocity_trim)

    @property
    def velocity_trim(self) -> bool:
        """Scheduled parts keep the velocity exact (`ScheduledFilter`); live."""
        return self._velocity_trim

    @velocity_trim.setter
    def velocity_trim(self, value: bool) -> None:
        self._velocity_trim = bool(value)
        for part in self._parts:
            if isinstance(part, ScheduledFilter):
                part.velocity_trim = self._velocity_trim

    @property
    def scheduled(self) -> bool:
        """True if new samples are shaped on a schedule."""
        return isinstance(self._parts[-1], ScheduledFilter)

    @property
    def shaper(self) -> Shaper:
        """The shaper in force for new samples, times in real seconds (at the current rate)."""
        return self._parts[-1].shaper

    @property
    def frequencies_now_hz(self) -> FloatArray:
        """Scheduled: the frequencies at the command applied now [Hz]; fixed: empty."""
        newest = self._parts[-1]
        return newest.frequencies_now_hz if isinstance(newest, ScheduledFilter) else np.zeros(0)

    @property
    def n_clamped(self) -> int:
        """Samples and outputs whose axial value lay outside the schedule's table."""
        samples = sum(p.n_clamped for p in self._parts if isinstance(p, ScheduledFilter))
        return self._clamped_before + self._clamped_outputs + samples

    @property
    def n_trims(self) -> int:
        """Velocity trims started (`ScheduledFilter`)."""
        return self._trims_before + sum(p.n_trims for p in self._parts
                                        if isinstance(p, ScheduledFilter))

    @property
    def last_stamp_s(self) -> float:
        """Stamp of the newest sample [s]; -inf before the first."""
        return self._last_stamp_s

    @property
    def tail_end_s(self) -> float:
        """Time after which the output is constant [s] (an estimate while scheduled)."""
        return max([self._last_stamp_s, *(p.tail_end_s for p in self._parts)])

    @property
    def max_interp_gap_s(self) -> float:
        """Largest sample gap interpolated linearly [s]."""
        return self._parts[-1].max_interp_gap_s

    @max_interp_gap_s.setter
    def max_interp_gap_s(self, value: float) -> None:
        for part in self._parts:
            part.max_interp_gap_s = value

    def push(self, stamp_s: float, sample: npt.ArrayLike) -> None:
        """Add one raw sample to the newest part; see `FilterState.push`.

        Raises
        ------
        SampleError
            If the stamp is not later than the previous sample's, or the sample is invalid;
            nothing changes then.
        """
        stamp = finite_float('stamp_s', stamp_s, 's', SampleError)
        if not stamp > self._last_stamp_s:
            msg = (f'stamp_s must be later than the previous sample '
                   f'({self._last_stamp_s!r} s), got {stamp_s!r}')
            raise SampleError(msg)
        self._parts[-1].push(stamp, sample)
        self._last_stamp_s = stamp

    def output(self, t_s: float) -> FloatArray:
        """Return the shaped output at `t_s` [s], the value applied from then on.

        Raises
        ------
        SampleError
            If `t_s` is not finite or earlier than `last_stamp_s`.
        """
        if len(self._parts) == 1:  # the usual case, without the superposition's lists
            part = self._parts[0]
            own = part.evaluate(t_s)
            y = own + 0.0  # a new array, as the sum below makes it
            if isinstance(part, ScheduledFilter):
                part.commit(t_s, y, own)
                self._clamped_outputs += not part.schedule.contains(float(y[AXIAL_CHANNEL]))
            return y
        owns = [part.evaluate(max(t_s, part.last_stamp_s)) for part in self._parts[:-1]]
        owns.append(self._parts[-1].evaluate(t_s))
        y = owns[-1] + sum((own - level for own, level in zip(owns, self._levels, strict=False)),
                           np.zeros(owns[-1].size))
        scheduled = [p for p in self._parts if isinstance(p, ScheduledFilter)]
        for part, own in zip(self._parts, owns, strict=True):
            if isinstance(part, ScheduledFilter):
                part.commit(t_s, y, own)
        if scheduled:  # an output is counted once, on the newest schedule in play
            axial = float(y[AXIAL_CHANNEL])
            self._clamped_outputs += not scheduled[-1].schedule.contains(axial)
        # a part that has played out holds its change level: it and the level cancel
        while len(self._parts) > 1 and _settled(self._parts[0], t_s):
            dropped = self._parts.pop(0)
            self._levels.pop(0)
            if isinstance(dropped, ScheduledFilter):
                self._clamped_before += dropped.n_clamped
                self._trims_before += dropped.n_trims
        return y

    def change(self, shaper: Shaper, schedule: FrequencySchedule | None, stamp_s: float) -> None:
        """Put `shaper` (on `schedule`, or fixed if None) in force for new samples.

        Parameters
        ----------
        shaper : Shaper
            The new design (clock seconds if scheduled).
        schedule : FrequencySchedule or None
            The schedule it follows.
        stamp_s : float
            Time of the change [s], >= `last_stamp_s`.

        Raises
        ------
        SampleError
            If `stamp_s` is not finite or earlier than `last_stamp_s`.
        """
        newest = self._parts[-1]
        if schedule is None and isinstance(newest, FilterState):
            newest.change_shaper(shaper, stamp_s)
            return
        if isinstance(newest, ScheduledFilter) and schedule == newest.schedule:
            newest.change_shaper(shaper, stamp_s)
            return
        finite_float('stamp_s', stamp_s, 's', SampleError)
        level = newest.level
        self._parts.append(self._part(shaper, schedule, newest.n_channels,
                                      newest.max_interp_gap_s, level))
        self._levels.append(level)
