"""The fixed-shaper streaming filter: scatter form, handovers between shapers, explicit state.

Model
-----
The raw command x(t) is the piecewise-linear model of `flexlink_shaper.raw_command` (straight
lines between samples closer than ``max_interp_gap_s``, a step after a larger gap, the initial
``level`` before the first sample).

The k-th increment Δx_k = x_k - x_{k-1} is therefore a ramp over [t_k - w_k, t_k] (w_k the gap)
or a step at t_k. The filter is written in *scatter* form: each increment is spread into the
future with the shaper (A^(k), T^(k)) in force when sample k arrived,

    y(t) = Σ_k Σ_i A_i^(k) Δx_k ramp_k(t - T_i^(k))  (+ handovers, below).

The T_0 = 0 part of the newest ramp is already in the past when sample k arrives, so y(t) for
t >= t_k is causal. Impulse times are honoured exactly: a delayed ramp evaluated between its
knots is linear interpolation, i.e. a fractional delay, never a delay rounded to the sample grid.
Evaluated between samples (t_k < t < t_{k+1}), y(t) can only use samples up to t_k: the raw
command holds x_k there, and the ramp towards x_{k+1} enters when sample k+1 arrives. At the
sample stamps, and after the last one, y is exactly the scatter sum above; its integrals (the
velocity statements below) are those of that piecewise-linear model.

While one shaper is in force the scatter sum regroups into the gather form
y(t) = Σ_i A_i x(t - T_i), which is how it is evaluated: increments that share a shaper form an
*epoch* whose contribution is Σ_i A_i x(clip(t - T_i, t_lo, t_hi)) - x(t_lo), with [t_lo, t_hi]
the span of its samples. The cost per evaluation is O(impulses x channels x log(history)).

Shaper changes: the handover
----------------------------
Pure scatter keeps the command's integral only up to a constant: a velocity lag τ Δx stays for
every increment, τ = Σ A_i T_i its shaper's centroid. If the shaper changes from S_old to S_new
while the raw level is x_s, and the command later returns to 0, the shaped velocity ends with a
permanent error (τ_new - τ_old) x_s. The gather form y = Σ A_i x(t - T_i) with the shaper
swapped is no better: its output jumps at a swap during a ramp, and its velocity error is of
the same order (2-5 % of the final velocity in the tests' ZV 1.0 -> 1.6 Hz example).

The handover fixes this exactly while keeping the output continuous. At the change time t_s the
filter adds the zero-net-level correction

    c(t) = x_s [S_new * (S_new - S_old) * r_w](t - t_s),

with * convolution and r_w a unit ramp over [0, w] (w = ``handover_s``). It re-shapes the
current level: its integral is x_s (τ_old - τ_new), which cancels the lag difference, so the
shaped velocity again converges to the raw one (the lag is then τ_new times the final level,
zero when the command ends at 0). Derivation: ∫ (S * r)(t) dt -> t - τ_S - w/2 for any unit
shaper S, so the three terms give x_s [-(2 τ_new) + (τ_new + τ_old)] relative to the raw
ramp. Compared with the plain "-x_s through S_old, +x_s through S_new":

- the extra factor S_new keeps the correction free of vibration at the new design frequencies
  (the old shaper does not cancel them), and
- the ramp r_w makes c(0) = 0: with steps the output would jump by x_s A_0 (A_0 - A_0,old),
  e.g. by x_s / 4 when switching from bypass (identity [1] at [0]) to a ZV shaper.

``enabled = False`` and the type 'none' are the identity shaper, switched with the same
handover, so bypassing is bumpless too. The position (double integral) keeps a constant
offset after a change (7 cm after a 2 m/s move in the tests' example); the velocity does not.

State
-----
`FixedFilter` holds everything explicitly (history knots, epochs, handovers, offset); its
methods mutate it in place and validate before mutating, so a rejected sample leaves it
unchanged. ``state.copy()`` is an independent snapshot. `apply` is the lfilter-style functional
form: ``y, state_out = apply(stamps_s, samples, state_in)`` with ``state_in`` untouched.
Memory is bounded: knots older than every pending impulse, epochs whose impulses have all
passed and finished handovers are dropped (folded into a constant offset).
"""

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from flexlink_shaper.errors import SampleError
from flexlink_shaper.raw_command import (
    DEFAULT_MAX_INTERP_GAP_S,
    FloatArray,
    RawCommandState,
    checked_sample,
    checked_stamp,
    checked_time,
    interp_knots,
    interp_row,
    step_knot_time,
)
from flexlink_shaper.shapers import Shaper, convolve, merge_impulses
from flexlink_shaper.validation import finite_float

