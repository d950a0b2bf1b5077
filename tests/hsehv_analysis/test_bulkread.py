"""The bulk bag path (hsehv_analysis.recordings.bulkread) gives exactly what the per-message path gives.

Every number, warning and loss count of the whole analysis, on every rosbag2 bag of the corpus and on
synthetic bags that break the fixed layout mid-file (a frame_id that changes length, garbage messages,
a big-endian message, a poison stamp, a gap, zero stamps, undecodable sound messages, CarState blocks
of changing size), MCAP and sqlite3, in batches that straddle MCAP chunks.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer

from hsehv_analysis.errors import AnalysisError
from hsehv_analysis.iso.analysis import iter_runs
from hsehv_analysis.iso.report import run_to_dict
from hsehv_analysis.recordings import bagreader, bulkread
from hsehv_analysis.recordings.bagreader import BagSource
from hsehv_analysis.recordings.bagwriter import write_bag
from hsehv_analysis.recordings.files import analyse_path
from hsehv_analysis.recordings.synthetic import trip
from hsehv_analysis.recordings.typestore import (
    ACCEL,
    CARSTATE,
    FLOAT64,
    IMU,
    carstate_block,
    make_message,
    typestore,
)

REPO = Path(__file__).resolve().parents[2]
REALDATA = (REPO / '..' / 'shared' / 'data' / 'realdata').resolve()
STORAGES = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}


def corpus_bags() -> list[Path]:
    """Every rosbag2 bag of the corpus: folders with metadata.yaml, and loose .mcap / .db3 files."""
    if not REALDATA.is_dir():
        return []
    out = {p.parent for p in REALDATA.rglob('metadata.yaml')}
    out |= {p for p in REALDATA.rglob('*') if p.suffix in ('.mcap', '.db3') and p.parent not in out}
    return sorted(out)


def everything(path: Path, chunk: int = 8192, **kw: Any) -> str:
    """The whole analysis of a bag as the CLI gives it (JSON), and the reader's own counts, as one text."""
    try:
        doc: Any = analyse_path(path).to_dict()
    except AnalysisError as err:
        doc = f'{type(err).__name__}: {err}'
    src = BagSource(path, chunk=chunk, **kw)
    try:
        runs: Any = [run_to_dict(r) for r in iter_runs(src.chunks(), dropped=lambda: src.dropped)]
    except AnalysisError as err:
        runs = f'{type(err).__name__}: {err}'
    counts = [src.malformed, src.out_of_order, src.far, src.summary_warnings()]
    return json.dumps([doc, runs, counts], default=str)


def both(monkeypatch: pytest.MonkeyPatch, path: Path, **kw: Any) -> tuple[str, str, int]:
    """(per-message result, bulk result, how many times the bulk path was taken)."""
    taken = []
    real = bulkread.bulk_blocks

    def spy(*a: Any, **k: Any) -> Any:
        got = real(*a, **k)
        taken.append(got is not None)
        return got

    monkeypatch.setattr(bagreader, 'bulk_blocks', spy)
    monkeypatch.setattr(bulkread, 'ENABLED', False)
    slow = everything(path, **kw)
    monkeypatch.setattr(bulkread, 'ENABLED', True)
    taken.clear()
    fast = everything(path, **kw)
    return slow, fast, sum(taken)


@pytest.mark.slow
@pytest.mark.skipif(not corpus_bags(), reason='real recordings absent')
@pytest.mark.parametrize('path', corpus_bags(), ids=lambda p: p.name)
def test_every_corpus_bag_same_result_both_paths(monkeypatch: pytest.MonkeyPatch, path: Path) -> None:
    slow, fast, _ = both(monkeypatch, path)
    assert fast == slow


