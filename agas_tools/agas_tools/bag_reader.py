"""Read AGAS bags (MCAP, rosbag2 layout): messages, metadata, and a drop as numpy arrays.

Two paths, both on ``mcap`` + ``mcap_ros2`` (no rclpy needed):

* a complete file (summary and index present) is read with ``mcap``'s seeking reader, in
  log-time order;
* a file without summary (a killed recorder) is read record by record from the start
  (:class:`RecordStream`), in file order, up to the first truncated or corrupt record;
  ``agas bag recover`` writes such a file out again as a complete bag.

:func:`load_drop` turns a drop's bag into arrays (truth, GPS fixes in ENU about the plan's
origin, compass headings, the plan, guidance status, riser commands) for ``agas bag
info``, ``agas plot`` and the tests. Time axes are header stamps in seconds (sim time in
SITL: seconds since release).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import datetime, timezone
import io
import json
import mmap
import os
from pathlib import Path
import re
import struct
from typing import Any, BinaryIO
import zlib

from agas_common.conventions import (
    GRAPH_TOPICS,
    NAMESPACE,
    qualified,
    TOPIC_CLOCK,
    TOPIC_FIX,
    TOPIC_HEADING,
    TOPIC_PLAN,
    TOPIC_RISER_COMMAND,
    TOPIC_STATUS,
    TOPIC_TRUTH,
)
from agas_tools.bag_writer import RUN_METADATA_NAME
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.reader import SeekingReader
from mcap.records import (
    Channel,
    Chunk,
    Footer,
    Header,
    Message,
    Metadata,
    Schema,
)
from mcap.stream_reader import breakup_chunk
from mcap_ros2.decoder import DecoderFactory
import numpy as np
from numpy.typing import NDArray
import yaml

MCAP_MAGIC = b'\x89MCAP0\r\n'
_OP_HEADER, _OP_FOOTER, _OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK = 1, 2, 3, 4, 5, 6
_OP_METADATA, _OP_DATA_END = 0x0C, 0x0F
_MAX_RECORD_BYTES = 1 << 31
_RESYNC_OPCODES = (_OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK, _OP_METADATA,
                   _OP_DATA_END)
_RESYNC_OPCODES_CHUNKED = (_OP_CHUNK, _OP_METADATA, _OP_DATA_END)
_KNOWN_OPCODES = frozenset(range(0x01, 0x10))
_FOOTER_BYTES = 9 + 8 + 8 + 4
_FIXED_LENGTHS = {_OP_FOOTER: 20, _OP_DATA_END: 4}
DAMAGE_ERRORS: tuple[type[BaseException], ...] = (
    McapError, ValueError, struct.error, UnicodeDecodeError, OverflowError, EOFError,
    KeyError, IndexError, MemoryError)
"""What ``mcap`` (and the CDR decoder) raise on damaged bytes."""

FloatArray = NDArray[np.float64]

WALL_CLOCK_MIN_NS = 946_684_800 * 1_000_000_000
"""2000-01-01 UTC: earlier times are sim time (seconds since release)."""


def format_time(ns: int, sim_suffix: str = ' (sim time)') -> str:
    """Format a log time or stamp: seconds for sim time, a UTC date and time otherwise."""
    if ns < WALL_CLOCK_MIN_NS:
        return f'{ns / 1_000_000_000:.3f} s{sim_suffix}'
    moment = datetime.fromtimestamp(ns / 1_000_000_000, tz=timezone.utc)
    return moment.strftime('%Y-%m-%d %H:%M:%S.%f')[:-3] + ' UTC'


class BagReadError(Exception):
    """A bag cannot be read at all (missing, unreadable, not an MCAP file)."""


@dataclass(frozen=True)
class BagMessage:
    """One decoded message of a bag."""

    topic: str
    type_name: str
    log_time_ns: int
    publish_time_ns: int
    message: Any


@dataclass(frozen=True)
class DamagedSpan:
    """A stretch of a file that could not be read; reading resumed at ``end_byte``.

    ``last_log_time_ns`` / ``next_log_time_ns``: log times of the last message read before
    and the first message read after the damage (None at the file's start or end), so the
    lost time span is their difference.
    """

    start_byte: int
    end_byte: int
    reason: str
    last_log_time_ns: int | None
    next_log_time_ns: int | None

    def describe(self) -> str:
        """One line: where, why, and how much log time the damage covers."""
        span = f'bytes {self.start_byte}..{self.end_byte} unreadable ({self.reason})'
        if self.last_log_time_ns is not None and self.next_log_time_ns is not None:
            lost = (self.next_log_time_ns - self.last_log_time_ns) / 1e9
            return (f'{span}: messages between log time {format_time(self.last_log_time_ns)} '
                    f'and {format_time(self.next_log_time_ns)} lost ({lost:.3f} s)')
        if self.last_log_time_ns is not None:
            return f'{span}: everything after log time {format_time(self.last_log_time_ns)} lost'
        return span


@dataclass
class RawBag:
    """Everything read from a file's records, skipping damaged stretches."""

    library: str = ''
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    metadata: list[Metadata] = field(default_factory=list)
    complete: bool = False
    error: str | None = None
    good_bytes: int = 0
    file_bytes: int = 0
    damage: list[DamagedSpan] = field(default_factory=list)
    summary_schemas: dict[int, Schema] = field(default_factory=dict)
    summary_channels: dict[int, Channel] = field(default_factory=dict)


ROSBAG2_METADATA_FILE = 'metadata.yaml'
"""The bag description rosbag2 writes next to its storage files in a bag directory."""


def _directory_metadata(directory: Path) -> dict[str, Any]:
    """Parse a bag directory's metadata.yaml ({} when it has none or it is not readable)."""
    try:
        data = yaml.safe_load((directory / ROSBAG2_METADATA_FILE).read_text(encoding='utf-8'))
    except (OSError, yaml.YAMLError):
        return {}
    info = data.get('rosbag2_bagfile_information') if isinstance(data, dict) else None
    return info if isinstance(info, dict) else {}


def resolve_bag_file(path: str | os.PathLike[str]) -> Path:
    """Return the MCAP file of a bag: the path itself, or the .mcap of a rosbag2 directory.

    A directory (``ros2 bag record``, rosbags' Writer) names its storage files in
    ``metadata.yaml`` (``relative_file_paths``); without one, its only ``*.mcap`` file is
    taken.

    Raises:
        BagReadError: a directory with no MCAP file, with several (a split bag), or whose
            storage is not MCAP (sqlite3).
    """
    path = Path(path)
    if not path.is_dir():
        return path
    info = _directory_metadata(path)
    storage = str(info.get('storage_identifier', 'mcap'))
    if storage != 'mcap':
        raise BagReadError(f'{path}: a rosbag2 directory of {storage} storage; only MCAP is '
                           'read (convert it: ros2 bag convert)')
    names = info.get('relative_file_paths')
    files = ([path / str(n) for n in names] if isinstance(names, list) and names
             else sorted(path.glob('*.mcap')))
    if not files:
        raise BagReadError(f'{path}: a directory without an MCAP file '
                           f'(no {ROSBAG2_METADATA_FILE} file list, no *.mcap)')
    if len(files) > 1:
        raise BagReadError(f'{path}: a split bag of {len(files)} files; only one-file bags '
                           f'are read (give one file, e.g. {files[0]})')
    return files[0]


def directory_type_hashes(path: str | os.PathLike[str]) -> dict[str, str]:
    """Return topic -> recorded ``RIHS01_...`` type hash of a bag directory's metadata.yaml."""
    path = Path(path)
    if not path.is_dir():
        return {}
    hashes = {}
    for entry in _directory_metadata(path).get('topics_with_message_count') or []:
        meta = entry.get('topic_metadata') if isinstance(entry, dict) else None
        if isinstance(meta, dict) and meta.get('type_description_hash'):
            hashes[str(meta.get('name'))] = str(meta['type_description_hash'])
    return hashes


def _open(path: str | os.PathLike[str]) -> BinaryIO:
    path = resolve_bag_file(path)
    try:
        return open(path, 'rb')
    except FileNotFoundError:
        raise BagReadError(f'{path}: no such file') from None
    except IsADirectoryError:
        raise BagReadError(f'{path}: is a directory, not an MCAP file') from None
    except OSError as exc:
        raise BagReadError(f'{path}: cannot read: {exc.strerror}') from None


class RecordStream:
    """Iterate over the data-section records of an MCAP file from its start.

    Yields Schema, Channel, Message (chunks are opened) and Metadata records in file
    order. A record that is truncated or fails its CRC does not end the stream: reading
    resumes at the next offset where a chunk passes its CRC (or a record parses and is
    followed by another plausible record), and the skipped stretch is listed in
    ``bag.damage``. ``bag.error`` describes the first damage, or the end of a file
    without summary. ``bag.complete`` is set when the data section ended normally (a
    DataEnd record), i.e. the writer closed the file.

    Raises:
        BagReadError: if the file cannot be opened or does not start like an MCAP file.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = resolve_bag_file(path)
        self.bag = RawBag()
        self._last_log_time: int | None = None
        self._pending: tuple[int, int, str] | None = None
        self._chunked = False

    def __iter__(self) -> Iterator[Schema | Channel | Message | Metadata]:
        with _open(self.path) as stream:
            size = os.fstat(stream.fileno()).st_size
            self.bag.file_bytes = size
            if size < len(MCAP_MAGIC) or stream.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
                raise BagReadError(f'{self.path}: not an MCAP file (bad magic)')
            with mmap.mmap(stream.fileno(), 0, access=mmap.ACCESS_READ) as data:
                yield from self._records(data)

    def _records(self, data: mmap.mmap) -> Iterator[Schema | Channel | Message | Metadata]:
        offset = len(MCAP_MAGIC)
        self.bag.good_bytes = offset
        while True:
            if offset >= len(data):
                self._close_damage(None)
                if self.bag.error is None:
                    self.bag.error = f'file ends at byte {offset} without a summary'
                return
            parsed = self._record_at(data, offset)
            if isinstance(parsed, str):
                self._chunked = self._chunked or data[offset] == _OP_CHUNK
                self._open_damage(offset, parsed)
                resume = self._resync(data, offset)
                if resume is None:
                    self._close_damage(None, end_byte=len(data))
                    return
                self._close_damage(resume)
                offset = resume
                continue
            opcode, records, next_offset = parsed
            self._chunked = self._chunked or opcode == _OP_CHUNK
            self.bag.good_bytes += next_offset - offset
            offset = next_offset
            if opcode == _OP_DATA_END:
                self._close_damage(None)
                self.bag.complete = not self.bag.damage
                self._read_summary_definitions(data, offset)
                return
            for record in records:
                if isinstance(record, Schema):
                    self.bag.schemas[record.id] = record
                elif isinstance(record, Channel):
                    self.bag.channels[record.id] = record
                elif isinstance(record, Metadata):
                    self.bag.metadata.append(record)
                elif isinstance(record, Message):
                    self._note_message(record.log_time)
                yield record

    def _read_summary_definitions(self, data: mmap.mmap, offset: int) -> None:
        """Keep the schemas and channels the summary section repeats (not yielded)."""
        while offset < len(data):
            parsed = self._record_at(data, offset)
            if isinstance(parsed, str) or parsed[0] == _OP_FOOTER:
                return
            for record in parsed[1]:
                if isinstance(record, Schema):
                    self.bag.summary_schemas[record.id] = record
                elif isinstance(record, Channel):
                    self.bag.summary_channels[record.id] = record
            offset = parsed[2]

    def _record_at(self, data: mmap.mmap, offset: int) -> tuple[int, list[Any], int] | str:
        """(opcode, records, next offset) of the record at ``offset``, or why it is bad."""
        if offset + 9 > len(data):
            return f'truncated record header at byte {offset}'
        opcode, length = struct.unpack_from('<BQ', data, offset)
        if length > min(_MAX_RECORD_BYTES, len(data) - offset - 9):
            if offset + 9 + length > len(data) and length <= _MAX_RECORD_BYTES:
                return (f'truncated record (opcode 0x{opcode:02x}) at byte {offset}: '
                        f'{len(data) - offset - 9} of {length} bytes present')
            return f'corrupt record at byte {offset} (length {length})'
        if _FIXED_LENGTHS.get(opcode, length) != length:
            return f'corrupt record (opcode 0x{opcode:02x}) at byte {offset}: length {length}'
        body = data[offset + 9:offset + 9 + length]
        try:
            records = self._parse(opcode, body)
        except DAMAGE_ERRORS as exc:
            return f'corrupt record (opcode 0x{opcode:02x}) at byte {offset}: {exc}'
        return opcode, records, offset + 9 + length

    def _resync(self, data: mmap.mmap, damaged: int) -> int | None:
        """Return the first offset after the record at ``damaged`` where reading can resume.

        First the end of the damaged record as its header gives it (a chunk whose CRC
        failed is dropped whole), else the next trustworthy record: in a chunked file
        only a chunk whose CRC passes, a metadata record or the data end, so that
        reading never resumes inside a damaged chunk's unverified records.
        """
        if damaged + 9 <= len(data):
            length = struct.unpack_from('<Q', data, damaged + 1)[0]
            skip = damaged + 9 + length
            if skip == len(data):
                return None
            if skip < len(data) and self._trustworthy(data, skip):
                return skip
        opcodes = _RESYNC_OPCODES_CHUNKED if self._chunked else _RESYNC_OPCODES
        position = damaged + 1
        while position + 9 <= len(data):
            found = [c for c in (data.find(bytes([code]), position) for code in opcodes)
                     if c >= 0]
            if not found:
                return None
            offset = min(found)
            if self._trustworthy(data, offset):
                return offset
            position = offset + 1
        return None

    def _trustworthy(self, data: mmap.mmap, offset: int) -> bool:
        """Tell whether a record parses at ``offset`` and checks: by CRC, or a plausible next."""
        parsed = self._record_at(data, offset)
        if isinstance(parsed, str):
            return False
        opcode, _, next_offset = parsed
        if opcode == _OP_CHUNK and struct.unpack_from('<I', data, offset + 9 + 24)[0] != 0:
            return True  # its CRC was checked
        if self._chunked and opcode not in _RESYNC_OPCODES_CHUNKED:
            return False
        if next_offset == len(data):
            return False
        return not isinstance(self._record_at(data, next_offset), str)

    def _note_message(self, log_time: int) -> None:
        if self._pending is not None:
            start, end, reason = self._pending
            self.bag.damage.append(DamagedSpan(start, end, reason, self._last_log_time,
                                               log_time))
            self._pending = None
        self._last_log_time = log_time

    def _open_damage(self, offset: int, reason: str) -> None:
        if self.bag.error is None:
            self.bag.error = reason
        if self._pending is None:
            self._pending = (offset, offset, reason)

    def _close_damage(self, resume: int | None, end_byte: int | None = None) -> None:
        """Resumed at ``resume`` (the span stays open until the next message) or stopped."""
        if self._pending is None:
            return
        start, _, reason = self._pending
        if resume is not None:
            self._pending = (start, resume, reason)
            return
        end = end_byte if end_byte is not None else self._pending[1]
        self.bag.damage.append(DamagedSpan(start, end, reason, self._last_log_time, None))
        self._pending = None

    def _parse(self, opcode: int, body: bytes) -> list[Any]:
        data = ReadDataStream(io.BytesIO(body))
        if opcode == _OP_HEADER:
            header = Header.read(data)
            self.bag.library = header.library
            return []
        if opcode == _OP_SCHEMA:
            return [Schema.read(data)]
        if opcode == _OP_CHANNEL:
            return [Channel.read(data)]
        if opcode == _OP_MESSAGE:
            return [Message.read(data, len(body))]
        if opcode == _OP_METADATA:
            return [Metadata.read(data)]
        if opcode == _OP_CHUNK:
            chunk = Chunk.read(data)
            if len(chunk.data) < chunk.uncompressed_size and not chunk.compression:
                raise ValueError('chunk data shorter than declared')
            return list(breakup_chunk(chunk, validate_crc=True))
        if opcode == _OP_FOOTER:
            Footer.read(data)
        elif opcode not in _KNOWN_OPCODES and opcode < 0x80:  # 0x80-0xff: private records
            raise ValueError(f'unknown opcode 0x{opcode:02x}')
        return []


def scan(path: str | os.PathLike[str]) -> RawBag:
    """Read a whole file record by record (schemas, channels, metadata; messages counted)."""
    stream = RecordStream(path)
    for _ in stream:
        pass
    return stream.bag


def has_summary(path: str | os.PathLike[str]) -> bool:
    """Tell whether the file has a readable footer and summary (the writer closed it)."""
    with _open(path) as stream:
        try:
            reader = SeekingReader(stream)
            summary = reader.get_summary()
            if summary is None:
                return False
            size = os.fstat(stream.fileno()).st_size
            footer_start = size - len(MCAP_MAGIC) - _FOOTER_BYTES
            stream.seek(footer_start + 9)
            summary_start, _, summary_crc = struct.unpack('<QQI', stream.read(20))
            if not _at(stream, summary_start - 13, _OP_DATA_END):
                return False  # the summary's offsets do not describe this file
            if summary_crc:
                stream.seek(summary_start)
                covered = stream.read(footer_start + 9 + 16 - summary_start)
                if zlib.crc32(covered) != summary_crc:
                    return False  # a damaged summary: read the records instead
            return all(_at(stream, index.chunk_start_offset, _OP_CHUNK)
                       for index in summary.chunk_indexes)
        except DAMAGE_ERRORS + (OSError,):
            return False


def summary_definitions(path: str | os.PathLike[str]
                        ) -> tuple[dict[int, Schema], dict[int, Channel]]:
    """Return the schemas and channels that a file's summary section repeats (or none).

    Found by reading the records (not by the footer's offsets, which a cut invalidates),
    so messages whose chunk of definitions was damaged can still be decoded.
    """
    bag = scan(path)
    return bag.summary_schemas, bag.summary_channels


def _at(stream: BinaryIO, offset: int, opcode: int) -> bool:
    """Whether a record with ``opcode`` starts at ``offset`` of ``stream``."""
    if offset < len(MCAP_MAGIC):
        return False
    stream.seek(offset)
    return stream.read(1) == bytes([opcode])


class MessageStream:
    """Iterable of :class:`BagMessage` of a file (see :func:`read_messages`)."""

    def __init__(self, path: str | os.PathLike[str],
                 topics: Iterable[str] | None = None, indexed: bool | None = None) -> None:
        self.path = resolve_bag_file(path)
        self.topics = set(topics) if topics is not None else None
        self.indexed = has_summary(self.path) if indexed is None else indexed
        self.error: str | None = None

    def __iter__(self) -> Iterator[BagMessage]:
        factory = DecoderFactory()
        if self.indexed:
            yielded = False
            try:
                with _open(self.path) as stream:
                    reader = SeekingReader(stream, decoder_factories=[factory])
                    topics = sorted(self.topics) if self.topics is not None else None
                    for schema, channel, message, decoded in reader.iter_decoded_messages(
                            topics=topics, log_time_order=True):
                        yielded = True
                        yield BagMessage(channel.topic, schema.name if schema else '',
                                         message.log_time, message.publish_time, decoded)
                return
            except DAMAGE_ERRORS as exc:
                if yielded:
                    raise BagReadError(f'{self.path}: damaged ({exc}); repair it with: agas '
                                       f'bag recover {self.path} OUT.mcap') from None
                # the summary is readable but does not match the data: read record by record
        records = RecordStream(self.path)
        decoders: dict[int, Any] = {}
        for record in records:
            if not isinstance(record, Message):
                continue
            channel = records.bag.channels.get(record.channel_id)
            if channel is None or (self.topics is not None and channel.topic not in self.topics):
                continue
            schema = records.bag.schemas.get(channel.schema_id)
            if record.channel_id not in decoders:
                decoders[record.channel_id] = factory.decoder_for(channel.message_encoding,
                                                                  schema)
            decoder = decoders[record.channel_id]
            if decoder is None:
                continue
            try:
                message = decoder(record.data)
            except DAMAGE_ERRORS:
                continue  # a message whose bytes do not decode: counted as lost below
            yield BagMessage(channel.topic, schema.name if schema else '', record.log_time,
                             record.publish_time, message)
        self.error = records.bag.error


def read_messages(path: str | os.PathLike[str], topics: Iterable[str] | None = None,
                  indexed: bool | None = None) -> MessageStream:
    """Iterate over the decoded messages of a bag: log-time order if indexed, else file order.

    A file without summary is read up to its first damaged record; after iteration,
    ``.error`` says where it stopped (None for a complete file). ``indexed``: whether the
    file has a summary, if the caller knows already (None: looked up).

    Raises:
        BagReadError: if the file cannot be read at all.
    """
    return MessageStream(path, topics, indexed)


@dataclass(frozen=True)
class TopicSummary:
    """One topic of a bag."""

    name: str
    type_name: str
    message_count: int
    metadata: Mapping[str, str]


@dataclass(frozen=True)
class BagSummary:
    """What ``agas bag info`` shows of a file, from its summary or by a scan."""

    path: Path
    indexed: bool
    library: str
    topics: list[TopicSummary]
    message_count: int
    start_ns: int | None
    end_ns: int | None
    metadata: dict[str, dict[str, str]]
    error: str | None
    file_bytes: int

    @property
    def duration_ns(self) -> int:
        """Log-time span of the messages, ns."""
        if self.start_ns is None or self.end_ns is None:
            return 0
        return self.end_ns - self.start_ns


def summarize(path: str | os.PathLike[str]) -> BagSummary:
    """Topics, counts, time span and metadata of a bag (complete or not).

    Raises:
        BagReadError: if the file cannot be read at all.
    """
    path = resolve_bag_file(path)
    if has_summary(path):
        try:
            return _summarize_indexed(path)
        except DAMAGE_ERRORS:
            pass  # a summary that does not match the data: count by scanning instead
    return _summarize_scan(path)


def _summarize_indexed(path: Path) -> BagSummary:
    with _open(path) as stream:
        reader = SeekingReader(stream)
        header = reader.get_header()
        summary = reader.get_summary()
        assert summary is not None
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        stats = summary.statistics
        counts = dict(stats.channel_message_counts) if stats else {}
        topics = [TopicSummary(ch.topic, summary.schemas[ch.schema_id].name
                               if ch.schema_id in summary.schemas else '',
                               counts.get(ch.id, 0), dict(ch.metadata))
                  for ch in summary.channels.values()]
        total = stats.message_count if stats else 0
        start = stats.message_start_time if stats and total else None
        end = stats.message_end_time if stats and total else None
        size = os.fstat(stream.fileno()).st_size
    return BagSummary(path, True, header.library, topics, total, start, end, metadata,
                      None, size)


def _summarize_scan(path: Path) -> BagSummary:
    stream = RecordStream(path)
    counts = {}
    start = end = None
    for record in stream:
        if isinstance(record, Message):
            counts[record.channel_id] = counts.get(record.channel_id, 0) + 1
            start = record.log_time if start is None else min(start, record.log_time)
            end = record.log_time if end is None else max(end, record.log_time)
    bag = stream.bag
    topics = [TopicSummary(ch.topic, bag.schemas[ch.schema_id].name
                           if ch.schema_id in bag.schemas else '',
                           counts.get(ch.id, 0), dict(ch.metadata))
              for ch in bag.channels.values()]
    metadata = {m.name: dict(m.metadata) for m in bag.metadata}
    return BagSummary(path, False, bag.library, topics, sum(counts.values()), start, end,
                      metadata, bag.error, bag.file_bytes)


def parse_run_metadata(record: Mapping[str, str]) -> dict[str, Any]:
    """Decode an ``agas_run`` record (JSON texts; a value that is not JSON stays a string)."""
    decoded: dict[str, Any] = {}
    for key, text in record.items():
        try:
            decoded[key] = json.loads(text)
        except ValueError:
            decoded[key] = text
    return decoded


# -- a drop as arrays --------------------------------------------------------------------

def stamp_s(stamp: Any) -> float:
    """Convert a builtin_interfaces/Time to seconds."""
    return float(stamp.sec) + float(stamp.nanosec) * 1e-9


def quaternion_to_heading_deg(quaternion_xyzw: Any) -> FloatArray:
    """Compass heading (0 = north, clockwise, deg in [0, 360)) of ENU yaw quaternions.

    ``heading_deg = (90 - degrees(yaw_enu)) mod 360`` (ARCHITECTURE.md, Conventions).
    """
    from agas_sensors.compass import quaternion_xyzw_to_yaw_enu_rad, yaw_enu_rad_to_heading_deg
    return yaw_enu_rad_to_heading_deg(quaternion_xyzw_to_yaw_enu_rad(quaternion_xyzw))


def _empty(*shape: int) -> FloatArray:
    return np.zeros((0, *shape), dtype=np.float64)


@dataclass(frozen=True)
class TruthSeries:
    """PlantState stream (ground truth), sorted by stamp."""

    stamp_s: FloatArray = field(default_factory=_empty)
    t_s: FloatArray = field(default_factory=_empty)
    step: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, np.int64))
    pos_enu_m: FloatArray = field(default_factory=lambda: _empty(3))
    vel_enu_m_s: FloatArray = field(default_factory=lambda: _empty(3))
    wind_enu_m_s: FloatArray = field(default_factory=lambda: _empty(3))
    heading_deg: FloatArray = field(default_factory=_empty)
    released: NDArray[np.bool_] = field(default_factory=lambda: np.zeros((0, 4), bool))
    inputs_used: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, np.int64))
    landed: NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, bool))

    def __len__(self) -> int:
        return int(self.stamp_s.size)


@dataclass(frozen=True)
class FixSeries:
    """NavSatFix stream; ``pos_enu_m`` about the plan's origin (NaN without a plan)."""

    stamp_s: FloatArray = field(default_factory=_empty)
    lat_deg: FloatArray = field(default_factory=_empty)
    lon_deg: FloatArray = field(default_factory=_empty)
    alt_m: FloatArray = field(default_factory=_empty)
    status: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, np.int64))
    pos_enu_m: FloatArray = field(default_factory=lambda: _empty(3))

    @property
    def valid(self) -> NDArray[np.bool_]:
        """Usable fixes: status >= STATUS_FIX (0) and finite coordinates."""
        return (self.status >= 0) & np.isfinite(self.lat_deg) & np.isfinite(self.lon_deg) \
            & np.isfinite(self.alt_m)

    def __len__(self) -> int:
        return int(self.stamp_s.size)


