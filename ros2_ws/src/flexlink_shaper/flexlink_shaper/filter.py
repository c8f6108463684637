"""Shaping a stream of timestamped vector samples: streaming filter and batch function.

Model
-----
The raw command x(t) (any number of channels) is defined by its samples (t_k, x_k):

- Between two samples closer than ``max_interp_gap_s`` it is the straight line between them.
- After a larger gap (or before the first sample) it holds the old value and steps to x_k at
  t_k: a controller that publishes only on change gets a staircase, not a ramp from a stale
  sample. The step is represented exactly by an extra knot (nextafter(t_k, -inf), x_{k-1}):
  no float lies between that knot and t_k.
- Before the first sample x(t) is the initial ``level`` (default 0).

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
`FilterState` holds everything explicitly (history knots, epochs, handovers, offset); its
methods mutate it in place and validate before mutating, so a rejected sample leaves it
unchanged. ``state.copy()`` is an independent snapshot. `apply` is the lfilter-style functional
form: ``y, state_out = apply(stamps_s, samples, state_in)`` with ``state_in`` untouched.
Memory is bounded: knots older than every pending impulse, epochs whose impulses have all
passed and finished handovers are dropped (folded into a constant offset).
"""

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt
from scipy.signal import oaconvolve

# np.interp's kernel: np.interp only converts its arguments and picks the real or the complex
# kernel, then calls this one with them, so for float64 arrays the result is the same bit for
# bit; the streaming evaluation calls it once per channel per sample, where the wrapper's
# checks cost more than the interpolation.
try:  # numpy >= 2
    from numpy._core.multiarray import interp as _interp_row
except ImportError:  # numpy 1.x (Ubuntu 24.04's 1.26)
    from numpy.core.multiarray import interp as _interp_row  # type: ignore[no-redef, unused-ignore]

from flexlink_shaper.errors import SampleError, ShaperConfigError
from flexlink_shaper.shapers import Shaper, convolve, merge_impulses
from flexlink_shaper.validation import finite_float

FloatArray = npt.NDArray[np.float64]

#: Default largest gap between samples that is still interpolated linearly [s].
DEFAULT_MAX_INTERP_GAP_S = 0.05
#: Handover amplitudes this small are exact cancellations (e.g. equal first impulses) [-].
_ZERO_AMPLITUDE = 1e-15
#: Initial knot capacity of a stream; it doubles as needed.
_INITIAL_CAPACITY = 256
#: Stamps whose gaps equal their mean within this relative amount form a uniform grid: float
#: stamps t = k dt of a 1 kHz stream over 1000 s jitter by 2e-10 dt.
UNIFORM_RTOL = 1e-9


def _interp(knot_t: FloatArray, knot_x: FloatArray, taus: FloatArray) -> FloatArray:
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
        out[channel] = _interp_row(taus, knot_t, knot_x[channel])
    return out


def _step_knot_time(stamp_s: float) -> float:
    """Return the time of the hold knot of a step at `stamp_s`: the float just below it [s]."""
    return math.nextafter(stamp_s, -math.inf)


