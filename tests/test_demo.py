"""The main demo end to end, as ``scripts/flexlink demo --in-process`` runs it.

The same three runs and analysis as ``scripts/flexlink demo``, with every node of each run in
a thread of the demo's process (``ros_pipeline``'s ``in_process``) instead of a process each,
for a third of the CPU. The closed loop through the installed executables as processes is
``tests/test_two_hosts.py``'s (``run_across_hosts``: the same ``ClosedLoopRun``, each node a
process on one of two network namespaces), and each executable has its own tests.
"""

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
AGREEMENT = 0.02  # ROS pipeline vs pure-core simulate on the same scenario [-]
WINDOW_TOL_S = 1e-6  # the window start is found from the commands' stamps: float noise [s]


@pytest.mark.long_running(12)  # its wall time on 2 cores [s]
def test_demo_reproduces_the_papers_claims(tmp_path: Path, script_module) -> None:
    out = tmp_path / 'demo'
    done = subprocess.run([sys.executable, str(ROOT / 'scripts' / 'demo.py'), '-o', str(out),
                           '--in-process'],
                          capture_output=True, text=True, timeout=600, check=False)
    assert done.returncode == 0, done.stdout + done.stderr
    summary = json.loads((out / 'summary.json').read_text())
    runs = {r['case']: r for r in summary['runs']}
    assert set(runs) == {'none', 'zv', 'ei2'}
    assert all(c['held'] for c in summary['claims'])
    assert runs['ei2']['ratio_to_unshaped'] <= 0.10
    assert runs['ei2']['residual_p2p_m'] < runs['zv']['residual_p2p_m']
    ramp_end_s = script_module('demo').scenario().profile.end_s
    for run in runs.values():
        rel = abs(run['residual_p2p_m'] / run['simulate_residual_p2p_m'] - 1.0)
        assert rel <= AGREEMENT, (run['case'], rel)
        assert Path(run['bag'], 'metadata.yaml').is_file()
        # The shaped command reaches its final value a shaper duration after the ramp.
        assert run['window_start_s'] - run['motion_start_s'] == pytest.approx(
            ramp_end_s + run['shaper_duration_s'], abs=WINDOW_TOL_S), run['case']
    # The fork softens during the motion: omega_1 drops to about 0.944 of its base value.
    assert 0.93 < runs['none']['freq_ratio_min'] < 0.95
    png = out / 'comparison.png'
    assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    for name in ('none', 'zv', 'ei2', 'comparison.png', 'summary.txt'):
        assert name in done.stdout  # the demo names the files it wrote


def test_runs_side_by_side_need_names_of_their_own(tmp_path: Path) -> None:
    """Two runs of one name would share a namespace: refused before a process starts."""
    from flexlink_tools.ros_pipeline import PipelineError, RunSpec, run_in_sequence

    with pytest.raises(PipelineError, match='distinct names'):
        next(run_in_sequence([RunSpec('zv'), RunSpec('ei2'), RunSpec('zv')], tmp_path))
    assert not list(tmp_path.iterdir())
