"""Bulk reading of rosbag2 bags: whole MCAP chunks and sqlite3 pages instead of one message at a time.

rosbags' reader hands out one message per Python call (MCAP: a heap merge over per-chunk generators;
sqlite3: one row per call through two generators). :func:`bulk_blocks` gives the same messages, in
the same order, as :class:`Block`\\ s of thousands: every message of an MCAP chunk at once (the chunk
decompressed as its record says, its message records located through the chunk's message index
and checked against the records themselves), or the rows of thousands of an sqlite3 file's leaf
pages at once (:mod:`hsehv_analysis.recordings.sqlite_pages`: while the file's rowid order is the
order of rosbags' query, checked on its timestamp index; from there on, or for a file not laid out
as rosbag2 lays it out, blocks of FETCH_ROWS rows of the very query rosbags runs). The acceleration
messages of a block are then decoded all at once at fixed
offsets (:func:`hsehv_analysis.recordings.cdr.decode_at`); the sound messages (few) one by one.
:class:`Batches`
cuts the blocks into the bag reader's batches, so that its per-batch rules hold unchanged.

Only what gives exactly rosbags' order is read in bulk: MCAP files with a chunk index whose chunks
do not overlap in time, sqlite3 files, bags without per-message compression. For anything else
(ROS 1, a bag left by a crash, an unindexed MCAP, overlapping chunks) :func:`bulk_blocks` returns
None and the caller iterates rosbags' reader as before. A chunk whose message index does not match
its records is walked record by record, as rosbags walks it (with rosbags' own errors).

:class:`BagReader` is rosbags' reader whose bag folders open their sqlite3 files without counting
their messages (:class:`FolderSqlite3`): rosbags' count reads the whole messages table.
"""

from __future__ import annotations

import itertools
import operator
import struct
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from rosbags.interfaces import Connection, ConnectionExtRosbag2, MessageDefinition, MessageDefinitionFormat
from rosbags.rosbag2 import Reader as Reader2
from rosbags.rosbag2.errors import ReaderError
from rosbags.rosbag2.metadata import parse_qos
from rosbags.rosbag2.reader import DirectoryReader
from rosbags.rosbag2.storage_mcap import ChunkInfo, McapReader, decompress, read_exact, read_sized, skip_sized
from rosbags.rosbag2.storage_sqlite3 import Sqlite3Reader
from rosbags.typesys.store import Typestore

from hsehv_analysis.recordings.cdr import Fields, decode_at
from hsehv_analysis.recordings.sqlite_pages import open_pages
from hsehv_analysis.recordings.typestore import CARSTATE, FLOAT64

ENABLED = True
"""Read rosbag2 bags in bulk where possible (False: always rosbags' per-message iterator)."""
PAGES = True
"""Read sqlite3 files from their pages where possible (False: rosbags' query in blocks)."""

FETCH_ROWS = 8192
"""sqlite3 rows fetched per block [1] (about 3 MB of Imu messages: larger blocks only add memory)."""

IntArray = npt.NDArray[np.int64]
FloatArray = npt.NDArray[np.float64]
_MESSAGE = 0x05
_HEAD = 9 + 22
"""Bytes of an MCAP message record before its data: opcode, length, channel, sequence, two times."""


@dataclass
class Block:
    """Acceleration messages of a bag in rosbags' order, as offsets into one buffer."""

    buf: npt.NDArray[np.uint8]
    starts: IntArray
    """Start of every message's data in ``buf`` [byte]."""
    sizes: IntArray
    """Size of every message's data [byte]."""
    log: IntArray
    """Log times [ns]."""
    level: npt.NDArray[np.float64]
    """Sound level held when each message came [dB(A)] (NaN before the first)."""
    sound_bad: IntArray
    """For every sound message that could not be decoded: the number of this block's acceleration
    messages before it."""

    def raws(self) -> list[bytes]:
        """The messages' data, one bytes object each."""
        return [self.buf[s : s + n].tobytes() for s, n in zip(self.starts.tolist(), self.sizes.tolist())]


