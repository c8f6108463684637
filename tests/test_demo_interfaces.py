"""The demo's interfaces agree: a velocity or a trajectory leaves the acceleration's residual.

Each shaped case of the demo (ZV and two-hump EI on modes 1+2) runs through the nodes, in
threads of the test's process (``in_process``; ``tests/test_two_hosts.py`` runs the closed
loop through the installed executables), on the two other interfaces (``scripts/flexlink demo
--interface``): twist (TwistStamped, differentiated by sim_node) and trajectory (one
JointTrajectory through trajectory_shaper_node), with the demo's own run specifications and
analysis. Input shaping is linear, so they carry the acceleration interface's shaped motion:
each residual must agree within 2 % with the pure-core twin of the acceleration pipeline (what
``tests/test_demo.py`` holds the demo's acceleration runs to, at the same 2 %).
"""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

AGREEMENT = 0.02  # twist / trajectory residual vs the accel pipeline's twin, relative [-]
WINDOW_TOL_S = 1e-6  # the window start is found from the commands' stamps: float noise [s]
# An upper bound: lockstep lets the nodes set the pace (ros_pipeline caps a trajectory's).
# At 10x and 20x (link_state at 5 and 10 kHz) the recorder lost link_state in bursts while
# the machine was loaded, and a peak-to-peak residual read off fewer samples comes out low;
# the trajectory runs at 4x anyway (ros_pipeline's cap).
REAL_TIME_FACTOR = 4.0  # [-]
RUN_TIMEOUT_S = 600  # two closed-loop runs on a loaded 2-core machine [s]


def _lost_link_states(bag: Path) -> int:
    """Return the link_state messages the recorder reports lost (its metadata.yaml)."""
    from flexlink_tools.loss_tally import lost_by_topic

    return sum(n for topic, n in lost_by_topic(bag).items() if topic.endswith('/link_state'))


@pytest.mark.long_running(12)  # its wall time on 2 cores [s]
@pytest.mark.timeout(RUN_TIMEOUT_S)
@pytest.mark.parametrize('case_name', ['zv', 'ei2'])
def test_twist_and_trajectory_leave_the_accel_residual(case_name: str, tmp_path: Path,
                                                       script_module) -> None:
    demo = script_module('demo')
    from flexlink_tools.ros_pipeline import run_closed_loop

    scenario = demo.scenario()
    case = next(c for c in scenario.cases if c.name == case_name)
    twin = None
    for interface in ('twist', 'trajectory'):
        spec = demo.run_spec(case, interface, scenario.record_s, REAL_TIME_FACTOR)
        bag = run_closed_loop(spec, tmp_path / interface, in_process=True)
        assert _lost_link_states(bag) == 0, f'{interface}: the recorder lost link_state'
        if twin is None:  # the twin shapes the acceleration interface, whatever the bag's
            delay_s, live, twin = demo.analyse(bag, scenario.model, scenario.profile,
                                               case.shaper)
        else:
            live = demo.measure(bag)
        # The shaped command reaches its final value a shaper duration after the ramp.
        assert live.window_start_s - live.motion_start_s == pytest.approx(
            scenario.profile.end_s + delay_s, abs=WINDOW_TOL_S), interface
        assert live.residual_p2p_m == pytest.approx(twin.residual_p2p_m, rel=AGREEMENT), (
            interface, live.residual_p2p_m, twin.residual_p2p_m)


def test_two_hosts_and_auto_retune_refuse_another_interface(tmp_path: Path) -> None:
    """They run the accel interface only: one line says so, and nothing runs."""
    for option in ('--two-hosts', '--auto-retune'):
        done = subprocess.run([sys.executable, str(ROOT / 'scripts' / 'demo.py'), '-o',
                               str(tmp_path / 'demo'), '--interface', 'twist', option],
                              capture_output=True, text=True, timeout=120, check=False)
        assert done.returncode == 2
        lines = done.stderr.strip().splitlines()
        assert len(lines) == 1, done.stderr
        assert 'does not go with --two-hosts or --auto-retune' in lines[0]
        assert not (tmp_path / 'demo').exists()
