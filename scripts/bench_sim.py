"""Benchmark of the beam simulator: steps per second as ratios to real time, solve_ivp check.

Examples
--------
    scripts/flexlink bench-sim                       # N = 2 and 8, dt = 1 ms, the node at 50x
    scripts/flexlink bench-sim --modes 2 --node-real-time-factor 20 50 100

1. The core. Runs N modes at ``--dt-s`` on two profiles:

   - ``ramp-hold``: a move whose acceleration ramps up, holds, ramps down, coasts, decelerates
     the same way and rests; the acceleration changes every sample on the ramps;
   - ``constant``: a constant acceleration.

   For each it times the per-step path (`BeamModel.step` and `BeamModel.outputs` in a Python
   loop, what sim_node does for a few steps per tick; on a fresh model built before the clock
   starts, so every distinct acceleration pays its first transition) and the batch path
   (`BeamModel.simulate`, what sim_node does for a longer batch), and integrates the same
   equations (`BeamModel.state_derivative`) with `scipy.integrate.solve_ivp` (RK45,
   rtol = 1e-6, one call over the whole profile with the piecewise-constant acceleration looked
   up per sample). It prints each path's rate as a
   ratio to real time (simulated seconds per wall second), its speed against that solve_ivp
   run and the largest tip-deflection difference, and states whether the goals hold: batch
   >= 20x faster than solve_ivp, >= 500x real time at N = 2. Timings are the best of a few
   repeats, all in this one run.
2. The node (``--node-real-time-factor``, 0 to skip): sim_node, the installed executable, as
   the time source at each factor (500 Hz steps, no lockstep, no command), in a ROS domain of
   its own. Over ``--node-window-s`` of wall time it reports the simulated time /clock
   advanced per wall second (the factor achieved) and the node's CPU time per wall second
   (from /proc: 1.0 = one core busy).

Nothing is asserted.
"""

import argparse
import math
import os
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from cli_common import OneLineArgumentParser, cpu_time_s
from flexlink_sim.beam import BeamModel, BeamSpec, ModalState
from flexlink_sim.beam_spec import MAX_NUM_MODES
from flexlink_sim.config import PARAMS_BY_NAME, SimConfig
from numpy.typing import NDArray
from ros_isolation import loopback_domain_env
from scipy.integrate import solve_ivp

DT_S = 1e-3
MODE_COUNTS = (2, 8)
DAMPING_RATIO = 0.02
#: The paper's ≈1.08 g (Fig. 7 ramp amplitude) [m/s^2].
PEAK_ACCEL_MPS2 = 10.576
CONSTANT_ACCEL_MPS2 = 5.0
SOLVE_IVP_RTOL = 1e-6
SOLVE_IVP_ATOL_M = 1e-9
SPEEDUP_GOAL = 20.0
REAL_TIME_GOAL = 500.0
REPEATS = 3
NODE_REAL_TIME_FACTORS = (50.0,)
NODE_WINDOW_S = 5.0  # wall time the node's rates are measured over [s]
NODE_START_TIMEOUT_S = 30.0  # wall time allowed for the node's first /clock [s]
NS_PER_S = 1_000_000_000
#: Shortest ramp-hold segment [s]: a step no longer than it keeps every segment sampled.
SHORTEST_SEGMENT_S = 0.5


def ramp_hold_profile_mps2(dt_s: float) -> NDArray[np.float64]:
    """Return the ramp-hold acceleration profile [m/s^2], one value per step (8 s).

    Its segments last `SHORTEST_SEGMENT_S` or more: `dt_s` must not exceed that.
    """

    def segment(start: float, end: float, duration_s: float) -> NDArray[np.float64]:
        count = round(duration_s / dt_s)
        return np.linspace(start, end, count, endpoint=False)

    peak = PEAK_ACCEL_MPS2
    pieces = [
        segment(0.0, 0.0, 0.5),
        segment(0.0, peak, 0.5),
        segment(peak, peak, 1.0),
        segment(peak, 0.0, 0.5),
        segment(0.0, 0.0, 1.0),
        segment(0.0, -peak, 0.5),
        segment(-peak, -peak, 1.0),
        segment(-peak, 0.0, 0.5),
        segment(0.0, 0.0, 2.5),
    ]
    return np.concatenate(pieces)


