"""Modal identification from a free decay: frequency, damping, drift and their errors (pure).

The free vibration after the shaped command has settled is a sum of damped sinusoids about a
constant (the quasi-static deflection). Near 1 Hz a record holds only a few periods, too few
for the frequency resolution of a PSD peak (Klipper's method resolves 1/T, i.e. 10 % at 1 Hz
over 10 s), so the model is fitted in the time domain:

1. Checks of the segment (`check_segment`): no gap and at most `MAX_MISSING_FRACTION` of the
   samples missing (the fit uses the stamps, but a hole hides what happened in it), not
   clipped (`CLIP_FRACTION` of the samples at the same extreme), not constant.
2. Matrix pencil (Hua & Sarkar 1990, IEEE Trans. ASSP 38(5) 814-824; Sarkar & Pereira 1995,
   IEEE Antennas Propag. Mag. 37(1) 48-55) on a block-averaged copy of the record gives the
   poles z_i = exp(s_i Δt). Block averaging is an FIR filter followed by decimation, so it
   keeps the poles (only their complex amplitudes change) and lowers the noise. Seeds closer
   than the Rayleigh resolution 1/T of a stronger one are skipped: the record cannot tell
   them apart from one component whose frequency moves.
3. Nonlinear least squares (``scipy.optimize.least_squares``, Levenberg-Marquardt) of

       y(τ) = c + Σ_i exp(-2π ζ_i u_i(τ)) (a_i cos θ_i(τ) + b_i sin θ_i(τ)),
       u_i(τ) = f_i τ + β_i (τ²/2 - τ_c,i τ),   θ_i = 2π √(1-ζ_i²) u_i,

   τ = t - t_0: the instantaneous natural frequency f_i + β_i (τ - τ_c,i) is f_i at the
   centroid τ_c,i of the mode's energy over the record (`information_centre_s`: T / 2
   undamped, earlier for a fast decay), where the estimate of f_i does not correlate with that
   of the drift β_i [Hz/s]; β_i = 0 is the classical constant-frequency mode.
4. Model order (`identify_modes`): a component that is not a mode is dropped and the fit
   redone, weakest first, until every component left passes: damping ratio in
   [0, `MAX_IDENTIFIED_DAMPING`), at least `MIN_PERIODS` periods in the record, below the
   Nyquist frequency, an amplitude at least `MIN_RELATIVE_AMPLITUDE` of the strongest and
   `MIN_AMPLITUDE_SNR` standard errors, and no stronger component within 1/T. A spurious
   component (zero amplitude: its frequency and damping do not enter the model) makes JᵀJ
   singular, so the covariance is the pseudo-inverse's: that component's amplitude error
   stays finite and the test drops it, where an inverse would make every error infinite.
5. Drift: every mode is fitted once more with β free, and reports the range from
   f - β τ_c to f + β (T - τ_c) its frequency went through, f inside it, so no value outside
   the range is reported; the ends' standard error is hypot(σ_f, σ_β max(τ_c, T - τ_c))
   (`IdentifiedMode.range_std_hz`). The drift
   "counts" (`IdentifiedMode.drifts`, the reports' wording) if β T exceeds `DRIFT_SIGMAS`
   standard errors and `DRIFT_MIN_FRACTION` of f. β is never set to 0 for a drift that does
   not count: one between 2 and 4 standard errors would then lie outside the reported range
   widened by 2 of its errors.

Standard errors are those of the Gauss-Newton covariance σ² (JᵀJ)⁺ at the solution, σ² the
residual variance: they assume white noise and a right model (the bench script checks them,
``scripts/flexlink bench-identification``). For white Gaussian noise the least squares over
every sample is the maximum-likelihood estimate, and that covariance is the Cramér-Rao bound
(`cramer_rao_std`) at the estimate.
"""

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from flexlink_tools.errors import AnalysisError
from flexlink_tools.metrics import checked_series

FloatArray = npt.NDArray[np.float64]
ComplexArray = npt.NDArray[np.complex128]
BoolArray = npt.NDArray[np.bool_]

