"""Range checks for every flexlink configuration, design function and parameter table.

A `Bounds` record is the single statement of a quantity's allowed range: the cores check
against it, and each node's PARAMS table (`flexlink_common.param_table`) states its ranges as
`Bounds` too, which also fill the ROS parameter descriptors. Each check builds a message that
starts with the field name and states the value, the unit and the allowed range, e.g.
``'frequencies_hz[1] must be in (0.0, inf) [Hz], got -2.0'``, then raises the error class the
caller names (each package binds its own configuration error).
"""

import math
import operator
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TypeVar

from flexlink_common.errors import ConfigError, FlexlinkError

_T = TypeVar('_T')


@dataclass(frozen=True)
class Bounds:
    """An interval of allowed values, each end open or closed.

    Attributes
    ----------
    low, high : float
        Endpoints [unit of the quantity]; ``math.inf`` for no upper limit.
    low_open, high_open : bool
        True if the endpoint itself is excluded.
    unit : str
        Unit shown in messages, e.g. ``'Hz'``; ``'-'`` for a dimensionless quantity.
    """

    low: float
    high: float
    low_open: bool = False
    high_open: bool = False
    unit: str = '-'

    def __contains__(self, value: float) -> bool:
        """Return True if `value` lies in the interval."""
        above = value > self.low if self.low_open else value >= self.low
        below = value < self.high if self.high_open else value <= self.high
        return above and below

    @classmethod
    def of(cls, unit: str = '-', *, above: float | None = None, at_least: float | None = None,
           below: float | None = None, at_most: float | None = None) -> 'Bounds':
        """Build the interval from its conditions, e.g. ``Bounds.of('m', above=0.0)``.

        At most one lower (`above` exclusive, `at_least` inclusive) and one upper (`below`
        exclusive, `at_most` inclusive) end; a missing end is unbounded.

        Raises
        ------
        ValueError
            If both forms of one end are given.
        """
        if (above is not None and at_least is not None) or \
                (below is not None and at_most is not None):
            msg = 'Bounds.of takes one lower and one upper condition at most'
            raise ValueError(msg)
        low = above if above is not None else at_least
        high = below if below is not None else at_most
        return cls(-math.inf if low is None else low, math.inf if high is None else high,
                   low_open=above is not None, high_open=below is not None, unit=unit or '-')

    def __str__(self) -> str:
        """Return the interval in math notation with its unit, e.g. ``'[0.0, 1.0) [-]'``."""
        left = '(' if self.low_open or math.isinf(self.low) else '['
        right = ')' if self.high_open or math.isinf(self.high) else ']'
        return f'{left}{self.low!r}, {self.high!r}{right} [{self.unit}]'


def finite_float(
    name: str, value: object, unit: str, error: type[FlexlinkError] = ConfigError
) -> float:
    """Return `value` as a finite float.

    Parameters
    ----------
    name : str
        Field name, used at the start of the message.
    value : object
        Candidate value; ints and numpy scalars are accepted, bools and strings are not.
    unit : str
        Unit for the message, ``'-'`` for a dimensionless quantity.
    error : type of FlexlinkError, optional
        Exception class raised on failure; default `ConfigError`.

    Returns
    -------
    float
        The value [unit of the field].

    Raises
    ------
    FlexlinkError
        Of class `error`, if `value` is a bool or a string, is not a real number, or is NaN or
        infinite.
    """
    if isinstance(value, bool | str | bytes):
        msg = f'{name} must be a number [{unit}], got {value!r}'
        raise error(msg)
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        msg = f'{name} must be a number [{unit}], got {value!r}'
        raise error(msg) from None
    if not math.isfinite(number):
        msg = f'{name} must be finite [{unit}], got {value!r}'
        raise error(msg)
    return number


def checked(name: str, value: object, bounds: Bounds,
            error: type[FlexlinkError] = ConfigError) -> float:
    """Return `value` as a float after checking that it is finite and within `bounds`.

    Parameters
    ----------
    name : str
        Field name, used at the start of the message.
    value : object
        Candidate value [``bounds.unit``].
    bounds : Bounds
        Allowed interval.
    error : type of FlexlinkError, optional
        Exception class raised on failure; default `ConfigError`.

    Returns
    -------
    float
        The value [``bounds.unit``].

    Raises
    ------
    FlexlinkError
        Of class `error`, if `value` is not a finite number or lies outside `bounds`.
    """
    number = finite_float(name, value, bounds.unit, error)
    if number not in bounds:
        msg = f'{name} must be in {bounds}, got {value!r}'
        raise error(msg)
    return number


def checked_sequence(name: str, values: object, bounds: Bounds,
                     error: type[FlexlinkError] = ConfigError,
                     max_length: int | None = None) -> tuple[float, ...]:
    """Return a non-empty sequence of numbers as a tuple of floats, each within `bounds`.

    Parameters
    ----------
    name : str
        Field name; elements are reported as ``name[i]``.
    values : sequence of float
        Candidate values [``bounds.unit``]; a bare number counts as a one-element sequence.
    bounds : Bounds
        Allowed interval of every element.
    error : type of FlexlinkError, optional
        Exception class raised on failure; default `ConfigError`.
    max_length : int, optional
        Most entries allowed, checked before any entry is; default None: any number.

    Returns
    -------
    tuple of float
        The values [``bounds.unit``], shape (n,), 1 <= n <= `max_length`.

    Raises
    ------
    FlexlinkError
        Of class `error`, if `values` is empty, longer than `max_length` or not a sequence of
        numbers, or an element is out of range.
    """
    if isinstance(values, str | bytes):
        msg = f'{name} must be a sequence of numbers [{bounds.unit}], got {values!r}'
        raise error(msg)
    if not isinstance(values, Sequence):
        try:
            values = list(values)  # type: ignore[call-overload]  # numpy or array.array
        except TypeError:
            values = [values]
    assert isinstance(values, Sequence)
    if len(values) == 0:
        msg = f'{name} must have at least one entry [{bounds.unit}], got {values!r}'
        raise error(msg)
    if max_length is not None and len(values) > max_length:
        msg = f'{name} must have at most {max_length} entries, got {len(values)}'
        raise error(msg)
    return tuple(checked(f'{name}[{i}]', v, bounds, error) for i, v in enumerate(values))


