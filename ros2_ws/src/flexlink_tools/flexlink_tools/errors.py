"""Exceptions of the flexlink tools (profiles, bags, analysis), under the suite's root error."""

from flexlink_common.errors import ConfigError, FlexlinkError

__all__ = ['AnalysisError', 'BagError', 'FlexlinkError', 'ToolConfigError']


class ToolConfigError(ConfigError):
    """A tool parameter or profile value is invalid (message names field, value and range)."""


class BagError(FlexlinkError, OSError):
    """A bag is missing, truncated, corrupt, or lacks a needed topic or type."""


class AnalysisError(FlexlinkError, ValueError):
    """A recording cannot be analysed as asked (too short, no free vibration, ...)."""
