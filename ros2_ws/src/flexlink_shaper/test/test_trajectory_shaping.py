"""Unit tests of joint-trajectory interpolation and shaping (no ROS)."""

import math

import numpy as np
import pytest
from flexlink_common.cdr import MAX_TRAJECTORY_POINTS
from flexlink_shaper.errors import TrajectoryError
from flexlink_shaper.shapers import ShaperType, design_multimode, design_shaper
from flexlink_shaper.trajectory_interpolation import JointSpline
from flexlink_shaper.trajectory_shaping import (
    NS_PER_S,
    RawTrajectory,
    TrajectoryShaper,
    shaped_motion,
)
from numpy.testing import assert_allclose

PERIOD_NS = 10_000_000  # the node's default sample period, 0.01 s
START_NS = 1_700_000_000 * NS_PER_S  # a wall-clock stamp: seconds since 1970
SHAPER = design_multimode('ei2', [1.46], [0.0], 0.05)  # the node's default design


def _waypoints(kind: str, n_points: int = 6, duration_s: float = 2.0, n_joints: int = 3):
    """A smooth multi-joint move sampled at n_points waypoints, with `kind`'s fields."""
    t = np.linspace(0.0, duration_s, n_points)
    w = np.pi / duration_s
    scale = np.arange(1, n_joints + 1) * 0.4
    p = (0.5 - 0.5 * np.cos(w * t))[:, None] * scale
    v = (0.5 * w * np.sin(w * t))[:, None] * scale
    a = (0.5 * w * w * np.cos(w * t))[:, None] * scale
    v[[0, -1]] = 0.0  # at rest at both ends, as a planned move is
    a[[0, -1]] = 0.0
    fields = {'linear': (True, False, False), 'cubic': (True, True, False),
              'quintic': (True, True, True)}[kind]
    return t, p, v if fields[1] else None, a if fields[2] else None


def _raw(t, p, v, a, start_ns=START_NS, names=None):
    names = names or tuple(f'joint_{j + 1}' for j in range(p.shape[1]))
    empty: list[float] = []
    points = [(p[k], empty if v is None else v[k], empty if a is None else a[k],
               round(t[k] * NS_PER_S)) for k in range(t.size)]
    return RawTrajectory.from_points(names, start_ns, points)


def _reference(t, p, v, a):
    """The controller's interpolation built with scipy alone: an independent reference."""
    from scipy.interpolate import BPoly, CubicHermiteSpline
    if v is None:
        return lambda x: np.stack([np.interp(x, t, p[:, j]) for j in range(p.shape[1])], 1)
    if a is None:
        return CubicHermiteSpline(t, p, v)
    return BPoly.from_derivatives(t, np.stack([p, v, a], axis=1))


@pytest.mark.parametrize('kind', ['linear', 'cubic', 'quintic'])
def test_interpolation_is_the_controllers(kind):
    t, p, v, a = _waypoints(kind)
    spline = JointSpline.from_waypoints(_raw(t, p, v, a).waypoints(START_NS))
    x = np.linspace(0.0, t[-1], 777, endpoint=False)
    ref = _reference(t, p, v, a)
    got_p, got_v, got_a = spline.evaluate(x)
    assert_allclose(got_p, ref(x), rtol=0, atol=1e-12)
    if v is not None:
        assert_allclose(got_v, ref(x, 1), rtol=0, atol=1e-11)
        assert_allclose(got_a, ref(x, 2), rtol=0, atol=1e-9)
    else:
        slopes = np.diff(p, axis=0) / np.diff(t)[:, None]
        assert_allclose(got_v, slopes[np.searchsorted(t, x, side='right') - 1], atol=1e-12)
        assert np.all(got_a == 0.0)
    # holds: at rest at the first waypoint before it, at the last from it on
    p0, v0, a0 = spline.evaluate([-1.0, t[-1], t[-1] + 5.0])
    assert np.array_equal(p0, p[[0, -1, -1]]) and not np.any(v0) and not np.any(a0)


