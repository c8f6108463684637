"""The per-step path: plain-float kernels and interval interpolants against exact exponentials."""

import numpy as np
import pytest
from flexlink_sim.beam import BeamModel, BeamSpec, ModalState
from flexlink_sim.float_kernels import affine_kernel, readout_kernel
from flexlink_sim.transition import Discretiser
from numpy.testing import assert_allclose, assert_array_equal
from scipy.linalg import expm, solve

PEAK_ACCEL_MPS2 = 10.576  # the paper's ramp amplitude, ≈ 1.08 g [m/s^2]
# Measured differences from the reference (docs/design/simulation.md): q and the tip 1e-13,
# q̇ 2e-12 of their largest values; reordering the sums of the same exact maps alone gives
# 1e-12 on q̇, whose scale is the small oscillation velocity. Another numpy and BLAS build
# (Python 3.12's newest wheels) gave 1.04e-11 on q̇ at N = 8, dt = 2 ms: the bound has room
# for builds.
POSITION_RTOL = 1e-12
VELOCITY_RTOL = 5e-11


def model(num_modes: int) -> BeamModel:
    return BeamModel(BeamSpec(num_modes=num_modes, modal_damping_ratios=(0.02,)))


def ramp_hold_mps2(dt_s: float) -> np.ndarray:
    """Rest, ramp up, hold, ramp down, rest, the same negative, rest (7 s); a ramp: new a."""
    peak = PEAK_ACCEL_MPS2
    pieces = [(0.0, 0.0, 0.5), (0.0, peak, 0.5), (peak, peak, 1.0), (peak, 0.0, 0.5),
              (0.0, 0.0, 1.0), (0.0, -peak, 0.5), (-peak, -peak, 1.0), (-peak, 0.0, 0.5),
              (0.0, 0.0, 1.5)]
    return np.concatenate([np.linspace(start, end, round(duration_s / dt_s), endpoint=False)
                           for start, end, duration_s in pieces])


def exact_expm_trajectory(beam: BeamModel, accels_mps2: np.ndarray, dt_s: float) -> np.ndarray:
    """z = [q, q̇] after each step by the former step(): expm of Van Loan's matrix, Φ z + γ.

    Built here from the model's matrices, independently of `Discretiser`.
    """
    mats, n = beam.matrices, beam.num_modes
    size = 2 * n
    values, index = np.unique(accels_mps2, return_inverse=True)
    generators = np.zeros((values.size, size + 1, size + 1))
    generators[:, :n, n:size] = np.eye(n)
    for k, accel_mps2 in enumerate(values):
        stiffness = mats.elastic_stiffness_npm - accel_mps2 * mats.geometric_stiffness_kgpm
        generators[k, n:size, :n] = -solve(mats.mass_kg, stiffness, assume_a='pos')
    generators[:, n:size, n:size] = -solve(mats.mass_kg, mats.damping_nspm, assume_a='pos')
    generators[:, n:size, size] = solve(mats.mass_kg, mats.gravity_load_n, assume_a='pos')
    maps = expm(generators * dt_s)
    state = beam.static_state()
    z = np.concatenate([state.q_m, state.qd_mps])
    states = []
    for k in index.ravel():
        z = maps[k, :size, :size] @ z + maps[k, :size, size]
        states.append(z)
    return np.array(states)


@pytest.mark.parametrize('num_modes', [2, 8])  # the float path and the numpy path
@pytest.mark.parametrize('dt_s', [1e-3, 2e-3])  # the benchmark's and sim_node's default step
def test_step_matches_exact_exponentials_over_ramp_hold(num_modes, dt_s):
    beam = model(num_modes)
    accels_mps2 = ramp_hold_mps2(dt_s)
    reference = exact_expm_trajectory(beam, accels_mps2, dt_s)
    state = beam.static_state()
    stepped, tips = [], []
    for accel_mps2 in accels_mps2.tolist():
        state = beam.step(state, accel_mps2, dt_s)
        q_m, qd_mps, tip_m, _ = beam.outputs(state)
        stepped.append(q_m + qd_mps)
        tips.append(tip_m)
    stepped_z = np.array(stepped)
    n = num_modes
    for part, rtol in ((slice(0, n), POSITION_RTOL), (slice(n, 2 * n), VELOCITY_RTOL)):
        scale = np.abs(reference[:, part]).max()
        assert np.abs(stepped_z[:, part] - reference[:, part]).max() <= rtol * scale
    reference_tip_m = reference[:, :n] @ beam.matrices.tip_shape
    tip_error_m = np.abs(np.array(tips) - reference_tip_m).max()
    assert tip_error_m <= POSITION_RTOL * np.abs(reference_tip_m).max()
    # the oscillation about the sag too, not only the sag
    deviation_m = np.abs(reference[:, :n] - reference[0, :n]).max()
    assert np.abs(stepped_z[:, :n] - reference[:, :n]).max() <= 10 * POSITION_RTOL * deviation_m