def _write(
    path: Path,
    storage: str,
    rows: list[tuple[str, int, bytes]],
    *,
    msgtype: str = IMU,
    sound: bool = False,
    compression: CompressionMode | None = None,
) -> Path:
    ts = typestore()
    w = Writer(path, version=9, storage_plugin=STORAGES[storage])
    if compression is not None:
        w.set_compression(compression, CompressionFormat.ZSTD)
    with w:
        conns = {'acc': w.add_connection('/car/imu', msgtype, typestore=ts)}
        if sound:
            conns['snd'] = w.add_connection('/car/sound', FLOAT64, typestore=ts)
        for kind, log, raw in rows:
            w.write(conns[kind], log, raw)
    return path


def _imu_rows(
    *,
    fs: float = 512.0,
    trips: int = 2,
    edit: Callable[[int, int, Any], tuple[int, bytes] | None] | None = None,
    msgtype: str = IMU,
    sound_every: int = 0,
) -> list[tuple[str, int, bytes]]:
    """A recording of ``trips`` trips as rows; ``edit(i, log, msg)`` may change one message's (stamp, raw)."""
    ts = typestore()
    rows: list[tuple[str, int, bytes]] = []
    t0 = 1000.0
    for k in range(trips):
        r = trip(fs=fs, seed=k, v=2.5 if k % 2 == 0 else -2.5, cruise=3.0, pre=1.0, post=1.0).recording
        for i in range(len(r)):
            n = len(rows)
            log = round((t0 + r.times[i]) * 1e9)
            msg = make_message(msgtype, log, r.x[i], r.y[i], r.z[i], 'car')
            raw = bytes(ts.serialize_cdr(msg, msgtype))
            if edit is not None:
                got = edit(n, log, (r.x[i], r.y[i], r.z[i]))
                if got is not None:
                    _, raw = got
            if sound_every and n % sound_every == 0:
                level = (
                    b'junk'
                    if (n // sound_every) % 17 == 5
                    else bytes(ts.serialize_cdr(ts.types[FLOAT64](data=50.0 + n % 7), FLOAT64))
                )
                rows.append(('snd', log, level))
            rows.append(('acc', log, raw))
        t0 += r.times[-1] + 5.0
    return rows


def _serialize(stamp: int, xyz: Any, frame: str, msgtype: str = IMU) -> bytes:
    ts = typestore()
    return bytes(ts.serialize_cdr(make_message(msgtype, stamp, *xyz, frame), msgtype))


def _frame_change(i: int, log: int, xyz: Any) -> tuple[int, bytes] | None:
    """From message 7000 on, a longer frame_id (another fixed layout), and back at 12000."""
    return (log, _serialize(log, xyz, 'car_front_left')) if 7000 <= i < 12000 else None


def _garbage(i: int, log: int, xyz: Any) -> tuple[int, bytes] | None:
    if i % 997 == 3:
        return log, b'\x00\x01\x00\x00garbage'
    if i == 5000:  # the right size, big-endian CDR: the deserialiser, not the fixed layout
        raw = bytearray(_serialize(log, xyz, 'car'))
        raw[1] = 0
        return log, bytes(raw)
    return None


def _poison(i: int, log: int, xyz: Any) -> tuple[int, bytes] | None:
    if i == 4000:
        return log, _serialize((2**31 - 1) * 10**9, xyz, 'car')
    if i in (4100, 4101):  # a repeated stamp
        return log, _serialize(log - 10**7, xyz, 'car')
    return None


def _zero(i: int, log: int, xyz: Any) -> tuple[int, bytes] | None:
    return (log, _serialize(0, xyz, 'car')) if i < 9000 else None  # header stamps never filled in


CASES = {'frame_change': _frame_change, 'garbage': _garbage, 'poison': _poison, 'zero_stamps': _zero}


@pytest.mark.slow
@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
@pytest.mark.parametrize('case', [*CASES, 'gap', 'sound', 'accel'])
def test_layout_breaks_mid_file_same_result_both_paths(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, storage: str, case: str
) -> None:
    if case == 'gap':  # 400 messages missing mid-ride
        rows = [r for i, r in enumerate(_imu_rows()) if not 6000 <= i < 6400]
        bag = _write(tmp_path / case, storage, rows)
    elif case == 'sound':  # a sound level every 50 samples, some undecodable
        bag = _write(tmp_path / case, storage, _imu_rows(sound_every=50), sound=True)
    elif case == 'accel':
        bag = _write(tmp_path / case, storage, _imu_rows(msgtype=ACCEL, edit=_frame_change), msgtype=ACCEL)
    else:
        bag = _write(tmp_path / case, storage, _imu_rows(edit=CASES[case]))
    kw = {'sound_topic': '/car/sound'} if case == 'sound' else {}
    for chunk in (8192, 1000):  # batches that end inside MCAP chunks and straddle them
        slow, fast, taken = both(monkeypatch, bag, chunk=chunk, **kw)
        assert taken == 2  # the CLI's reader and this test's: both in bulk
        assert fast == slow
    doc = json.loads(fast)
    assert doc[0]['streams'][0]['runs'], 'the bag holds runs'
    if case in ('garbage', 'poison', 'sound'):
        assert sum(doc[2][:3]) > 0, 'losses counted'


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_carstate_blocks_same_result_both_paths(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, storage: str
) -> None:
    ts = typestore()
    rows = []
    t0 = 0
    for k in range(2):
        r = trip(fs=512.0, seed=k, cruise=3.0, pre=1.0, post=1.0).recording
        ns = t0 + np.round(r.times * 1e9).astype(np.int64)
        start = 0
        while start < len(r):
            n = 64 if start < 3000 or start > 5000 else 37  # blocks of changing size
            blk = slice(start, start + n)
            frame = 'car' if start < 4000 else 'car_long_frame'
            msg = carstate_block(int(ns[start]), r.y[blk], r.z[blk], 1 / 512, frame, store=ts)
            raw = bytes(ts.serialize_cdr(msg, CARSTATE))
            if start == 64 * 20:  # arrays of unequal length whose sizes add up: not the fixed layout
                msg.trip_time = np.zeros(msg.trip_time.size + 1)
                msg.y_ddot = np.zeros(msg.y_ddot.size - 1)
                raw = bytes(ts.serialize_cdr(msg, CARSTATE))
            rows.append(('acc', int(ns[start]), raw if start != 64 * 40 else b'junk'))
            start += n
        t0 = int(ns[-1]) + 5 * 10**9
    bag = _write(tmp_path / 'cs', storage, rows, msgtype=CARSTATE)
    for chunk in (8192, 30):
        slow, fast, taken = both(monkeypatch, bag, chunk=chunk)
        assert taken == 2
        assert fast == slow
    assert json.loads(fast)[2][0] >= 1  # the junk block is counted


@pytest.mark.slow
def test_overlapping_mcap_chunks_fall_back_to_the_per_message_path(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    """Chunks whose time ranges overlap interleave in rosbags' heap merge: read message by message."""
    rows = _imu_rows()
    assert len(rows) > 12000
    rows = rows[:4000] + rows[8000:] + rows[4000:8000]  # written out of time order, in later chunks
    bag = _write(tmp_path / 'ooo', 'mcap', rows)
    slow, fast, taken = both(monkeypatch, bag)
    assert taken == 0
    assert fast == slow


@pytest.mark.slow
@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_written_by_hsehv_with_sound_same_result(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, storage: str
) -> None:
    tr = trip(fs=512.0, sound=True, t_start=1000.0)
    write_bag(tmp_path / 'b', tr.recording, storage=storage, sound_topic='/car/sound')
    slow, fast, taken = both(monkeypatch, tmp_path / 'b', sound_topic='/car/sound')
    assert taken == 2 and fast == slow


@pytest.mark.slow
@pytest.mark.parametrize('mode', [CompressionMode.STORAGE, CompressionMode.MESSAGE, CompressionMode.FILE])
def test_zstd_compressed_bags_same_result(monkeypatch: pytest.MonkeyPatch, tmp_path: Path, mode: Any) -> None:
    """zstd chunks (MCAP storage compression) are read in bulk; per-message compression goes message by
    message; a compressed file is read in bulk from rosbags' decompressed copy."""
    bag = _write(tmp_path / 'z', 'mcap', _imu_rows(edit=_garbage), compression=mode)
    slow, fast, taken = both(monkeypatch, bag)
    assert taken == (0 if mode == CompressionMode.MESSAGE else 2)
    assert fast == slow


def _vm_steps_to_open(path: Path) -> int:
    """SQLite virtual-machine steps (in thousands) that opening the bag with open_bag takes."""
    import apsw

    steps = [0]

    def hook(conn: Any) -> None:
        def tick() -> bool:
            steps[0] += 1
            return False  # go on

        conn.set_progress_handler(tick, 1000)

    apsw.connection_hooks.append(hook)
    try:
        bagreader.open_bag(path).reader.close()
    finally:
        apsw.connection_hooks.remove(hook)
    return steps[0]


def test_opening_an_sqlite3_bag_does_not_read_its_messages(tmp_path: Path) -> None:
    """rosbags' sqlite3 open counts every topic's messages (a scan of the whole table: 2 s of an hour's
    bag, more than its raw iteration); in a bag folder the counts are metadata.yaml's, so opening costs
    the same for 200 messages as for 40,000, and the counts are still right."""
    rows = _imu_rows(trips=1)
    small = _write(tmp_path / 'small', 'sqlite3', rows[:200])
    big = _write(tmp_path / 'big', 'sqlite3', rows * 7)
    assert len(rows) * 7 >= 40000
    steps_small, steps_big = _vm_steps_to_open(small), _vm_steps_to_open(big)
    assert steps_big <= steps_small + 5, (steps_small, steps_big)
    bag = bagreader.open_bag(big)
    try:
        assert [c.msgcount for c in bag.reader.connections] == [len(rows) * 7]
    finally:
        bag.reader.close()
    # the same connections as rosbags' own open gives (a sound topic too), but for the storage's count
    both_kinds = _write(tmp_path / 'sound', 'sqlite3', _imu_rows(trips=1, sound_every=50), sound=True)
    from rosbags.rosbag2 import Reader

    def conns(reader: Any) -> list[Any]:
        with reader:
            top = [c._replace(owner=None) for c in reader.connections]
            inner = [c._replace(owner=None, msgcount=0) for c in reader.storage.storages[0].connections]
            return [top, inner]

    assert conns(bulkread.BagReader(both_kinds)) == conns(Reader(both_kinds))
    assert len(conns(Reader(both_kinds))[1]) == 2


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_two_acceleration_topics_interleaved_same_result(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, storage: str
) -> None:
    """Two Imu topics written message by message in turn, a sound topic among them: each topic's stream
    alone, in bulk and message by message."""
    ts = typestore()
    rows = _imu_rows(edit=_frame_change, sound_every=70)
    w = Writer(tmp_path / 'two', version=9, storage_plugin=STORAGES[storage])
    with w:
        conns = {
            'acc': w.add_connection('/car/imu', IMU, typestore=ts),
            'acc2': w.add_connection('/car/imu2', IMU, typestore=ts),
            'snd': w.add_connection('/car/sound', FLOAT64, typestore=ts),
        }
        for kind, log, raw in rows:
            w.write(conns[kind], log, raw)
            if kind == 'acc':  # the second sensor: the same motion, half as strong, 1 us later
                msg = ts.deserialize_cdr(raw, IMU)
                a = msg.linear_acceleration
                a.x, a.y, a.z = a.x / 2, a.y / 2, a.z / 2
                w.write(conns['acc2'], log + 1000, bytes(ts.serialize_cdr(msg, IMU)))
    for kw in ({'topic': '/car/imu'}, {'topic': '/car/imu2', 'sound_topic': '/car/sound'}, {}):
        slow, fast, taken = both(monkeypatch, tmp_path / 'two', **kw)
        assert taken == 3 and fast == slow  # the CLI's reader of each stream and this test's
    doc = json.loads(fast)
    assert len(doc[0]['streams']) == 2 and all(s['runs'] for s in doc[0]['streams'])
