"""Frequency-scheduled shaping through the nodes (sim_node + shaper_node over DDS) and the CLIs.

One closed-loop run of the paper's Fig. 7 with shaper_node on the fork's schedule (its nodes in
threads of the test's process, ``ros_pipeline``'s ``in_process``): its residual
must be simulate's within 2 %, and ``tune --schedule`` on its bag must fit the fork's
schedule back. The ``modes --schedule-yaml`` file must be what shaper_node loads.
"""

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from flexlink_shaper.config import (
    ShaperConfig,
    build_schedule,
    build_shaper,
    config_from_params,
)
from flexlink_sim.beam import BeamModel, BeamSpec
from flexlink_sim.config import SimConfig, beam_model_from_config
from flexlink_tools.analysis import RESIDUAL_WINDOW_S
from flexlink_tools.generator_config import GeneratorConfig
from flexlink_tools.ros_pipeline import RunSpec, run_closed_loop
from flexlink_tools.simulation import longest_delay_s, model_schedule, run_pipeline

from tests.cli_runner import run_script

AGREEMENT = 0.02  # ROS pipeline vs pure-core simulate on the same scenario [-]
MARGIN_S = 0.5  # recorded beyond the residual window [s]


def params_of(path: Path) -> dict:
    doc = yaml.safe_load(path.read_text())['/**']['ros__parameters']
    return {k: tuple(v) if isinstance(v, list) else v for k, v in doc.items()}


def test_modes_writes_the_schedule_shaper_node_loads(tmp_path):
    out = tmp_path / 'sched.yaml'
    done = run_script('modes.py', '--payload-kg', '1.17', '--schedule-yaml', str(out))
    assert done.returncode == 0, done.stderr
    assert f'wrote {out}' in done.stdout
    config = config_from_params(params_of(out))
    schedule = build_schedule(config)
    assert schedule is not None and config.shaper_type == 'zv'
    model = BeamModel(BeamSpec(payload_kg=1.17))
    assert config.damping_ratios == pytest.approx(model.spec.damping_ratios)
    for fraction in (-0.45, -0.1, 0.0, 0.11, 0.3, 0.5):
        a = fraction * model.critical_accel_mps2
        assert schedule.frequencies_at(a) == pytest.approx(model.natural_frequencies_hz(a),
                                                           rel=1e-4)
    # a payload lowers the schedule (and the critical acceleration bounds its table)
    assert schedule.range_mps2[1] == pytest.approx(0.5 * model.critical_accel_mps2)
    assert schedule.reference_frequencies_hz[0] < BeamModel(BeamSpec()).base_frequencies_hz[0]
    again = run_script('modes.py', '--schedule-yaml', str(out))
    assert again.returncode != 0 and 'exists' in again.stderr
    assert len(again.stderr.strip().splitlines()) == 1
    chosen = run_script('modes.py', '--accel-mps2', '0', '5', '10', '--schedule-yaml',
                        str(out), '--force')
    assert chosen.returncode == 0, chosen.stderr
    assert params_of(out)['schedule_accelerations_mps2'] == (0.0, 5.0, 10.0)


@pytest.mark.long_running(10)  # its wall time on 2 cores [s]
def test_nodes_on_the_schedule_reproduce_simulate_and_tune_fits_the_run(tmp_path):
    model = beam_model_from_config(SimConfig())
    schedule = model_schedule(model)
    params = {'shaper_type': 'zv', 'frequencies_hz': [float(f) for f in schedule
                                                       .reference_frequencies_hz],
              'damping_ratios': [float(z) for z in model.spec.damping_ratios],
              'schedule': True,
              'schedule_accelerations_mps2': [float(a) for a in schedule.accelerations_mps2],
              'schedule_frequencies_hz': list(schedule.flat_frequencies_hz)}
    config = ShaperConfig(**{k: tuple(v) if isinstance(v, list) else v
                             for k, v in params.items()})
    shaper = build_shaper(config)
    profile = GeneratorConfig().make_profile()  # the paper's Fig. 7 ramp
    record_s = (profile.end_s + longest_delay_s(shaper, schedule) + RESIDUAL_WINDOW_S
                + MARGIN_S)
    bag = run_closed_loop(RunSpec('scheduled', shaper=params, record_s=record_s), tmp_path,
                          in_process=True)
    done = run_script('analyze.py', str(bag), '--json')
    assert done.returncode == 0, done.stderr
    nodes = json.loads(done.stdout)
    twin = run_pipeline(model, profile, shaper, schedule=schedule)
    none = run_pipeline(model, profile)
    print(f'scheduled ZV, modes 1+2: nodes {1e6 * nodes["residual_p2p_m"]:.3f} um, simulate '
          f'{1e6 * twin.residual_p2p_m:.3f} um ({twin.residual_p2p_m / none.residual_p2p_m:.3%}'
          f' of unshaped), delay {twin.delay_s:.3f} s')
    assert nodes['residual_p2p_m'] == pytest.approx(twin.residual_p2p_m, rel=AGREEMENT)
    assert twin.residual_p2p_m <= 0.005 * none.residual_p2p_m
    # the status's duration (real seconds at the final command) is the twin's measured delay
    assert nodes['shaper_duration_s'] == pytest.approx(twin.delay_s, abs=0.011)
    # tune --schedule fits the run's link_state back to the model's schedule. The scheduled ZV
    # leaves mode 2 too small to identify from the decay, and tune designs only for identified
    # modes unless told to take link_state's frequencies: the fit of both is asked for.
    out = tmp_path / 'tuned.yaml'
    tuned = run_script('tune.py', str(bag), '--schedule', '--use-reported', '-o', str(out))
    assert tuned.returncode == 0, tuned.stderr
    assert 'frequency schedule fitted to the run' in tuned.stdout
    fitted = build_schedule(config_from_params(params_of(out)))
    assert fitted is not None
    for a in np.linspace(0.0, profile.accel_mps2, 5):
        assert fitted.frequencies_at(a) == pytest.approx(model.natural_frequencies_hz(a),
                                                         rel=2e-3)


