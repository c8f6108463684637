r"""flexlink shape-trajectory: input-shape a joint trajectory file, as trajectory_shaper_node does.

Examples
--------
    ros2 topic echo --once /joint_trajectory_raw > move.yaml
    scripts/flexlink shape-trajectory move.yaml -o shaped.yaml --type ei2 --frequency-hz 1.46
    scripts/flexlink shape-trajectory move.yaml -o shaped.yaml --shaped-joints axial \\
        --sample-period-s 0.001 --plot shaped.png

The input is a ``trajectory_msgs/JointTrajectory`` in the YAML form ``ros2 topic echo`` prints
(the first message of the file); the output is one in the same form, for ``ros2 topic pub``.
The shaping is the node's (`flexlink_shaper.trajectory_shaping`): the trajectory is evaluated
as joint_trajectory_controller interpolates it, the shaped joints are shaped exactly in
position, velocity and acceleration, and the output's points, every ``--sample-period-s``, end
at the last waypoint the shaper's duration later. The header is kept (a zero stamp stays
zero: "start now"). ``--plot`` draws raw and shaped positions and velocities. Invalid input
ends the command with a one-line error naming the field, exit status 1.
"""

import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from cli_common import OneLineArgumentParser, one_line_errors, save_figure
from flexlink_shaper.errors import FlexlinkError, TrajectoryError
from flexlink_shaper.trajectory_config import SAMPLE_PERIOD_BOUNDS_S, joint_list
from flexlink_shaper.trajectory_interpolation import JointSpline
from flexlink_shaper.trajectory_shaping import (
    NS_PER_S,
    RawTrajectory,
    ShapedTrajectory,
    TrajectoryShaper,
)
from flexlink_shaper.validation import checked
from shaper_args import add_shaper_arguments, shaper_from_args


def build_parser() -> OneLineArgumentParser:
    """Return the parser of the ``shape-trajectory`` command."""
    parser = OneLineArgumentParser(prog='flexlink shape-trajectory',
                                   description=__doc__.splitlines()[0].split(': ', 1)[1])
    parser.add_argument('input', metavar='IN.yaml', help='JointTrajectory (ros2 topic echo)')
    parser.add_argument('-o', '--output', metavar='OUT.yaml', required=True,
                        help='shaped JointTrajectory to write')
    add_shaper_arguments(parser)
    parser.add_argument('--shaped-joints', nargs='*', default=[], metavar='JOINT',
                        help='joints to shape (default: every joint)')
    parser.add_argument('--sample-period-s', type=float, default=0.01, metavar='S',
                        help=f'period of the output points, in {SAMPLE_PERIOD_BOUNDS_S} '
                             '(default 0.01)')
    parser.add_argument('--plot', metavar='FILE', help='write a PNG of raw vs shaped motion')
    return parser


def _ns(value: Any, field: str) -> int:
    """Return a builtin_interfaces Time or Duration mapping as integer nanoseconds."""
    if not isinstance(value, Mapping):
        msg = f'{field} must be a mapping with sec and nanosec, got {value!r}'
        raise TrajectoryError(msg)
    try:
        sec: int = int(value.get('sec', 0))
        nanosec: int = int(value.get('nanosec', 0))
    except (TypeError, ValueError):
        msg = f'{field} must hold integer sec and nanosec, got {value!r}'
        raise TrajectoryError(msg) from None
    return int(sec * NS_PER_S + nanosec)


def _floats(value: Any, field: str) -> list[float]:
    if value is None:
        return []
    if not isinstance(value, Sequence) or isinstance(value, str):
        msg = f'{field} must be a list of numbers, got {value!r}'
        raise TrajectoryError(msg)
    try:
        return [float(v) for v in value]
    except (TypeError, ValueError):
        msg = f'{field} must be a list of numbers, got {value!r}'
        raise TrajectoryError(msg) from None


def read_trajectory(path: Path) -> tuple[RawTrajectory, str]:
    """Return the first JointTrajectory of a ``ros2 topic echo`` YAML file and its frame_id.

    Raises
    ------
    TrajectoryError
        Naming the field, for a file that is not such a message or an invalid trajectory.
    """
    try:
        documents = [d for d in yaml.safe_load_all(path.read_text()) if d is not None]
    except yaml.YAMLError as err:
        msg = f'{path}: not YAML: {" ".join(str(err).split())}'
        raise TrajectoryError(msg) from None
    if not documents or not isinstance(documents[0], Mapping):
        msg = f'{path}: no JointTrajectory message (a mapping with joint_names and points)'
        raise TrajectoryError(msg)
    message = documents[0]
    header = message.get('header') or {}
    names = message.get('joint_names')
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        msg = f'joint_names must be a list of strings, got {names!r}'
        raise TrajectoryError(msg)
    points = message.get('points')
    if not isinstance(points, list):
        msg = f'points must be a list, got {points!r}'
        raise TrajectoryError(msg)
    fields = []
    for k, point in enumerate(points):
        if not isinstance(point, Mapping):
            msg = f'points[{k}] must be a mapping, got {point!r}'
            raise TrajectoryError(msg)
        fields.append((_floats(point.get('positions'), f'points[{k}].positions'),
                       _floats(point.get('velocities'), f'points[{k}].velocities'),
                       _floats(point.get('accelerations'), f'points[{k}].accelerations'),
                       _ns(point.get('time_from_start', {}), f'points[{k}].time_from_start')))
    stamp_ns = _ns(header.get('stamp', {}), 'header.stamp')
    return RawTrajectory.from_points(names, stamp_ns, fields), str(header.get('frame_id', ''))


