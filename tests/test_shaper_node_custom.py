"""shaper_node with ``shaper_type: custom``: a given impulse sequence, loaded as ros2 param load.

Also the sequences too long to stream, given or designed: refused, the shaper in force goes on.

``ros2 param load NODE FILE`` is ``AsyncParameterClient.load_parameter_file(FILE,
use_wildcard=True)``: one non-atomic SetParameters request of the file's entries, which the
node validates as a whole (a sequence of a new length cannot pass one array at a time).
The node is built in the test's own process and Context (conftest.py's ``start_in_process``).
"""

from pathlib import Path

import numpy as np
from flexlink_shaper.batch import shape_batch
from flexlink_shaper.config import MAX_PARAMETER_ENTRIES
from flexlink_shaper.shapers import MAX_IMPULSES, Shaper

from tests.test_shaper_node import LOADED_MACHINE_ARGS, NS_PER_S, Link, _ramp_stream, _vector

#: A sequence no core design gives (a negative impulse, uneven times): amplitudes [-], times [s].
AMPLITUDES = [0.6, -0.2, 0.6]
TIMES_S = [0.0, 0.17, 0.41]
#: What the second test starts with: a two-impulse sequence [-], [s].
START_AMPLITUDES = [0.5, 0.5]
START_TIMES_S = [0.0, 0.3]


def _params_file(path: Path, **values: object) -> Path:
    """Write a parameter file keyed ``/**`` (any node) with ``values``, in their order."""
    def text(v: object) -> str:
        if isinstance(v, bool):
            return 'true' if v else 'false'
        if isinstance(v, list):
            return '[' + ', '.join(repr(float(x)) for x in v) + ']'
        return repr(v)
    lines = ['/**:', '  ros__parameters:', *(f'    {k}: {text(v)}' for k, v in values.items())]
    path.write_text('\n'.join(lines) + '\n')
    return path


def _load(link: Link, path: Path) -> list:
    """``ros2 param load /shaper_node path``: the per-entry results."""
    client = link.ros.parameter_client('shaper_node')
    return list(link.ros.call(client.load_parameter_file(str(path), use_wildcard=True)).results)


def _in_force(link: Link, amplitudes: list[float], times_s: list[float]) -> bool:
    status = link.status[-1]
    return (status.shaper_type == 'custom' and len(status.times) == len(times_s)
            and np.allclose(status.times, times_s, rtol=1e-12, atol=0.0)
            and np.allclose(status.amplitudes, amplitudes, rtol=1e-12, atol=0.0))


def _assert_shapes_with(link: Link, shaper: Shaper) -> None:
    """Stream a ramp; every answer and the tail equal the batch convolution with ``shaper``."""
    start_ns = link.now_ns()
    stamps_ns, samples = _ramp_stream(80, start_ns)
    before = len(link.shaped)
    link.stream(stamps_ns, samples)
    link.wait_for(lambda: len(link.shaped) > before and np.allclose(
        _vector(link.shaped[-1]), samples[-1], atol=1e-12))
    got = {m.header.stamp.sec * NS_PER_S + m.header.stamp.nanosec: _vector(m)
           for m in link.shaped[before:]}
    assert set(stamps_ns) <= set(got), 'not every input answered'
    rel_s = (stamps_ns - start_ns) / NS_PER_S
    np.testing.assert_allclose([got[s] for s in stamps_ns], shape_batch(rel_s, samples, shaper),
                               rtol=1e-9, atol=1e-12)
    tail = sorted(s for s in got if s > stamps_ns[-1])
    assert tail, 'no tail after the input stopped'
    np.testing.assert_allclose(
        [got[s] for s in tail],
        shape_batch(rel_s, samples, shaper, times_s=(np.array(tail) - start_ns) / NS_PER_S),
        rtol=1e-9, atol=1e-12)


def _start(start_in_process, ros_node, *ros_args: str) -> Link:
    """shaper_node built in the test's process with LOADED_MACHINE_ARGS, then ``ros_args``."""
    from flexlink_shaper.shaper_node import ShaperNode

    return Link(ros_node, start_in_process(ShaperNode, *LOADED_MACHINE_ARGS, *ros_args))


def test_a_loaded_custom_shaper_shapes_as_the_batch_convolution(start_in_process, ros_node,
                                                                tmp_path) -> None:
    link = _start(start_in_process, ros_node)
    assert link.status[-1].shaper_type == 'ei2'
    # type and both arrays in one file: three impulses where the parameters held one
    path = _params_file(tmp_path / 'custom.yaml', shaper_type='custom',
                        custom_amplitudes=AMPLITUDES, custom_times_s=TIMES_S)
    results = _load(link, path)
    assert [r.successful for r in results] == [True] * 3, [r.reason for r in results]
    link.wait_for(lambda: _in_force(link, AMPLITUDES, TIMES_S))
    status = link.status[-1]
    assert list(status.design_frequencies) == [] and list(status.damping_ratios) == []
    assert status.duration == TIMES_S[-1]
    assert link.ros.get_remote('shaper_node', ['custom_amplitudes', 'custom_times_s']) == \
        [AMPLITUDES, TIMES_S]
    _assert_shapes_with(link, Shaper.given(AMPLITUDES, TIMES_S))