@pytest.mark.parametrize('kind', ['linear', 'cubic', 'quintic'])
@pytest.mark.parametrize('shaper_type', [t for t in ShaperType if t is not ShaperType.NONE])
def test_shaped_is_the_sum_of_delayed_copies_and_ends_exactly(kind, shaper_type):
    t, p, v, a = _waypoints(kind)
    shaper = design_shaper(shaper_type, 1.46, 0.05)
    raw = _raw(t, p, v, a)
    out = TrajectoryShaper().shape(raw, START_NS, shaper, np.ones(3, bool), PERIOD_NS)
    # the end: the input's last waypoint, exactly, the shaper's duration after it, at rest
    last_ns = round(t[-1] * NS_PER_S)
    assert out.times_from_start_ns[-1] == last_ns + math.ceil(shaper.duration_s * NS_PER_S)
    assert np.array_equal(out.positions[-1], p[-1])
    assert not np.any(out.velocities[-1]) and not np.any(out.accelerations[-1])
    assert out.start_ns == START_NS and out.times_from_start_ns[0] == 0
    assert np.all(np.diff(out.times_from_start_ns[:-1]) == PERIOD_NS)
    # every point: sum_i A_i r(t - T_i) of the independent reference, and its derivatives
    ref = _reference(t, p, v, a)
    x = out.times_from_start_ns / NS_PER_S
    want_p = np.zeros_like(out.positions)
    want_v = np.zeros_like(out.positions)
    for amp, delay in zip(shaper.amplitudes, shaper.times_s, strict=True):
        q = np.clip(x - delay, 0.0, t[-1])
        moving = ((x - delay > 0.0) & (x - delay < t[-1]))[:, None]
        want_p += amp * ref(q)
        if v is not None:
            want_v += amp * np.where(moving, ref(q, 1), 0.0)
    assert_allclose(out.positions, want_p, rtol=0, atol=1e-12)
    if v is not None:
        assert_allclose(out.velocities, want_v, rtol=0, atol=1e-11)


@pytest.mark.parametrize('kind', ['cubic', 'quintic'])
def test_velocity_and_acceleration_are_the_derivatives_on_the_grid(kind):
    """At every sample, v = dp/dt and a = dv/dt within 1e-6 relative (central differences)."""
    t, p, v, a = _waypoints(kind, n_points=9)
    raw = _raw(t, p, v, a, start_ns=0)
    out = TrajectoryShaper().shape(raw, 0, SHAPER, np.ones(3, bool), PERIOD_NS)
    # the published values are the shaped motion at the grid times; around them, +- 0.1 us:
    # truncation below 1e-7 relative even where a jerk steps (grid times on a waypoint's
    # delayed copy), rounding ~1e-9
    spline = JointSpline.from_waypoints(raw.waypoints(0))
    x_ns = out.times_from_start_ns[1:-1]
    x = x_ns / NS_PER_S
    cols = np.arange(3)
    at = shaped_motion(spline, SHAPER, x, cols)
    for got, want in zip(at, (out.positions, out.velocities, out.accelerations), strict=True):
        assert np.array_equal(got, want[1:-1])
    step_s = 1e-7
    p_hi, v_hi, _ = shaped_motion(spline, SHAPER, x + step_s, cols)
    p_lo, v_lo, _ = shaped_motion(spline, SHAPER, x - step_s, cols)
    dp = (p_hi - p_lo) / (2 * step_s)
    dv = (v_hi - v_lo) / (2 * step_s)
    assert x_ns.size > 100
    assert_allclose(out.velocities[1:-1], dp, rtol=0,
                    atol=1e-6 * np.max(np.abs(out.velocities)))
    if kind == 'quintic':  # a cubic input's acceleration steps at its waypoints
        assert_allclose(out.accelerations[1:-1], dv, rtol=0,
                        atol=1e-6 * np.max(np.abs(out.accelerations)))


