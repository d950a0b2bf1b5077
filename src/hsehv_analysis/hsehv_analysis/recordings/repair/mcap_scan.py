"""A tolerant scan of an MCAP file that a crash left without summary and footer.

The ``mcap`` package reads and writes the records (:mod:`mcap.records`) and decompresses chunks; what
no library offers, and what this module keeps, is the walk that stops at the first incomplete record
instead of failing: the records of the data section up to the last complete one, the complete
messages inside a chunk cut by the crash (uncompressed chunks), and what the repairer needs to index
the file again (chunk offsets, message index offsets, counts per channel).
"""

from __future__ import annotations

import os
import struct
from collections import defaultdict
from collections.abc import Iterator
from contextlib import suppress
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path
from typing import BinaryIO, TypeVar

from mcap.data_stream import ReadDataStream, RecordBuilder
from mcap.exceptions import EndOfFile, McapError
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Header, McapRecord, Schema
from mcap.stream_reader import get_chunk_data_stream

from hsehv_analysis.recordings.repair.storage import MAGIC, RepairError

COMPRESSIONS = ('', 'zstd', 'lz4')
"""Chunk compressions the scan reads (the MCAP specification's)."""
PARSE_ERRORS = (ValueError, struct.error, UnicodeDecodeError, McapError)
"""What a record that does not parse raises."""
_R = TypeVar('_R', bound=McapRecord)


class _StrictStream(ReadDataStream):
    """A record's content that refuses to be read past its end (the mcap package returns what is left)."""

    def read(self, length: int) -> bytes:
        data = super().read(length)
        if len(data) != length:
            raise EndOfFile
        return data


def read_record(kind: type[_R], content: bytes) -> _R:
    """The record of type ``kind`` whose content (the bytes after opcode and length) is ``content``;
    a field that runs past the content raises :class:`mcap.exceptions.EndOfFile`."""
    return kind.read(_StrictStream(BytesIO(content)))  # type: ignore[attr-defined]


def record_bytes(*records: McapRecord) -> bytes:
    """The records, serialised (opcode, length, content) one after the other."""
    builder = RecordBuilder()
    for record in records:
        record.write(builder)
    return builder.end()


@dataclass
class ChunkInfo:
    """A complete chunk of the data section and what the scan learned about it."""

    start: int
    length: int
    message_start_time: int
    message_end_time: int
    compression: str
    compressed_size: int
    uncompressed_size: int
    message_indexes: dict[int, int] = field(default_factory=dict)
    message_index_length: int = 0
    counts: dict[int, int] = field(default_factory=dict)
    index_complete: bool = False


@dataclass
class McapScan:
    """What a tolerant scan of an MCAP file found."""

    path: Path
    size: int
    data_start: int = 0
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    chunks: list[ChunkInfo] = field(default_factory=list)
    counts: dict[int, int] = field(default_factory=lambda: defaultdict(int))
    start_time: int = 2**63 - 1
    end_time: int = 0
    end: int = 0
    """Offset after the last complete record of the data section."""
    footer: bool = False
    """The file ends with a valid footer and magic (a cleanly closed file)."""
    summary_start: int = 0
    """Offset of the summary section given by the footer (0: none)."""
    data_end: bool = False
    partial_chunk: int | None = None
    """Offset of a chunk cut by the crash, if the file ends inside one."""
    partial_compression: str = ''
    """Compression of the cut chunk (a cut compressed chunk cannot be read)."""
    partial_records: list[tuple[int, bytes]] = field(default_factory=list)
    """(opcode, content) of the complete records inside the cut chunk (uncompressed chunks only)."""
    loose_messages: bool = False
    """Messages stand outside chunks (not written by rosbags; repaired by rewriting them into chunks)."""

    @property
    def message_count(self) -> int:
        """Messages in the complete chunks."""
        return sum(self.counts.values())

    @property
    def partial_messages(self) -> int:
        """Complete messages inside the chunk cut by the crash."""
        return sum(1 for op, _ in self.partial_records if op == Opcode.MESSAGE)


def _u64(b: bytes, o: int) -> int:
    return struct.unpack_from('<Q', b, o)[0]


def message_head(content: bytes) -> tuple[int, int]:
    """(channel id, log time [ns]) of a message record's content, without copying its data."""
    return struct.unpack_from('<H', content, 0)[0], _u64(content, 6)


