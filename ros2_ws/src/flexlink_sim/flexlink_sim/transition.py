"""Exact discretisation of the modal equations for an acceleration held constant over a step.

With z = [q, q̇] and the acceleration a held over a step of dt, the modal equation
``M q̈ + C q̇ + (K_E - a K_G) q = F_g`` is linear time-invariant with constant forcing. Its
exact solution (Van Loan's augmented matrix exponential) is

    exp(G(a) dt) = [[Φ, γ], [0, 1]],   G(a) = [[A(a), b], [0, 0]],
    A(a) = [[0, I], [-M⁻¹K(a), -M⁻¹C]],   b = [0, M⁻¹F_g],
    z(t + dt) = Φ z(t) + γ,

which is exact for any a, including a beyond the critical value (where Φ grows); the model
refuses such accelerations before getting here. G is affine in a: G(a) = G₀ + a G₁.

Single steps: `Discretiser.rows` (`transition` wraps it) serves each (a, dt) from an
interpolant in a of exp(G(a) dt) on a fixed grid of acceleration intervals (`_PIECE_WIDTH_MPS2`
wide), built once per interval from a few exact exponentials and accepted only if it matches
exact exponentials at every row to `_PIECE_RTOL` of that row's scale; an interval that fails
takes exact exponentials.
A ramp, whose acceleration is new at every step, so costs a polynomial evaluation per step
instead of an exponential. The grid is fixed, so the map of an (a, dt) does not depend on
which values came before.

Batches: a profile whose acceleration changes every sample needs one exponential per distinct
value. `Discretiser.transitions` computes them directly (batched scipy expm) for a few values
and, for many, evaluates a Chebyshev interpolant in a of exp(G(a) dt), which is an entire
function of a. The interpolant is built from exact exponentials at Chebyshev nodes and accepted
only if it matches exact exponentials at the points between the nodes to `_CHEBYSHEV_RTOL`;
otherwise more nodes are tried and, at last, every value is computed directly.
"""

import functools
import math
from collections import OrderedDict
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from flexlink_sim.float_kernels import chebyshev_kernel
from flexlink_sim.modal_matrices import ModalMatrices

#: Distinct (a, dt) pairs whose transition `Discretiser.transition` keeps; a node with a
#: jittery timer sees new dt values, so the cache is bounded (emptied when full).
DEFAULT_CACHE_SIZE = 4096
# Above this many distinct accelerations a Chebyshev interpolant (a few dozen exact
# exponentials) is cheaper than one exponential each.
_CHEBYSHEV_MIN_VALUES = 64
_CHEBYSHEV_NODE_COUNTS = (12, 24, 48)
# Accepted interpolation error, relative to the largest entry of Φ and of γ separately [-]:
# a few hundred ulps, i.e. as exact as scipy's expm itself.
_CHEBYSHEV_RTOL = 1e-12
# Width of the acceleration intervals of `transition`'s interpolants [m/s^2]. exp(G(a) dt)
# varies with a the less, the narrower the interval: over 16 m/s^2 (a sixth of the default
# fork's critical acceleration) 5 nodes reach the rounding of expm itself at dt <= 2 ms
# (docs/design/simulation.md); wider intervals need more nodes, narrower ones more builds.
_PIECE_WIDTH_MPS2 = 16.0
_PIECE_NODE_COUNTS = (5, 6, 8)
# Accepted error of an interval's interpolant at the check points, row i of Φ relative to that
# row's largest |Φᵢⱼ| and γᵢ relative to |γᵢ| [-]: a few ulps, the rounding of expm itself.
_PIECE_RTOL = 1e-14
# An entry's trailing Chebyshev coefficients whose magnitudes sum to at most this, relative to
# the scale of `_PIECE_RTOL`, are dropped from its evaluation [-]: a tenth of the accepted
# error, below the rounding of expm (the coefficients past the entry's degree fit that rounding).
_PIECE_TRUNCATION_RTOL = 1e-15
# Largest number of entries 2N (2N + 1) whose interpolant is evaluated in plain floats: above
# it (N > 2) a numpy product is cheaper (docs/design/simulation.md).
_KERNEL_MAX_OUTPUTS = 20
# Interpolants `transition` keeps (LRU): a jittery dt needs one set per distinct value.
_PIECE_CACHE_SIZE = 64
# Steps per chunk of the batched propagation: bounds memory (chunk × (2N)² doubles).
_CHUNK_STEPS = 8192
# Largest state size 2N for which the blocked scan beats a plain loop: numpy's stacked matmul
# is fast for tiny matrices only (measured: 0.9 vs 1.4 us/step at 2N = 8, 5.7 vs 1.7 at 16).
_SCAN_MAX_STATE_SIZE = 10
# Shortest run of one repeated map that `_constant_run` handles (shorter runs are mixed in).
_MIN_CONSTANT_RUN = 64

