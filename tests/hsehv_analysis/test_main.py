"""The command line: output and bad-input handling."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest

from helpers import run_module
from hsehv_analysis.recordings.bagwriter import write_bag
from hsehv_analysis.recordings.eva import write_evimp1
from hsehv_analysis.recordings.synthetic import trip

REPO = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.slow  # every test runs the CLI as a process (seconds each); make check skips them


def cli(*args: str, timeout: float = 900) -> subprocess.CompletedProcess[str]:
    return run_module('hsehv_analysis', *args, timeout=timeout)


@pytest.fixture(scope='module')
def files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp('cli')
    tr = trip(fs=256.0, sound=True)
    write_bag(d / 'bag', tr.recording, sound_topic='/car/sound')
    write_bag(d / 'sq', tr.recording, storage='sqlite3')
    write_evimp1(d / 'trip.txt', tr.recording)
    mcap = next((d / 'bag').glob('*.mcap'))
    data = mcap.read_bytes()
    (d / 'truncated.mcap').write_bytes(data[: len(data) // 2])
    (d / 'corrupt.mcap').write_bytes(b'\x89MCAP0\r\n' + bytes(range(256)) * 20)
    (d / 'garbage.db3').write_bytes(b'not sqlite at all' * 50)
    (d / 'empty.txt').write_bytes(b'')
    (d / 'unknown.bin').write_bytes(b'\x00\x01\x02')
    (d / 'short.txt').write_text('EVIMP1\n256\n1 2 3 4\n1 2 3')
    (d / 'flat.txt').write_text('EVIMP1\n256\n' + '0 0 0 50\n' * 2000)
    (d / 'notabag').mkdir()
    return {p.name: p for p in d.iterdir()} | {'sq': d / 'sq', 'bag': d / 'bag'}


def test_table_and_json(files: dict[str, Path], tmp_path: Path) -> None:
    out = cli(str(files['trip.txt']), str(files['bag']), '--limits', 'oem_app', '--plot', str(tmp_path))
    assert out.returncode == 0, out.stderr
    assert 'max pk-pk' in out.stdout
    assert len(list(tmp_path.glob('*.png'))) == 2
    assert len(list(tmp_path.glob('*.pdf'))) == 2
    js = cli(str(files['sq']), '--json', '--boundaries', 'jerk')
    assert js.returncode == 0, js.stderr
    doc = json.loads(js.stdout)
    run = doc['runs'][0]
    for axis in 'xyz':
        assert set(run['vibration'][axis]) >= {'max_pkpk_mg', 'a95_mg', 'max_pkpk_m_s2', 'a95_m_s2', 'n'}
    assert set(run['motion']) >= {'v_max_m_s', 'a_max_m_s2', 'd_max_m_s2', 'jerk_max_m_s3', 'distance_m'}
    assert run['sound']['lpa_max_dba'] is None
    assert run['boundaries']['mode'] == 'jerk'
    assert len(run['boundaries']['times_from_first_sample_s']) == 4
    assert run['limits']['verdicts'] == []  # no default verdict
    assert isinstance(run['warnings'], list)


@pytest.mark.parametrize(
    'name,extra,words',
    [
        ('missing.mcap', [], 'no such file'),
        ('corrupt.mcap', [], 'bag'),
        ('garbage.db3', [], 'bag'),
        ('empty.txt', [], 'empty'),
        ('unknown.bin', [], 'unsupported format'),
        ('short.txt', [], 'EVIMP1'),
        ('flat.txt', [], 'no run'),
        ('notabag', [], 'not a rosbag2 bag'),
        ('bag', ['--topic', '/wrong'], 'not found'),
        ('bag', ['--topic', '/car/sound'], 'its type is'),
        ('trip.txt', ['--limits', 'nonsense'], 'unknown limit preset'),
        ('trip.txt', ['--manual', '1,2'], 'four times'),
    ],
)
def test_bad_input_exit_2_one_line(
    files: dict[str, Path], tmp_path: Path, name: str, extra: list[str], words: str
) -> None:
    path = files.get(name, tmp_path / name)
    out = cli(str(path), *extra)
    assert out.returncode == 2, (out.stdout, out.stderr)
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1, out.stderr
    assert 'Traceback' not in out.stderr
    assert words.lower() in lines[0].lower()