#: Handover amplitudes this small are exact cancellations (e.g. equal first impulses) [-].
_ZERO_AMPLITUDE = 1e-15
#: Initial knot capacity of a stream; it doubles as needed.
_INITIAL_CAPACITY = 256
#: Knots `FixedFilter._prune` steps over one by one before it searches for the first [-].
_PRUNE_STEPS = 4
#: The impulse sums' matrix products: ``np.dot`` is the BLAS product ``@`` calls, for a
#: third less of numpy's dispatch per call.
_dot = np.dot


@dataclass
class _Epoch:
    """Increments that arrived while one shaper was in force.

    Attributes
    ----------
    shaper : Shaper
        The shaper in force.
    t_lo_s : float
        Time of the last knot before the epoch's first increment [s] (-inf for the first).
    t_hi_s : float
        Time of the epoch's last sample [s]; inf while it is the open epoch.
    x_hi : ndarray, shape (c,)
        Raw level at ``t_hi_s`` (set when the epoch is closed).
    """

    shaper: Shaper
    t_lo_s: float
    t_hi_s: float
    x_hi: FloatArray

    def end_s(self, last_stamp_s: float) -> float:
        """Return the time after which the epoch's contribution is constant [s]."""
        return min(self.t_hi_s, last_stamp_s) + self.shaper.duration_s


@dataclass
class _Handover:
    """The correction x_s [S_new * (S_new - S_old) * r_w](t - t_s) of one shaper change.

    Attributes
    ----------
    stamp_s : float
        Change time t_s [s].
    level : ndarray, shape (c,)
        Raw level x_s at the change [unit of the command].
    amplitudes : ndarray, shape (n,)
        Signed impulse amplitudes of S_new * (S_new - S_old) [-], sum 0.
    times_s : ndarray, shape (n,)
        Their times [s], ascending.
    width_s : float
        Ramp width w [s], >= 0 (0: steps).
    """

    stamp_s: float
    level: FloatArray
    amplitudes: FloatArray
    times_s: FloatArray
    width_s: float

    @property
    def end_s(self) -> float:
        """Time after which the correction is zero [s]."""
        return self.stamp_s + float(self.times_s[-1]) + self.width_s

    def value(self, t_s: float) -> FloatArray:
        """Return the correction at `t_s` [unit of the command], shape (c,)."""
        lag_s = t_s - self.stamp_s - self.times_s
        if self.width_s > 0.0:
            ramp = np.clip(lag_s / self.width_s, 0.0, 1.0)
        else:
            ramp = (lag_s >= 0.0).astype(np.float64)
        result: FloatArray = self.level * float(self.amplitudes @ ramp)
        return result


def handover_impulses(old: Shaper, new: Shaper) -> tuple[FloatArray, FloatArray]:
    """Return the signed impulse train S_new * (S_new - S_old) of a handover.

    Parameters
    ----------
    old, new : Shaper
        The shaper before and after the change.

    Returns
    -------
    amplitudes : ndarray, shape (n,)
        Signed amplitudes [-], sum 0 (exact cancellations removed).
    times_s : ndarray, shape (n,)
        Times [s], ascending.
    """
    plus, minus = convolve([new, new]), convolve([new, old])
    amps, times = merge_impulses(np.concatenate([plus.amplitudes, -minus.amplitudes]),
                                 np.concatenate([plus.times_s, minus.times_s]))
    keep = np.abs(amps) > _ZERO_AMPLITUDE
    return amps[keep], times[keep]


