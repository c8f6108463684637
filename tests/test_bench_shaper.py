"""bench-shaper end to end: publisher, node and receiver processes, stamps matched one to one."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.cli_runner import assert_refused_in_one_line

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize(('args', 'named'), [
    (['--rates-hz', '20000'], 'rate 20000 Hz'),
    (['--rates-hz', 'nan'], 'rate nan Hz'),
    (['--duration-s', '0'], 'duration 0 s'),
    (['--rates-hz', '50', '--duration-s', '1'], 'a p99 needs'),
    (['--sweep-hz', '0'], 'rate 0 Hz'),
    (['--repeats', '0'], '--repeats'),
    (['--settle-s', '-1'], '--settle-s'),
    (['--joins', '-1'], '--joins'),
    (['--joins', '101'], '--joins'),
    (['--shaper-param', 'qos_depth'], '--shaper-param'),
])
def test_runs_it_cannot_honour_are_refused_in_one_line(args: list[str], named: str) -> None:
    done = subprocess.run([sys.executable, str(ROOT / 'scripts' / 'bench_shaper.py'), *args],
                          capture_output=True, text=True, env=dict(os.environ), timeout=60,
                          check=False)
    assert_refused_in_one_line(done, named)


@pytest.mark.long_running(33)  # its wall time on 2 cores [s]
def test_bench_shaper_reports_both_nodes_against_the_relay_of_the_same_run():
    done = subprocess.run(
        [sys.executable, str(ROOT / 'scripts' / 'bench_shaper.py'), '--rates-hz', '200',
         '--duration-s', '1', '--repeats', '2', '--sweep-hz', '200', '--sweep-duration-s', '1',
         '--settle-s', '0.5', '--joins', '1', '--skip-batch'],
        capture_output=True, text=True, env=dict(os.environ), timeout=300, check=False)
    assert done.returncode == 0, done.stdout + done.stderr
    assert '# a participant joins the domain 1 time during each stream' in done.stdout
    rows: dict[tuple[str, str], list[str]] = {}
    for line in done.stdout.splitlines():
        if line.startswith(('relay (events)  ', 'shaper_node (default)  ')) and 'Hz:' not in line:
            fields = line.split()
            rows[line.split('  ')[0], fields[-10]] = fields
    assert set(rows) == {(node, run) for node in ('relay (events)', 'shaper_node (default)')
                         for run in ('1', '2', 'all')}, done.stdout
    for (_, run), fields in rows.items():
        rate, sent, lost = fields[-9:-6]
        assert (float(rate), int(sent)) == (200.0, 400 if run == 'all' else 200)
        assert 0 <= int(lost) <= int(sent)
        p50, p99, top = (float(f) for f in fields[-6:-3])
        assert 0.0 < p50 <= p99 <= top  # latencies [us]
        assert float(fields[-1]) >= 0.0  # the node's CPU per input [us]
    for run in ('1', '2', 'all'):  # each against the relay of its own round, or all of them
        assert rows['relay (events)', run][-3:-1] == ['1.00', '1.00']
    limits = [line for line in done.stdout.splitlines() if '0 loss up to' in line]
    assert len(limits) == 2 and limits[0].startswith('relay (events)'), done.stdout


def test_a_run_that_never_started_is_started_once_more(script_module, monkeypatch,
                                                        capsys) -> None:
    """The receiver never saw the node: one line, one more attempt; twice: the line ends it."""
    bench = script_module('bench_shaper')
    attempts: list[str] = []
    outcomes = ['never', 'result']

    def once(target, rate_hz, duration_s, setup):
        attempts.append(target)
        if outcomes.pop(0) == 'never':
            msg = f"{target}: the receiver never saw the node's cmd_accel"
            raise bench.NeverMatchedError(msg)
        return 'measured'

    monkeypatch.setattr(bench, 'measure_once', once)
    assert bench.measure('relay (events)', 1000.0, 1.0) == 'measured'
    assert attempts == ['relay (events)'] * 2
    assert capsys.readouterr().err == ("relay (events): the receiver never saw the node's "
                                       'cmd_accel; starting the run again\n')
    outcomes[:] = ['never', 'never']
    with pytest.raises(SystemExit, match=r"never saw the node's cmd_accel$"):
        bench.measure('relay (events)', 1000.0, 1.0)
    assert len(attempts) == 4
