"""Beam model: closed forms, convergence, payload, the paper's trends, exact integration."""

import dataclasses
import itertools
import math

import numpy as np
import pytest
from flexlink_sim.beam import BeamModel, BeamSpec, ModalState
from flexlink_sim.errors import BeamConfigError, InvalidInputError, UnstableLinkError
from flexlink_sim.transition import propagate
from numpy.testing import assert_allclose, assert_array_equal

LITERATURE_BETA_L = (1.875104, 4.694091, 7.854757, 10.995541, 14.137168, 17.278760)
# Greenhill's self-weight buckling of a uniform cantilever: q_cr L³ / EI = 7.837
# (Timoshenko and Gere, Theory of Elastic Stability, §2.13; 7.8373 to five digits).
SELF_WEIGHT_BUCKLING = 7.8373
PAPER_ACCEL_MPS2 = 10.576  # ≈ 1.08 g, where the paper quotes ω₁/ω₁,b = 0.9436
PAPER_KAPPAS = (0.02, 0.04, 0.06, 0.08, 0.10)


def model(**fields) -> BeamModel:
    return BeamModel(BeamSpec(**fields))


def closed_form_static_tip_m(spec: BeamSpec) -> float:
    return (spec.mass_per_length_kgpm * spec.gravity_mps2 * spec.length_m**4) / (
        8.0 * spec.flexural_rigidity_nm2
    )


# ------------------------------------------------------------------ statics and frequencies
def test_kappa_gives_height_and_deflection_ratio():
    spec = BeamSpec(kappa=0.04)
    expected_h = math.sqrt(
        3.0
        * spec.density_kgpm3
        * spec.gravity_mps2
        * spec.length_m**3
        / (2.0 * spec.youngs_modulus_pa * 0.04)
    )
    assert_allclose(spec.resolved_height_m, expected_h, rtol=1e-14)
    assert_allclose(spec.deflection_ratio, 0.04, rtol=1e-14)
    assert_allclose(closed_form_static_tip_m(spec) / spec.length_m, 0.04, rtol=1e-14)
    explicit = BeamSpec(height_m=0.01)
    assert explicit.resolved_height_m == 0.01


@pytest.mark.parametrize('num_modes', [1, 2, 6])
def test_base_frequencies_match_closed_form(num_modes):
    beam = model(num_modes=num_modes, height_m=0.01)
    spec = beam.spec
    scale_rad_s = math.sqrt(
        spec.flexural_rigidity_nm2 / (spec.mass_per_length_kgpm * spec.length_m**4)
    )
    expected_hz = np.array(LITERATURE_BETA_L[:num_modes]) ** 2 * scale_rad_s / (2 * math.pi)
    # The literature roots carry 7 digits, i.e. ~1e-7 relative in (βL)².
    assert_allclose(beam.base_frequencies_hz, expected_hz, rtol=1e-6)
    assert_allclose(beam.natural_frequencies_hz(0.0), beam.base_frequencies_hz, rtol=1e-12)


def test_mass_matrix_is_orthonormal_at_twelve_modes():
    beam = model(num_modes=12)
    assert_allclose(beam.matrices.mass_kg / beam.spec.beam_mass_kg, np.eye(12), atol=1e-9)


def test_static_tip_deflection_converges_to_closed_form():
    spec = BeamSpec()
    exact_m = closed_form_static_tip_m(spec)
    errors = []
    for num_modes in range(1, 9):
        beam = BeamModel(dataclasses.replace(spec, num_modes=num_modes))
        errors.append(abs(beam.static_tip_deflection_m() / exact_m - 1.0))
    # The Ritz series alternates around the exact value with a shrinking error.
    assert all(later < earlier for earlier, later in itertools.pairwise(errors))
    assert errors[-1] < 1e-3
    assert beam.static_tip_deflection_m() > 0.0  # sag is positive along gravity


def test_self_weight_buckling_converges_from_above():
    spec = BeamSpec()
    ratios = []
    for num_modes in range(1, 9):
        beam = BeamModel(dataclasses.replace(spec, num_modes=num_modes))
        load_npm = spec.mass_per_length_kgpm * beam.critical_accel_mps2
        ratios.append(load_npm * spec.length_m**3 / spec.flexural_rigidity_nm2)
    assert all(later < earlier for earlier, later in itertools.pairwise(ratios))
    assert ratios[-1] > SELF_WEIGHT_BUCKLING * (1.0 - 1e-5)
    assert_allclose(ratios[-1], SELF_WEIGHT_BUCKLING, rtol=1e-3)


