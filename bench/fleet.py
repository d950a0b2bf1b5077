"""Benchmark of the fleet analysis and of the design sweep on Dask; prints ONE JSON object.

Fleet: 1,000 recordings (--quick: 100), half EVIMP1 and half MCAP bags, 30 s each at 256 or 512 Hz,
generated with the project's writers (hsehv_analysis.recordings.synthetic, eva.write_evimp1,
bagwriter.write_bag)
into a temporary folder laid out as LIFT/DATE/file. They are analysed by one process (no Dask) and by
a LocalCluster of 2 worker processes (one thread each, 127.0.0.1), both through run_fleet into a
Parquet table; as a control, by a plain pool of 2 processes without Dask
(``speedup_2_processes_without_dask``: what the machine gives two processes at that moment;
``dask_efficiency`` = pool wall / cluster wall). Keys: ``files_per_second`` (one process),
``files_per_second_2_workers``,
``speedup_2_workers`` (one-process wall time / cluster wall time, cluster start excluded; the goal is
>= 1.8 on 2 free cores), ``overhead_per_file_ms`` (the CPU time Dask adds per file: CPU of the two
workers and of the client process, which runs the LocalCluster's scheduler, minus the CPU of the
one-process run, per file; it does not depend on other users' load as wall times do),
``worker_time_not_analysing_per_file_ms`` ((2 x cluster wall - the per-file analysis times measured on
the workers) / files: scheduling, transfers and waiting), and a check that both tables hold the same
numbers.

Sweep: 1e6 designs (--quick: 1e5), a grid of k, c, L at load 0, the paper_pp true model, on the same
2-worker cluster: ``designs_per_second_cluster``; ``designs_per_second_local`` on the first 10 % in this
process, and a bit-for-bit check of those rows against the cluster's.

The machine may be shared: ``load_before``/``load_after`` are the 1-minute load averages and
``cores`` the CPUs this process may use; ratios from one run are what to compare.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
for _p in ('hsehv_core', 'hsehv_analysis', 'hsehv_sim', 'hsehv_opt'):
    sys.path.insert(0, str(ROOT / 'src' / _p))
# Worker processes of the LocalCluster import the packages from the same sources.
os.environ['PYTHONPATH'] = os.pathsep.join(
    [str(ROOT / 'src' / p) for p in ('hsehv_analysis', 'hsehv_sim', 'hsehv_opt')]
    + ([os.environ['PYTHONPATH']] if os.environ.get('PYTHONPATH') else [])
)


def _write(job: tuple[str, int]) -> int:
    from hsehv_analysis.recordings.bagwriter import write_bag
    from hsehv_analysis.recordings.eva import write_evimp1
    from hsehv_analysis.recordings.synthetic import trip

    path, i = job
    fs = 256.0 if i % 4 < 2 else 512.0
    v = 2.5 if i % 2 else -2.5
    rec = trip(
        fs=fs,
        v=v,
        cruise=15.0,
        pre=5.0,
        post=3.0,
        y_amp=0.02 + 0.0001 * (i % 97),
        seed=i,
        sound=not path.endswith('bag'),
    ).recording
    if path.endswith('.txt'):
        write_evimp1(path, rec)
    else:
        write_bag(path, rec, storage='mcap')
    return len(rec)


def _warm(_: int) -> None:
    import hsehv_analysis.fleet  # noqa: F401


def generate(root: Path, n: int) -> int:
    """n recordings: LIFT/DATE/ride_NNNN.txt (EVIMP1) or ride_NNNN_bag (MCAP bag folder)."""
    jobs = []
    for i in range(n):
        lift, visit = divmod(i, 10)
        folder = root / f'L{lift:03d}' / f'2025-{1 + visit % 12:02d}-15'
        folder.mkdir(parents=True, exist_ok=True)
        name = f'ride_{i:04d}.txt' if i % 2 == 0 else f'ride_{i:04d}_bag'
        jobs.append((str(folder / name), i))
    with ProcessPoolExecutor(max_workers=min(2, os.cpu_count() or 1)) as pool:
        return sum(pool.map(_write, jobs, chunksize=8))


def bench_fleet(root: Path, tmp: Path, client: object) -> dict[str, object]:
    from hsehv_analysis.fleet import read_table, run_fleet

    t0, c0 = time.perf_counter(), time.process_time()
    s1, rows1 = run_fleet([root], tmp / 'one.parquet', progress=False)
    wall1, cpu1 = time.perf_counter() - t0, time.process_time() - c0
    w0 = client.run(time.process_time)  # type: ignore[attr-defined]
    t0, c0 = time.perf_counter(), time.process_time()
    s2, rows2 = run_fleet([root], tmp / 'two.parquet', progress=False, client=client)
    wall2, cpu_client = time.perf_counter() - t0, time.process_time() - c0
    w1 = client.run(time.process_time)  # type: ignore[attr-defined]
    cpu2 = cpu_client + sum(w1[a] - w0[a] for a in w1 if a in w0)
    n = s1.files
    busy = sum(r['analysis_s'] or 0.0 for r in rows2)
    # Control without Dask: the same per-file function in a plain pool of 2 processes. Its speedup is
    # what this machine gives two processes at the moment (other users' load included).
    from hsehv_analysis.fleet import analyse_file, find_recordings

    paths = [e.path for e in find_recordings([root])]
    with ProcessPoolExecutor(max_workers=2) as pool:
        list(pool.map(_warm, range(2)))
        t0 = time.perf_counter()
        done = list(pool.map(analyse_file, paths, chunksize=1))
        wall_pool = time.perf_counter() - t0
    assert all(r['error'] is None for r in done)
    same = [{k: v for k, v in r.items() if k != 'analysis_s'} for r in rows1] == [
        {k: v for k, v in r.items() if k != 'analysis_s'} for r in read_table(tmp / 'two.parquet')
    ]
    return {
        'files': n,
        'runs': s1.runs,
        'failed': s1.failed + s2.failed,
        'wall_one_process_s': round(wall1, 3),
        'wall_2_workers_s': round(wall2, 3),
        'files_per_second': round(n / wall1, 2),
        'files_per_second_2_workers': round(n / wall2, 2),
        'speedup_2_workers': round(wall1 / wall2, 3),
        'speedup_2_processes_without_dask': round(wall1 / wall_pool, 3),
        'dask_efficiency': round(wall_pool / wall2, 3),
        'overhead_per_file_ms': round(1e3 * (cpu2 - cpu1) / n, 2),
        'cpu_per_file_ms_one_process': round(1e3 * cpu1 / n, 2),
        'cpu_per_file_ms_cluster': round(1e3 * cpu2 / n, 2),
        'worker_time_not_analysing_per_file_ms': round(1e3 * (2 * wall2 - busy) / n, 2),
        'analysis_per_file_ms_on_workers': round(1e3 * busy / n, 2),
        'tables_identical': same,
    }


def bench_sweep(n_designs: int, client: object) -> dict[str, object]:
    import numpy as np

    from hsehv_opt.config import OptimiserConfig
    from hsehv_opt.studies.sweep import evaluate, grid_designs, parse_ranges

    side = round(n_designs ** (1 / 3))
    x = grid_designs(
        parse_ranges(
            [f'k=2e5:5e5:{side}', f'c=500:5000:{side}', f'L=6.4:6.7:{round(n_designs / side / side)}'],
            counts=True,
        )
    )
    cfg = OptimiserConfig()
    space, sim = cfg.space(), cfg.simulation()
    load = np.zeros(len(x))
    t0 = time.perf_counter()
    d1 = evaluate(space, cfg.objective, sim, x, load, client=client)
    wall = time.perf_counter() - t0
    part = len(x) // 10
    t0 = time.perf_counter()
    local = evaluate(space, cfg.objective, sim, x[:part], load[:part])
    wall_local = time.perf_counter() - t0
    return {
        'designs': len(x),
        'objective': cfg.objective,
        'wall_cluster_s': round(wall, 3),
        'designs_per_second_cluster': round(len(x) / wall, 1),
        'designs_per_second_local': round(part / wall_local, 1),
        'sweep_speedup_2_workers': round((len(x) / wall) / (part / wall_local), 3),
        'cluster_equals_local_bits': bool(np.array_equal(d1[:part], local)),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--quick', action='store_true', help='100 recordings and 1e5 designs')
    ap.add_argument('--files', type=int, help='number of recordings (default 1000; --quick 100)')
    ap.add_argument('--designs', type=int, help='designs in the sweep (default 1e6; --quick 1e5)')
    args = ap.parse_args()
    n_files = args.files or (100 if args.quick else 1000)
    n_designs = args.designs or (100_000 if args.quick else 1_000_000)
    from hsehv_core.cluster import dask_client

    out: dict[str, object] = {
        'cores': len(os.sched_getaffinity(0)),
        'load_before': round(os.getloadavg()[0], 2),
    }
    with tempfile.TemporaryDirectory(prefix='hsehv-fleet-bench-') as d:
        tmp = Path(d)
        root = tmp / 'fleet'
        t0 = time.perf_counter()
        samples = generate(root, n_files)
        out['generate_s'] = round(time.perf_counter() - t0, 1)
        out['samples'] = samples
        t0 = time.perf_counter()
        with dask_client(workers=2) as client:
            client.wait_for_workers(2)
            client.run(lambda: __import__('hsehv_analysis.fleet'))  # imports done before timing
            out['cluster_start_s'] = round(time.perf_counter() - t0, 2)
            out['fleet'] = bench_fleet(root, tmp, client)
            out['sweep'] = bench_sweep(n_designs, client)
    out['load_after'] = round(os.getloadavg()[0], 2)
    fl, sw = out['fleet'], out['sweep']
    for key in ('files_per_second', 'speedup_2_workers', 'overhead_per_file_ms'):
        out[key] = fl[key]  # type: ignore[index]
    out['designs_per_second_cluster'] = sw['designs_per_second_cluster']  # type: ignore[index]
    print(json.dumps(out, indent=1))
    return 0


if __name__ == '__main__':
    sys.exit(main())
