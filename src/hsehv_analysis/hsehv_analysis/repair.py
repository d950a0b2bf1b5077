"""Bags left by a crash: read them up to the last complete message, and repair them in place.

A recorder killed (SIGKILL, power cut) or stopped by a full disk leaves

- an MCAP file without summary and footer (rosbags refuses it: "File end magic is invalid"), possibly
  ending in a chunk cut in the middle, and no ``metadata.yaml``;
- an sqlite3 file with its write-ahead log (``.db3-wal``) beside it and no ``metadata.yaml``. rosbags
  opens sqlite3 bags ``immutable``, which ignores the log: it would silently miss the messages
  committed since the last checkpoint.

:class:`CrashedBag` reads such a bag directly: MCAP by a tolerant record scanner that stops at the
first incomplete record (the messages of a cut uncompressed chunk are read up to the last complete
one), sqlite3 through SQLite itself, read-only, which applies the log. :func:`repair` rewrites the
index: MCAP is truncated after the last complete record (a cut chunk is rewritten with the messages
it holds) and gets its summary, footer and embedded rosbag2 metadata; sqlite3 is checkpointed and
switched back to a rollback journal; both get a ``metadata.yaml``, so that every rosbag2 reader
(rosbags, ``ros2 bag``) reads the bag again.

Command line: ``python -m hsehv_analysis.repair BAG...`` (exit 2 with one line for a bag it cannot
repair).
"""

from __future__ import annotations

import argparse
import os
import sqlite3
import struct
import sys
from collections import defaultdict
from collections.abc import Iterator, Sequence
from contextlib import suppress
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path
from typing import BinaryIO

from rosbags.interfaces import (
    Connection,
    ConnectionExtRosbag2,
    MessageDefinition,
    MessageDefinitionFormat,
    Qos,
)
from rosbags.rosbag2.errors import ReaderError
from rosbags.rosbag2.metadata import dump_qos_v9, parse_qos
from rosbags.rosbag2.storage_mcap import DECOMPRESSORS
from ruamel.yaml import YAML

from hsehv_analysis.errors import RecordingError

MAGIC = b'\x89MCAP0\r\n'
RESERVE_NAME = '.hsehv-reserve'
"""A file of free space the recorder keeps in the bag folder for the index; removed on repair."""
REPAIR_COMMAND = 'python -m hsehv_analysis.repair'

OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
OP_MESSAGE_INDEX, OP_CHUNK_INDEX, OP_STATISTICS, OP_METADATA = 0x07, 0x08, 0x0B, 0x0C
OP_METADATA_INDEX, OP_SUMMARY_OFFSET, OP_DATA_END = 0x0D, 0x0E, 0x0F
_ENCODINGS = {
    'ros2msg': MessageDefinitionFormat.MSG,
    'ros2idl': MessageDefinitionFormat.IDL,
    'omgidl': MessageDefinitionFormat.IDL,
}


class RepairError(RecordingError):
    """A bag cannot be read or repaired; the message says why in one line."""


def repair_hint(path: Path | str) -> str:
    """The command that repairs the bag at ``path``."""
    return f'{REPAIR_COMMAND} {path}'


# ---------------------------------------------------------------------------------------------------
# Locating the storage file of a bag


def storage_files(path: Path) -> list[Path]:
    """The storage files of a bag folder (``*.mcap``, ``*.db3``), sorted by name."""
    return sorted(p for p in path.iterdir() if p.suffix in ('.mcap', '.db3') and p.is_file())


def storage_file(path: Path) -> Path:
    """The one storage file of a bag folder, or the file itself; RepairError if there is not one."""
    if not path.is_dir():
        return path
    files = storage_files(path)
    if not files:
        msg = f'{path}: no .mcap or .db3 file in the folder'
        raise RepairError(msg)
    if len(files) > 1:
        names = ', '.join(p.name for p in files[:5]) + (', ...' if len(files) > 5 else '')
        msg = f'{path}: {len(files)} storage files and no metadata.yaml ({names}): name one file'
        raise RepairError(msg)
    return files[0]


def sqlite_sidecars(db: Path) -> list[Path]:
    """The SQLite write-ahead log or rollback journal left next to ``db``."""
    return [p for p in (Path(f'{db}-wal'), Path(f'{db}-journal')) if p.exists()]


def needs_recovery(path: Path) -> str | None:
    """Why the bag at ``path`` (folder or storage file) was not closed, or None if it looks closed."""
    try:
        db = storage_file(path)
    except RepairError:
        return None
    if path.is_dir() and not (path / 'metadata.yaml').is_file():
        return 'no metadata.yaml'
    if db.suffix == '.db3':
        side = sqlite_sidecars(db)
        if side and side[0].stat().st_size > 0:
            return f'{side[0].name} left beside it'
        return None
    if db.suffix == '.mcap':
        try:
            with db.open('rb') as f:
                f.seek(0, os.SEEK_END)
                if f.tell() < len(MAGIC) * 2:
                    return 'file too short'
                f.seek(-len(MAGIC), os.SEEK_END)
                if f.read(len(MAGIC)) != MAGIC:
                    return 'MCAP without footer'
        except OSError:
            return None
    return None


