"""The suite's range checks (`flexlink_common.validation`), raising the beam model's errors.

`BeamConfigError` for configuration by default, `InvalidInputError` for run-time arguments
when the caller says so. Each message starts with the field name and states the value, the
unit and the allowed range, e.g. ``'length_m must be in (0.0, inf) [m], got -1.0'``.
"""

from flexlink_common import validation

from flexlink_sim.errors import BeamConfigError, FlexlinkError


def finite_float(
    name: str, value: object, unit: str, error: type[FlexlinkError] = BeamConfigError
) -> float:
    """Return `value` as a finite float (`flexlink_common.validation.finite_float`).

    Raises
    ------
    FlexlinkError
        Of class `error`, if `value` is a bool or a string, is not a real number, or is NaN
        or infinite.
    """
    return validation.finite_float(name, value, unit or '-', error)


def checked_range(
    name: str,
    value: object,
    unit: str,
    *,
    above: float | None = None,
    at_least: float | None = None,
    below: float | None = None,
    at_most: float | None = None,
    error: type[FlexlinkError] = BeamConfigError,
) -> float:
    """Return `value` as a finite float in the interval the conditions give (`Bounds.of`).

    Parameters
    ----------
    name : str
        Field name used at the start of the message.
    value : object
        Candidate value.
    unit : str
        Unit for the message, '' for a dimensionless quantity.
    above, at_least : float, optional
        Exclusive / inclusive lower bound [unit of the field].
    below, at_most : float, optional
        Exclusive / inclusive upper bound [unit of the field].
    error : type of FlexlinkError, optional
        Exception class raised on failure; default BeamConfigError.

    Returns
    -------
    float
        The value [unit of the field].

    Raises
    ------
    FlexlinkError
        Of class `error`, if the value is not a finite number or violates a bound.
    """
    bounds = validation.Bounds.of(unit, above=above, at_least=at_least, below=below,
                                  at_most=at_most)
    return validation.checked(name, value, bounds, error)


def checked_int(
    name: str,
    value: object,
    *,
    at_least: int | None = None,
    at_most: int | None = None,
    error: type[FlexlinkError] = BeamConfigError,
) -> int:
    """Return `value` as an int within inclusive bounds (`flexlink_common.validation`).

    Raises
    ------
    FlexlinkError
        Of class `error`, if `value` is not an integer (bools and floats are not) or violates
        a bound.
    """
    bounds = validation.Bounds.of('-', at_least=at_least, at_most=at_most)
    return validation.checked_int(name, value, bounds, error)