def test_first_frequency_reaches_zero_at_critical_acceleration():
    beam = model(num_modes=4)
    critical = beam.critical_accel_mps2
    near = beam.natural_frequencies_hz(critical * (1.0 - 1e-8))[0]
    assert 0.0 < near < 1e-3 * beam.base_frequencies_hz[0]


# ------------------------------------------------------------------ payload
def test_zero_payload_is_identical_to_no_payload():
    plain = model(num_modes=4)
    for start_m in (0.0, 0.3, 1.7):
        empty = model(num_modes=4, payload_kg=0.0, payload_start_m=start_m)
        for name in ('mass_kg', 'elastic_stiffness_npm', 'geometric_stiffness_kgpm'):
            assert_array_equal(getattr(empty.matrices, name), getattr(plain.matrices, name))
        assert empty.critical_accel_mps2 == plain.critical_accel_mps2
    tiny = model(num_modes=4, payload_kg=1e-9, payload_start_m=0.9)
    assert_allclose(tiny.base_frequencies_hz, plain.base_frequencies_hz, rtol=1e-8)


def test_payload_lowers_frequencies_and_raises_deflection():
    plain = model(num_modes=4)
    loaded = model(num_modes=4, payload_kg=2.0, payload_start_m=0.9)
    assert np.all(loaded.base_frequencies_hz < plain.base_frequencies_hz)
    assert loaded.static_tip_deflection_m() > plain.static_tip_deflection_m()
    assert loaded.critical_accel_mps2 < plain.critical_accel_mps2
    ratio_plain = plain.natural_frequencies_hz(10.0)[0] / plain.base_frequencies_hz[0]
    ratio_loaded = loaded.natural_frequencies_hz(10.0)[0] / loaded.base_frequencies_hz[0]
    assert ratio_loaded < ratio_plain  # the payload's axial inertia softens the fork more
    assert_allclose(loaded.total_moving_mass_kg, plain.total_moving_mass_kg + 2.0, rtol=1e-14)


def test_payload_over_whole_length_acts_like_denser_fork():
    plain = model(num_modes=4)
    rho_a = plain.spec.mass_per_length_kgpm
    payload_kg = 0.5 * plain.spec.beam_mass_kg
    loaded = model(num_modes=4, payload_kg=payload_kg, payload_start_m=0.0)
    factor = (rho_a + payload_kg / plain.spec.length_m) / rho_a  # = 1.5
    assert_allclose(
        loaded.base_frequencies_hz, plain.base_frequencies_hz / math.sqrt(factor), rtol=1e-12
    )
    assert_allclose(
        loaded.static_tip_deflection_m(), plain.static_tip_deflection_m() * factor, rtol=1e-12
    )
    assert_allclose(loaded.critical_accel_mps2, plain.critical_accel_mps2 / factor, rtol=1e-12)


def test_base_force_converts_through_total_moving_mass():
    beam = model(payload_kg=3.0, base_mass_kg=5.0)
    total_kg = beam.spec.beam_mass_kg + 8.0
    assert_allclose(beam.accel_from_force_mps2(10.0), 10.0 / total_kg, rtol=1e-14)


# ------------------------------------------------------------------ paper's trends
def test_frequency_ratio_decreases_with_accel_and_more_for_larger_kappa():
    accels_mps2 = np.linspace(0.0, 20.0, 11)
    previous = None
    for kappa in PAPER_KAPPAS:
        beam = model(kappa=kappa, num_modes=4)
        ratios = np.array(
            [beam.natural_frequencies_hz(a)[0] / beam.base_frequencies_hz[0] for a in accels_mps2]
        )
        assert np.all(np.diff(ratios) < 0.0)
        if previous is not None:
            assert np.all(ratios[1:] < previous[1:])
        previous = ratios
        # Deceleration (a < 0) puts the fork in tension and stiffens it.
        assert beam.natural_frequencies_hz(-5.0)[0] > beam.base_frequencies_hz[0]


