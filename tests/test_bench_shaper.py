"""bench-shaper end to end: publisher, node and receiver processes, stamps matched one to one."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.long_running(28)  # its wall time on 2 cores [s]
def test_bench_shaper_reports_both_nodes_against_the_relay_of_the_same_run():
    done = subprocess.run(
        [sys.executable, str(ROOT / 'scripts' / 'bench_shaper.py'), '--rates-hz', '200',
         '--duration-s', '1', '--sweep-hz', '200', '--sweep-duration-s', '1', '--skip-batch'],
        capture_output=True, text=True, env=dict(os.environ), timeout=300, check=False)
    assert done.returncode == 0, done.stdout + done.stderr
    rows = {line.split('  ')[0]: line.split() for line in done.stdout.splitlines()
            if line.startswith(('relay (events)  ', 'shaper_node (default)  '))
            and 'Hz:' not in line}
    assert set(rows) == {'relay (events)', 'shaper_node (default)'}, done.stdout
    for fields in rows.values():
        rate, sent, lost = fields[-7:-4]
        assert (float(rate), int(sent)) == (200.0, 200) and 0 <= int(lost) <= int(sent)
    assert rows['relay (events)'][-2:] == ['1.00', '1.00']  # the baseline of its own run
    limits = [line for line in done.stdout.splitlines() if '0 loss up to' in line]
    assert len(limits) == 2 and limits[0].startswith('relay (events)'), done.stdout