#: The pencil runs on at most this many block averages: the SVD costs O(n^3), and a few
#: hundred samples over a handful of periods fix the poles far better than the NLS needs.
PENCIL_MAX_SAMPLES = 600
#: Extra pencil poles beyond the model's, to absorb noise (Sarkar & Pereira 1995, sec. IV).
PENCIL_EXTRA_POLES = 4
#: Modes with damping ratios at or above this are noise poles, not vibration [-].
MAX_IDENTIFIED_DAMPING = 0.5
#: A mode needs at least this many periods in the record to count as identified [-].
MIN_PERIODS = 2.0
#: ...an amplitude at least this many standard errors above zero [-]...
MIN_AMPLITUDE_SNR = 5.0
#: ...and at least this fraction of the strongest component's (below: rounding, not a mode) [-].
MIN_RELATIVE_AMPLITUDE = 1e-6
#: Fewest samples the identification accepts [-].
MIN_SAMPLES = 20
#: A drift counts when it exceeds this many standard errors [-] (about 6e-5 false alarms
#: per mode for a Gaussian estimate)...
DRIFT_SIGMAS = 4.0
#: ...and moves the frequency by at least this fraction over the record [-]: below it the
#: constant-frequency fit is within the identification's own accuracy goal (0.05 %).
DRIFT_MIN_FRACTION = 5e-4
#: A step between stamps longer than this many median periods means missing samples [-].
GAP_PERIODS = 1.5
#: The longest hole the identification accepts, in sample periods [-].
MAX_GAP_SAMPLES = 5
#: The largest fraction of missing samples the identification accepts [-].
MAX_MISSING_FRACTION = 0.01
#: Samples at exactly the same extreme (within 1e-9 of the peak-to-peak) beyond this fraction
#: mean a clipped (saturated) signal [-].
CLIP_FRACTION = 0.01
#: Termination tolerances of the least squares [-]: the final fit takes a noise-free record to
#: rounding level; the fits that only decide the model order stop earlier (a degenerate
#: component makes Levenberg-Marquardt crawl along its flat directions).
_LSQ_TOL = 1e-15
_ORDER_LSQ_TOL = 1e-8
#: Largest exponent of the envelope evaluated [-]: exp(700) is near float64's limit.
_MAX_EXPONENT = 700.0
#: Parameters per mode: f [Hz], ζ [-], a, b [signal units], β [Hz/s].
_PER_MODE = 5


@dataclass(frozen=True)
class IdentifiedMode:
    """One mode identified from a free decay.

    Attributes
    ----------
    frequency_hz : float
        Undamped natural frequency ω / 2π [Hz]; with a drift, at the middle of the record.
    damping_ratio : float
        Damping ratio ζ [-].
    amplitude_m : float
        Amplitude of the mode at the start of the fitted segment [m].
    frequency_std_hz : float
        Standard error of `frequency_hz` from the fit's Jacobian [Hz].
    damping_std : float
        Standard error of `damping_ratio` [-].
    drift_hz_per_s : float
        Rate β at which the frequency moved during the record [Hz/s] (the estimate, whether or
        not the drift counts).
    drift_std_hz_per_s : float
        Standard error of `drift_hz_per_s` [Hz/s] (0 for a noise-free record).
    span_s : float
        Length of the record the mode was identified on [s].
    drift_counted : bool
        True if the drift is significant (module docstring, step 5).
    centre_s : float or None
        Time from the record's start at which `frequency_hz` holds [s]
        (`information_centre_s`); None: the middle of the record.
    """

    frequency_hz: float
    damping_ratio: float
    amplitude_m: float
    frequency_std_hz: float
    damping_std: float
    drift_hz_per_s: float = 0.0
    drift_std_hz_per_s: float = 0.0
    span_s: float = 0.0
    drift_counted: bool = False
    centre_s: float | None = None

    def _ends_hz(self) -> tuple[float, float]:
        """Return the frequency at the record's start and end [Hz]."""
        centre_s = 0.5 * self.span_s if self.centre_s is None else self.centre_s
        return (self.frequency_hz - self.drift_hz_per_s * centre_s,
                self.frequency_hz + self.drift_hz_per_s * (self.span_s - centre_s))

    @property
    def drifts(self) -> bool:
        """Return True if the frequency moved measurably during the record."""
        return self.drift_counted

    @property
    def range_std_hz(self) -> float:
        """Return the standard error of the ends of the frequency range [Hz].

        hypot(σ_f, σ_β d) for the farther end, d from the centre: the centre's error and that
        of the drift over d, whose estimates do not correlate (module docstring).
        """
        centre_s = 0.5 * self.span_s if self.centre_s is None else self.centre_s
        reach_s = max(centre_s, self.span_s - centre_s)
        return math.hypot(self.frequency_std_hz, self.drift_std_hz_per_s * reach_s)

    @property
    def frequency_low_hz(self) -> float:
        """Return the lowest frequency of the mode during the record [Hz]."""
        return min(self._ends_hz())

    @property
    def frequency_high_hz(self) -> float:
        """Return the highest frequency of the mode during the record [Hz]."""
        return max(self._ends_hz())