def test_sweep_prints_the_goal_and_writes_its_plot(tmp_path):
    rows_file, png = tmp_path / 'rows.json', tmp_path / 'sweep.png'
    done = run_script('sweep_schedule.py', '--quick', '--json', str(rows_file), '--plot',
                      str(png))
    assert done.returncode == 0, done.stderr
    assert 'sched ZV beats fixed ZV in 4 of 4 rows' in done.stdout
    assert 'the whole goal holds in' in done.stdout and f'wrote {png}' in done.stdout
    rows = json.loads(rows_file.read_text())
    fig7 = next(r for r in rows if r['payload_fraction'] == 0.0 and r['ramp_s'] == 1.0)
    assert fig7['ratio']['sched ZV'] <= 0.005 < fig7['ratio']['ZV']
    assert fig7['ratio']['ZV1 free'] <= 2.0 * fig7['ratio']['EI2']
    assert fig7['goal_free'] is True
    assert fig7['final_s']['sched ZV1'] > fig7['delay_s']['sched ZV1']  # the trim follows
    assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    bad = run_script('sweep_schedule.py', '--quick', '--plot', '/nonexistent/dir/x.png')
    assert bad.returncode != 0 and 'cannot write' in bad.stderr
    assert len(bad.stderr.strip().splitlines()) == 1


def simulate_json(*args: str) -> dict:
    done = run_script('simulate.py', '--json', *args)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


def test_simulate_schedule_options():
    fixed = simulate_json('--type', 'zv', '--damping', '0.01')
    trimmed = simulate_json('--type', 'zv', '--damping', '0.01', '--schedule')
    own = simulate_json('--type', 'zv', '--damping', '0.01', '--schedule', '--no-velocity-trim')
    assert fixed['scheduled'] is False and own['scheduled'] is True
    assert trimmed['velocity_trim'] is True and own['velocity_trim'] is False
    assert own['residual_p2p_m'] < trimmed['residual_p2p_m'] < 0.1 * fixed['residual_p2p_m']
    assert own['residual_p2p_m'] < 0.05 * fixed['residual_p2p_m']
    # a ramp-hold: the trim sets the velocity the fork has at the hold to the lag of a slow
    # move there, so the two differ; the final value is the same
    assert trimmed['velocity_change_mps'] != pytest.approx(own['velocity_change_mps'], rel=1e-6)
    assert trimmed['final_s'] > own['final_s'] == pytest.approx(own['shaper_duration_s'],
                                                                abs=0.011)
    assert own['design_frequencies_hz'] == pytest.approx([1.4606], rel=1e-4)
    assert own['window_start_s'] == pytest.approx(1.0 + own['shaper_duration_s'])
    # the same schedule given as a table (one mode, mode 1 of the fork at five points)
    model = BeamModel(BeamSpec())
    grid = [-40.0, -20.0, 0.0, 20.0, 40.0]
    table = [str(model.natural_frequencies_hz(a)[0]) for a in grid]
    given = simulate_json('--type', 'zv', '--damping', '0.01', '--schedule-accel-mps2',
                          *map(str, grid), '--schedule-frequency-hz', *table,
                          '--no-velocity-trim')
    # five rows 20 m/s^2 apart interpolate the fork less closely than the model's 21
    assert own['residual_p2p_m'] < given['residual_p2p_m'] < 0.05 * fixed['residual_p2p_m']


@pytest.mark.parametrize(('args', 'text'), [
    (('--schedule-accel-mps2', '0', '10', '--schedule-frequency-hz', '1.4', '1.5'),
     '--schedule-frequency-hz: schedule_frequencies_hz: mode 1 must strictly decrease'),
    (('--schedule-accel-mps2', '10', '0', '--schedule-frequency-hz', '1.4', '1.3'),
     '--schedule-accel-mps2: schedule_accelerations_mps2 must strictly ascend'),
    (('--schedule-accel-mps2', '0', '10', '--schedule-frequency-hz', '1.4', '1.3',
      '--frequency-hz', '1.4', '9.1'), 'the table holds 1 modes'),
    (('--schedule', '--frequency-hz', '1', '2', '3'), 'the fork has 2 modes'),
])
def test_simulate_bad_schedules_are_one_line_errors(args, text):
    done = run_script('simulate.py', '--type', 'zv', *args)
    assert done.returncode != 0 and 'Traceback' not in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1
    assert text in done.stderr, done.stderr


def test_the_shaper_benchmark_prints_the_scheduled_stream_cost():
    done = run_script('bench_shaper_batch.py', '--samples', '3000', '--stream-samples', '3000',
                      '--repeats', '1')
    assert done.returncode == 0, done.stderr
    lines = [line for line in done.stdout.splitlines() if 'with the velocity trim' in line]
    assert len(lines) == 2 and all('x fixed' in line for line in lines), done.stdout


def test_the_length_benchmark_refuses_a_stream_too_short_for_its_change():
    done = run_script('bench_shaper_batch.py', '--lengths', '--stream-samples', '100')
    assert done.returncode != 0 and 'Traceback' not in done.stderr
    assert done.stderr.strip().splitlines()[-1].endswith(
        '--lengths needs --stream-samples >= 3000 (a change a third of the way in and its '
        'handover of up to 1.2 s at 1 kHz), got 100'), done.stderr
