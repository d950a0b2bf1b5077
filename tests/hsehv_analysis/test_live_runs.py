"""Live run detection through the node's own streaming path (LiveAnalysis on serialised messages).

The ROS-free halves of issue 16's live items: an analyser started during an acceleration gets the
next trip right (item 4), live and file analysis end runs by one rule (item 7), every dropped input
is counted and said (item 9), a stream mixed from two sources is not a ride (item 10).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hsehv_analysis.iso.analysis import AnalysisOptions, analyse
from hsehv_analysis.iso.livestream import LiveAnalysis
from hsehv_analysis.recordings.recording import Recording
from hsehv_analysis.recordings.synthetic import trip
from hsehv_analysis.recordings.typestore import IMU, make_message, typestore

FS = 512.0
G = 9.80665


def klk2_trip(*, v: float, seed: int, pre: float, post: float) -> Recording:
    """A trip of the simulator's default motion (7 m/s, 1 m/s^2, 1.5 m/s^3: 6.3 s of constant
    acceleration), z with gravity as an Imu gives it."""
    rec = trip(fs=FS, v=v, a=1.0, j=1.5, cruise=6.6, pre=pre, post=post, seed=seed).recording
    return Recording(rec.times, rec.x, rec.y, rec.z + G, sample_rate=FS)


def joined(parts: list[Recording], t0: float = 1000.0) -> Recording:
    """Recordings one after the other on one clock, on the nanosecond grid of the stamps."""
    out, t = [], t0
    for rec in parts:
        times = t + np.arange(len(rec)) / FS
        out.append((times, rec.x, rec.y, rec.z))
        t = times[-1] + 1.0 / FS
    times, x, y, z = (np.concatenate([p[i] for p in out]) for i in range(4))
    return Recording(np.round(times * 1e9).astype(np.int64) * 1e-9, x, y, z, sample_rate=FS)


def tail(rec: Recording, start_s: float) -> Recording:
    k = int(round(start_s * FS))
    return Recording(rec.times[k:], rec.x[k:], rec.y[k:], rec.z[k:], sample_rate=FS)


def serialise(rec: Recording) -> list[bytes]:
    ts = typestore()
    return [
        bytes(
            ts.serialize_cdr(
                make_message(IMU, int(round(rec.times[i] * 1e9)), rec.x[i], rec.y[i], rec.z[i], 'car'), IMU
            )
        )
        for i in range(len(rec))
    ]


def feed_live(raws: list[bytes], options: AnalysisOptions, batch: int = 97) -> tuple[list, LiveAnalysis]:
    """The node's path: batches of raw Imu into LiveAnalysis, then the silence that ends the stream."""
    live = LiveAnalysis(kind='imu', options=options, source='/car/imu')
    got = []
    for i in range(0, len(raws), batch):
        got += live.feed(raws[i : i + batch])
    got += live.idle()
    return got, live


# item 4: started during an acceleration, the next trip right


@pytest.mark.slow
def test_started_during_an_acceleration_then_rest_then_the_next_trip_right() -> None:
    """Started 1 s into trip A's acceleration, 8 s of rest, trip B (was: A's tail and B merged into
    one run cut at 25 m/s, and a piece of B with y -32.6 %, both incomplete)."""
    a = klk2_trip(v=7.0, seed=1, pre=2.0, post=4.0)
    b = klk2_trip(v=-7.0, seed=2, pre=4.0, post=3.0)
    stream = joined([tail(a, 2.0 + 1.0), b])  # from 1 s into A's acceleration
    got, _ = feed_live(serialise(stream), AnalysisOptions())
    alone = joined([b], t0=float(stream.times[-len(b)]))
    ref = analyse(alone)
    assert len(ref) == 1 and ref[0].complete
    assert got, 'no run at all'
    assert len(got) == 2, [(r.complete, r.samples_expected, r.warnings) for r in got]
    assert not got[0].complete
    run = got[1]
    assert run.complete, run.warnings
    assert run.motion.v_max == pytest.approx(ref[0].motion.v_max, rel=0.02)
    assert run.vibration['y'].pp.max_pkpk == pytest.approx(ref[0].vibration['y'].pp.max_pkpk, rel=0.02)
    assert run.motion.v_max == pytest.approx(7.0, rel=0.02)


