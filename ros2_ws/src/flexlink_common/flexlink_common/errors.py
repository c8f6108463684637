"""The root of every error flexlink raises.

Each package derives its errors from `FlexlinkError` and from the built-in exception a caller
would expect (python-control's pattern), so ``except ValueError`` keeps working for code that
does not know flexlink, and a command-line tool catches every flexlink error at once.
"""

__all__ = ['ConfigError', 'FlexlinkError']


class FlexlinkError(Exception):
    """Base class of every error raised by flexlink (shaper, beam model, tools)."""


class ConfigError(FlexlinkError, ValueError):
    """A configuration value is invalid; the packages' own configuration errors derive from it.

    The message names the field, the value, the unit and the allowed range.
    """
