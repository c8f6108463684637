"""flexlink plot: raw vs shaped command, tip deflection and frequency ratio of recorded runs.

Examples
--------
    scripts/flexlink plot runs/demo/none runs/demo/zv runs/demo/ei2 -o compare.png
    scripts/flexlink plot runs/mine --ns /zv -o mine.png

One figure, three panels sharing a time axis that starts at each run's motion start (so runs
recorded at different times overlay): the commands (cmd_accel_raw dashed, cmd_accel solid),
the tip deflection, and the first mode's frequency ratio ω₁(a)/ω₁,b from link_state's
natural frequencies (ω₁,b: the value at a = 0, else the largest seen). Each run has one colour,
labelled with its bag folder's name. A bag needs cmd_accel_raw and link_state, plus
shaper_status or cmd_accel (as for ``flexlink analyze``); the PNG is written only once every
bag has been read.
"""

import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from analyze import load_run
from cli_common import OneLineArgumentParser, one_line_errors, save_figure
from flexlink_tools.analysis import motion_start_s
from flexlink_tools.bag_reader import CLI_ERRORS, accel_arrays, read_bag
from flexlink_tools.errors import BagError

PROG = 'flexlink plot'
SHAPED = 'cmd_accel'
FIGSIZE_IN = (10.0, 9.0)
DPI = 120
M_TO_MM = 1e3


@dataclass(frozen=True)
class PlotRun:
    """The curves of one run, times from its motion start [s]."""

    label: str
    raw_t_s: np.ndarray
    raw_mps2: np.ndarray
    shaped_t_s: np.ndarray | None
    shaped_mps2: np.ndarray | None
    t_s: np.ndarray
    tip_mm: np.ndarray
    freq_ratio: np.ndarray | None
    shaper_duration_s: float


def load_plot_run(bag: str | Path, label: str, namespace: str = '') -> PlotRun:
    """Read one run's curves from its bag.

    Raises
    ------
    BagError
        If the bag cannot be read or lacks a needed topic (one line, as ``analyze``).
    """
    run = load_run(bag, namespace)
    record = run.record
    t0 = motion_start_s(record.raw_time_s, record.raw_accel_mps2)
    shaped_t = shaped = None
    if SHAPED in run.topics:
        series = read_bag(bag, [run.topics[SHAPED]])[run.topics[SHAPED]]
        arrays = accel_arrays(series)
        shaped_t, shaped = arrays['time_s'] - t0, arrays['accel_mps2'][:, 0]
    ratio = None
    freqs = record.natural_frequencies_hz
    if freqs is not None and freqs.size:
        base = (record.base_frequencies_hz[0] if record.base_frequencies_hz is not None
                else float(np.max(freqs[:, 0])))
        ratio = freqs[:, 0] / base
    return PlotRun(label, record.raw_time_s - t0, record.raw_accel_mps2, shaped_t, shaped,
                   record.time_s - t0, M_TO_MM * record.tip_deflection_m, ratio,
                   record.shaper_duration_s)


def plot_runs(bags: Sequence[str | Path], output: str | Path, *,
              labels: Sequence[str] | None = None, title: str | None = None,
              namespace: str = '') -> Path:
    """Draw the runs of ``bags`` overlaid into the PNG ``output`` and return its path.

    Parameters
    ----------
    bags : sequence of path
        Bag folders, one run each.
    output : path
        PNG to write (replaced only after every bag has been read and the figure drawn).
    labels : sequence of str, optional
        Legend label per bag; default the bag folder names.
    title : str, optional
        Figure title.
    namespace : str
        Namespace of the run inside each bag, if a bag holds several.

    Raises
    ------
    BagError
        If a bag cannot be read or lacks a needed topic.
    OSError
        If the PNG cannot be written.
    """
    if labels is None:
        labels = [Path(bag).resolve().name for bag in bags]
    if len(labels) != len(bags):
        msg = f'{len(labels)} labels for {len(bags)} bags'
        raise BagError(msg)
    runs = [load_plot_run(bag, label, namespace) for bag, label in zip(bags, labels, strict=True)]
    import matplotlib

    matplotlib.use('Agg')
    from matplotlib import pyplot as plt

    figure, (cmd_ax, tip_ax, ratio_ax) = plt.subplots(3, 1, sharex=True, figsize=FIGSIZE_IN)
    colours = plt.rcParams['axes.prop_cycle'].by_key()['color']
    for i, run in enumerate(runs):
        colour = colours[i % len(colours)]
        cmd_ax.plot(run.raw_t_s, run.raw_mps2, '--', color=colour, alpha=0.6, linewidth=1.0,
                    label=f'{run.label}: raw (cmd_accel_raw)')
        if run.shaped_t_s is not None:
            cmd_ax.step(run.shaped_t_s, run.shaped_mps2, where='post', color=colour,
                        label=f'{run.label}: shaped (cmd_accel), '
                              f'delay {run.shaper_duration_s:.3g} s')
        tip_ax.plot(run.t_s, run.tip_mm, color=colour, linewidth=1.0, label=run.label)
        if run.freq_ratio is not None:
            ratio_ax.plot(run.t_s, run.freq_ratio, color=colour, label=run.label)
    cmd_ax.set_title('Axial acceleration command: raw (dashed) vs shaped (solid)')
    cmd_ax.set_ylabel('base acceleration [m/s$^2$]')
    tip_ax.set_title('Lateral tip deflection')
    tip_ax.set_ylabel('tip deflection [mm]\n(positive along gravity)')
    ratio_ax.set_title(r'First-mode frequency ratio $\omega_1(a)/\omega_{1,b}$')
    ratio_ax.set_ylabel(r'$\omega_1(a)/\omega_{1,b}$ [-]')
    ratio_ax.set_xlabel('time from the motion start [s]')
    for axes in (cmd_ax, tip_ax, ratio_ax):
        axes.grid(True, alpha=0.3)
        if axes.get_legend_handles_labels()[0]:
            axes.legend(fontsize='small', loc='best')
    if title:
        figure.suptitle(title)
    return save_figure(figure, output, dpi=DPI)


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``plot``; return the exit status."""
    parser = OneLineArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument('bags', nargs='+', type=Path, metavar='BAG', help='bag folders')
    parser.add_argument('-o', '--output', type=Path, required=True, metavar='FILE.png',
                        help='PNG to write')
    parser.add_argument('--ns', default='', metavar='NS',
                        help='namespace of the run in each bag (if a bag holds several)')
    parser.add_argument('--title', help='figure title')
    args = parser.parse_args(argv)
    if args.output.suffix.lower() != '.png':
        parser.error(f'--output must be a .png file, got {args.output}')
    with one_line_errors(PROG, CLI_ERRORS, path=args.output):
        path = plot_runs(args.bags, args.output, title=args.title, namespace=args.ns)
    print(f'wrote {path}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
