"""Input shaping of joint trajectories: exact, in position, velocity and acceleration.

The raw motion r(t) of each joint is the controller's interpolation of the trajectory
(`flexlink_shaper.trajectory_interpolation`). A shaper (impulses A_i [-] summing to 1 at
delays T_i [s], `flexlink_shaper.shapers`) turns it into

    s(t) = Σ_i A_i r(t - T_i),   s'(t) = Σ_i A_i r'(t - T_i),   s''(t) = Σ_i A_i r''(t - T_i),

evaluated exactly: every delayed copy is the piecewise polynomial itself at t - T_i (a
fractional delay, never rounded to a sample grid), so the shaped positions, velocities and
accelerations are each other's exact derivatives at any time. Positions are summed as
r_end + Σ_i A_i (r(t - T_i) - r_end), r_end the final waypoint: once every copy has reached
it, at t >= t_last + T_N, the sum is r_end to the bit. The shaped motion starts where the raw
one does (its first waypoint, at rest before it) and ends at the raw final waypoint, the
shaper's duration T_N later. Joints that are not shaped keep their raw motion, sampled on the
same grid.

Time: a trajectory starts at its ``start_ns`` (the header stamp; a zero stamp means "now", as
the controller reads it, and the caller resolves it) and its waypoints lie ``time_from_start``
after it. The output is sampled every ``sample_period_ns`` from its first time, plus one point
at the exact end (the last waypoint's time plus T_N, rounded up to the nanosecond).

Replacement: a trajectory that arrives while the previous shaped one is still running
(``now_ns`` before its end) replaces it as joint_trajectory_controller replaces a running
trajectory (`JointSpline.splice`): the raw motion follows the old trajectory until the new
one's start (or until now, for a start in the past), then a segment from the old raw state to
the new first waypoint, then the new waypoints. Because the spliced raw motion is one function,
its shaped version equals the previous output before the splice and is continuous across it
in position, velocity (when the new waypoints carry velocities) and acceleration (when they
carry accelerations too). A replacement keeps the shaper and the shaped joints of the motion
it joins (a different shaper would break that continuity: the copies of the old motion would
stop at other delays than the new ones start); new ones apply to the next trajectory that
starts after the output came to rest. It must name the same joints, in any order.

Pure: numpy and scipy only.
"""

import array
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from flexlink_common.cdr import MAX_TRAJECTORY_POINTS
from flexlink_common.validation import listed_names

from flexlink_shaper.errors import TrajectoryError
from flexlink_shaper.shapers import Shaper
from flexlink_shaper.trajectory_interpolation import JointSpline, Waypoints

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]

NS_PER_S = 1_000_000_000
#: Fields of a waypoint that are shaped, in the order of `PointFields`.
_FIELDS = ('positions', 'velocities', 'accelerations')
#: A waypoint as messages hold it: positions, velocities, accelerations, time_from_start [ns].
PointFields = tuple[Sequence[float], Sequence[float], Sequence[float], int]
#: Most points one shaped trajectory may have: 1000 s at the node's default 10 ms (100 s at
#: 1 kHz), and what the nodes downstream take (`flexlink_common.cdr.MAX_TRAJECTORY_POINTS`).
#: The node builds and publishes every point as a message object (about 2 s of CPU and 250 MB
#: at the peak for this many, 6 joints: docs/design/trajectory_shaping.md), so one message with
#: a stamp or time_from_start mistake must not ask for more.
MAX_OUTPUT_POINTS = MAX_TRAJECTORY_POINTS
#: Most values (points x joints) each field of one shaped trajectory may have: that many points
#: of 6 joints; a trajectory of thousands of joints must not multiply them.
MAX_OUTPUT_VALUES = 6 * MAX_OUTPUT_POINTS


def _rows(rows: Sequence[Sequence[float]], n: int) -> FloatArray:
    """Stack equally long rows of numbers into shape (len(rows), n).

    Rows that expose float64 buffers (the ``array.array('d')`` of rclpy's messages) are joined
    as bytes, four times faster than converting them one by one; others (lists) are converted.
    """
    if all(isinstance(row, array.array) and row.typecode == 'd' for row in rows):
        data = b''.join([row.tobytes() for row in rows])  # type: ignore[attr-defined]
        return np.frombuffer(data, dtype=np.float64).reshape(len(rows), n).copy()
    try:
        return np.array(rows, dtype=np.float64).reshape(len(rows), n)
    except (TypeError, ValueError):
        msg = 'points[].positions, velocities and accelerations must hold numbers'
        raise TrajectoryError(msg) from None