def best_time_s(run: Callable[[Any], object], repeats: int = REPEATS,
                prepare: Callable[[], object] = lambda: None) -> float:
    """Return the shortest wall time [s] of `repeats` calls ``run(prepare())``.

    `prepare` runs before the clock starts (a fresh model, say).
    """
    best = float('inf')
    for _ in range(repeats):
        argument = prepare()
        start = time.perf_counter()
        run(argument)
        best = min(best, time.perf_counter() - start)
    return best


def step_loop_tip_m(model: BeamModel, accels: NDArray[np.float64],
                    dt_s: float) -> NDArray[np.float64]:
    """Run the per-step path over `accels`; return the tip deflection [m] after each step.

    Per step what sim_node reads of a state: `BeamModel.outputs` (q, q̇, the tip values).
    """
    state: ModalState = model.static_state()
    tips: list[float] = []  # a list, as sim_node collects its rows (a numpy store per step
    # would cost a tenth of the step)
    for accel in accels.tolist():
        state = model.step(state, accel, dt_s)
        tips.append(model.outputs(state)[2])
    return np.array(tips)



def solve_ivp_tip_m(model: BeamModel, accels: NDArray[np.float64],
                    dt_s: float) -> NDArray[np.float64]:
    """Integrate the same profile with solve_ivp (rtol 1e-6); return tip deflection [m]."""
    state = model.static_state()
    last = accels.size - 1

    def rhs(t_s: float, z: NDArray[np.float64]) -> NDArray[np.float64]:
        return model.state_derivative(z, float(accels[min(int(t_s / dt_s), last)]))

    times_s = dt_s * np.arange(accels.size + 1)
    solution = solve_ivp(
        rhs,
        (0.0, float(times_s[-1])),
        np.concatenate([state.q_m, state.qd_mps]),
        method='RK45',
        t_eval=times_s,
        rtol=SOLVE_IVP_RTOL,
        atol=SOLVE_IVP_ATOL_M,
    )
    return np.asarray(solution.y[: model.num_modes].T @ model.matrices.tip_shape)


@dataclass
class Row:
    """One benchmark line."""

    modes: int
    profile: str
    path: str
    steps_per_s: float
    speedup: float | None = None
    tip_error_m: float | None = None
    vs_simulate_m: float | None = None


def bench_profile(model: BeamModel, name: str, accels: NDArray[np.float64], dt_s: float,
                  repeats: int) -> list[Row]:
    """Time step(), simulate() and solve_ivp on one profile; return the rows."""
    steps = accels.size
    result = model.simulate(accels, dt_s)
    batch_s = best_time_s(lambda _: model.simulate(accels, dt_s), repeats)
    # Fresh model per repeat for step(): a warm transition cache would hide the cost of the
    # first sight of each acceleration; built before the clock starts.
    spec = model.spec
    step_s = best_time_s(lambda fresh: step_loop_tip_m(fresh, accels, dt_s), repeats,
                         prepare=lambda: BeamModel(spec))
    step_tip_m = step_loop_tip_m(model, accels, dt_s)
    ivp_s = best_time_s(lambda _: solve_ivp_tip_m(model, accels, dt_s), repeats=1)
    ivp_tip_m = solve_ivp_tip_m(model, accels, dt_s)
    batch_error_m = float(np.abs(result.tip_deflection_m - ivp_tip_m).max())
    step_error_m = float(np.abs(step_tip_m - ivp_tip_m[1:]).max())
    consistency_m = float(np.abs(result.tip_deflection_m[1:] - step_tip_m).max())
    modes = model.num_modes
    return [
        Row(modes, name, 'step()', steps / step_s, ivp_s / step_s, step_error_m, consistency_m),
        Row(modes, name, 'simulate()', steps / batch_s, ivp_s / batch_s, batch_error_m),
        Row(modes, name, 'solve_ivp', steps / ivp_s),
    ]


