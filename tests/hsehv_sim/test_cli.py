"""``python -m hsehv_sim evaluate|reproduce``."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def run(*args):
    env = dict(os.environ, PYTHONPATH=str(REPO / 'src' / 'hsehv_sim'))
    return subprocess.run([sys.executable, '-m', 'hsehv_sim', *args], capture_output=True, text=True, env=env,
                          timeout=120)


def test_evaluate_json_defaults_are_table1_at_7_m_s():
    res = run('evaluate', '--json')
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    f = out['natural_frequencies_hz']
    assert f['decoupled'] == pytest.approx([2.5692, 3.6718], abs=1e-4)
    assert f['coupled'] == pytest.approx([2.5230, 3.7037], abs=1e-4)
    assert out['peak_to_peak_m_s2'] > out['steady_state_peak_to_peak_m_s2'] > 0
    m = out['modelling']
    assert m['start'] == 'rest' and m['dt_s'] == 1e-3 and m['window_s'] == [0.0, 10.0]
    assert m['speed_m_s'] == 7.0 and m['amplitude_left_m'] == 1e-3 and m['wavelength_m'] == 5.0
    assert out['samples'] == 10001


def test_evaluate_steady_matches_closed_form():
    out = json.loads(run('evaluate', '--json', '--start', 'steady', '--duration', '20', '--k', '228840',
                         '--c', '4754.9', '--l1', '3.0').stdout)
    assert out['peak_to_peak_m_s2'] == pytest.approx(out['steady_state_peak_to_peak_m_s2'], rel=1e-5)


def test_evaluate_text_output():
    res = run('evaluate')
    assert res.returncode == 0 and 'peak-to-peak' in res.stdout and 'coupled' in res.stdout


@pytest.mark.parametrize('args,reason', [
    (['--k', '-1'], 'k must be > 0'), (['--dt', '0'], 'dt must be > 0'), (['--speed', '0'], 'speed'),
    (['--c', 'nan'], 'c must be a finite'),
])
def test_evaluate_bad_input_exits_2_with_one_line(args, reason):
    res = run('evaluate', *args)
    assert res.returncode == 2
    assert reason in res.stderr and 'Traceback' not in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1


def test_reproduce_writes_report(tmp_path):
    out = tmp_path / 'rep.md'
    res = run('reproduce', '-o', str(out))
    assert res.returncode == 0, res.stderr
    text = out.read_text()
    assert 'd2 agrees to print precision in 30 of 30 rows, d3 in 29 of 30' in text
    assert '| paper (eq 17) | 2.57 | 3.67 |' in text