# ---------------------------------------------------------------------------------------------------
# MCAP record scanning


@dataclass
class Schema:
    """An MCAP schema record."""

    id: int
    name: str
    encoding: str
    data: bytes


@dataclass
class Channel:
    """An MCAP channel record."""

    id: int
    schema_id: int
    topic: str
    message_encoding: str
    metadata: dict[str, str]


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
        return sum(1 for op, _ in self.partial_records if op == OP_MESSAGE)


def _u16(b: bytes, o: int) -> int:
    return struct.unpack_from('<H', b, o)[0]


def _u32(b: bytes, o: int) -> int:
    return struct.unpack_from('<I', b, o)[0]


def _u64(b: bytes, o: int) -> int:
    return struct.unpack_from('<Q', b, o)[0]


def _str(b: bytes, o: int) -> tuple[str, int]:
    n = _u32(b, o)
    end = o + 4 + n
    if end > len(b):
        raise ValueError('string beyond record')
    return b[o + 4 : end].decode(), end


def _bytes(b: bytes, o: int) -> tuple[bytes, int]:
    n = _u32(b, o)
    end = o + 4 + n
    if end > len(b):
        raise ValueError('bytes beyond record')
    return b[o + 4 : end], end


def _parse_schema(c: bytes) -> Schema:
    sid = _u16(c, 0)
    name, o = _str(c, 2)
    enc, o = _str(c, o)
    data, _ = _bytes(c, o)
    return Schema(sid, name, enc, data)


def _parse_channel(c: bytes) -> Channel:
    cid, sid = _u16(c, 0), _u16(c, 2)
    topic, o = _str(c, 4)
    enc, o = _str(c, o)
    n = _u32(c, o)
    o += 4
    end = o + n
    meta = {}
    while o < end:
        k, o = _str(c, o)
        v, o = _str(c, o)
        meta[k] = v
    return Channel(cid, sid, topic, enc, meta)


def _iter_records(buf: bytes) -> Iterator[tuple[int, int, bytes]]:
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


def _chunk_records(content: bytes, *, partial: bool) -> tuple[str, bytes]:
    """(compression, uncompressed records) of a chunk record's content."""
    compression, o = _str(content, 28)
    size = _u64(content, o)
    data = content[o + 8 : o + 8 + size]
    if not partial and len(data) != size:
        raise ValueError('chunk data beyond record')
    if compression == '':
        return compression, data
    if partial:
        return compression, b''
    if compression not in DECOMPRESSORS:
        msg = f'unsupported chunk compression {compression!r}'
        raise ValueError(msg)
    return compression, DECOMPRESSORS[compression](data, _u64(content, 16))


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
        if head is None or head[0] != OP_HEADER:
            msg = f'{path}: not a readable MCAP bag (no header record)'
            raise RepairError(msg)
        content = _read_exact(f, _u64(head, 1))
        if content is None:
            msg = f'{path}: not a readable MCAP bag (header record cut)'
            raise RepairError(msg)
        try:
            profile, _ = _str(content, 0)
        except (ValueError, struct.error, UnicodeDecodeError):
            profile = '?'
        if profile != 'ros2':
            msg = f'{path}: not a rosbag2 MCAP bag (profile {profile!r}, not ros2)'
            raise RepairError(msg)
        scan.data_start = scan.end = f.tell()
        last_chunk: ChunkInfo | None = None
        while True:
            offset = f.tell()
            head = _read_exact(f, 9)
            if head is None:
                break
            op, length = head[0], _u64(head, 1)
            if op in (OP_DATA_END, OP_FOOTER):
                content = _read_exact(f, length)
                if content is None:
                    break
                scan.data_end = op == OP_DATA_END
                break
            if length > size:
                break
            content = _read_exact(f, length)
            if content is None:
                if op == OP_CHUNK:
                    scan.partial_chunk = offset
                    f.seek(offset + 9)
                    _scan_partial_chunk(scan, f.read())
                break
            try:
                if op in (OP_SCHEMA, OP_CHANNEL):
                    _take_definition(scan, op, content)
                elif op == OP_MESSAGE:
                    scan.loose_messages = True
                    _count_message(scan, content)
                elif op == OP_CHUNK:
                    last_chunk = _scan_chunk(scan, offset, length, content)
                elif op == OP_MESSAGE_INDEX and last_chunk is not None:
                    last_chunk.message_indexes[_u16(content, 0)] = offset
                    last_chunk.message_index_length = f.tell() - (last_chunk.start + last_chunk.length)
                    if len(last_chunk.message_indexes) == len(last_chunk.counts):
                        last_chunk.index_complete = True
            except (ValueError, struct.error, KeyError):
                break  # a record that does not parse ends the readable part like a cut one
            scan.end = f.tell()
        _check_footer(scan, f)
    return scan


