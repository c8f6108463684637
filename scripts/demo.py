"""flexlink demo: the paper's Fig. 7 through real ROS 2 processes, recorded, analysed, compared.

Shin & Rhim (2015), sec. 5: a κ = 0.10 fork (L = 1.8 m) accelerates along its axis with a ramp to
10.576 m/s² (1.08 g) in 1 s, then holds. Three runs, one after the other (the processes of
each start while the one before goes), each in its own namespace and on its own clock: no
shaper, ZV on the first two modes, two-hump EI with V = 0.001 on the first two modes (design
frequencies: the model's base frequencies ω1,b, ω2,b, as in the paper). Each run
is command_generator -> shaper_node -> sim_node with the recorder on every topic
(:mod:`flexlink_tools.ros_pipeline`), on simulated time, in lockstep (sim_node steps no
further than the newest command), as fast as the nodes keep up with at most
``--real-time-factor``. Each bag is analysed like ``scripts/flexlink analyze`` does, in worker
processes while the next run goes, next to the pure-core twin of the same run
(``scripts/flexlink simulate``), and checked against the paper's claims: EI leaves less
than 10 % of the unshaped residual vibration, and less than ZV. With ``--two-hosts`` every case
runs a second time across two network namespaces joined by a veth pair, shaper_node on one
"host" and the rest on the other (:func:`flexlink_tools.ros_pipeline.run_across_hosts`), and
its residual is shown next to the one-host figure.
With ``--interface`` the command travels as a velocity (``twist``: TwistStamped on
cmd_vel_raw / cmd_vel, sim_node differentiating it) or as one joint trajectory
(``trajectory``: trajectory_shaper_node between joint_trajectory_raw and joint_trajectory)
instead of an acceleration (``accel``, the default); the table and the claims are the same, and
the pure-core twin is the acceleration one (:mod:`flexlink_tools.command_interfaces`).
"""

import datetime
import json
import multiprocessing
import os
import sys
from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from analyze import load_run
from cli_common import OneLineArgumentParser, save_figure
from flexlink_shaper.config import (
    ShaperConfig,
    build_shaper,
    config_from_params,
    import_design_libraries,
)
from flexlink_sim.beam import BeamModel
from flexlink_sim.config import SimConfig, beam_model_from_config
from flexlink_tools.analysis import RunMetrics, analyze_run
from flexlink_tools.command_interfaces import DEFAULT_INTERFACE, INTERFACES
from flexlink_tools.errors import FlexlinkError
from flexlink_tools.generator_config import GeneratorConfig
from flexlink_tools.loss_tally import lost_by_topic
from flexlink_tools.netns import NamespaceError, TwoHosts
from flexlink_tools.profiles import Profile
from flexlink_tools.ros_pipeline import (
    RunSpec,
    real_time_factor,
    run_across_hosts,
    run_in_sequence,
)
from flexlink_tools.ros_retune_demo import demo as retune_demo
from flexlink_tools.simulation import run_pipeline
from plot import DPI, PlotRun, draw_runs, load_plot_run

ROOT = Path(__file__).resolve().parent.parent
EI_TOLERANCE = 0.001  # the paper's V for the two-hump EI shaper (sec. 5)
PAPER_EI_MAX_RATIO = 0.10  # "less than 10 % of the original amplitude" (sec. 6)
RESIDUAL_WINDOW_S = 10.0  # residual measured over 10 s after the shaped command settles [s]
MARGIN_S = 0.5  # recorded beyond the window's end [s]
DEFAULT_REAL_TIME_FACTOR = 10.0  # lockstep keeps the result independent of it [-]
# A finished run's bag is read and analysed in a worker process while the next run goes: the
# runs mostly wait on their nodes, the analysis is CPU work. One: each worker pays for its own
# imports of matplotlib and scipy, and one keeps up with the runs (docs/design/test_suite.md).
ANALYSIS_WORKERS = 1
# In lockstep sim_node's clock leads the newest command by input_delay_s; the generator polls
# that clock every command period of wall time, so the lead bounds the speed: at most
# input_delay_s of simulated time per poll. shaper_node must not read that lead, or a stall
# of its own, as the end of the stream: after max_interp_gap_s of silence on its clock it
# starts the provisional tail, and sim_node in lockstep steps through the tail's stamps, so
# the inputs answered after it apply late (for a velocity, catastrophically: its difference
# quotient is the acceleration). On simulated time at 10x a 0.2 s stall of the node (105
# inputs left in its queue, seen under load) is 2 s: the gap stays far above that. The
# commands are 10 ms apart, so the gap changes nothing of the shaping itself
# (trajectory_shaper_node shapes the whole trajectory at once and has no such gap).
# For the same reason the stamp check: shaper_node's clock is the newest /clock its executor
# has handed to rclpy's time source, and a 0.1 s stall of that at 10x is 1 s of simulated
# time, the default stamp_tolerance_s; a command stamped 1.01 s ahead of a stale clock was
# seen dropped (and EI's residual with it). 10 s still tells the simulated time base from
# wall time (some 1.8e9 s apart), which is what the check is for.
LOCKSTEP_SIM = {'input_delay_s': 0.2}  # [s]
LOCKSTEP_SHAPER = {'max_interp_gap_s': 5.0, 'stamp_tolerance_s': 10.0}  # [s]
TWO_HOSTS_DIR = 'two-hosts'  # run folder's subfolder of the bags recorded across two hosts
COMPARISON_PNG = 'comparison.png'  # the figure of the runs overlaid, in the run folder


