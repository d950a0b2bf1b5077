"""What a run reports: honest warnings, absent phases, boundary sensitivity, loss fields, the figure."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

from helpers import run_module, watched_fifo
from hsehv_analysis.iso.analysis import AnalysisOptions, analyse
from hsehv_analysis.iso.report import run_to_dict
from hsehv_analysis.recordings.eva import write_evimp1
from hsehv_analysis.recordings.recording import Recording
from hsehv_analysis.recordings.synthetic import trip

REPO = Path(__file__).resolve().parents[2]
REAL = (REPO / '..' / 'shared' / 'data' / 'realdata' / 'elevator').resolve()


def cli(*args: str, timeout: float = 900) -> subprocess.CompletedProcess[str]:
    return run_module('hsehv_analysis', *args, timeout=timeout)


def test_duplicates_are_not_called_out_of_order() -> None:
    r = trip(fs=256.0).recording
    t = r.times.copy()
    t[2000] = t[1999]  # one duplicated stamp during the ride, nothing goes back
    run = analyse(Recording(t, r.x, r.y, r.z, source='dup'))[0]
    text = ' '.join(run.warnings)
    assert 'duplicated' in text
    assert 'out of order' not in text and 'back in time' not in text
    t2 = r.times.copy()
    t2[2500], t2[2501] = t2[2501], t2[2500]
    run2 = analyse(Recording(t2, r.x, r.y, r.z, source='swap'))[0]
    assert 'back in time' in ' '.join(run2.warnings)


def test_irregular_warning_states_min_and_max_step() -> None:
    """phyphox: most steps 37.71 ms, a few shorter; the old text said "max step 37.71 ms vs 37.71 ms"."""
    r = trip(fs=26.52, v=1.0, a=0.4, j=0.4, cruise=3.0, noise=0.0005).recording
    t = r.times.copy()
    t[50:60] -= 0.5 * (t[1] - t[0])  # ten steps of half a period, then one of 1.5
    run = analyse(Recording(t, r.x, r.y, r.z, source='phy'))[0]
    w = next(w for w in run.warnings if w.startswith('irregular'))
    assert 'steps 18.8' in w and 'to 56.5' in w and 'median 37.7' in w, w


@pytest.mark.slow
def test_incomplete_phase_absent_never_negative(tmp_path: Path) -> None:
    tr = trip(fs=256.0)
    r = tr.recording
    stop = tr.boundaries[3] - 0.6  # recording ends during the deceleration ramp-out
    keep = r.times < stop
    cut = Recording(r.times[keep], r.x[keep], r.y[keep], r.z[keep], sample_rate=256.0)
    write_evimp1(tmp_path / 'cut.txt', cut)
    doc = json.loads(cli(str(tmp_path / 'cut.txt'), '--json').stdout)
    m = doc['runs'][0]['motion']
    assert m['d_max_m_s2'] is None and m['d95_m_s2'] is None
    assert 'deceleration' in m['absent_phases']
    assert doc['runs'][0]['complete'] is False


@pytest.mark.slow
def test_real_phyphox_phase_never_negative() -> None:
    path = REAL / 'phyphox_bht_berlin' / 'phyphox_series0_Acceleration.csv'
    if not path.is_file():
        pytest.skip('real data absent')
    doc = json.loads(cli(str(path), '--json').stdout)
    for run in doc['runs']:
        for key in ('a_max_m_s2', 'a95_m_s2', 'd_max_m_s2', 'd95_m_s2'):
            v = run['motion'][key]
            assert v is None or v > 0, (key, v)


@pytest.mark.slow
def test_sensitivity_warns_on_the_otis_down_ride() -> None:
    path = REAL / 'otis_lift_check' / 'otis_down_1022.txt'
    if not path.is_file():
        pytest.skip('real data absent')
    run = json.loads(cli(str(path), '--json').stdout)['runs'][0]
    z = run['boundary_sensitivity']['axes']['z']['max_pkpk']
    assert z['low_m_s2'] / 9.80665e-3 == pytest.approx(17.75, abs=0.2)
    assert z['high_m_s2'] / 9.80665e-3 == pytest.approx(20.35, abs=0.2)
    assert z['spread'] > 0.05
    w = [w for w in run['warnings'] if w.startswith('boundary sensitivity')]
    assert len(w) == 1 and 'Z max pk-pk' in w[0]
    assert 'jerk' in run['boundary_sensitivity']['rules']
    text = cli(str(path)).stdout
    assert 'Boundary sensitivity' in text


def test_sensitivity_quiet_on_a_clean_trip() -> None:
    run = analyse(trip(fs=256.0).recording)[0]
    assert run.sensitivity is not None
    assert all(s['max_pkpk'] < 0.05 for s in run.sensitivity.spread.values())
    assert not any('sensitivity' in w for w in run.warnings)


def test_loss_fields_in_json() -> None:
    r = trip(fs=256.0).recording
    keep = np.ones(len(r), dtype=bool)
    keep[3000:3040] = False  # a 156 ms gap during the ride
    keep[2000] = False  # an isolated missing sample: interpolated, still complete
    run = run_to_dict(analyse(Recording(r.times[keep], r.x[keep], r.y[keep], r.z[keep], source='g'))[0])
    assert run['complete'] is False
    assert run['samples_missing'] == 41
    assert run['samples_expected'] >= len(r) - 2000
    assert any('missing' in w for w in run['warnings'])
    clean = run_to_dict(analyse(r)[0])
    assert clean['complete'] is True and clean['samples_missing'] == 0 and clean['samples_dropped'] == 0


def test_plot_panels_share_the_time_axis(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import matplotlib

    matplotlib.use('Agg')
    from matplotlib.figure import Figure

    from hsehv_analysis.iso.report import plot_run

    seen = []
    orig = Figure.savefig

    def capture(self, *a, **kw):
        seen.append([ax.get_xlim() for ax in self.axes[:6]])
        return orig(self, *a, **kw)

    monkeypatch.setattr(Figure, 'savefig', capture)
    run = analyse(trip(fs=256.0).recording, AnalysisOptions(keep_traces=True))[0]
    plot_run(run, tmp_path)
    lims = seen[0]
    assert all(lim == pytest.approx(lims[0]) for lim in lims), lims


def test_plot_table_stays_on_the_page_with_verdicts(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The real EVA-625 run with sound and a limit preset: every row of the figure's table, the last
    verdict included, lies inside the page (was: the table ran off the bottom, lpa_max cut)."""
    import matplotlib

    matplotlib.use('Agg')
    from matplotlib.figure import Figure
    from matplotlib.table import Table

    from hsehv_analysis.iso.report import metric_rows, plot_run
    from hsehv_analysis.recordings.eva import read_evimp1

    eva = REPO.parent / 'shared' / 'data' / 'eva' / '2024F1447R01.txt'
    if not eva.is_file():
        pytest.skip(f'golden EVA file absent: {eva}')
    seen = []
    orig = Figure.savefig

    def capture(self, *a, **kw):
        self.canvas.draw()
        page = self.bbox
        table = next(c for ax in self.axes for c in ax.get_children() if isinstance(c, Table))
        cells = table.get_celld()
        rows = max(r for r, _ in cells) + 1
        boxes = [cell.get_window_extent(self.canvas.get_renderer()) for cell in cells.values()]
        seen.append((rows, min(b.y0 for b in boxes) - page.y0, page.y1 - max(b.y1 for b in boxes)))
        return orig(self, *a, **kw)

    monkeypatch.setattr(Figure, 'savefig', capture)
    run = analyse(read_evimp1(eva), AnalysisOptions(keep_traces=True, limits='oem_app'))[0]
    assert run.verdicts and run.sound is not None
    plot_run(run, tmp_path)
    rows, below, above = seen[0]
    assert rows == len(metric_rows(run))
    assert below >= 0 and above >= 0, (rows, below, above)


