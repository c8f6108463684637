"""Nodes and CLIs start without importing the heavy libraries their start does not use.

scipy.signal, .interpolate, .optimize, .linalg, .integrate and matplotlib cost 0.5-1.3 s of
CPU each to import (docs/design/startup.md); the package modules import them in the functions
that use them. Each check runs a fresh interpreter, so that nothing this test process has
loaded can hide one: the node modules' imports in one, the CLIs' runs (``runpy``, as
``python scripts/CLI.py`` runs them) in another, each step followed by the heavy modules
loaded so far.
"""

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
#: What no node module import and no CLI's --help or argument error may load.
HEAVY = ('scipy.signal', 'scipy.interpolate', 'scipy.optimize', 'scipy.linalg',
         'scipy.integrate', 'matplotlib')
NODE_MODULES = ('flexlink_shaper.shaper_node', 'flexlink_shaper.trajectory_shaper_node',
                'flexlink_sim.sim_node', 'flexlink_tools.identifier_node',
                'flexlink_tools.command_generator_node', 'flexlink_tools.recorder_node',
                'flexlink_tools.replay_node')
#: The user-facing CLIs of scripts/ that need no ROS to print their help (demo.py does: below).
#: bench_sim.py and bench_shaper_batch.py import scipy at start on purpose: their timed
#: baselines (solve_ivp, oaconvolve) must not pay the import inside the timing.
CLIS = ('analyze', 'bag_recover', 'bench_identification', 'bench_trajectory', 'modes', 'plot',
        'record', 'render_params', 'replay', 'shape_trajectory', 'shaper', 'simulate',
        'sweep_schedule', 'tune')
#: CLIs whose argument errors (exit 2) are checked too: those that compute the most.
ERROR_CLIS = ('analyze', 'modes', 'plot', 'simulate', 'tune')


# Run in one fresh interpreter: each step (a module import, or a CLI run as ``python
# scripts/CLI.py ARGS`` runs it) in turn, and after each the heavy modules loaded so far. A
# step that loads one shows it, and so does every later step: the first such step is the one.
STEPS = r"""
import contextlib, io, importlib, json, runpy, sys
kind, steps = sys.argv[1], json.loads(sys.argv[2])
heavy = tuple(json.loads(sys.argv[3]))
sys.path.insert(0, 'scripts')
out = {}
for step in steps:
    status, stdout, stderr = 0, io.StringIO(), io.StringIO()
    if kind == 'import':
        importlib.import_module(step)
    else:
        cli, *args = step
        sys.argv = [f'scripts/{cli}.py', *args]
        with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
            try:
                runpy.run_path(f'scripts/{cli}.py', run_name='__main__')
            except SystemExit as stop:
                status = stop.code if isinstance(stop.code, int) else 1
    out[json.dumps(step)] = {'status': status, 'stdout': stdout.getvalue(),
                             'stderr': stderr.getvalue(),
                             'heavy': sorted(m for m in sys.modules if m.startswith(heavy))}
sys.__stdout__.write(json.dumps(out) + chr(10))
"""


def run_steps(kind: str, steps: list[Any]) -> dict[str, dict[str, Any]]:
    """Run ``steps`` in one fresh interpreter (`STEPS`); per step, what it gave."""
    done = subprocess.run([sys.executable, '-c', STEPS, kind, json.dumps(steps),
                           json.dumps(HEAVY)], cwd=ROOT, capture_output=True, text=True,
                          timeout=300, check=False)
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


def started(node_module: str, node_class: str, *overrides: tuple[str, object]) -> set[str]:
    """Return the heavy packages a process loaded to import and construct one node.

    The node is built in a fresh process (its own rclpy context, the run's ROS domain from the
    environment), with the parameter `overrides` given as (name, value) pairs, then destroyed.
    """
    code = (
        'import importlib, json, sys, rclpy\n'
        'from rclpy.parameter import Parameter\n'
        'rclpy.init()\n'
        f'node = getattr(importlib.import_module({node_module!r}), {node_class!r})(\n'
        f'    parameter_overrides=[Parameter(k, value=v) for k, v in {list(overrides)!r}])\n'
        'node.destroy_node()\n'
        'rclpy.shutdown()\n'
        f'print(json.dumps(sorted(m for m in sys.modules if m.startswith({HEAVY!r}))))\n')
    done = subprocess.run([sys.executable, '-c', code], cwd=ROOT, capture_output=True,
                          text=True, timeout=120, check=False)
    assert done.returncode == 0, done.stderr
    return {m.split('.')[0] if m.startswith('matplotlib') else '.'.join(m.split('.')[:2])
            for m in json.loads(done.stdout.strip().splitlines()[-1])}


def test_node_modules_import_no_heavy_library(ros_domain: int) -> None:
    results = run_steps('import', list(NODE_MODULES))
    for module in NODE_MODULES:
        got = results[json.dumps(module)]
        assert got['heavy'] == [], f'importing {module} loaded {got["heavy"]}'


def _cli_runs_import_no_heavy_library(clis: tuple[str, ...], args: list[str],
                                      status: int) -> None:
    results = run_steps('cli', [[cli, *args] for cli in clis])
    for cli in clis:
        got = results[json.dumps([cli, *args])]
        assert got['status'] == status, (cli, got['stderr'][-2000:])
        if status == 0:
            assert 'usage:' in got['stdout'], cli
        else:
            assert ': error: ' in got['stderr'], cli
        assert got['heavy'] == [], f'scripts/{cli}.py {" ".join(args)} loaded {got["heavy"]}'


def test_cli_help_imports_no_heavy_library() -> None:
    _cli_runs_import_no_heavy_library(CLIS, ['--help'], 0)


def test_demo_help_imports_no_heavy_library(ros_domain: int) -> None:
    # demo.py imports rclpy: a ROS test
    _cli_runs_import_no_heavy_library(('demo',), ['--help'], 0)


def test_cli_argument_error_imports_no_heavy_library() -> None:
    _cli_runs_import_no_heavy_library(ERROR_CLIS, ['--no-such-option'], 2)


def test_shaper_nodes_load_every_design_library_at_start(ros_domain: int) -> None:
    # even with a closed-form shaper and no schedule: a live change to EI or to a schedule
    # must not pay the import inside the node's executor, with commands waiting behind it
    design = {'scipy.optimize', 'scipy.interpolate'}
    assert design <= started('flexlink_shaper.shaper_node', 'ShaperNode', ('shaper_type', 'zv'))
    assert design <= started('flexlink_shaper.trajectory_shaper_node', 'TrajectoryShaperNode',
                             ('shaper_type', 'zvd'))
    assert design <= started('flexlink_shaper.shaper_node', 'ShaperNode')


def test_identifier_node_loads_its_fit_at_start(ros_domain: int) -> None:
    # not in the first window's callback, where the import would back up the queues
    assert {'scipy.linalg', 'scipy.optimize'} <= started('flexlink_tools.identifier_node',
                                                         'IdentifierNode')


def test_sim_node_builds_its_default_model_without_a_root_solver(ros_domain: int) -> None:
    # the cantilever roots of a model of up to 12 modes are tabulated (flexlink_sim.modes)
    loaded = started('flexlink_sim.sim_node', 'SimNode')
    assert 'scipy.linalg' in loaded  # the model was built
    assert 'scipy.optimize' not in loaded
    assert 'scipy.optimize' in started('flexlink_sim.sim_node', 'SimNode', ('num_modes', 13))