def iter_records(buf: bytes) -> Iterator[tuple[int, int, bytes]]:
    """(offset, opcode, content) of the complete records in ``buf``; stops at the first cut one."""
    o = 0
    n = len(buf)
    while o + 9 <= n:
        op = buf[o]
        length = _u64(buf, o + 1)
        if o + 9 + length > n:
            return
        yield o, op, buf[o + 9 : o + 9 + length]
        o += 9 + length


def _read_exact(f: BinaryIO, n: int) -> bytes | None:
    data = f.read(n)
    return data if len(data) == n else None


def chunk_records(content: bytes, *, partial: bool) -> tuple[str, bytes]:
    """(compression, uncompressed records) of a chunk record's content.

    ``partial``: the content was cut by the crash; the records of an uncompressed chunk are given as
    far as they go, a compressed one gives none.
    """
    if partial:
        # The record is cut: read its head by hand (a cut record is not one the mcap package reads).
        n = struct.unpack_from('<I', content, 28)[0]
        compression = content[32 : 32 + n].decode()
        if len(compression.encode()) != n:
            raise ValueError('chunk head cut')
        size = _u64(content, 32 + n)
        return compression, b'' if compression else content[32 + n + 8 : 32 + n + 8 + size]
    chunk = read_record(Chunk, content)
    declared = _u64(content, 28 + 4 + len(chunk.compression.encode()))
    if len(chunk.data) != declared:
        raise ValueError('chunk data beyond record')
    if not chunk.compression:
        return '', chunk.data
    if chunk.compression not in COMPRESSIONS:
        msg = f'unsupported chunk compression {chunk.compression!r}'
        raise ValueError(msg)
    stream, size = get_chunk_data_stream(chunk)
    return chunk.compression, stream.read(size)


def scan_mcap(path: Path) -> McapScan:
    """Scan an MCAP file record by record, tolerating a missing footer and a cut last record."""
    try:
        f = path.open('rb')
    except OSError as err:
        msg = f'{path}: cannot be opened ({err.strerror})'
        raise RepairError(msg) from None
    with f:
        f.seek(0, os.SEEK_END)
        size = f.tell()
        f.seek(0)
        scan = McapScan(path, size)
        if _read_exact(f, 8) != MAGIC:
            msg = f'{path}: not a readable MCAP bag (bad magic)'
            raise RepairError(msg)
        head = _read_exact(f, 9)
        if head is None or head[0] != Opcode.HEADER:
            msg = f'{path}: not a readable MCAP bag (no header record)'
            raise RepairError(msg)
        content = _read_exact(f, _u64(head, 1))
        if content is None:
            msg = f'{path}: not a readable MCAP bag (header record cut)'
            raise RepairError(msg)
        try:
            profile = read_record(Header, content).profile
        except PARSE_ERRORS:
            profile = '?'
        if profile != 'ros2':
            msg = f'{path}: not a rosbag2 MCAP bag (profile {profile!r}, not ros2)'
            raise RepairError(msg)
        scan.data_start = scan.end = f.tell()
        _scan_data(scan, f)
        _check_footer(scan, f)
    return scan


def _scan_data(scan: McapScan, f: BinaryIO) -> None:
    """Walk the data section from the header on, up to the first record that is cut or does not parse."""
    last_chunk: ChunkInfo | None = None
    while True:
        offset = f.tell()
        head = _read_exact(f, 9)
        if head is None:
            return
        op, length = head[0], _u64(head, 1)
        if op in (Opcode.DATA_END, Opcode.FOOTER):
            if _read_exact(f, length) is not None:
                scan.data_end = op == Opcode.DATA_END
            return
        if length > scan.size:
            return
        content = _read_exact(f, length)
        if content is None:
            if op == Opcode.CHUNK:
                scan.partial_chunk = offset
                f.seek(offset + 9)
                _scan_partial_chunk(scan, f.read())
            return
        try:
            if op in (Opcode.SCHEMA, Opcode.CHANNEL):
                _take_definition(scan, op, content)
            elif op == Opcode.MESSAGE:
                scan.loose_messages = True
                _count_message(scan, content)
            elif op == Opcode.CHUNK:
                last_chunk = _scan_chunk(scan, offset, length, content)
            elif op == Opcode.MESSAGE_INDEX and last_chunk is not None:
                last_chunk.message_indexes[struct.unpack_from('<H', content, 0)[0]] = offset
                last_chunk.message_index_length = f.tell() - (last_chunk.start + last_chunk.length)
                if len(last_chunk.message_indexes) == len(last_chunk.counts):
                    last_chunk.index_complete = True
        except (*PARSE_ERRORS, KeyError):
            return  # a record that does not parse ends the readable part like a cut one
        scan.end = f.tell()