@dataclass(frozen=True)
class HeadingSeries:
    """QuaternionStamped compass stream, as compass headings."""

    stamp_s: FloatArray = field(default_factory=_empty)
    quaternion_xyzw: FloatArray = field(default_factory=lambda: _empty(4))
    heading_deg: FloatArray = field(default_factory=_empty)

    def __len__(self) -> int:
        return int(self.stamp_s.size)


@dataclass(frozen=True)
class PlanData:
    """The (last) PlannedTrajectory of the bag."""

    stamp_s: float
    plan_id: str
    canopy: str
    origin_lat_deg: float
    origin_lon_deg: float
    origin_alt_m: float
    target_en_m: FloatArray
    carp_en_m: FloatArray
    release_altitude_m: float
    time_s: FloatArray
    altitude_m: FloatArray
    east_m: FloatArray
    north_m: FloatArray


@dataclass(frozen=True)
class StatusSeries:
    """GuidanceStatus stream."""

    stamp_s: FloatArray = field(default_factory=_empty)
    mode: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, np.int64))
    faults: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, np.int64))
    altitude_m: FloatArray = field(default_factory=_empty)
    planned_en_m: FloatArray = field(default_factory=lambda: _empty(2))
    error_en_m: FloatArray = field(default_factory=lambda: _empty(2))
    error_m: FloatArray = field(default_factory=_empty)
    cone_radius_m: FloatArray = field(default_factory=_empty)
    heading_deg: FloatArray = field(default_factory=_empty)
    control_on: NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, bool))
    inputs_used: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, np.int64))
    inputs_remaining: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, np.int64))

    def __len__(self) -> int:
        return int(self.stamp_s.size)


