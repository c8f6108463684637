"""scripts/plot.py on small bags: a PNG for several runs, one-line errors for bad input."""

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from flexlink_tools import bag_types
from flexlink_tools.bag_writer import BagWriter, qos_dict

from tests.cli_runner import run_script

PNG_MAGIC = b'\x89PNG\r\n\x1a\n'
START_S = 5.0  # the runs' stamps start here, as on a sim clock [s]
DELAY_S = 0.4  # "shaper" delay of the shaped command [s]
BASE_HZ = 1.46  # first-mode frequency at rest [Hz]
ACCEL = 'geometry_msgs/msg/AccelStamped'
LINK = 'flexlink_msgs/msg/LinkState'
STATUS = 'flexlink_msgs/msg/ShaperStatus'


RAMP_S = 1.0  # the raw command ramps to its final value in this time [s]
STATIC_M = 0.02  # the synthetic fork's final static tip deflection [m]
DECAY_PER_S = 0.3  # decay rate of the synthetic vibration [1/s]
VIBRATION_HZ = 1.2  # its frequency [Hz]
RECORD_S = 12.0  # covers the residual window: it ends 1 + 0.4 + 10 s after the motion start


def synthetic_tip_m(t_s, amplitude_m: float):
    """Tip deflection of the synthetic run at `t_s` from the motion start [m]."""
    return STATIC_M + amplitude_m * np.exp(-DECAY_PER_S * np.maximum(t_s, 0.0)) \
        * np.sin(2 * np.pi * VIBRATION_HZ * np.asarray(t_s))


def write_bag(folder: Path, topics=('cmd_accel_raw', 'cmd_accel', 'link_state',
                                    'shaper_status'), amplitude_m: float = 1e-3,
              record_s: float = RECORD_S) -> Path:
    """A run under /run: ramp to 5 m/s^2 over 1 s, decaying tip vibration at 1.2 Hz."""
    types = {'cmd_accel_raw': ACCEL, 'cmd_accel': ACCEL, 'link_state': LINK,
             'shaper_status': STATUS}
    store = bag_types.typestore()
    writer = BagWriter(folder)
    channels = {name: writer.add_topic(f'/run/{name}', bag_types.type_info(types[name]),
                                       [qos_dict()]) for name in topics}

    def put(name: str, t_s: float, **fields) -> None:
        if name in channels:
            ns = round((START_S + t_s) * 1e9)
            sec, nanosec = divmod(ns, 10**9)
            msg = bag_types.new_message(types[name], **fields,
                                        header={'stamp': {'sec': sec, 'nanosec': nanosec}})
            writer.write(channels[name], ns, store.serialize_cdr(msg, types[name]))

    def ramp(t_s: float) -> float:
        return 5.0 * float(np.clip(t_s / RAMP_S, 0.0, 1.0))

    put('shaper_status', 0.0, shaper_type='zv', duration=DELAY_S)
    for t_s in np.arange(-50, round(100 * record_s)) / 100:  # exact at whole 0.01 s
        put('cmd_accel_raw', t_s, accel={'linear': {'x': ramp(t_s)}})
        put('cmd_accel', t_s, accel={'linear': {'x': ramp(t_s - DELAY_S)}})
    for t_s in np.arange(-250, round(500 * record_s)) / 500:
        accel = ramp(t_s - DELAY_S)
        put('link_state', t_s, base_acceleration=accel,
            tip_deflection=float(synthetic_tip_m(t_s, amplitude_m)),
            natural_frequencies=[BASE_HZ * np.sqrt(1.0 - accel / 20.0), 9.15])
    return writer.close()


