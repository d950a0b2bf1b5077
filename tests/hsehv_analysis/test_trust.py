"""Never a silent wrong number, in the library: rest level, stillness, time jumps, loss accounting.

These are the ROS-free halves of the analyser's DDS tests (test_analyser_node.py): the same
RunSegmenter, StreamClock and LiveAnalysis run there inside the node.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from hsehv_analysis.iso.analysis import (
    MAX_GAP_S,
    MAX_MISSING_FRACTION,
    AnalysisOptions,
    analyse,
    analyse_segment,
    count_losses,
    iter_runs,
)
from hsehv_analysis.iso.clock import StreamClock
from hsehv_analysis.iso.livestream import LiveAnalysis, decode_carstate_blocks
from hsehv_analysis.iso.runs import RunSegmenter, SegmenterOptions
from hsehv_analysis.recordings.csvfile import read_csv
from hsehv_analysis.recordings.recording import Recording
from hsehv_analysis.recordings.synthetic import trip
from hsehv_analysis.recordings.typestore import IMU, make_message, typestore

REPO = Path(__file__).resolve().parents[2]
SKY = (REPO / '..' / 'shared' / 'data' / 'realdata' / 'elevator' / 'science_journal_skyscraper').resolve()
FS = 1000.0


def stream(*, trips: int = 3, fs: float = FS, rest: float = 3.0) -> Recording:
    """Trips up and down, rest between them, one recording on one clock."""
    parts = []
    t0 = 0.0
    for k in range(trips):
        rec = trip(fs=fs, pre=rest, post=rest, cruise=6.0, seed=k, v=2.5 if k % 2 == 0 else -2.5).recording
        t = t0 + np.arange(len(rec)) / fs
        parts.append((t, rec.x, rec.y, rec.z))
        t0 = t[-1] + 1.0 / fs
    return Recording(*(np.concatenate([p[i] for p in parts]) for i in range(4)), sample_rate=fs)


def cut(rec: Recording, start_s: float, stop_s: float = math.inf) -> Recording:
    keep = (rec.times >= start_s) & (rec.times < stop_s)
    return Recording(rec.times[keep], rec.x[keep], rec.y[keep], rec.z[keep], sample_rate=rec.sample_rate)


def chunks(rec: Recording, size: int) -> list[Recording]:
    return [
        Recording(
            rec.times[i : i + size],
            rec.x[i : i + size],
            rec.y[i : i + size],
            rec.z[i : i + size],
            sample_rate=rec.sample_rate,
            origin=float(rec.times[0]),
        )
        for i in range(0, len(rec), size)
    ]


def key(run) -> tuple:
    return (
        run.index,
        run.complete,
        run.boundaries.times,
        run.motion.v_max,
        run.motion.a_max,
        run.motion.distance,
        run.vibration['y'].pp.max_pkpk,
        run.vibration['z'].pp.max_pkpk,
    )


# rest level and chunking


@pytest.mark.slow
def test_runs_do_not_depend_on_chunk_sizes() -> None:
    rec = stream()
    whole = [key(r) for r in analyse(rec)]
    assert len(whole) == 3 and all(k[1] for k in whole)
    for size in (333, 777, 1001, 4096):
        assert [key(r) for r in iter_runs(chunks(rec, size), sample_rate=FS)] == whole


def test_handling_before_and_after_a_ride_does_not_change_it() -> None:
    tr = trip(fs=FS, pre=6.0, post=3.0, cruise=6.0)
    rec = tr.recording
    rng = np.random.default_rng(3)
    n = int(4 * FS)
    shake = 4.0 * rng.standard_normal(n) + 8.0 * np.sin(
        np.arange(n) / FS * 2 * np.pi * 1.3
    )  # a hand, not a lift
    t = np.concatenate(
        [rec.times[0] - (n - np.arange(n)) / FS, rec.times, rec.times[-1] + (1 + np.arange(n)) / FS]
    )
    z = np.concatenate([shake + 0.5, rec.z, shake - 0.7])
    x = np.concatenate([shake * 0.1, rec.x, shake * 0.1])
    y = np.concatenate([shake * 0.2, rec.y, shake * 0.2])
    handled = analyse(Recording(t, x, y, z, sample_rate=FS))
    clean = analyse(rec)
    assert len(handled) == 1 and len(clean) == 1
    a, b = handled[0], clean[0]
    assert a.complete and b.complete
    assert a.motion.v_max == pytest.approx(b.motion.v_max, rel=1e-12)
    assert a.motion.distance == pytest.approx(b.motion.distance, rel=1e-12)
    assert a.vibration['y'].pp.max_pkpk == pytest.approx(b.vibration['y'].pp.max_pkpk, rel=1e-9)


def test_real_phone_ride_untrimmed_matches_the_authors_analysis() -> None:
    """Science Journal recording: the phone is handled before and after the ride (was 25 m/s, 39 m)."""
    path = SKY / 'derived_skyscrapper_up_zonly.csv'
    if not path.is_file():
        pytest.skip(f'real recording absent: {path}')
    runs = analyse(read_csv(path))
    assert len(runs) == 1
    run = runs[0]
    assert run.motion.v_max == pytest.approx(4.01, rel=0.03)
    assert run.motion.distance == pytest.approx(74.30, rel=0.03)
    trimmed = analyse(read_csv(SKY / 'derived_skyscrapper_up_zonly_trim.csv'))[0]
    assert trimmed.motion.v_max == pytest.approx(run.motion.v_max, rel=1e-12)
    assert trimmed.motion.distance == pytest.approx(run.motion.distance, rel=1e-12)


def test_rest_level_comes_only_from_still_windows() -> None:
    """A recording that starts during the acceleration: the first 0.5 s are not the rest level."""
    rec = stream(trips=3)
    joined = analyse(cut(rec, 3.5))  # trip 0 accelerates from 3 s to 6.5 s
    assert not joined[0].complete
    assert any('mid-trip' in w for w in joined[0].warnings)
    # every run reported complete has right numbers; none has the poisoned 27 m/s of old
    for run in joined:
        if run.complete:
            assert run.motion.v_max == pytest.approx(2.5, rel=0.01)


def test_start_during_constant_acceleration_says_the_level_was_not_rest() -> None:
    """A recorder that subscribed during the constant acceleration (trip 0: 4 s to 5.5 s): its first
    still window is that acceleration. The run never comes back to that level; the warning says the
    car ended still at another level, not that it was moving."""
    runs = analyse(cut(stream(trips=1), 4.3))
    assert len(runs) == 1 and not runs[0].complete
    said = "from the run's rest level: the data started during an acceleration"
    assert any(said in w for w in runs[0].warnings)
    # a recording cut during constant speed (at the rest level, but moving) still says moving
    runs = analyse(cut(stream(trips=1), 0.0, 9.0))
    assert not runs[0].complete
    assert any('ends while the car is moving' in w for w in runs[0].warnings)


def test_mid_trip_start_then_silence_next_trip_correct() -> None:
    """The simulator's pattern: a partial trip, silence (reset), then a trip from rest."""
    rec = stream(trips=2)
    first, second = cut(rec, 4.2, 19.0), cut(rec, 19.0)
    seg = RunSegmenter(FS, SegmenterOptions(still_s=0.25))
    segs = seg.push(first.times, first.x, first.y, first.z) + seg.finish()
    seg.reset()
    segs += seg.push(second.times, second.x, second.y, second.z) + seg.finish()
    assert len(segs) == 2
    assert not segs[0].complete
    assert segs[1].complete
    ref = analyse(second, AnalysisOptions(segmenter=SegmenterOptions(still_s=0.25)))[0]
    run = analyse_segment(segs[1], AnalysisOptions(segmenter=SegmenterOptions(still_s=0.25)))
    assert run.complete
    assert run.motion.v_max == pytest.approx(ref.motion.v_max, rel=1e-12)