FloatArray = NDArray[np.float64]


class Discretiser:
    """Exact transitions ``z ↦ Φ(a, dt) z + γ(a, dt)`` of the modal state z = [q, q̇].

    Parameters
    ----------
    matrices : ModalMatrices
        M [kg], C [N·s/m], K_E [N/m], K_G [kg/m], F_g [N] of the fork.
    cache_size : int, optional
        Number of (a, dt) transitions kept by `transition` (emptied when full); default 4096.
    """

    def __init__(self, matrices: ModalMatrices, cache_size: int = DEFAULT_CACHE_SIZE) -> None:
        # deferred: scipy.linalg costs ~0.5 s of start-up; a CLI's --help builds no model
        from scipy.linalg import solve

        num_modes = matrices.mass_kg.shape[0]
        size = 2 * num_modes
        self._state_size = size
        self._generator = np.zeros((size + 1, size + 1))
        self._generator_per_accel = np.zeros((size + 1, size + 1))
        velocity_rows = slice(num_modes, size)
        self._generator[:num_modes, num_modes:size] = np.eye(num_modes)
        mass = matrices.mass_kg
        self._generator[velocity_rows, :num_modes] = -solve(
            mass, matrices.elastic_stiffness_npm, assume_a='pos'
        )
        self._generator[velocity_rows, velocity_rows] = -solve(
            mass, matrices.damping_nspm, assume_a='pos'
        )
        self._generator[velocity_rows, size] = solve(mass, matrices.gravity_load_n, assume_a='pos')
        self._generator_per_accel[velocity_rows, :num_modes] = solve(
            mass, matrices.geometric_stiffness_kgpm, assume_a='pos'
        )
        self._cache: dict[tuple[float, float], tuple[float, ...]] = {}
        self._cache_size = max(1, int(cache_size))
        # (interval index, dt) -> interpolant of the top 2N rows of exp(G dt), or None where
        # it missed `_PIECE_RTOL`
        self._pieces: OrderedDict[tuple[int, float], _Evaluate | None] = OrderedDict()
        self._last_piece_key: tuple[int, float] | None = None
        self._last_piece: _Evaluate | None = None

    def derivative(self, state: FloatArray, accel_mps2: float) -> FloatArray:
        """Return ż = A(a) z + b [m/s, m/s²] for the state z = [q [m], q̇ [m/s]], (2N,)."""
        generator = self._generator + accel_mps2 * self._generator_per_accel
        size = self._state_size
        return np.asarray(generator[:size, :size] @ state + generator[:size, size], dtype=float)

    def _exact(self, accels_mps2: FloatArray, dt_s: float) -> FloatArray:
        """Return exp(G(a) dt) [mixed units], shape (n, 2N+1, 2N+1), for each a [m/s²]."""
        from scipy.linalg import expm  # deferred, as in __init__

        generators = self._generator + accels_mps2[:, None, None] * self._generator_per_accel
        return np.asarray(expm(generators * dt_s), dtype=float)

    def transition(self, accel_mps2: float, dt_s: float) -> 'Transition':
        """Return the map of one step with `accel_mps2` [m/s²] held over `dt_s` [s].

        Parameters
        ----------
        accel_mps2 : float
            Base acceleration held over the step [m/s²] (finite; not checked here).
        dt_s : float
            Step length [s], > 0 (not checked here).

        Returns
        -------
        Transition
            The rows [Φᵢ γᵢ] of `rows` as floats and Φ, γ as read-only arrays.
        """
        return Transition(self.rows(float(accel_mps2), float(dt_s)), self._state_size)

    def rows(self, accel_mps2: float, dt_s: float) -> tuple[float, ...]:
        """Return the rows [Φᵢ γᵢ] of one step's map, 2N (2N + 1) floats one after the other.

        The input of `flexlink_sim.float_kernels.affine_kernel`; cached per (`accel_mps2`
        [m/s²], `dt_s` [s]), both plain floats (not checked here); from the interval's
        interpolant (see the module docstring) or, where it missed `_PIECE_RTOL`, from an
        exact exponential.
        """
        key = (accel_mps2, dt_s)
        rows = self._cache.get(key)
        if rows is not None:
            return rows
        index = math.floor(accel_mps2 / _PIECE_WIDTH_MPS2)
        piece_key = (index, dt_s)
        # a ramp stays in one interval for many steps
        evaluate = (self._last_piece if piece_key == self._last_piece_key
                    else self._piece(piece_key))
        if evaluate is None:
            exact = self._exact(np.array([accel_mps2]), dt_s)[0, : self._state_size]
            rows = tuple(exact.ravel().tolist())
        else:
            # t in [-1, 1) across the interval [index W, (index + 1) W)
            rows = evaluate(2.0 * (accel_mps2 / _PIECE_WIDTH_MPS2 - index) - 1.0)
        if len(self._cache) >= self._cache_size:
            self._cache.clear()  # cheaper per step than LRU order, for a ramp's new values
        self._cache[key] = rows
        return rows

    def _piece(self, key: tuple[int, float]) -> '_Evaluate | None':
        """Return the interpolant of (interval index, dt [s]) `key` (built on first use)."""
        if key in self._pieces:
            self._pieces.move_to_end(key)
            self._last_piece_key, self._last_piece = key, self._pieces[key]
            return self._last_piece
        index, dt_s = key
        size = self._state_size
        lower = index * _PIECE_WIDTH_MPS2
        found = None
        for count in _PIECE_NODE_COUNTS:
            coeffs = self._chebyshev_fit(lower, lower + _PIECE_WIDTH_MPS2, dt_s, count)[:, :size]
            candidate = _interpolant(coeffs, _entry_scales(coeffs[0]))
            # checked, as it will be evaluated, at the extrema of T_count, the ends included
            check_t = np.cos(math.pi * np.arange(count + 1) / count)
            exact = self._exact(lower + 0.5 * _PIECE_WIDTH_MPS2 * (check_t + 1.0), dt_s)[:, :size]
            interpolated = np.array([candidate(t) for t in check_t.tolist()])
            error = np.abs(interpolated.reshape(exact.shape) - exact).max(axis=0)
            if np.all(error <= _PIECE_RTOL * _entry_scales(np.abs(exact).max(axis=0))):
                found = candidate
                break
        self._pieces[key] = found
        self._last_piece_key, self._last_piece = key, found
        if len(self._pieces) > _PIECE_CACHE_SIZE:
            self._pieces.popitem(last=False)
        return found

    def transitions(self, accels_mps2: FloatArray, dt_s: float) -> tuple[FloatArray, FloatArray]:
        """Return Φ, shape (n, 2N, 2N), and γ, shape (n, 2N), for many accelerations.

        Parameters
        ----------
        accels_mps2 : numpy.ndarray
            Distinct accelerations [m/s²], shape (n,), finite.
        dt_s : float
            Step length [s], > 0.

        Returns
        -------
        tuple of numpy.ndarray
            (Φ [mixed units], γ [m, m/s]); exact to `_CHEBYSHEV_RTOL` or better.
        """
        values = np.asarray(accels_mps2, dtype=float)
        size = self._state_size
        if values.size < _CHEBYSHEV_MIN_VALUES:
            # Few values (a node's batch of steps): the cached maps of `rows`, the same as
            # `step` takes.
            dt = float(dt_s)
            maps = np.array([self.rows(value, dt) for value in values.tolist()])
            maps = maps.reshape(values.size, size, size + 1)
            return maps[:, :, :size], maps[:, :, size]
        exponentials = None
        if np.ptp(values) > 0.0:
            exponentials = self._chebyshev(values, dt_s)
        if exponentials is None:
            exponentials = self._exact(values, dt_s)
        return exponentials[:, :size, :size], exponentials[:, :size, size]

    def _chebyshev_fit(self, lower: float, upper: float, dt_s: float, count: int) -> FloatArray:
        """Return the Chebyshev coefficients of exp(G(a) dt) over a in [lower, upper] [m/s²].

        Interpolation at the `count` nodes t_j = cos(π (j + 1/2) / count) of [-1, 1] (Trefethen,
        *Approximation Theory and Approximation Practice*, ch. 3-4); shape (count, 2N+1, 2N+1).
        """
        angles = math.pi * (np.arange(count) + 0.5) / count
        centre, half_range = 0.5 * (upper + lower), 0.5 * (upper - lower)
        at_nodes = self._exact(centre + half_range * np.cos(angles), dt_s)
        basis = np.cos(np.outer(np.arange(count), angles))
        coeffs = (2.0 / count) * np.tensordot(basis, at_nodes, axes=(1, 0))
        coeffs[0] *= 0.5
        return np.asarray(coeffs, dtype=float)

    def _chebyshev(self, accels_mps2: FloatArray, dt_s: float) -> FloatArray | None:
        """Interpolate exp(G(a) dt) in a over the range of `accels_mps2`, or None if too rough.

        Chebyshev interpolation at the m nodes t_j = cos(π (j + 1/2) / m) of [-1, 1]
        (Trefethen, *Approximation Theory and Approximation Practice*, ch. 3-4), checked
        against exact exponentials at the m - 1 points t = cos(π j / m) between the nodes.
        """
        lower, upper = float(accels_mps2.min()), float(accels_mps2.max())
        centre, half_range = 0.5 * (upper + lower), 0.5 * (upper - lower)
        size = self._state_size
        for count in _CHEBYSHEV_NODE_COUNTS:
            coeffs = self._chebyshev_fit(lower, upper, dt_s, count)
            check_t = np.cos(math.pi * np.arange(1, count) / count)
            exact = self._exact(centre + half_range * check_t, dt_s)
            error = np.abs(_chebyshev_eval(coeffs, check_t) - exact)
            phi_scale = np.abs(exact[:, :size, :size]).max()
            gamma_scale = max(np.abs(exact[:, :size, size]).max(), np.finfo(float).tiny)
            if (
                error[:, :size, :size].max() <= _CHEBYSHEV_RTOL * phi_scale
                and error[:, :size, size].max() <= _CHEBYSHEV_RTOL * gamma_scale
            ):
                return _chebyshev_eval(coeffs, (accels_mps2 - centre) / half_range)
        return None