@dataclass(frozen=True)
class RawTrajectory:
    """One trajectory as received, on integer nanoseconds.

    Attributes
    ----------
    joint_names : tuple of str
        The n joints.
    start_ns : int
        Start time [ns] (the resolved header stamp).
    times_from_start_ns : ndarray of int64, shape (m,)
        Waypoint times after `start_ns` [ns], >= 0.
    positions, velocities, accelerations : ndarray, shape (m, n)
        As in `Waypoints` (zeros in rows without velocities or accelerations).
    has_velocities, has_accelerations : ndarray of bool, shape (m,)
        Which waypoints carry velocities and accelerations.
    """

    joint_names: tuple[str, ...]
    start_ns: int
    times_from_start_ns: IntArray
    positions: FloatArray
    velocities: FloatArray
    accelerations: FloatArray
    has_velocities: BoolArray
    has_accelerations: BoolArray

    @classmethod
    def from_points(cls, joint_names: Sequence[str], start_ns: int,
                    points: Sequence[PointFields]) -> 'RawTrajectory':
        """Build and validate a trajectory from its waypoints' message fields.

        Parameters
        ----------
        joint_names, start_ns : sequence of str, int
            As the attributes.
        points : sequence of (positions, velocities, accelerations, time_from_start_ns)
            Per waypoint: n positions; velocities and accelerations each empty or n entries;
            the time after the start [ns].

        Returns
        -------
        RawTrajectory

        Raises
        ------
        TrajectoryError
            One line naming the field: no waypoint or more than `MAX_TRAJECTORY_POINTS`, no or
            duplicate joint names, a length that is not len(joint_names), a non-finite value,
            a negative or non-increasing time_from_start, accelerations without velocities.
        """
        names = tuple(str(n) for n in joint_names)
        n, m = len(names), len(points)
        if m == 0:
            msg = 'points must hold at least one waypoint, got an empty trajectory'
            raise TrajectoryError(msg)
        if m > MAX_TRAJECTORY_POINTS:  # what any flexlink node takes
            msg = f'points must hold at most {MAX_TRAJECTORY_POINTS} waypoints, got {m}'
            raise TrajectoryError(msg)
        arrays, present = {}, {}
        for i, field in enumerate(_FIELDS):
            column: list[Sequence[float]] = [point[i] for point in points]  # type: ignore[misc]
            sizes = np.fromiter(map(len, column), dtype=np.int64, count=m)
            allowed = sizes == n if field == 'positions' else (sizes == n) | (sizes == 0)
            if not np.all(allowed):
                k = int(np.argmax(~allowed))
                what = f'{n}' if field == 'positions' else f'0 or {n}'
                msg = (f'points[{k}].{field} must have {what} entries (one per joint_names '
                       f'entry), got {sizes[k]}')
                raise TrajectoryError(msg)
            full = sizes == n
            values = np.zeros((m, n))
            if n and np.any(full):
                values[full] = _rows([column[k] for k in np.flatnonzero(full)], n)
            arrays[field], present[field] = values, full
        times_ns = np.fromiter((int(point[3]) for point in points), dtype=np.int64, count=m)
        if np.any(times_ns < 0):
            k = int(np.argmax(times_ns < 0))
            msg = f'points[{k}].time_from_start must be >= 0, got {times_ns[k]} ns'
            raise TrajectoryError(msg)
        raw = cls(names, int(start_ns), times_ns, arrays['positions'], arrays['velocities'],
                  arrays['accelerations'], present['velocities'], present['accelerations'])
        raw.waypoints(raw.start_ns)  # the rest: names, finiteness, order of the times
        return raw

    def waypoints(self, origin_ns: int, order: npt.ArrayLike | None = None) -> Waypoints:
        """Return the validated waypoints on seconds since `origin_ns`, columns in `order`.

        Raises
        ------
        TrajectoryError
            As `Waypoints`.
        """
        cols = slice(None) if order is None else np.asarray(order)
        names = np.array(self.joint_names, dtype=object)[cols]
        times_s = (np.asarray(self.times_from_start_ns, dtype=np.int64)
                   + (self.start_ns - origin_ns)) / NS_PER_S
        return Waypoints(tuple(str(n) for n in names), times_s,
                         np.asarray(self.positions)[:, cols],
                         np.asarray(self.velocities)[:, cols],
                         np.asarray(self.accelerations)[:, cols],
                         self.has_velocities, self.has_accelerations)