def test_start_during_constant_speed_is_not_complete() -> None:
    """Rest and constant speed look alike in z; the guide rails' horizontal vibration tells them apart."""
    rec = stream(trips=3)
    for start in (7.0, 12.0):  # trip 0 is at constant speed from 6.5 s to 12.5 s
        runs = analyse(cut(rec, start))
        assert not runs[0].complete
        assert any('started during travel' in w for w in runs[0].warnings)


def test_doubt_ends_after_confirmed_rest() -> None:
    opts = SegmenterOptions(still_s=0.25, confirm_rest_s=10.0)
    one = trip(fs=FS, pre=3.0, post=12.0, cruise=6.0).recording
    rec = Recording(one.times, one.x, one.y, one.z, sample_rate=FS)
    after = stream(trips=1, rest=3.0)
    seg = RunSegmenter(FS, opts)
    seg.doubt('test: started mid-way')
    segs = seg.push(rec.times, rec.x, rec.y, rec.z)
    t = after.times + rec.times[-1] + 1.0 / FS
    segs += seg.push(t, after.x, after.y, after.z) + seg.finish()
    assert [s.complete for s in segs] == [False, True]
    assert any('confirmed' in n for n in segs[1].notes)


def test_time_jump_cuts_the_run_and_starts_afresh() -> None:
    rec = stream(trips=2)
    t = rec.times.copy()
    t[t >= 9.0] += 500.0  # trip 0 is at constant speed at 9 s
    runs = analyse(Recording(t, rec.x, rec.y, rec.z, sample_rate=FS))
    assert not runs[0].complete
    assert any('time jump' in w for w in runs[0].warnings)
    assert all(r.motion.v_max == pytest.approx(2.5, rel=0.01) for r in runs if r.complete)
    # a jump while the car rests (a sensor's clock reset): both trips whole
    t = rec.times.copy()
    t[t >= 18.0] -= 10_000.0
    runs = analyse(Recording(t, rec.x, rec.y, rec.z, sample_rate=FS))
    assert [r.complete for r in runs] == [True, True]
    assert any('time jump' in w for w in runs[1].warnings)
    assert all(r.motion.v_max == pytest.approx(2.5, rel=0.01) for r in runs)


