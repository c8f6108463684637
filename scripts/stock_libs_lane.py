"""The second test lane: the tests that need no ROS, on Ubuntu 24.04's Python libraries.

``scripts/flexlink test --stock-libs [pytest args]`` runs them (``conftest.py --no-ros`` says
which those are) in a venv of their own, ``.venv-stock-libs``, holding the versions of
``requirements/stock-libs.txt``, on Python 3.12 (Ubuntu 24.04's) where the machine has one and
3.11 otherwise. The venv is stamped like ``.venv`` and reused while current. The ROS packages'
pure modules are imported from their sources (PYTHONPATH), without rclpy, and the message
definitions are found through an ament index of their sources (:func:`message_prefix`).

Before the tests the lane checks the stock install step itself: on an interpreter whose
"system" site holds only numpy and scipy (what a ros-base install brings), the step must leave
both as they are and ``scipy.linalg`` must import.

Stdlib only: it runs on the Python that runs scripts/flexlink.
"""

import glob
import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

PREFERRED_PYTHONS = ((3, 12), (3, 11))  # Ubuntu 24.04's, then the wheels'
# The environment of a sourced ROS or of scripts/flexlink env: none of it may reach the lane.
ROS_VARS = ('AMENT_PREFIX_PATH', 'CMAKE_PREFIX_PATH', 'PYTHONPATH', 'LD_LIBRARY_PATH',
            'ROS_DISTRO', 'ROS_VERSION', 'ROS_PYTHON_VERSION', 'COLCON_PREFIX_PATH', 'PYTHONHOME')
PURE_PACKAGES = ('flexlink_common', 'flexlink_shaper', 'flexlink_sim', 'flexlink_tools')
SYSTEM_LIBS = ('numpy', 'scipy')  # what a ros-base install brings of the stack


def say(msg: str) -> None:
    """Report progress on stderr, as scripts/flexlink does."""
    print(f'flexlink: {msg}', file=sys.stderr, flush=True)


def fail(msg: str) -> None:
    """Stop the lane with one line."""
    line = f'flexlink: {msg}'
    raise SystemExit(line)


def python_version(python: str) -> tuple[int, int] | None:
    """(major, minor) of ``python``, or None if it does not run (a pyenv shim without it)."""
    out = subprocess.run([python, '-c', 'import sys; print(*sys.version_info[:2])'],
                         capture_output=True, text=True, check=False)
    if out.returncode != 0:
        return None
    major, minor = out.stdout.split()
    return int(major), int(minor)


def find_python() -> str:
    """Return the interpreter of the lane: 3.12 on PATH or under pyenv, else 3.11."""
    pyenv = Path(os.environ.get('PYENV_ROOT', Path.home() / '.pyenv')) / 'versions'
    for major, minor in PREFERRED_PYTHONS:
        name = f'python{major}.{minor}'
        installed = sorted(glob.glob(str(pyenv / f'{major}.{minor}.*' / 'bin' / name)),
                           key=lambda p: [int(x) for x in re.findall(r'\d+', Path(p).parts[-3])],
                           reverse=True)
        for candidate in (shutil.which(name), *installed):
            if candidate and python_version(candidate) == (major, minor):
                return candidate
    wanted = ' or '.join(f'{a}.{b}' for a, b in PREFERRED_PYTHONS)
    fail(f'the stock-libs lane needs Python {wanted}; none found on PATH or under {pyenv}')
    raise AssertionError  # unreachable


def run(cmd: Sequence[str], what: str, env: dict[str, str] | None = None) -> str:
    """Run a step and return its stdout; stop the lane with its last line if it fails."""
    out = subprocess.run(list(cmd), capture_output=True, text=True, env=env, check=False)
    if out.returncode != 0:
        last = ((out.stderr or out.stdout).strip().splitlines() or ['no output'])[-1]
        fail(f'stock-libs lane: {what} failed: {last}')
    return out.stdout


def clean_env() -> dict[str, str]:
    """Return this environment without a sourced ROS, a venv or a PYTHONPATH."""
    return {k: v for k, v in os.environ.items() if k not in ROS_VARS and k != 'VIRTUAL_ENV'}


def digest(files: Sequence[Path], extra: str) -> str:
    """Hash the names and contents of ``files`` with ``extra``."""
    h = hashlib.sha256(extra.encode())
    for f in files:
        h.update(f.name.encode())
        h.update(f.read_bytes())
    return h.hexdigest()


def pinned(requirements: Path, names: Sequence[str]) -> list[str]:
    """Return the ``name==version`` lines of ``requirements`` for ``names`` (one pin each)."""
    pins = [line.strip() for line in requirements.read_text().splitlines()
            if line.split('==')[0].strip().lower() in names and '==' in line]
    if len(pins) != len(names):
        fail(f'{requirements} must pin each of {", ".join(names)} once with ==')
    return pins


def ensure_venv(venv: Path, python: str, requirements: Sequence[Path], base: str) -> bool:
    """Create ``venv`` from ``python`` and install ``requirements``; False if already current."""
    stamp = venv / '.flexlink-requirements.sha256'
    want = digest(requirements, extra=f'{python} {python_version(python)} {base}')
    if (venv / 'bin' / 'python').exists() and stamp.exists() and stamp.read_text().strip() == want:
        return False
    shutil.rmtree(venv, ignore_errors=True)
    say(f'stock-libs lane: creating {venv} ({python})')
    run([python, '-m', 'venv', str(venv)], 'creating the venv', env=clean_env())
    pip = [str(venv / 'bin' / 'python'), '-m', 'pip', 'install', '--disable-pip-version-check',
           '-q']
    for req in requirements:
        pip += ['-r', str(req)]
    run(pip, 'pip install', env=clean_env())
    stamp.write_text(want + '\n')
    return True


