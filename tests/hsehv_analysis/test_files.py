"""One file at a time (hsehv_analysis.recordings.files.analyse_path) and the batch command line."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import Writer

from helpers import run_module
from hsehv_analysis.recordings.bagwriter import write_bag
from hsehv_analysis.recordings.eva import write_evimp1
from hsehv_analysis.recordings.synthetic import trip
from hsehv_analysis.recordings.typestore import IMU, make_message, typestore

pytestmark = pytest.mark.slow  # the command line as a process (seconds each); make check skips them
REPO = Path(__file__).resolve().parents[2]


def cli(*args: str, timeout: float = 900) -> subprocess.CompletedProcess[str]:
    return run_module('hsehv_analysis', *args, timeout=timeout)


def two_topic_bag(path: Path) -> tuple[float, float]:
    """A bag with two Imu topics (different frames and speeds); return their v_max."""
    ts = typestore()
    a = trip(fs=256.0, v=2.5, seed=1).recording
    b = trip(fs=256.0, v=-1.5, seed=2).recording
    with Writer(path, version=9) as w:
        ca = w.add_connection('/car/imu', IMU, typestore=ts)
        cb = w.add_connection('/cabin/imu', IMU, typestore=ts)
        items = [
            (int(round(rec.times[i] * 1e9)), k, i) for k, rec in enumerate((a, b)) for i in range(len(rec))
        ]
        for ns, k, i in sorted(items):
            conn, rec, frame = ((ca, a, 'car_link'), (cb, b, 'cabin_link'))[k]
            msg = make_message(IMU, ns, rec.x[i], rec.y[i], rec.z[i], frame_id=frame)
            w.write(conn, ns, bytes(ts.serialize_cdr(msg, IMU)))
    return 2.5, 1.5


@pytest.fixture(scope='module')
def data(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp('files')
    two_topic_bag(d / 'two')
    tr = trip(fs=256.0)
    write_evimp1(d / 'good.txt', tr.recording)
    write_bag(d / 'one', tr.recording, frame_id='imu_frame')
    (d / 'cut.txt').write_text('EVIMP1\n256\n1 2 3 4\n1 2')
    return {
        'two': d / 'two',
        'good': d / 'good.txt',
        'one': d / 'one',
        'cut': d / 'cut.txt',
        'missing': d / 'missing.mcap',
    }


def test_analyse_path_reports_every_acceleration_topic(data: dict[str, Path]) -> None:
    from hsehv_analysis.recordings.files import FileOptions, analyse_path
    from hsehv_analysis.recordings.sources import SourceOptions

    res = analyse_path(data['two'], options=FileOptions())
    got = {s.topic: s for s in res.streams}
    assert set(got) == {'/car/imu', '/cabin/imu'}
    assert got['/car/imu'].frame == 'car_link' and got['/cabin/imu'].frame == 'cabin_link'
    assert got['/car/imu'].runs[0].motion.v_max == pytest.approx(2.5, rel=0.01)
    assert got['/cabin/imu'].runs[0].motion.v_max == pytest.approx(1.5, rel=0.01)
    only = analyse_path(data['two'], options=FileOptions(source=SourceOptions(topic='/cabin/imu')))
    assert [s.topic for s in only.streams] == ['/cabin/imu']


def test_cli_text_and_json_name_source_topic_and_frame(data: dict[str, Path]) -> None:
    out = cli(str(data['two']))
    assert out.returncode == 0, out.stderr
    assert '/car/imu' in out.stdout and '/cabin/imu' in out.stdout
    assert 'car_link' in out.stdout and 'cabin_link' in out.stdout
    js = cli(str(data['two']), str(data['good']), '--json')
    assert js.returncode == 0, js.stderr
    doc = json.loads(js.stdout)
    runs = doc['runs']
    assert {(r['topic'], r['frame']) for r in runs} == {
        ('/car/imu', 'car_link'),
        ('/cabin/imu', 'cabin_link'),
        (None, None),
    }
    assert all(r['source'] for r in runs)
    vmax = {r['topic']: r['motion']['v_max_m_s'] for r in runs}
    assert vmax['/car/imu'] == pytest.approx(2.5, rel=0.01) and vmax['/cabin/imu'] == pytest.approx(
        1.5, rel=0.01
    )
    one = json.loads(cli(str(data['one']), '--json').stdout)['runs'][0]
    assert one['topic'] == '/car/imu' and one['frame'] == 'imu_frame'


def test_batch_prints_every_result_and_every_error(data: dict[str, Path]) -> None:
    out = cli(str(data['good']), str(data['missing']), str(data['cut']), str(data['one']))
    assert out.returncode == 2
    assert out.stdout.count('run 0') == 2, out.stdout  # good.txt and one/
    assert str(data['good']) in out.stdout and str(data['one']) in out.stdout
    errors = out.stderr.strip().splitlines()
    assert len(errors) == 2, out.stderr
    assert str(data['missing']) in errors[0] and str(data['cut']) in errors[1]
    assert 'Traceback' not in out.stderr
    js = cli(str(data['good']), str(data['missing']), '--json')
    assert js.returncode == 2
    doc = json.loads(js.stdout)
    assert [f.get('error') is None for f in doc['files']] == [True, False]
    assert 'no such file' in doc['files'][1]['error']
    assert len(doc['runs']) == 1


def test_one_time_base_in_json(data: dict[str, Path]) -> None:
    doc = json.loads(cli(str(data['good']), '--json').stdout)
    run = doc['runs'][0]
    assert 'max_pkpk_time_s' not in run['vibration']['y']
    t = run['vibration']['y']['max_pkpk_time_from_first_sample_s']
    b = run['boundaries']['times_from_first_sample_s']
    assert b[1] <= t <= b[2]
    assert run['first_sample_stamp_s'] == pytest.approx(0.0)


def test_crop_start_end(tmp_path: Path) -> None:
    """Handling before the ride (a big bump in the first seconds) is cut off by --start."""
    tr = trip(fs=256.0, pre=8.0)
    rec = tr.recording
    z = rec.z.copy()
    t = rec.times
    z[(t > 1.0) & (t < 2.5)] += 3.0 * np.sin(2 * np.pi * 2.0 * t[(t > 1.0) & (t < 2.5)])
    from hsehv_analysis.recordings.recording import Recording

    write_evimp1(tmp_path / 'h.txt', Recording(t, rec.x, rec.y, z, sample_rate=256.0))
    out = json.loads(
        cli(str(tmp_path / 'h.txt'), '--json', '--start', '3.0', '--end', str(t[-1] - 0.5)).stdout
    )
    assert len(out['runs']) == 1
    run = out['runs'][0]
    assert run['motion']['v_max_m_s'] == pytest.approx(tr.v_max, rel=0.01)
    # Times stay from the first sample of the file, not of the crop.
    assert run['boundaries']['times_from_first_sample_s'][0] == pytest.approx(tr.boundaries[0], abs=0.05)
    bad = cli(str(tmp_path / 'h.txt'), '--start', '500')
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1
