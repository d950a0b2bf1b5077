"""Design sweeps and the direct optimisation on Dask give exactly the local result.

Cluster tests start ``dask scheduler`` and two ``dask worker`` processes on 127.0.0.1
(tests/dask_cluster.py); one kills a worker while it evaluates a chunk. Run them inside
``bash scripts/test.sh`` (private network namespace).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.csv as pacsv
import pyarrow.parquet as pq
import pytest

from helpers import run_module
from hsehv_opt.config import OptimiserConfig
from hsehv_opt.errors import InvalidInputError
from hsehv_opt.objectives import TrueModel, natural_frequencies
from hsehv_opt.studies.direct import direct_optimise, true_reference
from hsehv_opt.studies.sweep import (
    chunk_bounds,
    dask_client,
    evaluate,
    grid_designs,
    lhs_designs,
    main,
    parse_ranges,
    sweep,
    write_sweep,
)

REPO = Path(__file__).resolve().parents[2]
GRID = ['k=2e5:5e5:9', 'c=500:5000:5', 'L=6.4:6.7:3']


def _cluster_helper() -> Any:
    if str(REPO / 'tests') not in sys.path:
        sys.path.insert(0, str(REPO / 'tests'))
    import dask_cluster

    return dask_cluster


def test_parse_and_grid_order():
    r = parse_ranges(GRID, counts=True)
    assert r == {'k': (2e5, 5e5, 9), 'c': (500.0, 5000.0, 5), 'L': (6.4, 6.7, 3)}
    x = grid_designs(r)
    assert x.shape == (135, 3)
    # k varies slowest, L fastest.
    assert np.all(x[:15, 0] == 2e5) and np.array_equal(x[:3, 2], np.linspace(6.4, 6.7, 3))
    one = grid_designs(parse_ranges(['k=3e5', 'c=1000', 'L=6.5'], counts=True))
    assert one.tolist() == [[3e5, 1000.0, 6.5]]
    for bad in (
        ['k=1:2:3', 'c=1:2:3'],
        ['q=1:2:3'],
        ['k=2:1:3'],
        ['k=1:2:0'],
        ['k=1:2:1'],
        ['k=a:b:3'],
        ['k=1:2'],
        ['k=nan:2:3'],
        ['k=1:2:3', 'k=1:2:3'],
    ):
        with pytest.raises(InvalidInputError):
            grid_designs(parse_ranges(bad, counts=True))
    assert parse_ranges(['k=1:2'], counts=False) == {'k': (1.0, 2.0, 0)}
    assert chunk_bounds(10, 4) == [(0, 4), (4, 8), (8, 10)]


@pytest.mark.parametrize('objective', ['paper_pp', 'steady_pp'])
def test_chunked_equals_one_call_bit_for_bit(objective):
    cfg = OptimiserConfig(objective=objective)
    x = grid_designs(parse_ranges(GRID, counts=True))
    res = sweep(x, [0.0, 800.0, 1600.0], cfg, chunk=7)
    model = TrueModel(cfg.space(), objective, cfg.simulation())
    xx = np.repeat(x, 3, axis=0)
    loads = np.tile([0.0, 800.0, 1600.0], len(x))
    assert np.array_equal(res.d1, model.d1(xx, loads))
    assert np.array_equal(res.x, xx) and np.array_equal(res.load, loads)
    f1, _ = natural_frequencies(xx, cfg.space(), load=loads)
    assert np.array_equal(res.f1, f1)
    # Load matters (a heavier car moves less at 1.4 Hz), so the rows are not copies.
    assert not np.array_equal(res.d1[0::3], res.d1[2::3])


def test_table_both_formats(tmp_path):
    cfg = OptimiserConfig()
    res = sweep(lhs_designs(cfg.space(), 40, 5), [0.0, 1600.0], cfg)
    write_sweep(res, tmp_path / 's.parquet')
    write_sweep(res, tmp_path / 's.csv')
    a = pq.read_table(tmp_path / 's.parquet')
    b = pacsv.read_csv(tmp_path / 's.csv')
    assert a.column_names == [
        'k_n_m',
        'c_n_s_m',
        'L_m',
        'load_kg',
        'd1_paper_pp_m_s2',
        'f1_hz',
        'f2_hz',
        'feasible',
    ]
    assert a.schema.metadata[b'objective'] == b'paper_pp'
    assert np.array_equal(a['d1_paper_pp_m_s2'].to_numpy(), res.d1)
    # CSV keeps every bit (shortest round-trip repr).
    assert np.array_equal(b['d1_paper_pp_m_s2'].to_numpy(), res.d1)


@pytest.mark.slow
def test_cli_bad_input_one_line(tmp_path, capsys):
    out = str(tmp_path / 's.csv')
    cases = [
        (['--grid', 'k=2e5:5e5:3', 'c=500', '--out', out], 'needs L'),
        (['--grid', 'k=2e5:5e5:3', 'c=500', 'L=3', '--out', out], 'L > l2'),
        (['--grid', *GRID, '--out', str(tmp_path / 's.txt')], 'must end in'),
        (['--grid', *GRID, '--out', str(tmp_path / 'no' / 's.csv')], 'not writable'),
        (['--grid', *GRID, '--loads', '0,x', '--out', out], '--loads'),
        (['--grid', *GRID, '--loads', '-5', '--out', out, '--workers', '0'], 'loads'),
        (['--grid', 'k=1:2:100000', 'c=1:2:1000', 'L=6.5', '--out', out], 'sweep in parts'),
        (['--lhs', '0', '--out', out], '--lhs'),
        (['--lhs', '10', '--bounds', 'k=5e5:2e5', '--out', out], 'LO <= HI'),
        (['--grid', *GRID, '--lhs', '3', '--out', out], 'not allowed'),
        (['--grid', *GRID, '--out', out, '--chunk', '0'], '--chunk'),
    ]
    for args, needle in cases:
        try:
            rc = main(args)
        except SystemExit as exc:
            rc = exc.code
        err = capsys.readouterr().err.strip()
        assert rc == 2, (args, err)
        assert needle in err and len(err.splitlines()) == 1, (args, err)
    assert not Path(out).exists()


def test_cli_local_lhs(tmp_path, capsys):
    assert (
        main(
            [
                '--lhs',
                '50',
                '--seed',
                '3',
                '--loads',
                '0,800',
                '--out',
                str(tmp_path / 's.parquet'),
                '--workers',
                '0',
                '--quiet',
            ]
        )
        == 0
    )
    assert 'rows       100 (50 designs x 2 loads), objective paper_pp' in capsys.readouterr().out
    t = pq.read_table(tmp_path / 's.parquet')
    cfg = OptimiserConfig(seed=3)
    x = lhs_designs(cfg.space(), 50, 3)
    assert np.array_equal(t['k_n_m'].to_numpy()[::2], x[:, 0])


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return run_module('hsehv_opt', *args, inherit_env=True)


# ---------------------------------------------------------------------------------------------
# Real clusters


@pytest.mark.slow
def test_local_cluster_same_bits():
    cfg = OptimiserConfig()
    x = grid_designs(parse_ranges(GRID, counts=True))
    local = sweep(x, [0.0, 1600.0], cfg, chunk=16)
    with dask_client(workers=2) as client:
        remote = sweep(x, [0.0, 1600.0], cfg, chunk=16, client=client)
        assert len(client.scheduler_info()['workers']) == 2
        # Not Dask's MALLOC_TRIM_THRESHOLD_ (it fixes glibc's mmap threshold: ~50 % more CPU here),
        # but its thread limits.
        assert set(client.run(os.environ.get, 'MALLOC_TRIM_THRESHOLD_').values()) == {None}
        assert set(client.run(os.environ.get, 'OMP_NUM_THREADS').values()) == {'1'}
    assert np.array_equal(local.d1, remote.d1) and np.array_equal(local.f2, remote.f2)


@pytest.fixture(scope='module')
def cluster(tmp_path_factory: pytest.TempPathFactory) -> Any:
    c = _cluster_helper().DaskCluster(tmp_path_factory.mktemp('dask'), 2)
    yield c
    c.stop()


@pytest.mark.slow
def test_cli_sweep_on_scheduler_equals_local(cluster, tmp_path):
    common = ['sweep', '--grid', *GRID, '--loads', '0,800,1600', '--chunk', '20', '--quiet']
    r1 = _cli(*common, '--out', str(tmp_path / 'local.parquet'), '--workers', '0')
    r2 = _cli(*common, '--out', str(tmp_path / 'cluster.parquet'), '--scheduler', cluster.address)
    assert r1.returncode == 0 and r2.returncode == 0, r1.stderr + r2.stderr
    assert pq.read_table(tmp_path / 'local.parquet').equals(pq.read_table(tmp_path / 'cluster.parquet'))
    r3 = _cli('sweep', '--lhs', '300', '--seed', '7', '--out', str(tmp_path / 'l1.csv'), '--workers', '0')
    r4 = _cli(
        'sweep',
        '--lhs',
        '300',
        '--seed',
        '7',
        '--out',
        str(tmp_path / 'l2.csv'),
        '--scheduler',
        cluster.address,
        '--chunk',
        '32',
    )
    assert r3.returncode == 0 and r4.returncode == 0, r3.stderr + r4.stderr
    assert (tmp_path / 'l1.csv').read_bytes() == (tmp_path / 'l2.csv').read_bytes()


@pytest.mark.slow
def test_worker_killed_mid_sweep_same_result(cluster):
    helper = _cluster_helper()
    cfg = OptimiserConfig()
    x = grid_designs(parse_ranges(['k=2e5:5e5:40', 'c=500:5000:20', 'L=6.4:6.7:6'], counts=True))
    space, sim = cfg.space(), cfg.simulation()
    load = np.zeros(len(x))
    local = evaluate(space, cfg.objective, sim, x, load, chunk=200)
    result: dict[str, Any] = {}

    def go() -> None:
        try:
            result['d1'] = evaluate(space, cfg.objective, sim, x, load, chunk=200, client=cluster.client)
        except BaseException as exc:  # reported below
            result['exc'] = exc

    pids = cluster.worker_pids()
    th = threading.Thread(target=go)
    th.start()

    def busy() -> str | None:
        assert th.is_alive(), result
        return next((a for a, keys in cluster.client.processing().items() if keys and a in pids), None)

    victim = helper.wait_for(busy, 120, 'a worker with a chunk')
    os.kill(pids[victim], signal.SIGKILL)
    th.join(600)
    assert not th.is_alive() and 'exc' not in result, result
    assert not helper.pid_alive(pids[victim])
    assert np.array_equal(result['d1'], local)
    cluster.wait_ready()


@pytest.mark.slow
def test_direct_on_cluster_same_bits(cluster):
    cfg = OptimiserConfig(generations=8, population=16, seed=3)
    ref_local = true_reference(cfg, grid=(11, 5, 3))
    ref_remote = true_reference(cfg, grid=(11, 5, 3), client=cluster.client)
    assert all(np.array_equal(a, b) for a, b in zip(ref_local[:2], ref_remote[:2]))
    assert ref_local[2] == ref_remote[2]
    local = direct_optimise(cfg, reference=ref_local)
    remote = direct_optimise(cfg, reference=ref_local, client=cluster.client)
    assert np.array_equal(local.moga.X, remote.moga.X) and np.array_equal(local.moga.F, remote.moga.F)
    assert np.array_equal(local.chosen_x, remote.chosen_x)
    assert local.true_evaluations == remote.true_evaluations == 8 * 16
    assert local.hypervolume == remote.hypervolume


@pytest.mark.slow
def test_cli_direct_on_scheduler(cluster, tmp_path):
    args = ['direct', '--generations', '10', '--population', '12', '--seed', '2', '--quiet']
    r1 = _cli(*args)
    r2 = _cli(*args, '--scheduler', cluster.address)
    assert r1.returncode == 0 and r2.returncode == 0, r1.stderr + r2.stderr
    a, b = json.loads(r1.stdout), json.loads(r2.stdout)
    for key in ('direct_chosen', 'direct_hv_ratio', 'direct_true_evaluations', 'comparison'):
        assert a[key] == b[key], key
    r3 = _cli(*args, '--scheduler', 'tcp://127.0.0.1:9', '--connect-timeout', '2')
    assert r3.returncode == 2 and 'cannot connect' in r3.stderr.strip().splitlines()[-1]
    assert 'after 2 s' in r3.stderr
