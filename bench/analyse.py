"""Benchmark of hsehv_analysis on a long MCAP bag; prints ONE JSON object.

A 3-axis, 512 Hz recording with trips (default 1 hour, 100 trips; --quick: 6 minutes, 10 trips)
is generated into a temporary bag. Measured: analysis time and samples/s, the time to only read
and decode the same bag (rosbags Reader + Typestore.deserialize_cdr per message, the plain
rosbags way), their ratio, and the analysis' peak RSS (in a child process) against the arrays of
the longest run (3 axes + times, float64) times 3 plus a stated constant (interpreter + numpy +
scipy + rosbags, measured as the RSS of the child after the imports).
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / 'src' / 'hsehv_analysis'
sys.path.insert(0, str(SRC))


def generate(path: Path, hours: float, trips: int, fs: float) -> tuple[int, float]:
    import numpy as np

    from hsehv_analysis.bagio import AccelBagWriter
    from hsehv_analysis.synthetic import trip

    total = hours * 3600.0
    period = total / trips
    n_total = 0
    longest = 0.0
    t0 = 0.0
    rng = np.random.default_rng(0)
    with AccelBagWriter(path, storage='mcap') as w:
        for k in range(trips):
            tr = trip(fs=fs, v=float(rng.choice([2.5, -2.5, 4.0, -4.0])), cruise=float(rng.uniform(2, 10)), pre=1.0, post=1.0, seed=k)
            r = tr.recording
            rest = int(period * fs) - len(r)
            longest = max(longest, r.duration)
            n = len(r) + max(rest, 0)
            t = t0 + np.arange(n) / fs
            z = np.concatenate([r.z, 0.002 * rng.standard_normal(max(rest, 0))])
            x = np.concatenate([r.x, 0.002 * rng.standard_normal(max(rest, 0))])
            y = np.concatenate([r.y, 0.002 * rng.standard_normal(max(rest, 0))])
            for s in range(0, n, 65536):
                w.write(t[s:s + 65536], x[s:s + 65536], y[s:s + 65536], z[s:s + 65536])
            n_total += n
            t0 = t[-1] + 1 / fs
    return n_total, longest


def child(mode: str, bag: str) -> None:
    import numpy  # noqa: F401
    import scipy.signal  # noqa: F401
    from rosbags.rosbag2 import Reader

    from hsehv_analysis.analysis import iter_runs
    from hsehv_analysis.bagio import BagSource, typestore

    base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    t = time.perf_counter()
    runs = 0
    if mode == 'read':
        ts = typestore()
        with Reader(bag) as r:
            for c, _, raw in r.messages():
                ts.deserialize_cdr(raw, c.msgtype)
    else:
        for _ in iter_runs(BagSource(Path(bag)).chunks()):
            runs += 1
    dt = time.perf_counter() - t
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(json.dumps({'time': dt, 'runs': runs, 'base_rss_mb': base, 'peak_rss_mb': peak}))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument('--quick', action='store_true')
    ap.add_argument('--child', nargs=2)
    args = ap.parse_args()
    if args.child:
        child(*args.child)
        return
    hours, trips = (0.1, 10) if args.quick else (1.0, 100)
    fs = 512.0
    with tempfile.TemporaryDirectory() as d:
        bag = Path(d) / 'bench'
        t = time.perf_counter()
        n, longest = generate(bag, hours, trips, fs)
        gen_s = time.perf_counter() - t

        def run(mode: str) -> dict:
            out = subprocess.run([sys.executable, __file__, '--child', mode, str(bag)], capture_output=True, text=True, check=True)
            return json.loads(out.stdout)

        read = run('read')
        ana = run('analyse')
    run_mb = (longest + 2 * 4.0) * fs * 4 * 8 / 2**20
    print(json.dumps({
        'samples': n,
        'duration_s': hours * 3600,
        'trips': trips,
        'runs_found': ana['runs'],
        'generate_s': round(gen_s, 2),
        'bare_read_s': round(read['time'], 2),
        'analysis_s': round(ana['time'], 2),
        'samples_per_second': round(n / ana['time']),
        'ratio_to_bare_read': round(ana['time'] / read['time'], 3),
        'peak_rss_mb': round(ana['peak_rss_mb'], 1),
        'rss_constant_mb': round(ana['base_rss_mb'], 1),
        'longest_run_arrays_mb': round(run_mb, 2),
        'rss_target_mb': round(3 * run_mb + ana['base_rss_mb'], 1),
        'note': 'bare read = rosbags Reader + deserialize_cdr; analysis decodes Imu in numpy batches',
    }))


if __name__ == '__main__':
    main()