def _take_definition(scan: McapScan, op: int, content: bytes) -> None:
    """Keep a schema or channel record in the scan."""
    if op == OP_SCHEMA:
        schema = _parse_schema(content)
        scan.schemas[schema.id] = schema
    else:
        channel = _parse_channel(content)
        scan.channels[channel.id] = channel


def _count_message(scan: McapScan, content: bytes) -> tuple[int, int]:
    cid, log_time = _u16(content, 0), _u64(content, 6)
    scan.counts[cid] += 1
    scan.start_time = min(scan.start_time, log_time)
    scan.end_time = max(scan.end_time, log_time)
    return cid, log_time


def _scan_chunk(scan: McapScan, offset: int, length: int, content: bytes) -> ChunkInfo:
    compression, records = _chunk_records(content, partial=False)
    info = ChunkInfo(
        offset,
        9 + length,
        _u64(content, 0),
        _u64(content, 8),
        compression,
        _u64(content, 28 + 4 + len(compression.encode())),
        _u64(content, 16),
    )
    counts: dict[int, int] = defaultdict(int)
    for _, op, rec in _iter_records(records):
        if op in (OP_SCHEMA, OP_CHANNEL):
            _take_definition(scan, op, rec)
        elif op == OP_MESSAGE:
            cid, _ = _count_message(scan, rec)
            counts[cid] += 1
    info.counts = dict(counts)
    info.index_complete = not counts
    scan.chunks.append(info)
    return info


def _scan_partial_chunk(scan: McapScan, rest: bytes) -> None:
    """Keep the complete records of a cut uncompressed chunk (``rest``: its content as far as it goes)."""
    try:
        compression, records = _chunk_records(rest, partial=True)
    except (ValueError, struct.error, UnicodeDecodeError):
        return
    scan.partial_compression = compression
    if compression:
        return
    for _, op, rec in _iter_records(records):
        try:
            if op in (OP_SCHEMA, OP_CHANNEL):
                _take_definition(scan, op, rec)
            elif op == OP_MESSAGE:
                if len(rec) < 22:
                    return
            else:
                continue
        except (ValueError, struct.error, UnicodeDecodeError):
            return
        scan.partial_records.append((op, rec))


def _check_footer(scan: McapScan, f: BinaryIO) -> None:
    if scan.size < scan.data_start + 37:
        return
    f.seek(scan.size - 37)
    tail = f.read(37)
    scan.footer = tail[-8:] == MAGIC and tail[0] == OP_FOOTER
    if scan.footer:
        scan.summary_start = _u64(tail, 9)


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
            if op in (OP_DATA_END, OP_FOOTER):
                return
            content = _read_exact(f, length)
            if content is None:
                if op == OP_CHUNK:
                    f.seek(offset + 9)
                    rest = f.read()
                    if len(rest) >= 40:
                        with suppress(ValueError, struct.error, UnicodeDecodeError):
                            _, records = _chunk_records(rest, partial=True)
                            for _, rop, rec in _iter_records(records):
                                if rop == OP_MESSAGE:
                                    yield _u16(rec, 0), _u64(rec, 6), rec[22:]
                return
            if op == OP_MESSAGE:
                yield _u16(content, 0), _u64(content, 6), content[22:]
            elif op == OP_CHUNK:
                try:
                    _, records = _chunk_records(content, partial=False)
                except (ValueError, struct.error, UnicodeDecodeError):
                    return
                for _, rop, rec in _iter_records(records):
                    if rop == OP_MESSAGE:
                        yield _u16(rec, 0), _u64(rec, 6), rec[22:]


# ---------------------------------------------------------------------------------------------------
# Reading a crashed bag


def _qos_of(channel: Channel) -> list[Qos]:
    text = channel.metadata.get('offered_qos_profiles', '')
    try:
        return parse_qos(text)
    except (ReaderError, TypeError, KeyError, AttributeError):
        return []


@dataclass
class SqliteTopic:
    """One row of a rosbag2 sqlite3 ``topics`` table, with its message count and definition."""

    id: int
    topic: str
    msgtype: str
    serialization_format: str
    qos: list[Qos]
    digest: str
    count: int
    msgdef: MessageDefinition


