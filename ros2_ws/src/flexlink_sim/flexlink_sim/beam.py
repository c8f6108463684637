"""Assumed-modes model of an axially translating flexible fork (Shin and Rhim 2015).

Conventions (used by the ROS messages too):

- x runs along the fork from the clamped base (x = 0) to the free tip (x = L).
- The base acceleration a [m/s²] is positive toward the tip. a > 0 compresses the fork
  (inertia of the outer part pushes back) and softens it; a < 0 puts it in tension and
  stiffens it. At ``a >= critical_accel_mps2`` the fork buckles under its distributed axial
  inertia load and the linear model is unstable.
- The lateral deflection v [m] is positive along gravity: the static sag is positive.
- Modal coordinates q [m] multiply mode shapes normalised to ``(1/L) ∫ φ² dx = 1`` with
  ``φₙ(L) = +2``, so the tip deflection is ``2 Σ qₙ``.

The gravity load is the only forcing of the lateral equation; the axial acceleration enters
only through the stiffness ``K(a) = K_E - a K_G`` (see `flexlink_sim.modal_matrices` for the
derivation and the deviations from the paper). A change of a therefore moves the equilibrium
``K(a)⁻¹ F_g`` and the fork oscillates about the new one (paper Fig. 6).
"""

import functools
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from flexlink_common.validation import Bounds, checked, finite_float
from numpy.typing import ArrayLike, NDArray

from flexlink_sim.beam_spec import BeamSpec, height_from_kappa_m
from flexlink_sim.errors import InvalidInputError, UnstableLinkError
from flexlink_sim.float_kernels import affine_kernel, readout_kernel
from flexlink_sim.modal_matrices import ModalMatrices, assemble_modal_matrices
from flexlink_sim.modes import cantilever_mode_shapes
from flexlink_sim.transition import Discretiser, Transition, propagate

__all__ = [
    'BeamModel',
    'BeamSpec',
    'ModalState',
    'SimulationResult',
    'height_from_kappa_m',
]

FloatArray = NDArray[np.float64]
#: A time step must be finite and > 0 [s].
_TIME_STEP_S = Bounds.of('s', above=0.0)
#: Largest state size 2N that `step` advances in plain floats rather than numpy (measured in
#: docs/design/simulation.md).
_FLOAT_PATH_MAX_STATE_SIZE = 12
_new_state = object.__new__
_INF = math.inf


def _frozen_vector(name: str, values: ArrayLike, size: int, unit: str) -> FloatArray:
    """Return `values` as a read-only finite float vector of length `size`.

    Raises
    ------
    InvalidInputError
        If the shape is not (size,) or a value is not finite.
    """
    vector = np.array(values, dtype=float)
    if vector.shape != (size,):
        msg = f'{name} must have shape ({size},) [{unit}], got shape {vector.shape}'
        raise InvalidInputError(msg)
    if not np.all(np.isfinite(vector)):
        msg = f'{name} must be finite [{unit}], got {vector!r}'
        raise InvalidInputError(msg)
    vector.flags.writeable = False
    return vector


