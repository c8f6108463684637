"""Two "hosts" on one machine: the pipeline across two network namespaces joined by a veth pair.

shaper_node runs on one namespace, command_generator, sim_node and the recorder on the other
(:func:`flexlink_tools.ros_pipeline.run_across_hosts`); DDS finds the other side over the veth
only (ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET, ROS_STATIC_PEERS), on the run's ROS domain. The
namespaces (and so the veth) are removed after each test, whatever happened. Creating them
needs root: a test skips, saying why, only where ``ip netns add`` is not permitted.
"""

import shutil
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from flexlink_shaper.config import build_shaper
from flexlink_sim.config import SimConfig, beam_model_from_config
from flexlink_tools.analysis import RESIDUAL_WINDOW_S, analyze_run
from flexlink_tools.bag_reader import accel_arrays, link_state_arrays, read_bag
from flexlink_tools.generator_config import GeneratorConfig
from flexlink_tools.netns import NamespaceUnavailableError, TwoHosts
from flexlink_tools.ros_pipeline import (
    COMMAND_TIMEOUT_S,
    SIM_INPUT_DELAY_S,
    RunSpec,
    run_across_hosts,
)
from flexlink_tools.simulation import run_pipeline

ROOT = Path(__file__).resolve().parents[1]
AGREEMENT = 0.02  # the demo's tolerance: ROS pipeline vs pure-core simulate (test_demo) [-]
# The outage run: sim time at wall-clock speed, without lockstep (which would hold the clock
# while no command comes), and a 2 s cut of the link once the shaped command holds its plateau.
# Without lockstep a command that comes late is applied late: under load (load average 11 on
# the 2 cores) commands came up to 1.2 s late, which can also let the acceleration fall to 0
# outside the outage. So the test finds the fallback that overlaps the outage, and keeps sim
# time's lead over the physics (input_delay_s) small so that it begins early in the outage.
REAL_TIME_FACTOR = 1.0  # [-]
OUTAGE_S = 2.0  # the link is down this long [s, wall]
OUTAGE_AT_S = 3.0  # after the motion starts: ramp 1 s + ZV 0.34 s, then the plateau [s]
RECORD_S = 16.0  # recorded after the motion starts: the stream has long resumed by then [s]
SIM_RATE_HZ = 100.0  # sim_node's step and link_state rate: a fifth of the default's CPU [Hz]
MIN_ZERO_S = 0.3  # the fallback to zero lasts at least this long of the outage [s]
LINK_STATE_GAP_S = 0.1  # sim time runs on during the outage: no longer gap in link_state [s]
# How much later sim_node may read a command than the recorder beside it: on one core shared
# by two test workers it read one 0.08 s later than the recorder had [s, simulated = wall].
READER_SKEW_S = 0.25
OUTAGE_SHAPER = {'shaper_type': 'zv', 'frequencies_hz': [1.46], 'damping_ratios': [0.0]}


@pytest.fixture
def hosts() -> Iterator[TwoHosts]:
    """Two namespaces joined by a veth pair, removed at teardown (each ``ip`` call bounded)."""
    try:
        pair = TwoHosts()
    except NamespaceUnavailableError as err:
        pytest.skip(str(err))
    try:
        yield pair
    finally:
        pair.close()


@pytest.mark.long_running(16)  # its wall time on 2 cores [s]
def test_fig7_across_two_hosts_leaves_the_one_host_residual(
        hosts: TwoHosts, tmp_path: Path, ros_domain: int, script_module) -> None:
    """The demo's two-hump EI case of Fig. 7 with shaper_node on the other host.

    One host reproduces the pure-core twin (test_demo); across the veth the residual must too,
    to the demo's tolerance, and shaper_node's commands must have come over it.
    """
    demo, analyze = script_module('demo'), script_module('analyze')
    model = beam_model_from_config(SimConfig())
    case = next(c for c in demo.cases([float(f) for f in model.base_frequencies_hz])
                if c.name == 'ei2')
    shaper = build_shaper(demo.shaper_config(case.shaper))
    profile = GeneratorConfig().make_profile()  # the paper's ramp to 10.576 m/s^2 in 1 s
    record_s = profile.end_s + shaper.duration_s + RESIDUAL_WINDOW_S + demo.MARGIN_S
    spec = RunSpec(case.name, shaper=case.shaper, record_s=record_s, real_time_factor=3.0)
    bag = run_across_hosts(spec, tmp_path, hosts, ros_domain)
    across = analyze_run(analyze.load_run(bag).record).metrics
    twin = run_pipeline(model, profile, shaper).metrics
    print(f'{case.label}: two hosts {1e3 * across.residual_p2p_m:.4f} mm, simulate '
          f'{1e3 * twin.residual_p2p_m:.4f} mm')
    assert across.residual_p2p_m == pytest.approx(twin.residual_p2p_m, rel=AGREEMENT)
    shaped = read_bag(bag, [f'/{case.name}/cmd_accel'])[f'/{case.name}/cmd_accel']
    assert len(shaped) >= 100 * record_s  # every 10 ms of the run came from the other host