class Transition:
    """The map ``z ↦ Φ z + γ`` of one step, as rows of floats and as arrays.

    Parameters
    ----------
    rows : tuple of float
        The rows [Φᵢ γᵢ] one after the other, 2N (2N + 1) plain floats (the input of
        `flexlink_sim.float_kernels.affine_kernel`).
    size : int
        State size 2N [-].
    matrix : numpy.ndarray, optional
        The same rows as an array, shape (2N, 2N + 1), if at hand; else built when first
        asked for by `arrays`.
    """

    __slots__ = ('_arrays', '_size', 'rows')

    def __init__(
        self, rows: tuple[float, ...], size: int, matrix: FloatArray | None = None
    ) -> None:
        self.rows = rows
        self._size = size
        self._arrays: tuple[FloatArray, FloatArray] | None = None
        if matrix is not None:
            self._arrays = self._split(matrix)

    def _split(self, matrix: FloatArray) -> tuple[FloatArray, FloatArray]:
        phi, gamma = matrix[:, : self._size].copy(), matrix[:, self._size].copy()
        phi.flags.writeable = False
        gamma.flags.writeable = False
        return phi, gamma

    def arrays(self) -> tuple[FloatArray, FloatArray]:
        """Return Φ [mixed units], shape (2N, 2N), and γ [m, m/s], shape (2N,), read-only."""
        if self._arrays is None:
            self._arrays = self._split(np.array(self.rows).reshape(self._size, self._size + 1))
        return self._arrays