@dataclass(frozen=True)
class CommandSeries:
    """RiserCommand stream; ``release`` columns are risers A, B, C, D."""

    stamp_s: FloatArray = field(default_factory=_empty)
    release: NDArray[np.bool_] = field(default_factory=lambda: np.zeros((0, 4), bool))
    inputs_used: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, np.int64))
    inputs_remaining: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, np.int64))

    def __len__(self) -> int:
        return int(self.stamp_s.size)


@dataclass(frozen=True)
class DropData:
    """A drop's bag as arrays; a stream missing from the bag is empty (len 0)."""

    path: Path
    topics: dict[str, str]
    truth: TruthSeries
    fixes: FixSeries
    headings: HeadingSeries
    plan: PlanData | None
    status: StatusSeries
    commands: CommandSeries
    clock_s: FloatArray
    run: dict[str, Any]
    error: str | None
    fix_origin: str = 'plan'
    """Origin of ``fixes.pos_enu_m``: ``'plan'`` (the target), ``'last fix'`` (a bag
    without a plan: the last valid fix, where the load came to rest) or ``''`` (no fix)."""


@dataclass(frozen=True)
class DropOutcome:
    """Where and how a drop ended."""

    landed: bool
    landing_t_s: float | None
    landing_en_m: FloatArray | None
    target_en_m: FloatArray | None
    miss_m: float | None
    inputs_used_command: int | None
    inputs_used_status: int | None
    inputs_used_plant: int | None


