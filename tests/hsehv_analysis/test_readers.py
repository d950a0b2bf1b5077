"""Readers: phone-app exports, generic CSV column mapping, single-axis files, empty cells, bounded memory."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from helpers import run_module
from hsehv_analysis.recordings.synthetic import trip

pytestmark = pytest.mark.slow  # the command line as a process (seconds each); make check skips them
REPO = Path(__file__).resolve().parents[2]
LIB_PATH = f'{REPO / "src" / "hsehv_core"}:{REPO / "src" / "hsehv_analysis"}'
"""PYTHONPATH of a library-only process: hsehv_analysis and what it needs."""
REAL = (REPO / '..' / 'shared' / 'data' / 'realdata' / 'elevator').resolve()
G0 = 9.80665


def cli(*args: str, timeout: float = 900) -> subprocess.CompletedProcess[str]:
    return run_module('hsehv_analysis', *args, timeout=timeout)


def one_run(*args: str) -> dict:
    out = cli(*args, '--json')
    assert out.returncode == 0, out.stderr
    runs = json.loads(out.stdout)['runs']
    assert len(runs) == 1, [r['boundaries'] for r in runs]
    return runs[0]


def fails_with(words: str, *args: str) -> str:
    out = cli(*args)
    assert out.returncode == 2, (out.stdout[-2000:], out.stderr)
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1, out.stderr
    assert 'Traceback' not in out.stderr
    assert words.lower() in lines[0].lower(), lines[0]
    return lines[0]


@pytest.fixture(scope='module')
def tr():
    return trip(fs=100.0, v=2.5, noise=0.001)


def write(path: Path, header: str, rows, fmt) -> Path:
    with path.open('w', encoding='utf-8') as f:
        f.write(header + '\n')
        for r in rows:
            f.write(fmt(r) + '\n')
    return path


def test_phyphox_three_axis_and_decimal_comma(tmp_path: Path, tr) -> None:
    r = tr.recording
    head = '"Time (s)",' + ','.join(f'"Linear Acceleration {a} (m/s^2)"' for a in 'xyz')
    rows = np.column_stack([r.times, r.x, r.y, r.z])
    write(tmp_path / 'RawData.csv', head, rows, lambda v: ','.join(f'{a:.9E}' for a in v))
    run = one_run(str(tmp_path / 'RawData.csv'))
    assert run['motion']['v_max_m_s'] == pytest.approx(tr.v_max, rel=0.01)
    assert all(run['vibration'][a]['present'] for a in 'xyz')
    semi = head.replace(',', ';')
    write(tmp_path / 'semi.csv', semi, rows, lambda v: ';'.join(f'{a:.9E}'.replace('.', ',') for a in v))
    run2 = one_run(str(tmp_path / 'semi.csv'))
    assert run2['motion']['v_max_m_s'] == pytest.approx(run['motion']['v_max_m_s'], rel=1e-6)


def test_phyphox_single_axis_real_export_other_axes_absent() -> None:
    path = REAL / 'phyphox_bht_berlin' / 'phyphox_series1_Acceleration.csv'
    if not path.is_file():
        pytest.skip('real data absent')
    out = cli(str(path), '--json')
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert doc['files'][0]['format'] == 'phyphox'
    for run in doc['runs']:
        assert run['vibration']['x']['present'] is False and run['vibration']['x']['max_pkpk_mg'] is None
        assert run['vibration']['y']['present'] is False
        assert run['vibration']['z']['present'] is True
        assert any('x absent' in w for w in run['warnings'])
    text = cli(str(path)).stdout
    assert 'absent' in text


def test_science_journal_asynchronous_rows(tmp_path: Path, tr) -> None:
    """One sensor value per row (relative_time in ms), x and y at their own times: interpolated."""
    r = tr.recording
    grav, x, y = (r.z + G0).tolist(), r.x.tolist(), r.y.tolist()
    lines = []
    for i in range(len(r)):
        ms = r.times[i] * 1000.0
        lines.append(f'{ms:.0f},,,,{grav[i]!r}')
        lines.append(f'{ms + 2:.0f},,{x[i]!r},,')
        lines.append(f'{ms + 4:.0f},,,{y[i]!r},')
        if i % 5 == 0:
            lines.append(f'{ms + 5:.0f},0.5,,,')
    p = tmp_path / 'sj.csv'
    p.write_text('relative_time,LinearAccelerometerSensor,AccX,AccY,AccZ\n' + '\n'.join(lines) + '\n')
    run = one_run(str(p))
    assert run['motion']['v_max_m_s'] == pytest.approx(tr.v_max, rel=0.01)
    assert run['motion']['distance_m'] == pytest.approx(tr.distance, rel=0.01)
    assert run['vibration']['y']['present']
    assert any('asynchronous rows' in w for w in run['warnings'])


def test_science_journal_real_export_reads() -> None:
    path = REAL / 'science_journal_skyscraper' / 'skyscrapper_up.csv'
    if not path.is_file():
        pytest.skip('real data absent')
    # The ride is 8.9-33.0 s from the first sample (the author's trimmed file starts at 4.516 s).
    run = one_run(str(path), '--start', '4.5', '--end', '34.95')
    assert run['motion']['v_max_m_s'] == pytest.approx(4.01, rel=0.03)
    assert run['motion']['distance_m'] == pytest.approx(74.3, rel=0.03)


@pytest.mark.parametrize('gravity', ['auto', '10.31', 'none'])
def test_manual_boundaries_with_every_gravity_option(gravity: str) -> None:
    """Handling before and after the ride does not enter a run defined by manual boundaries."""
    path = REAL / 'science_journal_skyscraper' / 'skyscrapper_up.csv'
    if not path.is_file():
        pytest.skip('real data absent')
    run = one_run(str(path), '--manual', '8.9,14.1,28.3,33.0', '--gravity', gravity)
    assert run['motion']['v_max_m_s'] == pytest.approx(4.01, rel=0.03)
    assert run['motion']['distance_m'] == pytest.approx(74.3, rel=0.03)
    assert run['boundaries']['times_from_first_sample_s'] == pytest.approx([8.9, 14.1, 28.3, 33.0], abs=0.03)
    if gravity == 'none':
        assert any('include gravity' in w for w in run['warnings'])
        assert run['motion']['d_max_m_s2'] is None or run['motion']['d_max_m_s2'] > 0
    else:
        assert run['motion']['a_max_m_s2'] == pytest.approx(0.93, rel=0.1)
        assert not any('clipped' in w for w in run['warnings'])


def test_physics_toolbox_g_force_and_clock_time(tmp_path: Path, tr) -> None:
    r = tr.recording
    rows = np.column_stack([r.times, r.x / G0, r.y / G0, (r.z + G0) / G0])
    write(
        tmp_path / 'ptb.csv',
        'time,gFx,gFy,gFz,TgF',
        rows,
        lambda v: f'{v[0]:.4f},{v[1]:.6f},{v[2]:.6f},{v[3]:.6f},{np.linalg.norm(v[1:]):.6f}',
    )
    run = one_run(str(tmp_path / 'ptb.csv'))
    assert run['motion']['v_max_m_s'] == pytest.approx(tr.v_max, rel=0.01)

    def clock(v):
        s = 13 * 3600 + 5 * 60 + 10 + v[0]
        ms = int(round((s % 1) * 1000))
        return f'{int(s // 3600):02d}:{int(s % 3600 // 60):02d}:{int(s % 60):02d}:{ms:03d},' + ','.join(
            f'{a:.6f}' for a in v[1:]
        )

    write(tmp_path / 'clock.csv', 'time,gFx,gFy,gFz', rows, clock)
    run2 = one_run(str(tmp_path / 'clock.csv'))
    assert run2['motion']['v_max_m_s'] == pytest.approx(tr.v_max, rel=0.01)


def test_sensorlog_ios_sign_convention(tmp_path: Path, tr) -> None:
    """iOS reports -1 g on z lying face up; an up ride must come out as up."""
    r = tr.recording
    head = (
        'loggingTime(txt),accelerometerTimestamp_sinceReboot(s),accelerometerAccelerationX(G),'
        'accelerometerAccelerationY(G),accelerometerAccelerationZ(G)'
    )
    rows = np.column_stack([r.times, -r.x / G0, -r.y / G0, -(r.z + G0) / G0])
    write(
        tmp_path / 'sensorlog.csv',
        head,
        rows,
        lambda v: (
            f'2024-01-01T10:00:{v[0]:06.3f}+01:00,{5000 + v[0]:.4f},' + ','.join(f'{a:.7f}' for a in v[1:])
        ),
    )
    run = one_run(str(tmp_path / 'sensorlog.csv'))
    assert run['motion']['direction'] == 'up'
    assert run['motion']['v_max_m_s'] == pytest.approx(tr.v_max, rel=0.01)


def test_generic_columns_time_unit_and_single_axis(tmp_path: Path, tr) -> None:
    r = tr.recording
    rows = np.column_stack([np.round(r.times * 1e6), r.z])
    write(tmp_path / 'logger.csv', 'stamp_us,vertical', rows, lambda v: f'{v[0]:.0f},{float(v[1])!r}')
    fails_with('no acceleration column', str(tmp_path / 'logger.csv'))
    run = one_run(str(tmp_path / 'logger.csv'), '--columns', 't=stamp_us,z=vertical', '--time-unit', 'us')
    assert run['motion']['v_max_m_s'] == pytest.approx(tr.v_max, rel=0.01)
    assert run['vibration']['x']['present'] is False and run['vibration']['y']['present'] is False
    assert run['vibration']['x']['max_pkpk_m_s2'] is None
    assert run['vibration']['z']['max_pkpk_mg'] > 0
    by_number = one_run(str(tmp_path / 'logger.csv'), '--columns', 't=1,z=2', '--time-unit', 'us')
    assert by_number['motion']['v_max_m_s'] == pytest.approx(run['motion']['v_max_m_s'])
    fails_with('no such column', str(tmp_path / 'logger.csv'), '--columns', 't=stamp_us,z=nope')


def test_empty_cells_rejected_with_line_and_column_or_interpolated(tmp_path: Path, tr) -> None:
    t, x, y, z = (a.tolist() for a in (tr.recording.times, tr.recording.x, tr.recording.y, tr.recording.z))
    text = ['t,x,y,z'] + [
        f'{t[i]!r},{x[i]!r},{"" if i == 500 else repr(y[i])},{z[i]!r}' for i in range(len(t))
    ]
    (tmp_path / 'holes.csv').write_text('\n'.join(text) + '\n')
    line = fails_with('line 502', str(tmp_path / 'holes.csv'))
    assert "'y'" in line and 'empty' in line
    run = one_run(str(tmp_path / 'holes.csv'), '--empty-cells', 'interpolate')
    assert run['motion']['v_max_m_s'] == pytest.approx(tr.v_max, rel=0.01)


def test_evimp1_cut_mid_line_names_the_line(tmp_path: Path) -> None:
    rows = '\n'.join('0.1 0.2 0.3 50.0' for _ in range(300))
    (tmp_path / 'cut.txt').write_text(f'EVIMP1\n256\n{rows}\n0.1 0.2')
    line = fails_with('line 303', str(tmp_path / 'cut.txt'))
    assert 'usecols' not in line and 'EVIMP1' in line
    (tmp_path / 'num.txt').write_text(f'EVIMP1\n256\n{rows}\n0.1 0.2 0.3 5-')
    fails_with('line 303', str(tmp_path / 'num.txt'))


def test_csv_read_in_bounded_memory(tmp_path: Path) -> None:
    """1 M rows (about 45 MB of CSV): peak memory stays far below what holding the file takes."""
    one = trip(fs=1000.0, v=2.0, cruise=4.0, pre=3.0, post=3.0, seed=3).recording
    n_trips = 64
    path = tmp_path / 'big.csv'
    with path.open('w') as f:
        f.write('time,x,y,z\n')
        t0 = 0.0
        for _ in range(n_trips):
            block = np.column_stack([one.times + t0, one.x, one.y, one.z])
            np.savetxt(f, block, fmt='%.6f', delimiter=',')
            t0 += one.times[-1] + 1e-3
    rows = n_trips * len(one)
    assert rows > 1_000_000
    code = (
        'import runpy, sys\n'
        f'sys.argv = ["hsehv_analysis", {str(path)!r}, "--json"]\n'
        'try:\n    runpy.run_module("hsehv_analysis", run_name="__main__")\n'
        'except SystemExit as e:\n    rc = e.code\n'
        # VmHWM is this image's own peak; ru_maxrss would carry the parent's peak over the exec.
        'hwm = [ln for ln in open("/proc/self/status") if ln.startswith("VmHWM")][0].split()[1]\n'
        'print("RSS", hwm, rc, file=sys.stderr)\n'
    )
    env = {'PYTHONPATH': LIB_PATH, 'PATH': '/usr/bin:/bin', 'MPLBACKEND': 'Agg'}
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, env=env, timeout=900)
    rss_line = [ln for ln in out.stderr.splitlines() if ln.startswith('RSS')][-1]
    _, kb, rc = rss_line.split()
    assert rc == '0', out.stderr[-2000:]
    runs = json.loads(out.stdout)['runs']
    assert len(runs) == n_trips
    assert all(r['motion']['v_max_m_s'] == pytest.approx(2.0, rel=0.01) for r in runs)
    # The whole file as Python rows takes about 10x its size; chunks of 65536 rows take a few MB.
    assert int(kb) / 1024 < 250, (
        f'peak RSS {int(kb) / 1024:.0f} MB for {os.path.getsize(path) / 1e6:.0f} MB of CSV'
    )