#: t ↦ the rows of `Transition` at t in [-1, 1] (`_interpolant`).
_Evaluate = Callable[[float], tuple[float, ...]]


def _interpolant(coeffs: FloatArray, scales: FloatArray) -> _Evaluate:
    """Return ``t ↦ Σ_k c_k T_k(t)`` for t in [-1, 1], as the rows of `Transition`.

    Parameters
    ----------
    coeffs : numpy.ndarray
        Chebyshev coefficients c_k of the top 2N rows of exp(G dt), shape (m, 2N, 2N+1).
    scales : numpy.ndarray
        Each entry's scale [its units], shape (2N, 2N+1) (`_entry_scales`).

    Notes
    -----
    For a small state the sum is evaluated in plain floats by
    `flexlink_sim.float_kernels.chebyshev_kernel`, each entry up to its own degree: the
    highest k at which the |c_j| of j >= k sum to more than `_PIECE_TRUNCATION_RTOL` of the
    entry's scale (as |T_j| <= 1, the terms dropped move the entry by no more than that sum).
    For a larger one (more than `_KERNEL_MAX_OUTPUTS` entries) by one numpy product of all
    terms, then cheaper.
    """
    order = coeffs.shape[0]
    flat = coeffs.reshape(order, -1)
    if flat.shape[1] > _KERNEL_MAX_OUTPUTS:
        return functools.partial(_evaluate_numpy, np.ascontiguousarray(flat))
    tails = np.cumsum(np.abs(flat[::-1]), axis=0)[::-1]
    kept = tails > _PIECE_TRUNCATION_RTOL * scales.reshape(1, -1)
    kept[0] = True
    degrees = (order - 1 - np.argmax(kept[::-1], axis=0)).tolist()
    # entry e: (c_e1, ..., c_e,d_e, c_e0)
    rows = tuple(value for entry, degree in enumerate(degrees)
                 for value in (*flat[1 : degree + 1, entry].tolist(), float(flat[0, entry])))
    return functools.partial(chebyshev_kernel(tuple(degrees)), rows)