def find_graph_topics(bag_topics: Mapping[str, str],
                      namespace: str | None = None) -> dict[str, str]:
    """Map each relative graph topic (GRAPH_TOPICS) to the bag topic that carries it.

    Args:
        bag_topics: topic name -> type name of the bag.
        namespace: the graph's namespace; None: any namespace, ``/agas`` preferred.

    Returns:
        relative topic -> fully qualified topic in the bag (absent streams left out).
    """
    found = {}
    for relative, (type_name, _qos) in GRAPH_TOPICS.items():
        if namespace is not None or relative.startswith('/'):
            name = qualified(relative, namespace or NAMESPACE)
            if bag_topics.get(name) == type_name:
                found[relative] = name
            continue
        candidates = sorted(t for t, ty in bag_topics.items()
                            if ty == type_name and (t.endswith('/' + relative)))
        preferred = qualified(relative, NAMESPACE)
        if preferred in candidates:
            found[relative] = preferred
        elif candidates:
            found[relative] = candidates[0]
    return found


def _sorted_columns(rows: Sequence[tuple[Any, ...]]) -> list[NDArray[Any]]:
    rows = sorted(rows, key=lambda r: r[0])
    return [np.asarray(column) for column in zip(*rows)] if rows else []


def find_fix_topic(bag_topics: Mapping[str, str], names: Mapping[str, str],
                   counts: Mapping[str, int] | None = None) -> str | None:
    """Return the bag's GPS topic: the graph's, else the NavSatFix topic with most messages.

    A flight's own bag carries its fixes on the driver's topic (``/gnss/fix``,
    ``/mavros/global_position/raw/fix``, ...): any ``sensor_msgs/msg/NavSatFix`` topic.
    """
    if TOPIC_FIX in names:
        return names[TOPIC_FIX]
    fix_type = GRAPH_TOPICS[TOPIC_FIX][0]
    fixes = sorted((t for t, ty in bag_topics.items() if ty == fix_type),
                   key=lambda t: (-(counts or {}).get(t, 0), t))
    return fixes[0] if fixes else None