class _Sound:
    """The sound level held from one sound message to the next, across blocks."""

    def __init__(self, store: Typestore) -> None:
        self.store = store
        self.level = np.nan

    def block(
        self,
        buf: npt.NDArray[np.uint8],
        starts: IntArray,
        sizes: IntArray,
        log: IntArray,
        is_acc: npt.NDArray[np.bool_],
    ) -> Block:
        """The block of the acceleration messages among messages in order (``is_acc``: which are)."""
        acc = np.flatnonzero(is_acc)
        snd = np.flatnonzero(~is_acc)
        level = np.full(acc.size, self.level)
        bad: list[int] = []
        if snd.size:
            vals = np.full(starts.size, np.nan)
            good = np.zeros(starts.size, dtype=bool)
            before = np.cumsum(is_acc) - is_acc  # acceleration messages before each position
            for i in snd.tolist():
                raw = buf[starts[i] : starts[i] + sizes[i]].tobytes()
                try:
                    vals[i] = float(self.store.deserialize_cdr(raw, FLOAT64).data)
                    good[i] = True
                except Exception:  # counted as malformed, the level is kept
                    bad.append(int(before[i]))
            last = np.maximum.accumulate(np.where(good, np.arange(starts.size), -1))
            held = last[acc]
            level = np.where(held >= 0, vals[np.maximum(held, 0)], self.level)
            if last[-1] >= 0:
                self.level = float(vals[last[-1]])
        return Block(buf, starts[acc], sizes[acc], log[acc], level, np.asarray(bad, dtype=np.int64))


class FolderSqlite3(Sqlite3Reader):
    """rosbags' sqlite3 storage as the file of a bag folder, opened without reading its messages.

    rosbags' open counts every topic's messages and takes the file's time range: the count is a join
    that reads the whole messages table (about 2 s for an hour at 512 Hz, longer than iterating it).
    In a bag folder neither is used: the bag's counts and times are metadata.yaml's
    (``DirectoryReader``), the storage's connections are matched by topic, type and digest only. So
    this storage reads the schema, topics and message definitions as rosbags does and no message:
    its connections' ``msgcount`` is -1 (not counted), its ``metadata`` rosbags' empty one.
    """

    def _open(self) -> None:
        assert self.dbconn is not None
        cur = self.dbconn.cursor()
        tables = cur.execute(
            'SELECT count(*) FROM sqlite_master WHERE type="table" AND name IN ("messages", "topics")'
        ).fetchone()
        if tables is None or tables[0] != 2:
            msg = f'Cannot open database {self.path} or database missing tables.'
            raise ReaderError(msg)
        if cur.execute('PRAGMA table_info(schema)').fetchall():
            schema = (cur.execute('SELECT schema_version FROM schema').fetchone() or (-1,))[0]
        elif any(x[1] == 'offered_qos_profiles' for x in cur.execute('PRAGMA table_info(topics)')):
            schema = 2
        else:
            schema = 1
        defs: dict[str, MessageDefinition] = {}
        if schema >= 4:
            fmts = {'ros2msg': MessageDefinitionFormat.MSG, 'ros2idl': MessageDefinitionFormat.IDL}
            for name, enc, text, _ in cur.execute(
                'SELECT topic_type, encoding, encoded_message_definition, type_description_hash '
                'FROM message_definitions ORDER BY id'
            ):
                defs.setdefault(name, MessageDefinition(fmts[enc], text))
        none = MessageDefinition(MessageDefinitionFormat.NONE, '')
        cols = ['id', 'name', 'type', 'serialization_format']
        cols += ['offered_qos_profiles'] if schema >= 2 else []
        cols += ['type_description_hash'] if schema >= 4 else []
        self.connections = [
            Connection(
                row[0],
                row[1],
                row[2],
                defs.get(row[2], none),
                row[5] if schema >= 4 else '',
                -1,
                ConnectionExtRosbag2(row[3], parse_qos(row[4]) if schema >= 2 else []),
                self,
            )
            for row in cur.execute(f'SELECT {", ".join(cols)} FROM topics ORDER BY id')
        ]
        self.schema = schema