def test_frequency_ratio_at_paper_acceleration_is_about_0_94():
    beam = model(kappa=0.10, num_modes=2)
    ratio = beam.natural_frequencies_hz(PAPER_ACCEL_MPS2)[0] / beam.base_frequencies_hz[0]
    print(f'omega_1({PAPER_ACCEL_MPS2} m/s^2) / omega_1,b = {ratio:.5f} (paper: 0.9436)')
    assert 0.93 < ratio < 0.955


def tip_oscillation(beam: BeamModel, accel_mps2: float, duration_s: float, dt_s: float):
    steps = round(duration_s / dt_s)
    result = beam.simulate(np.full(steps, accel_mps2), dt_s)
    return result.time_s, result.tip_deflection_m


def test_larger_acceleration_step_gives_longer_period_larger_oscillation_and_sag():
    from scipy.signal import find_peaks
    undamped = model(num_modes=2, modal_damping_ratios=(0.0,))
    damped = model(num_modes=2, modal_damping_ratios=(0.05,))
    periods, amplitudes, steady = [], [], []
    for accel_mps2 in (2.0, 5.0, 10.0, 20.0):
        time_s, tip_m = tip_oscillation(undamped, accel_mps2, 6.0, 1e-3)
        peaks, _ = find_peaks(tip_m, prominence=1e-6)
        periods.append(np.mean(np.diff(time_s[peaks])))
        amplitudes.append(tip_m.max() - tip_m.min())
        _, damped_tip_m = tip_oscillation(damped, accel_mps2, 40.0, 1e-2)
        steady.append(damped_tip_m[-1])
        assert_allclose(damped_tip_m[-1], damped.static_tip_deflection_m(accel_mps2), rtol=1e-6)
        first_hz = undamped.natural_frequencies_hz(accel_mps2)[0]
        assert_allclose(periods[-1], 1.0 / first_hz, rtol=2e-3)
    for series in (periods, amplitudes, steady):
        assert all(later > earlier for earlier, later in itertools.pairwise(series))


# ------------------------------------------------------------------ time integration
def reference_trajectory(beam: BeamModel, state: ModalState, accels_mps2, dt_s: float):
    """solve_ivp (DOP853, rtol 1e-10) over each step with the acceleration held."""
    from scipy.integrate import solve_ivp
    mats = beam.matrices
    size = beam.num_modes
    mass_inv = np.linalg.inv(mats.mass_kg)

    def rhs(_t, z, accel_mps2):
        q, qd = z[:size], z[size:]
        stiffness = mats.elastic_stiffness_npm - accel_mps2 * mats.geometric_stiffness_kgpm
        qdd = mass_inv @ (mats.gravity_load_n - mats.damping_nspm @ qd - stiffness @ q)
        return np.concatenate([qd, qdd])

    z = np.concatenate([state.q_m, state.qd_mps])
    states = [z]
    for accel_mps2 in accels_mps2:
        solution = solve_ivp(
            rhs, (0.0, dt_s), z, method='DOP853', rtol=1e-10, atol=1e-14, args=(accel_mps2,)
        )
        z = solution.y[:, -1]
        states.append(z)
    return np.array(states)


def assert_close_relative(actual, desired, rtol):
    """Each column within rtol of that column's largest magnitude."""
    scale = np.abs(desired).max(axis=0)
    assert np.all(np.abs(actual - desired) <= rtol * scale)


@pytest.mark.parametrize('profile', ['ramp', 'random'])
def test_step_and_simulate_match_solve_ivp(profile):
    beam = model(
        num_modes=3, payload_kg=1.5, payload_start_m=0.6, modal_damping_ratios=(0.02, 0.05, 0.1)
    )
    dt_s = 0.01
    if profile == 'ramp':
        accels_mps2 = np.concatenate([np.linspace(0.0, 30.0, 40), np.full(20, 30.0)])
    else:
        accels_mps2 = np.random.default_rng(7).uniform(-20.0, 40.0, 60)
    state = beam.static_state(0.0)
    reference = reference_trajectory(beam, state, accels_mps2, dt_s)
    stepped = [np.concatenate([state.q_m, state.qd_mps])]
    for accel_mps2 in accels_mps2:
        state = beam.step(state, accel_mps2, dt_s)
        stepped.append(np.concatenate([state.q_m, state.qd_mps]))
    assert_close_relative(np.array(stepped), reference, 1e-6)
    result = beam.simulate(accels_mps2, dt_s)
    assert_close_relative(np.hstack([result.q_m, result.qd_mps]), reference, 1e-6)
    # The oscillation, not just the sag, must match: compare deviations from the start.
    deviation = reference - reference[0]
    assert_close_relative(np.array(stepped) - reference[0], deviation, 1e-6)


