"""The installed analyser over real DDS: never a silent wrong number, never a paused intake.

Every test starts the analyser executable (private domain, network namespace under scripts/test.sh)
and drives it with real topics and service calls from an rclpy node in this process. Results are
compared with the library's offline analysis of the same samples on the same nanosecond stamps.
No timed assertions: waits are event-based with generous timeouts.
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from hsehv_analysis.iso.analysis import AnalysisOptions, analyse
from hsehv_analysis.iso.runs import SegmenterOptions
from hsehv_analysis.recordings.bagwriter import AccelBagWriter, write_bag
from hsehv_analysis.recordings.recording import Recording
from hsehv_analysis.recordings.synthetic import trip

pytestmark = pytest.mark.ros

FS = 1000.0
FAST = 5000.0
"""Publishing rate of the tests that expect every sample [Hz]: five times real time. As fast as
Python publishes (the burst test) a keep-last writer can overwrite samples not yet acknowledged on
a loaded machine; the analyser then says so, but these tests check the exact numbers."""

NODE_OPTIONS = AnalysisOptions(segmenter=SegmenterOptions())
"""The analyser's defaults (config/analyser.yaml): those of SegmenterOptions (tests/test_config_files.py)."""


# data


def trips(
    count: int, *, cruise: float = 6.0, rest: float = 3.0, t0: float = 100.0, fs: float = FS
) -> Recording:
    """Trips on one clock, on the nanosecond grid the stamps carry."""
    parts = []
    for k in range(count):
        rec = trip(fs=fs, pre=rest, post=rest, cruise=cruise, seed=k, v=2.5 if k % 2 == 0 else -2.5).recording
        t = t0 + np.arange(len(rec)) / fs
        parts.append((t, rec.x, rec.y, rec.z))
        t0 = t[-1] + 1.0 / fs
    t, x, y, z = (np.concatenate([p[i] for p in parts]) for i in range(4))
    return Recording(np.round(t * 1e9).astype(np.int64) * 1e-9, x, y, z, sample_rate=fs)


def part(rec: Recording, start: int, stop: int | None = None) -> Recording:
    s = slice(start, stop)
    return Recording(rec.times[s], rec.x[s], rec.y[s], rec.z[s], sample_rate=rec.sample_rate)


def same(live, ref) -> None:
    """A published RideQuality equals the offline result."""
    assert live.complete, live.warnings
    assert ref.complete
    assert live.samples_missing == 0
    assert live.samples_expected == ref.samples_expected
    for name, a, b in (
        ('y', live.y.max_peak_to_peak, ref.vibration['y'].pp.max_pkpk),
        ('z', live.z.max_peak_to_peak, ref.vibration['z'].pp.max_pkpk),
        ('y a95', live.y.a95_peak_to_peak, ref.vibration['y'].pp.a95),
        ('v_max', live.v_max, ref.motion.v_max),
        ('a_max', live.a_max, ref.motion.a_max),
        ('distance', live.distance, ref.motion.distance),
        ('jerk', live.jerk_max, ref.motion.jerk_max),
    ):
        assert a == pytest.approx(b, rel=1e-9), name


# ROS helpers


@pytest.fixture
def imu_link(rclpy_node):
    """(publisher of car/imu with the stream QoS, list of received RideQuality)."""
    from hsehv_msgs.msg import RideQuality
    from sensor_msgs.msg import Imu

    from hsehv_ros.qos import STREAM_QOS

    got: list = []
    rclpy_node.create_subscription(RideQuality, 'ride_quality', got.append, 100)
    pub = rclpy_node.create_publisher(Imu, 'car/imu', STREAM_QOS)
    return pub, got


def wait_subscribed(node, pub) -> None:
    assert node.spin_until(lambda: pub.get_subscription_count() > 0, 60), 'the analyser did not subscribe'
    time.sleep(0.5)  # let the analyser's reader match our writer too


