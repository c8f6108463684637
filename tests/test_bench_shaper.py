"""bench-shaper end to end: publisher, node and receiver processes, stamps matched one to one."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.long_running(33)  # its wall time on 2 cores [s]
def test_bench_shaper_reports_both_nodes_against_the_relay_of_the_same_run():
    done = subprocess.run(
        [sys.executable, str(ROOT / 'scripts' / 'bench_shaper.py'), '--rates-hz', '200',
         '--duration-s', '1', '--repeats', '2', '--sweep-hz', '200', '--sweep-duration-s', '1',
         '--settle-s', '0.5', '--skip-batch'],
        capture_output=True, text=True, env=dict(os.environ), timeout=300, check=False)
    assert done.returncode == 0, done.stdout + done.stderr
    rows: dict[tuple[str, str], list[str]] = {}
    for line in done.stdout.splitlines():
        if line.startswith(('relay (events)  ', 'shaper_node (default)  ')) and 'Hz:' not in line:
            fields = line.split()
            rows[line.split('  ')[0], fields[-9]] = fields
    assert set(rows) == {(node, run) for node in ('relay (events)', 'shaper_node (default)')
                         for run in ('1', '2', 'all')}, done.stdout
    for (_, run), fields in rows.items():
        rate, sent, lost = fields[-8:-5]
        assert (float(rate), int(sent)) == (200.0, 400 if run == 'all' else 200)
        assert 0 <= int(lost) <= int(sent)
        assert float(fields[-1]) >= 0.0  # the node's CPU per input [us]
    for run in ('1', '2', 'all'):  # each against the relay of its own round, or all of them
        assert rows['relay (events)', run][-3:-1] == ['1.00', '1.00']
    limits = [line for line in done.stdout.splitlines() if '0 loss up to' in line]
    assert len(limits) == 2 and limits[0].startswith('relay (events)'), done.stdout
