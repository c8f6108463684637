"""Shaper node configuration: one `ShaperConfig` and the `PARAMS` table the ROS node declares.

`ShaperConfig` holds the defaults; `PARAMS` holds, for every field and in the same order, the
description, unit, bounds and read-only flag (one table per node), built from the same `Bounds`
records the validation uses. Descriptor bounds are inclusive (rclpy's ``FloatingPointRange``);
where the allowed interval is open (``vibration_tolerance`` in (0, 1), rates > 0) the endpoint
passes the descriptor and the core rejects it; for the arrays they bound each element and only
the core checks them. Limits that depend on the shaper (EI's maximum ζ and tolerance range)
live in `flexlink_shaper.shapers.SHAPER_TABLE`, not here.

Validation runs once, in ``ShaperConfig.__post_init__``: types and ranges, then the design
itself through the core (so an EI damping ratio beyond the table's limit, or a shaper longer
than ``max_delay_s``, is refused here). Several parameters change atomically:

    candidate = dataclasses.replace(current, **changes)   # raises ShaperConfigError

validates the combination (e.g. ``frequencies_hz`` and ``damping_ratios`` lengths, or
``schedule`` with its table), never one parameter at a time. Messages start with the parameter
name.

With ``schedule`` true the shaper runs on the fork's phase clock
(`flexlink_shaper.scheduled_filter`): its design is the shaper at the schedule's frequencies at
rest, and ``frequencies_hz`` only fixes the number of modes (the table must hold as many); the
frequency table is ``schedule_frequencies_hz``, row-major (entry ``i * n_modes + j`` is mode j + 1
at ``schedule_accelerations_mps2[i]``) because ROS parameters are flat arrays.

With ``shaper_type`` ``custom`` the shaper is the impulse sequence ``custom_amplitudes`` [-] at
``custom_times_s`` [s], designed elsewhere (another tool, a paper) and used as is
(`flexlink_shaper.shapers.Shaper.given`: times from 0, ascending, amplitudes summing to 1);
``frequencies_hz``, ``damping_ratios`` and ``vibration_tolerance`` are then not used for the
design. A custom sequence has no design frequency to time on the phase clock, so ``schedule``
must be false with it.
"""

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache
from typing import cast

from flexlink_common.executor_names import EXECUTORS
from flexlink_common.param_table import ParamSpec, ParamValue, to_yaml
from flexlink_common.validation import checked_name_list, name_list, shown_name

from flexlink_shaper.errors import ShaperConfigError
from flexlink_shaper.frequency_schedule import (
    ACCELERATION_BOUNDS_MPS2,
    FREQUENCIES_NAME,
    FrequencySchedule,
)
from flexlink_shaper.shapers import (
    DAMPING_RATIO_BOUNDS,
    FREQUENCY_BOUNDS_HZ,
    MAX_IMPULSES,
    UNITY_GAIN_TOL,
    VIBRATION_TOLERANCE_BOUNDS,
    Shaper,
    ShaperType,
    design_multimode,
)
from flexlink_shaper.validation import Bounds, broadcast, checked, checked_int, checked_sequence

#: First bending mode of the paper's κ = 0.10 fork (Shin & Rhim 2015, sec. 5: L = 1.8 m):
#: f1 = (1.8751² / 2π) sqrt(g / (8 κ L)) = 1.46 Hz, with eq. (30) read as the static tip sag
#: ρ A g L⁴ / (8 E I) over L (the paper drops g). The simulator's beam model gives the same.
DEFAULT_FREQUENCY_HZ = 1.46

#: Default frequency schedule: mode 1 of the paper's κ = 0.10 fork (two-mode Ritz model) at
#: -0.5, -0.25, 0, 0.25 and 0.5 of its critical acceleration 96.3 m/s², from
#: ``scripts/flexlink modes --accel-mps2 -48 -24 0 24 48`` (4 significant digits).
DEFAULT_SCHEDULE_ACCELERATIONS_MPS2 = (-48.0, -24.0, 0.0, 24.0, 48.0)
DEFAULT_SCHEDULE_FREQUENCIES_HZ = (1.787, 1.632, 1.461, 1.266, 1.035)