@pytest.mark.parametrize('num_modes', [2, 8])
def test_state_from_the_float_path_reads_like_any_state(num_modes):
    beam = model(num_modes)
    state = beam.step(beam.static_state(), 3.0, 2e-3)
    q_m, qd_mps, tip_m, tip_mps = beam.outputs(state)
    assert_array_equal(state.q_m, q_m)
    assert_array_equal(state.qd_mps, qd_mps)
    assert not state.q_m.flags.writeable and not state.qd_mps.flags.writeable
    assert state.num_modes == num_modes
    assert_allclose(tip_m, beam.tip_deflection_m(state.q_m), rtol=1e-14)
    assert_allclose(tip_mps, beam.tip_velocity_mps(state.qd_mps), rtol=1e-12, atol=1e-18)
    rebuilt = ModalState(state.q_m, state.qd_mps, state.base_position_m, state.base_velocity_mps)
    assert beam.outputs(rebuilt) == (q_m, qd_mps, tip_m, tip_mps)
    # numpy scalars take the checked path and step exactly as plain floats do
    checked = beam.step(rebuilt, np.float64(-4.0), np.float64(2e-3))
    plain = beam.step(rebuilt, -4.0, 2e-3)
    assert beam.outputs(checked) == beam.outputs(plain)
    assert (checked.base_position_m, checked.base_velocity_mps) == \
        (plain.base_position_m, plain.base_velocity_mps)
    with pytest.raises(AttributeError, match='no attribute'):
        _ = state.no_such_field  # type: ignore[attr-defined]


def test_transition_depends_on_a_and_dt_only():
    beam = model(2)
    seen = Discretiser(beam.matrices)
    for accel_mps2 in np.linspace(-30.0, 30.0, 50).tolist():
        seen.transition(accel_mps2, 1e-3)
    fresh = Discretiser(beam.matrices)
    for accel_mps2 in (-17.5, 0.0, 3.25, 29.9):
        assert seen.transition(accel_mps2, 1e-3).rows == fresh.transition(accel_mps2, 1e-3).rows


@pytest.mark.parametrize('dt_s', [1e-4, 2e-3, 0.02, 0.1])
@pytest.mark.parametrize('num_modes', [1, 3, 8])
def test_transition_matches_scipy_expm_to_rounding(num_modes, dt_s):
    # interpolated where the interval's check passes, exact where it does not: either way
    # within a few ulps of each row's scale
    beam = model(num_modes)
    size = 2 * num_modes
    discretiser = Discretiser(beam.matrices)
    for accel_mps2 in (-45.0, -16.0, -0.3, 0.0, 7.7, 15.99, 60.0, 0.99 * beam.critical_accel_mps2):
        transition = discretiser.transition(accel_mps2, dt_s)
        exact = discretiser._exact(np.array([accel_mps2]), dt_s)[0, :size]
        rows = np.array(transition.rows).reshape(size, size + 1)
        phi, gamma = transition.arrays()
        assert_array_equal(rows[:, :size], phi)
        assert_array_equal(rows[:, size], gamma)
        assert not phi.flags.writeable and not gamma.flags.writeable
        phi_scale = np.abs(exact[:, :size]).max(axis=1, keepdims=True)
        assert np.all(np.abs(phi - exact[:, :size]) <= 1e-13 * phi_scale)
        gamma_error = np.abs(gamma - exact[:, size])
        assert np.all(gamma_error <= 1e-13 * np.abs(exact[:, size]))


@pytest.mark.parametrize('size', [2, 4, 6, 8])
def test_affine_kernel_matches_numpy(size):
    rng = np.random.default_rng(size)
    matrix = rng.normal(size=(size, size + 1))
    z = rng.normal(size=size)
    expected = matrix[:, :size] @ z + matrix[:, size]
    actual = affine_kernel(size, size)(tuple(matrix.ravel().tolist()), tuple(z.tolist()))
    assert isinstance(actual, tuple) and len(actual) == size
    assert_allclose(actual, expected, rtol=1e-13, atol=1e-15 * np.abs(matrix).max())
    shape = rng.normal(size=size)
    q, qd, dot_q, dot_qd = readout_kernel(size)(tuple(shape.tolist()),
                                                tuple(np.concatenate([z, 2 * z]).tolist()))
    assert (q, qd) == (z.tolist(), (2 * z).tolist())
    assert_allclose((dot_q, dot_qd), (shape @ z, shape @ (2 * z)), rtol=1e-13)


def test_a_model_travels_to_another_process_and_steps_the_same() -> None:
    """Pickled (as a worker pool sends it), the model and its generated kernels come back."""
    import pickle

    beam = model(2)
    state = beam.step(beam.static_state(), 1.5, 1e-3)  # a kernel and a transition cached
    copy = pickle.loads(pickle.dumps(beam))
    a, b = beam.step(state, 2.5, 1e-3), copy.step(state, 2.5, 1e-3)
    assert a.q_m.tolist() == b.q_m.tolist() and a.qd_mps.tolist() == b.qd_mps.tolist()
