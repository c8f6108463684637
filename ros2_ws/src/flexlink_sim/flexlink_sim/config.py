"""Simulator configuration: one `SimConfig` and the `PARAMS` table the ROS node declares.

`SimConfig` holds the defaults; `PARAMS` holds, for every field and in the same order, the
description, unit, bounds and read-only flag (one table per node). Bounds are inclusive so that the
node can pass them unchanged to ``FloatingPointRange`` / ``IntegerRange``; for
`modal_damping_ratios` (a double array) they bound each element. Validation runs once, in
``SimConfig.__post_init__``: the table's bounds first, then the beam model's own checks
(`BeamSpec`), so an override that the model would refuse is refused here.
"""

import dataclasses
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from types import SimpleNamespace

from flexlink_common.param_table import (
    ParamSpec,
    ParamValue,
    check_table,
    config_from,
    field_defaults,
)
from flexlink_common.validation import Bounds, checked, checked_int

from flexlink_sim.beam import BeamModel, BeamSpec
from flexlink_sim.beam_spec import MAX_DAMPING_RATIO, MAX_NUM_MODES
from flexlink_sim.errors import BeamConfigError

#: Beam defaults come from the model (the paper's values), so they are written once.
_BEAM_DEFAULTS = BeamSpec()


@dataclass(frozen=True)
class SimConfig:
    """Every physical and simulation parameter of the simulator node.

    Beam fields (`length_m` ... `modal_damping_ratios`, `base_mass_kg`) mean exactly what the
    same `BeamSpec` fields mean; see `PARAMS` for descriptions, units and bounds.

    Raises
    ------
    BeamConfigError
        On construction, if a value has the wrong type, is not finite, is outside the
        `PARAMS` bounds, or is refused by `BeamSpec`; the message starts with the field name.
    """

    length_m: float = _BEAM_DEFAULTS.length_m
    width_m: float = _BEAM_DEFAULTS.width_m
    height_m: float = _BEAM_DEFAULTS.height_m
    kappa: float = _BEAM_DEFAULTS.kappa
    youngs_modulus_pa: float = _BEAM_DEFAULTS.youngs_modulus_pa
    density_kgpm3: float = _BEAM_DEFAULTS.density_kgpm3
    gravity_mps2: float = _BEAM_DEFAULTS.gravity_mps2
    payload_kg: float = _BEAM_DEFAULTS.payload_kg
    payload_start_m: float = _BEAM_DEFAULTS.payload_start_m
    num_modes: int = _BEAM_DEFAULTS.num_modes
    modal_damping_ratios: tuple[float, ...] = _BEAM_DEFAULTS.modal_damping_ratios
    base_mass_kg: float = _BEAM_DEFAULTS.base_mass_kg
    publish_rate_hz: float = 500.0
    command_timeout_s: float = 0.1
    input_delay_s: float = 0.01
    real_time_factor: float = 1.0
    max_abs_accel_mps2: float = 50.0
    publish_clock: bool = False
    lockstep: bool = False
    lockstep_timeout_s: float = 0.5
    clock_rate_hz: float = 100.0
    # a command path delays by milliseconds; a stamp a second off is on another time base
    # (wall time into a simulator that publishes /clock) or a fault
    stamp_tolerance_s: float = 1.0
    command_type: str = 'accel_stamped'  # what the node has always taken
    axis_joint: str = 'fork_axis'  # the fork's axial joint in a JointTrajectory

    def __post_init__(self) -> None:
        for param in PARAMS:
            value = _checked_value(param, getattr(self, param.name))
            object.__setattr__(self, param.name, value)
        beam_spec_from_config(self)


#: The values of ``command_type``.
COMMAND_TYPES = ('accel_stamped', 'twist_stamped', 'joint_trajectory')

_DEFAULTS = field_defaults(SimConfig)

PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec('length_m', _DEFAULTS['length_m'],
              'Fork length L from the clamped base to the free tip.', 'm', 0.05, 20.0),
    ParamSpec('width_m', _DEFAULTS['width_m'], 'Section width b.', 'm', 0.001, 1.0),
    ParamSpec('height_m', _DEFAULTS['height_m'], 'Section height h; 0.0 derives it from kappa.',
              'm', 0.0, 0.5),
    ParamSpec('kappa', _DEFAULTS['kappa'],
              'Deflection ratio: static self-weight tip sag / L (paper eq. 30); used if '
              'height_m = 0.', '', 0.001, 0.3),
    ParamSpec('youngs_modulus_pa', _DEFAULTS['youngs_modulus_pa'], "Young's modulus E.", 'Pa',
              1.0e6, 1.0e12),
    ParamSpec('density_kgpm3', _DEFAULTS['density_kgpm3'], 'Density of the fork material.',
              'kg/m^3', 1.0, 25000.0),
    ParamSpec('gravity_mps2', _DEFAULTS['gravity_mps2'],
              'Gravitational acceleration (lateral load).', 'm/s^2', 0.0, 30.0),
    ParamSpec('payload_kg', _DEFAULTS['payload_kg'],
              'Panel mass carried by this fork, uniform on [payload_start_m, L].', 'kg',
              0.0, 1000.0),
    ParamSpec('payload_start_m', _DEFAULTS['payload_start_m'],
              'Inner end of the payload; must be < length_m if payload_kg > 0.', 'm',
              0.0, 20.0),
    ParamSpec('num_modes', _DEFAULTS['num_modes'], 'Number of assumed cantilever modes.', '',
              1, MAX_NUM_MODES, read_only=True),
    ParamSpec('modal_damping_ratios', _DEFAULTS['modal_damping_ratios'],
              'Modal damping ratio per mode, or one value for all.', '',
              0.0, MAX_DAMPING_RATIO),
    ParamSpec('base_mass_kg', _DEFAULTS['base_mass_kg'],
              'Extra rigid mass of the carriage moving with the base.', 'kg', 0.0, 10000.0),
    ParamSpec('publish_rate_hz', _DEFAULTS['publish_rate_hz'],
              'Simulation step and link_state publication rate.', 'Hz', 1.0, 10000.0,
              read_only=True),
    ParamSpec('command_timeout_s', _DEFAULTS['command_timeout_s'],
              'Without a command for this long, the base acceleration is 0.', 's',
              0.001, 60.0),
    ParamSpec('input_delay_s', _DEFAULTS['input_delay_s'],
              'The physics runs this far behind the published clock, so that stamped '
              'commands arrive before their stamp is simulated; live (a raise holds the '
              'physics, a cut lets it catch up; the published clock never runs back).', 's',
              0.0, 1.0),
    ParamSpec('real_time_factor', _DEFAULTS['real_time_factor'],
              'Simulated seconds per wall-clock second.', '', 0.01, 100.0),
    ParamSpec('max_abs_accel_mps2', _DEFAULTS['max_abs_accel_mps2'],
              'Commands with a larger |acceleration| are dropped as absurd.', 'm/s^2',
              0.1, 1000.0),
    ParamSpec('publish_clock', _DEFAULTS['publish_clock'], 'Publish simulated time on /clock.',
              read_only=True),
    ParamSpec('lockstep', _DEFAULTS['lockstep'],
              'With publish_clock: simulate no further than the newest command stamp '
              '(waiting for the first one as long as it takes), so that the run does not '
              'depend on the machine speed.', read_only=True),
    ParamSpec('lockstep_timeout_s', _DEFAULTS['lockstep_timeout_s'],
              'Wall time without a new command, once commands came, after which lockstep '
              'lets the simulation run on (the stream has ended).', 's', 0.01, 60.0),
    ParamSpec('clock_rate_hz', _DEFAULTS['clock_rate_hz'],
              'Rate of /clock in simulated time with publish_clock; timers on simulated time '
              'fire at this resolution.', 'Hz', 1.0, 10000.0, read_only=True),
    ParamSpec('stamp_tolerance_s', _DEFAULTS['stamp_tolerance_s'],
              "Commands stamped further than this from the node's clock, ahead or behind, are "
              'dropped (another time base, or a fault); 0: no check.', 's', 0.0, 3600.0),
    ParamSpec('command_type', _DEFAULTS['command_type'],
              'Axial command the node takes: accel_stamped (cmd_accel, linear.x), '
              'twist_stamped (cmd_vel, linear.x differentiated: the finite difference of '
              'consecutive stamped velocities, applied over the interval between them), '
              'joint_trajectory (joint_trajectory, trajectory_msgs/JointTrajectory: the '
              "accelerations of axis_joint at each point's time_from_start after the header "
              'stamp, each held to the next).', read_only=True, choices=COMMAND_TYPES),
    ParamSpec('axis_joint', _DEFAULTS['axis_joint'],
              "Joint of a joint_trajectory that is the fork's axis.", read_only=True),
)