def publish_imu(
    pub, rec: Recording, *, rate: float | None = None, poison_at: int | None = None, stop=None
) -> None:
    """Publish rec as sensor_msgs/Imu, paced at ``rate`` [Hz] or as fast as possible, until ``stop``."""
    from sensor_msgs.msg import Imu

    msg = Imu()
    ns = np.round(rec.times * 1e9).astype(np.int64)
    start = time.monotonic()
    for i in range(len(rec)):
        if stop is not None and stop.is_set():
            return
        if rate:
            lag = start + i / rate - time.monotonic()
            if lag > 0:
                time.sleep(lag)
        if poison_at is not None and i == poison_at:
            bad = Imu()
            bad.header.stamp.sec = 2**31 - 1
            publish(pub, bad)
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(ns[i]), 1_000_000_000)
        msg.linear_acceleration.x = float(rec.x[i])
        msg.linear_acceleration.y = float(rec.y[i])
        msg.linear_acceleration.z = float(rec.z[i])
        publish(pub, msg)


def publish(pub, msg) -> None:
    """Publish, waiting while the reliable writer's history is full of unacknowledged samples.

    That is the back-pressure a reliable subscriber exerts: Fast DDS blocks for its max blocking
    time and then reports "cannot publish data"; a well-behaved publisher waits and tries again.
    """
    from rclpy._rclpy_pybind11 import RCLError

    for _ in range(3000):
        try:
            pub.publish(msg)
            return
        except RCLError:
            time.sleep(0.01)
    pub.publish(msg)


def call(node, client, request, timeout: float):
    fut = client.call_async(request)
    assert node.spin_until(fut.done, timeout), 'no reply'
    return fut.result()


@pytest.fixture(scope='module')
def big_bag(tmp_path_factory) -> Path:
    """An MCAP bag of about 1.5 million Imu messages (0.8 h at 512 Hz, 30 trips): seconds to analyse."""
    path = tmp_path_factory.mktemp('big') / 'bag'
    rng = np.random.default_rng(0)
    fs, t0 = 512.0, 0.0
    with AccelBagWriter(path, storage='mcap') as w:
        for k in range(30):
            rec = trip(
                fs=fs,
                v=float(rng.choice([2.5, -2.5])),
                cruise=float(rng.uniform(2, 10)),
                pre=1.0,
                post=1.0,
                seed=k,
            ).recording
            rest = int(96 * fs) - len(rec)
            n = len(rec) + rest
            t = t0 + np.arange(n) / fs
            noise = 0.002 * rng.standard_normal((3, rest))
            x, y, z = (np.concatenate([c, noise[i]]) for i, c in enumerate((rec.x, rec.y, rec.z)))
            for s in range(0, n, 65536):
                w.write(t[s : s + 65536], x[s : s + 65536], y[s : s + 65536], z[s : s + 65536])
            t0 = t[-1] + 1 / fs
    return path


# the failures of issue 8, each as it was seen


def test_burst_of_100k_imu_is_exact_or_says_incomplete(start_node, rclpy_node, imu_link) -> None:
    """100,000 Imu as fast as Python publishes them (was: 75,773 lost, y max pk-pk published as 0.00000)."""
    pub, got = imu_link
    rec = trips(2, cruise=37.0)  # two 50 s trips, 100,000 samples
    assert len(rec) == 100_000
    node = start_node('hsehv_analysis', 'analyser')
    wait_subscribed(rclpy_node, pub)
    publish_imu(pub, rec)
    assert rclpy_node.spin_until(lambda: len(got) >= 2, 120), node.output()
    refs = analyse(rec, NODE_OPTIONS)
    assert len(refs) == 2
    print([(r.complete, r.samples_expected, r.samples_missing, r.samples_dropped) for r in got])
    for live in got:
        if live.complete:
            end = live.header.stamp.sec + live.header.stamp.nanosec * 1e-9
            same(live, min(refs, key=lambda r: abs(r.end_stamp - end)))
        else:  # lost samples leave gaps, and a gap of more than jump_time cuts the run: said, not hidden
            assert live.warnings
            assert any(
                'missing' in w or 'dropped' in w or 'time jump' in w or 'travel' in w for w in live.warnings
            ), live.warnings


