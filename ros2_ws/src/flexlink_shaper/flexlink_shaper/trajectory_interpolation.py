"""Joint trajectories as the ros2_controllers joint_trajectory_controller evaluates them.

A trajectory is a list of waypoints (positions, optionally velocities and accelerations, at
times from the trajectory's start). The controller's ``spline`` interpolation
(``joint_trajectory_controller/src/trajectory.cpp``, ``interpolate_between_points``) joins
consecutive waypoints a and b, ``h = t_b - t_a`` apart, by one polynomial per joint, chosen
per segment by what both waypoints carry:

- positions only: linear, p(τ) = p_a + (p_b - p_a) τ / h (velocity constant, acceleration 0);
- positions and velocities: the cubic Hermite polynomial matching p and v at both ends;
- positions, velocities and accelerations: the quintic matching p, v and a at both ends.

Here each segment's polynomial is kept with the same coefficients (in the local time
τ = t - t_a) and evaluated with its derivatives by Horner's scheme, so they are exact. Segments
are closed on the left, as in the controller (a sample at t_a uses the segment that starts
there). Before the first waypoint and after the last the trajectory holds that waypoint's
position at rest (velocity and acceleration 0): the position reference the controller holds.
(The controller holds the last waypoint's velocity field too; a non-zero final velocity with a
constant position is not a motion, so it is not modelled.) A waypoint with accelerations
but no velocities is refused: the controller's interpolation has no branch for it.

Pure: numpy and scipy only; times enter as float seconds from an origin chosen by the caller.
"""

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from flexlink_common.validation import first_repeated, shown_name

from flexlink_shaper.errors import TrajectoryError

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

#: Highest polynomial degree of a segment: the quintic.
DEGREE = 5


@dataclass(frozen=True, eq=False)
class Waypoints:
    """A validated trajectory: waypoints of n joints at m strictly ascending times.

    Attributes
    ----------
    joint_names : tuple of str
        Names of the n joints, distinct, non-empty.
    times_s : ndarray, shape (m,)
        Waypoint times [s] from the caller's origin, finite, strictly ascending, m >= 1.
    positions : ndarray, shape (m, n)
        Joint positions [rad or m], finite.
    velocities : ndarray, shape (m, n)
        Joint velocities [rad/s or m/s], finite; 0 in the rows of waypoints without them.
    accelerations : ndarray, shape (m, n)
        Joint accelerations [rad/s² or m/s²], finite; 0 in rows without them.
    has_velocities, has_accelerations : ndarray of bool, shape (m,)
        Which waypoints carry velocities and accelerations.

    Raises
    ------
    TrajectoryError
        On construction, naming the field: no joints or waypoints, duplicate names, shapes
        that do not match, non-finite values, times not strictly ascending, accelerations
        without velocities.
    """

    joint_names: tuple[str, ...]
    times_s: FloatArray
    positions: FloatArray
    velocities: FloatArray
    accelerations: FloatArray
    has_velocities: BoolArray
    has_accelerations: BoolArray

    def __post_init__(self) -> None:
        """Check shapes, finiteness and the order of the times."""
        names = tuple(self.joint_names)
        if not names:
            msg = 'joint_names must name at least one joint, got none'
            raise TrajectoryError(msg)
        dup = first_repeated(names)
        if dup is not None:
            msg = f'joint_names must be distinct, got {shown_name(dup)!r} twice'
            raise TrajectoryError(msg)
        times = np.asarray(self.times_s, dtype=np.float64).reshape(-1)
        m, n = times.size, len(names)
        if m == 0:
            msg = 'points must hold at least one waypoint, got none'
            raise TrajectoryError(msg)
        if not np.all(np.isfinite(times)):
            msg = 'points[].time_from_start must be finite [s]'
            raise TrajectoryError(msg)
        steps = np.diff(times)
        if np.any(steps <= 0.0):
            k = int(np.argmax(steps <= 0.0)) + 1
            msg = (f"points[{k}].time_from_start must be later than points[{k - 1}]'s, got "
                   f'{times[k]!r} s after {times[k - 1]!r} s')
            raise TrajectoryError(msg)
        arrays = {}
        for field in ('positions', 'velocities', 'accelerations'):
            value = np.asarray(getattr(self, field), dtype=np.float64)
            if value.shape != (m, n):
                msg = f'{field} must have shape ({m}, {n}), got {value.shape}'
                raise TrajectoryError(msg)
            if not np.all(np.isfinite(value)):
                k = int(np.argmax(~np.all(np.isfinite(value), axis=1)))
                msg = f'points[{k}].{field} must be finite, got {value[k].tolist()!r}'
                raise TrajectoryError(msg)
            value.setflags(write=False)
            arrays[field] = value
        flags: dict[str, BoolArray] = {}
        for field in ('has_velocities', 'has_accelerations'):
            flag = np.asarray(getattr(self, field), dtype=np.bool_).reshape(-1)
            if flag.shape != (m,):
                msg = f'{field} must have {m} entries, got {flag.size}'
                raise TrajectoryError(msg)
            flag.setflags(write=False)
            flags[field] = flag
        bad = flags['has_accelerations'] & ~flags['has_velocities']
        if np.any(bad):
            k = int(np.argmax(bad))
            msg = (f'points[{k}].velocities must be given with accelerations (the controller '
                   'interpolates accelerations only together with velocities)')
            raise TrajectoryError(msg)
        times.setflags(write=False)
        object.__setattr__(self, 'joint_names', names)
        object.__setattr__(self, 'times_s', times)
        for name, array in arrays.items():
            object.__setattr__(self, name, array)
        for name, flag in flags.items():
            object.__setattr__(self, name, flag)

    @property
    def n_joints(self) -> int:
        """Number of joints n."""
        return len(self.joint_names)


