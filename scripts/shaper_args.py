"""Command-line options that describe an input shaper, shared by the flexlink CLIs.

``shaper``, ``simulate`` and ``shape-trajectory`` use them: `add_shaper_arguments` adds
``--type``, ``--frequency-hz``, ``--damping`` and ``--tolerance`` with the shaper node's
defaults (`flexlink_shaper.config.ShaperConfig`), and a shaper designed elsewhere, as
shaper_node's ``shaper_type: custom`` takes it: ``--type custom --amplitudes A1 A2 ...
--times-s T1 T2 ...``, or ``--custom FILE``. FILE is a YAML (or JSON) file holding either
``{amplitudes: [...], times_s: [...]}`` (what ``flexlink shaper --json`` prints) or a shaper
node parameter file (``flexlink tune -o``, ``ros2 param dump``), whose shaper it is: a
``custom`` one, or the design its parameters describe. `shaper_from_args` builds the shaper
through the core, which does all the validation; its errors name the option (and the file).
For a given sequence, ``--frequency-hz`` and ``--damping`` only say where to evaluate it.
"""

import argparse
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import yaml
from cli_common import (  # noqa: F401 (OneLineArgumentParser: re-exported)
    OneLineArgumentParser,
    OptionTarget,
    options_named,
)
from flexlink_common.param_table import field_defaults
from flexlink_shaper.config import (
    BOUNDS,
    CUSTOM,
    SHAPER_TYPES,
    ShaperConfig,
    config_from_params,
    design_frequencies_hz,
)
from flexlink_shaper.errors import ShaperConfigError
from flexlink_shaper.shapers import Shaper, design_multimode

# the dataclass's defaults: a ShaperConfig() would design the default EI2 shaper (and import
# scipy.optimize for it) for every --help
_DEFAULTS = SimpleNamespace(**field_defaults(ShaperConfig))
#: core parameter name -> option, to point an error message at what the user typed
_OPTION_OF = {
    'shaper_type': '--type',
    'frequencies_hz': '--frequency-hz',
    'damping_ratios': '--damping',
    'vibration_tolerance': '--tolerance',
}
#: The keys of a bare impulse-sequence file, as ``flexlink shaper --json`` prints them.
SEQUENCE_KEYS = ('amplitudes', 'times_s')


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

    @property
    def given(self) -> bool:
        """True for a sequence given as is (``custom``): the frequencies only evaluate it."""
        return self.types[:1] == (CUSTOM,)


def add_shaper_arguments(parser: OptionTarget) -> None:
    """Add the shaper options to `parser`; `shaper_from_args` reads them back.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        Parser to extend.
    """
    parser.add_argument('--type', nargs='+', default=[_DEFAULTS.shaper_type],
                        metavar=f'{{{",".join(SHAPER_TYPES)}}}',
                        help=f'shaper type, one or one per frequency; {CUSTOM}: the sequence '
                             f'of --amplitudes and --times-s (default {_DEFAULTS.shaper_type})')
    parser.add_argument('--frequency-hz', type=float, nargs='+',
                        default=list(_DEFAULTS.frequencies_hz), metavar='F',
                        help=f"design frequency of each mode, in {_bounds('frequencies_hz')} "
                             f"(default: {_DEFAULTS.frequencies_hz[0]}, the paper's fork)")
    parser.add_argument('--damping', type=float, nargs='+',
                        default=list(_DEFAULTS.damping_ratios), metavar='D',
                        help=f"damping ratio, in {_bounds('damping_ratios')}, one or one per "
                             f'frequency (default {_DEFAULTS.damping_ratios[0]})')
    parser.add_argument('--tolerance', type=float, default=_DEFAULTS.vibration_tolerance,
                        metavar='V',
                        help='EI-family vibration tolerance, in '
                             f"{_bounds('vibration_tolerance')} "
                             f'(default {_DEFAULTS.vibration_tolerance})')
    given = parser.add_mutually_exclusive_group()
    given.add_argument('--amplitudes', type=float, nargs='+', metavar='A',
                       help=f'with --type {CUSTOM}: the impulse amplitudes [-], summing to 1')
    given.add_argument('--custom', type=Path, metavar='FILE',
                       help='the shaper of FILE: {amplitudes: [...], times_s: [...]} (as '
                            'shaper --json prints) or a shaper_node parameter file (tune -o), '
                            'whose own parameters are then used instead of these options')
    parser.add_argument('--times-s', type=float, nargs='+', metavar='T',
                        help=f'with --type {CUSTOM}: the impulse times [s], from 0, ascending')


def _bounds(name: str) -> str:
    """Return the range of a shaper_node parameter, as the core checks it."""
    return str(BOUNDS[name])


