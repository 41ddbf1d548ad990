"""Reading past damage: an MCAP file record by record, and ``agas bag recover``.

:class:`RecordStream` reads a file from its start, each record parsed by ``mcap``'s
:class:`~mcap.stream_reader.StreamReader` (chunks opened with their CRC checked). A file
without summary (a killed recorder) is read to its end; past a truncated or corrupt
record, reading resumes at the next chunk that passes its CRC and the skipped stretch is
listed as a :class:`DamagedSpan`. :func:`recover` writes what was read out again as a
complete, indexed bag.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import io
import mmap
import os
from pathlib import Path
import struct
from typing import Any, Iterator

from agas_tools.bag.errors import BagReadError, DAMAGE_ERRORS
from agas_tools.bag.files import MCAP_MAGIC, open_bag_file, resolve_bag_file
from agas_tools.bag.times import format_time
from agas_tools.bag.writer import BagWriter, ROSBAG2_METADATA_NAME
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Header, Message, Metadata, Schema
from mcap.stream_reader import breakup_chunk, StreamReader

_OP_HEADER, _OP_FOOTER, _OP_SCHEMA, _OP_CHANNEL = (Opcode.HEADER, Opcode.FOOTER, Opcode.SCHEMA,
                                                   Opcode.CHANNEL)
_OP_MESSAGE, _OP_CHUNK, _OP_METADATA, _OP_DATA_END = (Opcode.MESSAGE, Opcode.CHUNK,
                                                      Opcode.METADATA, Opcode.DATA_END)
_MAX_RECORD_BYTES = 1 << 31
_RESYNC_OPCODES = (_OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK, _OP_METADATA,
                   _OP_DATA_END)
_RESYNC_OPCODES_CHUNKED = (_OP_CHUNK, _OP_METADATA, _OP_DATA_END)
_KNOWN_OPCODES = frozenset(range(0x01, 0x10))
_FIXED_LENGTHS = {_OP_FOOTER: 20, _OP_DATA_END: 4}
_PARSED_OPCODES = frozenset({_OP_HEADER, _OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_METADATA,
                             _OP_CHUNK})
"""Records whose content is read; the others (indexes, summary) are only framed."""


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
        with open_bag_file(self.path) as stream:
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
        try:
            records = self._parse(opcode, data[offset:offset + 9 + length])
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

    def _parse(self, opcode: int, record: bytes) -> list[Any]:
        """Return the records of one whole record (header included), read by ``mcap``.

        Schemas, channels, messages and metadata are returned, a chunk's records with
        the chunk's CRC checked; index and summary records are only framed, not read.
        """
        if opcode not in _PARSED_OPCODES:
            if opcode not in _KNOWN_OPCODES and opcode < 0x80:  # 0x80-0xff: private records
                raise ValueError(f'unknown opcode 0x{opcode:02x}')
            return []
        reader = StreamReader(io.BytesIO(record), skip_magic=True, emit_chunks=True,
                              record_size_limit=None)
        parsed = next(iter(reader.records))
        if isinstance(parsed, Header):
            self.bag.library = parsed.library
            return []
        if isinstance(parsed, Chunk):
            if len(parsed.data) < parsed.uncompressed_size and not parsed.compression:
                raise ValueError('chunk data shorter than declared')
            return list(breakup_chunk(parsed, validate_crc=True))
        return [parsed]


def scan(path: str | os.PathLike[str]) -> RawBag:
    """Read a whole file record by record (schemas, channels, metadata; messages counted)."""
    stream = RecordStream(path)
    for _ in stream:
        pass
    return stream.bag


def summary_definitions(path: str | os.PathLike[str]
                        ) -> tuple[dict[int, Schema], dict[int, Channel]]:
    """Return the schemas and channels that a file's summary section repeats (or none).

    Found by reading the records (not by the footer's offsets, which a cut invalidates),
    so messages whose chunk of definitions was damaged can still be decoded.
    """
    bag = scan(path)
    return bag.summary_schemas, bag.summary_channels


def recover(input_path: Path, output_path: Path, *, overwrite: bool = False
            ) -> tuple[BagWriter, RecordStream, int]:
    """Copy every intact record of ``input_path`` into a complete bag at ``output_path``.

    Returns:
        The closed writer (counts, time span), the input stream (where it stopped) and
        the number of messages skipped because their channel was never defined.

    Raises:
        BagReadError: if the input cannot be read at all.
        FileExistsError: if the output exists and ``overwrite`` is false.
        OSError: if the output cannot be written.
    """
    stream = RecordStream(input_path)
    summary_schemas, summary_channels = summary_definitions(input_path)
    writer: BagWriter | None = None
    channel_map: dict[int, int] = {}
    orphans = 0

    def add_channel(channel: Channel, schema: Schema | None) -> None:
        if writer is not None and schema is not None and channel.id not in channel_map:
            channel_map[channel.id] = writer.add_topic(
                channel.topic, schema.name, schema_text=schema.data.decode('utf-8'),
                schema_encoding=schema.encoding, channel_metadata=channel.metadata)

    try:
        for record in stream:
            if writer is None:
                writer = BagWriter(output_path, overwrite=overwrite, run_record={})
            if isinstance(record, Channel):
                add_channel(record, stream.bag.schemas.get(record.schema_id))
            elif isinstance(record, Message):
                if record.channel_id not in channel_map and (
                        record.channel_id in summary_channels):  # its definition was damaged
                    channel = summary_channels[record.channel_id]
                    add_channel(channel, summary_schemas.get(channel.schema_id))
                target = channel_map.get(record.channel_id)
                if target is None:
                    orphans += 1
                    continue
                writer.write(target, record.data, record.log_time, record.publish_time)
            elif isinstance(record, Metadata) and record.name != ROSBAG2_METADATA_NAME:
                writer.add_metadata(record.name, record.metadata)
        if writer is None:
            writer = BagWriter(output_path, overwrite=overwrite, run_record={})
    finally:
        if writer is not None:
            writer.close()
    return writer, stream, orphans
