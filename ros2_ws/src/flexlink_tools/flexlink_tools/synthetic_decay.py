"""Free vibrations of known modes, as arrays and as bags, to test the identification against.

Independent of the beam model (`flexlink_sim`): the truth is written down, not simulated.
Mode k is a damped sinusoid whose natural frequency moves linearly during the free vibration,
f_k(τ) = f_k,0 (1 + d_k τ / D) over a record of length D (drift fraction d_k, 0: fixed); with
u_k(τ) = ∫₀^τ f_k = f_k,0 (τ + d_k τ² / (2 D)) the cycles done,

    y(τ) = c + Σ_k A_k exp(-2π ζ_k u_k(τ)) cos(2π √(1-ζ_k²) u_k(τ) + φ_k) + noise,

the noise Gaussian with a standard deviation of a fraction of the first mode's amplitude.

`write_run_bag` writes a run in the layout ``flexlink analyze`` reads: ``cmd_accel_raw`` (a
constant acceleration during the move, 0 after), ``cmd_accel`` the same (no shaper),
``shaper_status`` (type 'none', duration 0) and ``link_state`` (tip deflection: a quasi-static
offset during the move, then the free vibration above; the natural frequencies the node would
report, e.g. a model's, which need not be the truth). Every stamp starts at `START_NS`, as on a
sim clock. `corrupt` turns the link states into the bad inputs a recording can hold.
"""

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt
from rosbags.rosbag2 import StoragePlugin, Writer

from flexlink_tools.bag_types import ensure_type, new_message

FloatArray = npt.NDArray[np.float64]

LINK = 'flexlink_msgs/msg/LinkState'
STATUS = 'flexlink_msgs/msg/ShaperStatus'
ACCEL = 'geometry_msgs/msg/AccelStamped'
#: First stamp of a synthetic run [ns] (2 s, as a sim clock that has run a little).
START_NS = 2_000_000_000
#: Rate of the synthetic raw command [Hz] (the command generator's default).
COMMAND_RATE_HZ = 100.0
#: Bad inputs `corrupt` makes.
CORRUPTIONS = ('nan', 'gap', 'dropped', 'clipped', 'no_vibration', 'pure_noise')


@dataclass(frozen=True)
class TrueMode:
    """One mode of the truth.

    Attributes
    ----------
    frequency_hz : float
        Natural frequency at the start of the free vibration [Hz].
    damping_ratio : float
        ζ [-].
    amplitude_m : float
        Amplitude at the start [m].
    phase_rad : float
        Phase at the start [rad].
    drift_fraction : float
        Relative change of the frequency over the record [-] (0.02: 2 % higher at the end).
    """

    frequency_hz: float
    damping_ratio: float
    amplitude_m: float
    phase_rad: float = 0.7
    drift_fraction: float = 0.0

    def frequency_range_hz(self) -> tuple[float, float]:
        """Return the lowest and highest frequency the mode goes through [Hz]."""
        end = self.frequency_hz * (1.0 + self.drift_fraction)
        return min(self.frequency_hz, end), max(self.frequency_hz, end)


@dataclass(frozen=True)
class Truth:
    """A free vibration: modes, offset, noise and record.

    Attributes
    ----------
    modes : tuple of TrueMode
        The modes, at least one.
    noise_fraction : float
        Standard deviation of the noise / the first mode's amplitude [-].
    duration_s : float
        Length of the free vibration recorded [s].
    rate_hz : float
        Sample rate of the link states [Hz].
    offset_m : float
        Quasi-static deflection c [m].
    seed : int
        Seed of the noise.
    """

    modes: tuple[TrueMode, ...]
    noise_fraction: float = 0.0
    duration_s: float = 10.0
    rate_hz: float = 100.0
    offset_m: float = 2e-3
    seed: int = 0

    def times_s(self) -> FloatArray:
        """Return the sample times of the free vibration from its start [s]."""
        count = round(self.duration_s * self.rate_hz) + 1
        return np.arange(count) / self.rate_hz

    def clean(self, tau_s: FloatArray) -> FloatArray:
        """Return the noise-free free vibration at times `tau_s` from its start [m]."""
        y = np.full(tau_s.shape, self.offset_m)
        for m in self.modes:
            cycles = m.frequency_hz * (tau_s + m.drift_fraction * tau_s**2
                                       / (2.0 * self.duration_s))
            y += m.amplitude_m * np.exp(-2.0 * math.pi * m.damping_ratio * cycles) * np.cos(
                2.0 * math.pi * math.sqrt(1.0 - m.damping_ratio**2) * cycles + m.phase_rad)
        return y

    def signal(self) -> tuple[FloatArray, FloatArray]:
        """Return (times from the start [s], noisy deflection [m]) of the free vibration."""
        tau = self.times_s()
        rng = np.random.default_rng(self.seed)
        noise = self.noise_fraction * self.modes[0].amplitude_m * rng.standard_normal(tau.size)
        return tau, self.clean(tau) + noise


