"""scripts/simulate.py run in-process: the --json contract, the summary, the plot, bad input."""

import json
import subprocess

import pytest

from tests.cli_runner import run_script

REQUIRED_KEYS = {'residual_p2p_m', 'final_static_tip_m', 'shaper_duration_s', 'freq_ratio_min',
                 'freq_ratio_max', 'peak_tip_deflection_m', 'settling_time_s'}
FIG7_SHAPER = ('--frequency-hz', '1.4606', '9.1533')


def run_simulate(*args: str) -> subprocess.CompletedProcess[str]:
    return run_script('simulate.py', *args)


def json_of(*args: str) -> dict:
    done = run_simulate(*args, '--json')
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


def test_json_contract_of_the_fig7_ramp():
    none = json_of()
    assert REQUIRED_KEYS <= set(none)
    assert none['shaper_type'] == ['none'] and none['shaper_duration_s'] == 0.0
    assert none['freq_ratio_min'] == pytest.approx(0.9436, abs=5e-4)
    assert none['freq_ratio_max'] == 1.0
    # kappa = 0.10 of L = 1.8 m at rest, more under 10.576 m/s^2
    assert 0.18 < none['final_static_tip_m'] < 0.21
    assert none['residual_p2p_m'] > 1e-3
    ei2 = json_of('--type', 'ei2', '--tolerance', '0.001', *FIG7_SHAPER)
    zv = json_of('--type', 'zv', *FIG7_SHAPER)
    assert ei2['residual_p2p_m'] <= 0.1 * none['residual_p2p_m']
    assert ei2['residual_p2p_m'] < zv['residual_p2p_m'] < none['residual_p2p_m']
    assert ei2['shaper_duration_s'] > zv['shaper_duration_s'] > 0.0
    assert ei2['window_start_s'] == pytest.approx(1.0 + ei2['shaper_duration_s'])
    assert ei2['duration_s'] >= ei2['window_end_s']


def test_options_reach_the_model_and_the_profile():
    stiff = json_of('--kappa', '0.05', '--profile', 'trapezoid', '--accel-mps2', '4',
                    '--ramp-s', '0.5', '--hold-s', '0.2', '--modes', '1', '--modal-damping',
                    '0.05')
    assert len(stiff['base_frequencies_hz']) == 1
    assert stiff['base_frequencies_hz'][0] == pytest.approx(1.4606 * 2**0.5, rel=0.01)
    # back at rest: the sag is kappa L (one Ritz mode: within 2 %)
    assert stiff['final_static_tip_m'] == pytest.approx(0.05 * 1.8, rel=0.02)
    assert stiff['command_end_s'] == pytest.approx(1.2)
    assert stiff['settling_time_s'] is not None


def test_summary_and_plot(tmp_path):
    plot = tmp_path / 'run.png'
    done = run_simulate('--type', 'zv', *FIG7_SHAPER, '--plot', str(plot))
    assert done.returncode == 0, done.stderr
    for text in ('residual vibration:', ' mm peak-to-peak', 'final static tip deflection:',
                 'settling time', 'frequency ratio', 'shaper: zv', f'wrote {plot}'):
        assert text in done.stdout
    assert plot.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


@pytest.mark.parametrize(('args', 'text'), [
    (('--accel-mps2', '99'), 'critical acceleration'),  # in the generator's range, > 96.3
    (('--duration-s', '3'), 'does not cover'),
    (('--modal-damping', '2'), '--modal-damping'),
    (('--type', 'zv', '--damping', '1.0'), '--damping'),
    (('--profile', 'jerk'), '--profile'),
    (('--plot', '/nonexistent/dir/run.png'), 'cannot write'),
])
def test_bad_input_is_one_line_without_traceback(args, text):
    assert text in one_line_error(run_simulate(*args))


def one_line_error(done: subprocess.CompletedProcess[str]) -> str:
    """Return the error line of a failed run, after checking it is the only output."""
    assert done.returncode != 0
    assert done.stdout == ''
    assert 'Traceback' not in done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    return lines[0]


@pytest.mark.parametrize(('args', 'texts'), [
    # used to end in a numpy MemoryError traceback (1e11 command samples)
    (('--duration-s', '1e9'), ('--duration-s', '<= 10000 s', '5,000,000 samples')),
    (('--duration-s', '2e4', '--sim-rate-hz', '1000'), ('--duration-s', '<= 5000 s')),
    (('--duration-s', '9e4', '--sim-rate-hz', '1', '--command-rate-hz', '1'),
     ('--duration-s', '<= 86400 s', "command generator's duration_s")),
    (('--duration-s', '0'), ('--duration-s', '> 0 s')),
    # a shaper lasting days makes the default run too long: the option to set is named
    (('--type', 'zv', '--frequency-hz', '1e-6'), ('--duration-s', 'the default')),
    (('--sim-rate-hz', '1e6'), ('--sim-rate-hz', '[1.0, 10000.0] [Hz]')),
    (('--command-rate-hz', '0'), ('--command-rate-hz', '(0.0, 10000.0] [Hz]')),
    (('--command-rate-hz', '2e4'), ('--command-rate-hz', '10000.0] [Hz]')),
    (('--accel-mps2', '200'), ('--accel-mps2', '[-100.0, 100.0] [m/s^2]')),
    (('--hold-s', '4000'), ('--hold-s', '[0.0, 3600.0] [s]')),
    (('--kappa', '5'), ('--kappa', '[0.001, 0.3] [-]')),
    (('--modal-damping', '2'), ('--modal-damping', '0.99] [-]')),
    (('--type', 'zv', '--frequency-hz', '1e12'),
     ('--frequency-hz', 'frequencies_hz[0]', '(0.0, 1000.0] [Hz]')),
])
def test_out_of_range_is_one_line_naming_the_option_and_range(args, texts):
    line = one_line_error(run_simulate(*args))
    assert line.startswith('flexlink simulate: error: ')
    for text in texts:
        assert text in line


def test_a_long_run_within_the_bound_runs():
    """100 s of the default run: well inside the sample bound, measured as usual."""
    result = json_of('--duration-s', '100')
    assert result['duration_s'] == pytest.approx(100.0)
    assert result['window_end_s'] <= 100.0