@dataclass(frozen=True)
class ModalFit:
    """A fit of damped sinusoids plus a constant to a free decay.

    Attributes
    ----------
    modes : tuple of IdentifiedMode
        Identified modes, ascending in frequency, at least one.
    offset_m : float
        The constant c: the quasi-static deflection the decay settles to [m].
    rms_error_m : float
        Root-mean-square misfit [m] (the sensor noise, for a good fit).
    start_s, end_s : float
        The fitted segment [s].
    notes : tuple of str
        What the model order dropped and why, in words.
    """

    modes: tuple[IdentifiedMode, ...]
    offset_m: float
    rms_error_m: float
    start_s: float
    end_s: float
    notes: tuple[str, ...] = ()


def matrix_pencil_poles(samples: npt.ArrayLike, n_poles: int) -> ComplexArray:
    """Return the `n_poles` discrete poles z_i of a sum of exponentials y_k = Σ c_i z_i^k.

    Matrix pencil method (Hua & Sarkar 1990; Sarkar & Pereira 1995, eqs. 12-19): the Hankel
    matrix Y of the samples, pencil parameter L = n / 3, is truncated to its `n_poles`
    dominant right singular vectors V'; the poles are the eigenvalues of V2' pinv(V1'), with
    V1', V2' its first and last L columns.

    Parameters
    ----------
    samples : array_like, shape (n,)
        Uniformly spaced samples [any unit], n >= 3 `n_poles`.
    n_poles : int
        Model order M >= 1 (2 per real damped sinusoid, 1 per constant).

    Returns
    -------
    ndarray of complex, shape (n_poles,)
        Poles z_i [-]; s_i = ln(z_i) / Δt [1/s] for a sample period Δt.

    Raises
    ------
    AnalysisError
        If there are fewer than 3 `n_poles` samples.
    """
    y = np.asarray(samples, dtype=np.float64).reshape(-1)
    if n_poles < 1 or y.size < 3 * n_poles:
        msg = f'matrix pencil: needs at least {3 * n_poles} samples, got {y.size}'
        raise AnalysisError(msg)
    pencil = y.size // 3
    rows = y.size - pencil
    hankel = y[np.arange(rows)[:, None] + np.arange(pencil + 1)[None, :]]
    from scipy.linalg import svd  # deferred, as in _seed_modes

    _, _, vt = svd(hankel, full_matrices=False)
    basis = vt[:n_poles]
    poles: ComplexArray = np.linalg.eigvals(basis[:, 1:] @ np.linalg.pinv(basis[:, :-1]))
    return poles


# --------------------------------------------------------------------------- segment checks