def load_drop(path: str | os.PathLike[str], namespace: str | None = None, *,
              info: BagSummary | None = None, fix_topic: str | None = None) -> DropData:
    """Load a drop's bag into arrays (each stream sorted by header stamp).

    ``info``: the bag's :func:`summarize`, if the caller has it (None: read here).
    ``fix_topic``: the NavSatFix topic to read (None: :func:`find_fix_topic`).

    Fix positions are converted to ENU east and north and the height above the origin
    (``agas_sensors.geodesy.geodetic_to_local_m``) about the plan's origin, or, in a bag
    without a plan, about the last valid fix (``DropData.fix_origin``); headings from
    quaternions with ``heading_deg = (90 - degrees(yaw_enu)) mod 360``.

    Raises:
        BagReadError: if the file cannot be read at all, or ``fix_topic`` is not a
            NavSatFix topic of the bag.
    """
    from agas_sensors.geodesy import geodetic_to_local_m

    path = resolve_bag_file(path)
    info = info if info is not None else summarize(path)
    bag_topics = {t.name: t.type_name for t in info.topics}
    names = find_graph_topics(bag_topics, namespace)
    if fix_topic is not None:
        if bag_topics.get(fix_topic) != GRAPH_TOPICS[TOPIC_FIX][0]:
            raise BagReadError(f'{fix_topic}: not a {GRAPH_TOPICS[TOPIC_FIX][0]} topic of '
                               f'{path}')
        names[TOPIC_FIX] = fix_topic
    else:
        found = find_fix_topic(bag_topics, names,
                               {t.name: t.message_count for t in info.topics})
        if found is not None:
            names[TOPIC_FIX] = found
    by_name = {v: k for k, v in names.items()}
    rows: dict[str, list[tuple[Any, ...]]] = {k: [] for k in GRAPH_TOPICS}
    plan_msg = None
    stream = read_messages(path, topics=list(names.values()), indexed=info.indexed)
    for item in stream:
        relative = by_name[item.topic]
        m = item.message
        if relative == TOPIC_CLOCK:
            rows[relative].append((stamp_s(m.clock),))
        elif relative == TOPIC_TRUTH:
            p, v, w = m.position_enu_m, m.velocity_enu_m_s, m.wind_enu_m_s
            rows[relative].append((stamp_s(m.header.stamp), m.t_s, m.step, (p.x, p.y, p.z),
                                   (v.x, v.y, v.z), (w.x, w.y, w.z), m.heading_deg,
                                   tuple(bool(r) for r in m.released), m.inputs_used,
                                   bool(m.landed)))
        elif relative == TOPIC_FIX:
            rows[relative].append((stamp_s(m.header.stamp), m.latitude, m.longitude,
                                   m.altitude, m.status.status))
        elif relative == TOPIC_HEADING:
            q = m.quaternion
            rows[relative].append((stamp_s(m.header.stamp), (q.x, q.y, q.z, q.w)))
        elif relative == TOPIC_PLAN:
            plan_msg = m
        elif relative == TOPIC_STATUS:
            rows[relative].append((stamp_s(m.header.stamp), m.mode, m.faults, m.altitude_m,
                                   (m.planned_east_m, m.planned_north_m),
                                   (m.error_east_m, m.error_north_m), m.error_m,
                                   m.cone_radius_m, m.heading_deg, bool(m.control_on),
                                   m.inputs_used, m.inputs_remaining))
        elif relative == TOPIC_RISER_COMMAND:
            rows[relative].append((stamp_s(m.header.stamp),
                                   (bool(m.release_a), bool(m.release_b), bool(m.release_c),
                                    bool(m.release_d)), m.inputs_used, m.inputs_remaining))

    plan = None
    if plan_msg is not None:
        plan = PlanData(
            stamp_s(plan_msg.header.stamp), plan_msg.plan_id, plan_msg.canopy,
            float(plan_msg.origin_latitude_deg), float(plan_msg.origin_longitude_deg),
            float(plan_msg.origin_altitude_m),
            np.array([plan_msg.target_east_m, plan_msg.target_north_m], dtype=np.float64),
            np.array([plan_msg.carp_east_m, plan_msg.carp_north_m], dtype=np.float64),
            float(plan_msg.release_altitude_m),
            np.asarray(plan_msg.time_s, dtype=np.float64),
            np.asarray(plan_msg.altitude_m, dtype=np.float64),
            np.asarray(plan_msg.east_m, dtype=np.float64),
            np.asarray(plan_msg.north_m, dtype=np.float64))

    truth = TruthSeries()
    if rows[TOPIC_TRUTH]:
        c = _sorted_columns(rows[TOPIC_TRUTH])
        truth = TruthSeries(c[0].astype(float), c[1].astype(float), c[2].astype(np.int64),
                            c[3].astype(float), c[4].astype(float), c[5].astype(float),
                            c[6].astype(float), c[7].astype(bool), c[8].astype(np.int64),
                            c[9].astype(bool))
    fixes = FixSeries()
    fix_origin = 'plan' if plan is not None else ''
    if rows[TOPIC_FIX]:
        c = _sorted_columns(rows[TOPIC_FIX])
        lat, lon, alt = (c[i].astype(float) for i in (1, 2, 3))
        status_fix = c[4].astype(np.int64)
        usable = np.flatnonzero((status_fix >= 0) & np.isfinite(lat) & np.isfinite(lon)
                                & np.isfinite(alt))
        enu = np.full((lat.size, 3), np.nan)
        if plan is not None:
            origin = (plan.origin_lat_deg, plan.origin_lon_deg, plan.origin_alt_m)
        elif usable.size:
            origin = (lat[usable[-1]], lon[usable[-1]], alt[usable[-1]])
            fix_origin = 'last fix'
        if plan is not None or usable.size:
            with np.errstate(invalid='ignore'):
                enu = geodetic_to_local_m(lat, lon, alt, *origin)
        fixes = FixSeries(c[0].astype(float), lat, lon, alt, status_fix, enu)
    headings = HeadingSeries()
    if rows[TOPIC_HEADING]:
        c = _sorted_columns(rows[TOPIC_HEADING])
        quaternion = c[1].astype(float)
        headings = HeadingSeries(c[0].astype(float), quaternion,
                                 quaternion_to_heading_deg(quaternion))
    status = StatusSeries()
    if rows[TOPIC_STATUS]:
        c = _sorted_columns(rows[TOPIC_STATUS])
        status = StatusSeries(c[0].astype(float), c[1].astype(np.int64),
                              c[2].astype(np.int64), c[3].astype(float), c[4].astype(float),
                              c[5].astype(float), c[6].astype(float), c[7].astype(float),
                              c[8].astype(float), c[9].astype(bool), c[10].astype(np.int64),
                              c[11].astype(np.int64))
    commands = CommandSeries()
    if rows[TOPIC_RISER_COMMAND]:
        c = _sorted_columns(rows[TOPIC_RISER_COMMAND])
        commands = CommandSeries(c[0].astype(float), c[1].astype(bool),
                                 c[2].astype(np.int64), c[3].astype(np.int64))
    clock = np.sort(np.asarray([r[0] for r in rows[TOPIC_CLOCK]], dtype=np.float64))
    run = parse_run_metadata(info.metadata.get(RUN_METADATA_NAME, {}))
    return DropData(path, names, truth, fixes, headings, plan, status, commands, clock, run,
                    stream.error, fix_origin)