def test_the_sample_grid_alone_is_consistent():
    """Published samples at 1 kHz: positions integrate their velocities, velocities their
    accelerations (Hermite quadrature, error h^4 |p''''| / 720 per step, here < 1e-10)."""
    t, p, v, a = _waypoints('quintic', n_points=9)
    out = TrajectoryShaper().shape(_raw(t, p, v, a, start_ns=0), 0, SHAPER, np.ones(3, bool),
                                   1_000_000)
    h = np.diff(out.times_from_start_ns)[:, None] / NS_PER_S
    pos, vel, acc = out.positions, out.velocities, out.accelerations
    dp = np.diff(pos, axis=0)
    dp_quad = h / 2 * (vel[1:] + vel[:-1]) + h**2 / 12 * (acc[:-1] - acc[1:])
    assert_allclose(dp, dp_quad, rtol=0, atol=1e-6 * np.max(np.abs(dp)))


def test_unshaped_joints_keep_the_raw_motion():
    t, p, v, a = _waypoints('cubic')
    out = TrajectoryShaper().shape(_raw(t, p, v, a), START_NS, SHAPER,
                                   np.array([True, False, True]), PERIOD_NS)
    x = out.times_from_start_ns / NS_PER_S
    ref = _reference(t, p, v, a)
    inside = x < t[-1]
    assert_allclose(out.positions[inside, 1], ref(x[inside])[:, 1], atol=1e-12)
    assert np.all(out.positions[~inside, 1] == p[-1, 1])
    assert not np.allclose(out.positions[inside, 0], ref(x[inside])[:, 0], atol=1e-3)


def _first_and_replacement(kind, link_s, now_ns):
    """The first move and a replacement back towards 0, started at `now_ns` (zero stamp)."""
    t, p, v, a = _waypoints(kind)
    t2, p2, v2, a2 = _waypoints(kind)
    p2 = p2[::-1] * 0.5
    v2 = None if v2 is None else -v2[::-1] * 0.5
    a2 = None if a2 is None else a2[::-1] * 0.5
    if link_s == 0.0:  # starts at the raw state now, as a replanner's trajectory does
        spline = JointSpline.from_waypoints(_raw(t, p, v, a).waypoints(START_NS))
        state = spline.state((now_ns - START_NS) / NS_PER_S)
        p2[0] = state[0]
        if v2 is not None:
            v2[0] = state[1]
        if a2 is not None:
            a2[0] = state[2]
    return _raw(t, p, v, a), _raw(t2 + link_s, p2, v2, a2, start_ns=now_ns), p2[-1]


@pytest.mark.parametrize('kind', ['linear', 'cubic', 'quintic'])
@pytest.mark.parametrize('link_s', [0.0, 0.4])
def test_a_replacement_mid_motion_is_continuous_and_ends_exactly(kind, link_s):
    """A new trajectory (start now) arrives 0.9 s into the first one's shaped motion.

    With link_s > 0 its first waypoint lies link_s after its start: the controller links the
    current state to it. Position is continuous for every kind, velocity with velocities.
    """
    now_ns = START_NS + 900_000_000
    first_raw, second_raw, last = _first_and_replacement(kind, link_s, now_ns)
    core = TrajectoryShaper()
    core.shape(first_raw, START_NS, SHAPER, np.ones(3, bool), PERIOD_NS)
    assert core.running(now_ns)
    second = core.shape(second_raw, now_ns, SHAPER, np.ones(3, bool), PERIOD_NS)
    assert second.spliced and second.start_ns == now_ns and second.times_from_start_ns[0] == 0
    # left of the splice: the first output's motion (a 1 ms grid has a point at now_ns)
    fine_first = TrajectoryShaper().shape(first_raw, START_NS, SHAPER, np.ones(3, bool),
                                          1_000_000)
    k = int(np.flatnonzero(fine_first.times_from_start_ns == now_ns - START_NS)[0])
    assert_allclose(second.positions[0], fine_first.positions[k], rtol=0, atol=1e-12)
    # right of it: a 1 ms grid of the spliced output continues that motion (a velocity
    # step of A_0 dv at the splice would show as a slope error of about 0.05; the curvature
    # of the motion allows a h |a| / 2 < 1e-3)
    fine = TrajectoryShaper()
    fine.shape(first_raw, START_NS, SHAPER, np.ones(3, bool), PERIOD_NS)
    right = fine.shape(second_raw, now_ns, SHAPER, np.ones(3, bool), 1_000_000)
    slope = (right.positions[1] - right.positions[0]) / 1e-3
    left_slope = (fine_first.positions[k] - fine_first.positions[k - 1]) / 1e-3
    if kind != 'linear':  # a linear link: only the position is continuous
        assert_allclose(second.velocities[0], fine_first.velocities[k], rtol=0, atol=1e-12)
        assert_allclose(slope, left_slope, rtol=0, atol=2e-3)
    if kind == 'quintic':
        assert_allclose(second.accelerations[0], fine_first.accelerations[k], atol=1e-10)
    # the end: the replacement's last waypoint, exactly, T_N after it, at rest
    assert np.array_equal(second.positions[-1], last)
    assert not np.any(second.velocities[-1])
    assert second.end_ns == now_ns + int(second_raw.times_from_start_ns[-1]) + \
        math.ceil(SHAPER.duration_s * NS_PER_S)