class _Folder(DirectoryReader):
    STORAGE_PLUGINS = {**DirectoryReader.STORAGE_PLUGINS, 'sqlite3': FolderSqlite3}


class BagReader(Reader2):
    """rosbags' rosbag2 reader whose bag folders open their sqlite3 files as :class:`FolderSqlite3`."""

    STORAGE_PLUGINS = {**Reader2.STORAGE_PLUGINS, 'dir': _Folder}


_Plan = list[tuple[Any, dict[int, Connection], list[Connection]]]


def _storage_plan(reader: Any, conns: Sequence[Connection]) -> _Plan | None:
    """(storage, its connection ids -> the caller's connections, its connections asked for) as rosbags'
    reader pairs them, or None if the bag is not one read in bulk."""
    if not isinstance(reader, Reader2):
        return None
    st = reader.storage
    if isinstance(st, (McapReader, Sqlite3Reader)):
        return [(st, {c.id: c for c in conns}, list(conns))]
    if not isinstance(st, DirectoryReader) or st.metadata.compression_mode == 'message':
        return None
    plan = []
    for storage in st.storages:
        if not isinstance(storage, (McapReader, Sqlite3Reader)):
            return None
        # DirectoryReader.messages' pairing of the file's connections with the bag's
        connmap: dict[int, Connection] = {
            x.id: conn
            for x in storage.connections
            if (
                conn := next(
                    (
                        y
                        for y in conns
                        if y.topic == x.topic
                        and y.msgtype == x.msgtype
                        and y.ext == x.ext
                        and (not x.digest or not y.digest or y.digest == x.digest)
                    ),
                    None,
                )
            )
            is not None
        }
        if connmap:
            plan.append((storage, connmap, [x for x in storage.connections if x.id in connmap]))
    return plan


def _chunks_in_order(st: McapReader, ids: set[int]) -> list[ChunkInfo] | None:
    """The chunks rosbags reads for ``ids``, in its heap merge's order, if that is one chunk after another."""
    if not st.chunks:
        return None  # an unindexed file: rosbags scans it
    chunks = [x for x in st.chunks if any(x.channel_count.get(cid, 0) for cid in ids)]
    chunks.sort(key=lambda x: (x.message_start_time, x.chunk_start_offset))
    for a, b in itertools.pairwise(chunks):
        if a.message_end_time > b.message_start_time or (
            a.message_end_time == b.message_start_time and a.chunk_start_offset > b.chunk_start_offset
        ):
            return None  # overlapping chunks: messages interleave
    return chunks


def bulk_blocks(
    reader: Any, acc: Sequence[Connection], snd: Sequence[Connection] | None, *, store: Typestore
) -> Iterator[Block] | None:
    """The acceleration messages on ``acc`` (and sound levels on ``snd``) in blocks, or None.

    None when the bag is not one this module reads exactly as rosbags does (see the module text); the
    caller then iterates ``reader.messages``. Errors of the storage are rosbags' own.
    """
    if not ENABLED:
        return None
    plan = _storage_plan(reader, list(acc) + list(snd or []))
    if plan is None:
        return None
    acc_ids = {c.id for c in acc}
    orders: list[list[ChunkInfo] | None] = []
    for storage, connmap, _ in plan:
        if isinstance(storage, McapReader):
            chunks = _chunks_in_order(storage, set(connmap))
            if chunks is None:
                return None
            orders.append(chunks)
        else:
            orders.append(None)
    return _blocks(plan, orders, acc_ids, _Sound(store))


def _blocks(
    plan: _Plan,
    orders: list[list[ChunkInfo] | None],
    acc_ids: set[int],
    sound: _Sound,
) -> Iterator[Block]:
    for (storage, connmap, asked), chunks in zip(plan, orders):
        acc = np.asarray(sorted(k for k, c in connmap.items() if c.id in acc_ids), dtype=np.int64)
        if chunks is None:
            yield from _sqlite3_file(storage, asked, acc, sound)
            continue
        ids = np.asarray(sorted(connmap), dtype=np.int64)
        for chunk in chunks:
            block = _mcap_chunk(storage, chunk, ids, acc, sound)
            if block.starts.size:
                yield block