def checked_sample(sample: npt.ArrayLike, n_channels: int, name: str) -> FloatArray:
    """Return `sample` as a finite float array of shape (n_channels,).

    Raises
    ------
    SampleError
        If `sample` is not numbers, has another shape or a non-finite value.
    """
    try:
        x = np.array(sample, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        msg = f'{name} must be numbers, got {sample!r}'
        raise SampleError(msg) from None
    if x.shape != (n_channels,):
        msg = f'{name} must have {n_channels} channels, got shape {np.shape(sample)}'
        raise SampleError(msg)
    if not np.isfinite(x).all():
        msg = f'{name} must be finite, got {x!r}'
        raise SampleError(msg)
    return x


def check_interp_gap(max_interp_gap_s: object) -> float:
    """Return `max_interp_gap_s` [s] as a float >= 0 (inf: never a step), or raise."""
    if max_interp_gap_s == math.inf:
        return math.inf
    gap = finite_float('max_interp_gap_s', max_interp_gap_s, 's', ShaperConfigError)
    if gap < 0.0:
        msg = f'max_interp_gap_s must be in [0.0, inf) [s], got {max_interp_gap_s!r}'
        raise ShaperConfigError(msg)
    return gap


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


class FilterState:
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
        if n_channels < 1:
            msg = f'n_channels must be >= 1, got {n_channels!r}'
            raise ShaperConfigError(msg)
        self._n_channels = int(n_channels)
        self._max_gap_s = check_interp_gap(max_interp_gap_s)
        start = self._checked_sample(np.zeros(n_channels) if level is None else level, 'level')
        self._level: FloatArray = start
        self._last_stamp_s = -math.inf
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
        self._refresh()

    # ------------------------------------------------------------------ properties
    @property
    def shaper(self) -> Shaper:
        """The shaper in force for new samples."""
        return self._epochs[-1].shaper

    @property
    def n_channels(self) -> int:
        """Number of channels per sample."""
        return self._n_channels

    @property
    def max_interp_gap_s(self) -> float:
        """Largest sample gap interpolated linearly [s]; larger gaps are steps."""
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
        """
        last_s = end_s = self._last_stamp_s
        for epoch in self._epochs:
            end_s = max(end_s, min(epoch.t_hi_s, last_s) + epoch.shaper.duration_s)
        for handover in self._handovers:
            end_s = max(end_s, handover.end_s)
        return end_s

    # ------------------------------------------------------------------ stream protocol
    # What `flexlink_shaper.stream.StreamingShaper` asks of every part; a fixed shaper's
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
    def copy(self) -> 'FilterState':
        """Return an independent snapshot of the state."""
        other = object.__new__(FilterState)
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
        stamp = finite_float('stamp_s', stamp_s, 's', SampleError)
        if not stamp > self._last_stamp_s:
            msg = (f'stamp_s must be later than the previous sample '
                   f'({self._last_stamp_s!r} s), got {stamp_s!r}')
            raise SampleError(msg)
        self._push_valid(stamp, self._checked_sample(sample, 'sample'))

    def _push_valid(self, stamp: float, x: FloatArray, max_gap_s: float | None = None) -> None:
        """`push` a sample already validated: `stamp` > `last_stamp_s`, `x` finite (n_channels,).

        For callers in this package that checked both themselves (`ScheduledFilter`);
        `max_gap_s`, if given, is a valid `max_interp_gap_s` put in force first.
        """
        if max_gap_s is not None:
            self._max_gap_s = max_gap_s
        if stamp - self._last_stamp_s > self._max_gap_s:
            hold_s = _step_knot_time(stamp)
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
        t = finite_float('t_s', t_s, 's', SampleError)
        if t < self._last_stamp_s:
            msg = f't_s must be >= the newest sample stamp ({self._last_stamp_s!r} s), got {t_s!r}'
            raise SampleError(msg)
        return self._evaluate_valid(t)

    def _evaluate_valid(self, t: float, first_rows: bool = False) -> FloatArray:
        """`evaluate` at a time already validated (finite, >= `last_stamp_s`).

        `first_rows`: only the rows before the split (shape (split,)), the same numbers as the
        full evaluation's (those rows are summed apart in either case).
        """
        taus = np.minimum(np.maximum(t - self._all_times_s, self._all_lo_s), self._all_hi_s)
        split = self._split
        rows = split if first_rows and split is not None else self._n_channels
        if self._k1 > self._k0:
            raw = _interp(self._knot_t[self._k0:self._k1],
                          self._knot_x[:rows, self._k0:self._k1], taus)
            amps = self._all_amplitudes
            offset = self._offset if rows == self._n_channels else self._offset[:rows]
            y: FloatArray = offset + (
                raw @ amps if split is None or rows == split
                else np.concatenate((raw[:split] @ amps, raw[split:] @ amps)))
        else:  # no sample yet: the raw command is the initial level everywhere
            y = (self._offset + self._level * float(np.sum(self._all_amplitudes)))[:rows]
        for handover in self._handovers:
            y = y + handover.value(t)[:rows]
        return y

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
        rows = ([self._evaluate_valid(float(x)) for x in t] if any(one_by_one) else [])
        k0, k1 = self._k0, self._k1
        # the query times of every impulse, shared by the channels evaluated all at once
        taus = (np.minimum(np.maximum(t[:, None] - self._all_times_s, self._all_lo_s),
                           self._all_hi_s) if k1 > k0 and not all(one_by_one) else t[:, None])
        flat = taus.ravel()
        results = []
        for channel, slow in zip(channels, one_by_one, strict=True):
            if slow:  # rare (a shaper change in play)
                results.append(np.array([row[channel] for row in rows]))
            elif k1 <= k0:  # no sample yet
                level = float(self._offset[channel] + self._level[channel]
                              * float(np.sum(self._all_amplitudes)))
                results.append(np.full(t.size, level))
            else:
                raw = _interp_row(flat, self._knot_t[k0:k1],
                                  self._knot_x[channel, k0:k1]).reshape(taus.shape)
                results.append(self._offset[channel] + raw @ self._all_amplitudes)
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
        for epoch in self._epochs:
            oldest_s = min(oldest_s, max(epoch.t_lo_s, now_s - epoch.shaper.duration_s))
        first = int(self._knot_t[self._k0:self._k1].searchsorted(oldest_s, side='right')) - 1
        self._k0 += min(max(first, 0), self._k1 - self._k0 - 1)
        if changed:
            self._refresh()

    def _refresh(self) -> None:
        """Rebuild the concatenated impulse arrays of all live epochs (after epoch changes)."""
        self._all_amplitudes = np.concatenate([e.shaper.amplitudes for e in self._epochs])
        self._all_times_s = np.concatenate([e.shaper.times_s for e in self._epochs])
        self._all_lo_s = np.concatenate([np.full(e.shaper.amplitudes.size, e.t_lo_s)
                                         for e in self._epochs])
        self._all_hi_s = np.concatenate([np.full(e.shaper.amplitudes.size, e.t_hi_s)
                                         for e in self._epochs])


def apply(
    stamps_s: npt.ArrayLike, samples: npt.ArrayLike, state: FilterState
) -> tuple[FloatArray, FilterState]:
    """Stream samples through a copy of `state`, evaluating right after each (lfilter style).

    Parameters
    ----------
    stamps_s : array_like, shape (m,)
        Sample times [s], strictly ascending and later than ``state.last_stamp_s``.
    samples : array_like, shape (m, n_channels)
        Raw command [unit of the command].
    state : FilterState
        State before the first sample; not modified.

    Returns
    -------
    y : ndarray, shape (m, n_channels)
        Shaped command at each stamp [unit of the command].
    state_out : FilterState
        State after the last sample.

    Raises
    ------
    SampleError
        At the first invalid sample (see `FilterState.push`); `state` is untouched.
    """
    out = state.copy()
    stamps = np.asarray(stamps_s, dtype=np.float64).reshape(-1)
    values = np.asarray(samples, dtype=np.float64).reshape(stamps.size, -1)
    y = np.empty((stamps.size, out.n_channels))
    for k in range(stamps.size):
        out.push(float(stamps[k]), values[k])
        y[k] = out.evaluate(float(stamps[k]))
    return y, out


def _checked_trajectory(
    stamps_s: npt.ArrayLike, samples: npt.ArrayLike, level: npt.ArrayLike | None
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Return stamps (m,), samples (m, c), the initial level (c,) and the gaps (m - 1,) [s].

    Raises
    ------
    SampleError
        If stamps are not finite or not strictly ascending, values are not finite, or shapes
        do not match.
    """
    stamps = np.asarray(stamps_s, dtype=np.float64).reshape(-1)
    values = np.asarray(samples, dtype=np.float64)
    values = values.reshape(values.shape[0], -1) if values.ndim else values.reshape(1, 1)
    if stamps.size == 0 or values.shape[0] != stamps.size:
        msg = f'samples must have one row per stamp, got {values.shape} for {stamps.size} stamps'
        raise SampleError(msg)
    if not (np.all(np.isfinite(stamps)) and np.all(np.isfinite(values))):
        msg = 'stamps_s and samples must be finite'
        raise SampleError(msg)
    gaps = np.diff(stamps)
    if np.any(gaps <= 0.0):
        k = int(np.argmax(gaps <= 0.0)) + 1
        msg = f'stamps_s must strictly ascend, got {stamps[k]!r} after {stamps[k - 1]!r} s'
        raise SampleError(msg)
    start = (np.zeros(values.shape[1]) if level is None
             else np.asarray(level, dtype=np.float64).reshape(-1))
    if start.shape != (values.shape[1],) or not np.all(np.isfinite(start)):
        msg = f'level must be {values.shape[1]} finite values, got {level!r}'
        raise SampleError(msg)
    return stamps, values, start, gaps


def _knots(
    stamps: FloatArray, values: FloatArray, start: FloatArray, gaps: FloatArray, gap_s: float
) -> tuple[FloatArray, FloatArray]:
    """Return the knots (times (k,), values (c, k)) of validated samples; see `raw_knots`."""
    hold_t = np.nextafter(stamps, -math.inf)
    previous_t = np.concatenate([[-math.inf], stamps[:-1]])
    is_step = np.concatenate([[True], gaps > gap_s]) & (hold_t > previous_t)
    previous_x = np.vstack([start, values[:-1]])
    # sample k's knot sits after the k samples and the hold knots of the steps up to k
    position = np.arange(stamps.size) + np.cumsum(is_step)
    knot_t = np.empty(stamps.size + int(np.sum(is_step)))
    knot_x = np.empty((values.shape[1], knot_t.size))
    knot_t[position] = stamps
    knot_x[:, position] = values.T
    knot_t[position[is_step] - 1] = hold_t[is_step]
    knot_x[:, position[is_step] - 1] = previous_x[is_step].T
    return knot_t, knot_x


def raw_knots(
    stamps_s: npt.ArrayLike,
    samples: npt.ArrayLike,
    *,
    max_interp_gap_s: float = DEFAULT_MAX_INTERP_GAP_S,
    level: npt.ArrayLike | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Return the knots of the raw command model for a whole sampled trajectory.

    Parameters
    ----------
    stamps_s : array_like, shape (m,)
        Sample times [s], finite, strictly ascending, m >= 1.
    samples : array_like, shape (m,) or (m, c)
        Raw command [unit of the command], finite.
    max_interp_gap_s : float, optional
        Largest gap interpolated linearly [s], >= 0; default `DEFAULT_MAX_INTERP_GAP_S`.
    level : array_like, shape (c,), optional
        Raw level before the first sample [unit]; default zeros.

    Returns
    -------
    knot_t : ndarray, shape (k,)
        Knot times [s], strictly ascending: every stamp, plus a hold knot just below each
        stamp that ends a gap (and below the first).
    knot_x : ndarray, shape (c, k)
        Knot values [unit of the command].

    Raises
    ------
    SampleError
        If stamps are not finite or not strictly ascending, values are not finite, or shapes
        do not match.
    ShaperConfigError
        If `max_interp_gap_s` is negative or not finite.
    """
    gap_s = check_interp_gap(max_interp_gap_s)
    return _knots(*_checked_trajectory(stamps_s, samples, level), gap_s)


def uniform_period_s(gaps_s: FloatArray, max_interp_gap_s: float) -> float | None:
    """Return the sample period if the stamps form a uniform grid of ramps, else None.

    Uniform means every gap equals the mean period within `UNIFORM_RTOL` (float noise of the
    stamps) and no gap is a step (period <= `max_interp_gap_s`).

    Parameters
    ----------
    gaps_s : ndarray, shape (m - 1,)
        Gaps between validated, ascending sample times [s].
    max_interp_gap_s : float
        Largest gap interpolated linearly [s].

    Returns
    -------
    float or None
        The period [s], or None (also for fewer than 3 samples).
    """
    if gaps_s.size < 2:
        return None
    period_s = float(np.mean(gaps_s))
    if period_s > max_interp_gap_s:
        return None
    low, high = float(np.min(gaps_s)), float(np.max(gaps_s))
    return period_s if high - low <= UNIFORM_RTOL * period_s else None


def fractional_delay_kernel(shaper: Shaper, period_s: float) -> FloatArray:
    """Return the FIR kernel of `shaper` on a uniform grid, with exact fractional delays.

    Impulse i at T_i = (m_i + φ_i) · period, 0 <= φ_i < 1, becomes the taps A_i (1 - φ_i) at
    m_i and A_i φ_i at m_i + 1: evaluating the linearly interpolated command at t_k - T_i,
    not a delay rounded to m_i or m_i + 1.

    Parameters
    ----------
    shaper : Shaper
        The shaper.
    period_s : float
        Sample period [s], > 0.

    Returns
    -------
    ndarray, shape (m_N + 2,)
        Kernel [-], sums to 1.
    """
    q = shaper.times_s / period_s
    m = np.floor(q).astype(np.int64)
    phi = q - m
    kernel = np.zeros(int(m[-1]) + 2)
    np.add.at(kernel, m, shaper.amplitudes * (1.0 - phi))
    np.add.at(kernel, m + 1, shaper.amplitudes * phi)
    return kernel


def _fir_batch(
    values: FloatArray, start: FloatArray, shaper: Shaper, period_s: float
) -> FloatArray:
    """Shape samples on a uniform grid of ramps by FFT convolution; returns shape (c, m)."""
    level_is_zero = not np.any(start)
    # zero before the first sample, so the convolution's zero padding is the level
    increments = values if level_is_zero else values - start
    kernel = fractional_delay_kernel(shaper, period_s)
    n = values.shape[0]
    y = oaconvolve(increments, kernel[:, None], axes=0)[:n]
    if not level_is_zero:
        y += start
    # The first sample is a step from the level: a query between the (virtual) previous stamp
    # and t_0 sees the level, where the kernel interpolated (1 - φ) of the way to x_0.
    q = shaper.times_s / period_s
    m = np.floor(q).astype(np.int64)
    phi = q - m
    for i in np.flatnonzero((phi > 0.0) & (m < n)):
        y[m[i]] -= shaper.amplitudes[i] * (1.0 - phi[i]) * increments[0]
    result: FloatArray = y.T
    return result


def shape_batch(
    stamps_s: npt.ArrayLike,
    samples: npt.ArrayLike,
    shaper: Shaper,
    *,
    max_interp_gap_s: float = DEFAULT_MAX_INTERP_GAP_S,
    level: npt.ArrayLike | None = None,
    times_s: npt.ArrayLike | None = None,
    method: Literal['auto', 'interp', 'fir'] = 'auto',
) -> FloatArray:
    """Shape a whole sampled trajectory with one shaper: y(t) = Σ_i A_i x(t - T_i).

    Same model as the streaming filter (module docstring) without shaper changes, and causal
    like it: at an evaluation time t only samples stamped <= t count (the raw command holds the
    newest of them).

    Two methods compute it:

    - ``'interp'``: Σ_i A_i np.interp(t - T_i) on the knots of the raw command, any stamps and
      evaluation times. Agrees with the streaming filter to rounding (1e-12).
    - ``'fir'``: on a uniform grid of ramps (`uniform_period_s`) the same sum is a convolution
      with `fractional_delay_kernel`, done by ``scipy.signal.oaconvolve``: as fast as an FFT
      convolution with delays rounded to the grid, but exact. It treats the stamps as the
      ideal grid, so it differs from ``'interp'`` by at most ``UNIFORM_RTOL`` times the
      per-sample increments, plus FFT rounding (about 1e-15 of the signal).

    ``'auto'`` picks ``'fir'`` when the grid is uniform and `times_s` is None.

    Parameters
    ----------
    stamps_s : array_like, shape (m,)
        Sample times [s], strictly ascending.
    samples : array_like, shape (m,) or (m, c)
        Raw command [unit of the command].
    shaper : Shaper
        The shaper.
    max_interp_gap_s : float, optional
        Largest gap interpolated linearly [s]; default `DEFAULT_MAX_INTERP_GAP_S`.
    level : array_like, shape (c,), optional
        Raw level before the first sample [unit]; default zeros.
    times_s : array_like, shape (p,), optional
        Evaluation times [s]; default `stamps_s`.
    method : {'auto', 'interp', 'fir'}, optional
        Computation method (see above); default ``'auto'``.

    Returns
    -------
    ndarray, shape (p,) or (p, c)
        Shaped command [unit of the command]; 1-D if `samples` is 1-D.

    Raises
    ------
    SampleError
        As `raw_knots`, if `times_s` is not finite, or ``method='fir'`` is asked for stamps
        that are not a uniform grid of ramps, or together with `times_s`.
    ShaperConfigError
        If `max_interp_gap_s` is negative or not finite.
    """
    gap_s = check_interp_gap(max_interp_gap_s)
    stamps, values, start, gaps = _checked_trajectory(stamps_s, samples, level)
    period_s = uniform_period_s(gaps, gap_s) if times_s is None else None
    if method == 'fir' and period_s is None:
        msg = ("method='fir' needs stamps on a uniform grid of ramps (gaps equal within "
               f'{UNIFORM_RTOL} relative and <= max_interp_gap_s) and no times_s')
        raise SampleError(msg)
    if period_s is not None and method != 'interp':
        y = _fir_batch(values, start, shaper, period_s)
    else:
        knot_t, knot_x = _knots(stamps, values, start, gaps, gap_s)
        if times_s is None:
            t_eval, known_s = stamps, stamps  # at a stamp, every query t - T_i <= t is known
        else:
            t_eval = np.asarray(times_s, dtype=np.float64).reshape(-1)
            if not np.all(np.isfinite(t_eval)):
                msg = 'times_s must be finite'
                raise SampleError(msg)
            # newest stamp <= t: the ramp towards a later sample is not known yet at t
            newest = np.searchsorted(stamps, t_eval, side='right') - 1
            known_s = np.where(newest >= 0, stamps[np.maximum(newest, 0)], -math.inf)
        y = np.zeros((knot_x.shape[0], t_eval.size))
        for amplitude, delay_s in zip(shaper.amplitudes, shaper.times_s, strict=True):
            y += amplitude * _interp(knot_t, knot_x, np.minimum(t_eval - delay_s, known_s))
    result: FloatArray = y[0] if np.ndim(samples) == 1 else y.T
    return result
