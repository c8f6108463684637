"""Parameters of the online identifier node (pure): one PARAMS table and its frozen config."""

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any

from flexlink_common.executor_names import EXECUTORS
from flexlink_common.param_table import ParamSpec, check_table, field_defaults

from flexlink_tools.errors import ToolConfigError
from flexlink_tools.move_windows import WindowConfig
from flexlink_tools.retune_policy import PolicyConfig

#: Axes of a sensor_msgs/Imu linear acceleration that can carry the tip's vibration.
IMU_AXES = ('x', 'y', 'z')


@dataclass(frozen=True)
class IdentifierConfig:
    """What the identifier listens to, how it cuts and trusts windows, and when it retunes.

    Raises
    ------
    ToolConfigError
        If a value is not what its `PARAMS` row allows (`check_table`), ``shaper_node`` is
        blank, or ``min_window_s`` exceeds ``window_s``; the message starts with the name.
    """

    imu_topic: str = ''
    imu_axis: str = 'z'
    n_modes: int = 1
    window_s: float = 8.0  # several periods of a 1 Hz fork, before the next move comes
    min_window_s: float = 3.0  # 3 periods at 1 Hz: the identification needs >= 1
    rest_accel_mps2: float = 1e-6  # far below any move, above a shaper's rounding (1e-15)
    max_gap_factor: float = 3.0
    clip_samples: int = 3
    min_peak_to_peak: float = 1e-5  # 10 um of tip motion: below it there is nothing to fit
    min_quality: float = 0.9  # R^2: a decay with sensor noise fits far better
    max_frequency_rel_std: float = 0.02
    auto_retune: bool = False
    shaper_node: str = 'shaper_node'
    band_fraction: float = 0.5
    consistent_moves: int = 2
    band_tolerance: float = 0.05  # the customary 5 % (Singer & Seering 1990)
    max_damping_ratio: float = 0.3
    # a parameter service answers on the loopback in milliseconds; the middleware can drop an
    # answer (rmw_fastrtps does when the client's reader is not matched yet), so a request
    # still unanswered after this is given up rather than waited for forever
    retune_timeout_s: float = 10.0
    queue_depth: int = 1000  # 2 s of a 500 Hz link_state: a slow callback loses nothing
    executor: str = 'events'  # less dispatch overhead per message than single_threaded

    def __post_init__(self) -> None:
        check_table(PARAMS, self, ToolConfigError)
        if not self.shaper_node.strip():
            msg = 'shaper_node must name the shaper node to retune, got an empty name'
            raise ToolConfigError(msg)
        if self.min_window_s > self.window_s:
            msg = (f'min_window_s must be <= window_s = {self.window_s} [s], got '
                   f'{self.min_window_s!r}')
            raise ToolConfigError(msg)

    @property
    def window(self) -> WindowConfig:
        """The window cutter's part of the configuration."""
        return WindowConfig(self.window_s, self.min_window_s, self.rest_accel_mps2,
                            self.max_gap_factor, self.clip_samples, self.min_peak_to_peak)

    @property
    def policy(self) -> PolicyConfig:
        """The retune policy's part of the configuration."""
        return PolicyConfig(self.band_fraction, self.consistent_moves, self.band_tolerance,
                            self.max_damping_ratio)


def changed(config: IdentifierConfig, changes: Mapping[str, Any]) -> IdentifierConfig:
    """Return `config` with `changes`, validated (raises ToolConfigError)."""
    return dataclasses.replace(config, **changes)


def check_field(name: str, value: object) -> object:
    """Check one value on its own (type, choices, bounds); raise ToolConfigError naming it."""
    spec = next((s for s in PARAMS if s.name == name), None)
    if spec is None:
        msg = f'unknown identifier parameter {name!r}'
        raise ToolConfigError(msg)
    if type(value) is not type(spec.default):  # exact types: a bool is an int
        msg = f'{name} must be a {type(spec.default).__name__}, got {value!r}'
        raise ToolConfigError(msg)
    check_table([spec], SimpleNamespace(**{name: value}), ToolConfigError)
    return value