#: The ``shaper_type`` of a given impulse sequence (``custom_amplitudes``, ``custom_times_s``):
#: not a `ShaperType`, which are the designs.
CUSTOM = 'custom'
#: The values of ``shaper_type``: the designs, then `CUSTOM`.
SHAPER_TYPES = (*(t.value for t in ShaperType), CUSTOM)
#: A safety limit on the command latency the shaper may add [s]; 60 s is far beyond any fork.
MAX_DELAY_BOUNDS_S = Bounds(0.0, 60.0, low_open=True, unit='s')
#: A custom amplitude may have either sign (negative impulses shorten a shaper) [-]; it must
#: be finite, and the sum of all of them 1.
CUSTOM_AMPLITUDE_BOUNDS = Bounds(-math.inf, math.inf)

#: Most entries a float64_multi_array command may have [entries]: more than any robot has
#: joints; the filter's memory and its cost per message grow with the length, so one huge
#: first array must not fix it.
MAX_ARRAY_LENGTH = 1024
#: Most bytes a serialized float64_multi_array command may have [bytes]: its data is at most
#: 8 KiB (`MAX_ARRAY_LENGTH` doubles), which leaves its layout 56 KiB. A longer message is
#: refused before it is read: reading the values of a huge one costs the node seconds and
#: memory (docs/design/shaper_performance.md, "The other command types").
MAX_ARRAY_BYTES = 65_536
#: Most entries an array parameter may have [entries]: a schedule table of 1024 rows validates
#: in about 10 ms; a longer array is refused before its entries are checked one by one (and,
#: as frequencies, designed one mode each).
MAX_PARAMETER_ENTRIES = 1024

#: The range of each bounded parameter (of every element of an array), as the core checks it.
BOUNDS: Mapping[str, Bounds] = {
    'frequencies_hz': FREQUENCY_BOUNDS_HZ,
    'damping_ratios': DAMPING_RATIO_BOUNDS,
    'vibration_tolerance': VIBRATION_TOLERANCE_BOUNDS,
    'schedule_accelerations_mps2': ACCELERATION_BOUNDS_MPS2,
    'schedule_frequencies_hz': FREQUENCY_BOUNDS_HZ,
    'max_delay_s': MAX_DELAY_BOUNDS_S,
    # no impulse can come later than the longest delay allowed
    'custom_times_s': Bounds(0.0, MAX_DELAY_BOUNDS_S.high, unit='s'),
    'output_rate_hz': Bounds(0.0, 10000.0, low_open=True, unit='Hz'),
    # 0 makes every sample a step (a staircase command); 10 s is a stale sample for any robot
    'max_interp_gap_s': Bounds(0.0, 10.0, unit='s'),
    'qos_depth': Bounds(1, 10000, unit='messages'),
    'status_rate_hz': Bounds(0.0, 100.0, low_open=True, unit='Hz'),
    # 0 switches the check off; an hour is beyond any clock offset that is not a mistake
    'stamp_tolerance_s': Bounds(0.0, 3600.0, unit='s'),
    # inputs below 1e150 keep every impulse sum, handover and trim far from float64's 1.8e308
    'max_abs_command': Bounds(0.0, 1e150, low_open=True, unit='-'),
    'time_base_reset_count': Bounds(0, 1_000_000, unit='messages'),
}