def _evaluate_numpy(flat: FloatArray, t: float) -> tuple[float, ...]:
    """Return Σ_k c_k T_k(t) for the coefficients `flat`, shape (m, entries), as floats."""
    basis = [1.0, t]
    for _ in range(2, flat.shape[0]):
        basis.append(2.0 * t * basis[-1] - basis[-2])
    return tuple((np.array(basis[: flat.shape[0]]) @ flat).tolist())


def _entry_scales(values: FloatArray) -> FloatArray:
    """Return each entry's scale for rows [Φᵢ γᵢ], shape (2N, 2N+1), from values of that shape.

    Φᵢⱼ: the largest |Φᵢₖ| of its row; γᵢ: |γᵢ| itself.
    """
    size = values.shape[0]
    magnitudes = np.abs(values)
    scales = np.empty_like(magnitudes)
    scales[:, :size] = magnitudes[:, :size].max(axis=1, keepdims=True)
    scales[:, size] = magnitudes[:, size]
    return scales


def _chebyshev_eval(coeffs: FloatArray, t: FloatArray) -> FloatArray:
    """Evaluate Σ_k c_k T_k(t) for matrix coefficients c, shape (m, r, c), at t (n,)."""
    count = coeffs.shape[0]
    basis = np.empty((t.size, count))
    basis[:, 0] = 1.0
    if count > 1:
        basis[:, 1] = t
    for order in range(2, count):
        basis[:, order] = 2.0 * t * basis[:, order - 1] - basis[:, order - 2]
    flat = basis @ coeffs.reshape(count, -1)
    return flat.reshape((t.size, *coeffs.shape[1:]))


def propagate(
    state0: FloatArray,
    phis: FloatArray,
    offsets: FloatArray,
    step_index: NDArray[np.intp],
) -> FloatArray:
    """Apply ``z_{k+1} = Φ_{i_k} z_k + γ_{i_k}`` for every step k, vectorised.

    Parameters
    ----------
    state0 : numpy.ndarray
        Initial state z₀ = [q [m], q̇ [m/s]], shape (2N,).
    phis : numpy.ndarray
        Distinct transition matrices Φ [mixed units], shape (u, 2N, 2N).
    offsets : numpy.ndarray
        Matching offsets γ [m, m/s], shape (u, 2N).
    step_index : numpy.ndarray
        Index into `phis` of each step i_k, shape (n,).

    Returns
    -------
    numpy.ndarray
        States z₀ ... z_n, shape (n + 1, 2N).

    Notes
    -----
    Runs of at least `_MIN_CONSTANT_RUN` steps with the same map (a hold) use
    `_constant_run`; the rest uses `_mixed_steps`. Either way every operation is a product
    of the exact per-step maps, so the result equals step-by-step application up to rounding.
    """
    states = np.empty((step_index.size + 1, state0.size))
    states[0] = state0
    for begin, end, constant in _segments(step_index):
        if constant:
            index = int(step_index[begin])
            run = _constant_run(states[begin], phis[index], offsets[index], end - begin)
        else:
            run = _mixed_steps(states[begin], phis, offsets, step_index[begin:end])
        states[begin + 1 : end + 1] = run
    return states


