"""Crash-safe rosbag2 writer: a bag folder with one MCAP file and ``metadata.yaml`` (pure).

Layout as Jazzy's ``ros2 bag record -s mcap`` writes it: the file ``<bag folder name>_0.mcap``,
metadata version 9, profile ``ros2``, one ``ros2msg`` schema per type (the ``.msg`` files with
their comments, dependencies after ``=====`` lines: :mod:`flexlink_tools.bag_types`), channel
metadata ``offered_qos_profiles`` (infinite durations as Jazzy's ``RMW_DURATION_INFINITE``)
and ``topic_type_hash`` (RIHS01), chunked with message indexes and zstd chunk compression
(never per-message or whole-file compression, which Jazzy or Foxglove refuse), a ``rosbag2``
metadata record and a summary on close; ``custom_data`` carries what the recorder adds (e.g.
the messages it lost).

Why not rosbags' Writer: it keeps a 1 MiB chunk in memory and has no flush, so a SIGKILL can
leave an empty file. The ``mcap`` Writer's ``flush()`` closes the current chunk and hands it to
the OS; flushing every ``flush_period_s`` bounds what a killed process loses. No ``fsync``: a
killed process loses nothing the OS already has, and a power cut is out of scope.

A write that fails (a full disk: ``ENOSPC``) raises one :class:`BagError` naming the file, the
cause and how many messages are on disk; the writer is then dead: the file is closed without a
summary, as a killed recorder leaves it, so everything flushed before the failure stays and
``bag-recover`` completes the bag once there is room.
"""

import contextlib
import os
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from importlib.metadata import version
from pathlib import Path
from typing import Any

import yaml
from mcap.writer import CompressionType, IndexType, Writer

from flexlink_tools.bag_check import METADATA_FILE
from flexlink_tools.bag_types import TypeInfo
from flexlink_tools.errors import BagError

ROSBAG2_VERSION = 9
PROFILE = 'ros2'
STORAGE_ID = 'mcap'
SERIALIZATION = 'cdr'
SCHEMA_ENCODING = 'ros2msg'
ROS_DISTRO = 'jazzy'
#: Flush at least this often by default [s]: half the 1 s loss budget, so that a flush delayed
#: by a busy callback queue still lands inside it.
DEFAULT_FLUSH_PERIOD_S = 0.5
#: Chunk size that closes a chunk early between flushes [bytes] (rosbag2's MCAP default).
CHUNK_SIZE_BYTES = 1024 * 1024
LIBRARY = f'flexlink bag_writer, mcap {version("mcap")}'

#: One offered QoS profile in rosbag2 v9 form (``history: keep_last``, ``depth: 100``, ...).
QosDict = Mapping[str, Any]
#: Jazzy's spelling of an infinite QoS duration: rmw's RMW_DURATION_INFINITE, INT64_MAX ns
#: (rmw/types.h, ``RMW_DURATION_INFINITE {9223372036LL, 854775807LL}``), as sec/nsec; the
#: older 2147483647/4294967295 (Humble's RMW_DURATION_INFINITE) is not infinite to Jazzy.
INFINITE_DURATION = {'sec': 9223372036, 'nsec': 854775807}
NS_PER_S = 1_000_000_000
#: Suffix rosbag2 gives the first (here: only) storage file of a bag: ``<bag>_0.mcap``.
MCAP_SUFFIX = '_0.mcap'


def mcap_file_name(folder: str | Path) -> str:
    """Return the name rosbag2 gives the MCAP file of bag ``folder``: ``<folder name>_0.mcap``."""
    return Path(folder).name + MCAP_SUFFIX


