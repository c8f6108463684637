"""Axial acceleration profiles of a robot controller (pure: numpy only).

The command generator node publishes them and ``scripts/flexlink simulate`` integrates them, so
both use these functions. Time runs from the start of the motion; before it the command is 0.
"""

import enum
import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from flexlink_tools.errors import ToolConfigError

FloatArray = npt.NDArray[np.float64]


class ProfileKind(enum.Enum):
    """Shapes of the raw acceleration command; values are the CLI/parameter strings."""

    STEP = 'step'  # a jumps to A at t = 0 and holds (the paper's Fig. 6)
    RAMP_HOLD = 'ramp-hold'  # a ramps to A over ramp_s, then holds (the paper's Fig. 7)
    TRAPEZOID = 'trapezoid'  # ramp up over ramp_s, hold for hold_s, ramp down to 0


@dataclass(frozen=True)
class Profile:
    """An acceleration profile.

    Attributes
    ----------
    kind : ProfileKind
        Shape of the profile.
    accel_mps2 : float
        Plateau acceleration A [m/s²], finite (either sign).
    ramp_s : float
        Ramp duration [s], >= 0 (0 makes the ramps steps); unused by STEP.
    hold_s : float
        Plateau duration of TRAPEZOID [s], >= 0; unused otherwise.
    moves : int
        How many times TRAPEZOID repeats, >= 1 (1 for the other kinds, which do not end at
        rest); move k starts at k * `move_period_s`.
    move_period_s : float
        Time from the start of one move to the start of the next [s], >= the move's own
        duration 2 ramp_s + hold_s when `moves` > 1.

    Raises
    ------
    ToolConfigError
        If a value is not finite, a duration is negative, or the moves overlap.
    """

    kind: ProfileKind
    accel_mps2: float
    ramp_s: float = 1.0
    hold_s: float = 1.0
    moves: int = 1
    move_period_s: float = 0.0

    def __post_init__(self) -> None:
        if not math.isfinite(self.accel_mps2):
            msg = f'accel_mps2 must be finite [m/s^2], got {self.accel_mps2!r}'
            raise ToolConfigError(msg)
        for name in ('ramp_s', 'hold_s'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                msg = f'{name} must be finite and >= 0 [s], got {value!r}'
                raise ToolConfigError(msg)
        if self.moves < 1 or (self.moves > 1 and self.kind is not ProfileKind.TRAPEZOID):
            msg = (f'moves must be 1, or > 1 for the {ProfileKind.TRAPEZOID.value!r} profile '
                   f'(the only one that ends at rest), got {self.moves!r} for {self.kind.value!r}')
            raise ToolConfigError(msg)
        one_move_s = 2.0 * self.ramp_s + self.hold_s
        if self.moves > 1 and not (math.isfinite(self.move_period_s)
                                   and self.move_period_s >= one_move_s):
            msg = (f'move_period_s must be >= one move (2 ramp_s + hold_s = {one_move_s:g} s) '
                   f'with moves > 1 [s], got {self.move_period_s!r}')
            raise ToolConfigError(msg)

    @property
    def end_s(self) -> float:
        """Time after which the command no longer changes [s]."""
        if self.kind is ProfileKind.STEP:
            return 0.0
        if self.kind is ProfileKind.RAMP_HOLD:
            return self.ramp_s
        return (self.moves - 1) * self.move_period_s + 2.0 * self.ramp_s + self.hold_s

    @property
    def final_accel_mps2(self) -> float:
        """Acceleration held after `end_s` [m/s²]."""
        return 0.0 if self.kind is ProfileKind.TRAPEZOID else self.accel_mps2

    def accel_at(self, t_s: npt.ArrayLike) -> FloatArray:
        """Acceleration at times `t_s` [s] (any shape) [m/s²]; 0 before t = 0."""
        t = np.asarray(t_s, dtype=float)
        if self.moves > 1:  # time since the start of the move in progress (or the last one)
            k = np.clip(np.floor(t / self.move_period_s), 0, self.moves - 1)
            t = t - k * self.move_period_s
        if self.kind is ProfileKind.STEP:
            return np.where(t >= 0.0, self.accel_mps2, 0.0)
        # Piecewise-linear through knots: ramps of zero length become steps at the knot.
        up = self.ramp_s
        if self.kind is ProfileKind.RAMP_HOLD:
            knots_t, knots_a = [0.0, up], [0.0, self.accel_mps2]
        else:
            down = up + self.hold_s
            knots_t = [0.0, up, down, down + up]
            knots_a = [0.0, self.accel_mps2, self.accel_mps2, 0.0]
        if up == 0.0:
            # np.interp cannot take a vertical segment: evaluate the step explicitly.
            level = np.where(t >= 0.0, self.accel_mps2, 0.0)
            if self.kind is ProfileKind.TRAPEZOID:
                level = np.where(t >= self.hold_s, 0.0, level)
            return level
        return np.asarray(np.interp(t, knots_t, knots_a, left=0.0, right=knots_a[-1]), dtype=float)