def test_trip_at_1khz_while_a_large_bag_is_analysed(start_node, rclpy_node, imu_link, big_bag) -> None:
    """~/analyse_bag in its own process: the live trip is whole and equal to offline (was: split, y nan)."""
    from hsehv_msgs.srv import AnalyseBag

    pub, got = imu_link
    node = start_node('hsehv_analysis', 'analyser')
    client = rclpy_node.create_client(AnalyseBag, 'analyser/analyse_bag')
    assert client.wait_for_service(timeout_sec=60)
    wait_subscribed(rclpy_node, pub)
    rec = trips(1)
    fut = client.call_async(AnalyseBag.Request(path=str(big_bag)))
    time.sleep(0.5)
    pending_at_start = not fut.done()
    publish_imu(pub, rec, rate=FS)
    assert rclpy_node.spin_until(lambda: bool(got), 60), node.output()
    assert rclpy_node.spin_until(fut.done, 300), 'no bag reply'
    reply = fut.result()
    assert pending_at_start, 'the bag was analysed before the trip began: make it larger'
    assert reply.success, reply.message
    assert len(reply.runs) == 30
    assert len(got) == 1
    same(got[0], analyse(rec, NODE_OPTIONS)[0])


@pytest.mark.parametrize('kind', ['imu', 'car_state'])
def test_poison_message_then_a_normal_trip(start_node, rclpy_node, imu_link, kind) -> None:
    """One Imu stamped sec = 2^31 - 1, or one CarState with dt = 1e300 (was: no RideQuality until restart)."""
    pub, got = imu_link
    rec = trips(1)
    if kind == 'imu':
        node = start_node('hsehv_analysis', 'analyser')
        wait_subscribed(rclpy_node, pub)
        publish_imu(pub, rec, rate=FAST, poison_at=1500)
    else:
        from hsehv_msgs.msg import CarState

        from hsehv_ros.qos import STREAM_QOS

        node = start_node(
            'hsehv_analysis', 'analyser', '--ros-args', '-p', 'type:=car_state', '-p', 'topic:=car/state'
        )
        cpub = rclpy_node.create_publisher(CarState, 'car/state', STREAM_QOS)
        wait_subscribed(rclpy_node, cpub)
        ns = np.round(rec.times * 1e9).astype(np.int64)
        start = time.monotonic()
        for s in range(0, len(rec), 10):
            lag = start + s / FAST - time.monotonic()
            if lag > 0:
                time.sleep(lag)
            if s == 1500:
                bad = CarState(dt=1e300, trip_id=7, trip_samples=len(rec), first_sequence=s)
                bad.header.stamp.sec, bad.header.stamp.nanosec = divmod(int(ns[s]), 1_000_000_000)
                bad.floor_acceleration = [0.0] * 10
                bad.car_acceleration = [0.0] * 10
                publish(cpub, bad)
            m = CarState(dt=1.0 / FS, trip_id=7, trip_samples=len(rec), first_sequence=s)
            m.header.stamp.sec, m.header.stamp.nanosec = divmod(int(ns[s]), 1_000_000_000)
            m.floor_acceleration = rec.y[s : s + 10].tolist()
            m.car_acceleration = rec.z[s : s + 10].tolist()
            publish(cpub, m)
    assert rclpy_node.spin_until(lambda: bool(got), 60), node.output()
    ref = analyse(
        rec if kind == 'imu' else Recording(rec.times, 0 * rec.x, rec.y, rec.z, sample_rate=FS), NODE_OPTIONS
    )[0]
    same(got[0], ref)
    assert got[0].samples_dropped >= 1