@dataclass(frozen=True)
class ShaperConfig:
    """Every parameter of the shaper node; see `PARAMS` for descriptions, units and bounds.

    Array fields accept any sequence (lists, ``array.array`` from rclpy) and are stored as
    tuples of float.

    Raises
    ------
    ShaperConfigError
        On construction, if a value has the wrong type, is not finite, is outside its bounds,
        the array lengths do not match, or the core refuses the design (EI damping beyond the
        shaper table's limit, a custom sequence that is not one, a shaper longer than
        ``max_delay_s``); the message starts with the parameter name.
    """

    shaper_type: str = ShaperType.EI2.value  # the paper's choice (sec. 4)
    frequencies_hz: tuple[float, ...] = (DEFAULT_FREQUENCY_HZ,)
    damping_ratios: tuple[float, ...] = (0.0,)  # the paper designs undamped (eqs. 33-35)
    vibration_tolerance: float = 0.05
    # the identity: a ROS array parameter cannot default to empty (rclpy infers its type from
    # the elements)
    custom_amplitudes: tuple[float, ...] = (1.0,)
    custom_times_s: tuple[float, ...] = (0.0,)
    enabled: bool = True
    schedule: bool = False
    schedule_accelerations_mps2: tuple[float, ...] = DEFAULT_SCHEDULE_ACCELERATIONS_MPS2
    schedule_frequencies_hz: tuple[float, ...] = DEFAULT_SCHEDULE_FREQUENCIES_HZ
    schedule_velocity_trim: bool = True
    max_delay_s: float = 5.0
    output_rate_hz: float = 100.0
    max_interp_gap_s: float = 0.05  # 5 periods of a 100 Hz command stream
    # 1 s of a 4 kHz stream, the default stamp_tolerance_s: a 100 ms scheduling hiccup at
    # 4 kHz (400 messages) fills a tenth, and a backlog older than the tolerance is dropped by
    # the node, counted, not by the middleware's full queue, silently
    qos_depth: int = 4000
    status_rate_hz: float = 1.0
    # a command path delays by milliseconds; a stamp a second off is on another time base
    # (wall time into sim time, a controller's own epoch) or a fault
    stamp_tolerance_s: float = 1.0
    # far beyond any acceleration [m/s^2] or velocity a fork sees; a guard against garbage
    max_abs_command: float = 1e6
    # 10 ms of a 1 kHz stream, 0.1 s at 100 Hz: longer than a reordering, short for a restart
    time_base_reset_count: int = 10
    # the fastest correct one: scripts/bench_shaper.py measures it against a relay
    executor: str = 'events'
    command_type: str = 'accel_stamped'  # what the node has always taken
    shaped_channels: str = ''  # every channel

    @property
    def channels(self) -> tuple[int, ...] | None:
        """Indices of the shaped channels, ascending; None: every channel (`shaped_channels`)."""
        return channel_indices(self.command_type, self.shaped_channels)

    def __post_init__(self) -> None:
        """Normalise and check every field on its own, then their combination and design."""
        for f in dataclasses.fields(self):
            object.__setattr__(self, f.name, check_field(f.name, getattr(self, f.name)))
        freqs = self.frequencies_hz
        broadcast('damping_ratios', self.damping_ratios, 'frequencies_hz', len(freqs))
        # the custom sequence is checked whatever the type, so that switching to it alone works
        given = _custom(self.custom_amplitudes, self.custom_times_s)
        custom = self.shaper_type == CUSTOM
        if custom and self.schedule:
            msg = ("schedule must be false with shaper_type 'custom': a given impulse sequence "
                   'has no design frequency to time on the phase clock')
            raise ShaperConfigError(msg)
        table = _schedule_of(self.schedule_accelerations_mps2, self.schedule_frequencies_hz)
        if self.schedule and table.n_modes != len(freqs):
            msg = (f'{FREQUENCIES_NAME} must hold len(schedule_accelerations_mps2) x '
                   f'len(frequencies_hz) = {table.accelerations_mps2.size} x {len(freqs)} '
                   f'entries with schedule true (one column per shaped mode), got '
                   f'{len(self.schedule_frequencies_hz)}')
            raise ShaperConfigError(msg)
        channels = self.channels
        if self.schedule and (self.command_type != 'accel_stamped'
                              or (channels is not None and channels[:1] != (0,))):
            msg = ("schedule needs the fork's axial acceleration as the first shaped channel "
                   f'(command_type accel_stamped, linear.x shaped), got command_type '
                   f'{self.command_type!r}, shaped_channels {self.shaped_channels!r}')
            raise ShaperConfigError(msg)
        shaper = (given if custom else
                  _design(self.shaper_type, design_frequencies_hz(self), self.damping_ratios,
                          self.vibration_tolerance))
        # the design goes with the configuration: a live change is designed once, when it is
        # validated, and the shaper put in force is that design (`build_shaper`)
        object.__setattr__(self, '_design', shaper)
        # on the schedule, the clock runs slowest (the shaper lasts longest) where mode 1 is
        # lowest, at the table's highest acceleration
        stretch = (table.reference_frequencies_hz[0] / table.lowest_first_frequency_hz
                   if self.schedule else 1.0)
        if shaper.duration_s * stretch > self.max_delay_s:
            where = ('on the schedule, at its highest acceleration,' if self.schedule else
                     'as custom_times_s gives it' if custom else
                     f'at frequencies_hz={self.frequencies_hz}')
            msg = (f'max_delay_s must be >= the shaper duration: shaper_type '
                   f'{self.shaper_type!r} {where} lasts {shaper.duration_s * stretch:.4g} s, '
                   f'got max_delay_s={self.max_delay_s!r} [s]')
            raise ShaperConfigError(msg)

    @property
    def design(self) -> Shaper:
        """The multi-mode design of this configuration, enabled or not, made by validation."""
        return cast(Shaper, self.__dict__['_design'])