def _take_definition(scan: McapScan, op: int, content: bytes) -> None:
    """Keep a schema or channel record in the scan."""
    if op == Opcode.SCHEMA:
        schema = read_record(Schema, content)
        scan.schemas[schema.id] = schema
    else:
        channel = read_record(Channel, content)
        scan.channels[channel.id] = channel


def _count_message(scan: McapScan, content: bytes) -> tuple[int, int]:
    cid, log_time = message_head(content)
    scan.counts[cid] += 1
    scan.start_time = min(scan.start_time, log_time)
    scan.end_time = max(scan.end_time, log_time)
    return cid, log_time


def _scan_chunk(scan: McapScan, offset: int, length: int, content: bytes) -> ChunkInfo:
    compression, records = chunk_records(content, partial=False)
    chunk_head = struct.unpack_from('<QQQ', content, 0)
    info = ChunkInfo(
        offset,
        9 + length,
        chunk_head[0],
        chunk_head[1],
        compression,
        _u64(content, 28 + 4 + len(compression.encode())),
        chunk_head[2],
    )
    counts: dict[int, int] = defaultdict(int)
    for _, op, rec in iter_records(records):
        if op in (Opcode.SCHEMA, Opcode.CHANNEL):
            _take_definition(scan, op, rec)
        elif op == Opcode.MESSAGE:
            cid, _ = _count_message(scan, rec)
            counts[cid] += 1
    info.counts = dict(counts)
    info.index_complete = not counts
    scan.chunks.append(info)
    return info


def _scan_partial_chunk(scan: McapScan, rest: bytes) -> None:
    """Keep the complete records of a cut uncompressed chunk (``rest``: its content as far as it goes)."""
    try:
        compression, records = chunk_records(rest, partial=True)
    except PARSE_ERRORS:
        return
    scan.partial_compression = compression
    if compression:
        return
    for _, op, rec in iter_records(records):
        try:
            if op in (Opcode.SCHEMA, Opcode.CHANNEL):
                _take_definition(scan, op, rec)
            elif op == Opcode.MESSAGE:
                if len(rec) < 22:
                    return
            else:
                continue
        except PARSE_ERRORS:
            return
        scan.partial_records.append((op, rec))


def _check_footer(scan: McapScan, f: BinaryIO) -> None:
    if scan.size < scan.data_start + 37:
        return
    f.seek(scan.size - 37)
    tail = f.read(37)
    scan.footer = tail[-8:] == MAGIC and tail[0] == Opcode.FOOTER
    if scan.footer:
        scan.summary_start = _u64(tail, 9)


def _chunk_messages(records: bytes) -> Iterator[tuple[int, int, bytes]]:
    for _, op, rec in iter_records(records):
        if op == Opcode.MESSAGE:
            cid, log_time = message_head(rec)
            yield cid, log_time, rec[22:]


def iter_mcap_messages(path: Path, data_start: int) -> Iterator[tuple[int, int, bytes]]:
    """(channel id, log time [ns], data) of every complete message, in file order."""
    with path.open('rb') as f:
        f.seek(data_start)
        while True:
            offset = f.tell()
            head = _read_exact(f, 9)
            if head is None:
                return
            op, length = head[0], _u64(head, 1)
            if op in (Opcode.DATA_END, Opcode.FOOTER):
                return
            content = _read_exact(f, length)
            if content is None:
                if op == Opcode.CHUNK:
                    f.seek(offset + 9)
                    rest = f.read()
                    if len(rest) >= 40:
                        with suppress(*PARSE_ERRORS):
                            _, records = chunk_records(rest, partial=True)
                            yield from _chunk_messages(records)
                return
            if op == Opcode.MESSAGE:
                cid, log_time = message_head(content)
                yield cid, log_time, content[22:]
            elif op == Opcode.CHUNK:
                try:
                    _, records = chunk_records(content, partial=False)
                except PARSE_ERRORS:
                    return
                yield from _chunk_messages(records)
