"""bench-identification end to end: the per-cell table against the Cramér-Rao bound."""

import json
import subprocess

import pytest

from tests.cli_runner import run_script

VERDICTS = {'met', 'bound above goal', 'at the bound', 'missed'}


def _bench(*args: str) -> subprocess.CompletedProcess[str]:
    # one BLAS thread (a multi-threaded one spins on the pencil's SVD on a loaded machine):
    # OpenBLAS reads OPENBLAS_NUM_THREADS when it loads, so it is the test process's, which
    # scripts/flexlink test sets to 1 in both lanes
    return run_script('bench_identification.py', *args)


def test_the_goal_cells_carry_their_bound_and_verdict() -> None:
    done = _bench('--noises', '5', '--seeds', '1', '--drift-seeds', '0', '--json')
    result = json.loads(done.stdout)
    cells = result['cells']
    assert len(cells) == 4 * 3 * 3 and all(c['identified'] == c['draws'] == 1 for c in cells)
    for c in cells:
        assert c['crb_freq'] > 0.0 and c['crb_damping'] > 0.0
        assert c['freq_efficiency'] == pytest.approx(c['rms_freq_error'] / c['crb_freq'])
        assert set(c['verdicts']) <= VERDICTS
        # the verdict follows the bound: above the goal, nothing else can be said
        assert (c['verdicts'][0] == 'bound above goal') == (c['crb_freq'] > 5e-4)
        assert (c['verdicts'][1] == 'bound above goal') == (c['crb_damping'] > 0.05)
    # 1 Hz, zeta 0.005 over 3 s at 5 % noise: the bound is far above both goals
    worst = next(c for c in cells if (c['frequency_hz'], c['damping'], c['record_s'])
                 == (1.0, 0.005, 3.0))
    assert worst['verdicts'] == ['bound above goal', 'bound above goal']
    goal = result['goal']
    assert goal['cells'] == len(cells) and 0 < goal['met'] < len(cells)
    assert done.returncode == (1 if goal['missed'] else 0)


@pytest.mark.parametrize('args', [['--seeds', '0'], ['--noises', '5,200'], ['--rate-hz', 'nan'],
                                  ['--drift-seeds', '-1']])
def test_settings_it_cannot_honour_are_refused_in_one_line(args: list[str]) -> None:
    done = _bench(*args)
    assert done.returncode == 2 and done.stdout == ''
    assert done.stderr.count('\n') == 1 and 'error:' in done.stderr
