"""Fleet analysis: discovery, one row per run, failures, re-runs, the report, and real Dask clusters.

The cluster tests start ``dask scheduler`` and two ``dask worker`` processes on 127.0.0.1 (tests/
dask_cluster.py), kill a worker while it analyses a file, and feed a file that kills every worker
that takes it. Run them inside ``bash scripts/test.sh`` (private network namespace).
"""

from __future__ import annotations

import datetime as dt
import functools
import importlib.util
import io
import json
import os
import shutil
import signal
import subprocess
import sys
import threading
from contextlib import redirect_stdout
from pathlib import Path
from typing import Any

import cloudpickle
import numpy as np
import pytest

from helpers import run_module
from hsehv_analysis import fleet
from hsehv_analysis.__main__ import main as cli_main
from hsehv_analysis.fleet import (
    FleetOptions,
    analyse_file,
    find_recordings,
    plan_fleet,
    read_table,
    run_fleet,
    write_table,
)
from hsehv_analysis.fleet.report import lift_summary, write_report
from hsehv_analysis.recordings.bagwriter import AccelBagWriter, write_bag
from hsehv_analysis.recordings.csvfile import write_csv
from hsehv_analysis.recordings.eva import write_evimp1
from hsehv_analysis.recordings.synthetic import trip

REPO = Path(__file__).resolve().parents[2]
T_ABS = 1.72e9  # 2024-07-03, an absolute clock


def _cluster_helper() -> Any:
    """tests/dask_cluster.py, imported by its own name (the cluster processes import it too)."""
    if str(REPO / 'tests') not in sys.path:
        sys.path.insert(0, str(REPO / 'tests'))
    import dask_cluster

    return dask_cluster


def _trip(seed: int, fs: float = 256.0, **kw: Any) -> Any:
    v = 2.5 if seed % 2 else -2.5
    return trip(fs=fs, seed=seed, v=v, y_amp=0.03 + 0.01 * seed, sound=True, **kw).recording


def make_fleet(root: Path) -> dict[str, Path]:
    """A small fleet in every format the analyser reads, plus files that must fail or be skipped."""
    p: dict[str, Path] = {}
    (root / 'L001' / '2024-03-01').mkdir(parents=True)
    (root / 'L001' / '2024-06-01').mkdir(parents=True)
    (root / 'L002' / 'sq').mkdir(parents=True)
    (root / 'bad').mkdir()
    p['evimp_up'] = root / 'L001' / '2024-03-01' / 'up.txt'
    write_evimp1(p['evimp_up'], _trip(1))
    p['evimp_down'] = root / 'L001' / '2024-03-01' / 'down.txt'
    write_evimp1(p['evimp_down'], _trip(2, fs=512.0))
    p['csv'] = root / 'L001' / '2024-06-01' / 'trip.csv'
    write_csv(p['csv'], _trip(3))
    p['sqlite'] = root / 'L002' / 'sq' / 'ride'
    write_bag(p['sqlite'], _trip(4), storage='sqlite3')
    # A bag that names its lift and runs on an absolute clock.
    rec = _trip(5, t_start=T_ABS)
    p['mcap_meta'] = root / 'ride_meta'
    with AccelBagWriter(p['mcap_meta'], storage='mcap') as w:
        w.write(rec.times, rec.x, rec.y, rec.z)
        w.writer.set_custom_data('lift_id', 'L-META')
    # A bare .mcap file (no metadata.yaml).
    write_bag(root / 'tmpbag', _trip(6))
    p['mcap_file'] = root / 'L002' / 'bare.mcap'
    shutil.move(next((root / 'tmpbag').glob('*.mcap')), p['mcap_file'])
    shutil.rmtree(root / 'tmpbag')
    # Failures: one row each. Not recordings: skipped.
    p['empty_csv'] = root / 'bad' / 'empty.csv'
    p['empty_csv'].write_bytes(b'')
    p['junk_csv'] = root / 'bad' / 'junk.csv'
    p['junk_csv'].write_text('a,b\n1,2\n')
    p['cut'] = root / 'bad' / 'cut.txt'
    p['cut'].write_text('EVIMP1\n256\n1 2 3 4\n1 2 3')
    p['flat'] = root / 'bad' / 'flat.txt'
    p['flat'].write_text('EVIMP1\n256\n' + '0 0 0 50\n' * 3000)
    (root / 'L002' / 'README.md').write_text('# notes\n')
    (root / 'L002' / 'notes.txt').write_text('not a recording\n')
    (root / 'L002' / 'empty.txt').write_bytes(b'')
    write_evimp1(root / 'L002' / '.hidden.txt', _trip(7))
    return p


