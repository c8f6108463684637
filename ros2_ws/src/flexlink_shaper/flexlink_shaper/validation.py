"""The suite's range checks (`flexlink_common.validation`), raising `ShaperConfigError`.

The shaper design, the filters and the node configuration check against `Bounds` records;
`config.PARAMS` copies their endpoints into the ROS parameter descriptors. A caller that
checks a run-time value (a stamp) names its own error class, e.g. `SampleError`.
"""

from collections.abc import Sequence
from typing import TypeVar

from flexlink_common import validation
from flexlink_common.validation import Bounds

from flexlink_shaper.errors import FlexlinkError, ShaperConfigError

__all__ = ['Bounds', 'broadcast', 'checked', 'checked_int', 'checked_sequence', 'finite_float']

_T = TypeVar('_T')


def finite_float(name: str, value: object, unit: str,
                 error: type[FlexlinkError] = ShaperConfigError) -> float:
    """Return `value` as a finite float; `flexlink_common.validation.finite_float`."""
    return validation.finite_float(name, value, unit, error)


def checked(name: str, value: object, bounds: Bounds) -> float:
    """Return `value` as a finite float within `bounds`; `flexlink_common.validation.checked`."""
    return validation.checked(name, value, bounds, ShaperConfigError)


def checked_int(name: str, value: object, bounds: Bounds) -> int:
    """Return `value` as an int within `bounds`; `flexlink_common.validation.checked_int`."""
    return validation.checked_int(name, value, bounds, ShaperConfigError)


def checked_sequence(name: str, values: object, bounds: Bounds,
                     max_length: int | None = None) -> tuple[float, ...]:
    """Return a non-empty tuple of floats within `bounds`; see `flexlink_common.validation`."""
    return validation.checked_sequence(name, values, bounds, ShaperConfigError, max_length)


def broadcast(name: str, values: Sequence[_T], ref_name: str, n: int) -> tuple[_T, ...]:
    """Repeat one entry to `n`, or check there are `n`; `flexlink_common.validation.broadcast`."""
    return validation.broadcast(name, tuple(values), ref_name, n, ShaperConfigError)
