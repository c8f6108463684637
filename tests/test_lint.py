"""Static checks of the pure cores: ruff and mypy --strict."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ('flexlink_common', 'flexlink_shaper', 'flexlink_sim', 'flexlink_tools')


def pure_modules() -> list[str]:
    """Every module but the ROS side (``*_node.py``, ``ros_*.py``)."""
    src = ROOT / 'ros2_ws' / 'src'
    return sorted(str(p) for pkg in PACKAGES for p in (src / pkg / pkg).glob('*.py')
                  if not p.stem.endswith('_node') and not p.stem.startswith('ros_'))


def run(tool: str, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-m', tool, *args], cwd=ROOT, capture_output=True,
                          text=True, check=False)


def test_ruff_clean() -> None:
    out = run('ruff', 'check', '--no-cache', *pure_modules())
    assert out.returncode == 0, out.stdout + out.stderr


def test_mypy_strict_clean() -> None:
    out = run('mypy', '--strict', '--no-incremental', '--cache-dir=/dev/null', *pure_modules())
    assert out.returncode == 0, out.stdout + out.stderr
