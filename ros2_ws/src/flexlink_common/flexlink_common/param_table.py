"""One table per node describes its parameters: the single source of truth.

Declarations, descriptors, the ``config/*.yaml`` defaults and the README tables all derive from
a tuple of :class:`ParamSpec`. Pure: no rclpy here; the ROS side is ``ros_params``. A row's
range is a `flexlink_common.validation.Bounds`, the one bounds type of the suite.
"""

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import MISSING, dataclass, fields
from typing import Any, TypeVar, cast

from flexlink_common.errors import FlexlinkError
from flexlink_common.validation import Bounds, checked

#: Python types a parameter value may have; lists are DOUBLE_ARRAY parameters.
ParamValue = bool | int | float | str | tuple[float, ...]
C = TypeVar('C')


@dataclass(frozen=True)
class ParamSpec:
    """One node parameter.

    Attributes
    ----------
    name : str
        Parameter name, equal to the config dataclass field; carries its unit suffix.
    default : bool, int, float, str or tuple of float
        Default value; its Python type fixes the ROS parameter type (write floats as ``5.0``).
    description : str
        One line.
    unit : str
        Unit of the value ('' if dimensionless or not a quantity).
    min_value, max_value : float or int, optional
        Inclusive bounds (per element for arrays); rclpy enforces them for scalars through
        the descriptor before any callback, the core's validation for arrays.
    min_open : bool
        True if ``min_value`` itself is excluded (a rate > 0): the descriptor's range, which is
        always closed, still includes it, and the configuration's check refuses it.
    read_only : bool
        True for what cannot change after start-up (mode count, time base, safety limits).
    constraints : str
        Further rules, in words, checked by the core's validation (shown in descriptors);
        for a row with ``choices`` and none given: ``'one of a, b'``.
    choices : tuple of str
        The values a string parameter may take (`check_table` holds a config to them); empty
        for any value.
    """

    name: str
    default: ParamValue
    description: str
    unit: str = ''
    min_value: float | int | None = None
    max_value: float | int | None = None
    read_only: bool = False
    constraints: str = ''
    min_open: bool = False
    choices: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.choices and not self.constraints:
            object.__setattr__(self, 'constraints', 'one of ' + ', '.join(self.choices))

    @property
    def summary(self) -> str:
        """The description with the unit appended, as descriptors and docs show it."""
        return f'{self.description} [{self.unit}]' if self.unit else self.description

    @property
    def bounds(self) -> Bounds | None:
        """The allowed range of the value (of every element for arrays); None if unbounded."""
        if self.min_value is None and self.max_value is None:
            return None
        return Bounds(-math.inf if self.min_value is None else self.min_value,
                      math.inf if self.max_value is None else self.max_value,
                      low_open=self.min_value is not None and self.min_open,
                      unit=self.unit or '-')


def field_defaults(config_type: type) -> dict[str, ParamValue]:
    """Map the fields of a config dataclass to their defaults, to build its PARAMS rows from.

    Raises
    ------
    TypeError
        If a field has no plain default (a parameter always has one).
    """
    out: dict[str, ParamValue] = {}
    for f in fields(config_type):
        if f.default is MISSING:
            msg = f'{config_type.__name__}.{f.name} needs a default to be a parameter'
            raise TypeError(msg)
        out[f.name] = cast(ParamValue, f.default)
    return out


def table_mismatches(table: Sequence[ParamSpec], config_type: type) -> list[str]:
    """Say where a PARAMS table disagrees with its config dataclass; empty if nowhere.

    A table must name the dataclass's fields in their order, with the same defaults of the same
    Python types (rclpy types a parameter by its default: ``5`` would declare an integer where
    the field holds ``5.0``), float elements in array defaults, and a description in every row.
    """
    found = []
    names, field_names = [spec.name for spec in table], [f.name for f in fields(config_type)]
    if names != field_names:
        found.append(f'names {names} differ from the fields {field_names}')
    field_default = {f.name: f.default for f in fields(config_type)}
    for spec in table:
        default = field_default.get(spec.name, MISSING)
        if default is MISSING:
            continue
        if type(spec.default) is not type(default) or spec.default != default:
            found.append(f'{spec.name}: default {spec.default!r}, the field {default!r}')
        if isinstance(spec.default, tuple) and not all(type(v) is float for v in spec.default):
            found.append(f'{spec.name}: default {spec.default!r} is not of floats')
        if not spec.description:
            found.append(f'{spec.name}: no description')
    return found


def check_bounds(table: Iterable[ParamSpec], config: object,
                 error: type[FlexlinkError]) -> None:
    """Check every bounded scalar number of ``config`` against its row's `ParamSpec.bounds`.

    A row is a scalar number by its default's type, so a value of another type (a string
    where a number belongs) is refused, not passed over.

    Raises
    ------
    FlexlinkError
        Of class ``error``, naming the parameter, its range, unit and value, if a bounded
        value is not a finite number or out of range (`flexlink_common.validation.checked`).
    """
    for spec in table:
        bounds = spec.bounds
        if isinstance(spec.default, bool | str | tuple) or bounds is None:
            continue
        checked(spec.name, getattr(config, spec.name), bounds, error)