@dataclass(frozen=True, eq=False)
class ModalState:
    """State of the fork and its base at one instant.

    Attributes
    ----------
    q_m : numpy.ndarray
        Modal coordinates q [m], shape (N,), read-only.
    qd_mps : numpy.ndarray
        Modal velocities q̇ [m/s], shape (N,), read-only.
    base_position_m : float
        Rigid base position along x in the ground frame [m].
    base_velocity_mps : float
        Rigid base velocity [m/s].

    Raises
    ------
    InvalidInputError
        If the vectors differ in length or hold non-finite values, or a base value is not
        finite.
    """

    q_m: FloatArray
    qd_mps: FloatArray
    base_position_m: float = 0.0
    base_velocity_mps: float = 0.0

    def __post_init__(self) -> None:
        size = np.asarray(self.q_m).size
        object.__setattr__(self, 'q_m', _frozen_vector('q_m', self.q_m, size, 'm'))
        object.__setattr__(self, 'qd_mps', _frozen_vector('qd_mps', self.qd_mps, size, 'm/s'))
        for name, unit in (('base_position_m', 'm'), ('base_velocity_mps', 'm/s')):
            value = finite_float(name, getattr(self, name), unit, InvalidInputError)
            object.__setattr__(self, name, value)
        # z = [q, q̇] as 2N floats, what `BeamModel.step` and `BeamModel.outputs` read
        object.__setattr__(self, '_floats', tuple(self.q_m.tolist() + self.qd_mps.tolist()))

    if TYPE_CHECKING:  # an attribute set by __post_init__, or by the model for its states

        @property
        def _floats(self) -> tuple[float, ...]:
            """The state z = [q, q̇] [m, m/s] as 2N floats."""

    @property
    def num_modes(self) -> int:
        """Number of modal coordinates N [-]."""
        return len(self._floats) // 2

    def _vector(self) -> FloatArray:
        """Return z = [q, q̇] [m, m/s], shape (2N,): kept by states the model computed."""
        vector = self.__dict__.get('_z')
        if vector is None:
            vector = np.concatenate([self.q_m, self.qd_mps])
            vector.flags.writeable = False
            object.__setattr__(self, '_z', vector)
        return vector

    @classmethod
    def _computed(
        cls,
        modal: FloatArray,
        base_position_m: float,
        base_velocity_mps: float,
    ) -> 'ModalState':
        """Wrap a state the model computed from a valid one, skipping re-validation.

        `step` runs at the node's rate; re-checking values that exact, finite transitions
        produced from a validated state would cost more than the step itself. The vector
        z = `modal` is kept, so the next step needs no concatenation.
        """
        state = object.__new__(cls)
        modal.flags.writeable = False
        size = modal.size // 2
        state.__dict__.update(q_m=modal[:size], qd_mps=modal[size:], _z=modal,
                              _floats=tuple(modal.tolist()),
                              base_position_m=base_position_m,
                              base_velocity_mps=base_velocity_mps)
        return state


def _read_only(values: tuple[float, ...]) -> FloatArray:
    vector = np.array(values, dtype=float)
    vector.flags.writeable = False
    return vector