def check_segment(time_s: FloatArray, values: FloatArray, name: str = 'free vibration',
                  unit: str = 'm') -> None:
    """Raise if a segment's samples cannot be trusted for an identification.

    Parameters
    ----------
    time_s, values : ndarray, shape (n,)
        Finite samples with strictly ascending times [s] and values [any unit].
    name, unit : str, optional
        What the segment is and the unit of its values, for the message.

    Raises
    ------
    AnalysisError
        One line naming what is wrong: a gap longer than `MAX_GAP_SAMPLES` sample periods,
        more than `MAX_MISSING_FRACTION` of the samples missing (dropped messages), a signal
        clipped at an extreme (more than `CLIP_FRACTION` of the samples, at least 3, at
        exactly its maximum or minimum), or a constant signal.
    """
    steps = np.diff(time_s)
    period_s = float(np.median(steps))
    ratio = steps / period_s
    holes = ratio > GAP_PERIODS
    if holes.any():
        missing = int(np.sum(np.rint(ratio[holes]) - 1.0))
        widest = int(np.argmax(steps))
        expected = time_s.size + missing
        if ratio[widest] > MAX_GAP_SAMPLES + 1:
            msg = (f'{name}: a gap of {steps[widest]:.3g} s without samples at t = '
                   f'{time_s[widest]:.6g} s ({ratio[widest]:.0f} sample periods of '
                   f'{period_s:.3g} s); the identification needs an unbroken record')
            raise AnalysisError(msg)
        if missing > MAX_MISSING_FRACTION * expected:
            msg = (f'{name}: {missing} of {expected} samples missing '
                   f'({100.0 * missing / expected:.2g} % dropped messages, more than '
                   f'{100.0 * MAX_MISSING_FRACTION:g} %)')
            raise AnalysisError(msg)
    span = float(np.ptp(values))
    if span == 0.0:
        msg = (f'{name}: the signal is constant ({values[0]:.6g} {unit}): no free vibration '
               'to identify')
        raise AnalysisError(msg)
    least = max(3, math.ceil(CLIP_FRACTION * values.size))
    for extreme, word in ((float(np.max(values)), 'maximum'), (float(np.min(values)), 'minimum')):
        at = int(np.sum(np.abs(values - extreme) <= 1e-9 * span))
        if at >= least:
            msg = (f'{name}: the signal is clipped: {at} of {values.size} samples sit at its '
                   f'{word} {extreme:.6g} {unit} (a saturated sensor or range limit)')
            raise AnalysisError(msg)


# --------------------------------------------------------------------------- model


def information_centre_s(frequency_hz: float, damping_ratio: float, span_s: float) -> float:
    """Return the centroid of a decaying mode's energy over a record [s].

    τ_c = ∫ τ w / ∫ w over [0, T] with w = exp(-2 λ τ), λ = 2π ζ f: T / 2 without damping,
    earlier the faster the mode decays. The frequency is estimated best there (its estimate
    does not correlate with the drift's), so the model's frequency is taken at τ_c.
    """
    x = 4.0 * math.pi * max(damping_ratio, 0.0) * frequency_hz * span_s
    if x < 1e-6:
        return 0.5 * span_s
    return span_s * (1.0 / x - 1.0 / math.expm1(min(x, 700.0)))


def _centres(params: FloatArray, span_s: float) -> FloatArray:
    """Return each mode's `information_centre_s` for the (f, ζ) in `params` [s]."""
    return np.array([information_centre_s(f_hz, zeta, span_s)
                     for f_hz, zeta, _, _, _ in params[1:].reshape(-1, _PER_MODE)])


def _model(params: FloatArray, tau_s: FloatArray, centres_s: FloatArray) -> FloatArray:
    """Evaluate the model of the module docstring; params [c, (f, ζ, a, b, β)...]."""
    out = np.full(tau_s.shape, params[0])
    for (f_hz, zeta, a, b, beta), centre_s in zip(params[1:].reshape(-1, _PER_MODE), centres_s,
                                                  strict=True):
        chirp = 0.5 * tau_s * tau_s - centre_s * tau_s
        cycles = f_hz * tau_s + beta * chirp
        theta = 2.0 * math.pi * math.sqrt(max(1.0 - zeta * zeta, 0.0)) * cycles
        # capped exponent: a trial step with a large negative ζ stays finite (and is rejected)
        decay = np.exp(np.minimum(-2.0 * math.pi * zeta * cycles, _MAX_EXPONENT))
        out += decay * (a * np.cos(theta) + b * np.sin(theta))
    return out


