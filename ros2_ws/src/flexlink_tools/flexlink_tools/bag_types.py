"""Message definitions and RIHS01 hashes for the bags flexlink writes (pure: no rclpy).

The base is rosbags' Jazzy typestore (std_msgs, geometry_msgs, rosgraph_msgs, ...). Types of
other packages (flexlink_msgs) are registered from the ``.msg`` files the package installs,
found through the ament index as ``ros2 interface show`` finds them, never from a copy.
"""

import functools
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.interfaces import Nodetype
from rosbags.typesys import Stores, TypesysError, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from flexlink_tools.errors import BagError

#: ROS 2 distribution whose standard types the base typestore holds.
BASE_STORE = Stores.ROS2_JAZZY


@dataclass(frozen=True)
class TypeInfo:
    """What a bag stores about a message type.

    Attributes
    ----------
    msgtype : str
        Type name, e.g. ``'flexlink_msgs/msg/LinkState'``.
    msgdef : str
        ``ros2msg`` schema text: the type's definition, then each dependency after a line of
        80 ``=`` and ``MSG: pkg/Name`` (rosbag2's MCAP plugin format); see :func:`msg_text`.
    rihs01 : str
        Type description hash, ``'RIHS01_<64 hex>'``, as rclpy reports it.
    """

    msgtype: str
    msgdef: str
    rihs01: str


def package_msg_files(package: str) -> list[Path]:
    """Return the ``.msg`` files an installed package provides (through the ament index).

    Raises
    ------
    BagError
        If the package is not installed.
    """
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    try:
        share = Path(get_package_share_directory(package))
    except (PackageNotFoundError, ValueError):
        msg = f'message package {package!r} is not installed (not in the ament index)'
        raise BagError(msg) from None
    return sorted((share / 'msg').glob('*.msg'))


def register_package(store: Typestore, package: str) -> None:
    """Register every ``.msg`` type of an installed package in ``store``.

    Raises
    ------
    BagError
        If the package is not installed or a definition does not parse.
    """
    types = {}
    for path in package_msg_files(package):
        try:
            types.update(get_types_from_msg(path.read_text(), f'{package}/msg/{path.stem}'))
        except TypesysError as err:
            msg = f'{path}: cannot parse message definition ({err})'
            raise BagError(msg) from None
    store.register(types)


@functools.cache
def typestore() -> Typestore:
    """Return the shared typestore: Jazzy's standard types plus the packages registered so far."""
    return get_typestore(BASE_STORE)


def ensure_type(msgtype: str) -> Typestore:
    """Return the shared typestore, with ``msgtype``'s package registered if it was missing.

    Parameters
    ----------
    msgtype : str
        ``pkg/msg/Name``.

    Raises
    ------
    BagError
        If the type is neither a standard Jazzy type nor in an installed package.
    """
    store = typestore()
    if msgtype not in store.fielddefs:
        register_package(store, msgtype.split('/', 1)[0])
        if msgtype not in store.fielddefs:
            msg = f'unknown message type {msgtype!r}: its package installs no such .msg file'
            raise BagError(msg)
    return store


def type_info(msgtype: str) -> TypeInfo:
    """Definition and hash of a type (see :func:`ensure_type` for where it comes from).

    Raises
    ------
    BagError
        If the type is unknown.
    """
    store = ensure_type(msgtype)
    return TypeInfo(msgtype, msg_text(store, msgtype), store.hash_rihs01(msgtype))


def msg_text(store: Typestore, msgtype: str) -> str:
    """Return the ``ros2msg`` schema of a type as Jazzy's recorder writes it (its .msg files).

    rosbag2 (``rosbag2_cpp::LocalMessageDefinitionSource::get_full_text``) stores each
    ``.msg`` file as the package installs it, comments and units included (which viewers such
    as Foxglove show), the root type first, then, depth first, each dependency not yet written,
    a message's dependencies in name order, each after a newline, 80 ``=`` and
    ``MSG: pkg/Name``. The dependencies come from ``store``'s field definitions. If any file
    is not installed (a type known only to rosbags' store), the whole text is rosbags'
    generated one instead, which has no comments.
    """
    seen = {msgtype}

    def section(name: str) -> str:
        text = _installed_msg(name)
        if text is None:
            raise LookupError(name)
        for dep in sorted(_dependencies(store, name), key=_short_name):
            if dep not in seen:
                seen.add(dep)
                text += f'\n{"=" * 80}\nMSG: {_short_name(dep)}\n{section(dep)}'
        return text

    try:
        return section(msgtype)
    except LookupError:
        msgdef, _ = store.generate_msgdef(msgtype, ros_version=2)
        return str(msgdef)