START_ARGS = ('-p', 'shaper_type:=custom',
              '-p', f'custom_amplitudes:={START_AMPLITUDES}',
              '-p', f'custom_times_s:={START_TIMES_S}')


def test_a_bad_custom_set_is_refused_and_the_old_one_keeps_shaping(start_in_process, ros_node,
                                                                   tmp_path) -> None:
    link = _start(start_in_process, ros_node, *START_ARGS)
    link.wait_for(lambda: _in_force(link, START_AMPLITUDES, START_TIMES_S))
    bad = [  # (file entries, the parameter the refusal names)
        ({'custom_amplitudes': [0.6, -0.2, 0.7], 'custom_times_s': TIMES_S}, 'custom_amplitudes'),
        ({'custom_amplitudes': AMPLITUDES}, 'custom_times_s'),  # 3 amplitudes, 2 times
        ({'custom_amplitudes': AMPLITUDES, 'custom_times_s': [0.1, 0.2, 0.4]}, 'custom_times_s'),
        ({'custom_amplitudes': AMPLITUDES, 'custom_times_s': [0.0, 0.2, 7.0]}, 'max_delay_s'),
        ({'schedule': True}, 'schedule'),
    ]
    for i, (entries, name) in enumerate(bad):
        results = _load(link, _params_file(tmp_path / f'bad{i}.yaml', **entries))
        assert len(results) == len(entries)
        assert not any(r.successful for r in results), (entries, [r.reason for r in results])
        assert all(r.reason.startswith(name) for r in results), (name, results[0].reason)
        assert '\n' not in results[0].reason
    link.wait_for(lambda: link.status[-1].rejected_parameter_changes == sum(
        len(entries) for entries, _ in bad))
    assert 'custom_times_s' in link.status[-1].last_rejection or \
        'schedule' in link.status[-1].last_rejection
    assert link.ros.get_remote('shaper_node', ['custom_amplitudes', 'custom_times_s',
                                               'schedule']) == \
        [START_AMPLITUDES, START_TIMES_S, False]
    assert _in_force(link, START_AMPLITUDES, START_TIMES_S)
    _assert_shapes_with(link, Shaper.given(START_AMPLITUDES, START_TIMES_S))
    assert link.proc.running()


def test_a_shaper_too_long_to_stream_is_refused_and_the_old_one_keeps_shaping(
        start_in_process, ros_node, tmp_path) -> None:
    """24 ZV modes would be 16.8 million impulses: refused by the count, as long sequences are."""
    link = _start(start_in_process, ros_node, *START_ARGS)
    link.wait_for(lambda: _in_force(link, START_AMPLITUDES, START_TIMES_S))
    n = MAX_IMPULSES + 1
    bad = [  # (file entries, the start and the end of the refusal)
        ({'shaper_type': 'zv', 'frequencies_hz': [1.0 + 0.5 * i for i in range(24)]},
         f'frequencies_hz must make at most {MAX_IMPULSES} impulses in all',
         'got 24 modes of shaper_type zv, the first 9 of which make 512'),
        ({'custom_amplitudes': [1.0 / n] * n, 'custom_times_s': [0.01 * i for i in range(n)]},
         f'custom_amplitudes must have at most {MAX_IMPULSES} entries', f'got {n}'),
        ({'frequencies_hz': [1.46] * (MAX_PARAMETER_ENTRIES + 1)},
         f'frequencies_hz must have at most {MAX_PARAMETER_ENTRIES} entries',
         f'got {MAX_PARAMETER_ENTRIES + 1}'),
    ]
    for i, (entries, start, end) in enumerate(bad):
        results = _load(link, _params_file(tmp_path / f'long{i}.yaml', **entries))
        assert len(results) == len(entries)
        assert not any(r.successful for r in results), [r.reason for r in results]
        reason = results[0].reason
        assert reason.startswith(start) and end in reason and '\n' not in reason, reason
        assert all(r.reason.startswith(start) for r in results), [r.reason for r in results]
    link.wait_for(lambda: link.status[-1].rejected_parameter_changes == sum(
        len(entries) for entries, _, _ in bad))
    assert link.ros.get_remote('shaper_node', ['shaper_type', 'custom_amplitudes']) == \
        ['custom', START_AMPLITUDES]
    assert _in_force(link, START_AMPLITUDES, START_TIMES_S)
    _assert_shapes_with(link, Shaper.given(START_AMPLITUDES, START_TIMES_S))
    assert link.proc.running()
