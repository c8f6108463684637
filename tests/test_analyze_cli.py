"""scripts/analyze.py and scripts/tune.py run in-process, on bags written from simulated runs."""

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml
from flexlink_shaper.config import config_from_params
from flexlink_shaper.sensitivity import residual_vibration
from flexlink_shaper.shapers import Shaper, design_multimode
from flexlink_sim.beam import BeamModel, BeamSpec
from flexlink_tools import bag_types
from flexlink_tools.profiles import Profile, ProfileKind
from flexlink_tools.simulation import SimulationRun, run_pipeline
from flexlink_tools.synthetic_decay import CORRUPTIONS, TrueMode, Truth, write_run_bag
from rosbags.rosbag2 import StoragePlugin, Writer

from tests.cli_runner import run_script

LINK = 'flexlink_msgs/msg/LinkState'
STATUS = 'flexlink_msgs/msg/ShaperStatus'
ACCEL = 'geometry_msgs/msg/AccelStamped'
START_NS = 2_000_000_000  # the run's stamps start here, as on a sim clock
FIG7 = Profile(ProfileKind.RAMP_HOLD, 10.576, ramp_s=1.0)
TIMEOUT_S = 30.0


# --------------------------------------------------------------------------- bags


def _stamp(store, t_s: float):
    ns = START_NS + round(t_s * 1e9)
    return store.types['builtin_interfaces/msg/Time'](sec=ns // 10**9, nanosec=ns % 10**9)


def _header(store, t_s: float):
    return store.types['std_msgs/msg/Header'](stamp=_stamp(store, t_s), frame_id='fork_base')


def _accel(store, t_s: float, value: float):
    vec = store.types['geometry_msgs/msg/Vector3']
    accel = store.types['geometry_msgs/msg/Accel'](linear=vec(x=float(value), y=0.0, z=0.0),
                                                   angular=vec(x=0.0, y=0.0, z=0.0))
    return store.types[ACCEL](header=_header(store, t_s), accel=accel)


def write_run(writer, store, ns: str, run: SimulationRun, model: BeamModel, shaper_type: str,
              roles=('cmd_accel_raw', 'cmd_accel', 'link_state', 'shaper_status'),
              until_s=np.inf) -> None:
    """Write one simulated run as the nodes would publish it (up to `until_s`) under `ns`."""
    conn = {role: writer.add_connection(f'{ns}/{role}', msgtype, typestore=store)
            for role, msgtype in (('cmd_accel_raw', ACCEL), ('cmd_accel', ACCEL),
                                  ('link_state', LINK), ('shaper_status', STATUS))
            if role in roles}

    def put(role, t_s, msg):
        if role in conn:
            writer.write(conn[role], START_NS + round(t_s * 1e9),
                         store.serialize_cdr(msg, conn[role].msgtype))

    shaper = run.shaper
    put('shaper_status', 0.0, store.types[STATUS](
        header=_header(store, 0.0), shaper_type=shaper_type, enabled=True,
        design_frequencies=np.array(model.base_frequencies_hz), damping_ratios=np.zeros(1),
        vibration_tolerance=0.05, amplitudes=np.array(shaper.amplitudes),
        times=np.array(shaper.times_s), duration=shaper.duration_s, accepted_inputs=0,
        rejected_inputs=0, rejected_parameter_changes=0, last_rejection='',
        far_stamped_inputs=0, clock_waiting=False, lost_inputs=0, scheduled=False,
        scheduled_frequencies=np.zeros(0), clamped_commands=0, velocity_trims=0))
    beam = run.beam
    applied = np.concatenate([[0.0], beam.applied_accel_mps2])
    zeros = np.zeros(model.num_modes)
    k = 0
    for j, t_s in enumerate(beam.time_s[beam.time_s <= until_s]):
        while k < run.command_time_s.size and run.command_time_s[k] <= t_s:
            tc = float(run.command_time_s[k])
            put('cmd_accel_raw', tc, _accel(store, tc, run.raw_accel_mps2[k]))
            put('cmd_accel', tc, _accel(store, tc, run.shaped_accel_mps2[k]))
            k += 1
        put('link_state', float(t_s), store.types[LINK](
            header=_header(store, float(t_s)), base_position=0.0, base_velocity=0.0,
            base_acceleration=float(applied[j]), base_force=0.0,
            tip_deflection=float(beam.tip_deflection_m[j]), tip_velocity=0.0,
            modal_coordinates=zeros, modal_velocities=zeros,
            natural_frequencies=np.array(beam.natural_frequencies_hz[j]),
            critical_acceleration=model.critical_accel_mps2, stable=True))


@pytest.fixture(scope='module')
def model() -> BeamModel:
    return BeamModel(BeamSpec())


@pytest.fixture(scope='module')
def runs(model):
    zv = design_multimode('zv', model.base_frequencies_hz)
    return {'none': run_pipeline(model, FIG7, Shaper.identity()),
            'zv': run_pipeline(model, FIG7, zv)}


@pytest.fixture(scope='module')
def bags(tmp_path_factory, model, runs):
    """Bags: 'zv' (one run under /zv), 'both' (/none and /zv), 'no_status' (no shaper_status),
    'no_state' (no link_state), 'short' (ends 0.8 s into the residual window: less than the
    2 periods of the first mode a short record must hold)."""
    bag_types.ensure_type(LINK)
    store = bag_types.typestore()
    root = tmp_path_factory.mktemp('bags')
    layouts = {
        'zv': [('/zv', 'zv', None)],
        'both': [('/none', 'none', None), ('/zv', 'zv', None)],
        'no_status': [('', 'zv', ('cmd_accel_raw', 'cmd_accel', 'link_state'))],
        'no_state': [('', 'zv', ('cmd_accel_raw', 'cmd_accel', 'shaper_status'))],
    }
    paths = {}
    for name, parts in layouts.items():
        with Writer(root / name, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
            for ns, key, roles in parts:
                kwargs = {} if roles is None else {'roles': roles}
                write_run(writer, store, ns, runs[key], model, key, **kwargs)
        paths[name] = root / name
    with Writer(root / 'short', version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        write_run(writer, store, '', runs['none'], model, 'none', until_s=1.8)
    paths['short'] = root / 'short'
    return paths


def analyze_json(*args: str) -> dict:
    done = run_script('analyze.py', *args, '--json')
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


# --------------------------------------------------------------------------- analyze


def test_analyze_reproduces_simulate_and_identifies_the_modes(bags, runs, model):
    result = analyze_json(str(bags['zv']))
    run = runs['zv']
    assert result['residual_p2p_m'] == pytest.approx(run.residual_p2p_m, rel=1e-9)
    assert result['window_start_s'] == pytest.approx(run.metrics.window_start_s, abs=1e-6)
    assert result['shaper_type'] == 'zv'
    assert result['shaper_duration_source'] == 'shaper_status'
    assert result['motion_start_stamp_s'] == pytest.approx(START_NS / 1e9)
    assert result['freq_ratio_min'] == pytest.approx(0.9436, abs=5e-4)
    assert result['final_static_tip_m'] == pytest.approx(run.metrics.final_static_tip_m,
                                                         abs=1e-5)
    assert result['identification_error'] is None
    final_hz = model.natural_frequencies_hz(FIG7.accel_mps2)
    modes = result['modes']
    assert modes[0]['frequency_hz'] == pytest.approx(final_hz[0], rel=1e-3)
    assert 0.0 < modes[0]['damping_ratio'] < 0.05
    if len(modes) == 2:
        assert modes[1]['frequency_hz'] == pytest.approx(final_hz[1], rel=1e-2)


def test_analyze_text_has_units(bags):
    done = run_script('analyze.py', str(bags['zv']))
    assert done.returncode == 0, done.stderr
    for text in ('residual vibration:', 'mm peak-to-peak', 'identified mode 1:', ' Hz',
                 'damping ratio', 'settling time'):
        assert text in done.stdout


def test_namespaces_pick_a_run_and_ambiguity_is_an_error(bags, runs):
    none = analyze_json(str(bags['both']), '--ns', 'none')
    assert none['residual_p2p_m'] == pytest.approx(runs['none'].residual_p2p_m, rel=1e-9)
    assert none['topics']['link_state'] == '/none/link_state'
    done = run_script('analyze.py', str(bags['both']))
    assert done.returncode != 0 and 'ambiguous' in done.stderr


def test_without_status_the_duration_is_measured_from_cmd_accel(bags, runs):
    result = analyze_json(str(bags['no_status']))
    assert result['shaper_duration_source'] == 'cmd_accel'
    assert result['shaper_duration_s'] == pytest.approx(runs['zv'].shaper.duration_s, abs=0.01)


def _corrupt(bags, tmp_path) -> Path:
    bad = tmp_path / 'corrupt'
    bad.mkdir()
    for src in bags['zv'].iterdir():
        data = src.read_bytes()
        (bad / src.name).write_bytes(data[: len(data) // 2] if src.suffix == '.mcap' else data)
    return bad


@pytest.mark.parametrize(('bag', 'text'), [
    ('missing', 'no such bag'),
    ('empty_dir', 'not a rosbag2 bag'),
    ('corrupt', 'corrupt or truncated'),
    ('no_state', "unknown topic 'link_state'"),
    ('short', 'does not cover the window'),
])
def test_analyze_bad_bags_are_one_line_errors(bags, tmp_path, bag, text):
    if bag == 'missing':
        path = tmp_path / 'nothing'
    elif bag == 'empty_dir':
        path = tmp_path / 'empty'
        path.mkdir()
    elif bag == 'corrupt':
        path = _corrupt(bags, tmp_path)
    else:
        path = bags[bag]
    done = run_script('analyze.py', str(path), '--json')
    assert done.returncode != 0
    assert 'Traceback' not in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1, done.stderr
    assert text in done.stderr
    assert done.stdout == ''


# --------------------------------------------------------------------------- tune


def test_tune_writes_a_params_file_and_explains(bags, tmp_path):
    out = tmp_path / 'params.yaml'
    done = run_script('tune.py', str(bags['both']), '--ns', '/none', '-o', str(out),
                      '--tolerance', '0.001')
    assert done.returncode == 0, done.stderr
    params = yaml.safe_load(out.read_text())['/**']['ros__parameters']
    config = config_from_params(params)
    assert config.shaper_type in ('ei2', 'zvdd')  # 1.5 periods: the paper's range at V = 0.001
    assert config.vibration_tolerance == 0.001
    assert len(config.frequencies_hz) == 2
    assert 1.36 < config.frequencies_hz[0] < 1.47
    assert f'shaper_type: {config.shaper_type}' in done.stdout
    assert 'insensitivity band' in done.stdout and f'wrote {out}' in done.stdout


def test_tune_never_overwrites_without_force(bags, tmp_path):
    out = tmp_path / 'params.yaml'
    out.write_text('keep me\n')
    done = run_script('tune.py', str(bags['zv']), '-o', str(out))
    assert done.returncode != 0 and '--force' in done.stderr
    assert 'Traceback' not in done.stderr
    assert out.read_text() == 'keep me\n'
    done = run_script('tune.py', str(bags['zv']), '-o', str(out), '--force')
    assert done.returncode == 0, done.stderr
    assert out.read_text().startswith('/**:\n')
    assert not list(tmp_path.glob('.params.yaml.*'))  # no temporary left behind


def test_tune_bad_bag_writes_nothing(tmp_path):
    out = tmp_path / 'params.yaml'
    done = run_script('tune.py', str(tmp_path / 'nothing'), '-o', str(out))
    assert done.returncode != 0
    assert 'Traceback' not in done.stderr and len(done.stderr.strip().splitlines()) == 1
    assert not out.exists() and not list(tmp_path.iterdir())


def test_shaper_node_starts_from_the_tuned_params_file(bags, tmp_path, start_executable,
                                                       ros_node):
    from flexlink_msgs.msg import ShaperStatus

    out = tmp_path / 'params.yaml'
    done = run_script('tune.py', str(bags['zv']), '-o', str(out))
    assert done.returncode == 0, done.stderr
    expected = config_from_params(
        yaml.safe_load(out.read_text())['/**']['ros__parameters'])
    status: list = []
    ros_node.node.create_subscription(ShaperStatus, 'shaper_status', status.append, 10)
    proc = start_executable('flexlink_shaper', 'shaper_node', '--params-file', str(out))
    assert ros_node.spin_until(lambda: bool(status), TIMEOUT_S), proc.log()
    assert status[-1].shaper_type == expected.shaper_type
    assert list(status[-1].design_frequencies) == pytest.approx(expected.frequencies_hz,
                                                               rel=1e-12)


# --------------------------------------------------------------------------- synthetic truths

FORK = TrueMode(1.46, 0.01, 4e-3)  # the true first mode [Hz], [-], [m]
REPORTED_HZ = [1.606]  # what link_state reports: a model's frequency, not the fork's [Hz]
DRIFTING = TrueMode(1.46, 0.01, 4e-3, drift_fraction=0.02)


@pytest.fixture(scope='module')
def truths(tmp_path_factory):
    """Synthetic runs of known modes (flexlink_tools.synthetic_decay, not the beam model)."""
    root = tmp_path_factory.mktemp('truths')
    layouts = {
        'clean': Truth((FORK,), noise_fraction=0.0, duration_s=10.5),
        # 10 s of free vibration: the residual window is the drifting record
        'drift': Truth((DRIFTING,), noise_fraction=0.05, duration_s=10.0),
        'short3': Truth((FORK,), noise_fraction=0.05, duration_s=3.0),
        'short5': Truth((FORK,), noise_fraction=0.05, duration_s=5.0, seed=1),
    }
    paths = {name: write_run_bag(root / name, truth, REPORTED_HZ)
             for name, truth in layouts.items()}
    for kind in CORRUPTIONS:
        paths[kind] = write_run_bag(root / kind, Truth((FORK,), 0.05, 10.5), REPORTED_HZ,
                                    corruption=kind)
    return paths


def tune(bag: Path, out: Path, *args: str) -> subprocess.CompletedProcess[str]:
    return run_script('tune.py', str(bag), '-o', str(out), *args)


def tuned(out: Path):
    return config_from_params(yaml.safe_load(out.read_text())['/**']['ros__parameters'])


def test_a_clean_single_mode_is_identified_with_the_default_two_modes(truths, tmp_path):
    """Regression: it gave "modes": [] and tune designed ZV at the reported 1.606 Hz."""
    result = analyze_json(str(truths['clean']))
    assert result['identification_error'] is None
    (mode,) = result['modes']
    assert mode['frequency_hz'] == pytest.approx(1.46, rel=1e-9)
    assert mode['damping_ratio'] == pytest.approx(0.01, rel=1e-6)
    assert not mode['drift_counted'] and abs(mode['drift_hz_per_s']) < 1e-9
    assert any('dropped a component' in n for n in result['identification_notes'])
    text = run_script('analyze.py', str(truths['clean'])).stdout
    assert 'identification failed' not in text and 'identified mode 1: 1.46 Hz (' in text
    done = tune(truths['clean'], tmp_path / 'p.yaml')
    assert done.returncode == 0, done.stderr
    config = tuned(tmp_path / 'p.yaml')
    assert config.frequencies_hz == pytest.approx((1.46,), rel=1e-6)
    assert config.damping_ratios == pytest.approx((0.01,), rel=1e-4)  # the identified damping
    assert 'not identified' not in done.stdout and 'WARNING' not in done.stdout


def test_a_drifting_frequency_is_a_range_and_tune_covers_it(truths, tmp_path):
    """Regression: one confident 1.453 Hz +- 0.0025, zeta 0.0188 for 1.46 to 1.489 Hz."""
    low_hz, high_hz = DRIFTING.frequency_range_hz()
    result = analyze_json(str(truths['drift']))
    (mode,) = result['modes']
    margin = 2.0 * mode['range_std_hz']
    assert mode['frequency_low_hz'] - margin <= low_hz <= mode['frequency_low_hz'] + margin
    assert mode['frequency_high_hz'] - margin <= high_hz <= mode['frequency_high_hz'] + margin
    assert mode['frequency_low_hz'] <= mode['frequency_hz'] <= mode['frequency_high_hz']
    assert mode['damping_ratio'] == pytest.approx(0.01, rel=0.05)
    text = run_script('analyze.py', str(truths['drift'])).stdout
    assert 'drifting' in text and 'during the free vibration' in text
    done = tune(truths['drift'], tmp_path / 'p.yaml')
    assert done.returncode == 0, done.stderr
    config = tuned(tmp_path / 'p.yaml')
    shaper = design_multimode(config.shaper_type, config.frequencies_hz, config.damping_ratios,
                              config.vibration_tolerance)
    truth_range = np.linspace(low_hz, high_hz, 101)
    worst = float(np.max(residual_vibration(shaper.amplitudes, shaper.times_s, truth_range,
                                            0.01)))
    assert worst <= config.vibration_tolerance  # checked against the truth, not the estimate
    assert 'drifting' in done.stdout
    assert 'score [s]' in done.stdout and '<- chosen' in done.stdout


@pytest.mark.parametrize('name', ['short3', 'short5'])
def test_short_records_are_analysed_and_tuned(truths, tmp_path, name):
    """Regression: records of 3 s and 5 s after the move were refused (record at least 11.5 s)."""
    result = analyze_json(str(truths[name]))
    assert 'not the full 10 s window' in result['window_note']
    held_s = 3.0 if name == 'short3' else 5.0
    assert result['window_end_s'] - result['window_start_s'] == pytest.approx(held_s, abs=0.02)
    (mode,) = result['modes']
    assert mode['frequency_hz'] == pytest.approx(1.46, rel=2e-3)
    done = tune(truths[name], tmp_path / 'p.yaml')
    assert done.returncode == 0, done.stderr
    assert tuned(tmp_path / 'p.yaml').frequencies_hz == pytest.approx((1.46,), rel=2e-3)
    assert 'note: the record ends' in done.stdout


@pytest.mark.parametrize(('kind', 'words'), [
    ('nan', 'NaN or infinite'),
    ('gap', 'a gap of'),
    ('dropped', 'dropped messages'),
    ('clipped', 'clipped'),
    ('no_vibration', 'constant'),
    ('pure_noise', 'no mode identified'),
])
def test_bad_input_is_one_line_and_nothing_is_designed(truths, tmp_path, kind, words):
    analysed = run_script('analyze.py', str(truths[kind]))
    if kind == 'nan':  # the whole record is refused: the measures need every sample
        assert analysed.returncode != 0 and analysed.stdout == ''
        assert len(analysed.stderr.strip().splitlines()) == 1 and words in analysed.stderr
    else:  # the measures stand, the identification says in one line why it failed
        assert analysed.returncode == 0, analysed.stderr
        failed = [line for line in analysed.stdout.splitlines()
                  if line.startswith('identification failed:')]
        assert len(failed) == 1 and words in failed[0]
        assert 'identified mode' not in analysed.stdout
        result = analyze_json(str(truths[kind]))
        assert result['modes'] == [] and words in result['identification_error']
    out = tmp_path / 'p.yaml'
    done = tune(truths[kind], out)
    assert done.returncode != 0
    assert 'Traceback' not in done.stderr and len(done.stderr.strip().splitlines()) == 1
    assert words in done.stderr
    assert not out.exists()


def test_tune_designs_from_reported_frequencies_only_when_asked_and_says_so(truths, tmp_path):
    out = tmp_path / 'p.yaml'
    done = tune(truths['pure_noise'], out)
    assert done.returncode != 0 and '--use-reported' in done.stderr and not out.exists()
    done = tune(truths['pure_noise'], out, '--use-reported')
    assert done.returncode == 0, done.stderr
    assert 'WARNING' in done.stderr and 'WARNING' in done.stdout
    assert 'NOT measured' in done.stdout
    assert tuned(out).frequencies_hz == pytest.approx(tuple(REPORTED_HZ))
