"""bench-sim end to end: the core's per-step and batch rates, the node's achieved factor."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from tests.cli_runner import assert_refused_in_one_line

ROOT = Path(__file__).resolve().parents[1]


def _bench(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(ROOT / 'scripts' / 'bench_sim.py'), *args],
                          capture_output=True, text=True, env=dict(os.environ), timeout=600,
                          check=False)


@pytest.mark.parametrize(('args', 'named'), [
    (['--modes', '0'], '--modes'),
    (['--modes', '21'], '--modes'),
    (['--dt-s', '1.0'], '--dt-s'),
    (['--dt-s', 'nan'], '--dt-s'),
    (['--repeats', '0'], '--repeats'),
    (['--node-real-time-factor', '500'], '--node-real-time-factor'),
    (['--node-window-s', '0'], '--node-window-s'),
])
def test_settings_it_cannot_honour_are_refused_in_one_line(args: list[str], named: str) -> None:
    assert_refused_in_one_line(_bench(*args), named)


def test_rates_as_ratios_to_real_time_and_the_node_in_one_run() -> None:
    done = _bench('--modes', '2', '--repeats', '1', '--node-real-time-factor', '5',
                  '--node-window-s', '2')
    assert done.returncode == 0, done.stdout + done.stderr
    rows = re.findall(r'^ 2  (ramp-hold|constant)\s+(step\(\)|simulate\(\)|solve_ivp)\s+'
                      r'([\d,]+)\s+([\d,.]+)x', done.stdout, flags=re.MULTILINE)
    assert len(rows) == 6, done.stdout
    for _, _, steps_per_s, real_time in rows:  # dt = 1 ms: the ratio is steps/s / 1000
        ratio = float(real_time.replace(',', ''))
        assert ratio > 0.0
        assert ratio == pytest.approx(float(steps_per_s.replace(',', '')) / 1000, rel=0.01,
                                      abs=0.1)
    node = re.search(r'^\s+5\s+([\d.]+)x\s+([\d,]+)\s+([\d.]+)$', done.stdout, flags=re.MULTILINE)
    assert node is not None, done.stdout
    achieved, cpu_cores = float(node.group(1)), float(node.group(3))
    assert 0.0 < achieved <= 5.0 * 1.1  # never faster than asked (10 %: clock granularity)
    assert 0.0 < cpu_cores
