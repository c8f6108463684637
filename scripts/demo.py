"""flexlink demo: the paper's Fig. 7 through real ROS 2 processes, recorded, analysed, compared.

Shin & Rhim (2015), sec. 5: a κ = 0.10 fork (L = 1.8 m) accelerates along its axis with a ramp to
10.576 m/s² (1.08 g) in 1 s, then holds. Three runs, one after the other, each in its own
namespace: no shaper, ZV on the first two modes, two-hump EI with V = 0.001 on the first two
modes (design frequencies: the model's base frequencies ω1,b, ω2,b, as in the paper). Each run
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
"""

import datetime
import json
import multiprocessing
import os
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from analyze import load_run
from cli_common import OneLineArgumentParser, save_figure
from flexlink_shaper.config import ShaperConfig, build_shaper
from flexlink_sim.beam import BeamModel
from flexlink_sim.config import SimConfig, beam_model_from_config
from flexlink_tools.analysis import RunMetrics, analyze_run
from flexlink_tools.errors import FlexlinkError
from flexlink_tools.generator_config import GeneratorConfig
from flexlink_tools.netns import NamespaceError, TwoHosts
from flexlink_tools.profiles import Profile
from flexlink_tools.ros_pipeline import RunSpec, run_across_hosts, run_closed_loop
from flexlink_tools.ros_retune_demo import demo as retune_demo
from flexlink_tools.simulation import run_pipeline
from plot import DPI, draw_runs, load_plot_run

ROOT = Path(__file__).resolve().parent.parent
EI_TOLERANCE = 0.001  # the paper's V for the two-hump EI shaper (sec. 5)
PAPER_EI_MAX_RATIO = 0.10  # "less than 10 % of the original amplitude" (sec. 6)
RESIDUAL_WINDOW_S = 10.0  # residual measured over 10 s after the shaped command settles [s]
MARGIN_S = 0.5  # recorded beyond the window's end [s]
DEFAULT_REAL_TIME_FACTOR = 10.0  # lockstep keeps the result independent of it [-]
# A finished run's bag is read and analysed in worker processes while the next run goes: the
# runs mostly wait on their nodes, the analysis is CPU work.
ANALYSIS_WORKERS = 2
# In lockstep sim_node's clock leads the newest command by input_delay_s; the generator polls
# that clock every command period of wall time, so the lead bounds the speed: at most
# input_delay_s of simulated time per poll. shaper_node must not read that lead as the end of
# the stream: its max_interp_gap_s stays above it.
LOCKSTEP_SIM = {'input_delay_s': 0.2}  # [s]
LOCKSTEP_SHAPER = {'max_interp_gap_s': 0.3}  # [s]
TWO_HOSTS_DIR = 'two-hosts'  # run folder's subfolder of the bags recorded across two hosts


@dataclass(frozen=True)
class Case:
    """One run of the demo: a name (namespace, bag folder) and shaper_node parameters."""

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


def progress_bar(label: str, index: int, total: int):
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
    parser.add_argument('--two-hosts', action='store_true',
                        help='also run every case across two network namespaces joined by a '
                             'veth pair: shaper_node on one, the rest on the other (root only)')
    parser.add_argument('--auto-retune', action='store_true',
                        help='instead: a panel goes on the fork mid-run and identifier_node '
                             'retunes shaper_node (flexlink_tools.ros_retune_demo)')
    args = parser.parse_args(argv)
    if not args.real_time_factor > 0.0:
        parser.error(f'--real-time-factor must be > 0, got {args.real_time_factor}')
    out = args.out or ROOT / 'runs' / datetime.datetime.now().strftime('demo-%Y%m%d-%H%M%S')
    if out.exists():
        msg = f'flexlink demo: {out} exists already, not overwriting'
        raise SystemExit(msg)
    if args.auto_retune:
        try:
            return retune_demo(out, args.real_time_factor,
                               progress_bar('auto-retune run', 1, 1))
        except FlexlinkError as err:
            msg = f'flexlink demo --auto-retune: {err}'
            raise SystemExit(msg) from None
    sim_config = SimConfig()
    model = beam_model_from_config(sim_config)
    base_hz = [float(f) for f in model.base_frequencies_hz]
    generator = GeneratorConfig()  # the paper's ramp (sec. 5)
    profile = generator.make_profile()
    runs = cases(base_hz)
    longest = max(build_shaper(ShaperConfig(**_config(c.shaper))).duration_s for c in runs)
    record_s = profile.end_s + longest + RESIDUAL_WINDOW_S + MARGIN_S
    print(f'flexlink demo: Shin & Rhim (2015) Fig. 7 — kappa = {sim_config.kappa}, ramp to '
          f'{generator.accel_mps2} m/s^2 in {generator.ramp_s} s, then hold')
    print(f'  fork base frequencies {base_hz[0]:.4f} Hz, {base_hz[1]:.4f} Hz; '
          f'{record_s:.1f} s simulated per run at {args.real_time_factor}x real time')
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
    total = len(runs) * (1 if hosts is None else 2)
    workers = ProcessPoolExecutor(ANALYSIS_WORKERS, mp_context=multiprocessing.get_context('spawn'))
    pending = []
    try:
        try:
            for i, case in enumerate(runs, 1):
                spec = RunSpec(case.name, shaper={**case.shaper, **LOCKSTEP_SHAPER},
                               sim=LOCKSTEP_SIM, record_s=record_s,
                               real_time_factor=args.real_time_factor)
                bag = run_closed_loop(spec, out, progress_bar(case.label, i, total))
                _end_bar()
                analysis = workers.submit(analyse, bag, model, profile, case.shaper)
                plotted = workers.submit(load_plot_run, bag, case.label)
                across = None
                if hosts is not None:
                    bar = progress_bar(f'{case.label}, two hosts', len(runs) + i, total)
                    across = workers.submit(analyse, run_across_hosts(
                        spec, out / TWO_HOSTS_DIR, hosts, _domain_id(), bar), model, profile,
                        None)
                    _end_bar()
                pending.append((case, bag, analysis, plotted, across))
            rows = [(case, bag, *analysis.result(), plotted.result(),
                     None if across is None else across.result()[1])
                    for case, bag, analysis, plotted, across in pending]
        finally:
            workers.shutdown(cancel_futures=True)
            if hosts is not None:
                hosts.close()
    except FlexlinkError as err:
        sys.stderr.write('\n')
        msg = f'flexlink demo: {err}'
        raise SystemExit(msg) from None
    return report(out, rows)