def _sqlite3_file(
    storage: Sqlite3Reader, asked: list[Connection], acc: IntArray, sound: _Sound
) -> Iterator[Block]:
    """The messages of one sqlite3 file: from its pages while rowid order is the query's order (the
    usual case), from Sqlite3Reader.messages' query otherwise or from where that order ends."""
    assert storage.dbconn is not None
    pages = open_pages(Path(storage.path), storage.dbconn) if PAGES else None
    if pages is None:
        yield from _sqlite3_blocks(storage, asked, acc, sound)
        return
    ids = np.asarray(sorted({x.id for x in asked}), dtype=np.int64)
    try:
        for cells in pages.groups():
            pick = np.isin(cells.topic, ids)
            if not pick.any():
                continue
            chosen = cells.topic[pick]
            is_acc = np.isin(chosen, acc) if acc.size != ids.size else np.ones(chosen.size, dtype=bool)
            block = sound.block(cells.buf, cells.start[pick], cells.size[pick], cells.timestamp[pick], is_acc)
            if block.starts.size:
                yield block
    finally:
        pages.close()
    if pages.resume is not None:
        yield from _sqlite3_blocks(storage, asked, acc, sound, after=pages.resume)


def _sqlite3_blocks(
    storage: Sqlite3Reader,
    asked: list[Connection],
    acc: IntArray,
    sound: _Sound,
    *,
    after: tuple[int, int] | None = None,
) -> Iterator[Block]:
    """Sqlite3Reader.messages' query (to the order of its arguments), fetched FETCH_ROWS rows at a time;
    ``after``: only the rows after this (timestamp, rowid) in the query's order."""
    ids = tuple({x.id for x in asked})
    more = ''
    args: tuple[int, ...] = ids
    if after is not None:
        more = ' AND messages.timestamp >= ? AND (messages.timestamp > ? OR messages.id > ?)'
        args = (*ids, after[0], after[0], after[1])
    query = (
        'SELECT topics.id,messages.timestamp,messages.data '
        'FROM messages JOIN topics ON messages.topic_id=topics.id '
        f'WHERE topics.id IN ({",".join("?" for _ in ids)}){more} ORDER BY timestamp'
    )
    assert storage.dbconn is not None
    cur = iter(storage.dbconn.execute(query, args))
    while True:
        rows = list(itertools.islice(cur, FETCH_ROWS))
        if not rows:
            return
        n = len(rows)
        datas = list(map(_DATA, rows))
        sizes = np.fromiter(map(len, datas), dtype=np.int64, count=n)
        logs = np.fromiter(map(_TIME, rows), dtype=np.int64, count=n)
        buf = np.frombuffer(b''.join(datas), dtype=np.uint8)
        if acc.size == len(ids):  # no sound connection: every row is an acceleration message
            is_acc = np.ones(n, dtype=bool)
        else:
            is_acc = np.isin(np.fromiter(map(_ID, rows), dtype=np.int64, count=n), acc)
        block = sound.block(buf, np.cumsum(sizes) - sizes, sizes, logs, is_acc)
        if block.starts.size:
            yield block


_ID, _TIME, _DATA = (operator.itemgetter(k) for k in range(3))
"""The columns of the sqlite3 query's rows."""
_HQ = struct.Struct('<HI')


def _mcap_chunk(st: McapReader, chunk: ChunkInfo, ids: IntArray, acc: IntArray, sound: _Sound) -> Block:
    """The selected messages of one chunk, in rosbags' order (by log time, stable)."""
    bio = st.bio
    assert bio is not None
    # as rosbags' msgsrc reads a chunk
    bio.seek(chunk.chunk_start_offset + 9 + 24)
    crc = struct.unpack('<I', read_exact(bio, 4))[0]
    bio.seek(chunk.chunk_start_offset + 9 + 40 + len(chunk.compression))
    data = decompress(read_exact(bio, chunk.compressed_size), chunk.compression, chunk.uncompressed_size, crc)
    buf = np.frombuffer(data, dtype=np.uint8)
    found = _indexed_records(st, chunk, buf)
    if found is None:
        found = _walk(data)
    at, cid, log, lens = found
    keep = np.isin(cid, ids) & (log >= chunk.message_start_time) & (log < chunk.message_end_time + 1)
    if not keep.all():
        at, cid, log, lens = at[keep], cid[keep], log[keep], lens[keep]
    if log.size > 1 and not np.all(log[1:] >= log[:-1]):
        order = np.argsort(log, kind='stable')
        at, cid, log, lens = at[order], cid[order], log[order], lens[order]
    is_acc = np.isin(cid, acc) if acc.size != ids.size else np.ones(cid.size, dtype=bool)
    return sound.block(buf, at + _HEAD, lens - 22, log, is_acc)