def segment_coefficients(
    h_s: npt.ArrayLike, p_a: FloatArray, v_a: FloatArray, a_a: FloatArray,
    p_b: FloatArray, v_b: FloatArray, a_b: FloatArray, degree: npt.ArrayLike,
    out: FloatArray | None = None,
) -> FloatArray:
    """Return the controller's polynomials from waypoints a to b, for many segments at once.

    Linear without velocities at both ends, cubic with them, quintic with accelerations too;
    the coefficients of ``interpolate_between_points`` in joint_trajectory_controller's
    trajectory.cpp (the Hermite conditions: p, v (, a) matched at τ = 0 and τ = h).

    Parameters
    ----------
    h_s : array_like, shape (k,)
        Segment durations [s], > 0.
    p_a, v_a, a_a, p_b, v_b, a_b : ndarray, shape (k, n)
        Positions, velocities and accelerations at the segments' ends (any value where a
        waypoint has none: `degree` says which are used).
    degree : array_like of int, shape (k,)
        1 (linear), 3 (cubic) or 5 (quintic), per segment.
    out : ndarray, shape (DEGREE + 1, k, n), optional
        Array to write into (zeros where a lower degree has no term).

    Returns
    -------
    ndarray, shape (DEGREE + 1, k, n)
        Coefficient of τ^j of segment i in ``[j, i]``, τ = t - t_a [s].
    """
    h = np.asarray(h_s, dtype=np.float64).reshape(-1, 1)
    kind = np.asarray(degree).reshape(-1)
    c = np.zeros((DEGREE + 1, h.shape[0], p_a.shape[1])) if out is None else out
    for deg in (1, 3, 5):
        rows = kind == deg
        if not np.any(rows):
            continue
        sel: slice | npt.NDArray[np.bool_] = slice(None) if np.all(rows) else rows
        hh, dp = h[sel], p_b[sel] - p_a[sel]
        c[0, sel] = p_a[sel]
        if deg == 1:
            c[1, sel] = dp / hh
            continue
        va, vb = v_a[sel], v_b[sel]
        c[1, sel] = va
        if deg == 3:
            c[2, sel] = (3.0 * dp - (2.0 * va + vb) * hh) / hh**2
            c[3, sel] = (-2.0 * dp + (va + vb) * hh) / hh**3
            continue
        aa, ab = a_a[sel] * hh**2, a_b[sel] * hh**2
        c[2, sel] = 0.5 * a_a[sel]
        c[3, sel] = (20.0 * dp - 3.0 * aa + ab - (12.0 * va + 8.0 * vb) * hh) / (2.0 * hh**3)
        c[4, sel] = (-30.0 * dp + 3.0 * aa - 2.0 * ab + (16.0 * va + 14.0 * vb) * hh) \
            / (2.0 * hh**4)
        c[5, sel] = (12.0 * dp - aa + ab - 6.0 * (va + vb) * hh) / (2.0 * hh**5)
    return c


def segment_degree(has_v_a: npt.ArrayLike, has_a_a: npt.ArrayLike, has_v_b: npt.ArrayLike,
                   has_a_b: npt.ArrayLike) -> npt.NDArray[np.int64]:
    """Return the controller's polynomial degree per segment: 1, 3 or 5 (see above)."""
    velocity = np.logical_and(has_v_a, has_v_b)
    return np.where(velocity & np.logical_and(has_a_a, has_a_b), 5,
                    np.where(velocity, 3, 1)).astype(np.int64)


