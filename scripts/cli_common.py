"""Pieces flexlink CLIs share: one-line errors naming the option, figure files, CPU time."""

import argparse
import os
import re
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn

from flexlink_common.errors import FlexlinkError
from flexlink_common.param_table import ParamSpec

#: Where an options helper (add_beam_arguments, add_shaper_arguments) adds its options: a
#: parser, or an argument group of one (what ``add_argument_group`` returns).
OptionTarget = argparse.ArgumentParser | argparse._ArgumentGroup


def cpu_time_s(pid: int) -> float:
    """Return the user + system CPU time of process `pid` so far [s] (Linux, /proc/<pid>/stat).

    Fields 14 and 15 (utime, stime) in clock ticks; the command name (field 2) may hold
    spaces, so the fields are counted from its closing parenthesis.
    """
    fields = Path(f'/proc/{pid}/stat').read_text().rpartition(')')[2].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


class OneLineArgumentParser(argparse.ArgumentParser):
    """ArgumentParser whose usage errors are a single line on stderr (exit status 2)."""

    def error(self, message: str) -> NoReturn:
        """Print ``prog: error: message`` without the usage block and exit with status 2."""
        self.exit(2, f'{self.prog}: error: {message}\n')


@dataclass
class OutputTarget:
    """The file a command is writing now, named in its ``cannot write`` error."""

    path: object = ''


@contextmanager
def one_line_errors(
    prog: str, errors: tuple[type[Exception], ...] = (FlexlinkError,), path: object = '',
) -> Iterator[OutputTarget]:
    """Turn `errors` and OSError into a one-line ``prog: error: ...`` exit (status 1).

    Set the yielded target's ``path`` to the file being written, so that an OSError names it;
    `path` is its first value.
    """
    target = OutputTarget(path)
    try:
        yield target
    except errors as err:
        msg = f'{prog}: error: {err}'
        raise SystemExit(msg) from None
    except OSError as err:
        msg = f'{prog}: error: cannot write {target.path}: {err}'
        raise SystemExit(msg) from None


#: The parameter a core message starts with (``frequencies_hz`` of ``frequencies_hz[1] must ...``).
_PARAMETER = re.compile(r'[A-Za-z_][A-Za-z0-9_]*')


def row_range(row: ParamSpec) -> str:
    """Return the inclusive range of a node parameter row for a help text, e.g. ``[0.05, 20]``."""
    return f'[{row.min_value:g}, {row.max_value:g}]'


def option_flag(name: str) -> str:
    """Return the option spelling of a parameter name: ``length_m`` -> ``--length-m``."""
    return '--' + name.replace('_', '-')


@contextmanager
def options_named(option_of: Mapping[str, str]) -> Iterator[None]:
    """Start the message of a FlexlinkError with the option that set the parameter it names.

    The cores validate and their messages start with the parameter name, e.g.
    ``kappa must be >= 0.001 and <= 0.3, got 5.0``; inside this block that error becomes the
    same class with ``--kappa: kappa must be ...`` when `option_of` maps ``kappa`` to
    ``--kappa``. Errors about other names pass unchanged.

    Raises
    ------
    FlexlinkError
        The error raised in the block, its message prefixed with the option if it has one.
    """
    try:
        yield
    except FlexlinkError as err:
        name = _PARAMETER.match(str(err))
        option = option_of.get(name.group(0)) if name else None
        if option is None:
            raise
        msg = f'{option}: {err}'
        raise type(err)(msg) from None


def save_figure(figure: Any, path: str | os.PathLike[str], dpi: int = 120,
                rect: tuple[float, float, float, float] | None = None) -> Path:
    """Lay out `figure`, write it to `path` atomically (a temporary file, then a rename), close it.

    A failed write leaves no partial file and no older figure half-overwritten.

    Raises
    ------
    OSError
        If the file cannot be written.
    """
    from matplotlib import pyplot as plt

    output = Path(path)
    tmp = output.with_name(f'.{output.name}.tmp{output.suffix}')
    try:
        figure.tight_layout(rect=rect)
        figure.savefig(tmp, dpi=dpi)
        os.replace(tmp, output)
    finally:
        plt.close(figure)
        tmp.unlink(missing_ok=True)
    return output