def test_runaway_velocity_is_cut() -> None:
    rec = stream(trips=1, rest=3.0)
    z = rec.z.copy()
    z[rec.times > 5.0] += 0.3  # an offset that appears during the run: never back to rest
    t = np.concatenate([rec.times, rec.times[-1] + (1 + np.arange(int(120 * FS))) / FS])
    z = np.concatenate([z, np.full(t.size - z.size, 0.3)])
    pad = np.zeros(t.size - rec.x.size)
    runs = analyse(
        Recording(t, np.concatenate([rec.x, pad]), np.concatenate([rec.y, pad]), z, sample_rate=FS)
    )
    assert runs and not runs[0].complete
    assert any('max_speed' in w or 'without the velocity coming back' in w for w in runs[0].warnings)


# loss accounting


def test_loss_tolerance() -> None:
    t = np.arange(10000) / FS
    assert count_losses(t, FS).tolerated
    one = np.delete(t, [100, 300, 5000])  # isolated single samples
    losses = count_losses(one, FS)
    assert losses.missing == 3 and losses.gaps == 0 and losses.tolerated
    n_gap = int(round(MAX_GAP_S * FS)) + 1
    gap = np.delete(t, np.arange(2000, 2000 + n_gap))
    losses = count_losses(gap, FS)
    assert losses.missing == n_gap and losses.gaps == 1 and not losses.tolerated
    many = np.delete(t, np.arange(100, 9000, 50))  # isolated, but more than the fraction
    losses = count_losses(many, FS)
    assert (
        losses.gaps == 0 and losses.missing > MAX_MISSING_FRACTION * losses.expected and not losses.tolerated
    )


def test_run_with_a_gap_is_incomplete_with_its_count() -> None:
    rec = trip(fs=FS, pre=3.0, post=3.0, cruise=6.0).recording
    keep = np.ones(len(rec), dtype=bool)
    keep[9000:9020] = False  # 20 ms during constant speed
    run = analyse(Recording(rec.times[keep], rec.x[keep], rec.y[keep], rec.z[keep], sample_rate=FS))[0]
    assert not run.complete
    assert run.samples_missing == 20
    whole = analyse(rec)[0]
    assert run.samples_expected == whole.samples_expected  # the same run, counted by its stamps
    assert any('samples missing' in w for w in run.warnings)
    assert whole.complete and whole.samples_missing == 0


# stream clock


def test_stream_clock_drops_outliers_and_takes_real_jumps() -> None:
    ns = (10.0 + np.arange(2000) / FS) * 1e9
    t = np.round(ns).astype(np.int64)
    rows = np.arange(2000, dtype=float)[:, None] * np.ones(3)
    bad_t = t.copy()
    bad_t[500] = (2**31 - 1) * 1_000_000_000  # the poison stamp
    bad_t[900] = bad_t[899]  # a duplicate
    bad_t[1200] = bad_t[1100]  # one going back
    clock = StreamClock()
    out_t, out_rows = [], []
    for i in range(0, 2000, 37):
        a, b = clock.push(bad_t[i : i + 37], rows[i : i + 37])
        out_t.append(a)
        out_rows.append(b)
    got = np.concatenate(out_t)
    assert clock.far == 1 and clock.out_of_order == 2
    assert got.size == 1997 and np.all(np.diff(got) > 0)
    # a real jump: the clock follows once confirmed, nothing is lost
    clock = StreamClock()
    jumped = np.concatenate([t[:1000], t[1000:] + 3_600_000_000_000])
    a, _ = clock.push(jumped, rows)
    assert a.size == 2000 and clock.jumps == 1 and clock.dropped == 0
    # the very first sample a poison one
    clock = StreamClock()
    first = t.copy()
    first[0] = (2**31 - 1) * 1_000_000_000
    a, _ = clock.push(first, rows)
    assert a.size == 1999 and clock.far == 1 and a[0] == t[1]


