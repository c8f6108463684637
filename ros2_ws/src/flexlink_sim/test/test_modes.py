"""Cantilever roots and mode shapes: literature values, boundary conditions, orthonormality."""

import math

import numpy as np
import pytest
from flexlink_sim.errors import BeamConfigError
from flexlink_sim.modes import (
    TABULATED_BETA_L,
    cantilever_beta_l,
    cantilever_mode_shapes,
    solved_beta_l,
)
from numpy.testing import assert_allclose

LENGTH_M = 1.8
# Blevins, Formulas for Natural Frequency and Mode Shape, table 8-1 (clamped-free).
LITERATURE_BETA_L = (1.875104, 4.694091, 7.854757, 10.995541, 14.137168)


def gauss_legendre(points: int, length_m: float = LENGTH_M):
    nodes, weights = np.polynomial.legendre.leggauss(points)
    return 0.5 * length_m * (nodes + 1.0), 0.5 * length_m * weights


def textbook_shape(x_m, beta_l, length_m=LENGTH_M):
    """Naive sin/sinh/cos/cosh form; accurate only for low modes."""
    z = beta_l * np.asarray(x_m) / length_m
    sigma = (math.cosh(beta_l) + math.cos(beta_l)) / (math.sinh(beta_l) + math.sin(beta_l))
    return np.cosh(z) - np.cos(z) - sigma * (np.sinh(z) - np.sin(z))


def test_beta_l_matches_literature_to_1e_6():
    assert_allclose(cantilever_beta_l(5), LITERATURE_BETA_L, rtol=0.0, atol=1e-6)


def test_the_tabulated_roots_are_the_solvers():
    """Within 4 ulp of this machine's solver (its libm's cos and exp may round otherwise)."""
    n = len(TABULATED_BETA_L)
    solved = solved_beta_l(30)
    table = np.array(TABULATED_BETA_L)
    assert np.all(np.abs(solved[:n] - table) <= 4 * np.spacing(table)), (solved[:n] - table)
    for count in (1, 4, n):
        assert cantilever_beta_l(count).tolist() == list(TABULATED_BETA_L[:count])
    for count in (n + 1, 30):  # solved
        assert cantilever_beta_l(count).tolist() == solved[:count].tolist()


def test_beta_l_solves_characteristic_equation_and_approaches_asymptote():
    roots = cantilever_beta_l(30)
    # cos x cosh x + 1 = 0 divided by cosh x, so the residual is O(1) scaled.
    residual = np.cos(roots) + 1.0 / np.cosh(roots)
    # Roots up to ~93 carry an absolute rounding error of a few ulp (~1e-14).
    assert_allclose(residual, 0.0, atol=1e-13)
    asymptote = (2.0 * np.arange(1, 31) - 1.0) * math.pi / 2.0
    assert_allclose(roots[5:], asymptote[5:], rtol=0.0, atol=1e-6)
    assert np.all(np.diff(roots) > 0.0)


@pytest.mark.parametrize('num_modes', [8, 10, 12])
def test_boundary_conditions_hold_for_high_modes(num_modes):
    roots = cantilever_beta_l(num_modes)
    ends_m = np.array([0.0, LENGTH_M])
    scaled = [
        cantilever_mode_shapes(ends_m, LENGTH_M, num_modes, k) / (roots / LENGTH_M) ** k
        for k in range(4)
    ]
    # Clamped base: φ(0) = φ'(0) = 0; free tip: φ''(L) = φ'''(L) = 0 (each scaled by β^k).
    assert_allclose(scaled[0][0], 0.0, atol=1e-12)
    assert_allclose(scaled[1][0], 0.0, atol=1e-12)
    assert_allclose(scaled[2][1], 0.0, atol=1e-12)
    assert_allclose(scaled[3][1], 0.0, atol=1e-12)
    # Orientation and classical normalisation: φ(L) = +2 for every mode.
    assert_allclose(scaled[0][1], 2.0, rtol=1e-12)


@pytest.mark.parametrize('num_modes', [8, 12])
def test_modes_are_orthonormal_and_satisfy_the_beam_equation(num_modes):
    x_m, w_m = gauss_legendre(400)
    shapes = cantilever_mode_shapes(x_m, LENGTH_M, num_modes)
    gram = shapes.T @ (w_m[:, None] * shapes) / LENGTH_M
    assert_allclose(gram, np.eye(num_modes), atol=1e-9)
    # φ'''' = β⁴ φ (free vibration of the uniform beam), checked pointwise.
    beta_pm = cantilever_beta_l(num_modes) / LENGTH_M
    fourth = cantilever_mode_shapes(x_m, LENGTH_M, num_modes, 4)
    assert_allclose(fourth / beta_pm**4, shapes, atol=1e-10)


def test_stable_form_equals_textbook_form_for_low_modes():
    x_m = np.linspace(0.0, LENGTH_M, 57)
    roots = cantilever_beta_l(4)
    shapes = cantilever_mode_shapes(x_m, LENGTH_M, 4)
    for index, root in enumerate(roots):
        sign = (-1.0) ** index  # textbook tip value is 2 (-1)^(n+1)
        assert_allclose(shapes[:, index], sign * textbook_shape(x_m, root), atol=1e-10)


def test_textbook_form_really_fails_for_high_modes():
    # Documents why the stable form exists: at mode 12 the naive form is off by O(0.1),
    # while the stable one passes the boundary-condition and orthonormality tests above.
    root = float(cantilever_beta_l(12)[-1])
    x_m = np.linspace(0.0, LENGTH_M, 200)
    naive = -textbook_shape(x_m, root)
    stable = cantilever_mode_shapes(x_m, LENGTH_M, 12)[:, -1]
    assert np.abs(naive - stable).max() > 1e-3


def test_derivatives_agree_with_finite_differences():
    x_m = np.linspace(0.1, LENGTH_M - 0.1, 31)
    h_m = 1e-5
    for order in range(1, 5):
        lower = cantilever_mode_shapes(x_m - h_m, LENGTH_M, 6, order - 1)
        upper = cantilever_mode_shapes(x_m + h_m, LENGTH_M, 6, order - 1)
        exact = cantilever_mode_shapes(x_m, LENGTH_M, 6, order)
        scale = np.abs(exact).max()
        assert_allclose((upper - lower) / (2.0 * h_m), exact, atol=1e-6 * scale)


@pytest.mark.parametrize(
    ('kwargs', 'field'),
    [
        ({'num_modes': 0}, 'num_modes'),
        ({'num_modes': 2.0}, 'num_modes'),
        ({'length_m': -1.0}, 'length_m'),
        ({'length_m': math.nan}, 'length_m'),
        ({'derivative': 5}, 'derivative'),
    ],
)
def test_invalid_arguments_are_rejected(kwargs, field):
    arguments = {'x_m': [0.0], 'length_m': LENGTH_M, 'num_modes': 2, **kwargs}
    with pytest.raises(BeamConfigError, match=f'^{field}'):
        cantilever_mode_shapes(**arguments)