def test_demo_two_hosts_says_why_without_permission(tmp_path: Path) -> None:
    """Without the capabilities to create namespaces the demo says why in one line."""
    setpriv = shutil.which('setpriv')
    assert setpriv, 'setpriv (util-linux) is needed to drop the capabilities'
    done = subprocess.run([setpriv, '--inh-caps=-all', '--bounding-set=-all', sys.executable,
                           str(ROOT / 'scripts' / 'demo.py'), '-o', str(tmp_path / 'demo'),
                           '--two-hosts'],
                          capture_output=True, text=True, timeout=120, check=False)
    assert done.returncode != 0
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert lines[0].startswith('flexlink demo: --two-hosts: network namespaces are not '
                               'permitted here'), lines
    assert not (tmp_path / 'demo').exists()  # nothing ran


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Index ranges [start, end) where ``mask`` is true."""
    edges = np.flatnonzero(np.diff(np.r_[0, mask.astype(np.int8), 0]))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist(), strict=True))


@pytest.mark.long_running(25)  # its wall time on 2 cores [s]
def test_link_outage_falls_back_to_zero_and_resumes(hosts: TwoHosts, tmp_path: Path,
                                                    ros_domain: int) -> None:
    """Cut the veth for 2 s mid-move: sim_node holds 0 after its timeout, then resumes."""
    cut_at: list[float] = []  # fraction of the run when the link went down
    up_at: list[float] = []  # ... and when the watcher first saw it up again
    failures: list[BaseException] = []
    link_up = threading.Event()

    def outage() -> None:
        try:
            hosts.set_link(False)
            try:
                time.sleep(OUTAGE_S)  # the outage itself is timed
            finally:
                hosts.set_link(True)
        except BaseException as err:  # reported by the test's thread
            failures.append(err)
        finally:
            link_up.set()

    def progress(fraction: float) -> None:
        # The physics time done, as the run on the first host reports it.
        if not cut_at and fraction * RECORD_S >= OUTAGE_AT_S:
            cut_at.append(fraction)
            threading.Thread(target=outage, name='outage').start()
        elif cut_at and not up_at and link_up.is_set():
            up_at.append(fraction)

    spec = RunSpec('outage', shaper=OUTAGE_SHAPER, record_s=RECORD_S,
                   real_time_factor=REAL_TIME_FACTOR,
                   sim={'lockstep': False, 'command_timeout_s': COMMAND_TIMEOUT_S,
                        'publish_rate_hz': SIM_RATE_HZ})
    try:
        bag = run_across_hosts(spec, tmp_path, hosts, ros_domain, progress)
    finally:
        if cut_at:  # the link is up again before the namespaces go
            link_up.wait(timeout=OUTAGE_S + 30.0)
    assert cut_at and up_at, 'the run ended before the outage was over'
    assert not failures, failures
    plateau = GeneratorConfig().accel_mps2  # the generator's default ramp-hold [m/s^2]

    topics = read_bag(bag)
    start_s = accel_arrays(topics['/outage/cmd_accel_raw'])['time_s'][0]
    cut_s, up_s = (start_s + f * RECORD_S for f in (cut_at[0], up_at[0]))  # physics time [s]
    shaped_s = accel_arrays(topics['/outage/cmd_accel'])['time_s']
    # When each shaped command reached the first host, in physics time: the recorder logs on
    # the clock, which leads the physics by sim_node's input delay.
    arrived_s = topics['/outage/cmd_accel'].log_time_s - SIM_INPUT_DELAY_S
    state = link_state_arrays(topics['/outage/link_state'])
    t, applied = state['time_s'], state['base_acceleration_mps2']
    logs = '\n'.join(p.read_text() for p in (tmp_path / 'logs').glob('*.log'))

    assert np.max(np.diff(t)) <= LINK_STATE_GAP_S, 'sim time stalled during the run'
    assert np.any(np.isclose(applied[t < cut_s], plateau)), f'no plateau before the cut\n{logs}'
    # The fallback to 0 that the outage caused: the longest one overlapping it.
    moving = t >= t[np.flatnonzero(np.isclose(applied, plateau))[0]]
    during = [(i, j) for i, j in _runs(moving & (applied == 0.0))
              if t[i] < up_s and t[j - 1] >= cut_s]
    assert during, f'sim_node did not fall back to 0 during the outage\n{logs}'
    i, j = max(during, key=lambda r: r[1] - r[0])
    # Held through the outage: on a loaded machine a fallback that late commands caused may
    # begin just before the cut and run into it, so what is asserted is the zero held inside
    # the outage, and (below) that it began no sooner than the timeout allows.
    held_s = min(t[j - 1], up_s) - max(t[i], cut_s)
    assert held_s >= MIN_ZERO_S, (t[i], t[j - 1], cut_s, up_s)
    # ... which began no sooner than the command timeout after the last command that came
    # before it (those sent early in the outage come after it, when the writer resends them).
    # The arrival is the recorder's, which reads the command beside sim_node, not at the same
    # instant: only those it read READER_SKEW_S before the fallback surely reached sim_node.
    last_s = shaped_s[arrived_s < t[i] - READER_SKEW_S].max()
    assert t[i] >= last_s + COMMAND_TIMEOUT_S - 1.0 / SIM_RATE_HZ, (t[i], last_s)
    # Resumed by itself: new shaped commands from the other host, the plateau again, and at
    # the end of the run. The record goes on while the processes stop: sim_node may fall back
    # to 0 meanwhile (it did when it was stopped after the generator, which took over 0.5 s to
    # exit under load), so the end is the run's, record_s after the motion start.
    assert j < len(t), f'the stream did not resume\n{logs}'
    assert np.any(shaped_s > t[j]), 'no shaped commands after the outage'
    assert np.any(np.isclose(applied[j:], plateau)), logs
    assert np.isclose(applied[t <= start_s + RECORD_S][-1], plateau), logs