@dataclass(frozen=True)
class ShapedTrajectory:
    """The shaped trajectory to publish, joints in the order of the trajectory it answers.

    Attributes
    ----------
    joint_names : tuple of str
        The n joints, as received.
    start_ns : int
        Start time [ns] the output's ``time_from_start`` counts from (its header stamp).
    times_from_start_ns : ndarray of int64, shape (k,)
        Point times after `start_ns` [ns], strictly ascending: a grid of the sample period,
        then the end.
    positions, velocities, accelerations : ndarray, shape (k, n)
        Shaped motion of the shaped joints, raw motion of the others, at those times.
    shaper : Shaper
        The shaper used.
    spliced : bool
        True if the trajectory replaced a running one.
    """

    joint_names: tuple[str, ...]
    start_ns: int
    times_from_start_ns: IntArray
    positions: FloatArray
    velocities: FloatArray
    accelerations: FloatArray
    shaper: Shaper
    spliced: bool

    @property
    def end_ns(self) -> int:
        """Time of the last point [ns]."""
        return self.start_ns + int(self.times_from_start_ns[-1])


def shaped_motion(spline: JointSpline, shaper: Shaper, times_s: FloatArray,
                  columns: npt.ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Return s, s', s'' of `spline`'s `columns` at `times_s`: Σ_i A_i r(t - T_i) exactly.

    Parameters
    ----------
    spline : JointSpline
        The raw motion r.
    shaper : Shaper
        Impulses A_i [-] at T_i [s].
    times_s : ndarray, shape (q,)
        Evaluation times [s] on the spline's axis.
    columns : array_like of int, shape (c,)
        Joints to shape.

    Returns
    -------
    positions, velocities, accelerations : ndarray, shape (q, c)
    """
    cols = np.asarray(columns, dtype=np.int64)
    queries = (times_s[:, None] - shaper.times_s[None, :]).reshape(-1)
    p, v, a = spline.evaluate(queries, cols)
    n_imp = shaper.times_s.size
    amps = shaper.amplitudes
    end = spline.end_positions[cols]
    shape = (times_s.size, n_imp, cols.size)
    pos = end + np.einsum('i,qic->qc', amps, p.reshape(shape) - end)
    vel = np.einsum('i,qic->qc', amps, v.reshape(shape))
    acc = np.einsum('i,qic->qc', amps, a.reshape(shape))
    return pos, vel, acc


def sample_times_ns(first_ns: int, end_ns: int, period_ns: int) -> IntArray:
    """Return first_ns, first_ns + period_ns, ... before `end_ns`, then `end_ns` [ns]."""
    count = max(0, -(-(end_ns - first_ns) // period_ns))  # ceil: grid times < end_ns
    grid = first_ns + period_ns * np.arange(count, dtype=np.int64)
    return np.append(grid, np.int64(end_ns))


class TrajectoryShaper:
    """Shapes each trajectory, splicing one that arrives while the last is still running.

    State: the raw motion of the running chain of trajectories (trimmed to what later
    outputs can still read), its shaper, shaped joints, joint order, time origin and the end
    of its shaped output.
    """

    def __init__(self) -> None:
        self._spline: JointSpline | None = None
        self._shaper = Shaper.identity()
        self._shaped = np.zeros(0, dtype=np.bool_)
        self._joints: tuple[str, ...] = ()
        self._origin_ns = 0
        self._end_ns = 0

    def running(self, now_ns: int) -> bool:
        """Return True while the last shaped output has not ended at `now_ns` [ns]."""
        return self._spline is not None and now_ns < self._end_ns

    @property
    def shaper(self) -> Shaper:
        """The shaper of the running (or last) trajectory."""
        return self._shaper

    def shape(self, raw: RawTrajectory, now_ns: int, shaper: Shaper, shaped: BoolArray,
              sample_period_ns: int) -> ShapedTrajectory:
        """Shape `raw`, received at `now_ns`; see `_shape` (overflows are refused there)."""
        with np.errstate(over='ignore', invalid='ignore'):
            return self._shape(raw, now_ns, shaper, shaped, sample_period_ns)

    def _shape(self, raw: RawTrajectory, now_ns: int, shaper: Shaper, shaped: BoolArray,
               sample_period_ns: int) -> ShapedTrajectory:
        """Shape `raw`, received at `now_ns`; see the module docstring.

        Parameters
        ----------
        raw : RawTrajectory
            The trajectory, its start resolved (a zero stamp replaced by the arrival time).
        now_ns : int
            Arrival time [ns], on the clock of `raw`'s start.
        shaper : Shaper
            The shaper for a trajectory that starts at rest (a replacement keeps the running
            one's).
        shaped : ndarray of bool, shape (n,)
            Which joints of `raw` to shape (a replacement keeps the running one's).
        sample_period_ns : int
            Output sample period [ns], > 0.

        Returns
        -------
        ShapedTrajectory

        Raises
        ------
        TrajectoryError
            Naming the field, if `raw` is invalid or does not fit the running trajectory
            (other joints, every waypoint before the splice); the state is then unchanged.
        """
        if sample_period_ns <= 0:
            msg = f'sample_period_ns must be > 0, got {sample_period_ns!r}'
            raise TrajectoryError(msg)
        names = tuple(raw.joint_names)
        if self.running(now_ns):
            assert self._spline is not None
            if sorted(names) != sorted(self._joints):
                msg = (f'joint_names must be the joints of the running trajectory it replaces, '
                       f'{listed_names(sorted(self._joints))}, got {listed_names(sorted(names))}')
                raise TrajectoryError(msg)
            column = {name: j for j, name in enumerate(names)}
            order = [column[j] for j in self._joints]
            points = raw.waypoints(self._origin_ns, order)
            splice_ns = max(raw.start_ns, now_ns)
            spline = self._spline.splice((splice_ns - self._origin_ns) / NS_PER_S, points)
            origin_ns, active, mask, first_ns = (self._origin_ns, self._shaper, self._shaped,
                                                 now_ns)
            out_start_ns = min(raw.start_ns, now_ns)
            spliced = True
        else:
            order = list(range(len(names)))
            mask = np.asarray(shaped, dtype=np.bool_).reshape(-1)
            if mask.shape != (len(names),):
                msg = f'shaped must have {len(names)} entries, got {mask.size}'
                raise TrajectoryError(msg)
            origin_ns = raw.start_ns
            points = raw.waypoints(origin_ns)
            spline = JointSpline.from_waypoints(points)
            active = shaper
            first_ns = raw.start_ns + int(raw.times_from_start_ns[0])
            out_start_ns = raw.start_ns
            spliced = False
        duration_ns = math.ceil(active.duration_s * NS_PER_S) if np.any(mask) else 0
        end_ns = raw.start_ns + int(raw.times_from_start_ns[-1]) + duration_ns
        n_points = (end_ns - first_ns) // sample_period_ns + 2
        if n_points > MAX_OUTPUT_POINTS:
            msg = (f'points[{len(raw.times_from_start_ns) - 1}].time_from_start: the shaped '
                   f'trajectory would last {(end_ns - first_ns) / NS_PER_S:.6g} s, '
                   f'{n_points} points at {sample_period_ns / NS_PER_S:g} s, more than '
                   f'{MAX_OUTPUT_POINTS}')
            raise TrajectoryError(msg)
        if n_points * len(names) > MAX_OUTPUT_VALUES:
            msg = (f'joint_names: {len(names)} joints over the {n_points} points of the shaped '
                   f'trajectory would be {n_points * len(names)} values per field, more than '
                   f'{MAX_OUTPUT_VALUES}')
            raise TrajectoryError(msg)
        times_ns = sample_times_ns(first_ns, end_ns, sample_period_ns)
        times_s = (times_ns - origin_ns) / NS_PER_S
        n = len(names)
        pos, vel, acc = (np.empty((times_s.size, n)) for _ in range(3))
        cols = np.flatnonzero(mask)
        if cols.size:
            pos[:, cols], vel[:, cols], acc[:, cols] = shaped_motion(spline, active, times_s,
                                                                     cols)
        still = np.flatnonzero(~mask)
        if still.size:
            pos[:, still], vel[:, still], acc[:, still] = spline.evaluate(times_s, still)
        # at the end every delayed copy holds the final waypoint: the exact values
        pos[-1], vel[-1], acc[-1] = spline.end_positions, 0.0, 0.0
        for field, values in (('positions', pos), ('velocities', vel),
                              ('accelerations', acc)):
            if not np.all(np.isfinite(values)):
                msg = (f'points[].{field}: values too large, their interpolation overflows '
                       'float64 (the trajectory is refused whole)')
                raise TrajectoryError(msg)
        self._spline = spline.trimmed(times_s[0] - active.duration_s)
        self._shaper, self._shaped, self._joints = active, mask, tuple(names[i] for i in order)
        self._origin_ns, self._end_ns = origin_ns, end_ns
        back = np.argsort(order)  # internal column order -> the order of `raw`
        return ShapedTrajectory(names, out_start_ns, times_ns - out_start_ns, pos[:, back],
                                vel[:, back], acc[:, back], active, spliced)