def verdict(value: float, goal: float) -> str:
    """Return 'MET' or 'NOT MET' with the figure."""
    return f'{"MET" if value >= goal else "NOT MET"} ({value:,.0f}x, goal {goal:,.0f}x)'


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    """Return the options; refuse, in one line, settings the benchmark cannot honour."""
    parser = OneLineArgumentParser(prog='flexlink bench-sim',
                                   description=__doc__.splitlines()[0])
    parser.add_argument('--modes', type=int, nargs='+', default=list(MODE_COUNTS),
                        help='mode counts N to run (default %(default)s)')
    parser.add_argument('--dt-s', type=float, default=DT_S,
                        help='core step [s] (default %(default)g)')
    parser.add_argument('--repeats', type=int, default=REPEATS,
                        help='timings are the best of this many runs (default %(default)s)')
    parser.add_argument('--node-real-time-factor', type=float, nargs='+',
                        default=list(NODE_REAL_TIME_FACTORS),
                        help="sim_node's real_time_factor values to measure, 0 to skip the "
                             'node (default %(default)s)')
    parser.add_argument('--node-window-s', type=float, default=NODE_WINDOW_S,
                        help='wall time each node rate is measured over [s] '
                             '(default %(default)g)')
    args = parser.parse_args(argv)
    bad = [n for n in args.modes if not 1 <= n <= MAX_NUM_MODES]
    if bad:
        parser.error(f'--modes must be within 1..{MAX_NUM_MODES} (the limit of the model), '
                     f'got {bad[0]}')
    if not 0.0 < args.dt_s <= SHORTEST_SEGMENT_S:
        parser.error(f'--dt-s must be > 0 and <= {SHORTEST_SEGMENT_S} s (the shortest '
                     f'segment of the ramp-hold profile), got {args.dt_s}')
    if args.repeats < 1:
        parser.error(f'--repeats must be >= 1, got {args.repeats}')
    rtf = PARAMS_BY_NAME['real_time_factor']
    factors = [f for f in args.node_real_time_factor if f != 0.0]
    bad_rtf = [f for f in factors if not rtf.min_value <= f <= rtf.max_value]
    if bad_rtf:
        parser.error(f'--node-real-time-factor must be 0 (skip) or within the '
                     f'sim_node real_time_factor range {rtf.min_value}..{rtf.max_value}, '
                     f'got {bad_rtf[0]}')
    if not 0.5 <= args.node_window_s <= 600.0 or not math.isfinite(args.node_window_s):
        parser.error(f'--node-window-s must be within 0.5..600 s, got {args.node_window_s}')
    args.node_real_time_factor = factors
    return args


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark and print its figures."""
    args = parse_args(argv)
    dt_s = args.dt_s
    ramp = ramp_hold_profile_mps2(dt_s)
    constant = np.full(ramp.size, CONSTANT_ACCEL_MPS2)
    print(
        f'flexlink_sim benchmark: dt = {1e3 * dt_s:g} ms, {ramp.size} steps '
        f'({ramp.size * dt_s:g} s simulated) per run, damping ratio {DAMPING_RATIO}'
    )
    print(
        f"profiles: 'ramp-hold' (+/-{PEAK_ACCEL_MPS2} m/s^2, {np.unique(ramp).size} distinct "
        f"values), 'constant' ({CONSTANT_ACCEL_MPS2} m/s^2)"
    )
    print(
        f'solve_ivp: RK45 rtol={SOLVE_IVP_RTOL:g} atol={SOLVE_IVP_ATOL_M:g} m, one call per '
        "profile; 'tip err' is the largest tip-deflection difference against that run"
    )
    rows: list[Row] = []
    for modes in args.modes:
        model = BeamModel(BeamSpec(num_modes=modes, modal_damping_ratios=(DAMPING_RATIO,)))
        rows += bench_profile(model, 'ramp-hold', ramp, dt_s, args.repeats)
        rows += bench_profile(model, 'constant', constant, dt_s, args.repeats)
    header = (
        f'{"N":>2}  {"profile":<10} {"path":<11} {"steps/s":>12} {"real-time x":>12} '
        f'{"vs solve_ivp":>13} {"max |tip err| [m]":>18}'
    )
    print()
    print(header)
    for row in rows:
        speedup = f'{row.speedup:,.1f}x' if row.speedup is not None else '1.0x'
        error = f'{row.tip_error_m:.2e}' if row.tip_error_m is not None else '(reference)'
        print(
            f'{row.modes:>2}  {row.profile:<10} {row.path:<11} {row.steps_per_s:>12,.0f} '
            f'{row.steps_per_s * dt_s:>11,.1f}x {speedup:>13} {error:>18}'
        )
    print()
    for row in rows:
        if row.vs_simulate_m is not None:
            print(
                f'N = {row.modes} {row.profile}: step() and simulate() differ by at most '
                f'{row.vs_simulate_m:.1e} m at the tip'
            )
    if 2 in args.modes:
        print()
        print('goals (N = 2):')
        for profile in ('ramp-hold', 'constant'):
            for path in ('simulate()', 'step()'):
                row = next(r for r in rows if (r.modes, r.profile, r.path) == (2, profile, path))
                print(
                    f'  {profile:<10} {path:<11} speed vs solve_ivp: '
                    f'{verdict(row.speedup or 0.0, SPEEDUP_GOAL)}; '
                    f'real time: {verdict(row.steps_per_s * dt_s, REAL_TIME_GOAL)}'
                )
    if args.node_real_time_factor:
        bench_node(args.node_real_time_factor, args.node_window_s)
    return 0


# ---------------------------------------------------------------------------- the node

def bench_node(factors: Sequence[float], window_s: float) -> None:
    """Run sim_node as the time source at each factor; print the factor achieved and CPU."""
    import rclpy
    from flexlink_tools.processes import RosProcess
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    rate_hz = SimConfig().publish_rate_hz
    print()
    print(f'sim_node (installed executable) as the time source, {rate_hz:g} Hz steps, '
          f'N = {SimConfig().num_modes}, no command, {window_s:g} s of wall time each:')
    print(f'  {"real_time_factor":>16} {"achieved x":>11} {"steps/s":>10} {"CPU [cores]":>12}')
    with loopback_domain_env() as env, tempfile.TemporaryDirectory() as logs:
        os.environ.update(env)  # this process's node and sim_node's, in the reserved domain
        for factor in factors:
            rclpy.init()
            node = rclpy.create_node('bench_sim_clock')
            executor = SingleThreadedExecutor()
            executor.add_node(node)
            latest: list[int] = []

            def on_clock(msg: Clock, latest: list[int] = latest) -> None:
                latest.append(msg.clock.sec * NS_PER_S + msg.clock.nanosec)

            node.create_subscription(
                Clock, '/clock', on_clock,
                QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
            proc = RosProcess('flexlink_sim', 'sim_node',
                              ['-p', 'publish_clock:=true', '-p', f'real_time_factor:={factor!r}'],
                              Path(logs) / f'sim_node-{factor:g}.log')
            try:
                deadline = time.monotonic() + NODE_START_TIMEOUT_S
                while not latest and time.monotonic() < deadline and proc.running():
                    executor.spin_once(timeout_sec=0.05)
                if not latest:
                    print(f'  {factor:>16g} sim_node published no /clock within '
                          f'{NODE_START_TIMEOUT_S:g} s: {proc.log()[-300:]!r}')
                    continue
                clock0_ns, wall0_s, cpu0_s = latest[-1], time.monotonic(), cpu_time_s(
                    proc.popen.pid)
                while time.monotonic() < wall0_s + window_s:
                    executor.spin_once(timeout_sec=0.05)
                wall_s = time.monotonic() - wall0_s
                cpu_s = cpu_time_s(proc.popen.pid) - cpu0_s
                achieved = (latest[-1] - clock0_ns) / NS_PER_S / wall_s
                print(f'  {factor:>16g} {achieved:>10.1f}x {achieved * rate_hz:>10,.0f} '
                      f'{cpu_s / wall_s:>12.2f}')
            finally:
                proc.stop()
                executor.shutdown()
                node.destroy_node()
                rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
