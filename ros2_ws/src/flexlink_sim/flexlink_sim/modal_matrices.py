"""Assumed-modes (Rayleigh-Ritz) matrices of the axially accelerated cantilever.

Derivation (first principles; the paper's Newtonian route, Shin and Rhim 2015 eqs. 1-6 and
22-27, reaches the same strong form but its modal projection has slips noted below).

Frame and signs: x along the fork from the clamped base to the free tip; the base accelerates
with a(t) along +x (toward the tip); lateral deflection v(x, t) is positive along gravity.
Mass per length μ(x) = ρA + m_p / (L - x_p) on x_p <= x <= L (the payload), ρA elsewhere.

Axial force: in the base frame every element carries the d'Alembert load -μ a along x. The
section at x must push the outer part [x, L] forward, so the compressive force is

    u(x) = a ∫_x^L μ(s) ds = a m_out(x)       (u > 0 is compression).

Without payload this is the paper's eq. (4), u = ρA a (L - x), with U₀ = ρAL a. Here a is the
base acceleration itself; a base force converts to it through the whole moving mass (fork,
payload and carriage), not the fork alone as in eqs. (4) and (10).

Lateral equation (paper eq. 6 with u = compression):

    μ v_tt + (EI v'')'' + (u v')' = μ g.

Weak form with v = Σ qⱼ φⱼ and test function φᵢ: the bending term integrates by parts twice
(clamped-free conditions kill the boundary terms) into ∫ EI φᵢ'' φⱼ'' dx, and the axial term
once, ``∫ (u v')' φᵢ dx = [u v' φᵢ]_0^L - ∫ u v' φᵢ' dx``, whose boundary term vanishes
because φᵢ(0) = 0 and u(L) = 0. Hence

    M q̈ + C q̇ + (K_E - a K_G) q = F_g,
    M_ij  = ∫ μ φᵢ φⱼ dx,   K_E,ij = ∫ EI φᵢ'' φⱼ'' dx,
    K_G,ij = ∫ m_out φᵢ' φⱼ' dx,   F_g,i = g ∫ μ φᵢ dx.

K_G is positive definite, so a > 0 (compression) softens the fork and a < 0 stiffens it.
Basis: the unloaded cantilever modes (paper eq. 21), as the paper does after neglecting the
axial terms of eq. (17) in the shape functions; the axial load is not neglected in the dynamics,
it enters through K_G, and the Ritz projection with N modes converges to the loaded problem
(buckling load q_cr L³/EI -> 7.837 from above).
Deviations from the paper: eqs. (24)/(27) move the coupling Σ k_jm αⱼ to the right-hand side
with a + sign (it must be -); the full matrices are used here, so modes stay coupled. The
second-derivative form in eqs. (25)/(26) is equivalent to -∫ u φⱼ' φₘ' dx only after the
integration by parts above; eq. (29) writes ``(L - x) L φ''`` where ``(L - x) φ''`` is meant,
and eqs. (28)/(29) omit the division by the modal mass.

Damping (paper eq. 27 uses a constant v_m per mode): C = M Ψ diag(2 ζₙ ωₙ,b) Ψᵀ M, with
Ψ the M-orthonormal modes of (K_E, M) at a = 0. It is a constant property of the structure;
at a != 0 the model is not classically damped, which the exact integrator handles.

Quadrature: Gauss-Legendre on each piece where μ is smooth ([0, x_p] and [x_p, L]); the
integrands are products of trigonometric and exponential terms of wavenumber <= 2 βₙ, which
`_gauss_points` resolves to rounding error.
"""

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from flexlink_sim.beam_spec import BeamSpec
from flexlink_sim.modes import cantilever_mode_shapes

# Gauss-Legendre points per piece: exact for polynomials of degree 2 n - 1; the products of
# mode shapes of the highest mode oscillate with βₙL ~ π n, so 8 points per mode on top of a
# fixed 48 resolve them (checked in the tests by M = ρAL·I to 1e-12 at N = 12).
_GAUSS_POINTS_BASE = 48
_GAUSS_POINTS_PER_MODE = 8


@dataclass(frozen=True, eq=False)
class ModalMatrices:
    """Matrices of ``M q̈ + C q̇ + (K_E - a K_G) q = F_g`` in modal coordinates q [m].

    Attributes
    ----------
    mass_kg : numpy.ndarray
        M [kg], shape (N, N), symmetric positive definite (ρAL·I without payload).
    elastic_stiffness_npm : numpy.ndarray
        K_E [N/m], shape (N, N).
    geometric_stiffness_kgpm : numpy.ndarray
        K_G [kg/m], shape (N, N); multiplied by the acceleration [m/s²] it is a stiffness.
    damping_nspm : numpy.ndarray
        C [N·s/m], shape (N, N).
    gravity_load_n : numpy.ndarray
        F_g [N], shape (N,).
    tip_shape : numpy.ndarray
        φₙ(L) [-], shape (N,): tip deflection = tip_shape @ q.
    base_omega_rad_s : numpy.ndarray
        Undamped natural frequencies at a = 0, ωₙ,b [rad/s], shape (N,), ascending.
    """

    mass_kg: NDArray[np.float64]
    elastic_stiffness_npm: NDArray[np.float64]
    geometric_stiffness_kgpm: NDArray[np.float64]
    damping_nspm: NDArray[np.float64]
    gravity_load_n: NDArray[np.float64]
    tip_shape: NDArray[np.float64]
    base_omega_rad_s: NDArray[np.float64]

    def __post_init__(self) -> None:
        # Shared by every query of the model: make accidental in-place edits fail loudly.
        for array in vars(self).values():
            array.flags.writeable = False


