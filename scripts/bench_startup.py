#!/usr/bin/env python3
"""Benchmark of start-up: CPU to import each node module and to print each CLI's --help.

Each row runs a fresh interpreter (the environment's python, this checkout's scripts) and
reports the best of ``--repeats`` runs of its CPU time (user + system, from the children's
rusage), and its ratio to a bare ``python -c pass`` measured in the same run. With
``--started`` it also builds each node (rclpy.init, the node with the parameters shown, destroy),
in a ROS domain reserved for the run and on the loopback only, as the test harness does.
Run: ``scripts/flexlink python scripts/bench_startup.py --started`` (docs/design/startup.md).
"""

import argparse
import resource
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
NODE_MODULES = ('flexlink_shaper.shaper_node', 'flexlink_shaper.trajectory_shaper_node',
                'flexlink_sim.sim_node', 'flexlink_tools.identifier_node',
                'flexlink_tools.command_generator_node', 'flexlink_tools.recorder_node',
                'flexlink_tools.replay_node')
#: Nodes built by --started: (module, class, parameter overrides).
STARTED: tuple[tuple[str, str, dict[str, object]], ...] = (
    ('flexlink_shaper.shaper_node', 'ShaperNode', {}),
    ('flexlink_shaper.shaper_node', 'ShaperNode', {'shaper_type': 'zv'}),
    ('flexlink_shaper.shaper_node', 'ShaperNode', {'shaper_type': 'zv', 'schedule': True}),
    ('flexlink_shaper.trajectory_shaper_node', 'TrajectoryShaperNode', {}),
    ('flexlink_sim.sim_node', 'SimNode', {}),
    ('flexlink_tools.identifier_node', 'IdentifierNode', {}),
)
BUILD_NODE = (
    'import importlib, rclpy\n'
    'from rclpy.parameter import Parameter\n'
    'rclpy.init()\n'
    'node = getattr(importlib.import_module({module!r}), {cls!r})(\n'
    '    parameter_overrides=[Parameter(k, value=v) for k, v in {params!r}.items()])\n'
    'node.destroy_node()\n'
    'rclpy.shutdown()\n')
CLIS = ('analyze', 'demo', 'modes', 'plot', 'shape_trajectory', 'shaper', 'simulate',
        'sweep_schedule', 'tune')


def best_cpu_s(cmd: Sequence[str], repeats: int, env: dict[str, str] | None = None) -> float:
    """Return the least CPU time [s] (user + system) of `repeats` runs of `cmd`."""
    best = float('inf')
    for _ in range(repeats):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        subprocess.run(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                       check=True, env=env)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        best = min(best, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime))
    return best


def main(argv: Sequence[str] | None = None) -> int:
    """Print one row per node module and CLI: CPU [s] and its ratio to a bare python."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeats', type=int, default=3, help='runs per row (default 3)')
    parser.add_argument('--started', action='store_true',
                        help='also build each node (needs ROS and domain_coordinator)')
    args = parser.parse_args(argv)
    python = sys.executable
    bare_s = best_cpu_s([python, '-c', 'pass'], args.repeats)
    rows = [(f'import {m}', [python, '-c', f'import {m}']) for m in NODE_MODULES]
    rows += [(f'scripts/{c}.py --help', [python, f'scripts/{c}.py', '--help']) for c in CLIS]
    print(f'best of {args.repeats}, CPU [s]; baseline python -c pass: {bare_s:.2f} s')
    for name, cmd in rows:
        report(name, best_cpu_s(cmd, args.repeats), bare_s)
    if args.started:
        bench_started(python, args.repeats, bare_s)
    return 0


def report(name: str, cpu_s: float, bare_s: float) -> None:
    """Print one row: what ran, its CPU [s] and the ratio to a bare python."""
    print(f'{name:<62} {cpu_s:5.2f} s  {cpu_s / bare_s:5.1f} x bare python')


def bench_started(python: str, repeats: int, bare_s: float) -> None:
    """Print a row per `STARTED` node: CPU to import, build and destroy it."""
    from ros_isolation import loopback_domain_env

    with loopback_domain_env() as env:
        for module, cls, params in STARTED:
            code = BUILD_NODE.format(module=module, cls=cls, params=params)
            shown = ', '.join(f'{k}={v}' for k, v in params.items()) or 'defaults'
            report(f'build {cls} ({shown})', best_cpu_s([python, '-c', code], repeats, env),
                   bare_s)


if __name__ == '__main__':
    sys.exit(main())
