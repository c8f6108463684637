"""Static checks of the whole project: ruff over every Python file, mypy --strict over the code.

- ruff (pyproject.toml's rule set) checks every Python file: the packages' modules (nodes and
  ``ros_*`` modules included), their ``setup.py`` and ``test/`` files, ``scripts/`` (the
  extensionless entry file ``scripts/flexlink`` too), ``tests/`` and ``conftest.py``.
- ``mypy --strict`` checks every module of the packages and every script (``scripts/*.py`` and
  ``scripts/flexlink``). Test files (``tests/``, the packages' ``test/``, ``conftest.py``) are
  left out of mypy, pytest fixtures and parametrised arguments being untyped by nature; the
  ``setup.py`` files are too (setuptools boilerplate, and three modules named ``setup`` cannot
  be checked in one run). Both stay ruff-clean.

The lists are derived from the tree, and `test_every_python_file_is_checked` walks the
checkout for Python files (``*.py`` and ``#!...python`` scripts) so that a new file, or a new
folder of them, cannot fall outside the gate unnoticed.
"""

import functools
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / 'ros2_ws' / 'src'
#: Generated or foreign trees inside the checkout (colcon's output), never checked.
NOT_SOURCES = {ROOT / 'ros2_ws' / name for name in ('build', 'install', 'log')}


def _rel(path: Path) -> str:
    return path.relative_to(ROOT).as_posix()


def _is_test(rel: str) -> bool:
    return rel == 'conftest.py' or rel.startswith('tests/') or '/test/' in rel


def _is_python_script(path: Path) -> bool:
    """Tell whether an extensionless file is a Python script (its ``#!`` line says so)."""
    with path.open('rb') as f:
        first = f.readline(200)
    return first.startswith(b'#!') and b'python' in first


def python_files_in_checkout() -> set[str]:
    """Return every Python file of the checkout, found by walking it (hidden folders aside)."""
    found = set()
    for folder, dirs, files in os.walk(ROOT):
        here = Path(folder)
        dirs[:] = [d for d in dirs if not d.startswith('.') and d != '__pycache__'
                   and here / d not in NOT_SOURCES]
        for name in files:
            path = here / name
            if name.endswith('.py') or ('.' not in name and _is_python_script(path)):
                found.add(_rel(path))
    return found


def ruff_files() -> list[str]:
    """Return the files ruff checks: every Python file under the project's source roots."""
    files = [*SRC.rglob('*.py'), *(ROOT / 'scripts').glob('*.py'), ROOT / 'scripts' / 'flexlink',
             *(ROOT / 'tests').glob('*.py'), ROOT / 'conftest.py']
    return sorted(_rel(p) for p in files)


def mypy_files() -> list[str]:
    """Return the files mypy --strict checks: ruff's but the tests and the setup.py files."""
    return [f for f in ruff_files() if not _is_test(f) and Path(f).name != 'setup.py']


def _run(tool: str, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, '-m', tool, *args], cwd=ROOT, capture_output=True,
                          text=True, check=False)


@functools.cache
def ruff_findings() -> dict[str, list[str]]:
    """Return ruff's findings per file (relative path -> 'line:col CODE message' lines)."""
    out = _run('ruff', 'check', '--no-cache', '--output-format', 'json', *ruff_files())
    if out.returncode not in (0, 1):  # 1: findings; anything else: ruff itself failed
        raise AssertionError(out.stdout + out.stderr)
    found: dict[str, list[str]] = {}
    for item in json.loads(out.stdout):
        where = item['location']
        found.setdefault(_rel(Path(item['filename'])), []).append(
            f"{where['row']}:{where['column']} {item['code']} {item['message']}")
    return found


@functools.cache
def mypy_findings() -> dict[str, list[str]]:
    """Return mypy --strict's errors per file (relative path -> 'line: message' lines)."""
    out = _run('mypy', '--strict', '--no-incremental', '--cache-dir=/dev/null', *mypy_files())
    found: dict[str, list[str]] = {}
    for line in out.stdout.splitlines():
        error = re.match(r'(?P<path>[^:]+):(?P<line>\d+): error: (?P<message>.*)', line)
        if error:
            found.setdefault(error['path'], []).append(f"{error['line']}: {error['message']}")
    if out.returncode != 0 and not found:  # mypy failed without an error line: a crash
        raise AssertionError(out.stdout + out.stderr)
    return found


def _report(findings: dict[str, list[str]]) -> str:
    return '\n'.join(f'{path}:{line}' for path in sorted(findings) for line in findings[path])


def test_every_python_file_is_checked() -> None:
    checked = set(ruff_files())
    assert 'scripts/flexlink' in checked and 'conftest.py' in checked
    assert python_files_in_checkout() == checked
    typed = set(mypy_files())
    untyped = {f for f in checked if _is_test(f) or Path(f).name == 'setup.py'}
    assert typed == checked - untyped
    # the gate covers the ROS side: nodes, ros_* modules and the scripts
    for required in ('ros2_ws/src/flexlink_tools/flexlink_tools/recorder_node.py',
                     'ros2_ws/src/flexlink_common/flexlink_common/ros_executor.py',
                     'scripts/bench_shaper.py', 'scripts/flexlink'):
        assert required in typed


def test_ruff_clean() -> None:
    failing = ruff_findings()
    assert not failing, _report(failing)


@pytest.mark.long_running(14)  # its wall time on 2 cores [s]
def test_mypy_strict_clean() -> None:
    failing = mypy_findings()
    assert not failing, _report(failing)