def test_mid_trip_join_then_the_next_trip_right(start_node, rclpy_node, imu_link) -> None:
    """Started during the acceleration (was: baseline from the first 0.5 s, v_max 27 m/s for every trip)."""
    pub, got = imu_link
    rec = trips(2)
    split = int(np.searchsorted(rec.times, rec.times[0] + 19.0 - 0.5e-3))  # trip 2's rest begins at 19 s
    node = start_node('hsehv_analysis', 'analyser', '--ros-args', '-p', 'timeout:=1.0')
    wait_subscribed(rclpy_node, pub)
    publish_imu(pub, part(rec, 3300, split), rate=FAST)  # from inside the acceleration of trip 1
    # the simulator falls silent between trips: after its timeout (1 s) the analyser reports the run
    # (or has reported it already: it sees the rest level was wrong at trip 1's deceleration) and
    # starts afresh
    assert rclpy_node.spin_until(lambda: bool(got) and 'no samples for' in node.output(), 60), node.output()
    publish_imu(pub, part(rec, split), rate=FAST)
    assert rclpy_node.spin_until(lambda: len(got) >= 2, 60), node.output()
    assert not got[0].complete
    assert any('mid' in w or 'travel' in w or 'moving' in w for w in got[0].warnings), got[0].warnings
    same(got[1], analyse(part(rec, split), NODE_OPTIONS)[0])
    assert len(got) == 2


def test_fifo_refused_at_once_and_the_next_request_answered(start_node, rclpy_node, tmp_path) -> None:
    """A FIFO never opened (was: no answer ever, and every later request hung too)."""
    from hsehv_msgs.srv import AnalyseBag

    fifo = tmp_path / 'trip.mcap'
    os.mkfifo(fifo)
    folder = tmp_path / 'bag_with_fifo'
    folder.mkdir()
    os.mkfifo(folder / 'bag_0.mcap')
    good = tmp_path / 'good'
    write_bag(good, trips(1, fs=256.0))
    start_node('hsehv_analysis', 'analyser')
    client = rclpy_node.create_client(AnalyseBag, 'analyser/analyse_bag')
    assert client.wait_for_service(timeout_sec=60)
    for path in (fifo, folder):
        reply = call(rclpy_node, client, AnalyseBag.Request(path=str(path)), 30)
        assert not reply.success
        assert 'FIFO' in reply.message and '\n' not in reply.message
    secret = tmp_path / 'secret.yaml'
    secret.write_text('password: hunter2\n')
    reply = call(rclpy_node, client, AnalyseBag.Request(path=str(good), limit_preset=str(secret)), 30)
    assert not reply.success and 'hunter2' not in reply.message
    reply = call(rclpy_node, client, AnalyseBag.Request(path=str(good)), 120)
    assert reply.success, reply.message
    assert len(reply.runs) == 1 and reply.runs[0].complete


def test_second_concurrent_bag_request_refused(start_node, rclpy_node, big_bag) -> None:
    """One bag at a time, others refused with the reason (was: queued behind the first, silently)."""
    from hsehv_msgs.srv import AnalyseBag

    start_node('hsehv_analysis', 'analyser')
    client = rclpy_node.create_client(AnalyseBag, 'analyser/analyse_bag')
    assert client.wait_for_service(timeout_sec=60)
    first = client.call_async(AnalyseBag.Request(path=str(big_bag)))
    time.sleep(1.0)
    second = client.call_async(AnalyseBag.Request(path=str(big_bag)))
    assert rclpy_node.spin_until(second.done, 60)
    first_pending = not first.done()
    assert not second.result().success
    assert 'busy' in second.result().message
    assert first_pending, 'the first request finished before the second arrived: make the bag larger'
    assert rclpy_node.spin_until(first.done, 300)
    assert first.result().success, first.result().message


# issue 19: one warm bag worker