@pytest.fixture(scope='module')
def good(tmp_path_factory: pytest.TempPathFactory) -> Path:
    p = tmp_path_factory.mktemp('hostile') / 'good.txt'
    write_evimp1(p, trip(fs=256.0).recording)
    return p


def one_line_exit_2(out: subprocess.CompletedProcess[str], words: str) -> None:
    assert out.returncode == 2, (out.stdout[-500:], out.stderr)
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and 'Traceback' not in out.stderr, out.stderr
    assert words.lower() in lines[0].lower(), lines[0]


@pytest.mark.parametrize(
    'rate,words',
    [('1e300', 'sample rate'), ('1.2.3', 'sample rate'), ('nan', 'sample rate'), ('-5', 'sample rate')],
)
@pytest.mark.slow
def test_hostile_sample_rate_comment(tmp_path: Path, rate: str, words: str) -> None:
    p = tmp_path / 'r.csv'
    p.write_text(f'# sample_rate: {rate}\nx,y,z\n' + '0,0,0\n' * 100)
    one_line_exit_2(cli(str(p)), words)


@pytest.mark.parametrize(
    'args,words',
    [
        (['--manual', 'nan,nan,nan,nan'], 'manual'),
        (['--manual', '1,inf,3,4'], 'manual'),
        (['--manual', '1,2,2,4'], 'increasing'),
        (['--fraction', 'nan'], 'fraction'),
        (['--gravity', 'inf'], 'gravity'),
        (['--gravity', '1e308'], 'gravity'),
        (['--start', 'nan'], 'start'),
        (['--start', '5', '--end', '2'], 'after'),
    ],
)
@pytest.mark.slow
def test_hostile_numbers_refused_up_front(good: Path, args: list[str], words: str) -> None:
    out = cli(str(good), *args)
    one_line_exit_2(out, words)
    assert out.stdout == ''


