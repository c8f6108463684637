"""flexlink record: record topics to a rosbag2 bag (MCAP storage) until Ctrl-C.

Examples
--------
    scripts/flexlink record -o runs/mine                         # cmd_accel_raw, cmd_accel,
                                                                 # link_state, shaper_status
    scripts/flexlink record -o runs/zv --namespace /zv --use-sim-time
    scripts/flexlink record -o runs/cmds --topics /robot/cmd_accel_raw /tf
    scripts/flexlink record --recover runs/killed                # same as bag-recover

Runs the ``recorder`` node of flexlink_tools (parameters in its README table) in the
foreground. Relative topic names resolve in ``--namespace``; each topic is subscribed when a
publisher appears, with the type and QoS it offers. Ctrl-C closes the bag (summary and
``metadata.yaml``); if the recorder is killed instead, ``--recover`` rewrites what it flushed.
"""

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from bag_recover import recover
from cli_common import OneLineArgumentParser
from flexlink_common.executor_names import EXECUTORS
from flexlink_common.param_table import override_args
from flexlink_tools.bag_reader import CLI_ERRORS
from flexlink_tools.recorder_config import DEFAULT_TOPICS, PARAMS
from flexlink_tools.topic_names import namespace_error
from ros_run import run_foreground

PROG = 'flexlink record'
_DEFAULTS = {spec.name: spec.default for spec in PARAMS}


def build_parser() -> OneLineArgumentParser:
    """Return the parser of the ``record`` command."""
    parser = OneLineArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument('-o', '--output-dir', type=Path, metavar='DIR',
                        help='bag folder to create (must not exist); with --recover, the '
                             'recovered bag (default BAG-recovered)')
    parser.add_argument('--recover', type=Path, metavar='BAG',
                        help='recover an unfinished bag instead of recording (see bag-recover)')
    parser.add_argument('--in-place', action='store_true',
                        help='with --recover: replace BAG by the recovered bag once complete')
    parser.add_argument('--topics', nargs='+', metavar='TOPIC',
                        default=DEFAULT_TOPICS.split(),
                        help=f'topics to record (default: {DEFAULT_TOPICS})')
    parser.add_argument('--namespace', default='', metavar='NS',
                        help='namespace of the recorder: relative topics resolve in it')
    parser.add_argument('--use-sim-time', action='store_true',
                        help='log times on /clock (simulated time) instead of the wall clock')
    parser.add_argument('--flush-period-s', type=float, default=_DEFAULTS['flush_period_s'],
                        help='longest time between flushes [s]: what a SIGKILL can lose '
                             f'(default {_DEFAULTS["flush_period_s"]})')
    parser.add_argument('--executor', choices=EXECUTORS,
                        default=_DEFAULTS['executor'],
                        help=f'rclpy executor (default {_DEFAULTS["executor"]}; '
                             'see scripts/flexlink bench-recorder)')
    return parser


def ros_args(args: argparse.Namespace) -> list[str]:
    """Return the recorder's ``--ros-args`` for the parsed options."""
    out = override_args({'output_dir': str(args.output_dir), 'topics': ' '.join(args.topics),
                         'flush_period_s': float(args.flush_period_s),
                         'executor': args.executor})
    if args.namespace.strip('/'):
        out += ['-r', f'__ns:=/{args.namespace.strip("/")}']
    if args.use_sim_time:
        out += override_args({'use_sim_time': True})
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``record``; return the exit status (the recorder's)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.recover is not None:
        if args.in_place and args.output_dir:
            parser.error('give -o or --in-place with --recover, not both')
        return recover(PROG, args.recover, args.output_dir, args.in_place)
    if args.output_dir is None:
        parser.error('-o/--output-dir is required (or --recover BAG)')
    if args.in_place:
        parser.error('--in-place goes with --recover')
    if error := namespace_error(args.namespace):
        parser.error(f'--namespace: {error}')
    if args.output_dir.exists():
        msg = f'{PROG}: error: {args.output_dir} exists already; not overwriting it'
        raise SystemExit(msg)
    try:
        status = run_foreground('flexlink_tools', 'recorder', ros_args(args))
    except CLI_ERRORS as err:
        msg = f'{PROG}: error: {err}'
        raise SystemExit(msg) from None
    return status


if __name__ == '__main__':
    sys.exit(main())
