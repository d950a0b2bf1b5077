"""Benchmark: peak memory of ``python -m hsehv_analysis`` on a large CSV; prints ONE JSON object.

A CSV of --rows rows (default 10 million, about 450 MB; --quick: 1 million) is written into a
temporary folder: 1 kHz, time,x,y,z [s, m/s^2], 30 s trips one after the other. The CLI runs on it
in a child process that reports its own peak RSS (``VmHWM``; ``ru_maxrss`` would
carry this process's peak over the exec) and wall time; the same child
after the imports only gives the constant part (interpreter, numpy, scipy). ``rss_per_file_mb``
is the ratio of the peak RSS to the file size: below 1 the file is never held in memory.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / 'src' / 'hsehv_analysis'

CHILD = """
import runpy, sys, time
t0 = time.perf_counter()
if sys.argv[1] == "--imports-only":
    import numpy, scipy.signal, hsehv_analysis.recordings.files  # noqa: F401
    rc = 0
else:
    sys.argv = ["hsehv_analysis", sys.argv[1], "--json"]
    try:
        runpy.run_module("hsehv_analysis", run_name="__main__")
        rc = 0
    except SystemExit as e:
        rc = e.code
rss = int([ln for ln in open("/proc/self/status") if ln.startswith("VmHWM")][0].split()[1])
print("RESULT", rss, rc, time.perf_counter() - t0, file=sys.stderr)
"""


def write_csv(path: Path, rows: int) -> int:
    sys.path[:0] = [str(SRC), str(SRC.parent / 'hsehv_core')]
    import numpy as np

    from hsehv_analysis.recordings.synthetic import trip

    one = trip(fs=1000.0, v=2.0, cruise=15.0, pre=3.0, post=3.0, seed=5).recording
    n = len(one)
    with path.open('w') as f:
        f.write('time,x,y,z\n')
        done = 0
        k = 0
        while done < rows:
            m = min(n, rows - done)
            t = one.times[:m] + k * (one.times[-1] + 1e-3)
            np.savetxt(f, np.column_stack([t, one.x[:m], one.y[:m], one.z[:m]]), fmt='%.6f', delimiter=',')
            done += m
            k += 1
    return k


def child(arg: str) -> tuple[float, int, float, str]:
    env = {'PYTHONPATH': f'{SRC}:{SRC.parent / "hsehv_core"}', 'PATH': '/usr/bin:/bin', 'MPLBACKEND': 'Agg'}
    out = subprocess.run(
        [sys.executable, '-c', CHILD, arg], capture_output=True, text=True, env=env, check=False
    )
    line = [ln for ln in out.stderr.splitlines() if ln.startswith('RESULT')][-1]
    _, kb, rc, wall = line.split()
    return int(kb) / 1024.0, int(rc), float(wall), out.stdout


def main() -> None:
    """Run the benchmark and print its JSON."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--rows', type=int, default=10_000_000)
    ap.add_argument('--quick', action='store_true', help='1 million rows')
    args = ap.parse_args()
    rows = 1_000_000 if args.quick else args.rows
    with tempfile.TemporaryDirectory(prefix='hsehv-csv-') as tmp:
        path = Path(tmp) / 'big.csv'
        t0 = time.perf_counter()
        trips = write_csv(path, rows)
        gen_s = time.perf_counter() - t0
        size_mb = os.path.getsize(path) / 2**20
        base_mb, _, _, _ = child('--imports-only')
        rss_mb, rc, wall, stdout = child(str(path))
        runs = len(json.loads(stdout)['runs']) if rc == 0 else 0
    print(
        json.dumps(
            {
                'rows': rows,
                'file_mb': round(size_mb, 1),
                'trips_written': trips,
                'runs_found': runs,
                'exit_code': rc,
                'peak_rss_mb': round(rss_mb, 1),
                'rss_after_imports_mb': round(base_mb, 1),
                'rss_per_file_mb': round(rss_mb / size_mb, 3),
                'analysis_s': round(wall, 1),
                'rows_per_second': round(rows / wall),
                'generate_s': round(gen_s, 1),
            }
        )
    )


if __name__ == '__main__':
    main()
