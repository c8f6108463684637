"""Command-line options that describe an input shaper, shared by the flexlink CLIs.

``shaper`` uses them, and a ``simulate`` command can too: `add_shaper_arguments` adds
``--type``, ``--frequency-hz``, ``--damping`` and ``--tolerance`` with the shaper node's
defaults (`flexlink_shaper.config.ShaperConfig`), and `shaper_from_args` designs the shaper
through the core, which does all the validation. Its errors name the option and the parameter.
"""

import argparse
from dataclasses import dataclass

from cli_common import (  # noqa: F401 (OneLineArgumentParser: re-exported)
    OneLineArgumentParser,
    OptionTarget,
    options_named,
)
from flexlink_shaper.config import ShaperConfig
from flexlink_shaper.shapers import (
    DAMPING_RATIO_BOUNDS,
    FREQUENCY_BOUNDS_HZ,
    VIBRATION_TOLERANCE_BOUNDS,
    Shaper,
    ShaperType,
    design_multimode,
)

_DEFAULTS = ShaperConfig()
#: core parameter name -> option, to point an error message at what the user typed
_OPTION_OF = {
    'shaper_type': '--type',
    'frequencies_hz': '--frequency-hz',
    'damping_ratios': '--damping',
    'vibration_tolerance': '--tolerance',
}


@dataclass(frozen=True)
class ShaperOptions:
    """The shaper the options describe, mode by mode, and its design.

    Attributes
    ----------
    types : tuple of str
        Shaper type per mode.
    frequencies_hz : tuple of float
        Design frequency per mode [Hz].
    damping_ratios : tuple of float
        Damping ratio per mode [-].
    vibration_tolerance : float
        EI-family tolerance V [-].
    shaper : Shaper
        The multi-mode design.
    """

    types: tuple[str, ...]
    frequencies_hz: tuple[float, ...]
    damping_ratios: tuple[float, ...]
    vibration_tolerance: float
    shaper: Shaper


def add_shaper_arguments(parser: OptionTarget) -> None:
    """Add the shaper options to `parser`; `shaper_from_args` reads them back.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        Parser to extend.
    """
    types = ','.join(t.value for t in ShaperType)
    parser.add_argument('--type', nargs='+', default=[_DEFAULTS.shaper_type],
                        metavar=f'{{{types}}}',
                        help=f'shaper type, one or one per frequency '
                             f'(default {_DEFAULTS.shaper_type})')
    parser.add_argument('--frequency-hz', type=float, nargs='+',
                        default=list(_DEFAULTS.frequencies_hz), metavar='F',
                        help=f'design frequency of each mode, in {FREQUENCY_BOUNDS_HZ} '
                             f"(default: {_DEFAULTS.frequencies_hz[0]}, the paper's fork)")
    parser.add_argument('--damping', type=float, nargs='+',
                        default=list(_DEFAULTS.damping_ratios), metavar='D',
                        help=f'damping ratio, in {DAMPING_RATIO_BOUNDS}, one or one per '
                             f'frequency (default {_DEFAULTS.damping_ratios[0]})')
    parser.add_argument('--tolerance', type=float, default=_DEFAULTS.vibration_tolerance,
                        metavar='V',
                        help=f'EI-family vibration tolerance, in {VIBRATION_TOLERANCE_BOUNDS} '
                             f'(default {_DEFAULTS.vibration_tolerance})')


def shaper_from_args(args: argparse.Namespace) -> ShaperOptions:
    """Design the shaper described by options from `add_shaper_arguments`.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed options.

    Returns
    -------
    ShaperOptions
        Per-mode settings (one entry each, broadcast) and the design.

    Raises
    ------
    ShaperConfigError
        If the core refuses a value; the message starts with the option, then the core's
        message, e.g. ``--damping: damping_ratios[0] must be in [0.0, 1.0) [-], got 1.0``.
    """
    with options_named(_OPTION_OF):
        shaper = design_multimode(args.type, args.frequency_hz, args.damping, args.tolerance)
    n = len(args.frequency_hz)
    return ShaperOptions(
        types=tuple(args.type) * (n if len(args.type) == 1 else 1),
        frequencies_hz=tuple(args.frequency_hz),
        damping_ratios=tuple(args.damping) * (n if len(args.damping) == 1 else 1),
        vibration_tolerance=args.tolerance,
        shaper=shaper,
    )