_BOOLS = ('enabled', 'schedule', 'schedule_velocity_trim')
_SEQUENCES = ('frequencies_hz', 'damping_ratios', 'custom_times_s',
              'schedule_accelerations_mps2', 'schedule_frequencies_hz')


def import_design_libraries() -> None:
    """Import what designing any shaper or frequency schedule needs, ahead of the first design.

    The design modules import scipy.optimize (an EI design, `ei`; `sensitivity`) and
    scipy.interpolate (a schedule's table, `frequency_schedule`) only when a design needs
    them, so that the tools, and the nodes' own imports, start without them. A shaper node
    calls this once at start: otherwise the first live change to an EI shaper or a schedule
    would pay the import, about 0.5 s of CPU, inside the node's executor while the commands
    wait behind it.
    """
    import scipy.interpolate
    import scipy.optimize  # noqa: F401


def check_field(name: str, value: object) -> object:
    """Return one field's value normalised, checked on its own: type, finiteness, bounds.

    An array may have at most `MAX_PARAMETER_ENTRIES` entries. What depends on other fields
    (array lengths against each other, the schedule table's shape, the design, its impulse
    count and its duration) is checked by `ShaperConfig` itself. A value this refuses is wrong
    whatever the other parameters are; the node refuses it alone, also inside a larger request.

    Raises
    ------
    ShaperConfigError
        Naming the field, if the value is wrong on its own or `name` is not a field.
    """
    choices = _CHOICES.get(name)
    if choices is not None:
        if value not in choices:
            msg = f'{name} must be one of {choices}, got {value!r}'
            raise ShaperConfigError(msg)
        return value
    if name == 'custom_amplitudes':
        return checked_sequence(name, value, CUSTOM_AMPLITUDE_BOUNDS, MAX_PARAMETER_ENTRIES)
    if name in _SEQUENCES:
        return checked_sequence(name, value, BOUNDS[name], MAX_PARAMETER_ENTRIES)
    if name in _BOOLS:
        if not isinstance(value, bool):
            msg = f'{name} must be a bool, got {value!r}'
            raise ShaperConfigError(msg)
        return value
    if name == 'shaped_channels':
        return checked_name_list(name, value, 'channel', ShaperConfigError)
    if name in ('qos_depth', 'time_base_reset_count'):
        return checked_int(name, value, BOUNDS[name])
    if name in BOUNDS:
        return checked(name, value, BOUNDS[name])
    msg = f'unknown shaper parameter {name!r}; known: {[s.name for s in PARAMS]}'
    raise ShaperConfigError(msg)


#: The values of ``command_type``: the message the node takes and publishes.
#: accel_stamped: geometry_msgs/AccelStamped, cmd_accel_raw -> cmd_accel;
#: twist_stamped: geometry_msgs/TwistStamped, cmd_vel_raw -> cmd_vel;
#: twist: geometry_msgs/Twist, cmd_vel_raw -> cmd_vel (stamped on arrival with the node clock);
#: float64_multi_array: std_msgs/Float64MultiArray, commands_raw -> commands (stamped on
#: arrival; forward_command_controller's input).
COMMAND_TYPES = ('accel_stamped', 'twist_stamped', 'twist', 'float64_multi_array')
#: The components of a Vector3 pair (Accel, Twist), in message order: the channel names.
VECTOR_CHANNELS = ('linear.x', 'linear.y', 'linear.z', 'angular.x', 'angular.y', 'angular.z')
#: The string parameters that take one of a few values, and those values.
_CHOICES = {'shaper_type': SHAPER_TYPES, 'executor': EXECUTORS, 'command_type': COMMAND_TYPES}