@dataclass(frozen=True)
class Case:
    """One run of the demo: a name (namespace, bag folder) and shaper parameters."""

    name: str
    label: str
    shaper: dict[str, object]


def cases(base_hz: list[float]) -> list[Case]:
    """Return the paper's three cases, designed at the fork's base frequencies [Hz]."""
    modes = {'frequencies_hz': base_hz, 'damping_ratios': [0.0]}
    return [
        Case('none', 'no shaper', {'shaper_type': 'none'}),
        Case('zv', 'ZV, modes 1+2', {'shaper_type': 'zv', **modes}),
        Case('ei2', f'two-hump EI (V = {EI_TOLERANCE}), modes 1+2',
             {'shaper_type': 'ei2', 'vibration_tolerance': EI_TOLERANCE, **modes}),
    ]


@dataclass(frozen=True)
class Scenario:
    """The paper's Fig. 7: the fork, the raw command, the cases, the recorded span.

    Attributes
    ----------
    sim_config : SimConfig
        sim_node's defaults: the κ = 0.10 fork.
    model : BeamModel
        Its model.
    base_hz : list of float
        ω_n,b / 2π of its modes [Hz], the shapers' design frequencies.
    generator : GeneratorConfig
        command_generator's defaults: the ramp to 10.576 m/s² in 1 s, then held.
    profile : Profile
        That ramp.
    cases : list of Case
        The three runs.
    record_s : float
        Simulated time recorded per run from the motion start [s]: the ramp, the longest
        shaper, the residual window and a margin.
    """

    sim_config: SimConfig
    model: BeamModel
    base_hz: list[float]
    generator: GeneratorConfig
    profile: Profile
    cases: list[Case]
    record_s: float


def scenario() -> Scenario:
    """Return the demo's scenario (the nodes' defaults are the paper's Fig. 7)."""
    sim_config = SimConfig()
    model = beam_model_from_config(sim_config)
    base_hz = [float(f) for f in model.base_frequencies_hz]
    generator = GeneratorConfig()
    profile = generator.make_profile()
    runs = cases(base_hz)
    longest_s = max(build_shaper(shaper_config(c.shaper)).duration_s for c in runs)
    record_s = profile.end_s + longest_s + RESIDUAL_WINDOW_S + MARGIN_S
    return Scenario(sim_config, model, base_hz, generator, profile, runs, record_s)


def run_spec(case: Case, interface: str, record_s: float, real_time_factor: float) -> RunSpec:
    """Return the closed-loop run of `case` on `interface`, in lockstep."""
    streaming = INTERFACES[interface].shaper_executable == 'shaper_node'
    return RunSpec(case.name, shaper={**case.shaper, **(LOCKSTEP_SHAPER if streaming else {})},
                   sim=LOCKSTEP_SIM, record_s=record_s, real_time_factor=real_time_factor,
                   interface=interface)


@dataclass(frozen=True)
class Row:
    """One case's results.

    Attributes
    ----------
    case : Case
        The case.
    bag : Path
        Its bag folder.
    delay_s : float
        The shaper's duration [s].
    live, twin : RunMetrics
        Measures of the bag and of the pure-core twin.
    plotted : PlotRun
        Its curves.
    across : RunMetrics or None
        Measures of the run across two hosts; None without ``--two-hosts``.
    """

    case: Case
    bag: Path
    delay_s: float
    live: RunMetrics
    twin: RunMetrics
    plotted: PlotRun
    across: RunMetrics | None


