"""Complete an incomplete bag: a killed recorder's, a full disk's, a corrupt metadata (pure).

What is broken is decided by :func:`~flexlink_tools.bag_check.check_bag`, the check every
reader runs, so a bag a reader calls incomplete is one this module repairs, and a bag it calls
complete is left alone. A killed recorder leaves an MCAP file without summary or footer, and no
``metadata.yaml``: indexed readers (rosbags, ``mcap``'s seeking reader, Jazzy) refuse it; only
a streaming reader reads it. This module streams every complete record up to the first damaged
one (the unflushed or half-written tail), or up to the footer of an intact MCAP file whose
``metadata.yaml`` is corrupt, and writes them, with their schemas, channels and times
unchanged, into a new bag through :class:`~flexlink_tools.bag_writer.BagWriter`, whose
``metadata.yaml`` is rebuilt from those records (``custom_data`` taken from the MCAP file's
``rosbag2`` metadata record when it has one). The original is never touched unless
``in_place`` is asked for, and even then only replaced once the copy is complete.
"""

import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from mcap.records import Channel, Message, Schema

from flexlink_tools.bag_check import (
    METADATA_FILE,
    StreamResult,
    check_bag,
    find_mcap,
    stream_records,
)
from flexlink_tools.bag_types import TypeInfo, type_info_from_msgdef
from flexlink_tools.bag_writer import BagWriter, mcap_file_name
from flexlink_tools.errors import BagError

RECOVERED_SUFFIX = '-recovered'


@dataclass
class RecoveryReport:
    """What a recovery kept.

    Attributes
    ----------
    source : pathlib.Path
        The MCAP file read.
    output : pathlib.Path
        The complete bag folder written.
    topic_counts : dict of str to int
        Messages kept per topic [-].
    first_log_time_ns, last_log_time_ns : int
        Log times of the first and last kept messages [ns] (0 if none).
    stopped_at : str
        Why reading stopped: the damage at the tail, or '' if the file ended with its footer.
    dropped_bytes : int
        Bytes after the last complete record (the lost tail) [bytes].
    problem : str
        What :func:`~flexlink_tools.bag_check.check_bag` found broken.
    """

    source: Path
    output: Path
    topic_counts: dict[str, int] = field(default_factory=dict)
    first_log_time_ns: int = 0
    last_log_time_ns: int = 0
    stopped_at: str = ''
    dropped_bytes: int = 0
    problem: str = ''

    @property
    def message_count(self) -> int:
        """Messages kept [-]."""
        return sum(self.topic_counts.values())

    def summary(self) -> str:
        """One line for the CLI."""
        span_s = (self.last_log_time_ns - self.first_log_time_ns) / 1e9
        tail = (f'; dropped the damaged tail ({self.dropped_bytes} bytes: {self.stopped_at})'
                if self.stopped_at else '')
        return (f'recovered {self.message_count} messages on {len(self.topic_counts)} topics '
                f'({span_s:.3f} s) from {self.source} into {self.output}{tail} '
                f'(was: {self.problem})')


def recover_bag(path: str | Path, output: str | Path | None = None, *,
                in_place: bool = False) -> RecoveryReport:
    """Rewrite an incomplete bag into a complete one.

    Parameters
    ----------
    path : str or pathlib.Path
        The incomplete bag folder, or its MCAP file.
    output : str or pathlib.Path, optional
        New bag folder (must not exist); default: ``<folder>-recovered`` next to the input.
    in_place : bool
        Replace the input folder by the recovered bag (only after the copy is complete).

    Returns
    -------
    RecoveryReport

    Raises
    ------
    BagError
        If the input is missing, empty, not MCAP, or already complete (by the check of
        :func:`~flexlink_tools.bag_check.check_bag` with ``deep``); or the output exists.
    """
    check = check_bag(path, deep=True)
    if check.complete:
        msg = (f'{check.folder} is already a complete bag ({METADATA_FILE}, summary and every '
               'record intact): nothing to do')
        raise BagError(msg)
    source, folder = check.mcap, check.folder
    if in_place and output is not None:
        msg = 'give either an output folder or in_place, not both'
        raise BagError(msg)
    final = folder if in_place else Path(output or f'{folder}{RECOVERED_SUFFIX}')
    target = folder.with_name(f'.{folder.name}.recovering') if in_place else final
    report = RecoveryReport(source=source, output=final, problem=check.problem)
    writer = BagWriter(target, mcap_name=mcap_file_name(final))
    try:
        _copy_records(source, writer, report)
    except BagError:
        writer.close()
        shutil.rmtree(target)  # a half-made copy is worth nothing; the original is intact
        raise
    writer.close()
    if in_place:
        shutil.rmtree(folder)
        target.rename(final)
    return report


