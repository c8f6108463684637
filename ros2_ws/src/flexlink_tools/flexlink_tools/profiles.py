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

    def _segments(self) -> tuple[list[tuple[float, float, float, float]], float]:
        """Return one move's linear pieces and the acceleration held after the last one.

        Pieces are (t_start, t_end, a_start, a_end) [s, m/s²]; a zero-length ramp is a jump
        between pieces.
        """
        a, up = self.accel_mps2, self.ramp_s
        if self.kind is ProfileKind.STEP or (self.kind is ProfileKind.RAMP_HOLD and up == 0.0):
            return [], a
        if self.kind is ProfileKind.RAMP_HOLD:
            return [(0.0, up, 0.0, a)], a
        pieces = [(up, up + self.hold_s, a, a)]
        if up > 0.0:
            pieces = [(0.0, up, 0.0, a), *pieces, (up + self.hold_s, 2 * up + self.hold_s, a, 0.0)]
        else:
            pieces = [(0.0, self.hold_s, a, a)]
        return pieces, 0.0

    def motion_at(self, t_s: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Velocity [m/s] and position [m] at times `t_s` [s]: `accel_at` integrated exactly.

        The acceleration is piecewise linear, so on a piece from t_i where it starts at a_i
        with slope s_i, v = v_i + a_i τ + s_i τ²/2 and x = x_i + v_i τ + a_i τ²/2 + s_i τ³/6
        (τ = t - t_i): the trapezoid rule on the knots, exact; both are 0 before t = 0. Moves
        superpose: each starts move_period_s after the last, so the motion is the sum of one
        move's shifted by k move_period_s.
        """
        t = np.asarray(t_s, dtype=float)
        v, x = np.zeros_like(t), np.zeros_like(t)
        for k in range(self.moves):
            dv, dx = self._one_move(t - k * self.move_period_s)
            v, x = v + dv, x + dx
        return v, x

    def _one_move(self, t: FloatArray) -> tuple[FloatArray, FloatArray]:
        pieces, final = self._segments()
        v, x = np.zeros_like(t), np.zeros_like(t)
        v0 = x0 = 0.0
        end = 0.0
        for t0, t1, a0, a1 in pieces:
            slope = (a1 - a0) / (t1 - t0) if t1 > t0 else 0.0
            tau = np.clip(t - t0, 0.0, t1 - t0)
            inside = t >= t0
            v = np.where(inside, v0 + a0 * tau + slope * tau**2 / 2, v)
            x = np.where(inside, x0 + v0 * tau + a0 * tau**2 / 2 + slope * tau**3 / 6, x)
            d = t1 - t0
            v0, x0 = v0 + a0 * d + slope * d**2 / 2, x0 + v0 * d + a0 * d**2 / 2 + slope * d**3 / 6
            end = t1
        tau = t - end
        after = tau >= 0.0
        v = np.where(after, v0 + final * tau, v)
        x = np.where(after, x0 + v0 * tau + final * tau**2 / 2, x)
        return v, x