def sqlite_topics(db: sqlite3.Connection, path: Path) -> list[SqliteTopic]:
    """The topics of a rosbag2 sqlite3 database (any schema version) with their message counts."""
    tables = {r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type='table'")}
    if not {'topics', 'messages'} <= tables:
        msg = f'{path}: not a rosbag2 sqlite3 database (no topics/messages tables)'
        raise RepairError(msg)
    cols = {r[1] for r in db.execute('PRAGMA table_info(topics)')}
    defs: dict[str, tuple[str, str]] = {}
    if 'message_definitions' in tables:
        query = 'SELECT topic_type, encoding, encoded_message_definition FROM message_definitions'
        defs = {name: (enc, text) for name, enc, text in db.execute(query)}
    qos_col = 'offered_qos_profiles' if 'offered_qos_profiles' in cols else "''"
    hash_col = 'type_description_hash' if 'type_description_hash' in cols else "''"
    rows = db.execute(
        f'SELECT topics.id, name, type, serialization_format, {qos_col}, {hash_col}, count(messages.id) '
        'FROM topics LEFT JOIN messages ON topics.id = messages.topic_id '
        'GROUP BY topics.id ORDER BY topics.id',
    ).fetchall()
    out = []
    for cid, topic, msgtype, fmt, qos, digest, count in rows:
        enc, text = defs.get(msgtype, ('', ''))
        try:
            qos_list = parse_qos(qos) if qos else []
        except (ReaderError, TypeError, KeyError, AttributeError):
            qos_list = []
        msgdef = MessageDefinition(_ENCODINGS.get(enc, MessageDefinitionFormat.NONE), text)
        out.append(SqliteTopic(cid, topic, msgtype, fmt, qos_list, digest or '', count, msgdef))
    return out


class CrashedBag:
    """A bag that was not closed, read up to its last complete message.

    The same small interface as rosbags' readers: :attr:`connections`, :attr:`message_count`,
    :meth:`messages` yielding (connection, log time [ns], raw data), :meth:`close`. :attr:`reason`
    says what was found wrong; :attr:`warning` is the sentence to show a user.
    """

    def __init__(self, path: Path | str) -> None:
        """Open the bag folder or storage file ``path``."""
        self.path = Path(path)
        self.file = storage_file(self.path)
        self.reason = needs_recovery(self.path) or 'not closed'
        self.connections: list[Connection] = []
        self._db: sqlite3.Connection | None = None
        self._scan: McapScan | None = None
        if self.file.suffix == '.mcap':
            self._open_mcap()
        elif self.file.suffix == '.db3':
            self._open_sqlite()
        else:
            msg = f'{self.file}: not a rosbag2 storage file (.mcap or .db3)'
            raise RepairError(msg)

    @property
    def warning(self) -> str:
        """One sentence for the user: what was read and how to repair the bag."""
        return (
            f'bag was not closed ({self.reason}; a recorder crash?): read up to its last complete '
            f'message ({self.message_count} messages); `{repair_hint(self.path)}` rebuilds its index'
        )

    def _open_mcap(self) -> None:
        scan = scan_mcap(self.file)
        self._scan = scan
        for cid, ch in sorted(scan.channels.items()):
            schema = scan.schemas.get(ch.schema_id)
            msgdef = (
                MessageDefinition(
                    _ENCODINGS.get(schema.encoding, MessageDefinitionFormat.NONE),
                    schema.data.decode(errors='replace'),
                )
                if schema is not None
                else MessageDefinition(MessageDefinitionFormat.NONE, '')
            )
            partial = sum(1 for op, rec in scan.partial_records if op == OP_MESSAGE and _u16(rec, 0) == cid)
            self.connections.append(
                Connection(
                    cid,
                    ch.topic,
                    schema.name if schema is not None else '',
                    msgdef,
                    '',
                    scan.counts.get(cid, 0) + partial,
                    ConnectionExtRosbag2(ch.message_encoding, _qos_of(ch)),
                    self,
                )
            )
        self.message_count = scan.message_count + scan.partial_messages

    def _open_sqlite(self) -> None:
        try:
            db = sqlite3.connect(f'file:{self.file}?mode=ro', uri=True)
            topics = sqlite_topics(db, self.file)
        except sqlite3.Error as err:
            msg = f'{self.file}: cannot read the database ({err}); `{repair_hint(self.path)}` may recover it'
            raise RepairError(msg) from None
        for t in topics:
            ext = ConnectionExtRosbag2(t.serialization_format, t.qos)
            self.connections.append(
                Connection(t.id, t.topic, t.msgtype, t.msgdef, t.digest, t.count, ext, self)
            )
        self.message_count = sum(c.msgcount for c in self.connections)
        self._db = db

    def messages(self, connections: Sequence[Connection] = ()) -> Iterator[tuple[Connection, int, bytes]]:
        """(connection, log time [ns], raw data) of the complete messages on ``connections`` (all: empty)."""
        wanted = {c.id: c for c in (connections or self.connections)}
        if self._scan is not None:
            for cid, log_time, data in iter_mcap_messages(self.file, self._scan.data_start):
                conn = wanted.get(cid)
                if conn is not None:
                    yield conn, log_time, data
            return
        assert self._db is not None
        ids = ','.join(str(int(i)) for i in wanted)
        try:
            for cid, log_time, data in self._db.execute(
                f'SELECT topic_id, timestamp, data FROM messages WHERE topic_id IN ({ids}) '
                'ORDER BY timestamp, id'
            ):
                yield wanted[cid], int(log_time), bytes(data)
        except sqlite3.Error as err:
            msg = f'{self.file}: database read failed ({err}); `{repair_hint(self.path)}` may recover it'
            raise RepairError(msg) from None

    def close(self) -> None:
        """Release the file."""
        if self._db is not None:
            self._db.close()
            self._db = None

    def __enter__(self) -> CrashedBag:
        """Context manager entry."""
        return self

    def __exit__(self, *exc: object) -> None:
        """Close on exit."""
        self.close()


# ---------------------------------------------------------------------------------------------------
# Writing summary, footer and metadata


def _rec(op: int, content: bytes) -> bytes:
    return struct.pack('<BQ', op, len(content)) + content


def _s(text: str) -> bytes:
    b = text.encode()
    return struct.pack('<I', len(b)) + b


def _schema_rec(s: Schema) -> bytes:
    return _rec(
        OP_SCHEMA,
        struct.pack('<H', s.id) + _s(s.name) + _s(s.encoding) + struct.pack('<I', len(s.data)) + s.data,
    )


def _channel_rec(c: Channel) -> bytes:
    meta = b''.join(_s(k) + _s(v) for k, v in c.metadata.items())
    return _rec(
        OP_CHANNEL,
        struct.pack('<HH', c.id, c.schema_id)
        + _s(c.topic)
        + _s(c.message_encoding)
        + struct.pack('<I', len(meta))
        + meta,
    )


def _message_indexes(entries: dict[int, list[tuple[int, int]]]) -> list[tuple[int, bytes]]:
    out = []
    for cid in sorted(entries):
        body = b''.join(struct.pack('<QQ', t, o) for t, o in entries[cid])
        out.append((cid, _rec(OP_MESSAGE_INDEX, struct.pack('<HI', cid, len(body)) + body)))
    return out


def _new_chunk(
    records: list[tuple[int, bytes]],
) -> tuple[bytes, list[tuple[int, bytes]], int, int, dict[int, int]]:
    """An uncompressed chunk record of ``records`` and its message index records."""
    buf = BytesIO()
    entries: dict[int, list[tuple[int, int]]] = defaultdict(list)
    t0, t1 = 2**63 - 1, 0
    for op, rec in records:
        if op == OP_MESSAGE:
            t = _u64(rec, 6)
            t0, t1 = min(t0, t), max(t1, t)
            entries[_u16(rec, 0)].append((t, buf.tell()))
        buf.write(_rec(op, rec))
    data = buf.getvalue()
    content = struct.pack('<QQQI', t0, t1, len(data), 0) + _s('') + struct.pack('<Q', len(data)) + data
    counts = {cid: len(v) for cid, v in entries.items()}
    return _rec(OP_CHUNK, content), _message_indexes(entries), t0, t1, counts


def _chunk_index_rec(c: ChunkInfo) -> bytes:
    offsets = b''.join(
        struct.pack('<HQ', cid, off) for cid, off in sorted(c.message_indexes.items(), key=lambda x: x[1])
    )
    return _rec(
        OP_CHUNK_INDEX,
        struct.pack('<QQQQ', c.message_start_time, c.message_end_time, c.start, c.length)
        + struct.pack('<I', len(offsets))
        + offsets
        + struct.pack('<Q', c.message_index_length)
        + _s(c.compression)
        + struct.pack('<QQ', c.compressed_size, c.uncompressed_size),
    )


def _summary(scan: McapScan, metadata_text: str, at: int) -> bytes:
    """Metadata record, DataEnd, summary, summary offsets and footer, to be written at offset ``at``."""
    out = BytesIO()
    meta = _s('serialized_metadata') + _s(metadata_text)
    metadata_start = at
    out.write(_rec(OP_METADATA, _s('rosbag2') + struct.pack('<I', len(meta)) + meta))
    metadata_len = out.tell()
    out.write(_rec(OP_DATA_END, struct.pack('<I', 0)))
    summary_start = at + out.tell()
    groups: list[tuple[int, int, int]] = []

    def group(op: int, blobs: list[bytes]) -> None:
        if blobs:
            start = at + out.tell()
            for b in blobs:
                out.write(b)
            groups.append((op, start, at + out.tell() - start))

    group(OP_SCHEMA, [_schema_rec(s) for _, s in sorted(scan.schemas.items())])
    group(OP_CHANNEL, [_channel_rec(c) for _, c in sorted(scan.channels.items())])
    group(OP_CHUNK_INDEX, [_chunk_index_rec(c) for c in scan.chunks])
    group(
        OP_METADATA_INDEX,
        [_rec(OP_METADATA_INDEX, struct.pack('<QQ', metadata_start, metadata_len) + _s('rosbag2'))],
    )
    counts = b''.join(struct.pack('<HQ', cid, n) for cid, n in sorted(scan.counts.items()))
    stats = struct.pack(
        '<QHIIIIQQ',
        scan.message_count,
        len(scan.schemas),
        len(scan.channels),
        0,
        1,
        len(scan.chunks),
        scan.start_time if scan.message_count else 0,
        scan.end_time,
    )
    group(OP_STATISTICS, [_rec(OP_STATISTICS, stats + struct.pack('<I', len(counts)) + counts)])
    summary_offset_start = at + out.tell()
    for op, start, length in groups:
        out.write(_rec(OP_SUMMARY_OFFSET, struct.pack('<BQQ', op, start, length)))
    out.write(_rec(OP_FOOTER, struct.pack('<QQI', summary_start, summary_offset_start, 0)))
    out.write(MAGIC)
    return out.getvalue()


@dataclass
class TopicCount:
    """One topic of a repaired bag."""

    topic: str
    msgtype: str
    serialization_format: str
    qos: list[Qos]
    digest: str
    count: int


def _digest(msgtype: str, msgdef: MessageDefinition) -> str:
    from hsehv_analysis.recordings.typestore import bag_typestore  # noqa: PLC0415 - the typestore is only needed for hashes

    try:
        conn = Connection(0, '', msgtype, msgdef, '', 0, ConnectionExtRosbag2('cdr', []), None)
        return bag_typestore([conn]).hash_rihs01(msgtype)
    except Exception:  # noqa: BLE001 - a type without definition has no hash to give
        return ''


def metadata_text(
    *, storage: str, file_name: str, topics: list[TopicCount], start: int, end: int, document: bool
) -> str:
    """The rosbag2 (version 9) metadata of a bag, as ``metadata.yaml`` (document) or as embedded text."""
    count = sum(t.count for t in topics)
    start = start if count else 0
    duration = max(0, end - start) if count else 0
    info = {
        'version': 9,
        'storage_identifier': storage,
        'relative_file_paths': [file_name],
        'duration': {'nanoseconds': duration},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': count,
        'topics_with_message_count': [
            {
                'topic_metadata': {
                    'name': t.topic,
                    'type': t.msgtype,
                    'serialization_format': t.serialization_format,
                    'offered_qos_profiles': dump_qos_v9(t.qos),
                    'type_description_hash': t.digest,
                },
                'message_count': t.count,
            }
            for t in topics
        ],
        'compression_format': '',
        'compression_mode': '',
        'files': [
            {
                'path': file_name,
                'starting_time': {'nanoseconds_since_epoch': start},
                'duration': {'nanoseconds': duration},
                'message_count': count,
            }
        ],
        'custom_data': {'repaired_by': REPAIR_COMMAND},
        'ros_distro': 'rosbags',
    }
    yaml = YAML(typ='safe')
    yaml.default_flow_style = False
    out = BytesIO()
    yaml.dump({'rosbag2_bagfile_information': info} if document else info, out)
    return out.getvalue().decode()


def _write_metadata_yaml(folder: Path, text: str) -> None:
    tmp = folder / 'metadata.yaml.tmp'
    tmp.write_text(text, 'utf8')
    tmp.replace(folder / 'metadata.yaml')


# ---------------------------------------------------------------------------------------------------
# Repair


@dataclass
class RepairResult:
    """What :func:`repair` did."""

    path: Path
    storage: str
    messages: int
    topics: int
    actions: list[str]

    def line(self) -> str:
        """One line for the command line."""
        what = '; '.join(self.actions) if self.actions else 'nothing to repair'
        topics = f'{self.topics} topic' + ('' if self.topics == 1 else 's')
        return f'{self.path}: {self.messages} messages on {topics}; {what}'


def _mcap_topics(scan: McapScan) -> list[TopicCount]:
    out = []
    for cid, ch in sorted(scan.channels.items()):
        schema = scan.schemas.get(ch.schema_id)
        name = schema.name if schema is not None else ''
        msgdef = (
            MessageDefinition(
                _ENCODINGS.get(schema.encoding, MessageDefinitionFormat.NONE),
                schema.data.decode(errors='replace'),
            )
            if schema is not None
            else MessageDefinition(MessageDefinitionFormat.NONE, '')
        )
        out.append(
            TopicCount(
                ch.topic,
                name,
                ch.message_encoding,
                _qos_of(ch),
                _digest(name, msgdef),
                scan.counts.get(cid, 0),
            )
        )
    return out


def _repair_mcap(path: Path, file: Path) -> RepairResult:
    scan = scan_mcap(file)
    folder = path if path.is_dir() else None
    actions: list[str] = []
    if scan.loose_messages:
        msg = f'{file}: messages outside chunks (not written by rosbags): cannot repair in place'
        raise RepairError(msg)
    if not scan.footer or not scan.summary_start:
        tail = bytearray()
        cut_at = scan.end
        if scan.chunks and not scan.chunks[-1].index_complete:
            # The crash cut the message index after the last chunk: cut after the chunk, index it anew.
            last = scan.chunks[-1]
            cut_at = last.start + last.length
            with file.open('rb') as f:
                f.seek(last.start)
                chunk = f.read(last.length)
            _, records = _chunk_records(chunk[9:], partial=False)
            entries: dict[int, list[tuple[int, int]]] = defaultdict(list)
            for off, op, rec in _iter_records(records):
                if op == OP_MESSAGE:
                    entries[_u16(rec, 0)].append((_u64(rec, 6), off))
            last.message_indexes = {}
            for cid, blob in _message_indexes(entries):
                last.message_indexes[cid] = cut_at + len(tail)
                tail += blob
            last.message_index_length = len(tail)
            last.index_complete = True
            actions.append('rebuilt the message index of the last chunk')
        if scan.partial_chunk is not None:
            cut_at = min(cut_at, scan.partial_chunk) if not tail else cut_at
            kept = sum(1 for op, _ in scan.partial_records if op == OP_MESSAGE)
            if scan.partial_compression:
                actions.append(f'dropped a {scan.partial_compression} chunk cut by the crash (unreadable)')
            elif scan.partial_records:
                blob, indexes, t0, t1, counts = _new_chunk(scan.partial_records)
                info = ChunkInfo(
                    cut_at + len(tail), len(blob), t0, t1, '', _u64(blob, 9 + 16), _u64(blob, 9 + 16)
                )
                info.counts = counts
                for cid, n in counts.items():
                    scan.counts[cid] += n
                scan.start_time, scan.end_time = min(scan.start_time, t0), max(scan.end_time, t1)
                tail += blob
                for cid, ib in indexes:
                    info.message_indexes[cid] = cut_at + len(tail)
                    tail += ib
                info.message_index_length = cut_at + len(tail) - (info.start + info.length)
                info.index_complete = True
                scan.chunks.append(info)
                actions.append(f'rewrote the chunk cut by the crash with its {kept} complete messages')
        dropped = scan.size - cut_at
        if dropped:
            actions.insert(0, f'cut {dropped} bytes after the last complete record')
        topics = _mcap_topics(scan)
        meta = metadata_text(
            storage='mcap',
            file_name=file.name,
            topics=topics,
            start=scan.start_time,
            end=scan.end_time,
            document=False,
        )
        summary = _summary(scan, meta, cut_at + len(tail))
        try:
            with file.open('r+b') as f:
                f.truncate(cut_at)
                f.seek(cut_at)
                f.write(bytes(tail))
                f.write(summary)
                f.flush()
                os.fsync(f.fileno())
            actions.append('wrote summary and footer')
        except OSError as err:
            # No room for the index (a full disk): a footer without summary (60 bytes) still makes the
            # file a valid MCAP that readers scan; the messages of a cut chunk are given up.
            try:
                with file.open('r+b') as f:
                    f.truncate(scan.end if scan.partial_chunk is None else min(scan.end, scan.partial_chunk))
                    f.seek(0, os.SEEK_END)
                    f.write(
                        _rec(OP_DATA_END, struct.pack('<I', 0))
                        + _rec(OP_FOOTER, struct.pack('<QQI', 0, 0, 0))
                        + MAGIC
                    )
                    f.flush()
                    os.fsync(f.fileno())
            except OSError:
                msg = f'{file}: cannot write the index ({err.strerror}); free some space and repair again'
                raise RepairError(msg) from None
            scan = scan_mcap(file)
            actions = [a for a in actions if not a.startswith(('rewrote', 'rebuilt'))]
            actions.append(
                f'no room for the index ({err.strerror}): wrote a footer only; '
                f'free some space and run `{repair_hint(path)}` again for a full index'
            )
    topics = _mcap_topics(scan)
    if folder is not None and not (folder / 'metadata.yaml').is_file():
        text = metadata_text(
            storage='mcap',
            file_name=file.name,
            topics=topics,
            start=scan.start_time,
            end=scan.end_time,
            document=True,
        )
        _write_or_fail(folder, text)
        actions.append('wrote metadata.yaml')
    return RepairResult(path, 'mcap', scan.message_count, len(topics), actions)


def _write_or_fail(folder: Path, text: str) -> None:
    try:
        _write_metadata_yaml(folder, text)
    except OSError as err:
        msg = f'{folder}: cannot write metadata.yaml ({err.strerror})'
        raise RepairError(msg) from None


def _repair_sqlite(path: Path, file: Path) -> RepairResult:
    folder = path if path.is_dir() else None
    actions: list[str] = []
    side = sqlite_sidecars(file)
    try:
        db = sqlite3.connect(str(file))
        try:
            rows = sqlite_topics(db, file)
            check = db.execute('PRAGMA quick_check').fetchone()[0]
            if check != 'ok':
                msg = f'{file}: database is corrupt ({check}); cannot repair'
                raise RepairError(msg)
            mode = db.execute('PRAGMA journal_mode').fetchone()[0]
            if mode == 'wal':
                db.execute('PRAGMA wal_checkpoint(TRUNCATE)')
                db.execute('PRAGMA journal_mode=DELETE')
                actions.append('applied the write-ahead log')
            elif side:
                actions.append(f'rolled back the unfinished transaction in {side[0].name}')
            t0, t1 = db.execute('SELECT MIN(timestamp), MAX(timestamp) FROM messages').fetchone()
            topics = [
                TopicCount(
                    t.topic,
                    t.msgtype,
                    t.serialization_format,
                    t.qos,
                    t.digest or _digest(t.msgtype, t.msgdef),
                    t.count,
                )
                for t in rows
            ]
            tables = {r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type='table'")}
            start, end = (int(t0), int(t1)) if t0 is not None else (0, 0)
            if 'metadata' in tables and db.execute('SELECT count(*) FROM metadata').fetchone()[0] == 0:
                embedded = metadata_text(
                    storage='sqlite3',
                    file_name=file.name,
                    topics=topics,
                    start=start,
                    end=end,
                    document=False,
                )
                db.execute(
                    'INSERT INTO metadata(metadata_version, metadata) VALUES(?, ?)', (9, embedded.strip())
                )
                db.commit()
                actions.append('wrote the metadata row')
        finally:
            db.close()
    except sqlite3.Error as err:
        msg = f'{file}: cannot repair the database ({err})'
        raise RepairError(msg) from None
    for p in sqlite_sidecars(file):
        if p.stat().st_size == 0:
            with suppress(OSError):
                p.unlink()
    with suppress(OSError):
        Path(f'{file}-shm').unlink()
    if folder is not None and not (folder / 'metadata.yaml').is_file():
        text = metadata_text(
            storage='sqlite3', file_name=file.name, topics=topics, start=start, end=end, document=True
        )
        _write_or_fail(folder, text)
        actions.append('wrote metadata.yaml')
    return RepairResult(path, 'sqlite3', sum(t.count for t in topics), len(topics), actions)


def repair(path: Path | str) -> RepairResult:
    """Repair the bag folder (or storage file) at ``path`` in place; RepairError if it cannot."""
    path = Path(path)
    if not path.exists():
        msg = f'{path}: no such file or directory'
        raise RepairError(msg)
    if not path.is_dir() and not path.is_file():
        msg = f'{path}: not a regular file or folder'
        raise RepairError(msg)
    if path.is_dir():
        with suppress(OSError):
            (path / RESERVE_NAME).unlink()  # gives the space back first: the index may need it
    file = storage_file(path)
    if not os.access(file, os.W_OK) or (path.is_dir() and not os.access(path, os.W_OK)):
        msg = f'{path}: not writable; copy the bag to a writable place and repair the copy'
        raise RepairError(msg)
    if file.suffix == '.mcap':
        return _repair_mcap(path, file)
    if file.suffix == '.db3':
        return _repair_sqlite(path, file)
    msg = f'{file}: not a rosbag2 storage file (.mcap or .db3)'
    raise RepairError(msg)


def main(argv: list[str] | None = None) -> int:
    """Repair each bag named; one line per bag; exit 2 if any could not be repaired."""
    p = argparse.ArgumentParser(
        prog=REPAIR_COMMAND,
        description='Rebuild index, footer and metadata.yaml of bags left by a crash (MCAP, sqlite3).',
    )
    p.add_argument('bags', nargs='+', metavar='BAG', help='bag folder, .mcap or .db3 file')
    args = p.parse_args(argv)
    rc = 0
    for name in args.bags:
        try:
            print(repair(name).line(), flush=True)
        except RepairError as err:
            print(f'error: {err}', file=sys.stderr, flush=True)
            rc = 2
        except OSError as err:
            print(f'error: {name}: {err.strerror or err}', file=sys.stderr, flush=True)
            rc = 2
    return rc


if __name__ == '__main__':
    sys.exit(main())