def _indexed_records(
    st: McapReader, chunk: ChunkInfo, buf: npt.NDArray[np.uint8]
) -> tuple[IntArray, IntArray, IntArray, IntArray] | None:
    """(record offset, channel, log time, record length) of every message record of the chunk, from its
    message index.

    None unless the index and the records agree exactly: every indexed offset holds a message record
    of that channel and log time, the records follow one another, and what lies between them (and
    before the first, after the last) holds no message record.
    """
    bio = st.bio
    assert bio is not None
    parts = []
    try:
        for cid, pos in chunk.message_index_offsets.items():
            bio.seek(pos)
            head = bio.read(15)
            if len(head) != 15 or head[0] != 0x07:
                return None
            ch, n = _HQ.unpack_from(head, 9)
            if ch != cid or n % 16:
                return None
            pairs = np.frombuffer(bio.read(n), dtype='<u8')
            if pairs.size * 8 != n:
                return None
            parts.append((pairs[1::2], np.full(n // 16, cid, dtype=np.int64), pairs[::2]))
    except (OSError, ValueError, struct.error):
        return None
    if not parts:
        return None
    if len(parts) == 1:
        at_u, cid, log_u = parts[0]
    else:
        at_u, cid, log_u = (np.concatenate([p[k] for p in parts]) for k in range(3))
    if at_u.size == 0 or int(at_u.max()) > buf.size - _HEAD:
        return None
    at, log = at_u.astype(np.int64), log_u.astype(np.int64)
    if not np.all(at[1:] > at[:-1]):
        order = np.argsort(at, kind='stable')
        at, cid, log = at[order], cid[order], log[order]
        if not np.all(at[1:] > at[:-1]):
            return None  # one offset twice
    f = Fields(buf, at)
    if not np.all(f.get(0, 1, 'u1') == _MESSAGE):
        return None
    lens = f.get(1, 8, '<u8').astype(np.int64)
    if np.any(lens < 22):
        return None
    if not (
        np.array_equal(f.get(9, 2, '<u2').astype(np.int64), cid)
        and np.array_equal(f.get(15, 8, '<u8').astype(np.int64), log)
    ):
        return None
    # between the records: only records that are not messages, walked as rosbags walks them
    ends = at + 9 + lens
    gaps = np.flatnonzero(ends[:-1] != at[1:])
    for lo, hi in (
        [(0, int(at[0]))] + [(int(ends[g]), int(at[g + 1])) for g in gaps] + [(int(ends[-1]), buf.size)]
    ):
        if not _no_message_between(buf, lo, hi):
            return None
    return at, cid, log, lens


def _no_message_between(buf: npt.NDArray[np.uint8], lo: int, hi: int) -> bool:
    """True if the records from ``lo`` end exactly at ``hi`` and none of them is a message."""
    pos = lo
    while pos < hi:
        if pos + 9 > hi or buf[pos] == _MESSAGE:
            return False
        pos += 9 + int(buf[pos + 1 : pos + 9].view('<u8')[0])
    return pos == hi


def _walk(data: bytes) -> tuple[IntArray, IntArray, IntArray, IntArray]:
    """Every message record of a chunk, walked record by record as rosbags' msgsrc walks it."""
    from io import BytesIO

    subio = BytesIO(data)
    at, cids, logs, lens = [], [], [], []
    size = len(data)
    while subio.tell() < size:
        pos = subio.tell()
        op_ = ord(subio.read(1))
        if op_ == _MESSAGE:
            recio = BytesIO(read_sized(subio))
            channel_id, _, log_time, _ = struct.unpack('<HIQQ', recio.read(22))
            lens.append(len(recio.getbuffer()))
            at.append(pos)
            cids.append(channel_id)
            logs.append(log_time)
        else:
            skip_sized(subio)
    return (
        np.asarray(at, dtype=np.int64),
        np.asarray(cids, dtype=np.int64),
        np.asarray(logs, dtype=np.uint64).astype(np.int64),
        np.asarray(lens, dtype=np.int64),
    )


Batch = tuple[npt.NDArray[np.int64], FloatArray, npt.NDArray[np.bool_], npt.NDArray[np.int64], FloatArray]
"""Decoded messages: stamps [ns], (n, 3) x, y, z [m/s^2], malformed mask, log times [ns], sound levels."""


class Batches:
    """Blocks of a bag read in bulk, cut into the batches of ``src`` (a ``bagreader.BagSource``).

    Batches of ``chunk`` messages, as the per-message loop cuts them, so that every batch-wide rule
    (all-zero stamps, CarState's sound level) and the malformed count at each batch are the same:
    an undecodable sound message is counted when the batch after it is emitted. What is left at the
    end (fewer than ``chunk`` messages) is the last batch (:meth:`last`).
    """

    def __init__(self, src: Any, blocks: Iterator[Block]) -> None:
        self.src, self.blocks = src, blocks
        self.parts: list[Any] = []

    def __iter__(self) -> Iterator[Batch]:
        src, chunk = self.src, self.src.chunk
        carstate = src.msgtype == CARSTATE
        parts: list[Any] = []  # CarState: (raws, logs, levels); else decoded (stamps, xyz, bad, logs, levels)
        held = taken = emitted = 0
        sound_bad: list[int] = []  # acceleration messages before each undecodable sound message
        for block in self.blocks:
            sound_bad.extend((block.sound_bad + taken).tolist())
            taken += block.starts.size
            if carstate:
                parts.append((block.raws(), block.log, block.level))
            else:
                st, xyz, bad = decode_at(
                    src.msgtype, block.buf, block.starts, block.sizes, store=src._store, encoding='cdr'
                )
                parts.append((st, xyz, bad, block.log, block.level))
            held += block.starts.size
            while held >= chunk:
                batch, parts = _split(parts, chunk)
                held -= chunk
                emitted += chunk
                counted = [p for p in sound_bad if p < emitted]
                sound_bad = [p for p in sound_bad if p >= emitted]
                src.malformed += len(counted)
                if carstate:
                    raws = [r for part in batch for r in part[0]]
                    yield src._decode_blocks(raws, np.concatenate([part[2] for part in batch]))
                else:
                    yield tuple(np.concatenate([part[k] for part in batch]) for k in range(5))  # type: ignore[misc]
        self.src.malformed += len(sound_bad)  # all read before the last batch
        self.parts = parts

    def last(self) -> Batch | None:
        """The last batch (fewer than ``chunk`` messages), or None."""
        parts, self.parts = self.parts, []
        if not parts:
            return None
        if self.src.msgtype == CARSTATE:
            raws = [r for part in parts for r in part[0]]
            return self.src._decode_blocks(raws, np.concatenate([part[2] for part in parts]))
        return tuple(np.concatenate([part[k] for part in parts]) for k in range(5))  # type: ignore[return-value]


def _split(parts: list[Any], n: int) -> tuple[list[Any], list[Any]]:
    """The first n messages of ``parts`` and the rest (each part a tuple of equally long sequences)."""
    head: list[Any] = []
    while n:
        part = parts[0]
        size = len(part[-1])
        if size <= n:
            head.append(parts.pop(0))
            n -= size
        else:
            head.append(tuple(x[:n] for x in part))
            parts[0] = tuple(x[n:] for x in part)
            n = 0
    return head, parts


__all__ = [
    'ENABLED',
    'FETCH_ROWS',
    'PAGES',
    'Batch',
    'BagReader',
    'Batches',
    'Block',
    'FolderSqlite3',
    'bulk_blocks',
]