def test_stream_clock_keep_late_passes_late_rows_and_drops_only_far_ones() -> None:
    """A file's rows: a duplicate and a row going back are passed on (sorted later); the poison
    stamp is still dropped, and candidates never confirmed are dropped by finish()."""
    t = np.round((10.0 + np.arange(2000) / FS) * 1e9).astype(np.int64)
    rows = np.arange(2000, dtype=float)[:, None] * np.ones(3)
    bad_t = t.copy()
    bad_t[500] = (2**31 - 1) * 1_000_000_000
    bad_t[900] = bad_t[899]
    bad_t[1200] = bad_t[1100]
    clock = StreamClock(keep_late=True)
    got = np.concatenate([clock.push(bad_t[i : i + 37], rows[i : i + 37])[0] for i in range(0, 2000, 37)])
    assert got.size == 1999 and clock.far == 1 and clock.out_of_order == 0
    assert 1_000_000_000 * (2**31 - 1) not in got
    tail = StreamClock(keep_late=True)
    tail.push(t[:100], rows[:100])
    tail.push(t[100:103] + 3_600_000_000_000, rows[100:103])  # 3 samples an hour later, then the end
    assert tail.pending == 3 and tail.finish() == 3 and tail.far == 3 and tail.pending == 0


# live analysis (the node's core) on serialised messages


def serialise(rec: Recording, frame: str = 'car') -> list[bytes]:
    ts = typestore()
    return [
        bytes(
            ts.serialize_cdr(
                make_message(IMU, int(round(rec.times[i] * 1e9)), rec.x[i], rec.y[i], rec.z[i], frame), IMU
            )
        )
        for i in range(len(rec))
    ]


def on_ns_grid(rec: Recording) -> Recording:
    t = np.round(rec.times * 1e9).astype(np.int64) * 1e-9
    return Recording(t, rec.x, rec.y, rec.z, sample_rate=rec.sample_rate)


@pytest.mark.slow
def test_live_equals_offline_with_poison_and_odd_batches() -> None:
    opts = AnalysisOptions(segmenter=SegmenterOptions(still_s=0.25))
    rec = stream(trips=2, rest=3.0)
    rec = on_ns_grid(Recording(rec.times + 100.0, rec.x, rec.y, rec.z, sample_rate=FS))
    raws = serialise(rec)
    ts = typestore()
    raws.insert(
        7000, bytes(ts.serialize_cdr(make_message(IMU, (2**31 - 1) * 10**9, 0.0, 0.0, 0.0, 'car'), IMU))
    )
    raws.insert(20000, b'\x00\x01\x00\x00garbage')
    live = LiveAnalysis(kind='imu', options=opts, sample_rate=0.0, source='/car/imu')
    got = []
    sizes = [1, 50, 7, 1000, 3]
    i = 0
    k = 0
    while i < len(raws):
        got += live.feed(raws[i : i + sizes[k % len(sizes)]])
        i += sizes[k % len(sizes)]
        k += 1
    got += live.idle()
    ref = analyse(rec, opts)
    assert len(got) == len(ref) == 2
    for a, b in zip(got, ref):
        assert a.complete and b.complete
        assert key(a)[2:] == key(b)[2:]
        assert a.topic == '/car/imu'
    assert [r.samples_dropped for r in got] == [1, 1]  # the poison stamp in run 0, the garbage before run 1
    assert any('far from the stream clock' in w for w in got[0].warnings)
    assert live.clock.far == 1 and live.malformed == 1