def drop_outcome(drop: DropData) -> DropOutcome | None:
    """Landing point, miss distance and inputs used of a drop (None: no truth, no commands).

    The landing point is the position of the last PlantState with ``landed``; the miss
    distance is its horizontal distance to the plan's target.
    """
    if not len(drop.truth) and not len(drop.commands) and not len(drop.status):
        return None
    landed_idx = np.flatnonzero(drop.truth.landed)
    landed = landed_idx.size > 0
    landing_en = landing_t = None
    if landed:
        last = landed_idx[-1]
        landing_en = drop.truth.pos_enu_m[last, :2].copy()
        landing_t = float(drop.truth.stamp_s[last])
    target = drop.plan.target_en_m if drop.plan is not None else None
    miss = float(np.hypot(*(landing_en - target))) \
        if landing_en is not None and target is not None else None
    return DropOutcome(
        landed, landing_t, landing_en, target, miss,
        int(drop.commands.inputs_used[-1]) if len(drop.commands) else None,
        int(drop.status.inputs_used[-1]) if len(drop.status) else None,
        int(drop.truth.inputs_used[-1]) if len(drop.truth) else None)


__all__ = [
    'BagMessage', 'BagReadError', 'BagSummary', 'CommandSeries', 'DropData', 'DropOutcome',
    'FixSeries', 'HeadingSeries', 'MessageStream', 'PlanData', 'RawBag', 'RecordStream',
    'StatusSeries', 'TopicSummary', 'TruthSeries', 'drop_outcome', 'find_graph_topics',
    'has_summary', 'load_drop', 'parse_run_metadata', 'quaternion_to_heading_deg',
    'read_messages', 'scan', 'stamp_s', 'summarize',
    'definition_difference', 'directory_type_hashes', 'find_fix_topic', 'parse_definition',
    'resolve_bag_file',
]