def qos_dict(*, history: str = 'keep_last', depth: int = 10, reliability: str = 'reliable',
             durability: str = 'volatile', liveliness: str = 'automatic',
             deadline_ns: int | None = None, lifespan_ns: int | None = None,
             liveliness_lease_duration_ns: int | None = None,
             avoid_ros_namespace_conventions: bool = False) -> dict[str, Any]:
    """One offered QoS profile as rosbag2 v9 stores it.

    Policies are the lower-case names of the rclpy/rmw enums (``'keep_last'``,
    ``'best_effort'``, ``'transient_local'``, ...); a duration of None is infinite [ns].
    """
    def duration(ns: int | None) -> dict[str, int]:
        if ns is None:
            return dict(INFINITE_DURATION)
        sec, nsec = divmod(int(ns), NS_PER_S)
        return {'sec': sec, 'nsec': nsec}

    return {'history': history, 'depth': int(depth), 'reliability': reliability,
            'durability': durability, 'deadline': duration(deadline_ns),
            'lifespan': duration(lifespan_ns), 'liveliness': liveliness,
            'liveliness_lease_duration': duration(liveliness_lease_duration_ns),
            'avoid_ros_namespace_conventions': bool(avoid_ros_namespace_conventions)}


@dataclass
class TopicRecord:
    """A recorded topic, with what ``metadata.yaml`` says about it.

    Attributes
    ----------
    name : str
        Full topic name.
    type_info : TypeInfo
        Type name, definition and RIHS01 hash.
    offered_qos : list of dict
        QoS profiles the publishers offered (rosbag2 v9 form).
    message_count : int
        Messages written so far [-].
    """

    name: str
    type_info: TypeInfo
    offered_qos: list[dict[str, Any]] = field(default_factory=list)
    message_count: int = 0


