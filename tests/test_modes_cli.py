"""scripts/modes.py run in-process: the --json contract, the table, the plot and bad input."""

import json
import math
import subprocess

import pytest

from tests.cli_runner import run_script

JSON_KEYS = {
    'height_m',
    'base_frequencies_hz',
    'accelerations_mps2',
    'frequencies_hz',
    'critical_acceleration_mps2',
    'static_tip_deflection_m',
}
# Blevins, Formulas for Natural Frequency and Mode Shape, table 8-1 (clamped-free).
LITERATURE_BETA_L = (1.875104, 4.694091, 7.854757, 10.995541)


def run_modes(*args: str) -> subprocess.CompletedProcess[str]:
    return run_script('modes.py', *args)


def test_json_contract_and_closed_form():
    accels = ['0', '5', '10.576']
    done = run_modes('--json', '--modes', '4', '--height-m', '0.01', '--accel-mps2', *accels)
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    assert set(result) == JSON_KEYS
    assert result['height_m'] == 0.01
    assert result['accelerations_mps2'] == [float(a) for a in accels]
    assert len(result['base_frequencies_hz']) == 4
    assert len(result['frequencies_hz']) == len(accels)
    assert all(len(row) == 4 for row in result['frequencies_hz'])
    # Closed form ωₙ = (βₙL)² sqrt(EI / (ρA L⁴)) with the paper's defaults and h = 10 mm.
    length_m, width_m, height_m, modulus_pa, density_kgpm3 = 1.8, 0.08, 0.01, 69e9, 2770.0
    rigidity = modulus_pa * width_m * height_m**3 / 12.0
    mass_per_length = density_kgpm3 * width_m * height_m
    scale_rad_s = math.sqrt(rigidity / (mass_per_length * length_m**4))
    for beta_l, freq_hz in zip(LITERATURE_BETA_L, result['base_frequencies_hz'], strict=True):
        assert math.isclose(freq_hz, beta_l**2 * scale_rad_s / (2 * math.pi), rel_tol=1e-6)
    for at_rest, base in zip(
        result['frequencies_hz'][0], result['base_frequencies_hz'], strict=True
    ):
        assert math.isclose(at_rest, base, rel_tol=1e-12)
    first = [row[0] for row in result['frequencies_hz']]
    assert first[0] > first[1] > first[2]
    expected_tip_m = mass_per_length * 9.81 * length_m**4 / (8.0 * rigidity)
    assert math.isclose(result['static_tip_deflection_m'], expected_tip_m, rel_tol=1e-3)
    critical = result['critical_acceleration_mps2']
    assert math.isclose(critical * mass_per_length * length_m**3 / rigidity, 7.837, rel_tol=1e-2)


def test_default_kappa_gives_paper_height_and_one_line_json():
    done = run_modes('--json')
    assert done.returncode == 0, done.stderr
    assert done.stdout.count('\n') == 1
    result = json.loads(done.stdout)
    expected_h = math.sqrt(3 * 2770.0 * 9.81 * 1.8**3 / (2 * 69e9 * 0.10))
    assert math.isclose(result['height_m'], expected_h, rel_tol=1e-12)
    assert result['accelerations_mps2'] == [0.0]
    assert len(result['base_frequencies_hz']) == 2


def test_table_has_units():
    done = run_modes('--accel-mps2', '0', '10')
    assert done.returncode == 0, done.stderr
    assert '[Hz]' in done.stdout and 'm/s^2' in done.stdout


def test_plot_writes_png(tmp_path):
    target = tmp_path / 'fig4.png'
    done = run_modes('--plot', str(target), '--json')
    assert done.returncode == 0, done.stderr
    assert target.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert set(json.loads(done.stdout)) == JSON_KEYS


@pytest.mark.parametrize(
    ('args', 'needle'),
    [
        (('--accel-mps2', '1000'), 'critical acceleration'),
        (('--length-m', '-1'), 'length_m'),
        (('--length-m', 'nan'), 'length_m'),
        (('--modes', '0'), 'num_modes'),
        (('--height-m', '0'), 'height_m'),
        (('--kappa', '0.1', '--height-m', '0.01'), 'not allowed'),
        (('--payload-kg', '1', '--payload-start-m', '2'), 'payload_start_m'),
        (('--no-such-option',), 'unrecognized'),
        (('--length-m', 'abc'), 'invalid float'),
    ],
)
def test_bad_input_fails_with_one_line_and_no_traceback(args, needle):
    assert needle in one_line_error(run_modes('--json', *args))


def one_line_error(done: subprocess.CompletedProcess[str]) -> str:
    """Return the error line of a failed run, after checking it is the only output."""
    assert done.returncode != 0
    assert done.stdout == ''
    assert 'Traceback' not in done.stderr
    assert done.stderr.count('\n') == 1, done.stderr
    return done.stderr


@pytest.mark.parametrize(
    ('args', 'texts'),
    [
        # used to be accepted and print a 9 m sag on the 1.8 m fork
        (('--kappa', '5'), ('--kappa', '[0.001, 0.3] [-]', 'got 5.0')),
        (('--kappa', '0.0001'), ('--kappa', '[0.001, 0.3] [-]')),
        (('--length-m', '25'), ('--length-m', '[0.05, 20.0] [m]')),
        (('--height-m', '1'), ('--height-m', '0.5] [m]')),
        (('--youngs-modulus-pa', '1e3'), ('--youngs-modulus-pa', '[1000000.0, ')),
        (('--density-kgpm3', '3e4'), ('--density-kgpm3', '25000.0] [kg/m^3]')),
        (('--gravity-mps2', '40'), ('--gravity-mps2', '30.0] [m/s^2]')),
        (('--payload-kg', '2000'), ('--payload-kg', '1000.0] [kg]')),
        (('--modes', '21'), ('--modes', '[1, 20]')),
    ],
)
def test_sim_node_ranges_bound_the_fork_options(args, texts):
    line = one_line_error(run_modes('--json', *args))
    for text in texts:
        assert text in line


def test_the_range_ends_are_accepted():
    """kappa = 0.3, sim_node's upper bound, is a valid fork: its sag is kappa L."""
    done = run_modes('--json', '--kappa', '0.3')
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)['static_tip_deflection_m'] == pytest.approx(0.3 * 1.8, rel=0.02)