def corrupt(kind: str, tau_s: FloatArray, y_m: FloatArray, truth: Truth,
            ) -> tuple[FloatArray, FloatArray]:
    """Return the free vibration turned into bad input `kind` (one of `CORRUPTIONS`).

    'nan': three samples NaN; 'gap': 0.5 s without samples; 'dropped': every 20th sample
    missing (5 %); 'clipped': the signal limited to ±40 % of the first amplitude about the
    offset; 'no_vibration': the offset only; 'pure_noise': the offset plus the noise alone.

    Raises
    ------
    ValueError
        If `kind` is unknown.
    """
    y = y_m.copy()
    amplitude = truth.modes[0].amplitude_m
    if kind == 'nan':
        y[[tau_s.size // 3, tau_s.size // 3 + 1, tau_s.size // 2]] = np.nan
        return tau_s, y
    if kind == 'gap':
        keep = (tau_s < 0.3 * truth.duration_s) | (tau_s > 0.3 * truth.duration_s + 0.5)
        return tau_s[keep], y[keep]
    if kind == 'dropped':
        keep = np.arange(tau_s.size) % 20 != 7
        return tau_s[keep], y[keep]
    if kind == 'clipped':
        return tau_s, np.clip(y, truth.offset_m - 0.4 * amplitude,
                              truth.offset_m + 0.4 * amplitude)
    if kind == 'no_vibration':
        return tau_s, np.full(tau_s.shape, truth.offset_m)
    if kind == 'pure_noise':
        rng = np.random.default_rng(truth.seed)
        return tau_s, truth.offset_m + 0.05 * amplitude * rng.standard_normal(tau_s.size)
    msg = f'unknown corruption {kind!r}; one of {", ".join(CORRUPTIONS)}'
    raise ValueError(msg)


def _header(t_s: float) -> dict[str, object]:
    ns = START_NS + round(t_s * 1e9)
    return {'stamp': {'sec': ns // 10**9, 'nanosec': ns % 10**9}, 'frame_id': 'fork_base'}


def _accel(t_s: float, value: float) -> object:
    return new_message(ACCEL, header=_header(t_s), accel={'linear': {'x': value}})


def write_run_bag(
    path: str | Path,
    truth: Truth,
    reported_hz: Sequence[float],
    move_s: float = 1.0,
    accel_mps2: float = 1.0,
    corruption: str = '',
) -> Path:
    """Write a synthetic run (module docstring) to a new bag folder at `path`; return it.

    Parameters
    ----------
    path : str or Path
        Bag folder to create (must not exist).
    truth : Truth
        The free vibration after the move.
    reported_hz : sequence of float
        Natural frequencies link_state reports, constant over the run [Hz].
    move_s : float, optional
        Length of the move (the raw command is `accel_mps2` before, 0 from then on) [s].
    accel_mps2 : float, optional
        Acceleration of the move [m/s²].
    corruption : str, optional
        One of `CORRUPTIONS` to apply to the free vibration, '' for none.
    """
    store = ensure_type(LINK)
    ensure_type(STATUS)
    tau, y = truth.signal()
    if corruption:
        tau, y = corrupt(corruption, tau, y, truth)
    folder = Path(path)
    end_s = move_s + truth.duration_s
    with Writer(folder, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = {role: writer.add_connection(f'/{role}', msgtype, typestore=store)
                for role, msgtype in (('cmd_accel_raw', ACCEL), ('cmd_accel', ACCEL),
                                      ('link_state', LINK), ('shaper_status', STATUS))}

        def put(role: str, t_s: float, msg: object) -> None:
            writer.write(conn[role], START_NS + round(t_s * 1e9),
                         store.serialize_cdr(msg, conn[role].msgtype))

        put('shaper_status', 0.0, new_message(
            STATUS, header=_header(0.0), shaper_type='none', enabled=True, amplitudes=[1.0],
            times=[0.0], duration=0.0, vibration_tolerance=0.05))
        for tc in np.arange(round(end_s * COMMAND_RATE_HZ) + 1) / COMMAND_RATE_HZ:
            value = accel_mps2 if tc < move_s - 1e-9 else 0.0
            put('cmd_accel_raw', float(tc), _accel(float(tc), value))
            put('cmd_accel', float(tc), _accel(float(tc), value))
        moving = np.arange(round(move_s * truth.rate_hz)) / truth.rate_hz
        times = np.concatenate([moving, move_s + tau])
        during = np.full(moving.shape, truth.offset_m + truth.modes[0].amplitude_m)
        tips = np.concatenate([during, y])
        for t_s, tip in zip(times, tips, strict=True):
            put('link_state', float(t_s), new_message(
                LINK, header=_header(float(t_s)), tip_deflection=float(tip),
                base_acceleration=accel_mps2 if t_s < move_s else 0.0,
                natural_frequencies=list(reported_hz), critical_acceleration=30.0, stable=True))
    return folder