def _jacobian(params: FloatArray, tau_s: FloatArray, centres_s: FloatArray,
              free: BoolArray) -> FloatArray:
    """Return the model's Jacobian in its free parameters by central differences, (n, p)."""
    columns = []
    for j in np.flatnonzero(free):
        step = 1e-6 * max(abs(params[j]), 1e-3)
        up, down = params.copy(), params.copy()
        up[j] += step
        down[j] -= step
        columns.append((_model(up, tau_s, centres_s) - _model(down, tau_s, centres_s))
                       / (2.0 * step))
    return np.column_stack(columns)


def cramer_rao_std(tau_s: npt.ArrayLike, frequency_hz: float, damping_ratio: float,
                   amplitude: float, phase_rad: float, noise_std: float) -> tuple[float, float]:
    """Return the Cramér-Rao lower bounds on the standard errors of f [Hz] and ζ [-].

    For one damped sinusoid plus a constant, y(τ) = c + A exp(-2π ζ f τ) cos(2π √(1-ζ²) f τ
    + φ), sampled at the known times `tau_s` in white Gaussian noise of standard deviation
    `noise_std` (same unit as `amplitude`), the Fisher information of the parameters
    θ = (c, f, ζ, a, b), a = A cos φ, b = -A sin φ, is I(θ) = JᵀJ / σ², J the model's
    Jacobian at the truth (Kay 1993, Fundamentals of Statistical Signal Processing vol. 1:
    Estimation Theory, ch. 3, the vector-parameter bound for a signal in white Gaussian
    noise; the closed form for the damped sinusoid without offset is Yao & Pandit 1995, IEEE
    Trans. Signal Process. 43(4) 878-885). No unbiased estimator of f or ζ has a smaller
    standard deviation than √[I⁻¹]_ff, √[I⁻¹]_ζζ; the offset and phase are unknown (nuisance
    parameters), as in the fit. The Jacobian is `_model`'s, so the bound is for exactly the
    model fitted (β = 0). The values do not depend on c.

    Returns
    -------
    tuple of float
        (σ_f [Hz], σ_ζ [-]) of an efficient estimator; 0 for a noise-free record.
    """
    tau = np.asarray(tau_s, dtype=np.float64).reshape(-1)
    params = np.array([0.0, frequency_hz, damping_ratio, amplitude * math.cos(phase_rad),
                       -amplitude * math.sin(phase_rad), 0.0])
    free = np.array([True] * _PER_MODE + [False])
    jac = _jacobian(params, tau, np.array([0.5 * float(tau[-1])]), free)
    covariance = np.linalg.inv(jac.T @ jac) * noise_std * noise_std
    return float(math.sqrt(covariance[1, 1])), float(math.sqrt(covariance[2, 2]))


def _uniform(time_s: FloatArray, values: FloatArray) -> tuple[FloatArray, float]:
    """Return `values` on a uniform grid over the record and its period [s] (linear interp)."""
    period_s = float(np.median(np.diff(time_s)))
    grid = time_s[0] + period_s * np.arange(int((time_s[-1] - time_s[0]) / period_s + 1e-9) + 1)
    return np.interp(grid, time_s, values), period_s