def analyse(bag: Path, model: BeamModel, profile: Profile,
            shaper_params: dict[str, object] | None,
            ) -> tuple[float | None, RunMetrics, RunMetrics | None]:
    """Return (shaper duration [s], metrics of the bag, metrics of the pure-core twin).

    The twin is ``model`` under ``profile`` through the shaper; without ``shaper_params`` it
    is not run (duration and twin are None). Runs in a worker process.
    """
    metrics = analyze_run(load_run(bag).record).metrics
    if shaper_params is None:
        return None, metrics, None
    shaper = build_shaper(ShaperConfig(**_config(shaper_params)))
    twin = run_pipeline(model, profile, shaper)
    return shaper.duration_s, metrics, twin.metrics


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


def _config(shaper_params: dict[str, object]) -> dict[str, object]:
    """ShaperConfig fields from shaper_node parameters (lists become tuples)."""
    return {k: tuple(v) if isinstance(v, list) else v for k, v in shaper_params.items()}


def report(out: Path, rows: list) -> int:
    """Print the table, check the paper's claims, write the files; return the exit status."""
    none_m = rows[0][3].residual_p2p_m
    two_hosts = rows[0][6] is not None
    lines = [f'{"case":<36}{"delay [s]":>10}{"residual [mm]":>15}{"vs none":>9}'
             f'{"simulate [mm]":>15}{"w1/w1b range":>16}'
             + (f'{"two hosts [mm]":>16}' if two_hosts else '')]
    summary = []
    for case, bag, delay_s, live, twin, _, across in rows:
        ratio = live.residual_p2p_m / none_m
        lines.append(f'{case.label:<36}{delay_s:>10.3f}{1e3 * live.residual_p2p_m:>15.4f}'
                     f'{100 * ratio:>8.2f}%{1e3 * twin.residual_p2p_m:>15.4f}'
                     f'{live.freq_ratio_min:>9.4f}-{live.freq_ratio_max:.4f}'
                     + (f'{1e3 * across.residual_p2p_m:>16.4f}' if two_hosts else ''))
        summary.append({'case': case.name, 'label': case.label, 'bag': str(bag),
                        'shaper_duration_s': delay_s, 'residual_p2p_m': live.residual_p2p_m,
                        'ratio_to_unshaped': ratio,
                        'simulate_residual_p2p_m': twin.residual_p2p_m,
                        'freq_ratio_min': live.freq_ratio_min,
                        'freq_ratio_max': live.freq_ratio_max})
        if two_hosts:
            summary[-1].update(two_hosts_residual_p2p_m=across.residual_p2p_m,
                               two_hosts_bag=str(out / TWO_HOSTS_DIR / case.name))
    by_name = {s['case']: s for s in summary}
    claims = [
        (f'EI leaves <= {100 * PAPER_EI_MAX_RATIO:.0f} % of the unshaped residual',
         by_name['ei2']['ratio_to_unshaped'] <= PAPER_EI_MAX_RATIO),
        ('EI leaves less than ZV (the frequency moves during the motion)',
         by_name['ei2']['residual_p2p_m'] < by_name['zv']['residual_p2p_m']),
    ]
    agree = max(abs(s['residual_p2p_m'] / s['simulate_residual_p2p_m'] - 1) for s in summary)
    lines += ['', "the paper's claims (sec. 5-6):"]
    lines += [f'  [{"ok" if held else "FAILED"}] {text}' for text, held in claims]
    lines.append(f'  ROS pipeline vs pure-core simulate: residuals agree within '
                 f'{100 * agree:.2f} %')
    if two_hosts:
        apart = max(abs(s['two_hosts_residual_p2p_m'] / s['residual_p2p_m'] - 1)
                    for s in summary)
        lines.append(f'  two hosts (shaper_node across a veth) vs one host: residuals agree '
                     f'within {100 * apart:.2f} %')
    table = '\n'.join(lines)
    print()
    print(table)
    png = out / 'comparison.png'
    save_figure(draw_runs([row[5] for row in rows],
                          'Shin & Rhim (2015) Fig. 7 through ROS 2: kappa = 0.10, ramp to 1.08 g'),
                png, dpi=DPI)
    (out / 'summary.txt').write_text(table + '\n')
    (out / 'summary.json').write_text(json.dumps(
        {'runs': summary, 'claims': [{'claim': t, 'held': h} for t, h in claims]}, indent=2))
    print()
    print('wrote:')
    bags = [s[key] for key in ('bag', 'two_hosts_bag') for s in summary if key in s]
    for path in [*bags, png, out / 'summary.txt', out / 'summary.json']:
        print(f'  {path}')
    return 0 if all(held for _, held in claims) else 1


if __name__ == '__main__':
    sys.exit(main())