def progress_bar(label: str, index: int, total: int) -> Callable[[float], None]:
    """Return a progress callback: a redrawn line on a terminal, else a line per quarter."""
    tty = sys.stderr.isatty()
    step = 1 if tty else 25  # [%]
    shown = [-1]

    def show(fraction: float) -> None:
        percent = int(100 * fraction) // step * step
        if percent == shown[0]:
            return
        shown[0] = percent
        filled = round(30 * percent / 100)
        bar = (f'  [{index}/{total}] {label:<38} |{"#" * filled}{"." * (30 - filled)}| '
               f'{percent:3d} %')
        sys.stderr.write(f'\r{bar}' if tty else f'{bar}\n')
        sys.stderr.flush()
    return show


def main(argv: list[str] | None = None) -> int:
    """Run the demo; return the exit status (1 if a claim of the paper did not hold)."""
    parser = OneLineArgumentParser(prog='flexlink demo', description=__doc__.splitlines()[0])
    parser.add_argument('-o', '--out', type=Path, default=None,
                        help='run folder to create (default runs/demo-<date>-<time>)')
    parser.add_argument('--real-time-factor', type=float, default=DEFAULT_REAL_TIME_FACTOR,
                        help='simulated seconds per wall second, an upper bound: in lockstep '
                             'the nodes set the pace (default %(default)g)')
    parser.add_argument('--interface', choices=sorted(INTERFACES), default=DEFAULT_INTERFACE,
                        help='how the command travels: accel (AccelStamped), twist '
                             '(TwistStamped velocity) or trajectory (one JointTrajectory '
                             'through trajectory_shaper_node); default %(default)s')
    parser.add_argument('--two-hosts', action='store_true',
                        help='also run every case across two network namespaces joined by a '
                             'veth pair: shaper_node on one, the rest on the other (root only)')
    parser.add_argument('--auto-retune', action='store_true',
                        help='instead: a panel goes on the fork mid-run and identifier_node '
                             'retunes shaper_node (flexlink_tools.ros_retune_demo)')
    parser.add_argument('--in-process', action='store_true',
                        help="run each pipeline's nodes in threads of this process, not a "
                             'process each: the same runs for less CPU, their log lines '
                             'here (the two-hosts runs stay in their namespaces)')
    args = parser.parse_args(argv)
    if not args.real_time_factor > 0.0:
        parser.error(f'--real-time-factor must be > 0, got {args.real_time_factor}')
    if args.interface != DEFAULT_INTERFACE and (args.two_hosts or args.auto_retune):
        parser.error(f'--interface {args.interface} does not go with --two-hosts or '
                     f'--auto-retune, which run the {DEFAULT_INTERFACE} interface only')
    out = args.out or ROOT / 'runs' / datetime.datetime.now().strftime('demo-%Y%m%d-%H%M%S')
    if out.exists():
        msg = f'flexlink demo: {out} exists already, not overwriting'
        raise SystemExit(msg)
    if args.auto_retune:
        try:
            return retune_demo(out, args.real_time_factor,
                               progress_bar('auto-retune run', 1, 1), args.in_process)
        except FlexlinkError as err:
            msg = f'flexlink demo --auto-retune: {err}'
            raise SystemExit(msg) from None
    demo = scenario()
    generator = demo.generator
    print(f'flexlink demo: Shin & Rhim (2015) Fig. 7 — kappa = {demo.sim_config.kappa}, ramp '
          f'to {generator.accel_mps2} m/s^2 in {generator.ramp_s} s, then hold')
    pace = real_time_factor(run_spec(demo.cases[0], args.interface, demo.record_s,
                                     args.real_time_factor))
    print(f'  fork base frequencies {demo.base_hz[0]:.4f} Hz, {demo.base_hz[1]:.4f} Hz; '
          f'{demo.record_s:.1f} s simulated per run at up to {pace:g}x real time')
    print(f'  interface {args.interface}: {_pipeline_text(args.interface)}')
    hosts = None
    if args.two_hosts:
        try:
            hosts = TwoHosts()
        except NamespaceError as err:
            msg = f'flexlink demo: --two-hosts: {err}'
            raise SystemExit(msg) from None
        print(f'  two hosts: network namespaces {hosts.a.name} ({hosts.a.address}: command '
              f'generator, sim_node, recorder) and {hosts.b.name} ({hosts.b.address}: '
              'shaper_node), joined by a veth pair')
    print(f'  writing to {out}')
    out.mkdir(parents=True)
    try:
        rows = _run_cases(demo, args.interface, args.real_time_factor, out, hosts,
                          args.in_process)
    except FlexlinkError as err:
        sys.stderr.write('\n')
        msg = f'flexlink demo: {err}'
        raise SystemExit(msg) from None
    return report(out, rows)


