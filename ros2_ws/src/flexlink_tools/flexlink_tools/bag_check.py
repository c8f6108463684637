"""What is wrong with a bag, in one place for every reader and for bag-recover (pure).

A bag is complete when its folder holds a ``metadata.yaml`` that rosbags parses and names the
folder's MCAP file, and that MCAP file ends with its summary (footer and closing magic) that
the ``mcap`` library parses. :func:`check_bag` says which of these fails; with ``deep`` it also
streams every record with CRC checks, as a recovery does. The readers call it before opening a
bag and after a failed read, ``bag-recover`` before recovering: both name the same problem, and
a bag the check calls complete is one ``bag-recover`` leaves alone.
"""

import struct
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import zstandard
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from rosbags.rosbag2 import Reader, ReaderError

from flexlink_tools.errors import BagError

METADATA_FILE = 'metadata.yaml'
RECOVER_HINT = 'run scripts/flexlink bag-recover'
MCAP_MAGIC = b'\x89MCAP0\r\n'
# What a stream reader raises at a truncated or damaged record: end of data (McapError),
# a CRC mismatch (ValueError), a short header (struct.error), a broken zstd frame; lz4 raises
# RuntimeError.
TAIL_ERRORS = (McapError, ValueError, struct.error, EOFError, zstandard.ZstdError,
               RuntimeError)
# What rosbags raises for metadata it cannot use (a missing key, a wrong type, bad YAML).
_METADATA_ERRORS = (ReaderError, KeyError, TypeError, ValueError, AttributeError)


@dataclass(frozen=True)
class BagCheck:
    """The verdict on one bag.

    Attributes
    ----------
    folder : pathlib.Path
        The bag folder.
    mcap : pathlib.Path
        Its MCAP file.
    problem : str
        What is broken, '' if the bag is complete. Everything named here is what
        ``bag-recover`` repairs (it rewrites the bag from the MCAP file's readable records).
    """

    folder: Path
    mcap: Path
    problem: str = ''

    @property
    def complete(self) -> bool:
        """True if nothing is broken."""
        return not self.problem

    def error(self) -> BagError:
        """Return the one-line error a reader raises for this bag (with the repair to run)."""
        return BagError(f'{self.folder}: {self.problem}; {RECOVER_HINT} {self.folder}')


@dataclass
class StreamResult:
    """Where a stream of records stopped.

    Attributes
    ----------
    stopped_at : str
        The damage that ended the stream, '' if it ended with the footer.
    dropped_bytes : int
        Bytes after the last complete record [bytes].
    rosbag2_metadata : dict of str to str
        The ``rosbag2`` metadata record, if the stream reached one (a closed bag has it).
    """

    stopped_at: str = ''
    dropped_bytes: int = 0
    rosbag2_metadata: dict[str, str] = field(default_factory=dict)


def find_mcap(path: str | Path) -> Path:
    """Return the MCAP file of a bag folder (or the file itself).

    Raises
    ------
    BagError
        If nothing is there, the folder holds no or several MCAP files, or the file is empty
        or not MCAP: nothing a recovery can work from.
    """
    path = Path(path)
    if not path.exists():
        msg = f'{path}: no such bag (folder or file does not exist)'
        raise BagError(msg)
    if path.is_dir():
        files = sorted(path.glob('*.mcap'))
        if len(files) != 1:
            if not files and not (path / METADATA_FILE).is_file():
                msg = f'{path}: not a rosbag2 bag (no {METADATA_FILE} and no .mcap file)'
            else:
                what = 'no .mcap file' if not files else f'{len(files)} .mcap files'
                msg = f'{path}: {what} in the folder; expected one recording'
            raise BagError(msg)
        path = files[0]
    if path.stat().st_size == 0:
        msg = (f'{path} is empty: the recorder was killed before its first flush; '
               'nothing to recover')
        raise BagError(msg)
    with path.open('rb') as f:
        if f.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
            msg = f'{path}: not an MCAP file (bad magic bytes)'
            raise BagError(msg)
    return path


def check_bag(path: str | Path, *, deep: bool = False) -> BagCheck:
    """Say what, if anything, keeps a bag from being complete.

    Parameters
    ----------
    path : str or pathlib.Path
        The bag folder, or a file inside it.
    deep : bool
        Also stream every record with CRC checks (reads the whole file).

    Returns
    -------
    BagCheck
        ``problem`` is '' for a complete bag.

    Raises
    ------
    BagError
        If there is no bag to check (see :func:`find_mcap`).
    """
    path = Path(path)
    folder = path.parent if path.is_file() else path
    mcap = find_mcap(folder)
    if not (folder / METADATA_FILE).is_file():
        return BagCheck(folder, mcap, f'unfinished bag (no {METADATA_FILE}, the recorder did '
                                      'not close it)')
    if not has_footer(mcap):
        return BagCheck(folder, mcap, f'corrupt or truncated bag ({mcap.name} ends without its '
                                      'summary: cut short, or its recorder did not close it)')
    try:
        with mcap.open('rb') as f:
            make_reader(f).get_summary()
    except TAIL_ERRORS as err:
        return BagCheck(folder, mcap, f'corrupt or truncated bag ({mcap.name}: damaged '
                                      f'summary: {_detail(err)})')
    if problem := _metadata_problem(folder):
        return BagCheck(folder, mcap, problem)
    if deep:
        stream = StreamResult()
        for _ in stream_records(mcap, stream):
            pass
        if stream.stopped_at:
            return BagCheck(folder, mcap, f'corrupt or truncated bag ({mcap.name}: damaged '
                                          f'record: {stream.stopped_at})')
    return BagCheck(folder, mcap)


def _metadata_problem(folder: Path) -> str:
    """Why rosbags refuses ``metadata.yaml`` (also when it names a missing file), or ''."""
    reader = Reader(folder)
    try:
        reader.open()
    except _METADATA_ERRORS as err:
        return f'corrupt {METADATA_FILE} ({_detail(err)})'
    reader.close()
    return ''


def stream_records(source: Path, result: StreamResult,
                   ) -> Iterator[Schema | Channel | Message]:
    """Yield the schemas, channels and messages of an MCAP file in file order.

    Stops at the footer, or at the first truncated or damaged record; then ``result`` gets
    the reason (``stopped_at``) and the size of the unreadable tail (``dropped_bytes``).
    """
    good_end = 0
    with source.open('rb') as f:
        try:
            for record in StreamReader(f, validate_crcs=True).records:
                if isinstance(record, Footer):
                    return
                if isinstance(record, Metadata) and record.name == 'rosbag2':
                    result.rosbag2_metadata = dict(record.metadata)
                if isinstance(record, Schema | Channel | Message):
                    yield record
                good_end = f.tell()  # records inside a chunk come after the whole chunk
        except TAIL_ERRORS as err:
            result.stopped_at = _detail(err)
        else:
            result.stopped_at = 'end of file without footer'
        result.dropped_bytes = source.stat().st_size - good_end


def has_footer(path: Path) -> bool:
    """Return True if the file ends with the MCAP magic (written after the footer)."""
    with path.open('rb') as f:
        f.seek(0, 2)
        if f.tell() < 2 * len(MCAP_MAGIC):
            return False
        f.seek(-len(MCAP_MAGIC), 2)
        return f.read() == MCAP_MAGIC


def _detail(err: BaseException) -> str:
    return ' '.join(str(err).split()) or type(err).__name__