def _short_name(msgtype: str) -> str:
    """``pkg/msg/Name`` -> ``pkg/Name``, as the field types of .msg files spell it."""
    package, _, name = msgtype.rpartition('/msg/')
    return f'{package}/{name}' if package else msgtype


def _dependencies(store: Typestore, msgtype: str) -> set[str]:
    """Return the message types the fields of ``msgtype`` use directly (arrays included)."""
    out: set[str] = set()
    for _, desc in store.fielddefs[msgtype][1]:
        element: Any = desc[1][0] if desc[0] in (Nodetype.ARRAY, Nodetype.SEQUENCE) else desc
        if element[0] == Nodetype.NAME:
            out.add(str(element[1]))
    return out


@functools.cache
def _installed_msg(msgtype: str) -> str | None:
    """Return the ``.msg`` file a package installs for ``pkg/msg/Name`` (None if none)."""
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    package, _, name = msgtype.partition('/msg/')
    try:
        path = Path(get_package_share_directory(package)) / 'msg' / f'{name}.msg'
        return path.read_text()
    except (PackageNotFoundError, ValueError, OSError):
        return None


def type_info_from_msgdef(msgtype: str, msgdef: str) -> TypeInfo:
    """Type info from a stored ``ros2msg`` schema alone (no ROS install), hash recomputed.

    Raises
    ------
    BagError
        If the definition does not parse.
    """
    store = get_typestore(Stores.EMPTY)
    try:
        store.register(get_types_from_msg(msgdef, msgtype))
        rihs01 = store.hash_rihs01(msgtype)
    except (TypesysError, KeyError) as err:
        msg = f'{msgtype}: the stored message definition does not parse ({err})'
        raise BagError(msg) from None
    return TypeInfo(msgtype, msgdef, rihs01)


def new_message(msgtype: str, /, **values: Any) -> Any:
    """Build a rosbags message, defaulting every field not given, as rclpy's constructors do.

    Nested messages are given as dicts (``header={'stamp': {'sec': 5}}``) or objects; numeric
    sequences as anything numpy takes. The result serializes with
    ``typestore().serialize_cdr(msg, msgtype)``: a test or a converter writes bags without
    spelling out every field (and without rclpy's serializer, whose buffers carry extra
    trailing bytes that readers reject as a size mismatch).

    Raises
    ------
    BagError
        If the type is unknown (see :func:`ensure_type`).
    KeyError
        If a field name does not exist.
    """
    store = ensure_type(msgtype)
    return _build(store, msgtype, values)


def _build(store: Typestore, msgtype: str, values: Mapping[str, Any]) -> Any:
    _, fields = store.fielddefs[msgtype]
    names = {name for name, _ in fields}
    if unknown := set(values) - names:
        msg = f'{msgtype} has no field {", ".join(sorted(unknown))}'
        raise KeyError(msg)
    return store.types[msgtype](**{name: _value(store, desc, values.get(name))
                                    for name, desc in fields})


def _value(store: Typestore, desc: tuple[Nodetype, Any], value: Any) -> Any:
    kind, spec = desc
    if kind == Nodetype.NAME:
        if value is None or isinstance(value, dict):
            return _build(store, spec, value or {})
        return value
    if kind == Nodetype.BASE:
        if value is not None:
            return value
        return _BASE_DEFAULTS.get(spec[0], 0)
    sub, length = spec
    items = [] if value is None else list(value)
    if kind == Nodetype.ARRAY and not items:
        items = [None] * length
    if sub[0] == Nodetype.BASE and sub[1][0] != 'string':
        default = _value(store, sub, None)
        return np.array([default if v is None else v for v in items],
                        dtype=_NUMPY_TYPES.get(sub[1][0], sub[1][0]))
    return [_value(store, sub, v) for v in items]


_BASE_DEFAULTS = {'string': '', 'bool': False, 'float32': 0.0, 'float64': 0.0}
# ROS primitive -> numpy dtype where the names differ (rosbags keeps sequences as arrays).
_NUMPY_TYPES = {'byte': 'uint8', 'char': 'uint8', 'bool': 'bool', 'octet': 'uint8'}