def carstate_raws(
    rec: Recording,
    *,
    trip_id: int,
    first: int = 0,
    block: int = 10,
    dt: float = 1.0 / FS,
    active: bool = False,
) -> list[bytes]:
    ts = typestore()
    T = ts.types
    out = []
    n = len(rec)
    for s in range(0, n, block):
        e = min(n, s + block)
        ns = int(round(rec.times[s] * 1e9))
        zero = np.zeros(e - s)
        msg = T['hsehv_msgs/msg/CarState'](
            header=T['std_msgs/msg/Header'](
                stamp=T['builtin_interfaces/msg/Time'](sec=ns // 10**9, nanosec=ns % 10**9), frame_id='car'
            ),
            trip=1,
            trip_id=trip_id,
            trip_samples=n + first,
            first_sequence=first + s,
            dt=dt,
            floor_point_offset=0.0,
            trip_time=(np.arange(s, e) + first) * dt,
            y=zero,
            theta=zero,
            y_dot=zero,
            theta_dot=zero,
            y_ddot=zero,
            theta_ddot=zero,
            floor_acceleration=rec.y[s:e].copy(),
            car_speed=zero,
            car_acceleration=rec.z[s:e].copy(),
            trip_end=e == n,
            active=active,
            force=np.full(4 * (e - s) if active else 0, 123.0),  # an active guide's forces [N]
            force_missing=1 if active else 0,
        )
        out.append(bytes(ts.serialize_cdr(msg, 'hsehv_msgs/msg/CarState')))
    return out


def test_carstate_blocks_decode_at_fixed_offsets() -> None:
    if 'hsehv_msgs/msg/CarState' not in typestore().types:
        pytest.skip('hsehv_msgs definitions not found')
    rec = on_ns_grid(trip(fs=FS, pre=1.0, post=1.0, cruise=0.5).recording)
    raws = carstate_raws(rec, trip_id=42)
    batch = decode_carstate_blocks(raws + [b'junk'])
    assert batch.malformed == 1
    assert np.array_equal(np.concatenate(batch.y), rec.y) and np.array_equal(np.concatenate(batch.z), rec.z)
    assert set(batch.trip_id.tolist()) == {42}
    assert batch.first_sequence[3] == 30


def test_active_guide_carstate_blocks_decode_at_fixed_offsets_too(monkeypatch) -> None:
    """Blocks with the applied forces (simulator active) take the fast path, not rosbags per block."""

    if 'hsehv_msgs/msg/CarState' not in typestore().types:
        pytest.skip('hsehv_msgs definitions not found')
    rec = on_ns_grid(trip(fs=FS, pre=1.0, post=1.0, cruise=0.5).recording)
    raws = carstate_raws(rec, trip_id=7, active=True)

    def no_slow_path(*args, **kwargs):
        raise AssertionError('decoded one by one')

    store = typestore()
    monkeypatch.setattr(store, 'deserialize_cdr', no_slow_path)
    batch = decode_carstate_blocks(raws[:-1])  # the last block is shorter: its own layout
    assert batch.malformed == 0
    n = sum(y.size for y in batch.y)
    assert np.array_equal(np.concatenate(batch.y), rec.y[:n])
    assert np.array_equal(np.concatenate(batch.z), rec.z[:n])


@pytest.mark.slow
def test_carstate_trips_poison_dt_and_mid_trip_join() -> None:
    if 'hsehv_msgs/msg/CarState' not in typestore().types:
        pytest.skip('hsehv_msgs definitions not found')
    opts = AnalysisOptions(segmenter=SegmenterOptions(still_s=0.25))
    one = trip(fs=FS, pre=2.0, post=2.0, cruise=3.0, seed=1).recording
    two = trip(fs=FS, pre=2.0, post=2.0, cruise=3.0, seed=2).recording
    t2 = one.times[-1] + 1.0 / FS + two.times
    rec1, rec2 = on_ns_grid(one), on_ns_grid(Recording(t2, two.x, two.y, two.z, sample_rate=FS))
    k = 3300  # trip 1 joined during its acceleration
    part = Recording(rec1.times[k:], rec1.x[k:], rec1.y[k:], rec1.z[k:], sample_rate=FS)
    raws = carstate_raws(part, trip_id=1, first=k) + carstate_raws(rec2, trip_id=2)
    poison = carstate_raws(
        Recording(rec2.times[:10] + 1.0, rec2.x[:10], rec2.y[:10], rec2.z[:10]), trip_id=2, dt=1e300
    )
    raws.insert(len(raws) - 300, poison[0])
    live = LiveAnalysis(kind='car_state', options=opts, source='/car/state')
    got = []
    for i in range(0, len(raws), 13):
        got += live.feed(raws[i : i + 13])
    got += live.idle()
    ref = analyse(rec2, opts)[0]
    assert [r.complete for r in got] == [False, True]
    assert any('joined mid-trip' in w for w in got[0].warnings)
    assert key(got[1])[2:] == key(ref)[2:]
    assert live.malformed == 1 and got[1].samples_dropped == 1
