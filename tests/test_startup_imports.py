"""Nodes and CLIs start without importing the heavy libraries their start does not use.

scipy.signal, .interpolate, .optimize, .linalg, .integrate and matplotlib cost 0.5-1.3 s of
CPU each to import (docs/design/startup.md); the package modules import them in the functions
that use them. Each check runs a fresh interpreter with ``-X importtime``, whose report lists
every module the process imported, so nothing this test process has loaded can hide one.
"""

import json
import subprocess
import sys
from pathlib import Path

import pytest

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


def imported(*args: str) -> tuple[set[str], subprocess.CompletedProcess[str]]:
    """Run ``python -X importtime ARGS`` in this suite's environment; the modules it imported."""
    done = subprocess.run([sys.executable, '-X', 'importtime', *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=120, check=False)
    modules = {line.rsplit('|', 1)[1].strip() for line in done.stderr.splitlines()
               if line.startswith('import time:') and '|' in line}
    modules.discard('imported package')  # the report's header
    return modules, done


def heavy_in(modules: set[str]) -> list[str]:
    """Return the heavy packages (`HEAVY`) among `modules`, sorted."""
    return sorted(m for m in modules if m.startswith(HEAVY))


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


@pytest.mark.parametrize('module', NODE_MODULES)
def test_node_modules_import_no_heavy_library(module: str, ros_domain: int) -> None:
    modules, done = imported('-c', f'import {module}')
    assert done.returncode == 0, done.stderr[-2000:]
    assert module in modules  # the report does list what was imported
    assert heavy_in(modules) == []


def _help_imports_no_heavy_library(cli: str) -> None:
    modules, done = imported(f'scripts/{cli}.py', '--help')
    assert done.returncode == 0, done.stderr[-2000:]
    assert 'usage:' in done.stdout
    assert heavy_in(modules) == []


@pytest.mark.parametrize('cli', CLIS)
def test_cli_help_imports_no_heavy_library(cli: str) -> None:
    _help_imports_no_heavy_library(cli)


def test_demo_help_imports_no_heavy_library(ros_domain: int) -> None:
    _help_imports_no_heavy_library('demo')  # demo.py imports rclpy: a ROS test


@pytest.mark.parametrize('cli', ERROR_CLIS)
def test_cli_argument_error_imports_no_heavy_library(cli: str) -> None:
    modules, done = imported(f'scripts/{cli}.py', '--no-such-option')
    assert done.returncode == 2, done.stderr[-2000:]
    assert ': error: ' in done.stderr
    assert heavy_in(modules) == []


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
