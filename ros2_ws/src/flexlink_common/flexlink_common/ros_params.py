"""A node's parameters from its :class:`~flexlink_common.param_table.ParamSpec` table.

`declare_table` declares them with their descriptors; `LiveParameters` takes live changes the
way the stock tools send them (see its docstring).
"""

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Generic, TypeVar

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rcl_interfaces.srv import SetParameters, SetParametersAtomically
from rclpy.node import Node
from rclpy.parameter import Parameter

from flexlink_common.errors import FlexlinkError
from flexlink_common.param_table import ParamSpec, ParamValue, normalise

_TYPES: dict[type, int] = {
    bool: ParameterType.PARAMETER_BOOL,
    int: ParameterType.PARAMETER_INTEGER,
    float: ParameterType.PARAMETER_DOUBLE,
    str: ParameterType.PARAMETER_STRING,
    tuple: ParameterType.PARAMETER_DOUBLE_ARRAY,
}


def descriptor(spec: ParamSpec) -> ParameterDescriptor:
    """Describe one parameter: type, description, range and read-only flag."""
    desc = ParameterDescriptor(name=spec.name, type=_TYPES[type(spec.default)],
                               description=spec.summary, read_only=spec.read_only,
                               additional_constraints=spec.constraints)
    if spec.min_value is not None or spec.max_value is not None:
        if isinstance(spec.default, float):
            desc.floating_point_range = [FloatingPointRange(
                from_value=float('-inf') if spec.min_value is None else float(spec.min_value),
                to_value=float('inf') if spec.max_value is None else float(spec.max_value))]
        elif isinstance(spec.default, int) and not isinstance(spec.default, bool):
            desc.integer_range = [IntegerRange(
                from_value=-2**63 if spec.min_value is None else int(spec.min_value),
                to_value=2**63 - 1 if spec.max_value is None else int(spec.max_value),
                step=1)]
    return desc


def declare_table(node: Node, table: Sequence[ParamSpec]) -> dict[str, ParamValue]:
    """Declare every parameter of ``table`` (overrides applied) and return their values."""
    params = node.declare_parameters('', [
        (spec.name, list(spec.default) if isinstance(spec.default, tuple) else spec.default,
         descriptor(spec))
        for spec in table])
    return normalise(table, {p.name: p.value for p in params})


def changes(table: Sequence[ParamSpec], params: Sequence[Parameter]) -> dict[str, Any]:
    """Return the changes of a set-parameters request that belong to ``table``."""
    return normalise(table, {p.name: p.value for p in params})


_Config = TypeVar('_Config')


@dataclass
class _Request:
    """One non-atomic SetParameters request while rclpy applies it entry by entry."""

    candidate: Any  # the configuration the request leads to, or None
    reason: str  # why the request as a whole is refused ('' if it is not)
    changes: dict[str, Any]  # what its entries valid on their own set
    applied: dict[str, Any] = field(default_factory=dict)