@pytest.mark.slow
def test_plot_onto_a_file_or_unwritable_place_refused_before_work(good: Path, tmp_path: Path) -> None:
    f = tmp_path / 'afile'
    f.write_text('x')
    out = cli(str(good), '--plot', str(f))
    one_line_exit_2(out, 'not a folder')
    assert out.stdout == ''
    out = cli(str(good), '--plot', str(f / 'sub'))
    one_line_exit_2(out, 'cannot write')
    assert out.stdout == ''


@pytest.mark.slow
def test_fifo_refused_at_once(tmp_path: Path) -> None:
    fifo = tmp_path / 'pipe.csv'
    with watched_fifo(fifo) as opened:
        out = cli(str(fifo), timeout=120)
        one_line_exit_2(out, 'is a FIFO')
        assert not opened.is_set()


def _write_csv(path: Path, t: np.ndarray, r: Recording) -> None:
    rows = zip(t.tolist(), r.x.tolist(), r.y.tolist(), r.z.tolist())
    path.write_text('t,x,y,z\n' + '\n'.join(f'{a!r},{b!r},{c!r},{d!r}' for a, b, c, d in rows) + '\n')


@pytest.mark.slow
def test_one_corrupt_stamp_is_dropped_and_counted_not_a_cut_ride(tmp_path: Path) -> None:
    """One corrupt stamp (1e12 s) mid-ride: that sample is dropped and counted, as the live analyser
    does; the ride stays one run with the clean recording's numbers (it was cut in two before)."""
    r = trip(fs=256.0).recording
    t = r.times.copy()
    t[3000] = 1e12
    p = tmp_path / 'stray.csv'
    _write_csv(p, t, r)
    out = cli(str(p), '--json')
    assert out.returncode == 0, out.stderr
    runs = json.loads(out.stdout)['runs']
    assert len(runs) == 1
    assert runs[0]['samples_dropped'] == 1
    assert any('1 samples dropped while reading' in w for w in runs[0]['warnings'])
    clean = analyse(r)[0]
    assert runs[0]['vibration']['y']['max_pkpk_m_s2'] == pytest.approx(
        clean.vibration['y'].pp.max_pkpk, rel=0.02
    )


@pytest.mark.slow
def test_resampling_that_would_explode_is_refused(tmp_path: Path) -> None:
    """Every fourth step 20 periods long: resampling to the median step would need 5.75x the
    samples; refused up front with the estimate, not resampled into a made-up signal."""
    r = trip(fs=256.0).recording
    steps = np.where(np.arange(len(r) - 1) % 4 == 3, 20.0, 1.0) / 256.0
    p = tmp_path / 'sparse.csv'
    _write_csv(p, np.concatenate([[0.0], np.cumsum(steps)]), r)
    out = cli(str(p))
    one_line_exit_2(out, 'resampling them would need')


@pytest.mark.slow
@pytest.mark.parametrize('fs', [8.0, 20.0])
def test_sample_rate_too_low_for_the_motion_filter_one_line(tmp_path: Path, fs: float) -> None:
    """At 20 Hz or less the 10 Hz motion low-pass cannot be built: one line and exit 2 (it was a
    scipy traceback)."""
    r = trip(fs=fs).recording
    p = tmp_path / 'slow.csv'
    _write_csv(p, r.times, r)
    out = cli(str(p))
    one_line_exit_2(out, 'needs more than 20 Hz')