@pytest.mark.slow
def test_a_normal_stream_of_klk2_trips_is_unchanged() -> None:
    """The rule that finds a wrong rest level never cuts a trip that started from rest: three trips
    (6.3 s of constant acceleration each), every one complete and equal to the file analysis."""
    parts = [klk2_trip(v=7.0 * (-1) ** k, seed=k, pre=3.0, post=3.0) for k in range(3)]
    stream = joined(parts)
    got, _ = feed_live(serialise(stream), AnalysisOptions())
    ref = analyse(stream)
    assert [r.complete for r in got] == [True, True, True]
    for live, file in zip(got, ref, strict=True):
        assert live.motion.v_max == pytest.approx(file.motion.v_max, rel=1e-9)
        assert live.vibration['y'].pp.max_pkpk == pytest.approx(file.vibration['y'].pp.max_pkpk, rel=1e-9)


# item 7: one rule for live and file analysis


def node_defaults() -> AnalysisOptions:
    """The analyser node's run detection as config/analyser.yaml sets it (the node's mapping)."""
    import yaml

    from hsehv_analysis.iso.runs import SegmenterOptions

    path = Path(__file__).resolve().parents[2] / 'src' / 'hsehv_analysis' / 'config' / 'analyser.yaml'
    p = yaml.safe_load(path.read_text())['analyser']['ros__parameters']
    return AnalysisOptions(
        segmenter=SegmenterOptions(
            still_s=p['still_time'],
            rest_std=p['rest_std'],
            settle_s=p['settle_time'],
            confirm_rest_s=p['confirm_rest_time'],
            jump_s=p['jump_time'],
            max_speed=p['max_speed'],
        )
    )


def test_one_trip_live_with_the_node_defaults_equals_the_file_analysis() -> None:
    """The same trip through the node's streaming path (its YAML defaults) and the file analysis
    (the library defaults): the same run, to the last digit (was: still_time 0.25 s live, 1.0 s in
    files, so a live run ended earlier and its numbers differed)."""
    rec = joined([klk2_trip(v=7.0, seed=4, pre=3.0, post=3.0)])
    got, _ = feed_live(serialise(rec), node_defaults())
    ref = analyse(rec)
    assert len(got) == len(ref) == 1
    a, b = got[0], ref[0]
    assert a.complete and b.complete
    assert a.samples_expected == b.samples_expected
    assert a.boundaries.times == b.boundaries.times
    for name in ('v_max', 'a_max', 'd_max', 'jerk_max', 'distance', 'duration'):
        assert getattr(a.motion, name) == getattr(b.motion, name), name
    for axis in 'xyz':
        assert a.vibration[axis].pp.max_pkpk == b.vibration[axis].pp.max_pkpk, axis
        assert a.vibration[axis].pp.a95 == b.vibration[axis].pp.a95, axis


# item 9: every dropped input counted and said


def test_all_zero_stamps_are_counted_and_said() -> None:
    """Imu whose header.stamp is never set (was: no RideQuality and not a word)."""
    rec = joined([klk2_trip(v=7.0, seed=5, pre=3.0, post=3.0)])
    zero = Recording(np.zeros(len(rec)), rec.x, rec.y, rec.z, sample_rate=FS)
    got, live = feed_live(serialise(zero), AnalysisOptions())
    assert got == []
    assert live.dropped == len(rec) - 1  # the first sample is held as a clock candidate, then dropped
    report = live.drop_report()
    assert str(live.dropped) in report and 'repeated or going back' in report, report
    assert 'no sample analysed' in report, report
    assert live.drop_report() == ''  # said once per increase


CARSTATE_ARRAYS = (
    'trip_time',
    'y',
    'theta',
    'y_dot',
    'theta_dot',
    'y_ddot',
    'theta_ddot',
    'floor_acceleration',
    'car_speed',
    'car_acceleration',
)