def stream_counts(path: str | Path) -> dict[str, int]:
    """Messages per topic that a streaming reader finds, e.g. in a recording still running.

    Raises
    ------
    BagError
        As :func:`~flexlink_tools.bag_check.find_mcap`.
    """
    source = find_mcap(path)
    topics: dict[int, str] = {}
    report = RecoveryReport(source=source, output=source)
    for record in stream_records(source, StreamResult()):
        if isinstance(record, Channel):
            topics[record.id] = record.topic
            report.topic_counts.setdefault(record.topic, 0)
        elif isinstance(record, Message) and record.channel_id in topics:
            _count(report, topics[record.channel_id], record.log_time)
    return report.topic_counts


def _copy_records(source: Path, writer: BagWriter, report: RecoveryReport) -> None:
    """Stream ``source`` into ``writer`` until its footer or its first damaged record."""
    schemas: dict[int, Schema] = {}
    channels: dict[int, int] = {}  # source channel id -> writer channel id
    topics: dict[int, str] = {}
    stream = StreamResult()
    for record in stream_records(source, stream):
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel) and record.id not in channels:
            channels[record.id] = writer.add_topic(
                record.topic, _type_info(schemas.get(record.schema_id), record),
                _offered_qos(record))
            topics[record.id] = record.topic
        elif isinstance(record, Message) and record.channel_id in channels:
            writer.write(channels[record.channel_id], record.log_time, record.data,
                         record.publish_time)
            _count(report, topics[record.channel_id], record.log_time)
    report.stopped_at, report.dropped_bytes = stream.stopped_at, stream.dropped_bytes
    writer.custom_data.update(_custom_data(stream.rosbag2_metadata))


def _custom_data(rosbag2_record: dict[str, str]) -> dict[str, str]:
    """``custom_data`` of the metadata a closed bag embeds in its MCAP file ({} if none)."""
    try:
        info = yaml.safe_load(rosbag2_record.get('serialized_metadata', '') or '{}')
        custom = info.get('custom_data') or {}
    except (yaml.YAMLError, AttributeError):
        return {}
    return {str(k): str(v) for k, v in custom.items()} if isinstance(custom, dict) else {}


def _count(report: RecoveryReport, topic: str, log_time_ns: int) -> None:
    report.topic_counts[topic] = report.topic_counts.get(topic, 0) + 1
    if report.message_count == 1:
        report.first_log_time_ns = log_time_ns
    report.first_log_time_ns = min(report.first_log_time_ns, log_time_ns)
    report.last_log_time_ns = max(report.last_log_time_ns, log_time_ns)


def _type_info(schema: Schema | None, channel: Channel) -> TypeInfo:
    if schema is None:
        msg = f'channel {channel.topic!r} has no schema in the file: cannot store its type'
        raise BagError(msg)
    info = type_info_from_msgdef(schema.name, schema.data.decode())
    stored = channel.metadata.get('topic_type_hash')
    return TypeInfo(info.msgtype, info.msgdef, stored) if stored else info


def _offered_qos(channel: Channel) -> list[dict[str, Any]]:
    try:
        qos = yaml.safe_load(channel.metadata.get('offered_qos_profiles', '') or '[]')
    except yaml.YAMLError:
        return []
    return qos if isinstance(qos, list) else []
