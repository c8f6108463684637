"""scripts/shaper.py run in-process: the --json contract, the table, the plot and bad input."""

import itertools
import json
import math
import subprocess

import pytest

from tests.cli_runner import run_script


def run_shaper(*args: str) -> subprocess.CompletedProcess[str]:
    return run_script('shaper.py', *args)


def test_json_contract_matches_the_damped_zv_closed_form():
    done = run_shaper('--type', 'zv', '--frequency-hz', '2.0', '--damping', '0.1', '--json')
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    assert set(result) == {'amplitudes', 'times_s', 'duration_s'}
    k = math.exp(-0.1 * math.pi / math.sqrt(1 - 0.01))  # Singer & Seering 1990
    assert result['amplitudes'] == pytest.approx([1 / (1 + k), k / (1 + k)], rel=1e-12)
    half_period_s = 0.5 / (2.0 * math.sqrt(1 - 0.01))
    assert result['times_s'] == pytest.approx([0.0, half_period_s], rel=1e-12)
    assert result['duration_s'] == result['times_s'][-1]


@pytest.mark.parametrize('args', [
    ('--type', 'ei2', '--frequency-hz', '1.46', '9.15', '--damping', '0.02'),
    ('--type', 'ei3', 'zvd', '--frequency-hz', '1.46', '9.15', '--damping', '0.05', '0.1',
     '--tolerance', '0.02'),
    ('--type', 'none'),
    (),  # the node's defaults
])
def test_json_amplitudes_sum_to_one(args):
    done = run_shaper(*args, '--json')
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    assert set(result) == {'amplitudes', 'times_s', 'duration_s'}
    assert math.fsum(result['amplitudes']) == pytest.approx(1.0, abs=1e-12)
    times = result['times_s']
    assert times[0] == 0.0 and all(b > a for a, b in itertools.pairwise(times))
    assert len(times) == len(result['amplitudes'])


def test_table_has_units_and_the_band():
    done = run_shaper('--type', 'ei2', '--frequency-hz', '1.46')
    assert done.returncode == 0, done.stderr
    for text in ('time [s]', 'amplitude [-]', 'duration:', ' s ', 'Hz', 'residual'):
        assert text in done.stdout


@pytest.mark.parametrize(('args', 'option'), [
    (('--frequency-hz', '0'), '--frequency-hz'),
    (('--frequency-hz', '-1.5'), '--frequency-hz'),
    (('--frequency-hz', 'nan'), '--frequency-hz'),
    (('--frequency-hz', 'abc'), '--frequency-hz'),
    (('--frequency-hz', '1e12'), '--frequency-hz: frequencies_hz[0] must be in (0.0, 1000.0]'),
    (('--frequency-hz', '1.46', '1000.5'), '--frequency-hz: frequencies_hz[1] must be in'),
    (('--damping', '1.0'), '--damping'),
    (('--damping', '-0.1'), '--damping'),
    (('--tolerance', '0'), '--tolerance'),
    (('--tolerance', '1'), '--tolerance'),
    (('--type', 'foo'), '--type'),
    (('--type', 'zv', 'zv', 'zv', '--frequency-hz', '1', '2'), '--type'),
    (('--frequency-hz', '1', '2', '--damping', '0', '0', '0'), '--damping'),
    (('--type', 'ei3', '--damping', '0.5'), '--damping'),
])
def test_bad_input_is_one_line_without_traceback(args, option):
    done = run_shaper(*args)
    assert done.returncode != 0
    assert 'Traceback' not in done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert option in lines[0]
    assert done.stdout == ''


@pytest.mark.parametrize('scale', ['linear', 'log'])
def test_plot_writes_a_png(tmp_path, scale):
    path = tmp_path / 'sensitivity.png'
    done = run_shaper('--type', 'ei2', 'zv', '--frequency-hz', '1.46', '9.15', '--plot',
                      str(path), '--plot-scale', scale)
    assert done.returncode == 0, done.stderr
    assert path.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert path.stat().st_size > 10_000


def test_unwritable_plot_is_a_one_line_error(tmp_path):
    done = run_shaper('--plot', str(tmp_path / 'missing' / 'x.png'))
    assert done.returncode == 1
    assert 'Traceback' not in done.stderr and 'cannot write' in done.stderr


def test_the_highest_frequency_is_designed_not_collapsed():
    """At the 1 kHz bound ZV is still two impulses half a period apart (1e12 Hz used to give
    the identity: every impulse within the merge tolerance of the first)."""
    done = run_shaper('--type', 'zv', '--frequency-hz', '1000', '--json')
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    assert result['amplitudes'] == pytest.approx([0.5, 0.5], abs=1e-12)
    assert result['times_s'] == pytest.approx([0.0, 0.5e-3], abs=1e-15)