def _pipeline_text(interface: str) -> str:
    """Return the run's topic chain on `interface`, for the header."""
    i = INTERFACES[interface]
    return (f'command_generator -> {i.raw_topic} -> {i.shaper_executable} -> '
            f'{i.shaped_topic} -> sim_node ({i.msgtype.rsplit("/", 1)[-1]})')


def _run_cases(demo: Scenario, interface: str, real_time_factor: float, out: Path,
               hosts: TwoHosts | None, in_process: bool = False) -> list[Row]:
    """Run every case (and across `hosts` if given), analysing in workers; return the rows.

    ``in_process``: the one-host runs' nodes in threads of this process (`run_in_sequence`).

    Raises
    ------
    FlexlinkError
        If a run or an analysis fails.
    """
    runs = demo.cases
    total = len(runs) * (1 if hosts is None else 2)
    workers = ProcessPoolExecutor(ANALYSIS_WORKERS, initializer=_load_libraries,
                                  mp_context=multiprocessing.get_context('spawn'))
    for _ in range(ANALYSIS_WORKERS):  # the workers start, and load, while the first run goes
        workers.submit(int)
    pending: list[tuple[Case, Path, Future[tuple[float, RunMetrics, RunMetrics]],
                        Future[PlotRun], Future[RunMetrics] | None]] = []
    specs = [run_spec(case, interface, demo.record_s, real_time_factor) for case in runs]
    # each run's processes start while the one before goes
    bags = run_in_sequence(specs, out, lambda i: progress_bar(runs[i].label, i + 1, total),
                           in_process)
    try:
        for i, (case, spec, bag) in enumerate(zip(runs, specs, bags, strict=True), 1):
            _end_bar()
            analysis = workers.submit(analyse, bag, demo.model, demo.profile, case.shaper)
            plotted = workers.submit(load_plot_run, bag, case.label)
            across = None
            if hosts is not None:
                bar = progress_bar(f'{case.label}, two hosts', len(runs) + i, total)
                across = workers.submit(measure, run_across_hosts(
                    spec, out / TWO_HOSTS_DIR, hosts, _domain_id(), bar))
                _end_bar()
            pending.append((case, bag, analysis, plotted, across))
        rows = [Row(case, bag, *analysis.result(), plotted.result(),
                    None if across is None else across.result())
                for case, bag, analysis, plotted, across in pending]
        workers.submit(save_comparison, [row.plotted for row in rows],
                       out / COMPARISON_PNG).result()
        return rows
    finally:
        bags.close()  # stops a run started but not finished
        workers.shutdown(cancel_futures=True)
        if hosts is not None:
            hosts.close()