def to_message(shaped: ShapedTrajectory, frame_id: str) -> dict[str, Any]:
    """Return the shaped trajectory as the mapping ``ros2 topic echo`` prints."""
    sec, nanosec = divmod(shaped.start_ns, NS_PER_S)
    points = []
    for k, t_ns in enumerate(shaped.times_from_start_ns.tolist()):
        t_sec, t_nanosec = divmod(int(t_ns), NS_PER_S)
        points.append({'positions': shaped.positions[k].tolist(),
                       'velocities': shaped.velocities[k].tolist(),
                       'accelerations': shaped.accelerations[k].tolist(), 'effort': [],
                       'time_from_start': {'sec': t_sec, 'nanosec': t_nanosec}})
    return {'header': {'stamp': {'sec': sec, 'nanosec': nanosec}, 'frame_id': frame_id},
            'joint_names': list(shaped.joint_names), 'points': points}


def shape_file(args: Any) -> tuple[RawTrajectory, ShapedTrajectory, str]:
    """Shape the input file as the options say.

    Raises
    ------
    FlexlinkError
        For invalid options or input, naming the option or field.
    """
    shaper = shaper_from_args(args).shaper
    period_s = checked('--sample-period-s', args.sample_period_s, SAMPLE_PERIOD_BOUNDS_S)
    raw, frame_id = read_trajectory(Path(args.input))
    wanted = tuple(name for item in args.shaped_joints for name in joint_list(item))
    missing = [name for name in wanted if name not in raw.joint_names]
    if missing:
        msg = f'--shaped-joints names {missing}, which the trajectory does not have ' \
              f'(joint_names: {list(raw.joint_names)})'
        raise TrajectoryError(msg)
    mask = np.array([not wanted or name in wanted for name in raw.joint_names])
    shaped = TrajectoryShaper().shape(raw, raw.start_ns, shaper, mask,
                                      round(period_s * NS_PER_S))
    return raw, shaped, frame_id


def plot(raw: RawTrajectory, shaped: ShapedTrajectory, path: str) -> None:
    """Write raw and shaped positions and velocities of every joint against time to `path`.

    Raises
    ------
    OSError
        If the file cannot be written.
    """
    import matplotlib

    matplotlib.use('Agg')
    from matplotlib import pyplot as plt

    spline = JointSpline.from_waypoints(raw.waypoints(raw.start_ns))
    t_s = (shaped.times_from_start_ns + (shaped.start_ns - raw.start_ns)) / NS_PER_S
    raw_p, raw_v, _ = spline.evaluate(t_s)
    figure, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(8.0, 6.0))
    for j, name in enumerate(shaped.joint_names):
        color = f'C{j % 10}'
        top.plot(t_s, raw_p[:, j], color=color, linestyle='--', alpha=0.6)
        top.plot(t_s, shaped.positions[:, j], color=color, label=name)
        bottom.plot(t_s, raw_v[:, j], color=color, linestyle='--', alpha=0.6)
        bottom.plot(t_s, shaped.velocities[:, j], color=color)
    top.set_ylabel('position [rad or m]')
    bottom.set_ylabel('velocity [rad/s or m/s]')
    bottom.set_xlabel('time from the trajectory start [s]')
    top.set_title(f'raw (dashed) and shaped (solid), shaper {shaped.shaper.duration_s:.3g} s '
                  'long')
    top.legend(fontsize='small')
    for axes in (top, bottom):
        axes.grid(True, alpha=0.3)
    save_figure(figure, path)


def main(argv: list[str] | None = None) -> int:
    """Run the command; errors end it with one line (exit 1)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    with one_line_errors(parser.prog, (FlexlinkError,), args.output) as target:
        raw, shaped, frame_id = shape_file(args)
        text = yaml.safe_dump(to_message(shaped, frame_id), sort_keys=False)
        Path(args.output).write_text(text)
        if args.plot:
            target.path = args.plot
            plot(raw, shaped, args.plot)
    print(f'{args.output}: {shaped.times_from_start_ns.size} points, ends '
          f'{shaped.times_from_start_ns[-1] / NS_PER_S:.6f} s after the start (the last '
          f'waypoint plus the shaper duration {shaped.shaper.duration_s:.6f} s)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