def _segments(step_index: NDArray[np.intp]) -> list[tuple[int, int, bool]]:
    """Split steps into (begin, end, is_constant_run) segments covering 0..n in order."""
    steps = step_index.size
    changes = np.flatnonzero(np.diff(step_index)) + 1
    run_begins = np.concatenate([[0], changes]).tolist()
    run_ends = np.concatenate([changes, [steps]]).tolist()
    segments: list[tuple[int, int, bool]] = []
    cursor = 0
    for begin, end in zip(run_begins, run_ends, strict=True):
        if end - begin >= _MIN_CONSTANT_RUN:
            if cursor < begin:
                segments.append((cursor, begin, False))
            segments.append((begin, end, True))
            cursor = end
    if cursor < steps:
        segments.append((cursor, steps, False))
    return segments


def _constant_run(
    state0: FloatArray, phi: FloatArray, offset: FloatArray, steps: int
) -> FloatArray:
    """Return z₁ ... z_r of ``z_{k+1} = Φ z_k + γ`` with one map, shape (r, 2N).

    The maps from a block start to the B states of its block, z ↦ Φ^i z + g_i, are the
    same for every block, so they are built once (B small products); the block starts follow
    in r / B steps and all states in one tensor product.
    """
    size = offset.size
    block = max(1, math.isqrt(steps))
    blocks = -(-steps // block)
    powers = np.empty((block, size, size))
    sums = np.empty((block, size))
    powers[0], sums[0] = phi, offset
    for position in range(1, block):
        powers[position] = phi @ powers[position - 1]
        sums[position] = phi @ sums[position - 1] + offset
    starts = np.empty((blocks, size))
    starts[0] = state0
    for index in range(blocks - 1):
        starts[index + 1] = powers[-1] @ starts[index] + sums[-1]
    result = np.einsum('pij,bj->bpi', powers, starts) + sums
    return np.asarray(result, dtype=float).reshape(blocks * block, size)[:steps]


def _mixed_steps(
    state0: FloatArray, phis: FloatArray, offsets: FloatArray, step_index: NDArray[np.intp]
) -> FloatArray:
    """Return z₁ ... z_n for per-step maps ``phis[step_index]``, shape (n, 2N).

    For small states a blocked scan (`_scan`) in chunks of `_CHUNK_STEPS`; for larger states a
    plain loop, which is then faster.
    """
    states = np.empty((step_index.size, state0.size))
    if state0.size > _SCAN_MAX_STATE_SIZE:
        state = state0
        for step, index in enumerate(step_index.tolist()):
            state = phis[index] @ state + offsets[index]
            states[step] = state
        return states
    state = state0
    for begin in range(0, step_index.size, _CHUNK_STEPS):
        chunk = step_index[begin : begin + _CHUNK_STEPS]
        states[begin : begin + chunk.size] = _scan(state, phis[chunk], offsets[chunk])
        state = states[begin + chunk.size - 1]
    return states


def _scan(state0: FloatArray, phis: FloatArray, offsets: FloatArray) -> FloatArray:
    """Return z₁ ... z_n of ``z_{k+1} = Φ_k z_k + γ_k`` (see `propagate`), shape (n, 2N)."""
    steps, size = offsets.shape
    block = max(1, math.isqrt(steps))
    blocks = -(-steps // block)
    padding = blocks * block - steps
    if padding:
        # Identity maps fill the last block; their outputs are dropped below.
        phis = np.concatenate([phis, np.broadcast_to(np.eye(size), (padding, size, size))])
        offsets = np.concatenate([offsets, np.zeros((padding, size))])
    phis = phis.reshape(blocks, block, size, size)
    offsets = offsets.reshape(blocks, block, size)
    running_phi = np.empty_like(phis)
    running_offset = np.empty_like(offsets)
    running_phi[:, 0] = phis[:, 0]
    running_offset[:, 0] = offsets[:, 0]
    for position in range(1, block):
        running_phi[:, position] = phis[:, position] @ running_phi[:, position - 1]
        running_offset[:, position] = (
            phis[:, position] @ running_offset[:, position - 1, :, None]
        )[..., 0] + offsets[:, position]
    starts = np.empty((blocks, size))
    starts[0] = state0
    for index in range(blocks - 1):
        starts[index + 1] = running_phi[index, -1] @ starts[index] + running_offset[index, -1]
    result = (running_phi @ starts[:, None, :, None])[..., 0] + running_offset
    return result.reshape(blocks * block, size)[:steps]