def _seed_modes(tau_s: FloatArray, y: FloatArray, n_modes: int) -> list[tuple[float, float]]:
    """Return (frequency [Hz], ζ [-]) seeds of the strongest modes from the matrix pencil."""
    # deferred: scipy.linalg costs ~0.5 s of start-up; a CLI's --help fits nothing
    from scipy.linalg import lstsq

    uniform, period_s = _uniform(tau_s, y)
    block = max(1, uniform.size // PENCIL_MAX_SAMPLES)
    n_blocks = uniform.size // block
    averaged = uniform[:n_blocks * block].reshape(n_blocks, block).mean(axis=1)
    dt_s = block * period_s
    order = min(2 * n_modes + 1 + PENCIL_EXTRA_POLES, averaged.size // 3)
    poles = matrix_pencil_poles(averaged, order)
    s = np.log(poles.astype(np.complex128)) / dt_s
    # complex amplitudes of every pole by linear least squares, to rank them
    k = np.arange(averaged.size)
    basis = np.exp(np.outer(k * dt_s, s))
    amplitudes = lstsq(basis, averaged.astype(np.complex128))[0]
    span_s = float(tau_s[-1] - tau_s[0])
    seeds: list[tuple[float, float]] = []
    for i in np.argsort(-np.abs(amplitudes)):
        omega_n = abs(s[i])
        zeta = -s[i].real / omega_n if omega_n > 0.0 else 1.0
        f_hz = omega_n / (2.0 * math.pi)
        # one pole of each conjugate pair; no constants, noise poles or unresolved periods
        if (s[i].imag <= 0.0 or not 0.0 <= zeta < MAX_IDENTIFIED_DAMPING
                or f_hz * span_s < MIN_PERIODS):
            continue
        if any(abs(f_hz - f) < 1.0 / span_s for f, _ in seeds):
            continue  # within the resolution of a stronger seed: one (moving) component
        seeds.append((float(f_hz), float(zeta)))
        if len(seeds) == n_modes:
            break
    return sorted(seeds)


@dataclass(frozen=True)
class _Fit:
    """One least-squares solution (scaled units) with its standard errors."""

    params: FloatArray
    std: FloatArray  # per parameter, 0 for a fixed one
    sigma: float  # residual standard deviation
    centres_s: FloatArray  # per mode, where its frequency is taken [s]

    def modes(self) -> FloatArray:
        """Return the parameters per mode, shape (m, 5)."""
        return self.params[1:].reshape(-1, _PER_MODE)

    def mode_std(self) -> FloatArray:
        """Return the standard errors per mode, shape (m, 5)."""
        return self.std[1:].reshape(-1, _PER_MODE)


def _linear_start(tau_s: FloatArray, y: FloatArray, shapes: FloatArray) -> FloatArray:
    """Return full parameters for the modes' (f, ζ, β) with c, a, b by linear least squares."""
    from scipy.linalg import lstsq  # deferred, as in _seed_modes

    columns = [np.ones_like(tau_s)]
    for f_hz, zeta, beta in shapes:
        centre_s = information_centre_s(f_hz, zeta, float(tau_s[-1]))
        chirp = 0.5 * tau_s * tau_s - centre_s * tau_s
        cycles = f_hz * tau_s + beta * chirp
        theta = 2.0 * math.pi * math.sqrt(1.0 - zeta * zeta) * cycles
        envelope = np.exp(-2.0 * math.pi * zeta * cycles)
        columns += [envelope * np.cos(theta), envelope * np.sin(theta)]
    linear = lstsq(np.column_stack(columns), y)[0]
    params = [linear[0]]
    for i, (f_hz, zeta, beta) in enumerate(shapes):
        params += [f_hz, zeta, linear[1 + 2 * i], linear[2 + 2 * i], beta]
    return np.asarray(params, dtype=np.float64)


def _fit(tau_s: FloatArray, y: FloatArray, start: FloatArray, chirp: Sequence[bool],
         tol: float = _LSQ_TOL) -> _Fit:
    """Return the least-squares fit from `start`, β free only for the modes flagged `chirp`."""
    # deferred: scipy.optimize costs ~0.7 s of start-up; a CLI's --help fits nothing
    from scipy.optimize import least_squares

    centres_s = _centres(start, float(tau_s[-1]))
    free = np.ones(start.size, dtype=bool)
    for i, drifting in enumerate(chirp):
        free[1 + _PER_MODE * i + 4] = drifting
    fixed = start.copy()

    def full(x: FloatArray) -> FloatArray:
        p = fixed.copy()
        p[free] = x
        return p

    result = least_squares(lambda x: _model(full(x), tau_s, centres_s) - y, start[free],
                           method='lm', x_scale='jac', ftol=tol, xtol=tol, gtol=tol)
    params = full(result.x)
    residual = _model(params, tau_s, centres_s) - y
    dof = max(tau_s.size - int(free.sum()), 1)
    sigma = math.sqrt(float(residual @ residual) / dof)
    jac = _jacobian(params, tau_s, centres_s, free)
    # pseudo-inverse: a direction the data do not fix gets no variance instead of inf for all
    covariance = np.linalg.pinv(jac.T @ jac, hermitian=True) * sigma * sigma
    std = np.zeros(params.size)
    std[free] = np.sqrt(np.abs(np.diag(covariance)))
    return _Fit(params, std, sigma, centres_s)


def _rejection(fit: _Fit, tau_s: FloatArray, nyquist_hz: float) -> tuple[int, str] | None:
    """Return (index, reason) of the component to drop first, or None if all are modes.

    Out-of-range components go first, then degenerate ones, then noise, then unresolved
    ones; within a kind, the lowest amplitude SNR. A component's size is the RMS of what it
    adds to the samples (a component at the Nyquist frequency can carry any sine amplitude
    without changing a sample).
    """
    span_s = float(tau_s[-1])
    modes, std = fit.modes(), fit.mode_std()
    sizes = np.array([float(np.sqrt(np.mean(np.square(
        _model(np.concatenate([[0.0], mode]), tau_s, fit.centres_s[i:i + 1])))))
        for i, mode in enumerate(modes)])
    strongest = float(np.max(sizes))
    bad: list[tuple[int, float, int, str]] = []
    for i, ((f_hz, zeta, a, b, _), (_, _, a_std, b_std, _)) in enumerate(
            zip(modes, std, strict=True)):
        snr = math.hypot(a, b) / max(math.hypot(a_std, b_std), 1e-300)
        what = f'{f_hz:.4g} Hz, zeta {zeta:.3g}, amplitude SNR {snr:.3g}'
        if not 0.0 <= zeta < MAX_IDENTIFIED_DAMPING:
            kind, reason = 0, f'damping ratio outside [0, {MAX_IDENTIFIED_DAMPING:g})'
        elif f_hz * span_s < MIN_PERIODS:
            kind, reason = 0, f'fewer than {MIN_PERIODS:g} periods in the {span_s:.3g} s record'
        elif f_hz >= nyquist_hz:
            kind, reason = 0, f'at or above the Nyquist frequency {nyquist_hz:.4g} Hz'
        elif sizes[i] < MIN_RELATIVE_AMPLITUDE * strongest:
            kind, reason = 1, 'no amplitude (a degenerate component)'
        elif snr < MIN_AMPLITUDE_SNR:
            kind, reason = 2, f'amplitude below {MIN_AMPLITUDE_SNR:g} standard errors (noise)'
        elif any(abs(f_hz - modes[j, 0]) < 1.0 / span_s and sizes[j] > sizes[i]
                 for j in range(len(modes)) if j != i):
            kind, reason = 3, (f'within the resolution 1/T = {1.0 / span_s:.3g} Hz of a '
                               'stronger component (one mode whose frequency moves)')
        else:
            continue
        bad.append((kind, snr, i, f'dropped a component at {what}: {reason}'))
    return None if not bad else min(bad)[2:]


def identify_modes(
    time_s: npt.ArrayLike, deflection_m: npt.ArrayLike, n_modes: int = 1
) -> ModalFit:
    """Identify frequency, damping and drift of up to `n_modes` modes from a free decay.

    Parameters
    ----------
    time_s : array_like, shape (n,)
        Sample times of the free-vibration segment [s], strictly ascending, nearly uniform
        (e.g. header stamps of link_state).
    deflection_m : array_like, shape (n,)
        Tip deflection [m] (noise allowed), e.g. after the shaped command has settled.
    n_modes : int, optional
        How many modes to look for, >= 1; default 1.

    Returns
    -------
    ModalFit
        At least one mode, ascending in frequency; fewer than `n_modes` if the record does
        not hold them (the module docstring's model order); ``notes`` says what was dropped.

    Raises
    ------
    AnalysisError
        One line: the arrays are invalid, there are fewer than `MIN_SAMPLES` samples, the
        segment fails `check_segment`, or no mode is identified at all.
    """
    t, y = checked_series(time_s, deflection_m, 'free vibration')
    if n_modes < 1:
        msg = f'n_modes must be >= 1, got {n_modes!r}'
        raise AnalysisError(msg)
    if t.size < max(MIN_SAMPLES, 3 * (2 * n_modes + 1)):
        msg = f'free vibration: needs at least {MIN_SAMPLES} samples, got {t.size}'
        raise AnalysisError(msg)
    check_segment(t, y)
    tau = t - t[0]
    span_s = float(tau[-1])
    nyquist_hz = 0.5 / float(np.median(np.diff(t)))
    scale = float(np.ptp(y))  # work in units of the signal's size: LM scales well
    scaled = y / scale
    seeds = _seed_modes(tau, scaled - float(np.mean(scaled)), n_modes)
    if not seeds:
        msg = (f'free vibration: no oscillation found in {span_s:.3g} s of record (needs at '
               f'least {MIN_PERIODS:g} periods of a mode with zeta < {MAX_IDENTIFIED_DAMPING})')
        raise AnalysisError(msg)
    shapes = np.array([(f, z, 0.0) for f, z in seeds])
    fit = _fit(tau, scaled, _linear_start(tau, scaled, shapes), [False] * len(seeds),
               _ORDER_LSQ_TOL)
    notes: list[str] = []
    while (rejected := _rejection(fit, tau, nyquist_hz)) is not None:
        index, note = rejected
        notes.append(note)
        kept = np.delete(fit.modes(), index, axis=0)
        if kept.size == 0:
            msg = (f'free vibration: no mode identified in {span_s:.3g} s of record: every '
                   'candidate was noise or out of range (the last: '
                   f'{note.removeprefix("dropped a component at ")})')
            raise AnalysisError(msg)
        shapes = kept[:, [0, 1, 4]]
        fit = _fit(tau, scaled, _linear_start(tau, scaled, shapes),
                   [False] * len(kept), _ORDER_LSQ_TOL)
    fit, counted = _with_drift(tau, scaled, fit, span_s)
    return _modal_fit(fit, counted, scale, t, span_s, tuple(notes))


def _with_drift(tau_s: FloatArray, y: FloatArray, fit: _Fit,
                span_s: float) -> tuple[_Fit, list[bool]]:
    """Return the fit with β free for the modes whose drift counts, and which those are.

    For the others f and ζ come from the fit with β = 0 (the simpler model estimates them
    better), and β and its standard error from the fit with every β free: the drift the
    record cannot rule out.
    """
    n = len(fit.modes())
    trial = _fit(tau_s, y, fit.params, [True] * n)
    counted = [abs(beta) * span_s > max(DRIFT_SIGMAS * beta_std * span_s,
                                        DRIFT_MIN_FRACTION * f_hz)
               for (f_hz, _, _, _, beta), (_, _, _, _, beta_std)
               in zip(trial.modes(), trial.mode_std(), strict=True)]
    if all(counted):
        return trial, counted
    start = trial.params.copy() if any(counted) else fit.params.copy()
    beta = 1 + _PER_MODE * np.arange(n) + 4
    start[beta] = np.where(counted, trial.params[beta], 0.0)
    final = _fit(tau_s, y, start, counted)
    params, std = final.params.copy(), final.std.copy()
    params[beta] = trial.params[beta]
    std[beta] = trial.std[beta]
    return _Fit(params, std, final.sigma, final.centres_s), counted


def _modal_fit(fit: _Fit, counted: Sequence[bool], scale: float, t: FloatArray, span_s: float,
               notes: tuple[str, ...]) -> ModalFit:
    """Turn a fit in scaled units into a `ModalFit`."""
    modes = [IdentifiedMode(float(f_hz), float(zeta), math.hypot(a, b) * scale, float(f_std),
                            float(z_std), float(beta), float(beta_std), span_s, bool(drifts),
                            float(centre_s))
             for (f_hz, zeta, a, b, beta), (f_std, z_std, _, _, beta_std), drifts, centre_s
             in zip(fit.modes(), fit.mode_std(), counted, fit.centres_s, strict=True)]
    modes.sort(key=lambda m: m.frequency_hz)
    return ModalFit(tuple(modes), float(fit.params[0]) * scale, fit.sigma * scale,
                    float(t[0]), float(t[-1]), notes)