def worker_lines(node) -> tuple[list[int], list[int]]:
    """(pids of the bag workers started, pids that served requests), from the node's log."""
    import re

    out = node.output()
    started = [int(m) for m in re.findall(r'bag worker started \(pid (\d+)', out)]
    served = [int(m) for m in re.findall(r'bag request served by worker pid (\d+)', out)]
    return started, served


def wait_worker(rclpy_node, node, count: int = 1) -> list[int]:
    assert rclpy_node.spin_until(lambda: len(worker_lines(node)[0]) >= count, 60), node.output()
    return worker_lines(node)[0]


def test_bad_path_refused_without_a_process_good_calls_share_one_worker(
    start_node, rclpy_node, tmp_path
) -> None:
    """A refused request starts no process; two good ones are served by one warm worker (was: a new
    interpreter for every request, about 2 s each)."""
    from hsehv_msgs.srv import AnalyseBag

    good = tmp_path / 'good'
    write_bag(good, trips(1, fs=256.0))
    node = start_node('hsehv_analysis', 'analyser')
    client = rclpy_node.create_client(AnalyseBag, 'analyser/analyse_bag')
    assert client.wait_for_service(timeout_sec=60)
    (first,) = wait_worker(rclpy_node, node)  # started with the node, warm before the first request
    for bad in (tmp_path / 'missing', tmp_path):
        reply = call(rclpy_node, client, AnalyseBag.Request(path=str(bad)), 60)
        assert not reply.success and reply.message
    for _ in range(2):
        reply = call(rclpy_node, client, AnalyseBag.Request(path=str(good)), 120)
        assert reply.success, reply.message
        assert len(reply.runs) == 1
    started, served = worker_lines(node)
    assert started == [first], node.output()  # no process for the refused requests, none for the second
    assert served == [first, first]


def test_worker_killed_between_calls_is_replaced(start_node, rclpy_node, tmp_path) -> None:
    from hsehv_msgs.srv import AnalyseBag

    good = tmp_path / 'good'
    write_bag(good, trips(1, fs=256.0))
    node = start_node('hsehv_analysis', 'analyser')
    client = rclpy_node.create_client(AnalyseBag, 'analyser/analyse_bag')
    assert client.wait_for_service(timeout_sec=60)
    (first,) = wait_worker(rclpy_node, node)
    os.kill(first, signal.SIGKILL)
    reply = call(rclpy_node, client, AnalyseBag.Request(path=str(good)), 120)
    assert reply.success, reply.message
    assert len(reply.runs) == 1
    started, served = worker_lines(node)
    assert len(started) == 2 and started[0] == first and served == [started[1]], node.output()
    assert not Path(f'/proc/{first}').exists(), 'the killed worker was not reaped'


def test_request_over_budget_kills_the_worker_and_the_node_goes_on(start_node, rclpy_node, big_bag) -> None:
    from hsehv_msgs.srv import AnalyseBag

    node = start_node('hsehv_analysis', 'analyser', '--ros-args', '-p', 'bag_timeout:=1.0')
    client = rclpy_node.create_client(AnalyseBag, 'analyser/analyse_bag')
    assert client.wait_for_service(timeout_sec=60)
    (first,) = wait_worker(rclpy_node, node)
    reply = call(rclpy_node, client, AnalyseBag.Request(path=str(big_bag)), 120)
    assert not reply.success
    assert reply.message == 'bag analysis took longer than 1 s: stopped'
    assert not Path(f'/proc/{first}').exists(), 'the worker over budget still runs'
    started = wait_worker(rclpy_node, node, 2)
    assert started[1] != first  # a new one, warm for the next request
    assert node.proc.poll() is None
    assert f'bag worker pid {first} killed' in node.output()


# issue 9 for this node: parameters and a clean stop