def channel_indices(command_type: str, text: str) -> tuple[int, ...] | None:
    """Return the channel indices ``text`` names, ascending; None if it is empty (every one).

    Channels of the Vector3 pair types are named as in `VECTOR_CHANNELS` ('linear.x'); those
    of float64_multi_array by their index in ``data`` ('0', '3'), below `MAX_ARRAY_LENGTH`; an
    index beyond the arrays the node receives refuses every array (the node cannot know the
    length before the first).

    Raises
    ------
    ShaperConfigError
        Naming shaped_channels, for a name that is not a channel of `command_type`.
    """
    names = name_list(text)
    if not names:
        return None
    if command_type == 'float64_multi_array':
        indices = [_array_index(n) for n in names]
        bad = [n for n, index in zip(names, indices, strict=True) if index is None]
        if bad:
            msg = ('shaped_channels of a float64_multi_array are indices into data below '
                   f"{MAX_ARRAY_LENGTH} ('0 2'), got {shown_name(bad[0])!r}")
            raise ShaperConfigError(msg)
        return tuple(sorted(i for i in indices if i is not None))
    bad = [n for n in names if n not in VECTOR_CHANNELS]
    if bad:
        msg = (f'shaped_channels of a {command_type} are among {VECTOR_CHANNELS}, got '
               f'{shown_name(bad[0])!r}')
        raise ShaperConfigError(msg)
    return tuple(sorted(VECTOR_CHANNELS.index(n) for n in names))


def _array_index(name: str) -> int | None:
    """Return the index into ``data`` that ``name`` gives, or None if no array has it.

    ASCII decimal digits below `MAX_ARRAY_LENGTH`; a number of more digits is not converted
    (int() refuses one of thousands with a ValueError of its own).
    """
    digits = name.lstrip('0') or '0'
    if not (name.isascii() and name.isdecimal()) or len(digits) > len(str(MAX_ARRAY_LENGTH)):
        return None
    index = int(digits)
    return index if index < MAX_ARRAY_LENGTH else None


@lru_cache(maxsize=16)
def _schedule_of(accels: tuple[float, ...], freqs: tuple[float, ...]) -> FrequencySchedule:
    """Return the (validated) schedule of a table; cached, the node asks on every change."""
    return FrequencySchedule.from_flat(accels, freqs)


def design_frequencies_hz(config: ShaperConfig) -> tuple[float, ...]:
    """Return the frequencies the shaper is designed at [Hz], one per mode.

    ``frequencies_hz``; with ``schedule`` the schedule's frequencies at rest (the design then
    runs on the phase clock, `flexlink_shaper.scheduled_filter`); none for a ``custom`` one.
    """
    if config.shaper_type == CUSTOM:
        return ()
    if not config.schedule:
        return config.frequencies_hz
    table = _schedule_of(config.schedule_accelerations_mps2, config.schedule_frequencies_hz)
    return tuple(float(f) for f in table.reference_frequencies_hz)


def design_damping_ratios(config: ShaperConfig) -> tuple[float, ...]:
    """Return the damping ratio [-] of each mode the shaper is designed for; none for custom."""
    return () if config.shaper_type == CUSTOM else config.damping_ratios


def design_text(config: ShaperConfig) -> str:
    """Say in a few words what the design is, for a log line: type and frequencies [Hz]."""
    if config.shaper_type == CUSTOM:
        return f'custom ({len(config.custom_amplitudes)} impulses given)'
    return f'{config.shaper_type} at {list(design_frequencies_hz(config))} Hz'


#: Designs kept [-]: a storm of live changes cycling through a few configurations (or a
#: schedule switched on and off) designs each once; a design is a few hundred bytes.
DESIGN_CACHE_SIZE = 256


@lru_cache(maxsize=DESIGN_CACHE_SIZE)
def _design(shaper_type: str, frequencies_hz: tuple[float, ...],
            damping_ratios: tuple[float, ...], vibration_tolerance: float) -> Shaper:
    """Return the multi-mode design of validated values (cached: a live change may repeat)."""
    return design_multimode(shaper_type, frequencies_hz, damping_ratios, vibration_tolerance)


@lru_cache(maxsize=DESIGN_CACHE_SIZE)
def _custom(amplitudes: tuple[float, ...], times_s: tuple[float, ...]) -> Shaper:
    """Return the given impulse sequence as a shaper (cached, as the designs are)."""
    return Shaper.given(amplitudes, times_s, ('custom_amplitudes', 'custom_times_s'))


