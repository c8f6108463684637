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
from typing import cast

from flexlink_common.param_table import ParamSpec, ParamValue

from flexlink_sim.beam import BeamModel, BeamSpec
from flexlink_sim.beam_spec import MAX_DAMPING_RATIO, MAX_NUM_MODES
from flexlink_sim.errors import BeamConfigError
from flexlink_sim.validation import checked_int, checked_range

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


def _row(
    name: str,
    description: str,
    unit: str,
    bounds: tuple[float | int, float | int] | None,
    read_only: bool = False,
) -> ParamSpec:
    """Build a `PARAMS` row whose default is the `SimConfig` field default."""
    default = cast(
        ParamValue, next(f.default for f in dataclasses.fields(SimConfig) if f.name == name)
    )
    lower, upper = bounds if bounds is not None else (None, None)
    return ParamSpec(name, default, description, unit, lower, upper, read_only)


PARAMS: tuple[ParamSpec, ...] = (
    _row('length_m', 'Fork length L from the clamped base to the free tip.', 'm', (0.05, 20.0)),
    _row('width_m', 'Section width b.', 'm', (0.001, 1.0)),
    _row('height_m', 'Section height h; 0.0 derives it from kappa.', 'm', (0.0, 0.5)),
    _row(
        'kappa',
        'Deflection ratio: static self-weight tip sag / L (paper eq. 30); used if height_m = 0.',
        '',
        (0.001, 0.3),
    ),
    _row('youngs_modulus_pa', "Young's modulus E.", 'Pa', (1.0e6, 1.0e12)),
    _row('density_kgpm3', 'Density of the fork material.', 'kg/m^3', (1.0, 25000.0)),
    _row('gravity_mps2', 'Gravitational acceleration (lateral load).', 'm/s^2', (0.0, 30.0)),
    _row(
        'payload_kg',
        'Panel mass carried by this fork, uniform on [payload_start_m, L].',
        'kg',
        (0.0, 1000.0),
    ),
    _row(
        'payload_start_m',
        'Inner end of the payload; must be < length_m if payload_kg > 0.',
        'm',
        (0.0, 20.0),
    ),
    _row('num_modes', 'Number of assumed cantilever modes.', '', (1, MAX_NUM_MODES), True),
    _row(
        'modal_damping_ratios',
        'Modal damping ratio per mode, or one value for all.',
        '',
        (0.0, MAX_DAMPING_RATIO),
    ),
    _row(
        'base_mass_kg',
        'Extra rigid mass of the carriage moving with the base.',
        'kg',
        (0.0, 10000.0),
    ),
    _row(
        'publish_rate_hz',
        'Simulation step and link_state publication rate.',
        'Hz',
        (1.0, 10000.0),
        True,
    ),
    _row(
        'command_timeout_s',
        'Without a command for this long, the base acceleration is 0.',
        's',
        (0.001, 60.0),
    ),
    _row(
        'input_delay_s',
        'The physics runs this far behind the published clock, so that stamped commands '
        'arrive before their stamp is simulated; live (a raise holds the physics, a cut lets '
        'it catch up; the published clock never runs back).',
        's',
        (0.0, 1.0),
    ),
    _row('real_time_factor', 'Simulated seconds per wall-clock second.', '', (0.01, 100.0)),
    _row(
        'max_abs_accel_mps2',
        'Commands with a larger |acceleration| are dropped as absurd.',
        'm/s^2',
        (0.1, 1000.0),
    ),
    _row('publish_clock', 'Publish simulated time on /clock.', '', None, True),
    _row(
        'lockstep',
        'With publish_clock: simulate no further than the newest command stamp (waiting for '
        'the first one as long as it takes), so that the run does not depend on the machine '
        'speed.',
        '',
        None,
        True,
    ),
    _row(
        'lockstep_timeout_s',
        'Wall time without a new command, once commands came, after which lockstep lets the '
        'simulation run on (the stream has ended).',
        's',
        (0.01, 60.0),
    ),
    _row(
        'clock_rate_hz',
        'Rate of /clock in simulated time with publish_clock; timers on simulated time fire '
        'at this resolution.',
        'Hz',
        (1.0, 10000.0),
        True,
    ),
    _row(
        'stamp_tolerance_s',
        "Commands stamped further than this from the node's clock, ahead or behind, are "
        'dropped (another time base, or a fault); 0: no check.',
        's',
        (0.0, 3600.0),
    ),
    _row(
        'command_type',
        'Axial command the node takes: accel_stamped (cmd_accel, linear.x), twist_stamped '
        '(cmd_vel, linear.x differentiated: the finite difference of consecutive stamped '
        'velocities, applied over the interval between them), joint_trajectory '
        '(joint_trajectory, trajectory_msgs/JointTrajectory: the accelerations of axis_joint '
        "at each point's time_from_start after the header stamp, each held to the next).",
        '',
        None,
        True,
    ),
    _row('axis_joint', "Joint of a joint_trajectory that is the fork's axis.", '', None, True),
)

#: The values of ``command_type``.
COMMAND_TYPES = ('accel_stamped', 'twist_stamped', 'joint_trajectory')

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
    """Return `value` normalised to the type of `param.default`, within its bounds.

    Raises
    ------
    BeamConfigError
        If the type is wrong, the value is not finite, or it is out of bounds.
    """
    if isinstance(param.default, str):
        if not isinstance(value, str) or not value:
            msg = f'{param.name} must be a non-empty string, got {value!r}'
            raise BeamConfigError(msg)
        if param.name == 'command_type' and value not in COMMAND_TYPES:
            msg = f'command_type must be one of {COMMAND_TYPES}, got {value!r}'
            raise BeamConfigError(msg)
        return value
    if isinstance(param.default, bool):
        if not isinstance(value, bool):
            msg = f'{param.name} must be a bool, got {value!r}'
            raise BeamConfigError(msg)
        return value
    if isinstance(param.default, int):
        return checked_int(
            param.name, value, at_least=_int(param.min_value), at_most=_int(param.max_value)
        )
    if isinstance(param.default, tuple):
        if isinstance(value, (str, bytes)) or not isinstance(value, Iterable):
            msg = f'{param.name} must be a sequence of numbers, got {value!r}'
            raise BeamConfigError(msg)
        items = tuple(_checked_float(param, item) for item in value)
        if not items:
            msg = f'{param.name} must hold at least one value, got {value!r}'
            raise BeamConfigError(msg)
        return items
    return _checked_float(param, value)


def _int(bound: float | int | None) -> int | None:
    """Return an integer bound, or None."""
    return None if bound is None else int(bound)


def _checked_float(param: ParamSpec, value: object) -> float:
    """Return `value` as a float within the inclusive bounds of `param`.

    Raises
    ------
    BeamConfigError
        If the value is not a finite number within the bounds.
    """
    return checked_range(
        param.name, value, param.unit, at_least=param.min_value, at_most=param.max_value
    )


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
    return SimConfig(**params)  # type: ignore[arg-type]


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