class FixedFilter(RawCommandState):
    """Explicit state of the streaming scatter-form shaper (see the module docstring).

    Parameters
    ----------
    shaper : Shaper
        Shaper in force from the start; `Shaper.identity()` for a bypass.
    n_channels : int
        Number of channels per sample, >= 1 (6 for geometry_msgs/Accel).
    max_interp_gap_s : float, optional
        Largest sample gap interpolated linearly [s], >= 0; larger gaps are steps. Default
        `DEFAULT_MAX_INTERP_GAP_S`.
    level : array_like, shape (n_channels,), optional
        Raw level before the first sample [unit of the command], as if held forever with
        `shaper` in force; default zeros.

    Raises
    ------
    ShaperConfigError
        If `n_channels` < 1 or `max_interp_gap_s` is negative or not finite.
    SampleError
        If `level` has the wrong shape or is not finite.
    """

    def __init__(
        self,
        shaper: Shaper,
        n_channels: int,
        *,
        max_interp_gap_s: float = DEFAULT_MAX_INTERP_GAP_S,
        level: npt.ArrayLike | None = None,
    ) -> None:
        start = self._start_raw(n_channels, max_interp_gap_s, level)
        self._knot_t = np.empty(_INITIAL_CAPACITY)
        self._knot_x = np.empty((self._n_channels, _INITIAL_CAPACITY))
        self._k0 = 0  # live knots are [_k0, _k1)
        self._k1 = 0
        self._epochs = [_Epoch(shaper, -math.inf, math.inf, start.copy())]
        self._handovers: list[_Handover] = []
        # y(t) = _offset + Σ_epochs Σ_i A_i x(clip(t - T_i, t_lo, t_hi)) + Σ handovers. A new
        # epoch subtracts its start level x(t_lo) here and a finished one adds its end level;
        # the first epoch's start level is the initial level, held forever: offset 0.
        self._offset: FloatArray = np.zeros(self._n_channels)
        # rows [0, _split) and [_split, n_channels) summed as two filters would sum them (the
        # same matrix products, so the same rounding); None: one filter. Package-private: a
        # caller that shapes two signals on the same knots sets it (`ScheduledFilter`).
        self._split: int | None = None
        self._tail_end_s: float | None = None  # `tail_end_s`, once asked for
        # stamp of the newest sample pushed as changed (`_constant_at`); every sample is,
        # unless the caller says otherwise (`_push_valid`)
        self._run_start_s = math.inf
        self._refresh()

    # ------------------------------------------------------------------ properties
    @property
    def shaper(self) -> Shaper:
        """The shaper in force for new samples."""
        return self._epochs[-1].shaper

    @property
    def n_pending(self) -> int:
        """Number of stored records: history knots, closed epochs, unfinished handovers.

        Bounded (module docstring): about the longest live shaper's duration times the sample
        rate, plus one epoch and one handover per shaper change within that time.
        """
        return (self._k1 - self._k0) + len(self._epochs) - 1 + len(self._handovers)

    @property
    def tail_end_s(self) -> float:
        """Time after which the output is constant [s] (-inf if it has always been).

        After the input stops, a node keeps evaluating (at its output rate) until this time.
        Kept until the next sample or shaper change (what prunes records leaves it alone: they
        ended before the newest sample).
        """
        if self._tail_end_s is not None:
            return self._tail_end_s
        last_s = end_s = self._last_stamp_s
        for epoch in self._epochs:
            end_s = max(end_s, min(epoch.t_hi_s, last_s) + epoch.shaper.duration_s)
        for handover in self._handovers:
            end_s = max(end_s, handover.end_s)
        self._tail_end_s = end_s
        return end_s

    # ------------------------------------------------------------------ stream protocol
    # What `flexlink_shaper.shaping_stream.StreamingShaper` asks of every part; a fixed shaper's
    # answers are trivial: no clock to advance, no table, nothing to trim.
    schedule = None  #: a fixed shaper follows no frequency schedule
    n_clamped = 0  #: no table, so nothing is clamped
    n_trims = 0  #: its velocity is exact without a trim

    @property
    def frequencies_now_hz(self) -> FloatArray:
        """No schedule: empty."""
        return np.zeros(0)

    @property
    def velocity_trim(self) -> bool:
        """False: a fixed shaper's velocity is exact without a trim (setting it does nothing)."""
        return False

    @velocity_trim.setter
    def velocity_trim(self, value: bool) -> None:
        pass

    def commit(self, t_s: float, applied: npt.ArrayLike, own: npt.ArrayLike | None = None) -> None:
        """Note that `applied` is in force from `t_s` [s]: nothing changes for a fixed shaper."""

    def settled(self, t_s: float) -> bool:
        """Return True if the output is constant from `t_s` [s] on."""
        return t_s >= self.tail_end_s

    def velocity_lag(self, level: FloatArray) -> FloatArray:
        """Return the velocity the output lags the raw command by at rest at `level` [unit · s].

        A unit-sum shaper delays a slow move by its centroid τ = Σ A_i T_i, so once settled
        ∫ (raw - output) dt = τ (level - initial level); this is τ · `level`.
        """
        result: FloatArray = self.shaper.centroid_s * np.asarray(level, dtype=np.float64)
        return result

    # ------------------------------------------------------------------ operations
    def copy(self) -> 'FixedFilter':
        """Return an independent snapshot of the state."""
        other = object.__new__(FixedFilter)
        other.__dict__.update(self.__dict__)
        other._level = self._level.copy()
        other._knot_t = self._knot_t.copy()
        other._knot_x = self._knot_x.copy()
        other._epochs = [_Epoch(e.shaper, e.t_lo_s, e.t_hi_s, e.x_hi.copy())
                         for e in self._epochs]
        other._handovers = list(self._handovers)  # records are never mutated
        other._offset = self._offset.copy()
        other._refresh()
        return other

    def push(self, stamp_s: float, sample: npt.ArrayLike) -> None:
        """Add one raw sample; its increment is scattered with the shaper now in force.

        Parameters
        ----------
        stamp_s : float
            Sample time [s], finite, strictly later than `last_stamp_s`.
        sample : array_like, shape (n_channels,)
            Raw command [unit of the command], finite.

        Raises
        ------
        SampleError
            If the stamp is not finite or not later than the previous one, or the sample has
            the wrong shape or a non-finite value. The state is left unchanged.
        """
        stamp = checked_stamp(stamp_s, self._last_stamp_s)
        self._push_valid(stamp, self._checked_sample(sample, 'sample'))

    def _push_valid(self, stamp: float, x: FloatArray, max_gap_s: float | None = None,
                    changed: bool = True) -> None:
        """`push` a sample already validated: `stamp` > `last_stamp_s`, `x` finite (n_channels,).

        For callers in this package that checked both themselves (`ScheduledFilter`);
        `max_gap_s`, if given, is a valid `max_interp_gap_s` put in force first. `changed`
        False: `x` equals the level (``==`` on every channel), which `_constant_at` uses.
        """
        if max_gap_s is not None:
            self._max_gap_s = max_gap_s
        if changed:
            self._run_start_s = stamp
        self._tail_end_s = None
        if stamp - self._last_stamp_s > self._max_gap_s:
            hold_s = step_knot_time(stamp)
            if hold_s > self._last_stamp_s:  # else no float between: ramp and step coincide
                self._append_knot(hold_s, self._level)
        self._append_knot(stamp, x)
        self._last_stamp_s = stamp
        self._level = x
        self._prune(stamp)

    def evaluate(self, t_s: float) -> FloatArray:
        """Return the shaped output at `t_s` without changing the state.

        Parameters
        ----------
        t_s : float
            Evaluation time [s], >= `last_stamp_s` (earlier times may depend on history
            already dropped).

        Returns
        -------
        ndarray, shape (n_channels,)
            Shaped command [unit of the command].

        Raises
        ------
        SampleError
            If `t_s` is not finite or earlier than `last_stamp_s`.
        """
        return self._evaluate_valid(checked_time(t_s, self._last_stamp_s))

    def _evaluate_valid(self, t: float, first_rows: bool = False) -> FloatArray:
        """`evaluate` at a time already validated (finite, >= `last_stamp_s`).

        `first_rows`: only the rows before the split (shape (split,)), the same numbers as the
        full evaluation's (those rows are summed apart in either case).
        """
        taus = self._taus(t - self._all_times_s)
        split = self._split
        rows = split if first_rows and split is not None else self._n_channels
        k0, k1 = self._k0, self._k1
        if k1 > k0:
            raw = interp_knots(self._knot_t[k0:k1], self._knot_x[:rows, k0:k1], taus)
            amps = self._all_amplitudes
            offset = self._offset if rows == self._n_channels else self._offset[:rows]
            y: FloatArray = offset + (
                _dot(raw, amps) if split is None or rows == split
                else np.concatenate((_dot(raw[:split], amps), _dot(raw[split:], amps))))
        else:  # no sample yet: the raw command is the initial level everywhere
            y = (self._offset + self._level * float(np.sum(self._all_amplitudes)))[:rows]
        for handover in self._handovers:
            y = y + handover.value(t)[:rows]
        return y

    def _evaluate_groups_valid(self, t: float) -> tuple[FloatArray, float]:
        """Return `_evaluate_valid` (t) as its rows before the split and the row at it.

        For a split whose second group is one row (`ScheduledFilter`): the same numbers, without
        joining the groups into one array and taking them apart again.
        """
        split = self._split
        if split is None or split != self._n_channels - 1:  # never: the caller's split
            msg = f'rows split at {split!r} of {self._n_channels}, not before the last'
            raise AssertionError(msg)
        k0, k1 = self._k0, self._k1
        if self._handovers or k1 <= k0:
            both = self._evaluate_valid(t)
            return both[:split], float(both[split])
        raw = interp_knots(self._knot_t[k0:k1], self._knot_x[:, k0:k1],
                           self._taus(t - self._all_times_s))
        amps, offset = self._all_amplitudes, self._offset
        # a one-row matrix product and a dot product are the same sum (BLAS ddot)
        main: FloatArray = offset[:split] + _dot(raw[:split], amps)
        return main, float(offset[split]) + float(_dot(raw[split], amps))

    def _channel_valid(self, t: float, channel: int) -> float:
        """Return `_evaluate_valid` (t) [`channel`], the same double, evaluating that row only."""
        k0, k1 = self._k0, self._k1
        if self._handovers or k1 <= k0:
            return float(self._evaluate_valid(t)[channel])
        raw = interp_row(self._taus(t - self._all_times_s), self._knot_t[k0:k1],
                         self._knot_x[channel, k0:k1])
        return float(self._offset[channel]) + float(_dot(raw, self._all_amplitudes))

    def evaluate_many(self, times_s: npt.ArrayLike, channel: int) -> FloatArray:
        """Return one channel of `evaluate` at each of `times_s` [s] at once, shape (m,).

        Raises
        ------
        SampleError
            If a time is not finite or earlier than `last_stamp_s`.
        """
        t = np.asarray(times_s, dtype=np.float64).reshape(-1)
        if t.size and not (np.isfinite(t).all() and float(t.min()) >= self._last_stamp_s):
            msg = (f'times_s must be finite and >= the newest sample stamp '
                   f'({self._last_stamp_s!r} s), got {t.tolist()!r}')
            raise SampleError(msg)
        return self._evaluate_many_valid(t, (channel,), (bool(self._handovers),))[0]

    def _evaluate_many_valid(
        self, t: FloatArray, channels: tuple[int, ...], one_by_one: tuple[bool, ...]
    ) -> list[FloatArray]:
        """Return `evaluate_many` of several channels at times already validated.

        The times are finite and >= the newest stamp. A channel is evaluated one time at a
        time where `one_by_one` says so (a handover in play for it; `evaluate_many` asks
        whenever any is), all times at once otherwise.
        """
        any_slow = True in one_by_one
        k0, k1 = self._k0, self._k1
        if not any_slow and k1 > k0:  # the usual case: every channel at all times at once
            taus = self._taus(t[:, None] - self._all_times_s)
            knot_t, knot_x, amps = self._knot_t[k0:k1], self._knot_x, self._all_amplitudes
            return [self._offset[channel] + _dot(interp_row(taus, knot_t, knot_x[channel, k0:k1]),
                                                 amps) for channel in channels]
        rows = [self._evaluate_valid(float(x)) for x in t] if any_slow else []
        # the query times of every impulse (one row per time), shared by the channels
        # evaluated all at once; np.interp keeps their shape
        taus = (self._taus(t[:, None] - self._all_times_s)
                if k1 > k0 and (not any_slow or False in one_by_one) else t[:, None])
        knot_t = self._knot_t[k0:k1]
        results = []
        for channel, slow in zip(channels, one_by_one, strict=True):
            if slow:  # rare (a shaper change in play)
                results.append(np.array([row[channel] for row in rows]))
            elif k1 <= k0:  # no sample yet
                level = float(self._offset[channel] + self._level[channel]
                              * float(np.sum(self._all_amplitudes)))
                results.append(np.full(t.size, level))
            else:
                raw = interp_row(taus, knot_t, self._knot_x[channel, k0:k1])
                results.append(self._offset[channel] + _dot(raw, self._all_amplitudes))
        return results

    def change_shaper(
        self, shaper: Shaper, stamp_s: float, handover_s: float | None = None
    ) -> None:
        """Put `shaper` in force for new samples, with a bumpless, velocity-exact handover.

        Parameters
        ----------
        shaper : Shaper
            New shaper; `Shaper.identity()` to bypass.
        stamp_s : float
            Time of the change [s], >= `last_stamp_s`.
        handover_s : float, optional
            Ramp width w of the handover [s], >= 0; default the longer of the two shapers'
            durations (a gentle correction). 0 gives steps, which jump the output by
            x_s A_0,new (A_0,new - A_0,old).

        Raises
        ------
        SampleError
            If `stamp_s` is not finite or earlier than `last_stamp_s`, or `handover_s` < 0.
            The state is left unchanged.
        """
        stamp = finite_float('stamp_s', stamp_s, 's', SampleError)
        if stamp < self._last_stamp_s:
            msg = (f'stamp_s must be >= the newest sample stamp ({self._last_stamp_s!r} s), '
                   f'got {stamp_s!r}')
            raise SampleError(msg)
        old = self.shaper
        width_s = (max(old.duration_s, shaper.duration_s) if handover_s is None
                   else finite_float('handover_s', handover_s, 's', SampleError))
        if width_s < 0.0:
            msg = f'handover_s must be >= 0 [s], got {handover_s!r}'
            raise SampleError(msg)
        if shaper == old:
            return
        current = self._epochs[-1]
        if current.t_lo_s == self._last_stamp_s:
            # no increment arrived under the current shaper: its contribution is the constant
            # x(t_lo) = level, which the offset already cancels; drop it
            self._epochs.pop()
            self._offset = self._offset + self._level
        else:
            current.t_hi_s = self._last_stamp_s
            current.x_hi = self._level.copy()
        self._epochs.append(_Epoch(shaper, self._last_stamp_s, math.inf, self._level.copy()))
        self._offset = self._offset - self._level
        if np.any(self._level != 0.0):
            amps, times = handover_impulses(old, shaper)
            if amps.size:
                self._handovers.append(
                    _Handover(stamp, self._level.copy(), amps, times, width_s))
        self._refresh()

    # ------------------------------------------------------------------ internals
    def _checked_sample(self, sample: npt.ArrayLike, name: str) -> FloatArray:
        """Return `sample` as a finite float array of shape (n_channels,), or raise."""
        return checked_sample(sample, self._n_channels, name)

    def _append_knot(self, t_s: float, x: FloatArray) -> None:
        """Append a knot, compacting or growing the buffers when full (amortised O(1))."""
        if self._k1 == self._knot_t.size:
            live = self._k1 - self._k0
            capacity = self._knot_t.size * (2 if 2 * live > self._knot_t.size else 1)
            knot_t = np.empty(capacity)
            knot_x = np.empty((self._n_channels, capacity))
            knot_t[:live] = self._knot_t[self._k0:self._k1]
            knot_x[:, :live] = self._knot_x[:, self._k0:self._k1]
            self._knot_t, self._knot_x, self._k0, self._k1 = knot_t, knot_x, 0, live
        self._knot_t[self._k1] = t_s
        self._knot_x[:, self._k1] = x
        self._k1 += 1

    def _prune(self, now_s: float) -> None:
        """Drop what no evaluation at or after `now_s` can need any more."""
        changed = False
        if len(self._epochs) > 1:  # only closed epochs finish
            for epoch in [e for e in self._epochs[:-1] if now_s >= e.end_s(now_s)]:
                self._epochs.remove(epoch)
                self._offset = self._offset + epoch.x_hi  # its whole increment has passed
                changed = True
        if self._handovers:
            alive = [h for h in self._handovers if now_s < h.end_s]
            if len(alive) != len(self._handovers):
                self._handovers = alive
        # earliest query time any live impulse can still make at t >= now_s
        oldest_s = math.inf
        for t_lo_s, duration_s in self._spans:
            oldest_s = min(oldest_s, max(t_lo_s, now_s - duration_s))
        # the newest knot at or before it becomes the first (one knot or two per sample
        # usually: stepped over, else searched); never past the newest knot
        knot_t, k0, last = self._knot_t, self._k0, self._k1 - 1
        for _ in range(_PRUNE_STEPS):
            if k0 < last and knot_t[k0 + 1] <= oldest_s:
                k0 += 1
            else:
                break
        else:
            first = int(knot_t[k0:last + 1].searchsorted(oldest_s, side='right')) - 1
            k0 += min(max(first, 0), last - k0)
        self._k0 = k0
        if changed:
            self._refresh()

    def _constant_at(self, t: float) -> bool:
        """Return True if `_evaluate_valid` gives at `t` what it gives at any later time.

        Bit for bit, until the next sample pushed as changed or the next shaper change:
        with one epoch and no handover every impulse's query time t - T_i >= t - max T_i
        (rounding is monotone) lies at or after the newest changed sample, where the model
        is that sample (np.interp returns a knot's value there, or slope 0 times a distance
        plus it). Zeros of either sign there give the same output, since the offset, never
        -0.0, is added to every row.
        """
        return (t - self._t_max_s >= self._run_start_s and len(self._epochs) == 1
                and not self._handovers and self._k1 > self._k0)

    def _taus(self, lags_s: FloatArray) -> FloatArray:
        """Return each impulse's query time: `lags_s` (t - T_i) clipped to its epoch's span.

        A bound of -inf or inf clips nothing (max(x, -inf) and min(x, inf) are x, NaN
        included), so the usual single epoch from the start skips both.
        """
        if self._clip_lo:
            lags_s = np.maximum(lags_s, self._all_lo_s)
        if self._clip_hi:
            lags_s = np.minimum(lags_s, self._all_hi_s)
        return lags_s

    def _refresh(self) -> None:
        """Rebuild the concatenated impulse arrays of all live epochs (after epoch changes)."""
        self._tail_end_s = None
        self._spans = [(e.t_lo_s, e.shaper.duration_s) for e in self._epochs]
        self._clip_lo = any(e.t_lo_s > -math.inf for e in self._epochs)
        self._clip_hi = any(e.t_hi_s < math.inf for e in self._epochs)
        self._all_amplitudes = np.concatenate([e.shaper.amplitudes for e in self._epochs])
        self._all_times_s = np.concatenate([e.shaper.times_s for e in self._epochs])
        self._t_max_s = float(self._all_times_s.max())  # the latest impulse (`_constant_at`)
        self._all_lo_s = np.concatenate([np.full(e.shaper.amplitudes.size, e.t_lo_s)
                                         for e in self._epochs])
        self._all_hi_s = np.concatenate([np.full(e.shaper.amplitudes.size, e.t_hi_s)
                                         for e in self._epochs])


def apply(
    stamps_s: npt.ArrayLike, samples: npt.ArrayLike, state: FixedFilter
) -> tuple[FloatArray, FixedFilter]:
    """Stream samples through a copy of `state`, evaluating right after each (lfilter style).

    Parameters
    ----------
    stamps_s : array_like, shape (m,)
        Sample times [s], strictly ascending and later than ``state.last_stamp_s``.
    samples : array_like, shape (m, n_channels)
        Raw command [unit of the command].
    state : FixedFilter
        State before the first sample; not modified.

    Returns
    -------
    y : ndarray, shape (m, n_channels)
        Shaped command at each stamp [unit of the command].
    state_out : FixedFilter
        State after the last sample.

    Raises
    ------
    SampleError
        At the first invalid sample (see `FixedFilter.push`); `state` is untouched.
    """
    out = state.copy()
    stamps = np.asarray(stamps_s, dtype=np.float64).reshape(-1)
    values = np.asarray(samples, dtype=np.float64).reshape(stamps.size, -1)
    y = np.empty((stamps.size, out.n_channels))
    for k in range(stamps.size):
        out.push(float(stamps[k]), values[k])
        y[k] = out.evaluate(float(stamps[k]))
    return y, out

