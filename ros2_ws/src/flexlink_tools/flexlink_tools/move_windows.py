"""Free-vibration windows after each move, cut from a command stream and a sampled signal (pure).

A move is a stretch of the shaped command (cmd_accel) away from rest, |a| > `rest_accel_mps2`.
It ends at the stamp of the first command back at rest: from there on the base does not
accelerate and the fork vibrates freely. That free vibration is the window
[end, end + `window_s`], cut short if the next move starts earlier. `MoveWindows` follows both
streams message by message (commands usually arrive ahead of the samples they explain: a
controller publishes before the physics runs) and hands out each window once a sample at or
after its end has arrived.

Every window comes out with the reason it cannot be used ('' if it can): a command or sample
that was not finite, messages the middleware reported lost, a gap in the samples, too few or
clipped samples, too little vibration, too short a rest. Nothing is identified from such a
window; the caller reports the reason.
"""

import bisect
import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]

#: Fewest samples a window needs (the identification needs 20 for one mode) [-].
MIN_WINDOW_SAMPLES = 20


@dataclass(frozen=True)
class WindowConfig:
    """How windows are cut and checked.

    Attributes
    ----------
    window_s : float
        Length of a window after the end of a move [s], > 0.
    min_window_s : float
        Shortest usable window (a move that follows sooner cuts it) [s], 0 < min <= window_s.
    rest_accel_mps2 : float
        Commands with |a| at or below this are at rest [m/s²], >= 0.
    max_gap_factor : float
        A sample interval longer than this many median intervals is a gap [-], > 1.
    clip_samples : int
        This many consecutive samples equal to the window's maximum or minimum are a clipped
        (saturated) signal [-], >= 2: sampled vibration never repeats its extreme exactly.
    min_peak_to_peak : float
        Less peak-to-peak than this is no free vibration [signal unit: m or m/s²], >= 0.
    """

    window_s: float = 8.0
    min_window_s: float = 3.0
    rest_accel_mps2: float = 1e-6
    max_gap_factor: float = 3.0
    clip_samples: int = 3
    min_peak_to_peak: float = 1e-5


@dataclass(frozen=True)
class Window:
    """One free-vibration window.

    Attributes
    ----------
    start_s, end_s : float
        The window [s]: end of the move, and end of the window.
    time_s, values : ndarray, shape (n,)
        Its finite samples: stamps [s] ascending, signal [m or m/s²].
    rejection : str
        Why the window cannot be used, '' if it can.
    """

    start_s: float
    end_s: float
    time_s: FloatArray
    values: FloatArray
    rejection: str


@dataclass
class _Open:
    start_s: float
    end_s: float
    faults: list[str] = field(default_factory=list)


