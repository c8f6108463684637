"""The CLIs' real entry points: ``scripts/flexlink COMMAND`` starts the script as a process.

The CLIs' behaviour is tested in-process (tests/cli_runner.py calls their ``main``); this
covers what those tests skip: the dispatch of ``scripts/flexlink`` (its shebang, setup check
and exec) and each script's ``sys.exit(main())``, once per script with ``--help`` (status 0,
the usage on stdout), and one unknown option (status 2, one line on stderr). That an
in-process run gives what the process gives (status, stdout, stderr) is checked on one script
for each way a run ends: a result, a usage error, a ``SystemExit`` message.

Each process costs the imports of its script (1-3 s of CPU), hence one run per script.
"""

import subprocess
import sys
from pathlib import Path

import pytest

from tests.cli_runner import run_script

ROOT = Path(__file__).resolve().parents[1]
TIMEOUT_S = 120.0  # a loaded 2-core machine: setup check, then the script's imports [s]
#: scripts/flexlink command -> the prog its usage starts with.
COMMANDS = {
    'analyze': 'flexlink analyze',
    'bag-recover': 'flexlink bag-recover',
    'bench-identification': 'flexlink bench-identification',
    'modes': 'flexlink modes',
    'plot': 'flexlink plot',
    'record': 'flexlink record',
    'shape-trajectory': 'flexlink shape-trajectory',
    'shaper': 'flexlink shaper',
    'simulate': 'flexlink simulate',
    'sweep': 'flexlink sweep',
    'tune': 'flexlink tune',
}
#: Scripts the tests run in-process that scripts/flexlink has no command for.
WITHOUT_COMMAND = ('bench_shaper_batch.py',)


def flexlink(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(ROOT / 'scripts' / 'flexlink'), *args], capture_output=True,
                          text=True, timeout=TIMEOUT_S, check=False)


@pytest.mark.parametrize('command', sorted(COMMANDS))
def test_help_through_flexlink(command: str) -> None:
    helped = flexlink(command, '--help')
    assert helped.returncode == 0, helped.stderr
    assert helped.stdout.startswith(f'usage: {COMMANDS[command]} '), helped.stdout
    assert helped.stderr == ''


def test_a_bad_option_through_flexlink_is_status_2_and_one_line() -> None:
    refused = flexlink('shaper', '--no-such-option')
    assert refused.returncode == 2 and refused.stdout == ''
    assert refused.stderr == 'flexlink shaper: error: unrecognized arguments: --no-such-option\n'


@pytest.mark.parametrize('script', WITHOUT_COMMAND)
def test_help_of_a_script_without_command(script: str) -> None:
    helped = subprocess.run([sys.executable, str(ROOT / 'scripts' / script), '--help'],
                            capture_output=True, text=True, timeout=TIMEOUT_S, check=False)
    assert helped.returncode == 0, helped.stderr
    assert helped.stdout.startswith(f'usage: {script} '), helped.stdout


@pytest.mark.parametrize('args', [
    ('--type', 'zv', '--frequency-hz', '2.0', '--json'),  # a result on stdout, status 0
    ('--frequency-hz', '0'),  # a usage error: status 2
    ('--plot', 'MISSING/x.png'),  # a one-line SystemExit message: status 1
], ids=['result', 'usage-error', 'exit-message'])
def test_an_in_process_run_gives_what_the_process_gives(args: tuple[str, ...],
                                                          tmp_path: Path) -> None:
    argv = [a.replace('MISSING', str(tmp_path / 'missing')) for a in args]
    done = subprocess.run([sys.executable, str(ROOT / 'scripts' / 'shaper.py'), *argv],
                          capture_output=True, text=True, timeout=TIMEOUT_S, check=False)
    here = run_script('shaper.py', *argv)
    assert (here.returncode, here.stdout, here.stderr) == \
        (done.returncode, done.stdout, done.stderr)