@pytest.mark.parametrize('num_modes', [2, 8])
@pytest.mark.parametrize('distinct', [5, 300])
def test_simulate_equals_repeated_step(num_modes, distinct):
    # 5 distinct values: direct exponentials; 300: the verified Chebyshev interpolant.
    # N = 2 propagates with the blocked scan, N = 8 with a loop.
    beam = model(num_modes=num_modes, modal_damping_ratios=(0.03,))
    accels_mps2 = np.repeat(np.linspace(-10.0, 25.0, distinct), 1500 // distinct)
    dt_s = 2e-3
    result = beam.simulate(accels_mps2, dt_s)
    state = beam.static_state()
    for accel_mps2 in accels_mps2:
        state = beam.step(state, accel_mps2, dt_s)
    assert_close_relative(result.q_m[-1:], state.q_m[None], 1e-10)
    assert_close_relative(result.qd_mps[-1:], state.qd_mps[None], 1e-9)
    final = result.final_state()
    assert_allclose(final.base_position_m, state.base_position_m, rtol=1e-12)
    assert_allclose(final.base_velocity_mps, state.base_velocity_mps, rtol=1e-12)
    assert_allclose(result.tip_deflection_m[-1], beam.tip_deflection_m(state.q_m), rtol=1e-10)


def test_base_kinematics_are_exact():
    beam = model()
    accel_mps2 = 3.0
    result = beam.simulate(np.full(1000, accel_mps2), 1e-3)
    assert_allclose(result.base_velocity_mps, accel_mps2 * result.time_s, rtol=1e-12)
    assert_allclose(
        result.base_position_m, 0.5 * accel_mps2 * result.time_s**2, rtol=1e-10, atol=1e-15
    )


def test_static_state_is_an_equilibrium():
    beam = model(num_modes=3, payload_kg=1.0)
    for accel_mps2 in (0.0, 12.0):
        state = beam.static_state(accel_mps2)
        after = beam.step(state, accel_mps2, 0.1)
        assert_allclose(after.q_m, state.q_m, rtol=1e-12)
        assert_allclose(after.qd_mps, 0.0, atol=1e-12 * np.abs(state.q_m).max())
    assert_allclose(
        beam.static_tip_deflection_m(12.0),
        beam.tip_deflection_m(beam.static_state(12.0).q_m),
        rtol=1e-14,
    )
    assert beam.static_tip_deflection_m(12.0) > beam.static_tip_deflection_m(0.0)


def test_outputs_use_tip_value_two():
    beam = model(num_modes=3)
    q_m = np.array([0.1, -0.02, 0.003])
    assert_allclose(beam.tip_deflection_m(q_m), 2.0 * q_m.sum(), rtol=1e-12)
    assert_allclose(beam.tip_velocity_mps(q_m), 2.0 * q_m.sum(), rtol=1e-12)
    profile_m = beam.deflection_m(q_m, [0.0, beam.spec.length_m])
    assert_allclose(profile_m, [0.0, beam.tip_deflection_m(q_m)], atol=1e-15)


# ------------------------------------------------------------------ instability and bad input
def test_at_or_beyond_critical_acceleration_raises_instead_of_nan():
    beam = model(num_modes=2)
    critical = beam.critical_accel_mps2
    assert beam.is_stable(0.999 * critical)
    state = beam.static_state()
    for accel_mps2 in (critical, 1.5 * critical):
        assert not beam.is_stable(accel_mps2)
        with pytest.raises(UnstableLinkError, match=r'^accel_mps2'):
            beam.step(state, accel_mps2, 1e-3)
        with pytest.raises(UnstableLinkError):
            beam.natural_frequencies_hz(accel_mps2)
        with pytest.raises(UnstableLinkError):
            beam.static_state(accel_mps2)
        with pytest.raises(UnstableLinkError):
            beam.simulate([0.0, accel_mps2, 0.0], 1e-3)
    assert issubclass(UnstableLinkError, ArithmeticError)
    near = beam.step(state, 0.999 * critical, 1e-3)
    assert np.all(np.isfinite(near.q_m)) and np.all(np.isfinite(near.qd_mps))


def test_invalid_runtime_input_is_rejected():
    beam = model(num_modes=2)
    state = beam.static_state()
    with pytest.raises(InvalidInputError, match=r'^accel_mps2'):
        beam.step(state, math.nan, 1e-3)
    with pytest.raises(InvalidInputError, match=r'^dt_s'):
        beam.step(state, 0.0, 0.0)
    with pytest.raises(InvalidInputError, match=r'^state'):
        beam.step(ModalState(np.zeros(3), np.zeros(3)), 0.0, 1e-3)
    with pytest.raises(InvalidInputError, match=r'^accels_mps2'):
        beam.simulate([0.0, math.inf], 1e-3)
    with pytest.raises(InvalidInputError, match=r'^qd_mps'):
        ModalState(np.zeros(2), np.zeros(3))


@pytest.mark.parametrize(
    ('fields', 'name'),
    [
        ({'length_m': 0.0}, 'length_m'),
        ({'width_m': -0.1}, 'width_m'),
        ({'height_m': math.nan}, 'height_m'),
        ({'kappa': 0.0}, 'kappa'),
        ({'youngs_modulus_pa': math.inf}, 'youngs_modulus_pa'),
        ({'density_kgpm3': 0.0}, 'density_kgpm3'),
        ({'gravity_mps2': 0.0}, 'gravity_mps2'),  # needed to derive h from kappa
        ({'payload_kg': -1.0}, 'payload_kg'),
        ({'payload_kg': 1.0, 'payload_start_m': 1.8}, 'payload_start_m'),
        ({'base_mass_kg': -1.0}, 'base_mass_kg'),
        ({'num_modes': 0}, 'num_modes'),
        ({'num_modes': 21}, 'num_modes'),
        ({'modal_damping_ratios': (0.1, 0.1, 0.1)}, 'modal_damping_ratios'),
        ({'modal_damping_ratios': (1.0,)}, 'modal_damping_ratios'),
    ],
)
def test_invalid_beam_spec_is_rejected(fields, name):
    with pytest.raises(BeamConfigError, match=f'^{name}'):
        BeamSpec(**fields)


def test_zero_gravity_is_allowed_with_explicit_height():
    beam = model(height_m=0.01, gravity_mps2=0.0)
    assert beam.static_tip_deflection_m() == 0.0


def test_state_derivative_matches_equation_of_motion():
    beam = model(num_modes=3, payload_kg=1.0, modal_damping_ratios=(0.05,))
    mats = beam.matrices
    rng = np.random.default_rng(3)
    z = rng.normal(size=6)
    accel_mps2 = 7.0
    q, qd = z[:3], z[3:]
    stiffness = mats.elastic_stiffness_npm - accel_mps2 * mats.geometric_stiffness_kgpm
    qdd = np.linalg.solve(
        mats.mass_kg, mats.gravity_load_n - mats.damping_nspm @ qd - stiffness @ q
    )
    assert_allclose(beam.state_derivative(z, accel_mps2), np.concatenate([qd, qdd]), rtol=1e-12)


@pytest.mark.parametrize('state_size', [4, 16])
def test_propagate_equals_plain_loop_for_mixed_and_constant_runs(state_size):
    rng = np.random.default_rng(11)
    # Contractive random maps, so that errors cannot hide behind growth or decay.
    phis = np.eye(state_size) * 0.999 + 0.01 * rng.normal(size=(6, state_size, state_size))
    offsets = rng.normal(size=(6, state_size))
    runs = [(0, 3), (1, 1), (2, 70), (3, 1), (4, 200), (5, 7), (0, 64), (1, 63), (2, 129)]
    step_index = np.concatenate([np.full(length, index) for index, length in runs])
    z = rng.normal(size=state_size)
    expected = [z]
    for index in step_index:
        z = phis[index] @ z + offsets[index]
        expected.append(z)
    actual = propagate(expected[0], phis, offsets, step_index)
    assert_allclose(actual, np.array(expected), rtol=1e-10, atol=1e-10)
