import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from helpers import run_module, watched_fifo
from hsehv_opt.cli import main

ROOT = Path(__file__).resolve().parents[2]


def test_table2_json(capsys):
    assert main(['table2', '--json', '--generations', '60']) == 0
    rep = json.loads(capsys.readouterr().out)
    mis = [r for r in rep['coefficients'] if r['misprint']]
    assert len(mis) == 1 and mis[0]['fit'] == pytest.approx(-3.4745e-4, rel=1e-4)
    assert rep['chosen_mu'] == pytest.approx(0.4)
    assert rep['same_k_c5000_d1_by_fit'] < rep['paper_design_d1_by_fit']


@pytest.mark.parametrize(
    'argv, reason',
    [
        (['optimise', '--seed', '-3'], 'seed'),
        (['optimise', '--weight', '1.5'], 'lambda'),
        (['optimise', '--population', '3'], 'population'),
        (['optimise', '--config', '/nonexistent.yaml'], 'cannot read'),
        (['optimise', '--samples', '/nonexistent.csv'], 'cannot read'),
    ],
)
def test_bad_input_exit_2_one_line(capsys, argv, reason):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert reason in err and len(err.splitlines()) == 1 and 'Traceback' not in err


@pytest.mark.slow
@pytest.mark.parametrize('design', [['--k', '1e300', '--c', '2000'], ['--k', '3e5', '--c', '1e300']])
def test_evaluate_overflowing_result_exits_2_with_the_reason(design):
    """Finite inputs whose true-model result overflows: exit 2 with one line, no nan, no warnings."""
    proc = run_module('hsehv_opt', 'evaluate', *design, '--L', '6.5', timeout=300)
    assert proc.returncode == 2, (proc.stdout[-500:], proc.stderr[-2000:])
    err = proc.stderr.strip()
    assert proc.stdout == '' and len(err.splitlines()) == 1 and 'not finite' in err, err


@pytest.mark.slow  # a whole interpreter
def test_argparse_errors_exit_2():
    proc = subprocess.run(
        [sys.executable, '-m', 'hsehv_opt', 'optimise', '--algorithm', 'ga'],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env={
            'PYTHONPATH': ':'.join(
                f'{ROOT}/src/{p}' for p in ('hsehv_core', 'hsehv_opt', 'hsehv_sim', 'hsehv_analysis')
            ),
            'PATH': '/usr/bin:/bin',
        },
    )
    assert proc.returncode == 2 and 'Traceback' not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


@pytest.mark.slow  # a whole workflow and its figures
def test_optimise_json_and_plots(capsys, tmp_path):
    rc = main(
        [
            'optimise',
            '--generations',
            '40',
            '--json',
            '--plot',
            str(tmp_path),
            '--quiet',
            '--front-limit',
            '50',
        ]
    )
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert {'k_n_m', 'c_n_s_m', 'L_m', 'd1', 'd2', 'd1_verified'} <= set(out['chosen'])
    assert 0 < len(out['front']) <= 50
    assert {'k_n_m', 'c_n_s_m', 'L_m', 'd1', 'd2'} <= set(out['front'][0])
    assert {'r2_train', 'r2_test', 'coefficients'} <= set(out['surrogate'])
    assert len(out['reference_point']) == 2 and out['hypervolume'] > 0 and out['wall_s'] > 0
    for name in ('front.png', 'surrogate.png', 'convergence.png'):
        data = (tmp_path / name).read_bytes()
        assert data[:8] == b'\x89PNG\r\n\x1a\n' and len(data) > 5000


def test_optimise_with_user_samples(capsys, tmp_path, table2):
    from hsehv_opt.samples import write_samples

    p = tmp_path / 't2.csv'
    write_samples(p, table2.x_si, table2.d1)
    assert (
        main(
            [
                'optimise',
                '--samples',
                str(p),
                '--generations',
                '30',
                '--json',
                '--quiet',
                '--surrogate',
                'rsm',
                '--front-limit',
                '5',
            ]
        )
        == 0
    )
    out = json.loads(capsys.readouterr().out)
    assert out['surrogate']['coefficients']['paper_kn_m'][7] == pytest.approx(-3.4745e-4, rel=1e-4)
    assert out['surrogate']['n_train'] == 30


