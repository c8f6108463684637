"""Exceptions of the flexible-link model.

Every error derives from `FlexlinkError` and also from the built-in exception a caller would
expect (python-control's pattern), so ``except ValueError`` keeps working for code that does not
know this package. The root, `FlexlinkError`, is the one of the whole suite
(`flexlink_common.errors`), so a CLI catches every error at once.
"""

from flexlink_common.errors import ConfigError, FlexlinkError

__all__ = ['BeamConfigError', 'FlexlinkError', 'InvalidInputError', 'UnstableLinkError']


class BeamConfigError(ConfigError):
    """A beam or simulator parameter is invalid (message names field, value, unit and range)."""


class InvalidInputError(FlexlinkError, ValueError):
    """A run-time argument (acceleration, time step, state) is invalid, e.g. non-finite."""


class UnstableLinkError(FlexlinkError, ArithmeticError):
    """The axial acceleration is at or beyond the critical (buckling) acceleration.

    There the linear model has no real natural frequency and its solution grows without bound,
    so queries that need a stable link refuse instead of returning NaN or inf.
    """