class LiveParameters(Generic[_Config]):
    """Live changes of a node's parameter table, with the stock tools' semantics.

    A configuration is a validated, immutable object built from the table's values; ``make``
    builds a new one from the current one and a mapping of changes (raising a FlexlinkError
    that names the parameter if the values or their combination are invalid), ``check``
    checks one value on its own (type, finiteness, bounds), and ``apply(old, new)`` puts a new
    configuration in force. Every change is built, and so designed, once.

    - ``set_parameters_atomically`` (one on-set call for the whole list): the combination is
      validated as a whole and committed, or refused with the reason.
    - ``SetParameters``, the request of ``ros2 param set`` and of ``ros2 param load`` (rclpy's
      ``load_parameter_file``), is not atomic: rclpy applies it one entry at a time, calling
      the callbacks once per entry, so a file whose entries are only consistent together (a
      frequency table that changes size with its mode count) could never pass entry by entry.
      Here the whole request is validated first: an entry wrong on its own is refused with its
      reason; the others are accepted if, together, they make a valid configuration, which is
      committed once when the request ends, and refused with that reason otherwise, so no
      half-applied state is ever in force. A single ``ros2 param set`` is a request of one
      entry: validated as before.
    - Integers for a double (``ros2 param set ... 1``, ``[1, 2]`` or a YAML ``1``) are taken as
      that double (the pre-set callback converts them); other wrong types are refused by rclpy.
    - Every refused entry of a request through the parameter services, rclpy's own refusals
      (type, range, read-only, undeclared) included, is counted in ``refused``, logged, kept in
      ``last_refusal`` and passed to ``on_refusal``.

    The request boundaries are the parameter services' callbacks, wrapped here (rclpy offers
    no per-request hook: its SetParameters service calls ``set_parameters_atomically`` once per
    entry).
    """

    def __init__(self, node: Node, table: Sequence[ParamSpec], config: _Config,
                 make: Callable[[_Config, Mapping[str, Any]], _Config],
                 check: Callable[[str, object], object],
                 apply: Callable[[_Config, _Config], None],
                 on_refusal: Callable[[str], None] | None = None) -> None:
        self.config = config
        self._on_refusal = on_refusal
        self.refused = 0
        self.last_refusal = ''
        self._node, self._make, self._check, self._apply = node, make, check, apply
        self._specs = {spec.name: spec for spec in table}
        self._request: _Request | None = None
        self._validated: tuple[dict[str, Any], _Config] | None = None
        node.add_pre_set_parameters_callback(self._coerce)
        node.add_on_set_parameters_callback(self._on_set)
        node.add_post_set_parameters_callback(self._post_set)
        for srv in node.services:
            if srv.srv_type is SetParameters:
                srv.callback = self._wrap(srv.callback, self._serve)
            elif srv.srv_type is SetParametersAtomically:
                srv.callback = self._wrap(srv.callback, self._serve_atomically)

    # -- the services' requests
    @staticmethod
    def _wrap(inner: Callable[[Any, Any], Any], outer: Callable[..., Any]) -> Callable[..., Any]:
        return lambda request, response: outer(inner, request, response)

    def _serve(self, inner: Callable[[Any, Any], Any], request: Any, response: Any) -> Any:
        entries = [self._coerced(Parameter.from_parameter_msg(p)) for p in request.parameters]
        self._request = self._plan(entries)
        try:
            response = inner(request, response)
        finally:
            done, self._request = self._request, None
        for entry, result in zip(entries, response.results, strict=False):
            if not result.successful:
                self._count_refusal(entry.name, result.reason)
        if done.applied:
            self._commit(done.applied, done.candidate if done.applied == done.changes else None)
        return response

    def _serve_atomically(self, inner: Callable[[Any, Any], Any], request: Any,
                          response: Any) -> Any:
        response = inner(request, response)
        if not response.result.successful:
            names = ', '.join(p.name for p in request.parameters)
            self._count_refusal(names, response.result.reason)
        return response

    def _plan(self, entries: Sequence[Parameter]) -> _Request:
        """Validate a non-atomic request as a whole, before rclpy applies its entries."""
        changes: dict[str, Any] = {}
        for entry in entries:
            spec = self._specs.get(entry.name)
            if spec is None or spec.read_only or entry.type_ != _PARAMETER_TYPE[type(
                    spec.default)] or self._alone(entry) is not None:
                continue  # refused on its own (by rclpy or by _on_set), with its own reason
            changes[entry.name] = _value(entry)
        if not changes:
            return _Request(None, '', changes)
        try:
            return _Request(self._make(self.config, changes), '', changes)
        except FlexlinkError as err:
            return _Request(None, f'{err} (refused with the other entries of its request: '
                            f'{", ".join(changes)})', changes)

    def _count_refusal(self, name: str, reason: str) -> None:
        self.refused += 1
        self.last_refusal = f'parameter change refused: {name}: {reason}'
        self._node.get_logger().warning(f'{self.last_refusal} ({self.refused} so far)')
        if self._on_refusal is not None:
            self._on_refusal(self.last_refusal)

    # -- rclpy's callbacks
    def _coerce(self, params: list[Parameter]) -> list[Parameter]:
        return [self._coerced(p) for p in params]

    def _coerced(self, param: Parameter) -> Parameter:
        spec = self._specs.get(param.name)
        if spec is None:
            return param
        if isinstance(spec.default, float) and param.type_ == Parameter.Type.INTEGER:
            return Parameter(param.name, Parameter.Type.DOUBLE, float(param.value))
        if isinstance(spec.default, tuple) and param.type_ == Parameter.Type.INTEGER_ARRAY:
            return Parameter(param.name, Parameter.Type.DOUBLE_ARRAY,
                             [float(v) for v in param.value])
        return param

    def _alone(self, param: Parameter) -> str | None:
        try:
            self._check(param.name, _value(param))
        except FlexlinkError as err:
            return str(err)
        return None

    def _on_set(self, params: list[Parameter]) -> SetParametersResult:
        mine = [p for p in params if p.name in self._specs]
        for param in mine:
            reason = self._alone(param)
            if reason is not None:
                return SetParametersResult(successful=False, reason=reason)
        if self._request is not None:
            if self._request.reason and mine:
                return SetParametersResult(successful=False, reason=self._request.reason)
            return SetParametersResult(successful=True)
        changes = {p.name: _value(p) for p in mine}
        try:
            self._validated = (changes, self._make(self.config, changes))
        except FlexlinkError as err:
            self._validated = None
            return SetParametersResult(successful=False, reason=str(err))
        return SetParametersResult(successful=True)

    def _post_set(self, params: list[Parameter]) -> None:
        changes = {p.name: _value(p) for p in params if p.name in self._specs}
        if not changes:
            return
        if self._request is not None:
            self._request.applied.update(changes)
            return
        validated, self._validated = self._validated, None
        self._commit(changes, validated[1] if validated and validated[0] == changes else None)

    def _commit(self, changes: Mapping[str, Any], built: _Config | None) -> None:
        try:
            new = self._make(self.config, changes) if built is None else built
        except FlexlinkError as err:  # validated before rclpy set them: not expected
            self._node.get_logger().error(f'parameters set but not in force: {err}')
            return
        old, self.config = self.config, new
        if new != old:
            self._apply(old, new)


_PARAMETER_TYPE: dict[type, Parameter.Type] = {
    bool: Parameter.Type.BOOL, int: Parameter.Type.INTEGER, float: Parameter.Type.DOUBLE,
    str: Parameter.Type.STRING, tuple: Parameter.Type.DOUBLE_ARRAY}


def _value(param: Parameter) -> Any:
    """Return a parameter's value as the config holds it (arrays as tuples)."""
    value = param.value
    return tuple(value) if isinstance(value, list | tuple) or hasattr(value, 'tolist') else value