@pytest.mark.parametrize(
    'override,expect',
    [
        ('reliability:=sometimes', 'reliability'),
        ('type:=magnetometer', 'type'),
        ('sample_rate:=-5.0', 'sample_rate'),
        ('timeout:=soon', 'timeout'),
        ('limit_preset:=no_such_preset', 'limit preset'),
        ('axes:=x,x,z', 'axis'),
    ],
)
def test_bad_parameter_exits_2_with_one_line(executable, ros_env_for, override, expect) -> None:
    exe = executable('hsehv_analysis', 'analyser')
    proc = subprocess.run(
        [str(exe), '--ros-args', '-p', override], env=ros_env_for, capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 2, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith('analyser: ') and expect in lines[0], proc.stderr
    assert 'Traceback' not in proc.stdout + proc.stderr


def test_integer_for_float_accepted_and_unknown_name_warned(start_node, rclpy_node, imu_link) -> None:
    pub, _ = imu_link
    node = start_node('hsehv_analysis', 'analyser', '--ros-args', '-p', 'timeout:=2', '-p', 'still_tme:=1.0')
    wait_subscribed(rclpy_node, pub)
    assert rclpy_node.spin_until(lambda: 'unknown parameter still_tme' in node.output(), 30), node.output()
    assert 'still_time' in node.output()
    assert node.proc.poll() is None


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
@pytest.mark.parametrize('busy', [False, True])
def test_clean_stop_on_a_signal_sent_twice(start_node, rclpy_node, imu_link, sig, busy) -> None:
    pub, _ = imu_link
    node = start_node('hsehv_analysis', 'analyser')
    wait_subscribed(rclpy_node, pub)
    if busy:
        rec = trips(1, cruise=30.0)
        import threading

        stop = threading.Event()
        feeder = threading.Thread(target=publish_imu, args=(pub, rec), kwargs={'stop': stop}, daemon=True)
        feeder.start()
        time.sleep(1.0)
    node.proc.send_signal(sig)
    time.sleep(0.1)
    if node.proc.poll() is None:
        node.proc.send_signal(sig)
    start = time.monotonic()
    rc = node.proc.wait(30)
    stopped_in = time.monotonic() - start
    out = node.output()
    if busy:
        stop.set()
        feeder.join(30)
    assert rc == 0, out
    assert 'Traceback' not in out and 'RuntimeError' not in out, out
    print(f'stopped {stopped_in:.2f} s after the second signal')
    assert math.isfinite(stopped_in)


# issue 16 for this node: drops said, a mixed stream not a ride


def test_imu_with_zero_stamps_is_counted_and_said(start_node, rclpy_node, imu_link) -> None:
    """Imu whose header.stamp is never set (was: no RideQuality and no log line at all)."""
    pub, got = imu_link
    rec = trips(1)
    node = start_node('hsehv_analysis', 'analyser')
    wait_subscribed(rclpy_node, pub)
    zero = Recording(0.0 * rec.times[:2000], rec.x[:2000], rec.y[:2000], rec.z[:2000], sample_rate=FS)
    publish_imu(pub, zero, rate=FAST)
    said = 'dropped since the last report'
    out = node.output
    assert rclpy_node.spin_until(lambda: said in out() and 'no sample analysed' in out(), 60), out()
    assert not got


def test_two_publishers_on_car_imu_is_not_complete(start_node, rclpy_node, imu_link) -> None:
    """Two sources on car/imu, interleaved (was: 17,180 duplicates dropped, the run still complete)."""
    from sensor_msgs.msg import Imu

    from hsehv_ros.qos import STREAM_QOS

    pub, got = imu_link
    other = rclpy_node.create_publisher(Imu, 'car/imu', STREAM_QOS)
    rec = trips(1)
    node = start_node('hsehv_analysis', 'analyser', '--ros-args', '-p', 'timeout:=1.0')
    wait_subscribed(rclpy_node, pub)
    assert rclpy_node.spin_until(lambda: other.get_subscription_count() > 0, 60)
    ns = np.round(rec.times * 1e9).astype(np.int64)
    msg = Imu()
    start = time.monotonic()
    for i in range(len(rec)):
        lag = start + i / FAST - time.monotonic()
        if lag > 0:
            time.sleep(lag)
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(ns[i]), 1_000_000_000)
        msg.linear_acceleration.x, msg.linear_acceleration.z = float(rec.x[i]), float(rec.z[i])
        msg.linear_acceleration.y = float(rec.y[i])
        publish(pub, msg)
        msg.linear_acceleration.y = float(rec.y[i]) * 1.5  # the other car
        publish(other, msg)
    assert rclpy_node.spin_until(lambda: bool(got), 60), node.output()
    assert not any(r.complete for r in got)
    assert all(any('mixed from two sources' in w for w in r.warnings) for r in got), [r.warnings for r in got]
    assert rclpy_node.spin_until(lambda: 'mixed from two sources' in node.output(), 30), node.output()