def build_schedule(config: ShaperConfig) -> FrequencySchedule | None:
    """Return the schedule the shaper follows, or None when it runs fixed.

    None unless ``schedule`` is true, the shaper is ``enabled`` and not of type 'none' (a
    bypass has nothing to time).

    Raises
    ------
    ShaperConfigError
        Never for a validated `config`.
    """
    if not (config.schedule and config.enabled and config.shaper_type != ShaperType.NONE.value):
        return None
    return _schedule_of(config.schedule_accelerations_mps2, config.schedule_frequencies_hz)


#: The bypass, one object: `FixedFilter.change_shaper` skips a change to the shaper in force.
_IDENTITY = Shaper.identity()


def build_shaper(config: ShaperConfig) -> Shaper:
    """Return the shaper to put in force: the design, or the identity when not ``enabled``.

    Switching between the two goes through `FixedFilter.change_shaper`'s handover, so the
    bypass is bumpless. The design itself, e.g. for a status message while bypassed, is
    ``build_shaper(dataclasses.replace(config, enabled=True))``. With ``schedule`` its times
    are clock seconds of the schedule `build_schedule` returns
    (`flexlink_shaper.shaping_stream.ShapingStream` runs both).

    Parameters
    ----------
    config : ShaperConfig
        A validated configuration.

    Returns
    -------
    Shaper
        amplitudes [-] summing to 1, times_s [s] from 0.

    Raises
    ------
    ShaperConfigError
        Never for a validated `config`.
    """
    return config.design if config.enabled else _IDENTITY


def config_from_params(params: Mapping[str, object]) -> ShaperConfig:
    """Build a validated config from parameter values; missing names keep their defaults.

    Parameters
    ----------
    params : mapping of str to value
        Parameter name to value, e.g. every declared parameter at start-up.

    Returns
    -------
    ShaperConfig

    Raises
    ------
    ShaperConfigError
        If a name is not a shaper parameter (a typo would otherwise be ignored), or a value or
        combination is invalid.
    """
    unknown = sorted(set(params) - {spec.name for spec in PARAMS})
    if unknown:
        msg = f'unknown shaper parameter(s) {unknown}; known: {[s.name for s in PARAMS]}'
        raise ShaperConfigError(msg)
    return ShaperConfig(**params)  # type: ignore[arg-type]  # __post_init__ checks types


def _row(name: str, description: str, read_only: bool = False, constraints: str = '') -> ParamSpec:
    """Build a `PARAMS` row: default from the `ShaperConfig` field, bounds from `BOUNDS`."""
    default = cast(ParamValue, next(f.default for f in dataclasses.fields(ShaperConfig)
                                    if f.name == name))
    bounds = BOUNDS.get(name)
    if bounds is None:
        return ParamSpec(name=name, default=default, description=description,
                         read_only=read_only, constraints=constraints)
    rule = f'in {bounds}' + (f' each, at most {MAX_PARAMETER_ENTRIES} entries'
                             if isinstance(default, tuple) else '')
    return ParamSpec(name=name, default=default, description=description,
                     unit='' if bounds.unit == '-' else bounds.unit, min_value=bounds.low,
                     max_value=bounds.high if math.isfinite(bounds.high) else None,
                     read_only=read_only,
                     constraints='; '.join(filter(None, [rule, constraints])))


_TYPES = ', '.join(SHAPER_TYPES)

