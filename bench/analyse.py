"""Benchmark of hsehv_analysis on long MCAP and sqlite3 bags; prints ONE JSON object.

A 3-axis, 512 Hz recording with trips (default 1 hour, 100 trips; --quick: 6 minutes, 10 trips)
is generated into a temporary MCAP bag and the same into an sqlite3 bag. On each, in one run and
alternately (raw, analysis, raw, analysis; the faster of each pair of runs is taken, so that a
burst of other work on a shared machine counts against neither), each in a child process:

- ``raw``: rosbags' plain iteration over the bag's messages (``Reader.messages()``, no decoding):
  messages per second;
- ``analysis``: what ``python -m hsehv_analysis`` does with the bag (``BagSource`` + ``iter_runs``):
  samples per second, timed from after the imports (start-up excluded), and also over the whole
  child process (interpreter start and imports included).

``ratio_to_raw_iteration`` = hsehv's samples per second / rosbags' raw-iteration messages per
second on the same bag (1 sample = 1 Imu message): above 1, hsehv analyses faster than rosbags
alone iterates. ``ratio_to_raw_iteration_with_startup`` the same with hsehv's start-up counted,
``ratio_to_raw_iteration_cpu`` from the two processes' CPU times (less sensitive to other load).
Each analysis is also split in two (a third kind of child, ``parts``): ``reading_s``, the bag read
into the library's sample chunks (kept in memory), and ``numerics_s``, run detection and the ISO
analysis of those chunks; ``ratio_ceiling_if_reading_took_no_time`` = samples / ``numerics_s`` /
rosbags' rate, the ratio no reader can take the analysis past.
Peak RSS of the analysis (in its child process) against the arrays of the longest run (3 axes +
times, float64) times 3 plus a stated constant (the peak RSS of analysing a one-trip bag).

Live (unless --no-live), into the installed analyser node, each probe a fresh node:

- 1 kHz Imu trips published in real time for --live-seconds (600; --quick: 60) with a CPU-burning
  process beside the analyser: ``live_dropped`` = samples published but not taken by the node
  (its intake count at stop) plus samples missing or dropped in its runs (its own accounting);
  ``report_latency_s`` = worst delay of a RideQuality after the car stopped, net of the stillness
  time that defines the end of a run.
- ``live_max_lossless_rate_hz``: the highest Imu rate at which every sample was taken and every
  trip reported complete with nothing missing, for --rate-seconds per probe (60; --quick: 10, at
  least one whole trip), doubling from 1 kHz, then bisection to 10 %. ``live_publisher_max_rate_hz``
  is what this machine's Python publisher reached: beyond it no rate can be tested
  (``live_first_rate_not_reached_hz``: the first rate it fell short of while nothing was lost;
  ``live_first_lossy_rate_hz``: the first rate at which something was).

Needs the built workspace; runs in a private network namespace where possible.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / 'src' / 'hsehv_analysis'
sys.path[:0] = [str(SRC), str(SRC.parent / 'hsehv_core')]


def generate(path: Path, hours: float, trips: int, fs: float, storage: str = 'mcap') -> tuple[int, float]:
    import numpy as np

    from hsehv_analysis.recordings.bagwriter import AccelBagWriter
    from hsehv_analysis.recordings.synthetic import trip

    total = hours * 3600.0
    period = total / trips
    n_total = 0
    longest = 0.0
    t0 = 0.0
    rng = np.random.default_rng(0)
    with AccelBagWriter(path, storage=storage) as w:
        for k in range(trips):
            tr = trip(
                fs=fs,
                v=float(rng.choice([2.5, -2.5, 4.0, -4.0])),
                cruise=float(rng.uniform(2, 10)),
                pre=1.0,
                post=1.0,
                seed=k,
            )
            r = tr.recording
            rest = int(period * fs) - len(r)
            longest = max(longest, r.duration)
            n = len(r) + max(rest, 0)
            t = t0 + np.arange(n) / fs
            z = np.concatenate([r.z, 0.002 * rng.standard_normal(max(rest, 0))])
            x = np.concatenate([r.x, 0.002 * rng.standard_normal(max(rest, 0))])
            y = np.concatenate([r.y, 0.002 * rng.standard_normal(max(rest, 0))])
            for s in range(0, n, 65536):
                w.write(t[s : s + 65536], x[s : s + 65536], y[s : s + 65536], z[s : s + 65536])
            n_total += n
            t0 = t[-1] + 1 / fs
    return n_total, longest


def _peak_rss_mb() -> float:
    """This process image's peak RSS [MB] (VmHWM; ru_maxrss would carry the parent's over the exec)."""
    with open('/proc/self/status') as f:
        return next(int(ln.split()[1]) for ln in f if ln.startswith('VmHWM')) / 1024


def child(mode: str, bag: str) -> None:
    import numpy  # noqa: F401
    import scipy.signal  # noqa: F401
    from rosbags.rosbag2 import Reader

    from hsehv_analysis.iso.analysis import iter_runs
    from hsehv_analysis.recordings.bagreader import BagSource

    base = _peak_rss_mb()
    t, c = time.perf_counter(), time.process_time()
    runs = count = 0
    if mode == 'raw':
        with Reader(bag) as r:
            for _ in r.messages():
                count += 1
    elif mode == 'parts':
        chunks = list(BagSource(Path(bag)).chunks())
        read_s, read_cpu = time.perf_counter() - t, time.process_time() - c
        t, c = time.perf_counter(), time.process_time()
        runs = sum(1 for _ in iter_runs(chunks))
        numerics_s, numerics_cpu = time.perf_counter() - t, time.process_time() - c
        print(
            json.dumps(
                {
                    'read_s': read_s,
                    'read_cpu': read_cpu,
                    'numerics_s': numerics_s,
                    'numerics_cpu': numerics_cpu,
                    'runs': runs,
                }
            )
        )
        return
    else:
        for _ in iter_runs(BagSource(Path(bag)).chunks()):
            runs += 1
    dt, cpu = time.perf_counter() - t, time.process_time() - c
    peak = _peak_rss_mb()
    print(
        json.dumps(
            {
                'time': dt,
                'cpu': cpu,
                'runs': runs,
                'messages': count,
                'base_rss_mb': base,
                'peak_rss_mb': peak,
            }
        )
    )


def run_child(mode: str, bag: Path) -> dict:
    """One child run; ``whole_s``: its wall time from start to exit (start-up included)."""
    t = time.perf_counter()
    out = subprocess.run(
        [sys.executable, __file__, '--child', mode, str(bag)], capture_output=True, text=True, check=True
    )
    doc = json.loads(out.stdout)
    doc['whole_s'] = time.perf_counter() - t
    return doc


def bench_storage(bag: Path, n: int) -> dict:
    """Raw iteration and analysis of one bag, alternately, twice each; the faster run of each kind."""
    raws, anas, parts = [], [], []
    for _ in range(2):
        raws.append(run_child('raw', bag))
        anas.append(run_child('analyse', bag))
        parts.append(run_child('parts', bag))
    raw = min(raws, key=lambda d: d['time'])
    read_s = min(d['read_s'] for d in parts)
    numerics_s = min(d['numerics_s'] for d in parts)
    ana = min(anas, key=lambda d: d['time'])
    whole = min(d['whole_s'] for d in anas)
    raw_rate = raw['messages'] / raw['time']
    return {
        'messages': raw['messages'],
        'runs_found': ana['runs'],
        'raw_iteration_s': round(raw['time'], 2),
        'raw_messages_per_second': round(raw_rate),
        'analysis_s': round(ana['time'], 2),
        'analysis_with_startup_s': round(whole, 2),
        'samples_per_second': round(n / ana['time']),
        'samples_per_second_with_startup': round(n / whole),
        'ratio_to_raw_iteration': round(n / ana['time'] / raw_rate, 2),
        'ratio_to_raw_iteration_with_startup': round(n / whole / raw_rate, 2),
        'ratio_to_raw_iteration_cpu': round(n / ana['cpu'] / (raw['messages'] / raw['cpu']), 2),
        'reading_s': round(read_s, 2),
        'numerics_s': round(numerics_s, 2),
        'ratio_ceiling_if_reading_took_no_time': round(n / numerics_s / raw_rate, 2),
        'peak_rss_mb': round(ana['peak_rss_mb'], 1),
        'rss_after_imports_mb': round(ana['base_rss_mb'], 1),
    }


LIVE_STILL_S = 1.0
"""The analyser's still_time (config/analyser.yaml, the library's SegmenterOptions.still_s): a run
can only be declared over this long after the car stops."""


class LiveRig:
    """One rclpy node in this process that publishes car/imu (stream QoS) and collects RideQuality."""

    def __init__(self) -> None:
        import threading

        import rclpy
        from hsehv_msgs.msg import RideQuality
        from rclpy.executors import SingleThreadedExecutor
        from sensor_msgs.msg import Imu

        from hsehv_ros.qos import STREAM_QOS

        rclpy.init()
        self.node = rclpy.create_node('bench_live')
        self.pub = self.node.create_publisher(Imu, 'car/imu', STREAM_QOS)
        self.got: list = []
        self.node.create_subscription(
            RideQuality, 'ride_quality', lambda m: self.got.append((time.monotonic(), m)), 100
        )
        self.ex = SingleThreadedExecutor()
        self.ex.add_node(self.node)
        threading.Thread(target=self.ex.spin, daemon=True).start()
        self.msg = Imu()

    def close(self) -> None:
        import rclpy

        self.ex.shutdown()
        self.node.destroy_node()
        rclpy.shutdown()

    def publish(self, ns: int, x: float, y: float, z: float) -> int:
        """Publish one sample; wait while the reliable writer is back-pressured. Return the retries."""
        from rclpy._rclpy_pybind11 import RCLError

        m = self.msg
        m.header.stamp.sec, m.header.stamp.nanosec = divmod(ns, 1_000_000_000)
        m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z = x, y, z
        for retry in range(100000):
            try:
                self.pub.publish(m)
                return retry
            except RCLError:
                time.sleep(0.001)
        raise RuntimeError('publisher blocked for 100 s')


def live_probe(rig: LiveRig, seconds: float, rate: float, *, burn: bool = False, pace: bool = True) -> dict:
    """Trips at ``rate`` Hz for ``seconds`` into a fresh analyser; what it took, missed and reported."""
    import re

    import numpy as np

    from hsehv_analysis.recordings.synthetic import trip

    repo = Path(__file__).resolve().parents[1]
    env = dict(
        os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', ROS_LOG_DIR=str(repo / 'log' / 'ros-bench')
    )
    exe = repo / 'install' / 'hsehv_analysis' / 'lib' / 'hsehv_analysis' / 'analyser'
    args = ['--ros-args', '-p', f'sample_rate:={rate}', '-p', f'still_time:={LIVE_STILL_S}']
    proc = subprocess.Popen(
        [str(exe), *args], env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    burner = subprocess.Popen([sys.executable, '-c', 'while True: pass']) if burn else None
    try:
        rig.got.clear()
        end = time.monotonic() + 60
        while rig.pub.get_subscription_count() == 0 and time.monotonic() < end:
            time.sleep(0.05)
        time.sleep(1.0)
        t0, published, retries, stop_wall, k = 10.0, 0, 0, {}, 0
        wall0 = time.monotonic()
        while t0 - 10.0 < seconds:
            tr = trip(fs=rate, v=2.5, cruise=6.0, pre=3.0, post=3.0, t_start=t0, seed=k)
            rec = tr.recording
            ns = np.round(rec.times * 1e9).astype(np.int64)
            stop_stamp = rec.times[0] + tr.boundaries[3]
            stop_i = int(np.searchsorted(rec.times, stop_stamp))
            for i in range(len(rec)):
                if pace and i % 16 == 0:
                    lag = wall0 + (rec.times[i] - 10.0) - time.monotonic()
                    if lag > 0:
                        time.sleep(lag)
                retries += rig.publish(int(ns[i]), float(rec.x[i]), float(rec.y[i]), float(rec.z[i]))
                published += 1
                if i == stop_i:
                    stop_wall[k] = time.monotonic()
            t0 = rec.times[-1] + 1.0 / rate
            k += 1
        sent_s = time.monotonic() - wall0
        end = time.monotonic() + 120
        while len(rig.got) < k and time.monotonic() < end:
            time.sleep(0.1)
        # the analysis may lag the intake at high rates: give it twice that lag to take the rest
        lag = max(
            (wall - max([w for w in stop_wall.values() if w <= wall], default=wall) for wall, _ in rig.got),
            default=0.0,
        )
        time.sleep(2.0 + 2.0 * lag)
    finally:
        if burner is not None:
            burner.kill()
            burner.wait()
        proc.send_signal(2)
        log = proc.communicate(timeout=60)[0]
    (repo / 'log').mkdir(exist_ok=True)
    (repo / 'log' / f'bench-live-analyser-{int(rate)}.log').write_text(log)
    taken = re.findall(r'stopped; (\d+) messages taken, (\d+) dropped', log)
    runs = [m for _, m in rig.got]
    latencies = []
    for wall, _ in rig.got:
        stops = [w for w in stop_wall.values() if w <= wall]
        if stops:
            latencies.append(wall - max(stops) - LIVE_STILL_S)
    return {
        'rate_hz': rate,
        'seconds': round(sent_s, 1),
        'trips': k,
        'published': published,
        'publisher_rate_hz': round(published / sent_s),
        'back_pressure_waits': retries,
        'taken': int(taken[0][0]) if taken else None,
        'dropped': int(taken[0][1]) if taken else None,
        'reports': len(runs),
        'complete': sum(m.complete for m in runs),
        'missing': sum(int(m.samples_missing) for m in runs),
        'dropped_in_runs': sum(int(m.samples_dropped) for m in runs),
        'latency_s': round(max(latencies), 3) if latencies else None,
    }


def lossless(probe: dict) -> bool:
    """Every sample taken, every trip reported complete, nothing missing or dropped."""
    return (
        probe['taken'] == probe['published']
        and probe['reports'] == probe['trips']
        and probe['complete'] == probe['trips']
        and probe['missing'] == 0
        and probe['dropped'] == 0
    )


def bench_max_rate(rig: LiveRig, seconds: float, *, low: float = 1000.0, high: float = 64000.0) -> dict:
    """Highest Imu rate taken with zero loss for ``seconds``: doubling from ``low``, then bisection
    to 10 %. The rate is what this machine's Python publisher reached (it is paced, and it is also
    a limit: ``live_publisher_max_rate_hz``). Above the highest rate proven, the lowest rate that was
    lossy (``live_first_lossy_rate_hz``) or that the publisher did not reach within 5 % while nothing
    was lost (``live_first_rate_not_reached_hz``); the other is None."""
    probes = []
    good, bad = None, None
    lossy = False
    rate = low
    while rate <= high:
        p = live_probe(rig, seconds, rate)
        probes.append(p)
        if lossless(p) and p['publisher_rate_hz'] >= 0.95 * rate:
            good = rate
            rate *= 2
        else:
            bad, lossy = rate, not lossless(p)
            break
    while good is not None and bad is not None and bad / good > 1.1:
        rate = round((good * bad) ** 0.5)
        p = live_probe(rig, seconds, rate)
        probes.append(p)
        if lossless(p) and p['publisher_rate_hz'] >= 0.95 * rate:
            good = rate
        else:
            bad, lossy = rate, not lossless(p)
    return {
        'live_max_lossless_rate_hz': good,
        'live_first_lossy_rate_hz': bad if lossy else None,
        'live_first_rate_not_reached_hz': None if lossy else bad,
        'live_publisher_max_rate_hz': max(p['publisher_rate_hz'] for p in probes),
        'live_rate_probes': probes,
    }


def bench_live(seconds: float, rate_seconds: float) -> dict:
    """1 kHz in real time for ``seconds`` with another core busy; then the highest lossless rate."""
    rig = LiveRig()
    try:
        base = live_probe(rig, seconds, 1000.0, burn=True)
        out = {
            'live_seconds': base['seconds'],
            'live_rate_hz': 1000.0,
            'live_trips': base['trips'],
            'live_published': base['published'],
            'live_taken': base['taken'],
            'live_reports': base['reports'],
            'live_complete': base['complete'],
            'live_dropped': (base['published'] - (base['taken'] or 0))
            + base['missing']
            + base['dropped_in_runs'],
            'live_missing_in_runs': base['missing'],
            'report_latency_s': base['latency_s'],
            'report_latency_note': f'after the stop plus the {LIVE_STILL_S} s stillness that ends a run, '
            'with a CPU-burning process beside the analyser',
        }
        out.update(bench_max_rate(rig, rate_seconds))
        return out
    finally:
        rig.close()


def main() -> None:
    ap = argparse.ArgumentParser(description='hsehv_analysis benchmarks (one JSON object)')
    ap.add_argument('--quick', action='store_true', help='0.1 h bag, 60 s live')
    ap.add_argument(
        '--live-seconds', type=float, help='length of the live benchmark [s] (default 600, quick 60)'
    )
    ap.add_argument('--rate-seconds', type=float, help='length of each rate probe [s] (default 60, quick 10)')
    ap.add_argument('--no-live', action='store_true', help='skip the live node benchmark')
    ap.add_argument('--child', nargs=2)
    args = ap.parse_args()
    if args.child:
        child(*args.child)
        return
    live = (
        None
        if args.no_live
        else bench_live(
            args.live_seconds or (60.0 if args.quick else 600.0),
            args.rate_seconds or (10.0 if args.quick else 60.0),
        )
    )
    hours, trips = (0.1, 10) if args.quick else (1.0, 100)
    fs = 512.0
    with tempfile.TemporaryDirectory() as d:
        t = time.perf_counter()
        stores = {}
        for storage in ('mcap', 'sqlite3'):
            bag = Path(d) / storage
            n, longest = generate(bag, hours, trips, fs, storage)
            stores[storage] = bench_storage(bag, n)
            shutil.rmtree(bag)
        total_s = time.perf_counter() - t
        # The stated constant: the peak RSS of analysing a one-trip bag of the same kind (imports,
        # reader and chunk buffers, FFT workspace, one run); the long bag may only add run arrays.
        small = Path(d) / 'small'
        generate(small, 0.02, 1, fs)
        one = run_child('analyse', small)
    run_mb = (longest + 2 * 4.0) * fs * 4 * 8 / 2**20
    mcap = stores['mcap']
    print(
        json.dumps(
            {
                'samples': n,
                'duration_s': hours * 3600,
                'trips': trips,
                'runs_found': mcap['runs_found'],
                'ratio_to_raw_iteration': {k: v['ratio_to_raw_iteration'] for k, v in stores.items()},
                'ratio_to_raw_iteration_with_startup': {
                    k: v['ratio_to_raw_iteration_with_startup'] for k, v in stores.items()
                },
                'ratio_to_raw_iteration_cpu': {k: v['ratio_to_raw_iteration_cpu'] for k, v in stores.items()},
                'samples_per_second': mcap['samples_per_second'],
                'peak_rss_mb': max(v['peak_rss_mb'] for v in stores.values()),
                'rss_constant_mb': round(one['peak_rss_mb'], 1),
                'rss_constant_is': 'peak RSS of analysing a one-trip bag of the same kind',
                'longest_run_arrays_mb': round(run_mb, 2),
                'rss_target_mb': round(3 * run_mb + one['peak_rss_mb'], 1),
                'storages': stores,
                'generate_and_measure_s': round(total_s, 1),
                'load_average': os.getloadavg(),
                'note': 'raw = rosbags Reader.messages() without decoding; analysis = BagSource + iter_runs '
                '(bulk MCAP/sqlite3 reading, numpy decoding); alternate runs, the faster of two each',
                **(live or {}),
            }
        )
    )


if __name__ == '__main__':
    if os.environ.get('HSEHV_NETNS') != '1' and '--no-live' not in sys.argv and '--child' not in sys.argv:
        os.execvp(
            'bash',
            [
                'bash',
                str(Path(__file__).resolve().parents[1] / 'scripts' / 'in-netns.sh'),
                sys.executable,
                *sys.argv,
            ],
        )
    main()