@pytest.fixture(scope='module')
def bags(tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp('plot')
    return {'zv': write_bag(root / 'zv'), 'ei': write_bag(root / 'ei', amplitude_m=1e-4),
            'no_state': write_bag(root / 'no_state', topics=('cmd_accel_raw', 'cmd_accel')),
            'short': write_bag(root / 'short', record_s=6.0)}


def run_plot(*args: str) -> subprocess.CompletedProcess[str]:
    return run_script('plot.py', *args)


def test_plot_overlays_runs_into_a_png(bags, tmp_path) -> None:
    out = tmp_path / 'compare.png'
    done = run_plot(str(bags['zv']), str(bags['ei']), '-o', str(out), '--title', 'two runs')
    assert done.returncode == 0, done.stderr
    assert str(out) in done.stdout
    data = out.read_bytes()
    assert data.startswith(PNG_MAGIC)
    assert len(data) > 20_000  # three panels of curves, not an empty canvas


def test_plot_curves_start_at_the_motion(bags, script_module) -> None:
    run = script_module('plot').load_plot_run(bags['zv'], 'zv')
    assert run.label == 'zv'
    moving = run.raw_t_s[run.raw_mps2 > 0.0]
    assert moving[0] == pytest.approx(0.01, abs=1e-6)  # the ramp's first sample after 0
    assert run.shaper_duration_s == DELAY_S
    assert run.freq_ratio[0] == pytest.approx(1.0)
    assert run.freq_ratio.min() == pytest.approx(np.sqrt(1.0 - 5.0 / 20.0), rel=1e-6)
    assert np.ptp(run.tip_mm) > 1.0  # millimetres


def test_log_panel_plots_the_distance_from_the_final_static_after_the_move(
        bags, script_module) -> None:
    plot = script_module('plot')
    runs = [plot.load_plot_run(bags[name], name) for name in ('zv', 'ei')]
    figure = plot.draw_runs(runs)
    try:
        log_ax = figure.axes[2]
        assert log_ax.get_yscale() == 'log'
        assert 'final static' in log_ax.get_ylabel()
        for run, line, amplitude_m in zip(runs, log_ax.get_lines(), (1e-3, 1e-4), strict=True):
            t_s, plotted_mm = line.get_xdata(), line.get_ydata()
            # the free decay is fitted exactly (a damped sinusoid about a constant)
            assert run.settled.final_static_mm == pytest.approx(1e3 * STATIC_M, abs=1e-9)
            # from the start of the residual window on: raw command end + shaper delay
            assert t_s[0] == pytest.approx(RAMP_S + DELAY_S, abs=1e-6)
            assert t_s[-1] == pytest.approx(run.t_s[-1])
            expected_mm = 1e3 * np.abs(synthetic_tip_m(t_s, amplitude_m) - STATIC_M)
            np.testing.assert_allclose(plotted_mm, expected_mm, rtol=0.0, atol=1e-9)
            assert np.max(plotted_mm) > 0.1 * 1e3 * amplitude_m  # not all zero
            window = t_s <= t_s[0] + 10.0  # the residual window: 10 s [s]
            residual_mm = float(np.ptp(expected_mm[window] * np.sign(
                np.sin(2 * np.pi * VIBRATION_HZ * t_s[window]))))
            assert run.settled.residual_mm == pytest.approx(residual_mm, abs=1e-9)
        labels = [text.get_text() for text in log_ax.get_legend().get_texts()]
        assert labels == [f'{run.label}: residual {plot.format_length(run.settled.residual_mm)}'
                          ' peak-to-peak' for run in runs]
        assert plot.format_length(0.00826) == '8.26 µm'
        assert plot.format_length(0.527) == '0.527 mm'
        # the floor sits below the smaller run's vibration, so that it shows
        assert log_ax.get_ylim()[0] < 0.5 * runs[1].settled.residual_mm / 2.0
    finally:
        from matplotlib import pyplot as plt
        plt.close(figure)


def test_plot_of_a_run_too_short_for_the_window_says_so(bags, tmp_path, script_module) -> None:
    plot = script_module('plot')
    run = plot.load_plot_run(bags['short'], 'short')
    assert isinstance(run.settled, str) and 'does not cover the window' in run.settled
    out = tmp_path / 'short.png'
    done = run_plot(str(bags['short']), str(bags['zv']), '-o', str(out))
    assert done.returncode == 0, done.stderr
    assert out.read_bytes().startswith(PNG_MAGIC) and out.stat().st_size > 20_000


def _truncated(bags, tmp_path) -> Path:
    bag = tmp_path / 'truncated'
    shutil.copytree(bags['zv'], bag)
    mcap = next(bag.glob('*.mcap'))
    mcap.write_bytes(mcap.read_bytes()[:5000])
    return bag


@pytest.mark.parametrize(('which', 'text'), [
    ('missing', 'no such bag'),
    ('truncated', 'corrupt or truncated'),
    ('no_state', 'link_state'),
    ('not_png', 'must be a .png'),
])
def test_plot_bad_input_is_one_line_and_writes_nothing(bags, tmp_path, which, text) -> None:
    out = tmp_path / 'keep.png'
    out.write_bytes(b'old picture')
    bag = {'missing': tmp_path / 'nothing', 'truncated': _truncated(bags, tmp_path)}.get(
        which, bags.get(which, bags['zv']))
    target = tmp_path / 'x.jpg' if which == 'not_png' else out
    done = run_plot(str(bags['zv']), str(bag), '-o', str(target))
    assert done.returncode != 0
    assert 'Traceback' not in done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and text in lines[0], done.stderr
    assert out.read_bytes() == b'old picture'
    assert not (tmp_path / 'x.jpg').exists()
