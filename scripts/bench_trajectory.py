"""flexlink bench-trajectory: time the trajectory shaper on a long, dense trajectory.

A 10 s, 6-joint trajectory with waypoints at 1 kHz (10 001 waypoints with positions,
velocities and accelerations: quintic segments) is shaped by the core trajectory_shaper_node
runs (`flexlink_shaper.trajectory_shaping.TrajectoryShaper.shape`), with the node's default
shaper (EI2 at 1.46 Hz) and a two-mode one, at output sample periods of 10 ms (the node's
default) and 1 ms. The best and median of ``--repeat`` runs are printed with their ratio to
the 50 ms target, and, as the baseline measured in the same run, the ratio to building and
evaluating the raw trajectory alone (the controller's interpolation, no shaping) on the same
grid. Times are CPU times of this process (best / median); wall-clock times follow (on a busy
machine they include the time other processes ran). Exit status 1 if the best CPU time of the
node's defaults (EI2, 10 ms) exceeds the target; the other cases are for comparison.
"""

import argparse
import statistics
import sys
import time
from collections.abc import Callable

import numpy as np
from flexlink_shaper.shapers import Shaper, design_multimode
from flexlink_shaper.trajectory_interpolation import JointSpline
from flexlink_shaper.trajectory_shaping import NS_PER_S, RawTrajectory, TrajectoryShaper

TARGET_S = 0.050  # the shaping of one such trajectory must not take longer [s]
DURATION_S = 10.0  # trajectory length [s]
WAYPOINT_RATE_HZ = 1000.0  # waypoint rate of the benchmark trajectory [Hz]
N_JOINTS = 6
DEFAULT_CASE = 'ei2 1.46 Hz'  # the node's default shaper


def benchmark_trajectory() -> RawTrajectory:
    """Return the benchmark trajectory: smooth, each joint at its own frequency, rest to rest."""
    t = np.arange(round(DURATION_S * WAYPOINT_RATE_HZ) + 1) / WAYPOINT_RATE_HZ
    w = 2.0 * np.pi / DURATION_S * np.arange(1, N_JOINTS + 1)  # [rad/s]
    phase = w[None, :] * t[:, None]
    p = 0.5 * (1.0 - np.cos(phase))
    v = 0.5 * w * np.sin(phase)
    a = 0.5 * w * w * np.cos(phase)
    points = [(p[k], v[k], a[k], round(t[k] * NS_PER_S)) for k in range(t.size)]
    return RawTrajectory.from_points([f'joint_{j + 1}' for j in range(N_JOINTS)], 0, points)


def _timed(run: Callable[[], object], repeat: int) -> tuple[list[float], list[float]]:
    """Return the wall-clock and CPU times of `repeat` runs [s].

    CPU time is this process's: the time a busy machine gave other processes is not in it.
    """
    wall, cpu = [], []
    for _ in range(repeat):
        start, start_cpu = time.perf_counter(), time.process_time()
        run()
        wall.append(time.perf_counter() - start)
        cpu.append(time.process_time() - start_cpu)
    return wall, cpu


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print one line per case."""
    parser = argparse.ArgumentParser(prog='flexlink bench-trajectory',
                                     description=__doc__.splitlines()[0].split(': ', 1)[1])
    parser.add_argument('--repeat', type=int, default=20, help='runs per case (default 20)')
    args = parser.parse_args(argv)
    raw = benchmark_trajectory()
    shapers: dict[str, Shaper] = {
        DEFAULT_CASE: design_multimode('ei2', [1.46]),
        'ei2 x zvd 1.46 + 9.15 Hz': design_multimode(['ei2', 'zvd'], [1.46, 9.15]),
    }
    mask = np.ones(N_JOINTS, dtype=np.bool_)
    print(f'{DURATION_S:g} s, {N_JOINTS} joints, {raw.times_from_start_ns.size} waypoints '
          f'(quintic); target {TARGET_S * 1e3:g} ms; best / median of {args.repeat}')
    failed = False
    for period_s in (0.01, 0.001):
        period_ns = round(period_s * NS_PER_S)
        grid_s = np.arange(0.0, DURATION_S, period_s)

        def baseline(grid_s: np.ndarray = grid_s) -> None:
            JointSpline.from_waypoints(raw.waypoints(0)).evaluate(grid_s)

        base = min(_timed(baseline, args.repeat)[1])
        for name, shaper in shapers.items():
            def shape(shaper: Shaper = shaper, period_ns: int = period_ns) -> None:
                TrajectoryShaper().shape(raw, 0, shaper, mask, period_ns)

            wall, cpu = _timed(shape, args.repeat)
            best = min(cpu)
            if period_s == 0.01 and name == DEFAULT_CASE:
                failed |= best > TARGET_S
            print(f'period {period_s * 1e3:g} ms, {name} ({shaper.times_s.size} impulses): '
                  f'CPU {best * 1e3:.1f} / {statistics.median(cpu) * 1e3:.1f} ms = '
                  f'{best / TARGET_S:.2f} x target, {best / base:.2f} x the raw evaluation '
                  f'({base * 1e3:.1f} ms); wall {min(wall) * 1e3:.1f} / '
                  f'{statistics.median(wall) * 1e3:.1f} ms')
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())