class MoveWindows:
    """Streaming cutter of free-vibration windows; see the module docstring.

    Attributes
    ----------
    bad_inputs : int
        Commands and samples dropped: not finite, or stamped before the previous one [-].
    """

    def __init__(self, config: WindowConfig) -> None:
        self.config = config
        self.bad_inputs = 0
        self._moving = False
        self._move_faults: list[str] = []  # what went wrong during the move in progress
        self._last_command_s = -math.inf
        self._last_sample_s = -math.inf
        self._open: list[_Open] = []
        self._t: list[float] = []
        self._y: list[float] = []

    def add_command(self, stamp_s: float, accel_mps2: float) -> list[Window]:
        """Take one shaped command [s, m/s²]; return the windows it closes (too short ones)."""
        if not math.isfinite(stamp_s) or stamp_s < self._last_command_s:
            self.bad_inputs += 1
            return []
        self._last_command_s = stamp_s
        if not math.isfinite(accel_mps2):
            self.bad_inputs += 1
            self._fault(stamp_s, f'non-finite command {accel_mps2!r} m/s^2 at {stamp_s:.3f} s')
            return []
        if abs(accel_mps2) > self.config.rest_accel_mps2:
            if self._moving:
                return []
            self._moving = True
            return self._cut(stamp_s)
        if self._moving:
            self._moving = False
            self._open.append(_Open(stamp_s, stamp_s + self.config.window_s, self._move_faults))
            self._move_faults = []
        return []

    def add_sample(self, stamp_s: float, value: float) -> list[Window]:
        """Take one signal sample [s, m or m/s²]; return the windows it completes."""
        if not math.isfinite(stamp_s) or stamp_s <= self._last_sample_s:
            self.bad_inputs += 1
            return []
        self._last_sample_s = stamp_s
        if not math.isfinite(value):
            self.bad_inputs += 1
            self._fault(stamp_s, f'non-finite sample {value!r} at {stamp_s:.3f} s')
            return []
        self._t.append(stamp_s)
        self._y.append(value)
        done = [w for w in self._open if stamp_s >= w.end_s]
        self._open = [w for w in self._open if stamp_s < w.end_s]
        windows = [self._close(w) for w in done]
        keep_from = min([w.start_s for w in self._open],
                        default=stamp_s - self.config.window_s)
        if self._t[0] < keep_from - self.config.window_s:  # trim in blocks, not per sample
            cut = bisect.bisect_left(self._t, keep_from)
            del self._t[:cut], self._y[:cut]
        return windows

    def note_lost(self, count: int) -> None:
        """Take a count of messages the middleware reported lost: the open windows are tainted."""
        self._fault(None, f'{count} messages lost before they were read (middleware)')

    def _fault(self, stamp_s: float | None, reason: str) -> None:
        """Taint the windows that hold `stamp_s` (None: every open one) and a move in progress."""
        for w in self._open:
            if stamp_s is None or w.start_s <= stamp_s <= w.end_s:
                w.faults.append(reason)
        if self._moving or stamp_s is None:
            self._move_faults.append(reason)

    def _cut(self, move_start_s: float) -> list[Window]:
        """End the open windows where a move starts; close the ones left too short."""
        closed = []
        for w in list(self._open):
            if move_start_s >= w.end_s:
                continue
            w.end_s = move_start_s
            if w.end_s - w.start_s < self.config.min_window_s:
                w.faults.append(f'the next move started {w.end_s - w.start_s:.3f} s after the '
                                f'end of the last, less than min_window_s = '
                                f'{self.config.min_window_s} s of free vibration')
                self._open.remove(w)
                closed.append(self._close(w))
        return closed

    def _close(self, w: _Open) -> Window:
        t = np.asarray(self._t, dtype=np.float64)
        y = np.asarray(self._y, dtype=np.float64)
        inside = (t >= w.start_s) & (t <= w.end_s)
        t, y = t[inside], y[inside]
        if w.faults:
            more = len(w.faults) - 1
            reason = w.faults[0] + (f' (and {more} more faults)' if more else '')
        else:
            reason = check_samples(t, y, w.start_s, w.end_s, self.config)
        return Window(w.start_s, w.end_s, t, y, reason)


def check_samples(time_s: FloatArray, values: FloatArray, start_s: float, end_s: float,
                  config: WindowConfig) -> str:
    """Return why the samples of a window [start_s, end_s] are unusable, '' if they are usable.

    Checks, in this order: at least `MIN_WINDOW_SAMPLES`; no gap longer than
    `max_gap_factor` median intervals, the window's ends included; no run of `clip_samples`
    samples at the maximum or the minimum; a peak-to-peak of at least `min_peak_to_peak`.
    """
    n = time_s.size
    if n < MIN_WINDOW_SAMPLES:
        return (f'only {n} samples in the window {start_s:.3f} s to {end_s:.3f} s '
                f'(at least {MIN_WINDOW_SAMPLES}): no signal')
    steps = np.diff(np.concatenate(([start_s], time_s, [end_s])))
    period_s = float(np.median(np.diff(time_s)))
    worst = int(np.argmax(steps))
    if steps[worst] > config.max_gap_factor * period_s:
        at_s = start_s if worst == 0 else float(time_s[worst - 1])
        return (f'gap of {steps[worst]:.3f} s in the samples at {at_s:.3f} s (more than '
                f'max_gap_factor = {config.max_gap_factor} sample periods of {period_s:.4g} s)')
    for extreme, name in ((float(values.max()), 'maximum'), (float(values.min()), 'minimum')):
        run = _longest_run(values == extreme)
        if run >= config.clip_samples:
            return (f'clipped signal: {run} consecutive samples at the {name} {extreme:.6g} '
                    f'(clip_samples = {config.clip_samples})')
    p2p = float(np.ptp(values))
    if p2p < config.min_peak_to_peak:
        return (f'no free vibration: peak-to-peak {p2p:.3g} below min_peak_to_peak = '
                f'{config.min_peak_to_peak:g}')
    return ''


def _longest_run(mask: npt.NDArray[np.bool_]) -> int:
    """Return the length of the longest run of True in `mask`."""
    padded = np.concatenate(([0], mask.astype(np.int8), [0]))
    edges = np.flatnonzero(np.diff(padded))
    return int(np.max(edges[1::2] - edges[::2])) if edges.size else 0