# --------------------------------------------------------------------------- definitions


def _type_text(node: Any) -> str:
    """Readable ``.msg`` form of a rosbags field type (``float64[9]``, ``string<=8``...)."""
    kind, detail = node
    name = getattr(kind, 'name', str(kind))
    if name == 'BASE':
        base, bound = detail
        return f'{base}<={bound}' if bound else str(base)
    if name == 'NAME':
        return str(detail)
    sub, count = detail
    if name == 'ARRAY':
        return f'{_type_text(sub)}[{count}]'
    return f'{_type_text(sub)}[<={count}]' if count else f'{_type_text(sub)}[]'


def parse_definition(type_name: str, text: str, encoding: str = 'ros2msg') -> dict[str, Any]:
    """Parse a concatenated message definition (a type and its dependencies) with rosbags.

    Type names come out normalized (``pkg/msg/Type``), whatever the text's form
    (``std_msgs/Header``, ``Header``, full names), so two writers' texts of one type parse
    to equal dictionaries: name -> (constants, fields).

    Raises:
        ValueError: the text does not parse.
    """
    try:
        if encoding == 'ros2idl':
            # MCAP's ros2idl: IDL files joined by a line of '=' and an 'IDL: pkg/msg/T' line.
            from rosbags.typesys import get_types_from_idl
            types: dict[str, Any] = {}
            for chunk in re.split(r'^=+[ \t]*$', text, flags=re.MULTILINE):
                body = re.sub(r'^\s*IDL: \S+[ \t]*$', '', chunk, count=1, flags=re.MULTILINE)
                if body.strip():
                    types.update(get_types_from_idl(body))
            return types
        from rosbags.typesys import get_types_from_msg
        return dict(get_types_from_msg(text, type_name))
    except Exception as exc:  # rosbags raises its own grammar errors
        raise ValueError(f'{type_name}: the definition does not parse: '
                         f'{str(exc).splitlines()[0] if str(exc) else type(exc).__name__}'
                         ) from None