class BagWriter:
    """Write a rosbag2 bag (MCAP storage) that survives a SIGKILL up to its last flush.

    Parameters
    ----------
    folder : str or pathlib.Path
        Bag folder to create; must not exist (never overwritten).
    flush_period_s : float
        Longest time between flushes while messages arrive [s], > 0.
    compression : mcap.writer.CompressionType
        Chunk compression (ZSTD, LZ4 or NONE).
    clock : callable
        Monotonic wall clock [s] that times the flushes (injectable for tests).
    mcap_name : str, optional
        File name of the MCAP file inside the folder; by default :func:`mcap_file_name`, as
        rosbag2 names it.

    Attributes
    ----------
    custom_data : dict of str to str
        ``custom_data`` of ``metadata.yaml`` (rosbag2 v9), written on close.

    Raises
    ------
    BagError
        If the folder exists or cannot be created, the file cannot be started (a full disk),
        or ``flush_period_s`` is not > 0.
    """

    def __init__(self, folder: str | Path, *, flush_period_s: float = DEFAULT_FLUSH_PERIOD_S,
                 compression: CompressionType = CompressionType.ZSTD,
                 clock: Callable[[], float] = time.monotonic,
                 mcap_name: str | None = None) -> None:
        if not flush_period_s > 0.0:
            msg = f'flush_period_s must be > 0 [s], got {flush_period_s!r}'
            raise BagError(msg)
        self.folder = Path(folder)
        try:
            self.folder.mkdir(parents=True, exist_ok=False)
        except FileExistsError:
            msg = f'{self.folder} exists already; not overwriting it (choose a new folder)'
            raise BagError(msg) from None
        except OSError as err:
            msg = f'{self.folder}: cannot create the bag folder ({err.strerror})'
            raise BagError(msg) from None
        self.mcap_path = self.folder / (mcap_name or mcap_file_name(self.folder))
        self.custom_data: dict[str, str] = {}
        self._flush_period_s = flush_period_s
        self._clock = clock
        self._schemas: dict[str, int] = {}
        self._topics: dict[int, TopicRecord] = {}
        self._start_ns: int | None = None
        self._end_ns = 0
        self._closed = False
        self._failure = ''
        self._flushed_count = 0
        with self._writing('starting the file'):
            self._file = _FileSink(self.mcap_path)
            self._mcap = Writer(self._file,  # type: ignore[arg-type]  # duck-typed output
                                chunk_size=CHUNK_SIZE_BYTES,
                                compression=compression, index_types=IndexType.ALL)
            self._mcap.start(profile=PROFILE, library=LIBRARY)
            # So that even a bag killed at once starts with a valid header (mcap is untyped).
            self._mcap.flush()  # type: ignore[no-untyped-call]
        self._flush_due_s = clock() + flush_period_s

    @property
    def topics(self) -> list[TopicRecord]:
        """The topics added so far, in channel order."""
        return list(self._topics.values())

    @property
    def message_count(self) -> int:
        """Messages written so far [-]."""
        return sum(t.message_count for t in self._topics.values())

    @property
    def flushed_count(self) -> int:
        """Messages handed to the OS by the last successful flush [-]: what a kill keeps."""
        return self._flushed_count

    @property
    def failure(self) -> str:
        """Why the writer died ('' while it works): the message of its BagError."""
        return self._failure

    @contextlib.contextmanager
    def _writing(self, doing: str) -> Iterator[None]:
        """Turn an OSError of the file layer into the writer's one BagError, and die."""
        if self._failure:
            raise BagError(self._failure)
        try:
            yield
        except OSError as err:
            raise self._die(err, doing) from None

    def _die(self, err: OSError, doing: str) -> BagError:
        """Close the file as a killed writer leaves it; return the BagError that says why."""
        self._failure = (f'{self.mcap_path}: cannot write ({err.strerror or err}) while '
                         f'{doing}; at least {self._flushed_count} of {self.message_count} '
                         'messages are on disk')
        self._closed = True
        if hasattr(self, '_file'):
            with contextlib.suppress(OSError):
                self._file.close()
        return BagError(self._failure)

    def add_topic(self, name: str, type_info: TypeInfo,
                  offered_qos: Sequence[QosDict] = ()) -> int:
        """Add a topic (an MCAP channel) and return its channel id for :meth:`write`.

        Parameters
        ----------
        name : str
            Full topic name, e.g. ``'/zv/link_state'``.
        type_info : TypeInfo
            Its type; the schema is stored once per type.
        offered_qos : sequence of dict
            QoS profiles its publishers offer (rosbag2 v9 form).
        """
        with self._writing(f'adding topic {name}'):
            schema_id = self._schemas.get(type_info.msgtype)
            if schema_id is None:
                schema_id = self._mcap.register_schema(type_info.msgtype, SCHEMA_ENCODING,
                                                       type_info.msgdef.encode())
                self._schemas[type_info.msgtype] = schema_id
            qos = [dict(q) for q in offered_qos]
            channel_id = self._mcap.register_channel(
                name, SERIALIZATION, schema_id,
                {'offered_qos_profiles': _yaml(qos), 'topic_type_hash': type_info.rihs01})
        self._topics[channel_id] = TopicRecord(name, type_info, qos)
        return channel_id

    def write(self, channel_id: int, log_time_ns: int, data: bytes,
              publish_time_ns: int | None = None) -> None:
        """Append one serialized (CDR) message.

        Parameters
        ----------
        channel_id : int
            From :meth:`add_topic`.
        log_time_ns : int
            Receive time [ns] on the recorder's clock.
        data : bytes
            The message's CDR bytes, stored unchanged.
        publish_time_ns : int, optional
            Send time [ns]; the log time if unknown.

        Raises
        ------
        BagError
            If the file cannot be written (then and for every later call).
        """
        # The recorder's per-message path: `_writing`'s work without a context manager.
        if self._failure:
            raise BagError(self._failure)
        try:
            self._mcap.add_message(channel_id, log_time_ns, data,
                                   log_time_ns if publish_time_ns is None else publish_time_ns)
        except OSError as err:
            raise self._die(err, 'writing a message') from None
        self._topics[channel_id].message_count += 1
        if self._start_ns is None or log_time_ns < self._start_ns:
            self._start_ns = log_time_ns
        if log_time_ns > self._end_ns:
            self._end_ns = log_time_ns
        if self._clock() >= self._flush_due_s and not self._closed:
            self.flush()

    def flush_if_due(self) -> bool:
        """Flush when ``flush_period_s`` has passed since the last flush; True if it did."""
        if self._closed or self._clock() < self._flush_due_s:
            return False
        self.flush()
        return True

    def flush(self) -> None:
        """Close the current chunk (with its message indexes) and hand it to the OS.

        Raises
        ------
        BagError
            If the file cannot be written.
        """
        with self._writing('flushing'):
            self._mcap.flush()  # type: ignore[no-untyped-call]
        self._flushed_count = self.message_count
        self._flush_due_s = self._clock() + self._flush_period_s

    def close(self) -> Path:
        """Write the summary, the ``rosbag2`` metadata record and ``metadata.yaml``.

        A dead writer (see :attr:`failure`) closes nothing more: its bag stays as a killed one.

        Returns
        -------
        pathlib.Path
            The bag folder.

        Raises
        ------
        BagError
            If the summary or ``metadata.yaml`` cannot be written (the MCAP records already on
            disk stay; without ``metadata.yaml`` the bag is one that bag-recover completes).
        """
        if self._closed:
            return self.folder
        info = self.metadata()
        with self._writing('closing the file'):
            self._mcap.add_metadata('rosbag2', {'serialized_metadata': _yaml(info),
                                                'ROS_DISTRO': ROS_DISTRO})
            self._mcap.finish()  # type: ignore[no-untyped-call]
            self._file.close()
        self._flushed_count = self.message_count
        self._closed = True
        # Written last and atomically: its presence is what marks the bag as complete.
        tmp = self.folder / (METADATA_FILE + '.tmp')
        try:
            tmp.write_text(_yaml({'rosbag2_bagfile_information': info}))
            os.replace(tmp, self.folder / METADATA_FILE)
        except OSError as err:
            tmp.unlink(missing_ok=True)
            self._failure = (f'{self.folder / METADATA_FILE}: cannot write '
                             f'({err.strerror or err}); {self.mcap_path.name} is complete '
                             f'with all {self.message_count} messages')
            raise BagError(self._failure) from None
        return self.folder

    def metadata(self) -> dict[str, Any]:
        """Return the ``rosbag2_bagfile_information`` mapping of the messages written so far."""
        start_ns = self._start_ns or 0
        duration_ns = self._end_ns - start_ns if self._start_ns is not None else 0
        count = self.message_count

        # Fresh dicts each time: a shared one would come out as a YAML anchor and alias.
        def span() -> dict[str, Any]:
            return {'starting_time': {'nanoseconds_since_epoch': start_ns},
                    'duration': {'nanoseconds': duration_ns}}

        return {
            'version': ROSBAG2_VERSION,
            'storage_identifier': STORAGE_ID,
            'relative_file_paths': [self.mcap_path.name],
            **span(),
            'message_count': count,
            'topics_with_message_count': [
                {'topic_metadata': {'name': t.name, 'type': t.type_info.msgtype,
                                    'serialization_format': SERIALIZATION,
                                    'offered_qos_profiles': t.offered_qos,
                                    'type_description_hash': t.type_info.rihs01},
                 'message_count': t.message_count}
                for t in self._topics.values()],
            # Chunk compression is internal to the MCAP file: rosbag2 reports none here.
            'compression_format': '',
            'compression_mode': '',
            'files': [{'path': self.mcap_path.name, **span(), 'message_count': count}],
            'custom_data': dict(self.custom_data) or None,
            'ros_distro': ROS_DISTRO,
        }

    def __enter__(self) -> 'BagWriter':
        return self

    def __exit__(self, *exc: object) -> None:
        # Close even on an error: what was recorded is worth a complete bag.
        if not self._failure:
            self.close()


class _FileSink:
    """The MCAP writer's output file: each write reaches the OS whole at once, or raises.

    mcap's Writer builds every record in memory (a whole chunk at a flush) and writes it in one
    call, so a buffer here would only delay errors. Without one, a failed write (``ENOSPC``)
    leaves nothing queued that closing the file would try, and fail, to write again; what is
    on disk is everything written before, and at most a torn record that readers stop at.
    """

    def __init__(self, path: Path) -> None:
        # O_EXCL: never overwrite a file (the folder is new, but be sure).
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        self._position = 0

    def write(self, data: bytes) -> int:
        view = memoryview(data)
        while view:
            written = os.write(self._fd, view)
            view = view[written:]
            self._position += written
        return len(data)

    def tell(self) -> int:
        return self._position

    def flush(self) -> None:
        """Nothing is buffered here (no fsync: see the module docstring)."""

    def close(self) -> None:
        fd, self._fd = self._fd, -1
        if fd >= 0:
            os.close(fd)


def _yaml(value: object) -> str:
    return str(yaml.safe_dump(value, default_flow_style=False, sort_keys=False))