PASSIVE = {'active': False, 'force': np.zeros(0), 'force_missing': 0}
"""The active-guide fields of a passive car's CarState."""


def hostile_carstate(count: int) -> list[bytes]:
    """CarState blocks of 10 samples with dt = nan, as a hostile peer sends them."""
    ts = typestore()
    T = ts.types
    zero = np.zeros(10)
    out = []
    for k in range(count):
        msg = T['hsehv_msgs/msg/CarState'](
            header=T['std_msgs/msg/Header'](
                stamp=T['builtin_interfaces/msg/Time'](sec=100 + k, nanosec=0), frame_id='car'
            ),
            trip=1,
            trip_id=3,
            trip_samples=10 * count,
            first_sequence=10 * k,
            dt=float('nan'),
            floor_point_offset=0.0,
            **dict.fromkeys(CARSTATE_ARRAYS, zero),
            trip_end=False,
            **PASSIVE,
        )
        out.append(bytes(ts.serialize_cdr(msg, 'hsehv_msgs/msg/CarState')))
    return out


def test_hostile_carstate_blocks_are_counted_and_said() -> None:
    if 'hsehv_msgs/msg/CarState' not in typestore().types:
        pytest.skip('hsehv_msgs definitions not found')
    raws = hostile_carstate(20) + [b'\x00\x01\x00\x00' + b'\xff' * 40]
    live = LiveAnalysis(kind='car_state', options=AnalysisOptions(), source='/car/state')
    assert live.feed(raws) == []
    report = live.drop_report()
    assert f'{len(raws)} ' in report and 'malformed' in report, report


# item 10: a stream mixed from two sources is not a ride


@pytest.mark.slow
def test_two_sources_on_one_topic_is_not_complete() -> None:
    """Two simulators publishing the same trip on car/imu (was: 17,180 duplicates dropped, and the
    run still complete)."""
    one = joined([klk2_trip(v=7.0, seed=6, pre=3.0, post=3.0)])
    two = joined([klk2_trip(v=7.0, seed=7, pre=3.0, post=3.0)])
    a, b = serialise(one), serialise(two)
    mixed = [raw for pair in zip(a, b, strict=True) for raw in pair]
    got, live = feed_live(mixed, AnalysisOptions())
    assert got
    assert live.clock.out_of_order >= len(b) - 1
    for run in got:
        assert not run.complete
        assert any('mixed from two sources' in w for w in run.warnings), run.warnings
    # one source alone is complete, with the same options
    alone, _ = feed_live(a, AnalysisOptions())
    assert [r.complete for r in alone] == [True]


def test_two_carstate_sources_switching_trips_are_said() -> None:
    """Two simulators on car/state, each on its own trip: every block switches trip_id, so no run can
    be formed (was: not a word)."""
    if 'hsehv_msgs/msg/CarState' not in typestore().types:
        pytest.skip('hsehv_msgs definitions not found')
    ts = typestore()
    T = ts.types
    raws = []
    for k in range(200):
        for trip_id in (11, 12):
            msg = T['hsehv_msgs/msg/CarState'](
                header=T['std_msgs/msg/Header'](
                    stamp=T['builtin_interfaces/msg/Time'](sec=100, nanosec=10_000_000 * k), frame_id='car'
                ),
                trip=1,
                trip_id=trip_id,
                trip_samples=2000,
                first_sequence=10 * k,
                dt=1e-3,
                floor_point_offset=0.0,
                **dict.fromkeys(CARSTATE_ARRAYS, np.zeros(10)),
                trip_end=False,
                **PASSIVE,
            )
            raws.append(bytes(ts.serialize_cdr(msg, 'hsehv_msgs/msg/CarState')))
    live = LiveAnalysis(kind='car_state', options=AnalysisOptions(), source='/car/state')
    assert live.feed(raws) + live.idle() == []
    report = live.drop_report()
    assert 'earlier trip_id' in report and 'two sources' in report, report