def broadcast(name: str, values: tuple[_T, ...], ref_name: str, n: int,
              error: type[FlexlinkError] = ConfigError) -> tuple[_T, ...]:
    """Repeat a one-entry tuple to length `n`, or check that it already has `n` entries.

    Parameters
    ----------
    name : str
        Field name of `values`, for the message.
    values : tuple
        One entry for all, or one per item of the reference field.
    ref_name : str
        Field name of the reference (e.g. ``'frequencies_hz'``), for the message.
    n : int
        Length of the reference field.
    error : type of FlexlinkError, optional
        Exception class raised on failure; default `ConfigError`.

    Returns
    -------
    tuple
        Shape (n,).

    Raises
    ------
    FlexlinkError
        Of class `error`, if `values` has neither 1 nor `n` entries.
    """
    if len(values) == n:
        return values
    if len(values) == 1:
        return values * n
    msg = f'{name} must have 1 or len({ref_name})={n} entries, got {len(values)}'
    raise error(msg)


def checked_int(name: str, value: object, bounds: Bounds | None = None,
                error: type[FlexlinkError] = ConfigError) -> int:
    """Return `value` as an int after checking it is an integer within `bounds`.

    Parameters
    ----------
    name : str
        Field name, used at the start of the message.
    value : object
        Candidate value; Python and numpy integers are accepted, bools and floats are not.
    bounds : Bounds, optional
        Allowed interval; none for any integer.
    error : type of FlexlinkError, optional
        Exception class raised on failure; default `ConfigError`.

    Returns
    -------
    int
        The value.

    Raises
    ------
    FlexlinkError
        Of class `error`, if `value` is not an integer or lies outside `bounds`.
    """
    span = '' if bounds is None else f' in {bounds}'
    if isinstance(value, bool):
        msg = f'{name} must be an integer{span}, got the bool {value!r}'
        raise error(msg)
    try:
        number = operator.index(value)  # type: ignore[arg-type]
    except TypeError:
        msg = f'{name} must be an integer{span}, got {value!r}'
        raise error(msg) from None
    if bounds is not None and number not in bounds:
        msg = f'{name} must be in {bounds}, got {value!r}'
        raise error(msg)
    return int(number)


#: What separates the names of a name-list string parameter: commas or white space.
_NAME_SEPARATORS = re.compile(r'[\s,]+')
#: Most characters of a name a message shows [characters]: a string parameter may hold a megabyte.
_SHOWN_CHARS = 40
#: Most names a message lists [names]: a trajectory may have thousands of joints.
_LISTED_NAMES = 8


def name_list(text: str) -> tuple[str, ...]:
    """Split a name-list string (``'linear.x, angular.z'``) into its names, in order.

    Commas or white space separate the names; empty ones are dropped, so ``''`` is none. A
    ROS string parameter carries such a list where a string array cannot: an array parameter
    cannot default to empty (rclpy infers its type from its elements).
    """
    return tuple(name for name in _NAME_SEPARATORS.split(text.strip()) if name)


def checked_name_list(name: str, value: object, what: str,
                      error: type[FlexlinkError] = ConfigError) -> str:
    """Return a name-list string parameter after checking it is a string naming each once.

    Parameters
    ----------
    name : str
        Field name, used at the start of the message.
    value : object
        Candidate value, a string of names (`name_list`).
    what : str
        What the names name, singular, for the message (``'channel'``, ``'joint'``).
    error : type of FlexlinkError, optional
        Exception class raised on failure; default `ConfigError`.

    Returns
    -------
    str
        `value` unchanged.

    Raises
    ------
    FlexlinkError
        Of class `error`, if `value` is not a string or names one entry twice.
    """
    if not isinstance(value, str):
        msg = f'{name} must be a string of {what} names, got {value!r}'
        raise error(msg)
    twice = first_repeated(name_list(value))
    if twice is not None:
        msg = f'{name} must name each {what} once, got {shown_name(twice)!r} twice'
        raise error(msg)
    return value


def first_repeated(names: Sequence[str]) -> str | None:
    """Return the first name of ``names`` that an earlier one repeats, None if none does.

    One pass (``names.count`` per name is quadratic in the names).
    """
    seen: set[str] = set()
    for entry in names:
        if entry in seen:
            return entry
        seen.add(entry)
    return None


def shown_name(text: str) -> str:
    """Return a name as a message shows it: its first `_SHOWN_CHARS` characters, then '...'."""
    return text if len(text) <= _SHOWN_CHARS else f'{text[:_SHOWN_CHARS]}...'


def listed_names(names: Sequence[str]) -> str:
    """Return names as a message lists them: the first `_LISTED_NAMES`, each `shown_name`."""
    shown = [shown_name(name) for name in names[:_LISTED_NAMES]]
    more = len(names) - len(shown)
    return f'{shown}' + (f' and {more} more' if more else '')