def check_stock_install(root: Path, lane: Path, python: str,
                        stock_install_command: Callable[[Path], list[str]]) -> str:
    """Run the stock install step over a "system" numpy + scipy; return a one-line result.

    The system site is faithful to a Debian/Ubuntu one: numpy and scipy installed (with their
    dist-info, as apt's packages have) into a directory of their own, which a ``.pth`` file
    appends to the path of a venv made with --system-site-packages. pip sees them as installed
    and outside the environment: it never uninstalls them, but would shadow them with a venv
    copy if a requirement or constraint asked for another version, as on a real install.
    """
    check = lane / 'stock-install-check'
    system, venv = check / 'system', check / 'venv'
    libs = pinned(root / 'requirements' / 'stock-libs.txt', SYSTEM_LIBS)
    stamp = check / '.flexlink-system.sha256'
    # A change of what the step installs starts from a clean "system" again.
    step = stock_install_command(venv / 'bin' / 'python')
    inputs = [Path(arg) for arg in step if arg.endswith('.txt')]
    want = digest(inputs, extra=f'{python} {python_version(python)} {libs}')
    if not (stamp.exists() and stamp.read_text().strip() == want):
        shutil.rmtree(check, ignore_errors=True)
        say(f'stock-libs lane: a "system" site with {" ".join(libs)} in {check}')
        run([str(lane / 'bin' / 'python'), '-m', 'pip', 'install', '--disable-pip-version-check',
             '-q', '--target', str(system), *libs], 'installing the system numpy and scipy',
            env=clean_env())
        run([python, '-m', 'venv', '--system-site-packages', str(venv)],
            'creating the stock venv', env=clean_env())
        purelib = run([str(venv / 'bin' / 'python'), '-c',
                       'import sysconfig; print(sysconfig.get_paths()["purelib"])'],
                      'locating site-packages', env=clean_env()).strip()
        Path(purelib, '_flexlink_system_site.pth').write_text(f'{system}\n')
        stamp.write_text(want + '\n')
    run(step, 'the stock install step', env=clean_env())
    probe = ('import json, numpy, scipy, scipy.linalg; print(json.dumps('
             '{m.__name__: [m.__version__, m.__file__] for m in (numpy, scipy)}))')
    found = json.loads(run([str(venv / 'bin' / 'python'), '-c', probe],
                           'import scipy.linalg after the stock install step', env=clean_env()))
    for lib in libs:
        name, version = lib.split('==')
        have, where = found[name]
        if have != version or not Path(where).is_relative_to(system):
            fail(f'stock-libs lane: the stock install step replaced the system {name} '
                 f'{version} with {have} ({where})')
    return f'stock install step keeps the system {" and ".join(libs)}; scipy.linalg imports'


def message_prefix(root: Path, lane: Path) -> Path:
    """Index the message packages of ros2_ws/src from their sources, as colcon installs them.

    What the pure code reads through the ament index is only ``share/<pkg>/msg/*.msg`` (bag
    type definitions); the prefix links those folders, so it is always the sources' state.
    """
    prefix = lane / 'ament-prefix'
    shutil.rmtree(prefix, ignore_errors=True)
    index = prefix / 'share' / 'ament_index' / 'resource_index' / 'packages'
    index.mkdir(parents=True)
    for msg_dir in sorted((root / 'ros2_ws' / 'src').glob('*/msg')):
        package = msg_dir.parent.name
        (index / package).write_text('')
        (prefix / 'share' / package).mkdir()
        (prefix / 'share' / package / 'msg').symlink_to(msg_dir, target_is_directory=True)
    return prefix


def prepare(root: Path, stock_install_command: Callable[[Path], list[str]],
            pytest_args: Sequence[str]) -> tuple[dict[str, str], list[str]]:
    """Make the lane's venv current and check the stock install; return pytest's env and argv."""
    start = time.monotonic()
    lane = Path(os.environ.get('FLEXLINK_STOCK_LIBS_VENV', root / '.venv-stock-libs'))
    python = find_python()
    reqs = [root / 'requirements' / name for name in ('stock-libs.txt', 'python-stock-ros.txt')]
    changed = ensure_venv(lane, python, reqs, base=str(reqs[0]))
    say(f'stock-libs lane: venv {"created" if changed else "current"} '
        f'({time.monotonic() - start:.1f} s)')
    say(f'stock-libs lane: {check_stock_install(root, lane, python, stock_install_command)} '
        f'({time.monotonic() - start:.1f} s)')
    env = clean_env()
    env['VIRTUAL_ENV'] = str(lane)
    env['PATH'] = f'{lane / "bin"}{os.pathsep}{env.get("PATH", "")}'
    src = root / 'ros2_ws' / 'src'
    env['PYTHONPATH'] = os.pathsep.join(str(src / pkg) for pkg in PURE_PACKAGES)
    env['AMENT_PREFIX_PATH'] = str(message_prefix(root, lane))
    # One BLAS thread unless the user asks for more, as in the main lane (scripts/flexlink's
    # base_env): the CLIs' tests run in the pytest process and inherit its BLAS.
    env.setdefault('OPENBLAS_NUM_THREADS', '1')
    argv = [str(lane / 'bin' / 'python'), '-m', 'pytest', '-c', str(root / 'pyproject.toml'),
            '--rootdir', str(root), '--no-ros', *pytest_args]
    return env, argv