PARAMS_BY_NAME: Mapping[str, ParamSpec] = {param.name: param for param in PARAMS}


def check_field(name: str, value: object) -> ParamValue:
    """Return one field's value normalised, checked on its own: type, finiteness, bounds.

    What depends on other fields (the beam's consistency) is checked by `SimConfig` itself.

    Raises
    ------
    BeamConfigError
        Naming the field, if the value is wrong on its own or `name` is not a field.
    """
    param = PARAMS_BY_NAME.get(name)
    if param is None:
        msg = f'unknown simulator parameter {name!r}; known: {list(PARAMS_BY_NAME)}'
        raise BeamConfigError(msg)
    return _checked_value(param, value)


def _checked_value(param: ParamSpec, value: object) -> ParamValue:
    """Return `value` normalised to the type of `param.default`, within its row's range.

    Strings must be non-empty and one of the row's ``choices`` if it has some; numbers are
    held to the row's `ParamSpec.bounds` (`flexlink_common.validation.checked`), each
    element of the double array too, which holds at most `MAX_NUM_MODES` (one per mode).

    Raises
    ------
    BeamConfigError
        If the type is wrong, the value is not finite, or it is out of range.
    """
    default, name = param.default, param.name
    if isinstance(default, str):
        if not isinstance(value, str) or not value:
            msg = f'{name} must be a non-empty string, got {value!r}'
            raise BeamConfigError(msg)
        check_table([param], SimpleNamespace(**{name: value}), BeamConfigError)
        return value
    if isinstance(default, bool):
        if not isinstance(value, bool):
            msg = f'{name} must be a bool, got {value!r}'
            raise BeamConfigError(msg)
        return value
    if isinstance(default, int):
        return checked_int(name, value, param.bounds, BeamConfigError)
    bounds = param.bounds or Bounds.of(param.unit)
    if isinstance(default, tuple):
        if isinstance(value, str | bytes) or not isinstance(value, Iterable):
            msg = f'{name} must be a sequence of numbers, got {value!r}'
            raise BeamConfigError(msg)
        values = tuple(value)
        if len(values) > MAX_NUM_MODES:  # one per mode at most: refused before each is checked
            msg = (f'{name} must hold at most {MAX_NUM_MODES} values (one per mode), '
                   f'got {len(values)}')
            raise BeamConfigError(msg)
        # every element under the parameter's own name, as the node reports it
        items = tuple(checked(name, item, bounds, BeamConfigError) for item in values)
        if not items:
            msg = f'{name} must hold at least one value, got {value!r}'
            raise BeamConfigError(msg)
        return items
    return checked(name, value, bounds, BeamConfigError)


def config_from_params(params: Mapping[str, object]) -> SimConfig:
    """Build a validated `SimConfig` from parameter values; missing names keep defaults.

    Parameters
    ----------
    params : Mapping of str to object
        Parameter name -> value, e.g. from the node's parameters. Ints are accepted for float
        parameters; any sequence of numbers for `modal_damping_ratios`.

    Returns
    -------
    SimConfig
        The validated configuration.

    Raises
    ------
    BeamConfigError
        If a name is unknown or a value is invalid; the message starts with the name.
    """
    for name in params:
        if name not in PARAMS_BY_NAME:
            msg = f'{name}: unknown simulator parameter; known: {", ".join(PARAMS_BY_NAME)}'
            raise BeamConfigError(msg)
    return config_from(SimConfig, params)


def beam_spec_from_config(config: SimConfig) -> BeamSpec:
    """Return the `BeamSpec` of the fork described by `config`.

    Raises
    ------
    BeamConfigError
        If the beam fields are inconsistent (e.g. payload_start_m >= length_m with a payload).
    """
    beam_fields = {f.name for f in dataclasses.fields(BeamSpec)}
    return BeamSpec(**{name: getattr(config, name) for name in beam_fields})


def beam_model_from_config(config: SimConfig) -> BeamModel:
    """Build the validated beam model of `config` (matrices, critical acceleration).

    Raises
    ------
    BeamConfigError
        If the beam fields are inconsistent.
    """
    return BeamModel(beam_spec_from_config(config))