_DEFAULTS = field_defaults(IdentifierConfig)

PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec('imu_topic', _DEFAULTS['imu_topic'],
              'sensor_msgs/Imu topic of a tip accelerometer to identify from; empty: the tip '
              'deflection of link_state.', read_only=True),
    ParamSpec('imu_axis', _DEFAULTS['imu_axis'],
              'Axis of the accelerometer across the fork (linear_acceleration.<axis>).',
              read_only=True, choices=IMU_AXES),
    ParamSpec('n_modes', _DEFAULTS['n_modes'], 'Modes to identify in each window.', 'modes',
              1, 6, read_only=True),
    ParamSpec('window_s', _DEFAULTS['window_s'],
              'Free vibration used after the end of each move.', 's', 0.1, 600.0,
              read_only=True),
    ParamSpec('min_window_s', _DEFAULTS['min_window_s'],
              'Shortest usable window when the next move cuts it.', 's', 0.1, 600.0,
              read_only=True, constraints='<= window_s'),
    ParamSpec('rest_accel_mps2', _DEFAULTS['rest_accel_mps2'],
              'A shaped command with |a| at or below this is at rest (a move has ended).',
              'm/s^2', 0.0, 100.0, read_only=True),
    ParamSpec('max_gap_factor', _DEFAULTS['max_gap_factor'],
              'A sample interval longer than this many median intervals is a gap.', '',
              1.0, 1000.0, read_only=True),
    ParamSpec('clip_samples', _DEFAULTS['clip_samples'],
              'This many consecutive samples at the extreme are a clipped signal.', 'samples',
              2, 100000, read_only=True),
    ParamSpec('min_peak_to_peak', _DEFAULTS['min_peak_to_peak'],
              'Less peak-to-peak in a window is no free vibration (signal unit: m, or m/s^2 '
              'with imu_topic).', '', 0.0, 1e6, read_only=True),
    ParamSpec('min_quality', _DEFAULTS['min_quality'],
              'Smallest R^2 of the fit of a trusted window.', '', 0.0, 1.0, read_only=True),
    ParamSpec('max_frequency_rel_std', _DEFAULTS['max_frequency_rel_std'],
              'Largest standard error of a trusted frequency, relative to it.', '', 0.0, 1.0,
              read_only=True),
    ParamSpec('auto_retune', _DEFAULTS['auto_retune'],
              "Set shaper_node's frequencies_hz and damping_ratios (atomically) when the "
              'policy decides.'),
    ParamSpec('shaper_node', _DEFAULTS['shaper_node'],
              'Node whose parameters are set; relative names resolve in this namespace.',
              read_only=True),
    ParamSpec('band_fraction', _DEFAULTS['band_fraction'],
              "Dead band: fraction of the shaper's insensitivity half band an estimate must "
              'leave.', '', 0.01, 10.0),
    ParamSpec('consistent_moves', _DEFAULTS['consistent_moves'],
              'Consecutive agreeing estimates outside the dead band a retune needs.', 'moves',
              1, 1000),
    ParamSpec('band_tolerance', _DEFAULTS['band_tolerance'],
              'Residual vibration level that defines the insensitivity band.', '', 0.001, 0.5),
    ParamSpec('max_damping_ratio', _DEFAULTS['max_damping_ratio'],
              'Largest damping ratio set on the shaper.', '', 0.0, 0.9),
    ParamSpec('retune_timeout_s', _DEFAULTS['retune_timeout_s'],
              'A retune request unanswered this long (steady time) is given up: the next '
              'estimate may send another, and shaper_status is weighed again.', 's', 0.1,
              3600.0, read_only=True),
    ParamSpec('queue_depth', _DEFAULTS['queue_depth'],
              'Subscription queue depth of the signal and command topics.', 'messages', 1,
              100000, read_only=True),
    ParamSpec('executor', _DEFAULTS['executor'], 'rclpy executor that spins the node.',
              read_only=True, choices=EXECUTORS),
)