def _modes(args: argparse.Namespace, types: tuple[str, ...], shaper: Shaper) -> ShaperOptions:
    """Return the options' shaper with its per-mode settings, broadcast to the frequencies."""
    n = len(args.frequency_hz)
    return ShaperOptions(
        types=types * (n if len(types) == 1 else 1),
        frequencies_hz=tuple(args.frequency_hz),
        damping_ratios=tuple(args.damping) * (n if len(args.damping) == 1 else 1),
        vibration_tolerance=args.tolerance,
        shaper=shaper,
    )


def shaper_from_args(args: argparse.Namespace) -> ShaperOptions:
    """Build the shaper described by options from `add_shaper_arguments`.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed options.

    Returns
    -------
    ShaperOptions
        Per-mode settings (one entry each, broadcast) and the shaper: the design, or the
        given sequence (then ``types`` are ``custom``, and the frequencies and damping ratios
        those to evaluate it at).

    Raises
    ------
    ShaperConfigError
        If the core refuses a value; the message starts with the option, then the core's
        message, e.g. ``--damping: damping_ratios[0] must be in [0.0, 1.0) [-], got 1.0``.
    """
    if args.custom is not None:
        return _from_file(args, args.custom)
    if CUSTOM in args.type:
        if len(args.type) > 1:
            msg = (f'--type: {CUSTOM} is a whole impulse sequence, not the shaper of one mode: '
                   f'give it alone, got {args.type}')
            raise ShaperConfigError(msg)
        if args.amplitudes is None or args.times_s is None:
            msg = f'--type: {CUSTOM} needs --amplitudes and --times-s, or --custom FILE'
            raise ShaperConfigError(msg)
        with options_named(_OPTION_OF):  # the evaluation frequencies are checked as designs'
            design_multimode('none', args.frequency_hz, args.damping, args.tolerance)
        return _modes(args, (CUSTOM,), Shaper.given(args.amplitudes, args.times_s,
                                                    ('--amplitudes', '--times-s')))
    if args.amplitudes is not None or args.times_s is not None:
        msg = f'--amplitudes and --times-s give a shaper only with --type {CUSTOM}'
        raise ShaperConfigError(msg)
    with options_named(_OPTION_OF):
        shaper = design_multimode(args.type, args.frequency_hz, args.damping, args.tolerance)
    return _modes(args, tuple(args.type), shaper)


def _from_file(args: argparse.Namespace, path: Path) -> ShaperOptions:
    """Build the shaper of a ``--custom`` file (see the module docstring).

    Raises
    ------
    ShaperConfigError
        If the file cannot be read, is neither form, or the core refuses its shaper; the
        message starts with ``--custom FILE:``.
    """
    where = f'--custom {path}'
    if args.times_s is not None:
        msg = f'{where}: the file gives the times; --times-s goes with --type {CUSTOM}'
        raise ShaperConfigError(msg)
    try:
        content = yaml.safe_load(path.read_text())
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as err:
        msg = f'{where}: cannot read it: {" ".join(str(err).split())}'
        raise ShaperConfigError(msg) from None
    try:
        if isinstance(content, Mapping) and set(SEQUENCE_KEYS) <= set(content):
            shaper = Shaper.given(content['amplitudes'], content['times_s'], SEQUENCE_KEYS)
            with options_named(_OPTION_OF):
                design_multimode('none', args.frequency_hz, args.damping, args.tolerance)
            return _modes(args, (CUSTOM,), shaper)
        config = config_from_params(_node_parameters(content))
    except ShaperConfigError as err:
        msg = f'{where}: {err}'
        raise ShaperConfigError(msg) from None
    if config.schedule:
        msg = (f'{where}: its shaper runs on a frequency schedule (schedule: true), which a '
               'fixed shaper cannot stand for (flexlink simulate --schedule runs one)')
        raise ShaperConfigError(msg)
    if config.shaper_type == CUSTOM:
        return _modes(args, (CUSTOM,), config.design)
    n = len(config.frequencies_hz)
    return ShaperOptions(types=(config.shaper_type,) * n,
                         frequencies_hz=design_frequencies_hz(config),
                         damping_ratios=config.damping_ratios * (n if len(
                             config.damping_ratios) == 1 else 1),
                         vibration_tolerance=config.vibration_tolerance,
                         shaper=config.design)


def _node_parameters(content: Any) -> dict[str, Any]:
    """Return the shaper parameters of a ROS parameter file's one node entry, arrays as tuples.

    Raises
    ------
    ShaperConfigError
        If the content is not a parameter file of one node (``NODE: {ros__parameters: {...}}``).
    """
    nodes = ({key: value['ros__parameters'] for key, value in content.items()
              if isinstance(value, Mapping) and isinstance(value.get('ros__parameters'), Mapping)}
             if isinstance(content, Mapping) else {})
    if len(nodes) != 1:
        msg = (f'must hold {{{", ".join(SEQUENCE_KEYS)}}} or the ros__parameters of one node '
               f'(a parameter file), got {len(nodes)} node entries')
        raise ShaperConfigError(msg)
    params = next(iter(nodes.values()))
    return {name: tuple(v) if isinstance(v, list) else v for name, v in params.items()}