def _cli(*args, timeout=300):
    return run_module('hsehv_opt', *args, timeout=timeout)


def _one_line_2(proc, words):
    assert proc.returncode == 2, (proc.stdout[-500:], proc.stderr[-2000:])
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and 'Traceback' not in proc.stderr, proc.stderr
    assert words in lines[0], lines[0]


def _samples(path, rows):
    path.write_text('k,c,L,d1\n' + '\n'.join(','.join(repr(float(v)) for v in r) for r in rows) + '\n')
    return path


def _lhs_rows(table2, **change):
    rows = np.column_stack([table2.x_si, table2.d1]).copy()
    for i, (col, value) in enumerate(change.items()):
        rows[i, ['k', 'c', 'L', 'd1'].index(col)] = value
    return rows


@pytest.mark.slow  # a whole interpreter or workflow
@pytest.mark.parametrize(
    'col,value,words',
    [
        ('k', 5.0e6, 'outside the design bounds'),
        ('L', 60.0, 'outside the design bounds'),
        ('d1', -0.3, 'd1 must be >= 0'),
    ],
)
def test_samples_far_outside_bounds_or_negative_d1_refused(tmp_path, table2, col, value, words):
    p = _samples(tmp_path / 's.csv', _lhs_rows(table2, **{col: value}))
    proc = _cli('optimise', '--samples', str(p), '--generations', '5', '--quiet')
    _one_line_2(proc, words)
    assert proc.stdout == ''


@pytest.mark.slow  # a whole interpreter or workflow
def test_samples_slightly_outside_bounds_warned(tmp_path, table2):
    p = _samples(tmp_path / 's.csv', _lhs_rows(table2, k=5.1e5))
    proc = _cli(
        'optimise', '--samples', str(p), '--generations', '5', '--quiet', '--json', '--surrogate', 'rsm'
    )
    assert proc.returncode == 0, proc.stderr
    assert 'outside the design bounds' in proc.stderr and 'Traceback' not in proc.stderr
    assert any('outside the design bounds' in w for w in json.loads(proc.stdout)['warnings'])


@pytest.mark.slow  # a whole interpreter or workflow
def test_samples_fifo_refused_at_once(tmp_path):
    fifo = tmp_path / 'samples.csv'
    with watched_fifo(fifo) as opened:
        proc = _cli('optimise', '--samples', str(fifo), '--quiet', timeout=120)
        _one_line_2(proc, 'FIFO')
        assert not opened.is_set()


@pytest.mark.slow  # a whole interpreter or workflow
@pytest.mark.parametrize(
    'argv,words',
    [
        (['--population', '1000000000'], 'population'),
        (['--generations', '1000000000'], 'generations'),
        (['--weight', 'nan'], 'weight'),
    ],
)
def test_absurd_sizes_and_numbers_refused(argv, words):
    proc = _cli('optimise', '--quiet', *argv, timeout=120)
    _one_line_2(proc, words)


@pytest.mark.slow  # a whole interpreter or workflow
def test_plot_onto_a_file_refused_before_work(tmp_path):
    (tmp_path / 'f').write_text('x')
    proc = _cli('optimise', '--quiet', '--plot', str(tmp_path / 'f'), timeout=120)
    _one_line_2(proc, 'not a folder')
    assert proc.stdout == ''


@pytest.mark.slow  # a whole interpreter or workflow
def test_user_samples_that_disagree_with_the_test_set_are_warned(capsys, tmp_path, table2):
    """Table 2 (the paper's d1) against our simulated test set: R^2 test < 0 is said, not silent."""
    from hsehv_opt.samples import write_samples

    p = tmp_path / 't2.csv'
    write_samples(p, table2.x_si, table2.d1)
    assert (
        main(
            [
                'optimise',
                '--samples',
                str(p),
                '--generations',
                '10',
                '--json',
                '--quiet',
                '--surrogate',
                'rsm',
            ]
        )
        == 0
    )
    cap = capsys.readouterr()
    out = json.loads(cap.out)
    assert out['surrogate']['r2_test'] < 0
    assert any('R^2' in w for w in out['warnings']) and 'R^2' in cap.err