def check_table(table: Iterable[ParamSpec], config: object,
                error: type[FlexlinkError]) -> None:
    """Check every value of ``config`` against its row: its ``choices``, then its bounds.

    The one validation a config's ``__post_init__`` runs for what its table states; checks
    across fields stay with the config.

    Raises
    ------
    FlexlinkError
        Of class ``error``, naming the parameter, if a value is not one of its row's
        ``choices`` (``'executor must be one of ('events', ...), got 'x''``) or is out of its
        bounds (`check_bounds`).
    """
    rows = tuple(table)
    for spec in rows:
        value = getattr(config, spec.name)
        if spec.choices and value not in spec.choices:
            msg = f'{spec.name} must be one of {spec.choices}, got {value!r}'
            raise error(msg)
    check_bounds(rows, config, error)


def config_from(config_type: Callable[..., C], values: Mapping[str, object]) -> C:
    """Build a config of ``config_type`` from parameter values by field name.

    Statically a value is only a parameter value: which field type a name has is known at run
    time only. At run time the types agree where the values come from a node's declared
    parameters (rclpy refuses an override of another type than the declared default's), and
    the config's ``__post_init__`` checks what it must (ranges; types of values read from
    files). This is the one place where the values' static type is widened to the fields'.

    Raises
    ------
    FlexlinkError
        Whatever the config's checks raise for a bad value.
    TypeError
        If a name is not a field of ``config_type``.
    """
    return config_type(**values)


def defaults(table: Iterable[ParamSpec]) -> dict[str, ParamValue]:
    """Map parameter names to their defaults."""
    return {spec.name: spec.default for spec in table}


def normalise(table: Sequence[ParamSpec], values: Mapping[str, Any]) -> dict[str, ParamValue]:
    """Keep only the table's names and turn sequences into tuples (the config's array type).

    Names that are not in the table are ignored: other parts of a node may own them (rclpy's
    ``add_on_set_parameters_callback`` docstring asks not to reject unknown names).
    """
    names = {spec.name for spec in table}
    out: dict[str, ParamValue] = {}
    for name, value in values.items():
        if name not in names:
            continue
        out[name] = tuple(value) if isinstance(value, list | tuple) else value
    return out


#: The key of a parameter file that applies to a node of any name in any namespace. rcl's
#: ``--params-file`` applies a key only if it is the node's fully qualified name or a wildcard
#: (``/arm/shaper_node``, ``/**``); a bare ``shaper_node:`` matches only a node at ``/``.
#: ``ros2 param load`` (rclpy's ``load_parameter_file(..., use_wildcard=True)``) reads it too.
ANY_NODE_KEY = '/**'


def to_yaml(table: Sequence[ParamSpec], values: Mapping[str, ParamValue] | None = None,
            key: str = ANY_NODE_KEY) -> str:
    """Render a parameter file for ``--params-file`` and ``ros2 param load``.

    Every parameter of ``table`` is written in table order, with ``values`` where given and
    the defaults otherwise. A read-only parameter at its default is written as a comment:
    ``ros2 param load`` sends a file as one non-atomic request in which every read-only entry
    fails, so a file meant for a running node holds none, and the comment shows the line to
    uncomment for a start-up file. A read-only parameter that ``values`` sets to another value
    is written: it takes a (re)start with the file. A node without live parameters takes its
    file only at start-up, so there every parameter is written.
    """
    values = {} if values is None else values
    live = any(not spec.read_only for spec in table)
    lines = [f'{key}:', '  ros__parameters:']
    for spec in table:
        value = values.get(spec.name, spec.default)
        lines.append(f'    # {spec.summary}')
        line = f'{spec.name}: {_yaml_value(value)}'
        if live and spec.read_only and _same(value, spec.default):
            lines.append(f'    # {line}  (read-only: set at start-up)')
        else:
            lines.append(f'    {line}')
    return '\n'.join(lines) + '\n'


def _same(a: ParamValue, b: ParamValue) -> bool:
    if isinstance(a, tuple) or isinstance(b, tuple):
        return isinstance(a, tuple) and isinstance(b, tuple) and \
            [float(v) for v in a] == [float(v) for v in b]
    return type(a) is type(b) and a == b


def markdown_table(table: Sequence[ParamSpec]) -> str:
    """Render the README's parameter table."""
    rows = ['| parameter | default | range | live | description |', '|---|---|---|---|---|']
    for spec in table:
        lo = '' if spec.min_value is None else repr(spec.min_value)
        hi = '' if spec.max_value is None else repr(spec.max_value)
        left = '(' if spec.min_open else '['
        span = spec.constraints or (f'{left}{lo}, {hi}]' if (lo or hi) else '')
        live = 'no' if spec.read_only else 'yes'
        rows.append(f'| `{spec.name}` | `{_yaml_value(spec.default)}` | {span} | {live} '
                    f'| {spec.summary} |')
    return '\n'.join(rows) + '\n'


def override_args(values: Mapping[str, ParamValue]) -> list[str]:
    """Return the ``--ros-args`` overrides ``-p name:=value`` that set ``values``.

    rcl reads each value as YAML, so a string is quoted: one that reads as a number, a bool or
    a mapping (``123``, ``true``, ``a: b``) stays the string it is, as in a parameter file.
    """
    return [arg for name, value in values.items()
            for arg in ('-p', f'{name}:={_yaml_value(value)}')]


def _yaml_value(value: ParamValue) -> str:
    """Return ``value`` as a YAML scalar or flow list; a string single-quoted."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, str):
        return "'" + value.replace("'", "''") + "'"
    if isinstance(value, tuple):
        return '[' + ', '.join(repr(float(v)) for v in value) + ']'
    return repr(value)
