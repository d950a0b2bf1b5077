"""A rosbag2 sqlite3 file's messages read from its B-tree pages, many pages at a time.

rosbags opens sqlite3 files ``immutable=1`` (the file is the whole database: no journal, no WAL)
and iterates ``SELECT ... ORDER BY timestamp``, one row per Python call. Every row costs SQLite's
virtual machine and three Python objects; for an hour of Imu at 512 Hz that is longer than the
whole analysis. This module reads the same file as the same bytes: the ``messages`` table's leaf
pages in key (rowid) order, every cell of a group of pages parsed at once with numpy, following the
file format (https://www.sqlite.org/fileformat2.html).

Rowid order is the query's order as long as timestamps never decrease along the rowids (ties are in
rowid order in the ``timestamp_idx`` index that the query scans). :class:`MessagePages` hands out a
group of rows only once the index has confirmed that no row outside those read so far lies below
the group's highest timestamp; at the first group that fails, it stops, and the caller runs
rosbags' query from the last row handed out. :func:`open_pages` returns None for a file not laid
out as rosbag2 lays it out (the table's columns, the index, the query's plan, the page format):
the caller then runs rosbags' query from the start. A malformed page met while reading raises
:class:`PageError`.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from hsehv_analysis.recordings.cdr import Fields

IntArray = npt.NDArray[np.int64]
U8Array = npt.NDArray[np.uint8]

MAGIC = b'SQLite format 3\x00'
GROUP_PAGES = 1024
"""Leaf pages read and parsed at once [1] (4 MB at rosbag2's 4 KB pages; twice that adds 20 MB of peak RSS
for an hour's bag and no speed)."""
_PAD = 16
"""Zero bytes after every buffer, so that fixed-width reads near its end stay inside it."""
_TABLE_LEAF, _TABLE_INTERIOR = 13, 5
_INT_SIZE = np.array([0, 1, 2, 3, 4, 6, 8, 8, 0, 0], dtype=np.int64)
"""Body size of the integer serial types 0-9 [byte] (7, a float, is refused where it is met)."""
_COLUMNS = [
    ('id', 'INTEGER', 1),
    ('topic_id', 'INTEGER', 0),
    ('timestamp', 'INTEGER', 0),
    ('data', 'BLOB', 0),
]
"""rosbag2's messages table: (name, type, part of the primary key)."""


class PageError(ValueError):
    """A page of the file is not what the file format says it must be."""


@dataclass
class Cells:
    """The rows of one group of leaf pages, in rowid order."""

    buf: U8Array
    """The group's pages, and the reassembled data of rows that overflow their page."""
    rowid: IntArray
    topic: IntArray
    timestamp: IntArray
    """[ns]"""
    start: IntArray
    """Start of each row's data in ``buf`` [byte]."""
    size: IntArray
    """Size of each row's data [byte]."""


def _be(buf: U8Array, pos: IntArray, width: int) -> IntArray:
    """Unsigned big-endian integers of ``width`` (1, 2 or 4) bytes at ``pos``."""
    out = buf[pos].astype(np.int64)
    for k in range(1, width):
        out = (out << 8) | buf[pos + k]
    return out


def varints(buf: U8Array, pos: IntArray) -> tuple[IntArray, IntArray]:
    """SQLite varints at ``pos``: (value, length [byte]); 7 bits a byte, big-endian, the 9th byte whole."""
    b = buf[pos].astype(np.int64)
    short = b < 0x80
    if short.all():  # one byte each: the usual case for counts and serial types
        return b, np.ones(pos.size, dtype=np.int64)
    b1 = buf[np.minimum(pos + 1, buf.size - 1)].astype(np.int64)
    b2 = buf[np.minimum(pos + 2, buf.size - 1)].astype(np.int64)
    two = ~short & (b1 < 0x80)
    three = ~short & ~two & (b2 < 0x80)
    if np.all(short | two | three):  # up to three bytes: sizes, rowids below 2 million
        value = np.where(
            short, b, np.where(two, ((b & 0x7F) << 7) | b1, ((b & 0x7F) << 14) | ((b1 & 0x7F) << 7) | b2)
        )
        return value, np.where(short, 1, np.where(two, 2, 3))
    value = b & 0x7F
    length = np.where(short, 1, 0)
    for k in range(1, 9):
        live = length == 0
        if not live.any():
            break
        b = buf[np.minimum(pos + k, buf.size - 1)].astype(np.int64)
        if k == 8:
            value = np.where(live, (value << 8) | b, value)
            length[live] = 9
            break
        value = np.where(live, (value << 7) | (b & 0x7F), value)
        length[live & (b < 0x80)] = k + 1
    return value, length


def _ints(fields: Fields, offset: int | IntArray, stype: IntArray | int) -> IntArray:
    """Record integers of serial types ``stype`` (1-6, 8, 9; one for all or one each) at ``fields``'
    positions plus ``offset``: big-endian two's complement, each read over its own width only."""
    buf = fields.buf
    pos = fields.pos + offset
    out = np.zeros(pos.size, dtype=np.int64)
    if pos.size == 0:
        return out
    kinds = np.broadcast_to(np.asarray(stype, dtype=np.int64), pos.shape)
    first = int(kinds[0])
    one = bool(np.all(kinds == first))
    for kind in [first] if one else np.unique(kinds).tolist():
        at = slice(None) if one else kinds == kind
        where = pos if one else pos[at]
        # the positions' fields as given when they are all of them at one offset, else their own
        src, off = (fields, offset) if one and isinstance(offset, int) else (Fields(buf, where), 0)
        width = int(_INT_SIZE[kind])
        if kind in (8, 9):
            out[at] = kind - 8
        elif width in (1, 2, 4, 8):
            out[at] = src.get(off, width, f'>i{width}').astype(np.int64)
        elif int(where.min()) >= 8 - width:  # 3 or 6 bytes: the 8 ending with them, sign-extended
            shift = np.uint64(64 - 8 * width)
            wide = src.get(off + width - 8, 8, '>u8').astype(np.uint64)
            out[at] = (wide << shift).view(np.int64) >> shift.astype(np.int64)
        else:
            val = np.zeros(where.size, dtype=np.int64)
            for k in range(width):
                val = (val << 8) | buf[where + k]
            out[at] = np.where(val >= 1 << (8 * width - 1), val - (1 << (8 * width)), val)
    return out


class PageFile:
    """An sqlite3 database file read page by page (1-based page numbers, as the format counts them)."""

    def __init__(self, path: Path) -> None:
        self.fd = os.open(path, os.O_RDONLY)
        try:
            head = os.pread(self.fd, 100, 0)
            if len(head) < 100 or head[:16] != MAGIC:
                raise PageError(f'{path}: not an sqlite3 database')
            size = int.from_bytes(head[16:18], 'big')
            self.page_size = 65536 if size == 1 else size
            self.usable = self.page_size - head[20]
            if head[21:24] != b'\x40\x20\x20' or self.usable < 480:
                raise PageError(f'{path}: unexpected payload fractions or page size')
            self.pages = os.fstat(self.fd).st_size // self.page_size
        except BaseException:
            os.close(self.fd)
            raise

    def close(self) -> None:
        os.close(self.fd)

    def _pread(self, out: U8Array, first: int, count: int) -> None:
        want = count * self.page_size
        if os.preadv(self.fd, [memoryview(out)[:want]], (first - 1) * self.page_size) != want:
            raise PageError('short read')

    def read(self, numbers: IntArray) -> tuple[U8Array, IntArray]:
        """The pages ``numbers`` in one buffer (padded) and each page's offset in it [byte].

        Pages of one B-tree lie between another's (a table's between its index's): when they fill at
        least half their span, the span is read at once and the pages are found in it.
        """
        ps = self.page_size
        if numbers.size == 0:
            return np.zeros(_PAD, dtype=np.uint8), np.zeros(0, dtype=np.int64)
        first, last = int(numbers.min()), int(numbers.max())
        if first < 1 or last > self.pages:
            raise PageError(f'page number out of the file (1-{self.pages})')
        if last - first + 1 <= 2 * numbers.size:
            out = np.empty((last - first + 1) * ps + _PAD, dtype=np.uint8)
            out[-_PAD:] = 0
            self._pread(out, first, last - first + 1)
            return out, (numbers - first) * ps
        out = np.empty(numbers.size * ps + _PAD, dtype=np.uint8)
        out[-_PAD:] = 0
        for k, number in enumerate(numbers.tolist()):
            self._pread(out[k * ps :], number, 1)
        return out, np.arange(numbers.size, dtype=np.int64) * ps

    def page(self, number: int) -> U8Array:
        """One page (padded)."""
        return self.read(np.array([number], dtype=np.int64))[0]

    def header_at(self, number: int) -> int:
        """Offset of the B-tree page header in page ``number`` (page 1 starts with the file header)."""
        return 100 if number == 1 else 0

    @staticmethod
    def heads(numbers: IntArray, bases: IntArray) -> IntArray:
        """Where the B-tree page headers of pages ``numbers``, read at ``bases``, lie in their buffer."""
        return bases + np.where(numbers == 1, 100, 0)


def _cell_offsets(
    buf: U8Array, heads: IntArray, bases: IntArray, width: int, page_size: int
) -> tuple[IntArray, IntArray]:
    """(page index, absolute offset in ``buf``) of every cell of the pages whose headers are at ``heads``."""
    ncell = _be(buf, heads + 3, 2)
    if np.any(heads - bases + width + 2 * ncell > page_size):
        raise PageError('a cell pointer array that runs past its page')
    count = int(ncell[0]) if ncell.size else 0
    low = int(heads.min()) if heads.size else 0
    rows = (heads - low) // page_size  # each page counted from the lowest in the buffer
    if count and np.all(ncell == count) and np.all(heads == low + rows * page_size):
        # pages of as many cells, their headers at one offset: the pointers through one view of them
        pointers = np.ndarray(
            (int(rows.max()) + 1, count), dtype='>u2', buffer=buf, offset=low + width,
            strides=(page_size, 2),
        )  # fmt: skip
        ptr = pointers[rows].reshape(-1).astype(np.int64)
        page = np.arange(ptr.size) // count
    else:
        page = np.repeat(np.arange(heads.size), ncell)
        first = np.cumsum(ncell) - ncell
        k = np.arange(page.size) - first[page]
        ptr = _be(buf, heads[page] + width + 2 * k, 2)
    if np.any((ptr < (heads - bases)[page] + width + 2 * ncell[page]) | (ptr >= page_size)):
        raise PageError('a cell pointer outside its page')
    return page, bases[page] + ptr


def _kind(pf: PageFile, number: int) -> int:
    return int(pf.page(number)[pf.header_at(number)])


def _table_leaves(pf: PageFile, root: int) -> IntArray:
    """The leaf pages of a table B-tree in key order (level by level: SQLite's B-trees are balanced, and
    every leaf's type is checked when it is read)."""
    level = np.array([root], dtype=np.int64)
    for _ in range(32):
        if _kind(pf, int(level[0])) == _TABLE_LEAF:
            return level
        buf, bases = pf.read(level)  # the whole level at once
        heads = pf.heads(level, bases)
        if not np.all(buf[heads] == _TABLE_INTERIOR):
            raise PageError(f'a page of the table B-tree is not of type {_TABLE_INTERIOR}')
        page, cells = _cell_offsets(buf, heads, bases, 12, pf.page_size)
        # each page's children in order, then its right-most child
        order = np.argsort(np.concatenate([page, np.arange(level.size)]), kind='stable')
        level = np.concatenate([_be(buf, cells, 4), _be(buf, heads + 8, 4)])[order]
    raise PageError('the table B-tree is too deep (a cycle)')


def _leaf_cells(pf: PageFile, numbers: IntArray) -> Cells:
    """Every row of the table leaf pages ``numbers``.

    Rows laid out as the group's last (the same payload size, rowid length and record header: one
    message type of one size, the usual case) are read at the layout's fixed offsets (those of full
    pages through one view of the pages, :class:`Fields`); every other row is parsed on its own
    (:func:`_parse`).
    """
    buf, bases = pf.read(numbers)
    heads = pf.heads(numbers, bases)
    if not np.all(buf[heads] == _TABLE_LEAF):
        raise PageError('a table leaf changed type')
    page, cell = _cell_offsets(buf, heads, bases, 8, pf.page_size)
    end = bases[page] + pf.usable  # where each cell's page ends
    # the layout of the group's last row: rowids only grow, and with them the length of their varint
    lay = _layout(buf, int(cell[-1]), pf.usable) if cell.size else None
    if lay is None:
        out = _parse(pf, buf, cell, end)
    else:
        out = _rows_like(pf, buf, cell, end, lay)
    if np.any(np.diff(out.rowid) <= 0):
        raise PageError('rowids out of order in the table')
    return out


@dataclass(frozen=True)
class _Layout:
    """The bytes of one row's cell that every row of this layout shares, and where its fields lie."""

    width: int
    """Cell size [byte] (no overflow)."""
    psize: bytes
    """The payload size varint."""
    rowid_len: int
    header: bytes
    """The record header (its size and the four serial types)."""
    at_header: int
    topic: tuple[int, int]
    """(serial type, offset in the cell) of topic_id; likewise the timestamp."""
    stamp: tuple[int, int]
    data: tuple[int, int]
    """(offset in the cell, size) of the message."""


def _layout(buf: U8Array, cell: int, usable: int) -> _Layout | None:
    """The layout of the cell at ``cell``, or None if it is not one to read at fixed offsets (it
    overflows)."""
    at = np.array([cell], dtype=np.int64)
    psize, l1 = (int(v[0]) for v in varints(buf, at))
    _, l2 = (int(v[0]) for v in varints(buf, at + l1))
    rec = cell + l1 + l2
    parts = []
    pos = rec
    for _ in range(5):
        v, n = (int(x[0]) for x in varints(buf, np.array([pos], dtype=np.int64)))
        parts.append(v)
        pos += n
    hsize, t_id, t_topic, t_time, t_data = parts
    if (
        pos - rec != hsize
        or t_id != 0
        or not (1 <= t_topic <= 9 and t_topic != 7 and 1 <= t_time <= 9 and t_time != 7)
        or t_data < 12
        or t_data % 2
        or psize > usable - 35
        or l2 > 8
        or l1 + l2 + psize < 16 + hsize  # rows too short to compare 16 bytes of
    ):
        return None
    s_topic, s_time = int(_INT_SIZE[t_topic]), int(_INT_SIZE[t_time])
    size = (t_data - 12) // 2
    if psize != hsize + s_topic + s_time + size:
        return None
    body = l1 + l2 + hsize
    return _Layout(
        width=l1 + l2 + psize,
        psize=buf[cell : cell + l1].tobytes(),
        rowid_len=l2,
        header=buf[rec : rec + hsize].tobytes(),
        at_header=l1 + l2,
        topic=(t_topic, body),
        stamp=(t_time, body + s_topic),
        data=(body + s_topic + s_time, size),
    )


def _rows_like(pf: PageFile, buf: U8Array, cell: IntArray, end: IntArray, lay: _Layout) -> Cells:
    """The rows of ``cell`` (pages ending at ``end``): those of layout ``lay`` read at its fixed offsets
    (in full pages of equal rows, through one view of the pages: :class:`Fields`), the others parsed
    one by one."""
    w, n = lay.width, cell.size
    inside = cell + w <= end
    at = np.where(inside, cell, 0)
    rows = Fields(buf, at)
    # the bytes every row of the layout shares: payload size, the high bits of the rowid varint, header
    head = lay.psize + bytes([0x80] * (lay.rowid_len - 1) + [0]) + lay.header
    mask = b'\xff' * len(lay.psize) + b'\x80' * lay.rowid_len + b'\xff' * len(lay.header)
    like = inside.copy()
    for k in range(0, len(head), 8):
        part, keep = head[k : k + 8], mask[k : k + 8]
        pad = 8 - len(part)
        want = int.from_bytes(part + bytes(pad), 'big')
        bits = int.from_bytes(keep + bytes(pad), 'big')
        like &= (rows.get(k, 8, '>u8').astype(np.uint64) & np.uint64(bits)) == np.uint64(want)
    r0 = len(lay.psize)
    rowid = np.zeros(n, dtype=np.int64)
    for k in range(lay.rowid_len):
        rowid = (rowid << 7) | (rows.get(r0 + k, 1, 'u1') & 0x7F)
    topic = _ints(rows, lay.topic[1], lay.topic[0])
    stamp = _ints(rows, lay.stamp[1], lay.stamp[0])
    start = at + lay.data[0]
    size = np.full(n, lay.data[1], dtype=np.int64)
    if like.all():
        return Cells(buf, rowid, topic, stamp, start, size)
    # rows of another layout (another message type or size, an overflowing one): parsed on their own
    # (the data of rows that overflow reassembled after the pages)
    other = np.flatnonzero(~like)
    rest = _parse(pf, buf, cell[other], end[other])
    rowid[other], topic[other], stamp[other] = rest.rowid, rest.topic, rest.timestamp
    start[other], size[other] = rest.start, rest.size
    return Cells(rest.buf, rowid, topic, stamp, start, size)


def _parse(pf: PageFile, buf: U8Array, cell: IntArray, end: IntArray) -> Cells:
    """The rows whose cells start at ``cell`` in ``buf`` (pages ending at ``end``), each parsed as the file
    format says."""
    psize, l1 = varints(buf, cell)
    rowid, l2 = varints(buf, cell + l1)
    rec = cell + l1 + l2
    hsize, h0 = varints(buf, rec)
    t_id, h1 = varints(buf, rec + h0)
    t_topic, h2 = varints(buf, rec + h0 + h1)
    t_time, h3 = varints(buf, rec + h0 + h1 + h2)
    t_data, h4 = varints(buf, rec + h0 + h1 + h2 + h3)
    ok = (
        (hsize == h0 + h1 + h2 + h3 + h4)
        & (t_id == 0)  # the INTEGER PRIMARY KEY is the rowid, stored as NULL
        & (t_topic >= 1) & (t_topic <= 9) & (t_topic != 7)
        & (t_time >= 1) & (t_time <= 9) & (t_time != 7)
        & (t_data >= 12) & (t_data % 2 == 0)  # a BLOB
    )  # fmt: skip
    if not np.all(ok):
        raise PageError('a messages row that is not (NULL, integer, integer, blob)')
    s_topic, s_time = _INT_SIZE[t_topic], _INT_SIZE[t_time]
    size = (t_data - 12) // 2
    if not np.all(psize == hsize + s_topic + s_time + size):
        raise PageError('a messages row whose length does not add up')
    body = rec + hsize
    bodies = Fields(buf, body)
    topic = _ints(bodies, 0, t_topic)
    stamp = _ints(bodies, s_topic, t_time)
    start = body + s_topic + s_time
    local = psize <= pf.usable - 35
    if np.any(local & (start + size > end)):
        raise PageError('a messages row that runs past its page')
    over = np.flatnonzero(~local)
    if over.size:
        buf, start = _overflow(pf, buf, cell + l1 + l2, psize, start, size, over)
    return Cells(buf, rowid, topic, stamp, start, size)


def _overflow(
    pf: PageFile,
    buf: U8Array,
    payload: IntArray,
    psize: IntArray,
    start: IntArray,
    size: IntArray,
    rows: IntArray,
) -> tuple[U8Array, IntArray]:
    """Rows whose payload continues on overflow pages: their data reassembled after ``buf``."""
    u = pf.usable
    lo, hi = ((u - 12) * 32 // 255) - 23, u - 35
    extra: list[bytes] = []
    at = buf.size - _PAD
    start = start.copy()
    for i in rows.tolist():
        p = int(psize[i])
        k = lo + (p - lo) % (u - 4)
        local = k if k <= hi else lo
        parts = [buf[int(payload[i]) : int(payload[i]) + local].tobytes()]
        nxt = int.from_bytes(buf[int(payload[i]) + local : int(payload[i]) + local + 4].tobytes(), 'big')
        got = local
        while got < p:
            if not 1 <= nxt <= pf.pages:
                raise PageError('an overflow chain leaves the file')
            page = pf.page(nxt)
            take = min(u - 4, p - got)
            parts.append(page[4 : 4 + take].tobytes())
            got += take
            nxt = int.from_bytes(page[:4].tobytes(), 'big')
        whole = b''.join(parts)
        data = whole[int(start[i] - payload[i]) :]
        if len(data) != int(size[i]):
            raise PageError('an overflowing row does not add up')
        start[i] = at
        at += len(data)
        extra.append(data)
    tail = np.frombuffer(b''.join(extra) + bytes(_PAD), dtype=np.uint8)
    return np.concatenate([buf[: buf.size - _PAD], tail]), start


class MessagePages:
    """The messages table of one rosbag2 sqlite3 file, read in groups of leaf pages (see the module).

    Before a group is handed out, its rows are checked to be the next rows of rosbags' query: their
    timestamps never decrease, and no row after them has a timestamp below theirs. The second is
    counted on the timestamp index, one range per group (rows from the previous group's highest
    timestamp to this group's): every row in that range must be one read already. A group that fails
    is not handed out; :attr:`resume` then says where the query takes over: after (timestamp, rowid).
    """

    def __init__(self, pf: PageFile, leaves: IntArray, conn: Any) -> None:
        self.pf, self.leaves, self.conn = pf, leaves, conn
        self.resume: tuple[int, int] | None = None

    def close(self) -> None:
        """Close the file (the groups' iterator does at its end)."""
        if self.pf.fd >= 0:
            self.pf.close()
            self.pf.fd = -1

    def _count(self, lo: int, hi: int | None) -> int:
        if hi is None:
            return int(next(iter(self.conn.execute(_COUNT_FROM, (lo,))))[0])
        return int(next(iter(self.conn.execute(_COUNT_RANGE, (lo, hi))))[0])

    def groups(self, *, pages: int | None = None) -> Iterator[Cells]:
        """The rows in rosbags' order, ``pages`` leaf pages at a time, while rowid order is that order."""
        top = _INT64_MIN  # highest timestamp handed out
        at_top = 0  # rows handed out with that timestamp
        last = (_INT64_MIN, -1)  # (timestamp, rowid) of the last row handed out
        pages = pages or GROUP_PAGES
        try:
            for lo in range(0, self.leaves.size, pages):
                cells = _leaf_cells(self.pf, self.leaves[lo : lo + pages])
                ts, rowid = cells.timestamp, cells.rowid
                if not ts.size:
                    continue
                if int(rowid[0]) <= last[1]:
                    raise PageError('rowids out of order in the table')
                hi = int(ts.max())
                ordered = int(ts[0]) >= top and bool(np.all(ts[1:] >= ts[:-1]))
                if ordered and hi > top:
                    # every row with top <= timestamp < hi: the ones at top already read and this group's
                    ours = (at_top if top > _INT64_MIN else 0) + int(np.count_nonzero(ts < hi))
                    ordered = self._count(top, hi) == ours
                if not ordered:
                    self.resume = last
                    return
                at_top = (at_top if hi == top else 0) + int(np.count_nonzero(ts == hi))
                top = hi
                last = (int(ts[-1]), int(rowid[-1]))
                yield cells
            if top > _INT64_MIN and self._count(top, None) != at_top:
                raise PageError('the timestamp index holds rows that the table does not')
        finally:
            self.close()


_INT64_MIN = -(2**63)
_COUNT_RANGE = 'SELECT count(*) FROM messages WHERE timestamp >= ? AND timestamp < ?'
_COUNT_FROM = 'SELECT count(*) FROM messages WHERE timestamp >= ?'
_ROSBAGS_QUERY = (
    'SELECT topics.id,messages.timestamp,messages.data '
    'FROM messages JOIN topics ON messages.topic_id=topics.id WHERE topics.id IN (1,2) ORDER BY timestamp'
)


def _plan(conn: Any, query: str, args: tuple[int, ...] = ()) -> list[str]:
    return [str(row[3]) for row in conn.execute(f'EXPLAIN QUERY PLAN {query}', args)]


def open_pages(path: Path, conn: Any) -> MessagePages | None:
    """The messages table of the rosbag2 sqlite3 file ``path`` (``conn``: rosbags' connection to it), or
    None when the file is not one read this way (see the module text)."""
    schema = [(str(r[1]), str(r[2]).upper(), int(r[5])) for r in conn.execute('PRAGMA table_info(messages)')]
    if schema != _COLUMNS:
        return None
    index = [tuple(r[:3]) for r in conn.execute("PRAGMA index_xinfo('timestamp_idx')")]
    if [(r[1], r[2]) for r in index] != [(2, 'timestamp'), (-1, None)]:
        return None
    plan = _plan(conn, _ROSBAGS_QUERY)
    if not any('SCAN messages USING INDEX timestamp_idx' in p for p in plan):
        return None
    if any('TEMP B-TREE' in p for p in plan):
        return None
    for query, args in ((_COUNT_RANGE, (0, 1)), (_COUNT_FROM, (0,))):
        if not any('COVERING INDEX timestamp_idx' in p for p in _plan(conn, query, args)):
            return None
    roots = dict(
        conn.execute("SELECT name, rootpage FROM sqlite_master WHERE type='table' AND name='messages'")
    )
    if set(roots) != {'messages'}:
        return None
    pf = PageFile(path)
    try:
        leaves = _table_leaves(pf, int(roots['messages']))
    except BaseException:
        pf.close()
        raise
    return MessagePages(pf, leaves, conn)


__all__ = ['GROUP_PAGES', 'Cells', 'MessagePages', 'PageError', 'PageFile', 'open_pages', 'varints']