def definition_difference(type_name: str, recorded: Mapping[str, Any],
                          installed: Mapping[str, Any]) -> str | None:
    """Return the first difference of two parsed definitions, None if they mean the same.

    Fields are compared in order, by name and type, nested types followed depth first
    (the wire format); then constants. The difference names the field path, e.g.
    ``field header.stamp.nanosec: recorded 'int32 nanosec', installed 'uint32 nanosec'``.
    """
    seen: set[str] = set()

    def walk(name: str, path: str) -> str | None:
        if name in seen:
            return None
        seen.add(name)
        if name not in recorded:
            at = f' (field {path[:-1]})' if path else ''
            return f'type {name}{at}: not in the recorded definition'
        if name not in installed:
            return f'type {name}: not installed'
        rec_consts, rec_fields = recorded[name]
        ins_consts, ins_fields = installed[name]
        for index in range(max(len(rec_fields), len(ins_fields))):
            rec = rec_fields[index] if index < len(rec_fields) else None
            ins = ins_fields[index] if index < len(ins_fields) else None
            where = path + (rec or ins)[0]
            if rec is None or ins is None or rec[0] != ins[0] \
                    or _type_text(rec[1]) != _type_text(ins[1]):
                said = (f"'{_type_text(rec[1])} {rec[0]}'" if rec else 'nothing')
                want = (f"'{_type_text(ins[1])} {ins[0]}'" if ins else 'nothing')
                return f'field {where}: recorded {said}, installed {want}'
            node = rec[1]
            while getattr(node[0], 'name', '') in ('ARRAY', 'SEQUENCE'):
                node = node[1][0]
            if getattr(node[0], 'name', '') == 'NAME':
                found = walk(str(node[1]), where + '.')
                if found:
                    return found
        rec_c = {c[0]: c for c in rec_consts}
        for const in ins_consts:
            if rec_c.get(const[0]) != const:
                other = rec_c.get(const[0])
                said = f"'{other[1]} {other[0]}={other[2]}'" if other else 'nothing'
                return (f'constant {name}.{const[0]}: recorded {said}, installed '
                        f"'{const[1]} {const[0]}={const[2]}'")
        extra = sorted(set(rec_c) - {c[0] for c in ins_consts})
        if extra:
            return f'constant {name}.{extra[0]}: recorded, not installed'
        return None

    return walk(type_name, '')
