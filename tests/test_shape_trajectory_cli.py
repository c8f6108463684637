"""scripts/shape_trajectory.py: a trajectory file in the form ros2 topic echo prints, shaped."""

import math

import numpy as np
import pytest
import yaml
from flexlink_shaper.shapers import design_multimode

NS_PER_S = 1_000_000_000


def _message(positions, velocities, times_s, names=('shoulder', 'axial')):
    points = [{'positions': list(p), 'velocities': list(v), 'accelerations': [], 'effort': [],
               'time_from_start': {'sec': int(t), 'nanosec': round((t % 1) * NS_PER_S)}}
              for p, v, t in zip(positions, velocities, times_s, strict=True)]
    return {'header': {'stamp': {'sec': 0, 'nanosec': 0}, 'frame_id': 'base'},
            'joint_names': list(names), 'points': points}


MOVE = _message([[0.0, 0.0], [0.5, 1.0], [1.0, 2.0]], [[0.0, 0.0], [0.6, 1.2], [0.0, 0.0]],
                [0.0, 1.0, 2.0])


def _write(path, message):
    # ros2 topic echo ends every message with a '---' line
    path.write_text(yaml.safe_dump(message, sort_keys=False) + '---\n')
    return path


def test_a_file_is_shaped_ending_exactly_and_plotted(tmp_path, script_module):
    cli = script_module('shape_trajectory')
    source = _write(tmp_path / 'move.yaml', MOVE)
    out, png = tmp_path / 'shaped.yaml', tmp_path / 'shaped.png'
    assert cli.main([str(source), '-o', str(out), '--type', 'zvd', '--frequency-hz', '1.46',
                     '--shaped-joints', 'axial', '--plot', str(png)]) == 0
    shaped = yaml.safe_load(out.read_text())
    assert shaped['joint_names'] == ['shoulder', 'axial']
    assert shaped['header'] == MOVE['header']
    shaper = design_multimode('zvd', [1.46])
    last = shaped['points'][-1]
    end_ns = last['time_from_start']['sec'] * NS_PER_S + last['time_from_start']['nanosec']
    assert end_ns == 2 * NS_PER_S + math.ceil(shaper.duration_s * NS_PER_S)
    assert last['positions'] == [1.0, 2.0] and last['velocities'] == [0.0, 0.0]
    positions = np.array([p['positions'] for p in shaped['points']])
    times_s = np.array([p['time_from_start']['sec'] + p['time_from_start']['nanosec'] / 1e9
                        for p in shaped['points']])
    # the shoulder is not shaped: it is at its end at 2 s, the axial joint only T_N later
    assert np.all(positions[times_s >= 2.0, 0] == 1.0)
    assert positions[np.argmax(times_s >= 2.0), 1] < 2.0 - 1e-3
    assert png.stat().st_size > 10_000


@pytest.mark.parametrize(('message', 'match'), [
    ({**MOVE, 'points': []}, 'points must hold at least one waypoint'),
    ({**MOVE, 'joint_names': ['a']}, r'points\[0\]\.positions must have 1 entries'),
    (_message([[0.0, 0.0], [1.0, math.nan]], [[], []], [0.0, 1.0]),
     r'points\[1\]\.positions must be finite'),
    (_message([[0.0, 0.0], [1.0, 1.0]], [[], []], [1.0, 1.0]),
     r'points\[1\]\.time_from_start must be later'),
])
def test_bad_files_end_with_one_line_naming_the_field(tmp_path, script_module, message,
                                                      match):
    cli = script_module('shape_trajectory')
    source = _write(tmp_path / 'bad.yaml', message)
    with pytest.raises(SystemExit, match=f'^flexlink shape-trajectory: error: {match}'):
        cli.main([str(source), '-o', str(tmp_path / 'out.yaml')])
    assert not (tmp_path / 'out.yaml').exists()


def test_an_unknown_shaped_joint_is_refused(tmp_path, script_module):
    cli = script_module('shape_trajectory')
    source = _write(tmp_path / 'move.yaml', MOVE)
    with pytest.raises(SystemExit, match=r"--shaped-joints names \['elbow'\]"):
        cli.main([str(source), '-o', str(tmp_path / 'out.yaml'), '--shaped-joints', 'elbow'])