def test_started_during_an_acceleration_then_the_next_trip_right(start_node, rclpy_node, imu_link) -> None:
    """Started 1 s into trip A's acceleration, 8 s of rest, trip B, one stream without a silence
    (was: A's tail and B merged, 25 m/s, and a piece of B with y -32.6 %, both incomplete)."""
    pub, got = imu_link
    motion = {'fs': FS, 'v': 7.0, 'a': 1.0, 'j': 1.5, 'cruise': 6.6}  # the simulator's default trip
    a = trip(pre=2.0, post=4.0, seed=1, **motion).recording
    b = trip(pre=4.0, post=3.0, seed=2, **{**motion, 'v': -7.0}).recording
    k = int(3.0 * FS)  # 1 s into A's acceleration
    t = 100.0 + np.arange(len(a) - k + len(b)) / FS
    t = np.round(t * 1e9).astype(np.int64) * 1e-9
    x, y, z = (np.concatenate([getattr(a, c)[k:], getattr(b, c)]) for c in 'xyz')
    stream = Recording(t, x, y, z + 9.80665, sample_rate=FS)
    alone = part(stream, len(a) - k)
    node = start_node('hsehv_analysis', 'analyser')
    wait_subscribed(rclpy_node, pub)
    publish_imu(pub, stream, rate=FAST)
    assert rclpy_node.spin_until(lambda: len(got) >= 2, 120), node.output()
    ref = analyse(alone, NODE_OPTIONS)[0]
    assert ref.complete
    assert not got[0].complete
    run = got[1]
    assert run.complete, run.warnings
    assert run.v_max == pytest.approx(ref.motion.v_max, rel=0.02)
    assert run.y.max_peak_to_peak == pytest.approx(ref.vibration['y'].pp.max_pkpk, rel=0.02)
    time.sleep(3.0)  # the silence after B: nothing more
    assert len(got) == 2


def test_a_tool_that_joins_after_the_trip_gets_its_report(start_node, rclpy_node, imu_link) -> None:
    """ride_quality keeps its last reports for late joiners (a dashboard, ``ros2 topic echo`` started
    after the ride) and still reaches volatile subscribers (was: volatile, so a transient-local
    subscriber was incompatible and a late one got nothing)."""
    from hsehv_msgs.msg import RideQuality
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    pub, got = imu_link
    rec = trips(2)
    node = start_node('hsehv_analysis', 'analyser', '--ros-args', '-p', 'timeout:=1.0')
    wait_subscribed(rclpy_node, pub)
    publish_imu(pub, rec, rate=FAST)
    assert rclpy_node.spin_until(lambda: len(got) >= 2, 120), node.output()
    late: list = []
    qos = QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=10,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )
    rclpy_node.create_subscription(RideQuality, 'ride_quality', late.append, qos)
    assert rclpy_node.spin_until(lambda: len(late) >= 2, 30), 'a late subscriber got no report'
    assert [(m.header.stamp.sec, m.header.stamp.nanosec) for m in late] == [
        (m.header.stamp.sec, m.header.stamp.nanosec) for m in got
    ]
    assert [m.y.max_peak_to_peak for m in late] == [m.y.max_peak_to_peak for m in got]