GOOD = ('evimp_up', 'evimp_down', 'csv', 'sqlite', 'mcap_meta', 'mcap_file')
BAD = ('empty_csv', 'junk_csv', 'cut', 'flat')


@pytest.fixture(scope='module')
def fleet_dir(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Path]]:
    root = tmp_path_factory.mktemp('fleet')
    return root, make_fleet(root)


def _strip(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Rows without the per-run timing (the only column that differs between two runs)."""
    return [{k: v for k, v in r.items() if k != 'analysis_s'} for r in rows]


# ---------------------------------------------------------------------------------------------
# Library, in this process


def test_find_recordings_every_format_once(fleet_dir):
    root, p = fleet_dir
    found = {e.path for e in find_recordings([root])}
    assert found == {str(p[k]) for k in GOOD + BAD}
    # A bag folder is one recording; named files and bag folders are taken as they are.
    assert [e.path for e in find_recordings([p['sqlite']])] == [str(p['sqlite'])]
    assert [e.path for e in find_recordings([p['cut']])] == [str(p['cut'])]
    bag = find_recordings([root / 'L002'])
    sq = next(e for e in bag if e.path == str(p['sqlite']))
    assert sq.size == sum(f.stat().st_size for f in p['sqlite'].iterdir())
    with pytest.raises(FileNotFoundError):
        find_recordings([root / 'nope'])
    # A root given as ../shared/... (as in the README) is named without the '..' in the table,
    # and is the same recording as by its plain path (a rerun skips it).
    detour = root / 'L002' / '..'
    assert {e.path for e in find_recordings([detour])} == found
    assert [e.path for e in find_recordings([detour / 'L002' / '..' / p['sqlite'].relative_to(root)])] == [
        str(p['sqlite'])
    ]


def test_rows_are_the_cli_numbers(fleet_dir, tmp_path):
    """Every metric in the table is what `python -m hsehv_analysis FILE --json` prints for that file."""
    root, p = fleet_dir
    summary, rows = run_fleet([root], tmp_path / 't.parquet', progress=False)
    assert summary.files == len(GOOD + BAD) and summary.failed == len(BAD) and summary.skipped == 0
    assert summary.runs == len(GOOD) and summary.incomplete_runs == 0
    by_file = {r['file']: r for r in rows}
    for key in GOOD:
        buf = io.StringIO()
        with redirect_stdout(buf):
            assert cli_main([str(p[key]), '--json']) == 0
        (ref,) = json.loads(buf.getvalue())['runs']
        row = by_file[str(p[key])]
        assert row['status'] == 'ok' and row['complete'] is True and row['error'] is None
        for axis in 'xyz':
            assert row[f'{axis}_max_pkpk_m_s2'] == ref['vibration'][axis]['max_pkpk_m_s2']
            assert row[f'{axis}_a95_m_s2'] == ref['vibration'][axis]['a95_m_s2']
            assert row[f'{axis}_n'] == ref['vibration'][axis]['n']
        m = ref['motion']
        assert row['direction'] == m['direction']
        for col in ('v_max_m_s', 'a_max_m_s2', 'd_max_m_s2', 'jerk_max_m_s3', 'distance_m', 'duration_s'):
            assert row[col] == m[col]
        assert [row[f't{i}_s'] for i in range(4)] == ref['boundaries']['times_from_first_sample_s']
        assert row['complete'] == ref['complete'] and row['samples_missing'] == ref['samples_missing']
        assert row['topic'] == ref['topic']
        sens = ref['boundary_sensitivity']['axes']
        assert row['y_max_pkpk_spread'] == sens['y']['max_pkpk']['spread']
        assert row['lpa_max_dba'] == ref['sound']['lpa_max_dba']
        assert row['sample_rate_hz'] == ref['sample_rate_hz']
    assert by_file[str(p['evimp_down'])]['sample_rate_hz'] == 512.0
    assert by_file[str(p['evimp_up'])]['direction'] == 'up'
    assert by_file[str(p['evimp_down'])]['direction'] == 'down'


def test_lift_ids_and_dates(fleet_dir, tmp_path):
    root, p = fleet_dir
    _, rows = run_fleet([root], tmp_path / 't.parquet', progress=False)
    by_file = {r['file']: r for r in rows}
    up = by_file[str(p['evimp_up'])]
    assert (up['lift_id'], up['lift_id_source']) == ('L001', 'folder')
    assert up['recording_start_utc'] == dt.datetime(2024, 3, 1, tzinfo=dt.UTC)
    assert up['recording_start_source'] == 'path' and up['run_start_utc'] is None
    assert by_file[str(p['csv'])]['recording_start_utc'] == dt.datetime(2024, 6, 1, tzinfo=dt.UTC)
    assert by_file[str(p['sqlite'])]['lift_id'] == 'L002'
    meta = by_file[str(p['mcap_meta'])]
    assert (meta['lift_id'], meta['lift_id_source']) == ('L-META', 'metadata')
    # Run start from the absolute stamps: the recording starts at T_ABS, boundary 0 about 5 s later.
    start = meta['run_start_utc'].timestamp()
    assert T_ABS + meta['t0_s'] == pytest.approx(start, abs=1e-3)
    assert meta['recording_start_source'] == 'bag starting_time'
    assert meta['recording_start_utc'].timestamp() == pytest.approx(T_ABS, abs=1e-3)
    # --lift-level 0: the root's name; 2: the date folder.
    e = next(x for x in find_recordings([root]) if x.path == str(p['evimp_up']))
    assert fleet.lift_from_path(e, 0) == root.name
    assert fleet.lift_from_path(e, 2) == '2024-03-01'
    assert fleet.lift_from_path(e, 3) is None


def test_date_patterns():
    def when(rel: str) -> dt.datetime | None:
        return fleet.date_from_path(fleet.FileEntry(f'/r/{rel}', '/r', 0, 0))

    assert when('L1/20240315/a.txt') == dt.datetime(2024, 3, 15, tzinfo=dt.UTC)
    when_ = dt.datetime(2024, 3, 16, 10, 30, 5, tzinfo=dt.UTC)
    assert when('L1/2024-03-15/ride_2024-03-16T10-30-05.txt') == when_
    assert when('L1/x/2024F1447R01.txt') is None  # an EVA job number is not a date
    assert when('L1/12345678/a.txt') is None
    assert when('L1/2024-13-40/a.txt') is None


def test_failed_files_one_line_each(fleet_dir, tmp_path):
    root, p = fleet_dir
    _, rows = run_fleet([root], tmp_path / 't.csv', progress=False)
    failed = {r['file']: r for r in rows if r['status'] == 'failed'}
    assert set(failed) == {str(p[k]) for k in BAD}
    for r in failed.values():
        assert r['error'] and '\n' not in r['error'] and 'Traceback' not in r['error']
        assert r['run'] is None and r['y_max_pkpk_m_s2'] is None
        assert r['error'] != 'no result'
    assert 'no run found' in failed[str(p['flat'])]['error']
    assert 'empty' in failed[str(p['empty_csv'])]['error']


def test_parquet_and_csv_hold_the_same_rows(fleet_dir, tmp_path):
    root, _ = fleet_dir
    _, rows = run_fleet([root], tmp_path / 't.parquet', progress=False)
    write_table(rows, tmp_path / 'same.csv')
    back = _strip(read_table(tmp_path / 'same.csv'))
    assert back == _strip(read_table(tmp_path / 't.parquet')) == _strip(rows)
    assert fleet.columns() == list(read_table(tmp_path / 'same.csv')[0])


def test_rerun_skips_done_files_unless_changed_or_forced(fleet_dir, tmp_path):
    root, p = fleet_dir
    table = tmp_path / 't.parquet'
    s1, rows1 = run_fleet([root], table, progress=False)
    s2, rows2 = run_fleet([root], table, progress=False)
    assert s2.skipped == s1.files and s2.analysed == 0 and rows2 == rows1
    s3, _ = run_fleet([root], table, progress=False, retry_failed=True)
    assert s3.analysed == len(BAD) and s3.skipped == len(GOOD)
    # A changed file (new mtime) is analysed again, and only it.
    st = p['evimp_up'].stat()
    os.utime(p['evimp_up'], ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000_000))
    s4, rows4 = run_fleet([root], table, progress=False)
    assert s4.analysed == 1 and len(rows4) == len(rows1)
    s5, rows5 = run_fleet([root], table, progress=False, force=True)
    assert s5.analysed == s1.files and _strip(rows5) == _strip(rows4)
    # Rows of files outside this run's folders stay in the table.
    s6, rows6 = run_fleet([root / 'L002'], table, progress=False, force=True)
    assert s6.files == 2 and len(rows6) == len(rows1)


def _interrupt_after(n: int, marker: Path, path: str, options: FleetOptions) -> dict[str, Any]:
    count = int(marker.read_text()) if marker.exists() else 0
    if count >= n:
        raise KeyboardInterrupt
    marker.write_text(str(count + 1))
    return analyse_file(path, options)


def test_interrupted_run_keeps_what_was_done(fleet_dir, tmp_path):
    root, _ = fleet_dir
    table = tmp_path / 't.parquet'
    task = functools.partial(_interrupt_after, 3, tmp_path / 'count')
    s1, _ = run_fleet([root], table, progress=False, task=task)
    assert s1.interrupted and s1.analysed == 3
    assert len({r['file'] for r in read_table(table)}) == 3
    assert not (tmp_path / 't.parquet.journal.jsonl').exists()
    s2, _ = run_fleet([root], table, progress=False)
    assert s2.skipped == 3 and s2.analysed == s2.files - 3


def test_journal_of_a_crashed_run_is_used(fleet_dir, tmp_path):
    """A client killed mid-run leaves the journal (and no table): the next run takes the files in it,
    and analyses again the one whose line was cut."""
    root, p = fleet_dir
    table = tmp_path / 't.parquet'
    _, rows = run_fleet([root], tmp_path / 'full.parquet', progress=False)
    lines = []
    for key in ('evimp_up', 'sqlite'):
        file_rows = [r for r in rows if r['file'] == str(p[key])]
        lines.append(
            json.dumps(
                {
                    'file': str(p[key]),
                    'rows': [{k: fleet.table._jsonable(v) for k, v in r.items()} for r in file_rows],
                }
            )
        )
    cut = json.dumps({'file': str(p['csv']), 'rows': []})[:20]
    (tmp_path / 't.parquet.journal.jsonl').write_text('\n'.join(lines) + '\n' + cut)
    plan = plan_fleet([root], table)
    done = {str(p['evimp_up']), str(p['sqlite'])}
    assert {e.path for e in plan.todo} == {e.path for e in plan.entries} - done
    _, rows2 = run_fleet(plan, progress=False)
    assert _strip(rows2) == _strip(rows)


@pytest.mark.slow
def test_report(fleet_dir, tmp_path):
    root, _ = fleet_dir
    _, rows = run_fleet([root], tmp_path / 't.parquet', progress=False)
    paths = write_report(rows, tmp_path / 'rep')
    names = {x.name for x in paths}
    assert {'metrics.png', 'worst_lifts.png', 'trend.png', 'lifts.csv', 'report.md'} <= names
    import matplotlib.image as mpimg

    for name in ('metrics.png', 'worst_lifts.png', 'trend.png'):
        img = mpimg.imread(tmp_path / 'rep' / name)
        assert img.shape[0] > 300 and img.shape[1] > 600
    lifts = lift_summary(rows)
    worst = max(r['y_max_pkpk_m_s2'] for r in rows if r['status'] == 'ok')
    assert lifts[0]['worst'] == pytest.approx(worst / 9.80665e-3)
    text = (tmp_path / 'rep' / 'report.md').read_text()
    assert 'Failed files (4)' in text and 'L-META' in text
    # Without dates: no trend figure, and the report says so.
    undated = [{**r, 'recording_start_utc': None, 'run_start_utc': None} for r in rows]
    paths = write_report(undated, tmp_path / 'rep2')
    assert 'trend.png' not in {x.name for x in paths}
    assert 'No run has a known date' in (tmp_path / 'rep2' / 'report.md').read_text()


def _cli(*args: str, timeout: float = 600) -> subprocess.CompletedProcess[str]:
    return run_module('hsehv_analysis', 'fleet', *args, timeout=timeout, inherit_env=True)


def test_cli_bad_input_one_line_exit_2(fleet_dir, tmp_path):
    root, _ = fleet_dir
    (tmp_path / 'dir.csv').mkdir()
    cases = [
        ([str(root), '--out', str(tmp_path / 't.txt')], 'must end in .parquet'),
        ([str(tmp_path / 'nope'), '--out', str(tmp_path / 't.csv')], 'no such file'),
        ([str(root), '--out', str(tmp_path / 'no' / 'dir' / 't.csv')], 'not writable'),
        ([str(root), '--out', str(tmp_path / 'dir.csv')], 'is not a regular file'),
        ([str(root), '--out', str(tmp_path / 't.csv'), '--workers', '-1'], '--workers'),
        ([str(root), '--out', str(tmp_path / 't.csv'), '--axes', 'x,x,z'], 'axis mapping'),
        ([str(root), '--out', str(tmp_path / 't.csv'), '--limits', 'nope'], 'nope'),
        ([str(root), '--out', str(tmp_path / 't.csv'), '--connect-timeout', '0'], 'must be above 0'),
        ([str(root), '--out', str(tmp_path / 't.csv'), '--connect-timeout', 'inf'], 'must be finite'),
        ([str(root)], 'required'),
    ]
    if importlib.util.find_spec('hsehv_analysis.diagnosis.diagnose') is None:
        cases.append(([str(root), '--out', str(tmp_path / 't.csv'), '--diagnose'], 'diagnose'))
    for args, needle in cases:
        buf = io.StringIO()
        from contextlib import redirect_stderr

        with redirect_stderr(buf):
            try:
                rc = fleet.main(args)
            except SystemExit as exc:
                rc = exc.code
        err = buf.getvalue().strip()
        assert rc == 2, (args, err)
        assert needle in err and len(err.splitlines()) == 1, (args, err)
        assert not (tmp_path / 't.csv').exists()


@pytest.mark.slow
def test_cli_in_process_exit_codes(fleet_dir, tmp_path, capsys):
    root, _ = fleet_dir
    args = [str(root / 'L001'), '--out', str(tmp_path / 'a.csv'), '--workers', '0', '--quiet']
    assert fleet.main(args) == 0
    out = capsys.readouterr().out
    assert 'files      3 found' in out and 'runs       3 new (0 incomplete); 3 in the table' in out
    # A re-run that has nothing to do says what the table holds, not "runs 0".
    assert fleet.main(args) == 0
    out = capsys.readouterr().out
    assert 'files      3 found, 3 already done, 0 analysed' in out
    assert 'runs       0 new (0 incomplete); 3 in the table' in out
    # A failed file in the table: exit 2, also when a re-run skips it.
    args = [
        str(root),
        '--out',
        str(tmp_path / 'b.csv'),
        '--workers',
        '0',
        '--quiet',
        '--report',
        str(tmp_path / 'r'),
    ]
    assert fleet.main(args) == 2
    out = capsys.readouterr().out
    assert 'failures   4 files' in out and (tmp_path / 'r' / 'report.md').is_file()
    assert fleet.main(args) == 2
    out = capsys.readouterr().out
    assert 'files      10 found, 10 already done' in out
    # why a re-run that analysed nothing still exits 2, and what to do about it
    why = 'failures   0 files (0 killed workers); 4 in the table: exit 2 (--retry-failed tries them again)'
    assert why in out


# ---------------------------------------------------------------------------------------------
# Real clusters (separate processes on 127.0.0.1)


@pytest.mark.slow
def test_local_cluster_cli_same_table(fleet_dir, tmp_path):
    root, _ = fleet_dir
    r = _cli(str(root), '--out', str(tmp_path / 'c.parquet'), '--workers', '2')
    assert r.returncode == 2, r.stderr  # the four bad files
    assert 'files      10 found, 0 already done, 10 analysed' in r.stdout
    assert '10/10 files' in r.stderr  # the progress bar
    _, local = run_fleet([root], tmp_path / 'l.parquet', progress=False)
    assert _strip(read_table(tmp_path / 'c.parquet')) == _strip(local)


@pytest.fixture(scope='module')
def cluster(tmp_path_factory: pytest.TempPathFactory) -> Any:
    helper = _cluster_helper()
    c = helper.DaskCluster(tmp_path_factory.mktemp('dask'), 2, allowed_failures=1)
    yield c
    c.stop()


@pytest.mark.slow
def test_worker_killed_mid_file_loses_nothing(cluster, tmp_path):
    helper = _cluster_helper()
    root = tmp_path / 'f'
    (root / 'L9').mkdir(parents=True)
    for i in range(12):
        write_evimp1(root / 'L9' / f'r{i:02d}.txt', _trip(i))
    write_evimp1(root / 'L9' / 'stall.txt', _trip(20))
    marker = tmp_path / 'stalled-pid'
    table = tmp_path / 't.parquet'
    result: dict[str, Any] = {}

    def go() -> None:
        try:
            result['out'] = run_fleet(
                [root],
                table,
                client=cluster.client,
                progress=False,
                task=functools.partial(helper.stall_first, marker, 'stall.txt'),
            )
        except BaseException as exc:  # reported below
            result['exc'] = exc

    th = threading.Thread(target=go)
    th.start()

    def stalled() -> str | bool:
        assert th.is_alive(), result
        return marker.exists() and marker.read_text()

    pid = int(helper.wait_for(stalled, 120, 'a worker in stall.txt'))
    assert pid in cluster.worker_pids().values()
    os.kill(pid, signal.SIGKILL)
    th.join(300)
    assert not th.is_alive() and 'exc' not in result, result
    summary, rows = result['out']
    assert not helper.pid_alive(pid)
    assert summary.analysed == 13 and summary.failed == 0 and summary.killed == 0
    assert len(rows) == 13 and all(r['status'] == 'ok' for r in rows)
    stall = next(r for r in rows if r['file'].endswith('stall.txt'))
    ref = analyse_file(stall['file'])['rows'][0]
    assert stall['y_max_pkpk_m_s2'] == ref['y_max_pkpk_m_s2']
    assert _strip(read_table(table)) == _strip(rows)
    cluster.wait_ready()


@pytest.mark.slow
def test_file_that_kills_workers_is_failed_not_retried_forever(cluster, tmp_path):
    root = tmp_path / 'f'
    root.mkdir()
    for i in range(6):
        write_evimp1(root / f'r{i}.txt', _trip(i))
    write_evimp1(root / 'poison.txt', _trip(9))
    helper = _cluster_helper()
    task = functools.partial(helper.poison, 'poison.txt')
    summary, rows = run_fleet(
        [root], tmp_path / 't.parquet', client=cluster.client, progress=False, task=task
    )
    assert summary.analysed == 7 and summary.failed == 1 and summary.killed == 1
    bad = next(r for r in rows if r['file'].endswith('poison.txt'))
    assert bad['status'] == 'failed' and bad['error'].startswith('killed 2 workers')
    assert all(r['status'] == 'ok' for r in rows if r is not bad) and len(rows) == 7
    cluster.wait_ready()
    # Not retried on a re-run (unless asked).
    s2, _ = run_fleet([root], tmp_path / 't.parquet', client=cluster.client, progress=False, task=task)
    assert s2.analysed == 0 and s2.failed_in_table == 1


@pytest.mark.slow
def test_batches_of_files_a_poison_file_fails_alone(cluster, tmp_path):
    """Three files per task: the batch that holds the poison file kills its workers, is split, and
    only the poison file is failed; the table equals the one-file-per-task table."""
    root = tmp_path / 'f'
    root.mkdir()
    for i in range(8):
        write_evimp1(root / f'r{i}.txt', _trip(i))
    write_evimp1(root / 'poison.txt', _trip(9))
    task = functools.partial(_cluster_helper().poison, 'poison.txt')
    summary, rows = run_fleet(
        [root], tmp_path / 't.parquet', client=cluster.client, progress=False, task=task, batch=3
    )
    assert summary.analysed == 9 and summary.failed == 1 and summary.killed == 1
    bad = next(r for r in rows if r['file'].endswith('poison.txt'))
    assert bad['status'] == 'failed' and bad['error'].startswith('killed 2 workers')
    assert all(r['status'] == 'ok' for r in rows if r is not bad) and len(rows) == 9
    cluster.wait_ready()
    _, single = run_fleet(
        [root], tmp_path / 'one.parquet', client=cluster.client, progress=False, task=task, batch=1
    )
    cluster.wait_ready()
    assert _strip([r for r in rows if r is not bad]) == _strip(
        [r for r in single if not r['file'].endswith('poison.txt')]
    )


@pytest.mark.slow
def test_cli_on_existing_scheduler_same_table(cluster, fleet_dir, tmp_path):
    root, _ = fleet_dir
    r = _cli(
        str(root),
        '--out',
        str(tmp_path / 's.csv'),
        '--scheduler',
        cluster.address,
        '--quiet',
        '--report',
        str(tmp_path / 'rep'),
    )
    assert r.returncode == 2, r.stderr
    assert 'files      10 found, 0 already done, 10 analysed' in r.stdout
    _, local = run_fleet([root], tmp_path / 'l.csv', progress=False)
    assert _strip(read_table(tmp_path / 's.csv')) == _strip(local)
    assert (tmp_path / 'rep' / 'trend.png').is_file()
    # Nothing to do: no connection is made (the address is a closed port), exit 2 for the failed files.
    r = _cli(str(root), '--out', str(tmp_path / 's.csv'), '--scheduler', 'tcp://127.0.0.1:9', timeout=120)
    assert r.returncode == 2 and 'files      10 found, 10 already done, 0 analysed' in r.stdout, r.stderr


@pytest.mark.slow
def test_cli_unreachable_scheduler_one_line(fleet_dir, tmp_path):
    root, _ = fleet_dir
    r = _cli(
        str(root),
        '--out',
        str(tmp_path / 's.csv'),
        '--scheduler',
        'tcp://127.0.0.1:9',
        '--connect-timeout',
        '2',
        timeout=120,
    )
    assert r.returncode == 2
    assert r.stderr.strip().splitlines()[-1].startswith('hsehv_analysis fleet: error: cannot connect')
    assert 'after 2 s' in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / 's.csv').exists()


def test_no_numbers_lost_between_worker_and_table(fleet_dir):
    """analyse_file's result travels as plain data (what the workers send back)."""
    _, p = fleet_dir
    res = analyse_file(str(p['evimp_up']))
    again = cloudpickle.loads(cloudpickle.dumps(res))
    assert again == res and res['error'] is None and len(res['rows']) == 1
    assert all(not isinstance(v, np.generic) for v in res['rows'][0].values())


def test_stream_without_run_is_a_row_of_its_own(fleet_dir, monkeypatch):
    """A bag topic without a run (another topic has runs) gets a no_run row with its reason."""
    from hsehv_analysis.recordings.files import FileResult, StreamResult

    _, p = fleet_dir
    real = fleet.analyse_one(str(p['evimp_up']), FleetOptions())
    fake = FileResult(
        real.source,
        'rosbag2',
        [
            StreamResult('/car/imu', 'car', 'sensor_msgs/msg/Imu', real.runs),
            StreamResult('/floor/imu', 'floor', 'sensor_msgs/msg/Imu', [], error='no run found (...)'),
        ],
    )
    monkeypatch.setattr(fleet.task, 'analyse_one', lambda path, options: fake)
    res = analyse_file(str(p['evimp_up']))
    assert [r['status'] for r in res['rows']] == ['ok', 'no_run']
    assert res['rows'][1]['topic'] == '/floor/imu' and res['rows'][1]['error'].startswith('no run found')
    entry = next(e for e in find_recordings([p['evimp_up']]))
    rows = fleet.journal._file_rows(entry, res, 1)
    assert [r['status'] for r in rows] == ['ok', 'no_run'] and all(r['file'] == entry.path for r in rows)


def test_diagnose_passes_through_when_the_module_is_there(fleet_dir, monkeypatch):
    """--diagnose: the diagnose module's diagnose_run on each run (analysed with traces), its JSON
    form in the diagnostics column. The module is not on this branch: a stand-in with its API."""
    import types

    _, p = fleet_dir
    seen = []

    def diagnose_run(run: Any) -> dict[str, Any]:
        assert run.traces is not None
        seen.append(run.index)
        return {'index': run.index, 'peak_hz': np.float64(1.5), 'modes': [np.arange(2)]}

    fake = types.ModuleType('hsehv_analysis.diagnosis.diagnose')
    fake.diagnose_run = diagnose_run  # type: ignore[attr-defined]
    fake.run_diagnostics_to_dict = lambda d: d  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, 'hsehv_analysis.diagnosis.diagnose', fake)
    import hsehv_analysis.diagnosis

    monkeypatch.setattr(hsehv_analysis.diagnosis, 'diagnose', fake, raising=False)
    res = analyse_file(str(p['evimp_up']), FleetOptions(diagnose=True))
    assert res['error'] is None and seen == [0]
    assert json.loads(res['rows'][0]['diagnostics']) == {'index': 0, 'peak_hz': 1.5, 'modes': [[0, 1]]}
    assert analyse_file(str(p['evimp_up']))['rows'][0].get('diagnostics') is None
    # An API that does not fit: the file fails with one line, it does not crash the fleet.
    del fake.run_diagnostics_to_dict
    res = analyse_file(str(p['evimp_up']), FleetOptions(diagnose=True))
    assert res['rows'] == [] and 'run_diagnostics_to_dict' in res['error']


@pytest.mark.slow
def test_diagnose_with_the_real_module(fleet_dir, tmp_path):
    if importlib.util.find_spec('hsehv_analysis.diagnosis.diagnose') is None:
        pytest.skip('hsehv_analysis.diagnosis.diagnose is not in this tree')
    from hsehv_analysis.diagnosis import diagnose
    from hsehv_analysis.iso.analysis import AnalysisOptions

    _, p = fleet_dir
    args = [
        str(p['evimp_up']),
        str(p['sqlite']),
        '--out',
        str(tmp_path / 'd.csv'),
        '--workers',
        '0',
        '--quiet',
        '--diagnose',
    ]
    assert fleet.main(args) == 0
    rows = read_table(tmp_path / 'd.csv')
    assert len(rows) == 2
    opts = FleetOptions(analysis=AnalysisOptions(keep_traces=True))
    run = fleet.analyse_one(str(p['evimp_up']), opts).runs[0]
    ref = diagnose.run_diagnostics_to_dict(diagnose.diagnose_run(run))
    got = json.loads(next(r for r in rows if r['file'] == str(p['evimp_up']))['diagnostics'])
    assert got == json.loads(json.dumps(ref, default=fleet.task._json_default))
    assert got['spectrum'] and 'modes' in got
