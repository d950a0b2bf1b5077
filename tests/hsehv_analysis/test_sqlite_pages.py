"""sqlite3 bags read from their pages: exactly rosbags' rows, in rosbags' order, or rosbags' query.

Every test compares the rows the page reader hands out with the rows of rosbags' own query on the
same file (SQLite itself); the analysis-level comparisons (bulk against rosbags' per-message
iterator) are in test_bulkread, whose sqlite3 cases now go through the pages too.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import apsw
import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer

from hsehv_analysis.errors import RecordingError
from hsehv_analysis.recordings import bulkread, sqlite_pages
from hsehv_analysis.recordings.sqlite_pages import PageError, open_pages, varints
from hsehv_analysis.recordings.typestore import FLOAT64, IMU, typestore

from .test_bulkread import REALDATA, _imu_rows, _write, both

QUERY = (
    'SELECT topics.id,messages.timestamp,messages.data FROM messages JOIN topics ON '
    'messages.topic_id=topics.id ORDER BY timestamp'
)


def _connect(db: Path) -> Any:
    """A connection as rosbags opens its sqlite3 files."""
    return apsw.Connection(f'file:{db}?immutable=1', flags=apsw.SQLITE_OPEN_READONLY | apsw.SQLITE_OPEN_URI)


def _rows_from_pages(db: Path, pages: int | None = None) -> tuple[list[tuple[int, int, bytes]], Any]:
    conn = _connect(db)
    mp = open_pages(db, conn)
    assert mp is not None, f'{db}: not read from its pages'
    rows = []
    for c in mp.groups(pages=pages):
        starts, sizes = c.start.tolist(), c.size.tolist()
        rows += [
            (t, s, c.buf[a : a + n].tobytes())
            for t, s, a, n in zip(c.topic.tolist(), c.timestamp.tolist(), starts, sizes)
        ]
    return rows, mp


def _rows_from_sqlite(db: Path) -> list[tuple[int, int, bytes]]:
    return [(int(t), int(s), bytes(d)) for t, s, d in _connect(db).execute(QUERY)]


def _db3(bag: Path) -> Path:
    return next(bag.glob('*.db3'))


def corpus_db3() -> list[Path]:
    return sorted(REALDATA.rglob('*.db3')) if REALDATA.is_dir() else []


@pytest.mark.skipif(not corpus_db3(), reason='real recordings absent')
@pytest.mark.parametrize('db', corpus_db3(), ids=lambda p: p.parent.name)
def test_every_corpus_sqlite3_file_gives_rosbags_rows(db: Path) -> None:
    """Including the C++-recorded bag (rosbag2's own writer; rows of 8 KB that overflow their pages)."""
    rows, mp = _rows_from_pages(db, pages=3)
    assert rows == _rows_from_sqlite(db)
    assert mp.resume is None


def test_integers_of_every_width_and_rows_over_many_pages(tmp_path: Path) -> None:
    """Timestamps of every serial type (0, 1 and 1-8 byte integers, negative ones), topic ids 1 and
    above, empty and tiny messages and messages of several overflow pages."""
    ts = typestore()
    w = Writer(tmp_path / 'widths', version=9, storage_plugin=StoragePlugin.SQLITE3)
    rng = np.random.default_rng(1)
    stamps = sorted(
        {0, 1, 2, 127, 128, 255, 256, 2**15, 2**23 + 5, 2**31 + 1, 2**47 + 3, 2**62, -5, -(2**40)}
    )
    stamps += [2**62 + k for k in range(1, 400)]
    with w:
        conns = [w.add_connection(f'/t{k}', FLOAT64, typestore=ts) for k in range(3)]
        for k, stamp in enumerate(stamps):
            size = [0, 3, 300, 5000, 70000][k % 5]
            w.write(conns[k % 3], stamp, rng.integers(0, 256, size=size, dtype=np.uint8).tobytes())
    db = _db3(tmp_path / 'widths')
    rows, _ = _rows_from_pages(db, pages=2)
    assert rows == _rows_from_sqlite(db)
    assert len(rows) == len(stamps)


def test_rows_out_of_time_order_hand_over_to_the_query(tmp_path: Path) -> None:
    """A file whose log times go back mid-way (a recorder's queue written out of order): the pages are
    read up to the first group that is not the query's next rows, the query from there on."""
    rows = _imu_rows(sound_every=40)
    late = rows[9000:9100]  # written 2000 rows late
    rows = rows[:9000] + rows[9100:11100] + late + rows[11100:]
    bag = _write(tmp_path / 'late', 'sqlite3', rows, sound=True)
    db = _db3(bag)
    got, mp = _rows_from_pages(db, pages=16)
    want = _rows_from_sqlite(db)
    assert mp.resume is not None  # the pages stopped
    assert got == want[: len(got)] and 0 < len(got) < len(want)
    # the whole read, pages then query, is rosbags' read
    blocks = _bulk_rows(bag)
    assert blocks == [(log, raw) for t, log, raw in want if t == 1]


def _bulk_rows(bag: Path) -> list[tuple[int, bytes]]:
    reader = bulkread.BagReader(bag)
    with reader:
        acc = [c for c in reader.connections if c.msgtype == IMU]
        snd = [c for c in reader.connections if c.msgtype == FLOAT64]
        blocks = bulkread.bulk_blocks(reader, acc, snd, store=typestore())
        assert blocks is not None
        out = []
        for b in blocks:
            out += list(zip(b.log.tolist(), b.raws()))
    return out


@pytest.mark.parametrize('pages', [1, 7, 2048])
def test_equal_timestamps_across_groups_stay_in_rowid_order(tmp_path: Path, pages: int) -> None:
    """Ties: the index lists equal timestamps by rowid, and so do the pages, across group edges."""
    ts = typestore()
    w = Writer(tmp_path / 'ties', version=9, storage_plugin=StoragePlugin.SQLITE3)
    with w:
        a = w.add_connection('/a', FLOAT64, typestore=ts)
        b = w.add_connection('/b', FLOAT64, typestore=ts)
        for k in range(3000):
            w.write(a if k % 3 else b, 10**9 + (k // 500) * 1000, bytes([k % 256]) * 200)
    db = _db3(tmp_path / 'ties')
    rows, mp = _rows_from_pages(db, pages=pages)
    assert rows == _rows_from_sqlite(db) and mp.resume is None


def test_a_row_late_by_one_group_is_not_handed_out_early(tmp_path: Path) -> None:
    """One row whose timestamp is below the group before it: that group is the last from the pages."""
    ts = typestore()
    w = Writer(tmp_path / 'one', version=9, storage_plugin=StoragePlugin.SQLITE3)
    with w:
        a = w.add_connection('/a', FLOAT64, typestore=ts)
        for k in range(4000):
            w.write(a, 3_000_000 if k == 3500 else 10**9 + k, bytes([k % 256]) * 300)
    db = _db3(tmp_path / 'one')
    got, mp = _rows_from_pages(db, pages=4)
    want = _rows_from_sqlite(db)
    assert mp.resume is not None and got == want[: len(got)]
    assert want[0][1] == 3_000_000 and got == []  # the late row comes first in time: no group is


def test_a_corrupt_page_is_a_clear_error_not_a_wrong_number(tmp_path: Path) -> None:
    bag = _write(tmp_path / 'bad', 'sqlite3', _imu_rows())
    db = _db3(bag)
    conn = _connect(db)
    mp = open_pages(db, conn)
    assert mp is not None
    page = int(mp.leaves[len(mp.leaves) // 2])
    mp.close()
    with db.open('r+b') as f:  # the serial type of one row's timestamp becomes 7 (a float)
        ps = 4096
        f.seek((page - 1) * ps)
        raw = bytearray(f.read(ps))
        cell = int.from_bytes(raw[8:10], 'big')
        # payload size (2 bytes), rowid (2-3 bytes), header size, NULL id, topic type, timestamp type
        k = cell + 2
        while raw[k] & 0x80:
            k += 1
        raw[k + 4] = 7
        f.seek((page - 1) * ps)
        f.write(raw)
    with pytest.raises(PageError, match='not .NULL, integer, integer, blob.'):
        _rows_from_pages(db)
    from hsehv_analysis.recordings.bagreader import BagSource

    with pytest.raises(RecordingError, match='bag is corrupt or truncated .PageError') as err:
        list(BagSource(bag).chunks())
    assert '\n' not in str(err.value)


def test_files_not_like_rosbag2s_are_read_by_the_query(tmp_path: Path) -> None:
    bag = _write(tmp_path / 'plain', 'sqlite3', _imu_rows(trips=1))
    db = _db3(bag)
    assert open_pages(db, _connect(db)) is not None
    writable = apsw.Connection(str(db))
    writable.execute('DROP INDEX timestamp_idx')
    writable.close()
    assert open_pages(db, _connect(db)) is None


def test_analysis_from_pages_equals_rosbags_per_message(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    """End to end, pages in groups of 16 (many group edges), against rosbags' per-message iterator:
    one file in order, one whose rows go back in time."""
    monkeypatch.setattr(sqlite_pages, 'GROUP_PAGES', 16)
    rows = _imu_rows(sound_every=50)
    ordered = _write(tmp_path / 'ordered', 'sqlite3', rows, sound=True)
    late = _write(
        tmp_path / 'late',
        'sqlite3',
        rows[:5000] + rows[5300:8000] + rows[5000:5300] + rows[8000:],
        sound=True,
    )
    for bag in (ordered, late):
        slow, fast, taken = both(monkeypatch, bag)
        assert taken and fast == slow
        assert json.loads(fast)[0]['streams'][0]['runs']


def test_varints_of_every_length() -> None:
    values = [
        0,
        1,
        127,
        128,
        16383,
        16384,
        2**21 - 1,
        2**21,
        2**28,
        2**35,
        2**42,
        2**49,
        2**56 - 1,
        2**56,
        2**63 - 1,
    ]
    out = bytearray()
    for v in values:
        if v >= 2**56:  # nine bytes: eight of 7 bits, the last of 8
            hi = v >> 8
            groups = [(hi >> (7 * k)) & 0x7F for k in range(7, -1, -1)]
            out += bytes(g | 0x80 for g in groups) + bytes([v & 0xFF])
            continue
        groups = [v & 0x7F]
        v >>= 7
        while v:
            groups.append((v & 0x7F) | 0x80)
            v >>= 7
        out += bytes(reversed(groups))
    buf = np.frombuffer(bytes(out) + bytes(16), dtype=np.uint8)
    pos, at = [], 0
    for v in values:
        pos.append(at)
        at += 9 if v >= 2**56 else max(1, (v.bit_length() + 6) // 7)
    got, lengths = varints(buf, np.asarray(pos, dtype=np.int64))
    assert [int(x) & (2**64 - 1) for x in got] == values
    assert lengths.tolist() == [9 if v >= 2**56 else max(1, (v.bit_length() + 6) // 7) for v in values]


def test_rows_of_one_layout_are_read_at_fixed_offsets_not_parsed_one_by_one(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    """The fast case stays the fast case: an Imu file's rows are read at the fixed offsets of their
    layout, through one view of the group's full pages; only rows of another layout are parsed on
    their own: the sound messages, and the first 127 rows (a rowid below 128 is a one-byte varint, the
    rest of the first group's are two bytes)."""
    from hsehv_analysis.recordings.cdr import Fields

    parsed: list[int] = []
    real, real_grid = sqlite_pages._parse, Fields._from_grid
    viewed: list[int] = []

    def spy(pf: Any, buf: Any, cell: Any, end: Any) -> Any:
        parsed.append(int(cell.size))
        return real(pf, buf, cell, end)

    def grid_spy(self: Any, *args: Any) -> Any:
        found = real_grid(self, *args)
        viewed.append(0 if found is None else found.size)
        return found

    monkeypatch.setattr(sqlite_pages, '_parse', spy)
    monkeypatch.setattr(Fields, '_from_grid', grid_spy)
    plain = _write(tmp_path / 'plain', 'sqlite3', _imu_rows())
    rows, _ = _rows_from_pages(_db3(plain))
    assert rows == _rows_from_sqlite(_db3(plain)) and sum(parsed) == 127
    parsed.clear()
    rows, _ = _rows_from_pages(_db3(plain), pages=16)  # groups of full pages only, but the ends
    assert rows == _rows_from_sqlite(_db3(plain)) and sum(parsed) == 127
    assert viewed and max(viewed) > 0, 'the rows of full pages were not read through the page view'
    parsed.clear()
    mixed = _write(tmp_path / 'mixed', 'sqlite3', _imu_rows(sound_every=50), sound=True)
    rows, _ = _rows_from_pages(_db3(mixed))
    assert rows == _rows_from_sqlite(_db3(mixed))
    sound = sum(1 for t, _, _ in rows if t == 2)
    assert sound > 0 and sound <= sum(parsed) <= sound + 127


def test_a_cell_pointer_outside_its_page_is_a_clear_error(tmp_path: Path) -> None:
    bag = _write(tmp_path / 'ptr', 'sqlite3', _imu_rows(trips=1))
    db = _db3(bag)
    mp = open_pages(db, _connect(db))
    assert mp is not None
    page = int(mp.leaves[3])
    mp.close()
    with db.open('r+b') as f:
        f.seek((page - 1) * 4096 + 8)  # the first cell pointer
        f.write((5000).to_bytes(2, 'big'))
    with pytest.raises(PageError, match='a cell pointer outside its page'):
        _rows_from_pages(db)


@pytest.mark.parametrize(
    'order', [[0, 1, 2, 3], [3, 1, 2, 0], [2, 0, 3, 1]], ids=['ascending', 'down', 'mixed']
)
def test_cell_pointers_of_pages_read_in_any_page_order(order: list[int]) -> None:
    """A B-tree's leaves in key order need not lie in page order (pages split and are reused): the
    cell pointers of equal pages are read right whatever the order of the pages in the buffer."""
    ps, width, count = 4096, 8, 11
    rng = np.random.default_rng(len(order) + order[0])
    buf = np.zeros(4 * ps + 16, dtype=np.uint8)
    want = {}
    for page in range(4):
        head = page * ps
        buf[head] = 13
        buf[head + 3 : head + 5] = np.frombuffer(count.to_bytes(2, 'big'), dtype=np.uint8)
        ptr = np.sort(rng.choice(np.arange(width + 2 * count, ps - 8), count, replace=False))[::-1]
        buf[head + width : head + width + 2 * count] = np.frombuffer(
            ptr.astype('>u2').tobytes(), dtype=np.uint8
        )
        want[page] = head + ptr
    heads = np.array(order, dtype=np.int64) * ps
    page, cell = sqlite_pages._cell_offsets(buf, heads, heads, width, ps)
    assert page.tolist() == np.repeat(np.arange(4), count).tolist()
    assert cell.tolist() == np.concatenate([want[p] for p in order]).tolist()