def test_a_replacement_keeps_the_running_shaper_and_a_later_one_takes_the_new():
    now_ns = START_NS + 900_000_000
    first_raw, second_raw, _ = _first_and_replacement('cubic', 0.4, now_ns)
    core = TrajectoryShaper()
    core.shape(first_raw, START_NS, SHAPER, np.ones(3, bool), PERIOD_NS)
    other = design_shaper('zv', 2.0)
    second = core.shape(second_raw, now_ns, other, np.ones(3, bool), PERIOD_NS)
    assert second.shaper == SHAPER
    later_ns = second.end_ns
    assert not core.running(later_ns)
    third = core.shape(_raw(*_waypoints('cubic')[:4], start_ns=later_ns), later_ns, other,
                       np.ones(3, bool), PERIOD_NS)
    assert third.shaper == other and not third.spliced


def test_a_replacement_in_the_future_runs_the_old_motion_until_its_start():
    now_ns = START_NS + 500_000_000
    first_raw, _, _ = _first_and_replacement('cubic', 0.4, now_ns)
    t, p, v, _ = _waypoints('cubic')
    later = _raw(t, p * 0.2, v * 0.2, None, start_ns=now_ns + 300_000_000)
    core = TrajectoryShaper()
    core.shape(first_raw, START_NS, SHAPER, np.ones(3, bool), PERIOD_NS)
    out = core.shape(later, now_ns, SHAPER, np.ones(3, bool), PERIOD_NS)
    alone = TrajectoryShaper().shape(first_raw, START_NS, SHAPER, np.ones(3, bool), PERIOD_NS)
    # the output starts now; until the new start it is the old shaped motion
    assert out.start_ns == now_ns
    n_same = 30  # 0.3 s of 10 ms samples
    k0 = int((now_ns - START_NS) // PERIOD_NS)
    assert_allclose(out.positions[:n_same], alone.positions[k0:k0 + n_same], atol=1e-12)


@pytest.mark.parametrize(('points', 'names', 'match'), [
    ([], ('a',), '^points must hold at least one waypoint'),
    ([([1.0, 2.0], [], [], 0)], ('a',), r'^points\[0\]\.positions must have 1 entries'),
    ([([1.0], [0.0, 1.0], [], 0)], ('a',), r'^points\[0\]\.velocities must have 0 or 1'),
    ([([1.0], [0.0], [0.0, 0.0], 0)], ('a',), r'^points\[0\]\.accelerations must have 0'),
    ([([1.0], [], [], 0), ([2.0], [], [], 0)], ('a',),
     r"^points\[1\]\.time_from_start must be later than points\[0\]'s"),
    ([([1.0], [], [], 5), ([2.0], [], [], 3)], ('a',), r'^points\[1\]\.time_from_start'),
    ([([1.0], [], [], -1)], ('a',), r'^points\[0\]\.time_from_start must be >= 0'),
    ([([math.nan], [], [], 0)], ('a',), r'^points\[0\]\.positions must be finite'),
    ([([1.0], [math.inf], [], 0)], ('a',), r'^points\[0\]\.velocities must be finite'),
    ([([1.0], [0.0], [math.nan], 0)], ('a',), r'^points\[0\]\.accelerations must be finite'),
    ([([1.0], [], [0.0], 0)], ('a',), r'^points\[0\]\.velocities must be given'),
    ([([1.0, 2.0], [], [], 0)], ('a', 'a'), '^joint_names must be distinct'),
    ([([1.0, 2.0], [], [], 0)], ('x' * 100,) * 2,
     r"^joint_names must be distinct, got 'x{40}\.\.\.' twice$"),
    ([([], [], [], 0)], (), '^joint_names must name at least one joint'),
])
def test_bad_trajectories_are_refused_naming_the_field(points, names, match):
    with pytest.raises(TrajectoryError, match=match):
        RawTrajectory.from_points(names, START_NS, points)


def test_more_waypoints_than_a_trajectory_may_have_are_refused():
    points = [((0.0,), (), (), k * 10**6) for k in range(MAX_TRAJECTORY_POINTS + 1)]
    assert RawTrajectory.from_points(('a',), START_NS, points[:-1]).times_from_start_ns.size == \
        MAX_TRAJECTORY_POINTS
    with pytest.raises(TrajectoryError, match=(
            rf'^points must hold at most {MAX_TRAJECTORY_POINTS} waypoints, got '
            rf'{MAX_TRAJECTORY_POINTS + 1}$')):
        RawTrajectory.from_points(('a',), START_NS, points)


def test_a_replacement_with_other_joints_is_refused_and_the_state_kept():
    t, p, v, a = _waypoints('cubic')
    core = TrajectoryShaper()
    first = core.shape(_raw(t, p, v, a), START_NS, SHAPER, np.ones(3, bool), PERIOD_NS)
    other = _raw(t, p, v, a, names=('x', 'joint_2', 'joint_3'))
    with pytest.raises(TrajectoryError, match=r'^joint_names must be the joints of the running'):
        core.shape(other, START_NS + 10**8, SHAPER, np.ones(3, bool), PERIOD_NS)
    assert core.running(first.end_ns - 1) and not core.running(first.end_ns)
    # joints in another order are fine: the output follows the new order
    swapped = _raw(t, p[:, ::-1], v[:, ::-1], None, names=('joint_3', 'joint_2', 'joint_1'))
    out = core.shape(swapped, START_NS + 10**8, SHAPER, np.ones(3, bool), PERIOD_NS)
    assert out.joint_names == ('joint_3', 'joint_2', 'joint_1')
    assert np.array_equal(out.positions[-1], p[-1, ::-1])


def test_overflowing_or_endless_trajectories_are_refused_and_the_state_kept():
    core = TrajectoryShaper()
    huge = RawTrajectory.from_points(('a',), 0, [([0.0], [], [], 0), ([1e308], [], [], 1)])
    with pytest.raises(TrajectoryError, match=r'^points\[\]\.\w+: values too large'):
        core.shape(huge, 0, SHAPER, np.ones(1, bool), PERIOD_NS)
    endless = RawTrajectory.from_points(('a',), 0, [([0.0], [], [], 0),
                                                    ([1.0], [], [], 10**18)])
    with pytest.raises(TrajectoryError, match=r'^points\[1\]\.time_from_start: the shaped'):
        core.shape(endless, 0, SHAPER, np.ones(1, bool), PERIOD_NS)
    assert not core.running(0)


def test_the_longest_output_is_shaped_and_one_point_more_refused():
    """`MAX_OUTPUT_POINTS` bounds what one message may make the node build and publish."""
    from flexlink_shaper.trajectory_shaping import MAX_OUTPUT_POINTS

    duration_ns = math.ceil(SHAPER.duration_s * 1e9)  # the shaped end: the raw one plus it

    def lasting(points: int) -> RawTrajectory:  # an output of `points` points
        end_ns = (points - 2) * PERIOD_NS - duration_ns
        return RawTrajectory.from_points(('a',), 0, [([0.0], [], [], 0), ([1.0], [], [], end_ns)])

    out = TrajectoryShaper().shape(lasting(MAX_OUTPUT_POINTS), 0, SHAPER, np.ones(1, bool),
                                   PERIOD_NS)
    assert len(out.times_from_start_ns) <= MAX_OUTPUT_POINTS
    with pytest.raises(TrajectoryError, match=f'more than {MAX_OUTPUT_POINTS}$'):
        TrajectoryShaper().shape(lasting(MAX_OUTPUT_POINTS + 1), 0, SHAPER, np.ones(1, bool),
                                 PERIOD_NS)


def test_a_trajectory_of_thousands_of_joints_does_not_multiply_the_output():
    """`MAX_OUTPUT_VALUES` bounds points x joints: each joint is a column of every field."""
    from flexlink_shaper.trajectory_shaping import MAX_OUTPUT_VALUES

    n_joints = 20_000
    names = tuple(f'j{i}' for i in range(n_joints))
    raw = RawTrajectory.from_points(names, 0, [([0.0] * n_joints, [], [], 0),
                                               ([1.0] * n_joints, [], [], 10**9)])
    with pytest.raises(TrajectoryError, match=rf'^joint_names: {n_joints} joints .* more than '
                                              rf'{MAX_OUTPUT_VALUES}$'):
        TrajectoryShaper().shape(raw, 0, SHAPER, np.ones(n_joints, bool), PERIOD_NS)
    few = RawTrajectory.from_points(names[:6], 0, [([0.0] * 6, [], [], 0),
                                                   ([1.0] * 6, [], [], 10**9)])
    out = TrajectoryShaper().shape(few, 0, SHAPER, np.ones(6, bool), PERIOD_NS)
    assert out.positions.shape[1] == 6


def test_a_chain_of_replacements_stays_continuous():
    """Three replanned trajectories, each from the raw state at its arrival (cubic)."""
    t, p, v, _ = _waypoints('cubic')
    arrivals_ns = [START_NS, START_NS + 500_000_000, START_NS + 1_100_000_000]
    coarse, fine = TrajectoryShaper(), TrajectoryShaper()
    spline = None
    previous = None
    for k, now_ns in enumerate(arrivals_ns):
        target = p * (1.0 - 0.4 * k)
        pk, vk = target.copy(), v * (1.0 - 0.4 * k)
        if spline is not None:  # start at the raw state now, as a replanner does
            state = spline.state((now_ns - START_NS) / NS_PER_S)
            pk[0], vk[0] = state[0], state[1]
        raw = _raw(t, pk, vk, None, start_ns=now_ns)
        out = coarse.shape(raw, now_ns, SHAPER, np.ones(3, bool), PERIOD_NS)
        if previous is not None:  # the previous output's motion at this arrival
            i = int(np.flatnonzero(previous.start_ns + previous.times_from_start_ns
                                   == now_ns)[0])
            assert_allclose(out.positions[0], previous.positions[i], rtol=0, atol=1e-12)
            assert_allclose(out.velocities[0], previous.velocities[i], rtol=0, atol=1e-12)
        previous = fine.shape(raw, now_ns, SHAPER, np.ones(3, bool), 1_000_000)
        points = raw.waypoints(START_NS)
        spline = JointSpline.from_waypoints(points) if spline is None else \
            spline.splice((now_ns - START_NS) / NS_PER_S, points)
    assert np.array_equal(out.positions[-1], target[-1])  # the last one ends exactly