#: The shaper node's parameters, in `ShaperConfig` field order: the one source of their names.
PARAMS: tuple[ParamSpec, ...] = (
    _row('shaper_type', 'Shaper kind, applied to every mode; custom: the impulse sequence '
         'custom_amplitudes at custom_times_s, as is.', constraints=f'one of {_TYPES}'),
    _row('frequencies_hz', 'Natural frequency of each mode to cancel (not used by custom).',
         constraints=f"at most {MAX_IMPULSES} impulses in all: the product of each mode's "
                     '(zv 2, zvd, mzv and ei 3, zvdd and ei2 4, ei3 5)'),
    _row('damping_ratios', 'Damping ratio of each mode, or one value for all (not used by '
         'custom).',
         constraints='1 or len(frequencies_hz) entries; EI family: see the shaper table'),
    _row('vibration_tolerance', 'EI-family residual-vibration tolerance (hump height).'),
    _row('custom_amplitudes', 'With shaper_type custom: the amplitude of each impulse '
         '(unity gain keeps the final value of a command).',
         constraints=f'finite, any sign, summing to 1 within {UNITY_GAIN_TOL:g}; as many as '
                     f'custom_times_s, at most {MAX_IMPULSES}'),
    _row('custom_times_s', 'With shaper_type custom: the time of each impulse.',
         constraints='from 0, strictly ascending, the last <= max_delay_s; schedule false'),
    _row('enabled', 'Shape commands; false passes them through (bumpless switch).'),
    _row('schedule', 'Time the impulses by the phase the fork turns at the frequencies of the '
         'schedule (flexlink_shaper.scheduled_filter); false: a fixed shaper.'),
    _row('schedule_accelerations_mps2', 'Accelerations of the frequency schedule table.',
         constraints='>= 2 entries, strictly ascending'),
    _row('schedule_frequencies_hz', 'Frequency schedule, row-major: entry i * n_modes + j is '
         'mode j + 1 at schedule_accelerations_mps2[i].',
         constraints='a multiple of len(schedule_accelerations_mps2) entries, '
                     'len(frequencies_hz) columns with schedule; mode 1 strictly decreasing'),
    _row('schedule_velocity_trim', 'On the schedule, keep the velocity exact: correct the '
         "excitation split's surplus and trim what is left once the output settles "
         '(flexlink_shaper.velocity_trim); false: less residual, but the velocity is off after '
         "a move (0.3 % on the paper's Fig. 7 trapezoid, up to 9 % on hard moves)."),
    _row('max_delay_s', 'A shaper lasting longer than this is refused.', read_only=True),
    _row('output_rate_hz', 'Rate of the shaped output while the input is silent (tail).'),
    _row('max_interp_gap_s', 'Larger sample gaps are steps, smaller ones ramps.'),
    _row('qos_depth', 'Queue depth of the command topics (a change re-creates them).'),
    _row('status_rate_hz', 'Rate of the shaper_status messages.'),
    _row('stamp_tolerance_s', "Commands stamped further than this from the node's clock, "
         'ahead or behind, are dropped (another time base, or a fault); 0: no check.'),
    _row('max_abs_command', 'Commands with a component of larger magnitude are dropped (in '
         'the unit of the command), so that no shaped value can overflow.'),
    _row('time_base_reset_count', 'After this many consecutive commands stamped before the '
         'last accepted one, the stream has a new time base (a controller restart): the node '
         'continues on it, bumplessly; 0: never.'),
    _row('executor', 'rclpy executor that spins the node (see scripts/bench_shaper.py).',
         read_only=True, constraints='one of ' + ', '.join(EXECUTORS)),
    _row('command_type', 'Message the node shapes: accel_stamped (geometry_msgs/AccelStamped, '
         'cmd_accel_raw -> cmd_accel), twist_stamped (geometry_msgs/TwistStamped, cmd_vel_raw '
         '-> cmd_vel), twist (geometry_msgs/Twist, cmd_vel_raw -> cmd_vel, stamped on arrival), '
         'float64_multi_array (std_msgs/Float64MultiArray, commands_raw -> commands, stamped on '
         f'arrival; the first message fixes the length, at most {MAX_ARRAY_LENGTH} entries).',
         read_only=True,
         constraints='one of ' + ', '.join(COMMAND_TYPES)),
    _row('shaped_channels', "Channels to shape, separated by commas or spaces: 'linear.x "
         "angular.z' for the twist and accel types, indices into data ('0 2') for arrays; "
         "empty: every channel. The others carry the newest input's value at every output "
         'stamp (the raw command held).', read_only=True),
)

PARAMS_BY_NAME: Mapping[str, ParamSpec] = {spec.name: spec for spec in PARAMS}


def params_yaml(config: ShaperConfig) -> str:
    """Render a parameter file with every parameter of `config` (`PARAMS` order).

    It applies to a shaper_node in any namespace, with ``--params-file`` at start-up or live
    with ``ros2 param load``; see `flexlink_common.param_table.to_yaml`.

    Raises
    ------
    ShaperConfigError
        Never for a validated `config`.
    """
    return to_yaml(PARAMS, {spec.name: getattr(config, spec.name) for spec in PARAMS})