def _gauss_points(
    start_m: float, end_m: float, count: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Return Gauss-Legendre nodes [m] and weights [m] on ``[start_m, end_m]``."""
    nodes, weights = np.polynomial.legendre.leggauss(count)
    half_m = 0.5 * (end_m - start_m)
    return start_m + half_m * (nodes + 1.0), half_m * weights


def _pieces(spec: BeamSpec) -> list[tuple[float, float, float]]:
    """Return (start [m], end [m], mass per length [kg/m]) of the smooth pieces of μ(x)."""
    length_m = float(spec.length_m)
    rho_a = spec.mass_per_length_kgpm
    if spec.payload_kg == 0.0:
        # No split at x_p, so a zero payload gives bit-identical matrices for any x_p.
        return [(0.0, length_m, rho_a)]
    start_m = float(spec.payload_start_m)
    payload_kgpm = float(spec.payload_kg) / (length_m - start_m)
    pieces = [(start_m, length_m, rho_a + payload_kgpm)]
    if start_m > 0.0:
        pieces.insert(0, (0.0, start_m, rho_a))
    return pieces


def outer_mass_kg(spec: BeamSpec, x_m: NDArray[np.float64]) -> NDArray[np.float64]:
    """Return the mass outboard of x, m_out(x) = ∫_x^L μ ds [kg].

    Parameters
    ----------
    spec : BeamSpec
        The fork.
    x_m : numpy.ndarray
        Positions [m], shape (P,), 0 <= x <= L.

    Returns
    -------
    numpy.ndarray
        m_out [kg], shape (P,); the compressive axial force is a · m_out [N].
    """
    length_m = float(spec.length_m)
    fork_kg = spec.mass_per_length_kgpm * (length_m - x_m)
    if spec.payload_kg == 0.0:
        return fork_kg
    start_m = float(spec.payload_start_m)
    loaded_fraction = (length_m - np.maximum(x_m, start_m)) / (length_m - start_m)
    return fork_kg + float(spec.payload_kg) * loaded_fraction


def assemble_modal_matrices(spec: BeamSpec) -> ModalMatrices:
    """Build the assumed-modes matrices of the fork described by `spec`.

    Parameters
    ----------
    spec : BeamSpec
        Validated fork description.

    Returns
    -------
    ModalMatrices
        M, K_E, K_G, C, F_g, φ(L) and ωₙ,b (see the module docstring for the derivation).

    Raises
    ------
    numpy.linalg.LinAlgError
        Only if the matrices are numerically singular, which a validated spec excludes.
    """
    num_modes = int(spec.num_modes)
    length_m = float(spec.length_m)
    count = _GAUSS_POINTS_BASE + _GAUSS_POINTS_PER_MODE * num_modes
    mass_kg = np.zeros((num_modes, num_modes))
    elastic_npm = np.zeros((num_modes, num_modes))
    geometric_kgpm = np.zeros((num_modes, num_modes))
    load_n = np.zeros(num_modes)
    for start_m, end_m, mu_kgpm in _pieces(spec):
        x_m, w_m = _gauss_points(start_m, end_m, count)
        shape = cantilever_mode_shapes(x_m, length_m, num_modes, 0)
        slope_pm = cantilever_mode_shapes(x_m, length_m, num_modes, 1)
        curvature_pm2 = cantilever_mode_shapes(x_m, length_m, num_modes, 2)
        mass_kg += shape.T @ ((mu_kgpm * w_m)[:, None] * shape)
        rigidity_w = spec.flexural_rigidity_nm2 * w_m
        elastic_npm += curvature_pm2.T @ (rigidity_w[:, None] * curvature_pm2)
        geometric_kgpm += slope_pm.T @ ((outer_mass_kg(spec, x_m) * w_m)[:, None] * slope_pm)
        load_n += float(spec.gravity_mps2) * mu_kgpm * (w_m @ shape)
    # Quadrature leaves asymmetry at rounding level; eigh and Cholesky want exact symmetry.
    mass_kg = 0.5 * (mass_kg + mass_kg.T)
    elastic_npm = 0.5 * (elastic_npm + elastic_npm.T)
    geometric_kgpm = 0.5 * (geometric_kgpm + geometric_kgpm.T)
    # deferred: scipy.linalg costs ~0.5 s of start-up; a CLI's --help builds no model
    from scipy.linalg import eigh

    omega_sq, modes = eigh(elastic_npm, mass_kg)
    base_omega_rad_s = np.sqrt(omega_sq)
    modal_damping = np.diag(2.0 * spec.damping_ratios * base_omega_rad_s)
    damping_nspm = mass_kg @ modes @ modal_damping @ modes.T @ mass_kg
    tip_shape = cantilever_mode_shapes([length_m], length_m, num_modes, 0)[0]
    return ModalMatrices(
        mass_kg=mass_kg,
        elastic_stiffness_npm=elastic_npm,
        geometric_stiffness_kgpm=geometric_kgpm,
        damping_nspm=0.5 * (damping_nspm + damping_nspm.T),
        gravity_load_n=load_n,
        tip_shape=tip_shape,
        base_omega_rad_s=base_omega_rad_s,
    )
