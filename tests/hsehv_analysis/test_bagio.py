"""Bags: reading (rosbag2, ROS 1, real bags, crashed bags), writing, repair, and the four-way round trip."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import Writer
from rosbags.typesys import Stores, get_typestore

from hsehv_analysis.errors import RecordingError, TopicNotFoundError, UnsupportedFormatError
from hsehv_analysis.iso.analysis import RunResult, analyse, iter_runs
from hsehv_analysis.recordings.bagreader import BagSource
from hsehv_analysis.recordings.bagwriter import BagWriter, OutputPathError, write_bag
from hsehv_analysis.recordings.csvfile import read_csv, write_csv
from hsehv_analysis.recordings.eva import read_evimp1, write_evimp1
from hsehv_analysis.recordings.recording import parse_axes
from hsehv_analysis.recordings.synthetic import trip
from hsehv_analysis.recordings.typestore import ACCEL, CARSTATE, IMU, make_message, typestore
from hsehv_analysis.repair import REPAIR_COMMAND, repair

REPO = Path(__file__).resolve().parents[2]
LIB_PATH = f'{REPO / "src" / "hsehv_core"}:{REPO / "src" / "hsehv_analysis"}'
"""PYTHONPATH of a library-only process: hsehv_analysis and what it needs."""
REALDATA = (REPO / '..' / 'shared' / 'data' / 'realdata').resolve()


def metrics(run: RunResult) -> np.ndarray:
    v = [run.vibration[a].pp.max_pkpk for a in 'xyz'] + [run.vibration[a].pp.a95 for a in 'xyz']
    m = run.motion
    return np.array([*v, m.v_max, m.a_max, m.d_max, m.jerk_max, m.distance, *run.boundaries.times])


def bag_runs(path: Path, **kw: str) -> list[RunResult]:
    src = BagSource(path, **kw)
    return list(iter_runs(src.chunks()))


@pytest.mark.slow
def test_round_trip_mcap_sqlite3_evimp1_csv(tmp_path: Path) -> None:
    tr = trip(fs=512.0, sound=True, t_start=1000.0)
    ref = metrics(analyse(tr.recording)[0])
    write_bag(tmp_path / 'mcap', tr.recording, storage='mcap', sound_topic='/car/sound')
    write_bag(tmp_path / 'sqlite', tr.recording, storage='sqlite3', sound_topic='/car/sound')
    write_evimp1(tmp_path / 'trip.txt', tr.recording)
    write_csv(tmp_path / 'trip.csv', tr.recording)
    results = {
        'mcap': bag_runs(tmp_path / 'mcap', sound_topic='/car/sound'),
        'sqlite3': bag_runs(tmp_path / 'sqlite', sound_topic='/car/sound'),
        'mcap file': bag_runs(next((tmp_path / 'mcap').glob('*.mcap'))),
        'evimp1': analyse(read_evimp1(tmp_path / 'trip.txt')),
        'csv': analyse(read_csv(tmp_path / 'trip.csv')),
    }
    for name, runs in results.items():
        assert len(runs) == 1, name
        got = metrics(runs[0])
        # EVIMP1 stores mg with 6 significant digits: allow 1e-4 relative.
        assert got == pytest.approx(ref, rel=1e-4, abs=1e-6), name
    assert results['mcap'][0].sound is not None
    assert results['mcap'][0].sound.lpa_max == pytest.approx(analyse(tr.recording)[0].sound.lpa_max, abs=1e-9)


@pytest.mark.parametrize('msgtype', [IMU, ACCEL, CARSTATE])
def test_message_types(tmp_path: Path, msgtype: str) -> None:
    tr = trip(fs=256.0, x_amp=0.0)
    write_bag(tmp_path / 'b', tr.recording, msgtype=msgtype, topic='/acc')
    runs = bag_runs(tmp_path / 'b', topic='acc')
    assert len(runs) == 1
    assert runs[0].motion.v_max == pytest.approx(tr.v_max, rel=0.01)


def test_axis_mapping_and_gravity(tmp_path: Path) -> None:
    tr = trip(fs=256.0)
    rec = tr.recording
    from hsehv_analysis.recordings.recording import Recording

    # Sensor mounted with its x along ISO Y, its y along -ISO X, z up with gravity.
    mounted = Recording(rec.times, -rec.y, rec.x, rec.z + 9.80665, source='m', sample_rate=256.0)
    write_bag(tmp_path / 'b', mounted)
    runs = bag_runs(tmp_path / 'b', axes='y,-x,z')
    ref = analyse(rec)[0]
    assert runs[0].vibration['y'].pp.max_pkpk == pytest.approx(ref.vibration['y'].pp.max_pkpk, rel=1e-6)
    assert runs[0].motion.v_max == pytest.approx(ref.motion.v_max, rel=1e-3)
    assert parse_axes('-y,x,z') == [(1, -1.0), (0, 1.0), (2, 1.0)]
    with pytest.raises(RecordingError):
        parse_axes('x,x,z')


def test_several_runs_streamed_in_small_chunks(tmp_path: Path) -> None:
    trips = [
        trip(fs=256.0, v=v, cruise=c, seed=i, t_start=0.0)
        for i, (v, c) in enumerate([(2.5, 4.0), (-3.0, 6.0), (1.5, 2.0)])
    ]
    t0 = 0.0
    parts = []
    for tr in trips:
        r = tr.recording
        parts.append((r.times - r.times[0] + t0, r.x, r.y, r.z))
        t0 = parts[-1][0][-1] + 1 / 256.0
    from hsehv_analysis.recordings.recording import Recording

    rec = Recording(
        *[np.concatenate([p[k] for p in parts]) for k in range(4)], source='three', sample_rate=256.0
    )
    write_bag(tmp_path / 'b', rec)
    src = BagSource(tmp_path / 'b', chunk=300)
    runs = list(iter_runs(src.chunks()))
    assert [round(r.motion.v_max, 2) for r in runs] == [2.5, 3.0, 1.5]
    assert [r.motion.direction for r in runs] == [1, -1, 1]
    whole = analyse(rec)
    assert len(whole) == 3
    for a, b in zip(runs, whole, strict=True):
        assert np.allclose(metrics(a), metrics(b), rtol=1e-3, atol=1e-6)  # segment ends depend on chunking


def test_wrong_topic_and_malformed_messages(tmp_path: Path) -> None:
    tr = trip(fs=256.0)
    write_bag(tmp_path / 'b', tr.recording)
    with pytest.raises(TopicNotFoundError):
        bag_runs(tmp_path / 'b', topic='/nope')
    # A bag with a few garbage messages among good ones: they are counted, the run survives.
    ts = get_typestore(Stores.ROS2_JAZZY)
    good = BagSource(tmp_path / 'b')
    from rosbags.rosbag2 import Reader

    with Reader(tmp_path / 'b') as reader, Writer(tmp_path / 'c', version=9) as writer:
        conn = writer.add_connection('/car/imu', IMU, typestore=ts)
        for i, (_, t, raw) in enumerate(reader.messages()):
            writer.write(conn, t, b'\x00\x01\x00\x00garbage' if i % 1000 == 7 else raw)
    src = BagSource(tmp_path / 'c')
    runs = list(iter_runs(src.chunks()))
    assert src.malformed == len(range(7, len(tr.recording), 1000))
    assert len(runs) == 1
    assert runs[0].motion.v_max == pytest.approx(tr.v_max, rel=0.01)
    del good


# ---------------------------------------------------------------------------------------------------
# Writer conventions, bag-carried definitions, ROS 1


def test_writer_marks_imu_orientation_unknown(tmp_path: Path) -> None:
    from rosbags.highlevel import AnyReader

    write_bag(tmp_path / 'b', trip(fs=64.0, cruise=1.0).recording)
    with AnyReader([tmp_path / 'b']) as reader:
        msgs = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages()]
    assert msgs and all(m.orientation_covariance[0] == -1.0 for m in msgs)  # sensor_msgs: no orientation


OLD_CARSTATE = """std_msgs/Header header
uint32 trip
uint64 first_sequence
float64 dt
float64 floor_point_offset
float64[] trip_time
float64[] y
float64[] theta
float64[] y_dot
float64[] theta_dot
float64[] y_ddot
float64[] theta_ddot
float64[] floor_acceleration
float64[] car_speed
float64[] car_acceleration
bool trip_end
"""


def test_carstate_bag_of_an_older_definition_is_decoded_with_its_own(tmp_path: Path) -> None:
    # A CarState bag recorded before trip_id and trip_samples were added: its layout differs from the
    # installed definition, so only the definition stored in the bag decodes it.
    from rosbags.typesys import get_types_from_msg

    old = get_typestore(Stores.ROS2_JAZZY)
    old.register(get_types_from_msg(OLD_CARSTATE, CARSTATE))
    tr = trip(fs=256.0, x_amp=0.0)
    rec = tr.recording
    ns = np.round(rec.times * 1e9).astype(np.int64)
    with Writer(tmp_path / 'old', version=9) as writer:
        conn = writer.add_connection('/car/state', CARSTATE, typestore=old)
        T = old.types
        for start in range(0, len(rec), 10):
            s = slice(start, start + 10)
            n = len(rec.y[s])
            zero = np.zeros(n)
            stamp = T['builtin_interfaces/msg/Time'](
                sec=int(ns[start] // 10**9), nanosec=int(ns[start] % 10**9)
            )
            msg = T[CARSTATE](
                header=T['std_msgs/msg/Header'](stamp=stamp, frame_id='car'),
                trip=0,
                first_sequence=start,
                dt=1 / 256.0,
                floor_point_offset=0.0,
                trip_time=zero,
                y=zero,
                theta=zero,
                y_dot=zero,
                theta_dot=zero,
                y_ddot=zero,
                theta_ddot=zero,
                floor_acceleration=rec.y[s].copy(),
                car_speed=zero,
                car_acceleration=rec.z[s].copy(),
                trip_end=False,
            )
            writer.write(conn, int(ns[start]), bytes(old.serialize_cdr(msg, CARSTATE)))
    src = BagSource(tmp_path / 'old')
    runs = list(iter_runs(src.chunks()))
    assert src.malformed == 0
    assert len(runs) == 1
    assert runs[0].motion.v_max == pytest.approx(tr.v_max, rel=0.01)


ROS1_BAGS = sorted((REALDATA / 'bags' / 'ros1').glob('*.bag'))


@pytest.mark.slow
@pytest.mark.skipif(not ROS1_BAGS, reason='real ROS 1 bags absent')
@pytest.mark.parametrize('path', ROS1_BAGS, ids=lambda p: p.name)
def test_ros1_imu_bag_fast_path_equals_rosbags_deserialiser(path: Path) -> None:
    from rosbags.highlevel import AnyReader

    src = BagSource(path)
    recs = list(src.chunks())
    assert src.msgtype == IMU
    got = np.concatenate([np.column_stack([r.times, r.x, r.y, r.z]) for r in recs])
    with AnyReader([path]) as reader:
        conns = [c for c in reader.connections if c.msgtype == IMU]
        conns = [c for c in conns if c.topic == conns[0].topic]
        ns, xyz = [], []
        for c, _, raw in reader.messages(connections=conns):
            m = reader.deserialize(raw, c.msgtype)
            a = m.linear_acceleration
            ns.append(m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec)
            xyz.append((a.x, a.y, a.z))
    ns_arr = np.array(ns, dtype=np.int64)
    prev = np.concatenate([[ns_arr[0] - 1], np.maximum.accumulate(ns_arr)[:-1]])
    keep = ns_arr > prev  # the reader drops stamps that go back, and counts them
    assert src.malformed == 0
    assert src.out_of_order == int((~keep).sum())
    ref = np.column_stack([ns_arr[keep].astype(np.float64) * 1e-9, np.array(xyz)[keep]])
    np.testing.assert_array_equal(got, ref)


def _all_real_bags() -> list[Path]:
    root = REALDATA / 'bags'
    if not root.is_dir():
        return []
    out = sorted(root.glob('ros1/*.bag'))
    for group in sorted(p for p in root.iterdir() if p.is_dir() and p.name != 'ros1'):
        for entry in sorted(group.iterdir()):
            out.append(entry)
            if entry.is_dir() and not (entry / 'metadata.yaml').exists():
                out.extend(sorted(entry.glob('*.mcap')) + sorted(entry.glob('*.db3')))
    return out


@pytest.mark.skipif(not _all_real_bags(), reason='real bags absent')
@pytest.mark.parametrize('path', _all_real_bags(), ids=lambda p: f'{p.parent.name}/{p.name}')
def test_every_real_bag_gives_runs_or_one_line_reason(path: Path) -> None:
    from hsehv_analysis.errors import AnalysisError, NoRunError

    try:
        runs = list(iter_runs(BagSource(path).chunks()))
    except AnalysisError as err:
        text = str(err)
        assert '\n' not in text and str(path) in text, text
        if 'ros1' in str(path) or 'roomba' in str(
            path
        ):  # these hold Imu: readable, so only 'no run' may stop them
            assert isinstance(err, NoRunError), text
        return
    if 'ros1' in str(path) or 'roomba' in str(path):
        assert runs is not None  # a result (a robot, not a lift: no run is a valid result as well)


@pytest.mark.slow
@pytest.mark.skipif(not _all_real_bags(), reason='real bags absent')
def test_cli_on_every_real_bag_no_traceback() -> None:
    import subprocess
    import sys

    env = {'PYTHONPATH': LIB_PATH, 'PATH': '/usr/bin:/bin', 'MPLBACKEND': 'Agg'}
    for path in _all_real_bags():
        out = subprocess.run(
            [sys.executable, '-m', 'hsehv_analysis', str(path)],
            capture_output=True,
            text=True,
            env=env,
            timeout=300,
        )
        assert 'Traceback' not in out.stderr + out.stdout, (path, out.stderr)
        assert out.returncode in (0, 2), (path, out.returncode, out.stderr)
        if out.returncode == 2:
            assert len(out.stderr.strip().splitlines()) == 1, (path, out.stderr)
        if 'ros1' in str(path):
            assert 'unsupported format' not in out.stderr, out.stderr


# ---------------------------------------------------------------------------------------------------
# Bags left by a crash: read directly, then repaired


def _imu_raw(i: int) -> bytes:
    ts = typestore()
    return bytes(
        ts.serialize_cdr(make_message(IMU, 1_000_000_000 + i * 1_000_000, 0.0, float(i), 0.0, 'car'), IMU)
    )


def _crashed_mcap(tmp_path: Path, n: int = 3000, flush_every: int = 400) -> tuple[Path, int]:
    """An MCAP bag as a recorder leaves it when killed: flushed chunks, no footer; (folder, flushed)."""
    w = BagWriter(tmp_path / 'live', storage='mcap')
    conn = w.add_connection('/car/imu', IMU, store=typestore())
    for i in range(n):
        w.write(conn, 1_000_000_000 + i * 1_000_000, _imu_raw(i))
        if i % flush_every == flush_every - 1:
            w.flush()
    return tmp_path / 'live', w.flushed


def _values(src: BagSource) -> list[float]:
    return [float(v) for r in src.chunks() for v in r.y]


@pytest.mark.slow
def test_crashed_mcap_read_up_to_last_complete_message_then_repaired(tmp_path: Path) -> None:
    from rosbags.rosbag2 import Reader

    live, flushed = _crashed_mcap(tmp_path)
    data = next(live.glob('*.mcap')).read_bytes()
    with pytest.raises(Exception, match='magic'):  # what rosbags says of it
        Reader(next(live.glob('*.mcap'))).open()
    rng = np.random.default_rng(0)
    cuts = sorted({len(data), *(int(c) for c in rng.integers(len(data) // 2, len(data), 12))}, reverse=True)
    previous = -1
    for cut in cuts:
        bag = tmp_path / f'cut{cut}'
        bag.mkdir()
        (bag / 'cut.mcap').write_bytes(data[:cut])
        src = BagSource(bag)
        values = _values(src)
        # A prefix of what was written, up to the last complete message before the cut.
        assert values == [float(k) for k in range(len(values))]
        if cut == len(data):
            assert len(values) == flushed
        assert previous == -1 or len(values) <= previous
        previous = len(values)
        warning = ' '.join(src.summary_warnings())
        assert f'{REPAIR_COMMAND} {bag}' in warning
        result = repair(bag)
        assert result.messages == len(values)
        with Reader(bag) as reader:
            assert reader.message_count == len(values)
            assert [
                typestore().deserialize_cdr(raw, IMU).linear_acceleration.y for _, _, raw in reader.messages()
            ] == values
        assert repair(bag).actions == []  # repaired once is repaired
        again = BagSource(bag)
        assert _values(again) == values and again.summary_warnings() == []


@pytest.mark.slow
def test_crashed_sqlite3_with_write_ahead_log_read_then_repaired(tmp_path: Path) -> None:
    import subprocess
    import sys

    from rosbags.rosbag2 import Reader

    code = (
        'import os, signal, sys\n'
        'from hsehv_analysis.recordings.bagwriter import BagWriter\n'
        'from hsehv_analysis.recordings.typestore import IMU, make_message, typestore\n'
        'ts = typestore()\n'
        'w = BagWriter(sys.argv[1], storage="sqlite3")\n'
        'c = w.add_connection("/car/imu", IMU, store=ts)\n'
        'for i in range(5000):\n'
        '    m = make_message(IMU, i * 10**6, 0, i, 0, "car")\n'
        '    w.write(c, 10**9 + i * 10**6, bytes(ts.serialize_cdr(m, IMU)))\n'
        '    if i % 700 == 699:\n'
        '        w.flush()\n'
        'print(w.flushed, flush=True)\n'
        'os.kill(os.getpid(), signal.SIGKILL)\n'
    )
    bag = tmp_path / 'killed'
    out = subprocess.run(
        [sys.executable, '-c', code, str(bag)],
        capture_output=True,
        text=True,
        timeout=120,
        env={'PYTHONPATH': LIB_PATH, 'PATH': '/usr/bin:/bin'},
    )
    assert out.returncode == -9, out.stderr
    flushed = int(out.stdout)
    db = next(bag.glob('*.db3'))
    assert Path(f'{db}-wal').is_file() and not (bag / 'metadata.yaml').exists()
    with Reader(db) as reader:  # rosbags opens it immutable: the log is ignored, messages silently missing
        assert reader.message_count <= flushed
    src = BagSource(bag)
    assert _values(src) == [float(k) for k in range(flushed)]
    assert any(REPAIR_COMMAND in w for w in src.summary_warnings())
    assert repair(bag).messages == flushed
    assert not Path(f'{db}-wal').exists()
    with Reader(bag) as reader:
        assert reader.message_count == flushed
    assert _values(BagSource(bag)) == [float(k) for k in range(flushed)]


@pytest.mark.parametrize('case', ['missing', 'not_a_bag', 'two_files', 'garbage_mcap', 'text_db3'])
def test_repair_cli_refuses_what_it_cannot_repair_in_one_line(tmp_path: Path, case: str) -> None:
    import subprocess
    import sys

    path = tmp_path / case
    if case == 'not_a_bag':
        path.mkdir()
        (path / 'notes.txt').write_text('x')
    elif case == 'two_files':
        path.mkdir()
        write_bag(tmp_path / 'a', trip(fs=64.0, cruise=1.0).recording)
        (path / 'one.mcap').write_bytes(next((tmp_path / 'a').glob('*.mcap')).read_bytes())
        (path / 'two.mcap').write_bytes(next((tmp_path / 'a').glob('*.mcap')).read_bytes())
    elif case == 'garbage_mcap':
        path = tmp_path / 'garbage.mcap'
        path.write_bytes(b'\x89MCAP0\r\n' + bytes(range(256)) * 8)
    elif case == 'text_db3':
        path = tmp_path / 'text.db3'
        path.write_text('not a database' * 100)
    out = subprocess.run(
        [sys.executable, '-m', 'hsehv_analysis.repair', str(path)],
        capture_output=True,
        text=True,
        timeout=60,
        env={'PYTHONPATH': LIB_PATH, 'PATH': '/usr/bin:/bin'},
    )
    assert out.returncode == 2, out.stdout
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and 'Traceback' not in out.stderr, out.stderr
    assert str(path) in lines[0]


def test_bag_writer_refuses_existing_output_before_creating_anything(tmp_path: Path) -> None:
    (tmp_path / 'x').mkdir()
    with pytest.raises(OutputPathError, match='exists'):
        BagWriter(tmp_path / 'x')
    with pytest.raises(UnsupportedFormatError, match='storage'):
        BagWriter(tmp_path / 'y', storage='zip')
    assert not (tmp_path / 'y').exists()


@pytest.mark.parametrize(('storage', 'every'), [('mcap', 300), ('sqlite3', 300), ('sqlite3', 3000)])
def test_bag_writer_on_a_full_disk_closes_with_what_fitted(tmp_path: Path, storage: str, every: int) -> None:
    """Flushes every 300 messages, or every 3000 (a recorder whose flush timer runs late under load:
    the sqlite3 write-ahead log then outgrew the reserve and the bag could not be closed)."""
    import shutil
    import subprocess
    import sys

    if shutil.which('unshare') is None:
        pytest.skip('no unshare here')
    code = (
        'import sys\n'
        'from hsehv_analysis.recordings.bagwriter import BagWriter, DiskFullError\n'
        'from hsehv_analysis.recordings.typestore import IMU, make_message, typestore\n'
        'ts = typestore()\n'
        'w = BagWriter(sys.argv[1], storage=sys.argv[2])\n'
        'c = w.add_connection("/car/imu", IMU, store=ts)\n'
        'try:\n'
        '    for i in range(100000):\n'
        '        m = make_message(IMU, i * 10**6, 0, i, 0, "car")\n'
        '        w.write(c, 10**9 + i * 10**6, bytes(ts.serialize_cdr(m, IMU)))\n'
        '        if i % int(sys.argv[3]) == int(sys.argv[3]) - 1:\n'
        '            w.flush()\n'
        'except DiskFullError as err:\n'
        '    print(err, flush=True)\n'
        '    sys.exit(1)\n'
    )
    mount = tmp_path / 'small'
    mount.mkdir()
    saved = tmp_path / 'saved'
    saved.mkdir()
    script = (
        f'mount -t tmpfs -o size=1m tmpfs "{mount}" || exit 99; '
        f'"$@"; rc=$?; cp -a "{mount}"/. "{saved}"/; exit $rc'
    )
    out = subprocess.run(
        ['unshare', '-m', 'bash', '-c', script, '_', sys.executable, '-c', code]
        + [str(mount / 'bag'), storage, str(every)],
        capture_output=True,
        text=True,
        timeout=120,
        env={'PYTHONPATH': LIB_PATH, 'PATH': '/usr/bin:/bin'},
    )
    if out.returncode == 99 or 'unshare' in out.stderr:
        pytest.skip(f'no private mount namespace with tmpfs here: {out.stderr.strip()[:80]}')
    assert out.returncode == 1, out.stdout + out.stderr
    assert 'Traceback' not in out.stderr, out.stderr
    line = out.stdout.strip()
    assert line.startswith('disk full writing') and '\n' not in line, line
    from rosbags.rosbag2 import Reader

    bag = saved / 'bag'
    with Reader(bag) as reader:  # closed: metadata.yaml, index, a normal bag
        values = [
            typestore().deserialize_cdr(raw, IMU).linear_acceleration.y for _, _, raw in reader.messages()
        ]
    assert len(values) > 1000
    assert values == [float(k) for k in range(len(values))]
    assert f'with the {len(values)} messages that fitted' in line


def test_one_poison_header_stamp_in_a_bag_drops_that_sample_only(tmp_path: Path) -> None:
    """A message stamped sec = 2^31 - 1 mid-ride (log times in order): that sample is dropped and
    counted; before, every later sample 'went back' from it and 2,887 of 5,100 were dropped."""
    ts = typestore()
    r = trip(fs=256.0).recording
    bag = tmp_path / 'poison'
    with BagWriter(bag) as w:
        c = w.add_connection('/car/imu', IMU, store=ts)
        for i in range(len(r)):
            log = round((r.times[i] + 100.0) * 1e9)
            stamp = (2**31 - 1) * 10**9 if i == 3000 else log
            msg = make_message(IMU, stamp, r.x[i], r.y[i], r.z[i], 'car')
            w.write(c, log, bytes(ts.serialize_cdr(msg, IMU)))
    src = BagSource(bag)
    runs = list(iter_runs(src.chunks(), dropped=lambda: src.dropped))
    assert len(runs) == 1 and runs[0].complete
    assert src.far == 1 and src.out_of_order == 0 and runs[0].samples_dropped == 1
    clean = analyse(r)[0]
    assert runs[0].vibration['y'].pp.max_pkpk == pytest.approx(clean.vibration['y'].pp.max_pkpk, rel=0.02)
    assert runs[0].motion.distance == pytest.approx(clean.motion.distance, rel=0.01)


def test_a_bag_of_a_few_messages_says_too_few_not_undecodable(tmp_path: Path) -> None:
    """Five good Imu messages cannot confirm a clock (8 in a row are needed, so that one poison stamp
    never sets it): the error says how many samples there were, not that none could be decoded."""
    ts = typestore()
    bag = tmp_path / 'short'
    with BagWriter(bag) as w:
        c = w.add_connection('/car/imu', IMU, store=ts)
        for i in range(5):
            stamp = 10**9 + i * 10**7
            w.write(c, stamp, bytes(ts.serialize_cdr(make_message(IMU, stamp, 0.0, 0.0, 9.81, 'car'), IMU)))
    with pytest.raises(RecordingError) as err:
        list(BagSource(bag).chunks())
    line = str(err.value)
    assert 'no decodable message' not in line
    assert '5 samples' in line and '/car/imu' in line
