"""flexlink replay: publish a bag's messages at their recorded timing, scaled by a rate.

Examples
--------
    scripts/flexlink replay runs/demo/none --topics cmd_accel_raw
    scripts/flexlink replay runs/mine --rate 2                    # twice as fast
    scripts/flexlink replay runs/demo/zv --topics cmd_accel_raw --namespace /retuned
    scripts/flexlink replay runs/mine --clock 100                 # and /clock at 100 Hz

Runs the ``replay`` node of flexlink_tools in the foreground: it waits for a subscriber on
every replayed topic (``--wait-s``), publishes the recorded CDR bytes unchanged with the
recorded spacing divided by ``--rate``, and exits when done. ``--namespace`` moves every topic
into that namespace (``/zv/cmd_accel_raw`` -> ``/retuned/cmd_accel_raw``): e.g. a recorded
controller stream through a shaper_node running with other parameters.
"""

import sys
from collections.abc import Sequence
from pathlib import Path

from cli_common import OneLineArgumentParser
from flexlink_common.param_table import override_args
from flexlink_tools.bag_reader import CLI_ERRORS, bag_topics
from flexlink_tools.replay_config import PARAMS, ReplayConfig
from ros_run import run_foreground

PROG = 'flexlink replay'
_DEFAULTS = {spec.name: spec.default for spec in PARAMS}


def build_parser() -> OneLineArgumentParser:
    """Return the parser of the ``replay`` command."""
    parser = OneLineArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument('bag', type=Path, metavar='BAG', help='bag folder to replay')
    parser.add_argument('--rate', type=float, default=_DEFAULTS['rate'],
                        help='speed factor [-]: 2 is twice as fast (default 1)')
    parser.add_argument('--topics', nargs='+', metavar='TOPIC',
                        help='topics to replay, by full name or last components (default all)')
    parser.add_argument('--namespace', default='', metavar='NS',
                        help='publish every topic in this namespace instead of its own')
    parser.add_argument('--wait-s', type=float, default=_DEFAULTS['wait_for_subscribers_s'],
                        help='wait this long for subscribers before starting [s] '
                             f'(default {_DEFAULTS["wait_for_subscribers_s"]})')
    parser.add_argument('--clock', type=float, default=_DEFAULTS['clock_rate_hz'], metavar='HZ',
                        help='publish /clock at HZ with the bag time reached (for nodes with '
                             'use_sim_time), as ros2 bag play --clock; default 0: none')
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``replay``; return the exit status (the replay node's)."""
    args = build_parser().parse_args(argv)
    topics = ' '.join(args.topics or ())
    try:
        # Check here what the node would refuse, so that bad input is one line and no node.
        config = ReplayConfig(bag=str(args.bag), rate=args.rate, topics=topics,
                              target_namespace=args.namespace,
                              wait_for_subscribers_s=args.wait_s, clock_rate_hz=args.clock)
        found = bag_topics(args.bag, config.topic_names)
        print(f'{PROG}: {args.bag}: {", ".join(found)}', flush=True)
        params = {'bag': str(args.bag), 'rate': float(args.rate), 'topics': topics,
                  'target_namespace': args.namespace,
                  'wait_for_subscribers_s': float(args.wait_s),
                  'clock_rate_hz': float(args.clock)}
        return run_foreground('flexlink_tools', 'replay', override_args(params))
    except CLI_ERRORS as err:
        msg = f'{PROG}: error: {err}'
        raise SystemExit(msg) from None


if __name__ == '__main__':
    sys.exit(main())
