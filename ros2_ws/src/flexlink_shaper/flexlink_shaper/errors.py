"""Exceptions of the shaper core.

Every error derives from the suite's `FlexlinkError` (`flexlink_common.errors`) and also from
the built-in exception a caller would expect (python-control's pattern), so ``except
ValueError`` keeps working for code that does not know this package. Messages start with the
name of the offending parameter or argument and state the value, the unit and the allowed
range.
"""

from flexlink_common.errors import ConfigError, FlexlinkError

__all__ = ['FlexlinkError', 'SampleError', 'ShaperConfigError', 'TrajectoryError']


class ShaperConfigError(ConfigError):
    """A shaper design or node parameter is invalid (type, frequency, damping, tolerance, ...)."""


class SampleError(FlexlinkError, ValueError):
    """A streamed input sample is invalid: non-finite, wrong shape, or its stamp is not later.

    The filter state is left unchanged, so a caller can count the sample and drop it.
    """


class TrajectoryError(FlexlinkError, ValueError):
    """A joint trajectory is invalid: empty, lengths that do not match, times, non-finite values.

    The message starts with the offending field (``points[3].time_from_start``, ``joint_names``).
    """