class JointSpline:
    """A piecewise polynomial of n joints, held at rest before its start and after its end.

    Built from `Waypoints` (`from_waypoints`) or by splicing (`splice`); evaluated with its
    exact derivatives (`evaluate`).

    Attributes
    ----------
    breaks_s : ndarray, shape (k + 1,)
        Segment boundaries [s], strictly ascending (k >= 0 segments; a single waypoint is a
        hold: one break and no segment).
    coefficients : ndarray, shape (DEGREE + 1, k, n)
        Coefficient of τ^j of segment i in ``[j, i]``, τ = t - breaks_s[i] (power-major: a
        gather of segments gives each power's values contiguously).
    start_positions, end_positions : ndarray, shape (n,)
        Positions held before the first and after the last break.
    """

    def __init__(self, breaks_s: FloatArray, coefficients: FloatArray,
                 start_positions: FloatArray, end_positions: FloatArray) -> None:
        self.breaks_s = np.asarray(breaks_s, dtype=np.float64)
        self.start_positions = np.asarray(start_positions, dtype=np.float64)
        self.end_positions = np.asarray(end_positions, dtype=np.float64)
        c = np.asarray(coefficients, dtype=np.float64)
        # segment i is row i + 1; row 0 holds the start position, the last row the end one
        self._rows = np.zeros((DEGREE + 1, c.shape[1] + 2, self.start_positions.size))
        self._rows[:, 1:-1] = c
        self._rows[0, 0], self._rows[0, -1] = self.start_positions, self.end_positions

    @property
    def coefficients(self) -> FloatArray:
        """Coefficients of the segments, shape (DEGREE + 1, k, n) (see the class)."""
        return self._rows[:, 1:-1]

    @classmethod
    def from_waypoints(cls, points: Waypoints) -> 'JointSpline':
        """Return the controller's interpolation of `points` (module docstring)."""
        t = points.times_s
        p, v, a = points.positions, points.velocities, points.accelerations
        hv, ha = points.has_velocities, points.has_accelerations
        degree = segment_degree(hv[:-1], ha[:-1], hv[1:], ha[1:])
        spline = cls(t.copy(), np.zeros((DEGREE + 1, 0, points.n_joints)), p[0], p[-1])
        rows = np.zeros((DEGREE + 1, t.size + 1, points.n_joints))
        segment_coefficients(np.diff(t), p[:-1], v[:-1], a[:-1], p[1:], v[1:], a[1:], degree,
                             out=rows[:, 1:-1])
        rows[0, 0], rows[0, -1] = p[0], p[-1]
        spline._rows = rows
        return spline

    @property
    def n_joints(self) -> int:
        """Number of joints n."""
        return int(self.start_positions.size)

    @property
    def start_s(self) -> float:
        """Time of the first break [s]: before it, the start position is held."""
        return float(self.breaks_s[0])

    @property
    def end_s(self) -> float:
        """Time of the last break [s]: from it on, the end position is held."""
        return float(self.breaks_s[-1])

    def evaluate(self, times_s: npt.ArrayLike,
                 columns: npt.ArrayLike | None = None) -> tuple[FloatArray, ...]:
        """Return positions, velocities and accelerations at `times_s`, shape (q, n) each.

        Horner's scheme on the segment's coefficients and on their derivatives' (exact up to
        rounding). Outside [start_s, end_s) the hold values: the start or end position
        (exactly), at rest.

        Parameters
        ----------
        times_s : array_like, shape (q,)
            Query times [s], any order, finite.
        columns : array_like of int, optional
            Joint indices to return (default all).

        Returns
        -------
        positions, velocities, accelerations : ndarray, shape (q, len(columns))
        """
        t = np.asarray(times_s, dtype=np.float64).reshape(-1)
        held = self._rows if columns is None else self._rows[:, :, np.asarray(columns)]
        # segment i of the spline is row i + 1; row 0 holds the start, the last the end
        row = np.searchsorted(self.breaks_s, t, side='right')
        if self.breaks_s.size == 1:  # a single waypoint: a hold throughout
            row = np.where(row > 0, 2, 0)
        local = (t - self.breaks_s[np.clip(row - 1, 0, self.breaks_s.size - 1)])[:, None]
        c = np.take(held, row, axis=1)  # (DEGREE + 1, q, c)
        p = c[DEGREE].copy()
        v = DEGREE * c[DEGREE]
        a = DEGREE * (DEGREE - 1) * c[DEGREE]
        for j in range(DEGREE - 1, -1, -1):  # in place: these arrays are large
            p *= local
            p += c[j]
            if j >= 1:
                v *= local
                v += j * c[j]
            if j >= 2:
                a *= local
                a += j * (j - 1) * c[j]
        return p, v, a

    def state(self, time_s: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Return position, velocity and acceleration (n,) of every joint at `time_s` [s]."""
        p, v, a = self.evaluate([time_s])
        return p[0], v[0], a[0]

    def splice(self, time_s: float, points: Waypoints) -> 'JointSpline':
        """Return this spline up to `time_s`, then `points`, as the controller replaces.

        The controller's trajectory replacement: the current trajectory runs until the new
        one's start `time_s`; waypoints of `points` before it are discarded; from the current
        state at `time_s` (position, velocity, acceleration) a segment leads to the first
        remaining waypoint, interpolated like any segment with what that waypoint carries
        (linear with positions only: then only the position is continuous; cubic with
        velocities: position and velocity; quintic with accelerations: up to acceleration).
        A waypoint at exactly `time_s` replaces the state there.

        Parameters
        ----------
        time_s : float
            Splice time [s], on this spline's time axis.
        points : Waypoints
            The new trajectory, on the same time axis, with this spline's joints in order.

        Returns
        -------
        JointSpline

        Raises
        ------
        TrajectoryError
            If `points` has another number of joints, or no waypoint at or after `time_s`.
        """
        if points.n_joints != self.n_joints:
            msg = (f'joint_names must name the {self.n_joints} joints of the running '
                   f'trajectory, got {points.n_joints}')
            raise TrajectoryError(msg)
        keep = points.times_s >= time_s
        if not np.any(keep):
            msg = (f'points[].time_from_start: every waypoint is before the start '
                   f'{time_s!r} s of the replacement (the last at {points.times_s[-1]!r} s)')
            raise TrajectoryError(msg)
        first = int(np.argmax(keep))
        new = JointSpline.from_waypoints(_tail(points, first))
        t0 = float(points.times_s[first])
        # the old part: segments up to time_s, a hold segment if it ended before time_s
        breaks, coefficients = self._up_to(time_s)
        if t0 > time_s:
            p_s, v_s, a_s = self.state(time_s)
            # the current state has every field: what the waypoint carries decides
            degree = segment_degree(True, True, points.has_velocities[first],
                                    points.has_accelerations[first])
            link = segment_coefficients(
                [t0 - time_s], p_s[None], v_s[None], a_s[None],
                points.positions[first][None], points.velocities[first][None],
                points.accelerations[first][None], degree)
            breaks = np.append(breaks, t0)
            coefficients = np.concatenate([coefficients, link], axis=1)
        all_breaks = np.concatenate([breaks, new.breaks_s[1:]])
        all_coefficients = np.concatenate([coefficients, new.coefficients], axis=1)
        start = self.start_positions if all_breaks[0] == self.start_s else \
            self.state(float(all_breaks[0]))[0]
        return JointSpline(all_breaks, all_coefficients, start, new.end_positions)

    def _up_to(self, time_s: float) -> tuple[FloatArray, FloatArray]:
        """Return the breaks (ending at `time_s`) and coefficients of the part before it."""
        if time_s <= self.start_s:
            return np.array([time_s]), np.empty((DEGREE + 1, 0, self.n_joints))
        n_before = int(np.searchsorted(self.breaks_s, time_s, side='left'))
        breaks = np.append(self.breaks_s[:n_before], time_s)
        coefficients = self.coefficients[:, :n_before]
        if coefficients.shape[1] < breaks.size - 1:  # after the end: a hold segment
            hold = np.zeros((DEGREE + 1, 1, self.n_joints))
            hold[0, 0] = self.end_positions
            coefficients = np.concatenate([coefficients, hold], axis=1)
        return breaks, coefficients

    def trimmed(self, since_s: float) -> 'JointSpline':
        """Return the same function from `since_s` on, without the segments before it.

        Values at times >= `since_s` are unchanged; before it the new spline holds its value
        at the segment boundary before `since_s`. Keeps a spliced history bounded.
        """
        first = int(np.searchsorted(self.breaks_s, since_s, side='right')) - 1
        if first <= 0:
            return self
        first = min(first, self.breaks_s.size - 1)
        start = self.state(float(self.breaks_s[first]))[0]
        return JointSpline(self.breaks_s[first:], self.coefficients[:, first:], start,
                           self.end_positions)


def _tail(points: Waypoints, first: int) -> Waypoints:
    """Return the waypoints of `points` from index `first` on."""
    return Waypoints(points.joint_names, points.times_s[first:], points.positions[first:],
                     points.velocities[first:], points.accelerations[first:],
                     points.has_velocities[first:], points.has_accelerations[first:])