def _load_libraries() -> None:
    """Import what the workers' jobs need (scipy's, matplotlib's start-up), once per worker."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot
    import scipy.linalg  # noqa: F401  (the twin's beam model)

    import_design_libraries()  # the twin's shaper


def save_comparison(plotted: list[PlotRun], png: Path) -> Path:
    """Draw the runs overlaid and write the figure to `png`. Runs in a worker process."""
    return save_figure(draw_runs(plotted, 'Shin & Rhim (2015) Fig. 7 through ROS 2: kappa = '
                                          '0.10, ramp to 1.08 g'), png, dpi=DPI)


def measure(bag: Path) -> RunMetrics:
    """Return the measures of the run in `bag` (as ``scripts/flexlink analyze``)."""
    return analyze_run(load_run(bag).record).metrics


def analyse(bag: Path, model: BeamModel, profile: Profile,
            shaper_params: dict[str, object]) -> tuple[float, RunMetrics, RunMetrics]:
    """Return (shaper duration [s], metrics of the bag, metrics of the pure-core twin).

    The twin is ``model`` under ``profile`` through the shaper (the acceleration interface,
    whatever the bag's). Runs in a worker process.
    """
    shaper = build_shaper(shaper_config(shaper_params))
    twin = run_pipeline(model, profile, shaper)
    return shaper.duration_s, measure(bag), twin.metrics


def _end_bar() -> None:
    if sys.stderr.isatty():
        sys.stderr.write('\n')


def _domain_id() -> int:
    """Return the ROS domain of this run: ROS_DOMAIN_ID, default 0."""
    text = os.environ.get('ROS_DOMAIN_ID', '0')
    if not text.isdigit():
        msg = f'ROS_DOMAIN_ID must be a non-negative integer, got {text!r}'
        raise FlexlinkError(msg)
    return int(text)


def shaper_config(shaper_params: dict[str, object]) -> ShaperConfig:
    """Return the ShaperConfig of shaper node parameters (lists become tuples)."""
    return config_from_params({k: tuple(v) if isinstance(v, list) else v
                               for k, v in shaper_params.items()})


def report(out: Path, rows: list[Row]) -> int:
    """Print the table, check the paper's claims, write the files; return the exit status."""
    none_m = rows[0].live.residual_p2p_m
    two_hosts = rows[0].across is not None
    lines = [f'{"case":<36}{"delay [s]":>10}{"residual [mm]":>15}{"vs none":>9}'
             f'{"simulate [mm]":>15}{"w1/w1b range":>16}'
             + (f'{"two hosts [mm]":>16}' if two_hosts else '')]
    summary: list[dict[str, object]] = []
    for row in rows:
        live, twin, across = row.live, row.twin, row.across
        ratio = live.residual_p2p_m / none_m
        lines.append(f'{row.case.label:<36}{row.delay_s:>10.3f}'
                     f'{1e3 * live.residual_p2p_m:>15.4f}{100 * ratio:>8.2f}%'
                     f'{1e3 * twin.residual_p2p_m:>15.4f}'
                     f'{_ratio(live.freq_ratio_min):>9}-{_ratio(live.freq_ratio_max)}'
                     + (f'{1e3 * across.residual_p2p_m:>16.4f}' if across else ''))
        entry: dict[str, object] = {
            'case': row.case.name, 'label': row.case.label, 'bag': str(row.bag),
            'shaper_duration_s': row.delay_s, 'residual_p2p_m': live.residual_p2p_m,
            'ratio_to_unshaped': ratio, 'simulate_residual_p2p_m': twin.residual_p2p_m,
            'freq_ratio_min': live.freq_ratio_min, 'freq_ratio_max': live.freq_ratio_max,
            'motion_start_s': live.motion_start_s, 'window_start_s': live.window_start_s}
        if across is not None:
            entry.update(two_hosts_residual_p2p_m=across.residual_p2p_m,
                         two_hosts_bag=str(out / TWO_HOSTS_DIR / row.case.name))
        summary.append(entry)
    by_name = {row.case.name: row.live.residual_p2p_m for row in rows}
    claims = [
        (f'EI leaves <= {100 * PAPER_EI_MAX_RATIO:.0f} % of the unshaped residual',
         by_name['ei2'] <= PAPER_EI_MAX_RATIO * none_m),
        ('EI leaves less than ZV (the frequency moves during the motion)',
         by_name['ei2'] < by_name['zv']),
    ]
    # A residual read off fewer samples than the run had is not the run's: the recorder must
    # have every link_state (its metadata.yaml counts what the middleware lost on the way).
    recorded = [row.bag for row in rows] + [out / TWO_HOSTS_DIR / row.case.name
                                            for row in rows if row.across is not None]
    lost = sum(n for bag in recorded for topic, n in lost_by_topic(bag).items()
               if topic.endswith('/link_state'))
    claims.append((f'the recorder got every link_state of every run ({lost} lost)', lost == 0))
    agree = max(abs(row.live.residual_p2p_m / row.twin.residual_p2p_m - 1) for row in rows)
    lines += ['', "the paper's claims (sec. 5-6), and the recording:"]
    lines += [f'  [{"ok" if held else "FAILED"}] {text}' for text, held in claims]
    lines.append(f'  ROS pipeline vs pure-core simulate: residuals agree within '
                 f'{100 * agree:.2f} %')
    if two_hosts:
        apart = max(abs(row.across.residual_p2p_m / row.live.residual_p2p_m - 1)
                    for row in rows if row.across is not None)
        lines.append(f'  two hosts (shaper_node across a veth) vs one host: residuals agree '
                     f'within {100 * apart:.2f} %')
    table = '\n'.join(lines)
    print()
    print(table)
    png = out / COMPARISON_PNG  # drawn by _run_cases
    (out / 'summary.txt').write_text(table + '\n')
    (out / 'summary.json').write_text(json.dumps(
        {'runs': summary, 'claims': [{'claim': t, 'held': h} for t, h in claims]}, indent=2))
    print()
    print('wrote:')
    bags = [s[key] for key in ('bag', 'two_hosts_bag') for s in summary if key in s]
    for path in [*bags, png, out / 'summary.txt', out / 'summary.json']:
        print(f'  {path}')
    return 0 if all(held for _, held in claims) else 1


def _ratio(value: float | None) -> str:
    """Return a frequency ratio [-] with 4 decimals, or '?' without frequencies."""
    return '?' if value is None else f'{value:.4f}'


if __name__ == '__main__':
    sys.exit(main())
