"""Pieces every flexlink CLI shares: one-line errors and figure files."""

import argparse
import os
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn

from flexlink_shaper.errors import FlexlinkError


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
