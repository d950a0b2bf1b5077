"""``python -m hsehv_sim evaluate|reproduce``."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def run(*args):
    env = dict(os.environ, PYTHONPATH=f'{REPO / "src" / "hsehv_core"}:{REPO / "src" / "hsehv_sim"}')
    return subprocess.run(
        [sys.executable, '-m', 'hsehv_sim', *args], capture_output=True, text=True, env=env, timeout=120
    )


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
    out = json.loads(
        run(
            'evaluate',
            '--json',
            '--start',
            'steady',
            '--duration',
            '20',
            '--k',
            '228840',
            '--c',
            '4754.9',
            '--l1',
            '3.0',
        ).stdout
    )
    assert out['peak_to_peak_m_s2'] == pytest.approx(out['steady_state_peak_to_peak_m_s2'], rel=1e-5)


def test_evaluate_text_output():
    res = run('evaluate')
    assert res.returncode == 0 and 'peak-to-peak' in res.stdout and 'coupled' in res.stdout


@pytest.mark.parametrize(
    'args,reason',
    [
        (['--k', '-1'], 'k must be > 0'),
        (['--dt', '0'], 'dt must be > 0'),
        (['--speed', '0'], 'speed'),
        (['--c', 'nan'], 'must be finite'),
    ],
)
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


@pytest.mark.parametrize(
    'args,reason',
    [
        (['--amplitude', 'nan'], 'amplitude'),
        (['--amplitude', 'inf'], 'amplitude'),
        (['--speed', '-inf'], 'speed'),
        (['--duration', 'nan'], 'duration'),
        (['--wavelength', '1e400'], 'wavelength'),
        (['--k', 'abc'], 'k'),
    ],
)
def test_evaluate_non_finite_numbers_refused_with_one_line(args, reason):
    res = run('evaluate', *args)
    assert res.returncode == 2, (res.stdout[-500:], res.stderr)
    assert 'Traceback' not in res.stderr and len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert reason in res.stderr and res.stdout == ''


@pytest.mark.parametrize(
    'args',
    [['--k', '1e300'], ['--amplitude', '1e300'], ['--amplitude', '1e300', '--json'], ['--m', '1e-300']],
)
def test_evaluate_overflowing_result_exits_2_with_the_reason(args):
    """Finite inputs whose result overflows double precision: no nan printed, no numpy warning."""
    res = run('evaluate', *args)
    assert res.returncode == 2, (res.stdout[-500:], res.stderr[-2000:])
    assert res.stdout == '' and 'Warning' not in res.stderr and 'Traceback' not in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert 'not finite' in res.stderr, res.stderr


@pytest.mark.parametrize(
    'args', [['--duration', '1e9'], ['--dt', '1e-12'], ['--duration', '1e6', '--dt', '1e-4']]
)
def test_evaluate_absurd_sizes_refused_before_allocating(args):
    """1e12 samples would need hundreds of TB: refused up front with the estimate, not a MemoryError."""
    res = run('evaluate', *args)
    assert res.returncode == 2, (res.stdout[-500:], res.stderr[-2000:])
    assert 'Traceback' not in res.stderr and 'MemoryError' not in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
    assert 'samples' in res.stderr and 'memory' in res.stderr


@pytest.mark.slow
def test_reproduce_output_checked_before_work(tmp_path):
    (tmp_path / 'f').write_text('x')
    res = run('reproduce', '-o', str(tmp_path / 'f' / 'rep.md'))
    assert res.returncode == 2 and 'Traceback' not in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1 and 'rep.md' in res.stderr
    res = run('reproduce', '-o', str(tmp_path))
    assert res.returncode == 2 and 'Traceback' not in res.stderr and 'folder' in res.stderr


def test_argparse_errors_are_one_line():
    res = run('evaluate', '--start', 'sideways')
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1