class _SteppedState(ModalState):
    """A state `BeamModel.step` computed in plain floats (`_floats`, the base values).

    Its q_m and qd_mps arrays are built when first read: a loop of steps that reads states
    through `BeamModel.outputs` builds none.
    """

    if not TYPE_CHECKING:  # to mypy, q_m and qd_mps stay the fields of ModalState

        @functools.cached_property
        def q_m(self) -> FloatArray:
            floats = self._floats
            return _read_only(floats[: len(floats) // 2])

        @functools.cached_property
        def qd_mps(self) -> FloatArray:
            floats = self._floats
            return _read_only(floats[len(floats) // 2 :])


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """Trajectory from `BeamModel.simulate`; sample 0 is the initial state.

    Attributes
    ----------
    time_s : numpy.ndarray
        Sample times from the start [s], shape (n + 1,).
    accel_mps2 : numpy.ndarray
        Acceleration held over each step [m/s²], shape (n,).
    q_m, qd_mps : numpy.ndarray
        Modal coordinates [m] and velocities [m/s], shape (n + 1, N).
    base_position_m, base_velocity_mps : numpy.ndarray
        Rigid base position [m] and velocity [m/s], shape (n + 1,).
    tip_deflection_m, tip_velocity_mps : numpy.ndarray
        Tip deflection [m] (positive along gravity) and its rate [m/s], shape (n + 1,).
    """

    time_s: FloatArray
    accel_mps2: FloatArray
    q_m: FloatArray
    qd_mps: FloatArray
    base_position_m: FloatArray
    base_velocity_mps: FloatArray
    tip_deflection_m: FloatArray
    tip_velocity_mps: FloatArray

    def final_state(self) -> ModalState:
        """Return the state after the last step."""
        return ModalState(
            self.q_m[-1],
            self.qd_mps[-1],
            float(self.base_position_m[-1]),
            float(self.base_velocity_mps[-1]),
        )


class BeamModel:
    """Assumed-modes model ``M q̈ + C q̇ + (K_E - a K_G) q = F_g`` of one fork.

    Parameters
    ----------
    spec : BeamSpec
        Validated fork description (geometry, material, payload, modes, damping).

    Notes
    -----
    Construction assembles the matrices (Gauss-Legendre quadrature) and the critical
    acceleration; the instance is immutable afterwards, apart from its transition cache.
    """

    def __init__(self, spec: BeamSpec) -> None:
        # deferred: scipy.linalg costs ~0.5 s of start-up; a CLI's --help builds no model
        from scipy.linalg import eigh

        self._spec = spec
        self._num_modes = int(spec.num_modes)
        self._matrices = assemble_modal_matrices(spec)
        self._discretiser = Discretiser(self._matrices)
        self._state_size = 2 * self._num_modes
        self._tip_shape = tuple(self._matrices.tip_shape.tolist())
        # Small states step in plain floats (`affine_kernel`), larger ones through numpy.
        self._kernel = (affine_kernel(self._state_size, self._state_size)
                        if self._state_size <= _FLOAT_PATH_MAX_STATE_SIZE else None)
        self._readout = functools.partial(readout_kernel(self._num_modes), self._tip_shape)
        # The map `step` used last, for a held command: (a [m/s^2], dt [s], its rows,
        # a dt^2 / 2 [m], a dt [m/s]), and on the numpy path its Φ and γ arrays.
        self._held: tuple[float, float, tuple[float, ...], float, float] = (
            math.nan, math.nan, (), math.nan, math.nan)
        self._held_arrays: tuple[FloatArray, FloatArray] | None = None
        # Buckling: K_E v = a K_G v with K_G positive definite; the smallest a is critical.
        self._critical_accel_mps2 = float(
            eigh(
                self._matrices.elastic_stiffness_npm,
                self._matrices.geometric_stiffness_kgpm,
                eigvals_only=True,
            )[0]
        )

    # ----------------------------------------------------------------- description
    @property
    def spec(self) -> BeamSpec:
        """The fork description the model was built from."""
        return self._spec

    @property
    def num_modes(self) -> int:
        """Number of assumed modes N [-]."""
        return int(self._spec.num_modes)

    @property
    def matrices(self) -> ModalMatrices:
        """M [kg], K_E [N/m], K_G [kg/m], C [N·s/m], F_g [N] and φ(L) [-] (read-only)."""
        return self._matrices

    @property
    def total_moving_mass_kg(self) -> float:
        """Mass the base force accelerates: fork + payload + carriage [kg]."""
        return self._spec.total_moving_mass_kg

    def accel_from_force_mps2(self, base_force_n: float) -> float:
        """Convert a commanded base force U₀ into the base acceleration a = U₀ / m_total.

        Parameters
        ----------
        base_force_n : float
            Axial force on the base [N], positive toward the tip.

        Returns
        -------
        float
            Base acceleration [m/s²]. The paper's eq. (10) divides by the fork mass ρAL only;
            here payload and carriage move too.

        Raises
        ------
        InvalidInputError
            If the force is not finite.
        """
        force_n = finite_float('base_force_n', base_force_n, 'N', InvalidInputError)
        return force_n / self.total_moving_mass_kg

    # ----------------------------------------------------------------- stability
    @property
    def critical_accel_mps2(self) -> float:
        """Acceleration at which the first natural frequency reaches zero [m/s²], > 0.

        Buckling of the cantilever under its distributed axial inertia load q = ρA a; the
        exact value for the uniform fork is q_cr L³ / (EI) = 7.837 (Timoshenko and Gere,
        *Theory of Elastic Stability*, §2.13); the Ritz value approaches it from above.
        """
        return self._critical_accel_mps2

    def is_stable(self, accel_mps2: float) -> bool:
        """Return True if `accel_mps2` [m/s²] is finite and below the critical acceleration."""
        return math.isfinite(accel_mps2) and accel_mps2 < self._critical_accel_mps2

    def _require_stable(self, accel_mps2: float) -> float:
        """Return `accel_mps2` as a float, or raise if it is non-finite or not stable.

        Raises
        ------
        InvalidInputError
            If the value is not finite.
        UnstableLinkError
            If it is at or beyond the critical acceleration.
        """
        accel = finite_float('accel_mps2', accel_mps2, 'm/s^2', InvalidInputError)
        if not self.is_stable(accel):
            self._raise_unstable(accel)
        return accel

    def _raise_unstable(self, accel_mps2: float) -> None:
        """Raise UnstableLinkError for `accel_mps2` [m/s²].

        Raises
        ------
        UnstableLinkError
            Always.
        """
        msg = (
            f'accel_mps2 = {accel_mps2!r} is at or beyond the critical acceleration '
            f'{self._critical_accel_mps2:.6g} m/s^2: the fork buckles and the linear '
            'model is unstable'
        )
        raise UnstableLinkError(msg)

    def stiffness_npm(self, accel_mps2: float) -> FloatArray:
        """Return K(a) = K_E - a K_G [N/m], shape (N, N), for a finite `accel_mps2` [m/s²].

        Raises
        ------
        InvalidInputError
            If the acceleration is not finite.
        """
        accel = finite_float('accel_mps2', accel_mps2, 'm/s^2', InvalidInputError)
        matrices = self._matrices
        return matrices.elastic_stiffness_npm - accel * matrices.geometric_stiffness_kgpm

    # ----------------------------------------------------------------- frequencies
    def natural_frequencies_rad_s(self, accel_mps2: float = 0.0) -> FloatArray:
        """Return the undamped natural frequencies ωₙ(a) [rad/s] at constant acceleration.

        Generalised eigenvalues of (K(a), M); the paper's eqs. (29)/(31) keep only the
        diagonal Rayleigh quotient of each mode, which this refines by the full coupling.

        Parameters
        ----------
        accel_mps2 : float, optional
            Base acceleration a [m/s²]; default 0.0 (the base frequencies ωₙ,b, eq. 28).

        Returns
        -------
        numpy.ndarray
            ωₙ [rad/s], shape (N,), ascending, > 0.

        Raises
        ------
        InvalidInputError
            If the acceleration is not finite.
        UnstableLinkError
            If it is at or beyond `critical_accel_mps2`.
        """
        from scipy.linalg import eigh  # deferred, as in __init__

        accel = self._require_stable(accel_mps2)
        omega_sq = np.asarray(
            eigh(self.stiffness_npm(accel), self._matrices.mass_kg, eigvals_only=True),
            dtype=float,
        )
        if omega_sq[0] <= 0.0:
            # Within rounding of the critical value: refuse rather than return sqrt(<0).
            self._raise_unstable(accel)
        return np.asarray(np.sqrt(omega_sq), dtype=float)

    def natural_frequencies_hz(self, accel_mps2: float = 0.0) -> FloatArray:
        """Return ωₙ(a) / 2π [Hz], shape (N,); see `natural_frequencies_rad_s`.

        Raises
        ------
        InvalidInputError
            If the acceleration is not finite.
        UnstableLinkError
            If it is at or beyond `critical_accel_mps2`.
        """
        omega_rad_s = self.natural_frequencies_rad_s(accel_mps2)
        return np.asarray(omega_rad_s / (2.0 * math.pi), dtype=float)

    @property
    def base_frequencies_hz(self) -> FloatArray:
        """Natural frequencies at a = 0, ωₙ,b / 2π [Hz], shape (N,)."""
        return self._matrices.base_omega_rad_s / (2.0 * math.pi)

    # ----------------------------------------------------------------- statics
    def static_deflection_modal_m(self, accel_mps2: float = 0.0) -> FloatArray:
        """Return the equilibrium modal coordinates q = K(a)⁻¹ F_g [m] under gravity.

        Parameters
        ----------
        accel_mps2 : float, optional
            Constant base acceleration a [m/s²]; default 0.0.

        Returns
        -------
        numpy.ndarray
            q [m], shape (N,); grows with a > 0 (paper Fig. 6: larger steady deflection).

        Raises
        ------
        InvalidInputError
            If the acceleration is not finite.
        UnstableLinkError
            If it is at or beyond `critical_accel_mps2` (no equilibrium exists).
        """
        from scipy.linalg import solve  # deferred, as in __init__

        accel = self._require_stable(accel_mps2)
        return np.asarray(
            solve(self.stiffness_npm(accel), self._matrices.gravity_load_n, assume_a='pos'),
            dtype=float,
        )

    def static_tip_deflection_m(self, accel_mps2: float = 0.0) -> float:
        """Return the equilibrium tip deflection [m] (positive along gravity) at a [m/s²].

        Raises
        ------
        InvalidInputError
            If the acceleration is not finite.
        UnstableLinkError
            If it is at or beyond `critical_accel_mps2`.
        """
        return self.tip_deflection_m(self.static_deflection_modal_m(accel_mps2))

    def static_state(self, accel_mps2: float = 0.0) -> ModalState:
        """Return the state at rest in equilibrium at constant acceleration a [m/s²].

        The base is at position 0 m with velocity 0 m/s; at a = 0 this is the static sag,
        the natural initial state of a simulation.

        Raises
        ------
        InvalidInputError
            If the acceleration is not finite.
        UnstableLinkError
            If it is at or beyond `critical_accel_mps2`.
        """
        q_m = self.static_deflection_modal_m(accel_mps2)
        return ModalState(q_m, np.zeros_like(q_m))

    # ----------------------------------------------------------------- outputs
    def tip_deflection_m(self, q_m: ArrayLike) -> float:
        """Return the tip deflection v(L) = φ(L)·q [m] for modal coordinates q [m], (N,)."""
        return float(self._matrices.tip_shape @ np.asarray(q_m, dtype=float))

    def tip_velocity_mps(self, qd_mps: ArrayLike) -> float:
        """Return the tip lateral velocity φ(L)·q̇ [m/s] for modal velocities q̇ [m/s], (N,)."""
        return float(self._matrices.tip_shape @ np.asarray(qd_mps, dtype=float))

    def deflection_m(self, q_m: ArrayLike, x_m: ArrayLike) -> FloatArray:
        """Return the deflection v(x) [m] along the fork for modal coordinates q [m], (N,).

        Parameters
        ----------
        q_m : array_like
            Modal coordinates [m], shape (N,).
        x_m : array_like
            Positions from the base [m], shape (P,), 0 <= x <= L.

        Returns
        -------
        numpy.ndarray
            v(x) [m], shape (P,), positive along gravity.

        Raises
        ------
        InvalidInputError
            If `q_m` does not have shape (N,) or is not finite.
        """
        q = _frozen_vector('q_m', q_m, self.num_modes, 'm')
        shapes = cantilever_mode_shapes(x_m, float(self._spec.length_m), self.num_modes)
        return np.asarray(shapes @ q, dtype=float)

    # ----------------------------------------------------------------- time stepping
    def _check_state(self, state: ModalState) -> None:
        """Raise InvalidInputError if `state` does not have N modal coordinates."""
        if state.num_modes != self.num_modes:
            msg = f'state must have {self.num_modes} modal coordinates, got {state.num_modes}'
            raise InvalidInputError(msg)

    def step(self, state: ModalState, accel_mps2: float, dt_s: float) -> ModalState:
        """Advance `state` by `dt_s` with the base acceleration held at `accel_mps2`.

        Exact for a piecewise-constant acceleration (the matrix exponential of the augmented
        LTI system, cached per (a, dt), from an interpolant verified to the rounding of the
        exponential itself, see `flexlink_sim.transition`); the base integrates exactly,
        x += v dt + a dt²/2 and v += a dt (the paper's eq. (11) drops the 1/2). States of up
        to 6 modes step in plain floats (`flexlink_sim.float_kernels`); read them with
        `outputs` to build no arrays.

        Parameters
        ----------
        state : ModalState
            State at the start of the step.
        accel_mps2 : float
            Base acceleration over the step [m/s²], below `critical_accel_mps2`.
        dt_s : float
            Step length [s], > 0.

        Returns
        -------
        ModalState
            State at the end of the step.

        Raises
        ------
        InvalidInputError
            If `dt_s` is not finite and > 0, the acceleration is not finite, or the state
            has the wrong number of modes.
        UnstableLinkError
            If the acceleration is at or beyond `critical_accel_mps2`.
        """
        accel, dt, rows, half_a_dt2_m, a_dt_mps = self._held
        # A held command (plain floats equal to the last ones, which were checked) needs no
        # check; anything else goes through `_hold`, which raises with the reason.
        if (type(accel_mps2) is not float or type(dt_s) is not float
                or accel_mps2 != accel or dt_s != dt):
            accel, dt, rows, half_a_dt2_m, a_dt_mps = self._hold(accel_mps2, dt_s)
        velocity_mps = state.base_velocity_mps
        kernel = self._kernel
        if kernel is None:
            return self._step_arrays(state, dt, half_a_dt2_m, a_dt_mps)
        try:
            floats = kernel(rows, state._floats)
        except ValueError:  # unpacking a state of another size
            self._check_state(state)
            raise
        # a computed state: floats only, no re-validation (`ModalState._computed`)
        after = _new_state(_SteppedState)
        values = after.__dict__
        values['_floats'] = floats
        values['base_position_m'] = state.base_position_m + velocity_mps * dt + half_a_dt2_m
        values['base_velocity_mps'] = velocity_mps + a_dt_mps
        return after

    def _hold(
        self, accel_mps2: float, dt_s: float
    ) -> tuple[float, float, tuple[float, ...], float, float]:
        """Check (a [m/s²], dt [s]) and make its map the held one; return what `step` keeps.

        Raises
        ------
        InvalidInputError
            If `dt_s` is not finite and > 0 or the acceleration is not finite.
        UnstableLinkError
            If the acceleration is at or beyond `critical_accel_mps2`.
        """
        if not (
            type(accel_mps2) is float
            and type(dt_s) is float
            and -_INF < accel_mps2 < self._critical_accel_mps2
            and 0.0 < dt_s < _INF
        ):
            accel_mps2 = self._require_stable(accel_mps2)
            dt_s = checked('dt_s', dt_s, _TIME_STEP_S, InvalidInputError)
        rows = self._discretiser.rows(accel_mps2, dt_s)
        if self._kernel is None:
            self._held_arrays = Transition(rows, self._state_size).arrays()
        # as the base integrates: x += v dt + a dt^2 / 2, v += a dt
        held = (accel_mps2, dt_s, rows, 0.5 * accel_mps2 * dt_s * dt_s, accel_mps2 * dt_s)
        self._held = held
        return held

    def _step_arrays(
        self, state: ModalState, dt_s: float, half_a_dt2_m: float, a_dt_mps: float
    ) -> ModalState:
        """Return `step` of `state` for the held map, through numpy (more than 6 modes)."""
        if state.num_modes != self._num_modes:
            self._check_state(state)
        phi, gamma = self._held_arrays  # type: ignore[misc]  # set with the held map
        modal = phi @ state._vector()
        modal += gamma
        velocity_mps = state.base_velocity_mps
        return ModalState._computed(modal, state.base_position_m + velocity_mps * dt_s
                                    + half_a_dt2_m, velocity_mps + a_dt_mps)

    def outputs(self, state: ModalState) -> tuple[list[float], list[float], float, float]:
        """Return q [m], q̇ [m/s], the tip deflection [m] and its rate [m/s] as plain floats.

        What a node publishes per step: for a state `step` computed on its float path no
        array is built. The tip values are φ(L)·q and φ(L)·q̇ (as `tip_deflection_m` and
        `tip_velocity_mps`, summed left to right here: the two differ by rounding only).

        Raises
        ------
        InvalidInputError
            If the state has the wrong number of modes.
        """
        try:
            return self._readout(state._floats)
        except ValueError:  # unpacking a state of another size
            self._check_state(state)
            raise

    def state_derivative(self, state_vector: ArrayLike, accel_mps2: float) -> FloatArray:
        """Return the time derivative of z = [q, q̇] at constant acceleration, for ODE solvers.

        ``ż = [q̇, M⁻¹ (F_g - C q̇ - K(a) q)]``: the same equations `step` solves exactly, for
        reference integrations (e.g. `scipy.integrate.solve_ivp` in the benchmark).

        Parameters
        ----------
        state_vector : array_like
            z = [q [m], q̇ [m/s]], shape (2N,).
        accel_mps2 : float
            Base acceleration [m/s²] (finite).

        Returns
        -------
        numpy.ndarray
            ż = [q̇ [m/s], q̈ [m/s²]], shape (2N,).

        Raises
        ------
        InvalidInputError
            If the state has the wrong shape or the acceleration is not finite.
        """
        # Light checks only: ODE solvers call this thousands of times with their own values.
        vector = np.asarray(state_vector, dtype=float)
        if vector.shape != (2 * self.num_modes,):
            msg = f'state_vector must have shape ({2 * self.num_modes},), got {vector.shape}'
            raise InvalidInputError(msg)
        if not math.isfinite(accel_mps2):
            msg = f'accel_mps2 must be finite [m/s^2], got {accel_mps2!r}'
            raise InvalidInputError(msg)
        return self._discretiser.derivative(vector, float(accel_mps2))

    def simulate(
        self, accels_mps2: ArrayLike, dt_s: float, state0: ModalState | None = None
    ) -> SimulationResult:
        """Simulate a piecewise-constant acceleration profile, one value per step.

        Equivalent to calling `step` for each sample (same exact transitions), but
        vectorised: one transition per distinct acceleration (or an interpolant verified to
        1e-12, see `flexlink_sim.transition`) and a blocked scan instead of a Python loop.

        Parameters
        ----------
        accels_mps2 : array_like
            Base acceleration over each step [m/s²], shape (n,), all below
            `critical_accel_mps2`.
        dt_s : float
            Step length [s], > 0.
        state0 : ModalState, optional
            Initial state; default `static_state(0.0)` (fork sagging at rest, base at 0 m).

        Returns
        -------
        SimulationResult
            n + 1 samples, starting with `state0`.

        Raises
        ------
        InvalidInputError
            If the profile is not one-dimensional or not finite, `dt_s` is not finite and
            > 0, or `state0` has the wrong number of modes.
        UnstableLinkError
            If any acceleration is at or beyond `critical_accel_mps2` (nothing is simulated).
        """
        accels = np.asarray(accels_mps2, dtype=float)
        if accels.ndim != 1 or not np.all(np.isfinite(accels)):
            msg = f'accels_mps2 must be a finite 1-D array [m/s^2], got shape {accels.shape}'
            raise InvalidInputError(msg)
        dt = checked('dt_s', dt_s, _TIME_STEP_S, InvalidInputError)
        if accels.size:
            self._require_stable(float(accels.max()))
        state = self.static_state(0.0) if state0 is None else state0
        self._check_state(state)
        distinct, step_index = np.unique(accels, return_inverse=True)
        phis, offsets = self._discretiser.transitions(distinct, dt)
        modal = propagate(
            np.concatenate([state.q_m, state.qd_mps]), phis, offsets, step_index.ravel()
        )
        size = self.num_modes
        velocity_mps = state.base_velocity_mps + dt * np.concatenate([[0.0], np.cumsum(accels)])
        increments_m = velocity_mps[:-1] * dt + 0.5 * accels * dt * dt
        position_m = state.base_position_m + np.concatenate([[0.0], np.cumsum(increments_m)])
        tip_shape = self._matrices.tip_shape
        return SimulationResult(
            time_s=dt * np.arange(accels.size + 1, dtype=float),
            accel_mps2=accels,
            q_m=modal[:, :size],
            qd_mps=modal[:, size:],
            base_position_m=position_m,
            base_velocity_mps=velocity_mps,
            tip_deflection_m=modal[:, :size] @ tip_shape,
            tip_velocity_mps=modal[:, size:] @ tip_shape,
        )
