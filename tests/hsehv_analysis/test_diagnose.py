"""Diagnosis of runs: spectral peaks, events, jolts and heights, modes, rail or car/drive, honest output.

Synthetic rides have known modes (the exact ZOH discretisation of modal filters driven by white
noise, so the poles are exact) and known impulse heights; the real OTIS up and down rides are
diagnosed through the command line; the simulated measured rides of hsehv_sim (guide rail with a
PSD and joint steps, sensor noise) check joint heights and the first mode against the model.
"""

from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

import numpy as np
import pytest
from scipy import signal

from helpers import run_module
from hsehv_analysis import MG
from hsehv_analysis.diagnosis.diagnose import (
    DiagnosisOptions,
    diagnose_lift,
    diagnose_run,
    lift_diagnostics_to_dict,
    parse_threshold,
    run_diagnostics_to_dict,
)
from hsehv_analysis.errors import ConfigError
from hsehv_analysis.iso.analysis import AnalysisOptions, analyse
from hsehv_analysis.iso.kinematics import integrate
from hsehv_analysis.recordings.eva import write_evimp1
from hsehv_analysis.recordings.recording import Recording
from hsehv_analysis.recordings.simride import ride_recording
from hsehv_analysis.recordings.synthetic import trip

REPO = Path(__file__).resolve().parents[2]
NO_MODES = DiagnosisOptions(modes=False)
OTIS = (REPO / '..' / 'shared' / 'data' / 'realdata' / 'elevator' / 'otis_lift_check').resolve()


def modal_response(u: np.ndarray, fs: float, modes: list[tuple[float, float, float]]) -> np.ndarray:
    """Acceleration of modes (f [Hz], zeta, gain) driven by force u: s^2 / (s^2 + 2 zeta w s + w^2), ZOH."""
    out = np.zeros_like(u)
    for f, zeta, gain in modes:
        w = 2 * math.pi * f
        num, den, _ = signal.cont2discrete(
            ([1.0, 0.0, 0.0], [1.0, 2 * zeta * w, w * w]), 1.0 / fs, method='zoh'
        )
        out += gain * signal.lfilter(np.ravel(num), den, u)
    return out


def modal_ride(
    *,
    direction: int = 1,
    start: float = 0.0,
    cruise: float = 60.0,
    v: float = 2.5,
    fs: float = 512.0,
    y_modes=((2.5, 0.05, 1.0), (6.0, 0.08, 0.6)),
    x_modes=((3.5, 0.04, 1.0),),
    impulses: tuple[float, ...] = (),
    impulse_times: tuple[float, ...] = (),
    impulse_gain: float = 40.0,
    level: float = 0.02,
    noise: float = 0.0005 * 9.80665,
    seed: int = 0,
):
    """A trip with modal x, y vibration and impulses at hoistway heights (and at times: not tied to heights).

    Returns (recording, true hoistway height of each sample)."""
    tr = trip(fs=fs, v=direction * v, cruise=cruise, x_amp=0.0, y_amp=0.0, z_amp=0.0, noise=0.0, seed=seed)
    rec = tr.recording
    t = rec.times
    b0, _, _, b3 = tr.boundaries
    height = start + integrate(integrate(rec.z, fs), fs)
    rng = np.random.default_rng(seed)
    moving = ((t >= b0) & (t <= b3)).astype(float)
    uy = level * rng.standard_normal(t.size) * moving
    ux = level * rng.standard_normal(t.size) * moving
    for h in impulses:
        k = int(np.argmin(np.abs(height - h) + 1e3 * (moving == 0)))
        uy[k] += impulse_gain * level
    for tk in impulse_times:
        uy[int(round(tk * fs))] += impulse_gain * level
    y = modal_response(uy, fs, list(y_modes)) + noise * rng.standard_normal(t.size)
    x = modal_response(ux, fs, list(x_modes)) + noise * rng.standard_normal(t.size)
    z = rec.z + noise * rng.standard_normal(t.size)
    return Recording(t, x, y, z, source=f'modal_{"up" if direction > 0 else "down"}', sample_rate=fs), height


def run_of(rec: Recording):
    runs = analyse(rec, AnalysisOptions(keep_traces=True))
    assert len(runs) == 1
    return runs[0]


# Modes


@pytest.mark.slow
@pytest.mark.parametrize('seed', [0, 1, 2])
def test_modes_of_a_synthetic_ride(seed: int) -> None:
    """Known modes within 3 % in frequency and 35 % in damping; the stated uncertainty covers the error.

    Tolerance of the damping: a 60 s record of a 2.5 Hz mode with zeta 0.05 gives a relative standard
    deviation of about sqrt(1 / (2 pi f zeta T)) ~ 15 %; 35 % is a bit above 2 sigma."""
    rec, _ = modal_ride(seed=seed)
    d = diagnose_run(run_of(rec))
    got = {(m.axis, round(m.f_hz)): m for m in d.modes}
    for axis, f, zeta in (('y', 2.5, 0.05), ('y', 6.0, 0.08), ('x', 3.5, 0.04)):
        near = [m for m in d.modes if m.axis == axis and abs(m.f_hz - f) < 0.2 * f]
        assert len(near) == 1, (axis, f, got, d.warnings)
        m = near[0]
        assert m.f_hz == pytest.approx(f, rel=0.03)
        assert m.zeta == pytest.approx(zeta, rel=0.35)
        assert abs(m.f_hz - f) <= 4 * m.f_std_hz + 1e-3, (m, f)
        assert m.f_std_hz < 0.03 * f
        assert 'jackknife' in m.uncertainty_method
    assert not [m for m in d.modes if all(abs(m.f_hz - f) > 0.2 * f for f in (2.5, 3.5, 6.0))]


@pytest.mark.slow
def test_no_modes_from_noise_or_short_rides() -> None:
    """Noise alone gives no mode, a short constant-speed region no mode, each with a warning."""
    rec, _ = modal_ride(cruise=30.0, x_modes=(), seed=4)
    rec = Recording(
        rec.times,
        0.0005 * 9.80665 * np.random.default_rng(9).standard_normal(len(rec)),
        rec.y,
        rec.z,
        source='noise x',
        sample_rate=rec.sample_rate,
    )
    d = diagnose_run(run_of(rec))
    assert not [m for m in d.modes if m.axis == 'x']
    assert any(w.startswith('modes x:') for w in d.warnings)
    short, _ = modal_ride(cruise=3.0, seed=5)
    d = diagnose_run(run_of(short))
    assert d.modes == []
    assert any('modes y:' in w and 'less than' in w for w in d.warnings)


# Spectrum


def test_spectrum_peak_of_a_tone() -> None:
    """A 7 Hz, 20 mg tone on y: the strongest y peak is 7 Hz (one bin) with 20 mg (+- 3 %)."""
    rec, _ = modal_ride(cruise=20.0, seed=6, level=0.002)
    y = rec.y + 20 * MG * np.sin(2 * math.pi * 7.0 * rec.times)
    d = diagnose_run(run_of(Recording(rec.times, rec.x, y, rec.z, sample_rate=rec.sample_rate)), NO_MODES)
    top = d.spectrum['y'].peaks[0]
    assert top.f_hz == pytest.approx(7.0, abs=d.spectrum_resolution_hz)
    assert top.amplitude / MG == pytest.approx(20.0, rel=0.03)
    assert len(d.spectrum['y'].peaks) == 5
    assert d.spectrum['y'].band == (pytest.approx(0.3), 80.0)


def test_spectrum_band_capped_by_nyquist_and_low_rate_honest() -> None:
    """At 25 Hz (a phone): band to 12.5 Hz with a warning; no jolts (high-pass near Nyquist), said so."""
    rec, _ = modal_ride(fs=25.0, cruise=20.0, seed=7)
    run = analyse(rec, AnalysisOptions(keep_traces=True))[0]
    d = diagnose_run(run, NO_MODES)
    assert d.spectrum['z'].band[1] == pytest.approx(12.5)
    assert all(p.f_hz < 12.5 for p in d.spectrum['y'].peaks)
    text = ' '.join(d.warnings)
    assert 'capped at the Nyquist frequency 12.5 Hz' in text
    assert d.jolts == []
    assert 'jolts: sample rate 25 Hz too low' in text


def test_no_spectrum_without_constant_speed() -> None:
    rec, _ = modal_ride(cruise=0.5, v=1.0, seed=8)
    d = diagnose_run(run_of(rec))
    assert d.spectrum == {}
    assert any(w.startswith('spectrum: constant-speed region') for w in d.warnings)


# Events, jolts and heights


def test_events_jolts_and_heights_of_impulses() -> None:
    """Impulses at known heights: a jolt within 0.1 m of each; the largest event is the run's max pk-pk.

    The impulses are 400 times the force's standard deviation per sample: their weighted response
    stands out from the random vibration (an impulse 40 times it, about 2 standard deviations of the
    weighted signal, is a jolt but no event; see test_rail_events_are_rail_features_not_noise)."""
    heights = (30.0, 61.3, 100.7)
    rec, true_h = modal_ride(impulses=heights, seed=10, cruise=60.0, impulse_gain=400.0)
    run = run_of(rec)
    d = diagnose_run(run, NO_MODES)
    ys = [j for j in d.jolts if j.axis == 'y']
    for h in heights:
        assert min(abs(j.height_m - h) for j in ys) < 0.1, (h, [j.height_m for j in ys])
    assert len(ys) == len(heights)
    assert not [j for j in d.jolts if j.axis == 'x']
    ev = [e for e in d.events if e.axis == 'y']
    assert ev
    biggest = max(ev, key=lambda e: e.pkpk)
    pp = run.vibration['y'].pp
    assert biggest.pkpk == pytest.approx(pp.max_pkpk, rel=1e-12)
    assert biggest.t_s == pytest.approx(run.boundaries.times[0] + pp.max_time, abs=1.5 / rec.sample_rate)
    assert all(e.pkpk >= 0.5 * pp.max_pkpk for e in ev)
    # every event's height is the car's position at its time
    for e in ev:
        k = int(round(e.t_s * rec.sample_rate))
        assert e.height_m == pytest.approx(true_h[k], abs=0.05)
    assert 0 < d.travel_m == pytest.approx(true_h[-1], abs=0.05)


def test_event_threshold_options() -> None:
    rec, _ = modal_ride(impulses=(40.0,), cruise=30.0, seed=11, impulse_gain=400.0)
    run = run_of(rec)
    low = diagnose_run(run, DiagnosisOptions(event_threshold=0.2, modes=False))
    high = diagnose_run(run, DiagnosisOptions(event_threshold=0.9, modes=False))
    assert len(low.events) > len(high.events) >= 1
    fraction, absolute = parse_threshold('5mg')
    level = diagnose_run(
        run, DiagnosisOptions(event_threshold=fraction, event_threshold_abs=absolute, modes=False)
    )
    assert level.event_thresholds['y'] == pytest.approx(5 * MG)
    assert all(e.pkpk >= 5 * MG for e in level.events)
    assert parse_threshold('50%') == (0.5, None)
    for bad in ('half', '0', '1.5'):
        with pytest.raises(ConfigError):
            DiagnosisOptions(event_threshold=parse_threshold(bad)[0])


@pytest.mark.slow
def test_rail_and_car_drive_from_up_and_down() -> None:
    """Impulses at the same heights up and down are rail; an impulse in one run only is car/drive."""
    rail_h = (25.0, 52.5, 90.0)
    up, _ = modal_ride(impulses=rail_h, impulse_times=(25.0,), seed=12, cruise=50.0)
    top = diagnose_run(run_of(up)).travel_m
    down, _ = modal_ride(direction=-1, start=top, impulses=rail_h, seed=13, cruise=50.0)
    runs = [diagnose_run(run_of(up)), diagnose_run(run_of(down))]
    lift = diagnose_lift(runs)
    jolts = [e for e in lift.rail_events if e.kind == 'jolt' and e.axis == 'y']
    assert len(jolts) == 3
    for e, h in zip(sorted(jolts, key=lambda e: e.height_m), rail_h):
        assert e.height_m == pytest.approx(h, abs=0.5)
        assert (e.n_up, e.n_down) == (1, 1)
    drive = [j for j in runs[0].jolts if j.axis == 'y' and abs(j.t_s - 25.0) < 0.01]
    assert len(drive) == 1 and drive[0].cause == 'car/drive'
    assert all(j.cause == 'rail' for r in runs for j in r.jolts if j.axis == 'y' and j is not drive[0])
    doc = lift_diagnostics_to_dict(lift)
    json.dumps(doc)
    assert doc['start_heights_m'] == [0.0, pytest.approx(top, abs=1e-3)]
    assert any('aligned assuming' in w for w in lift.warnings)
    # pooled modes of the lift, both directions
    assert [m for m in lift.modes if m.axis == 'y' and abs(m.f_hz - 2.5) < 0.075]


def test_one_direction_leaves_causes_unknown() -> None:
    up, _ = modal_ride(impulses=(30.0,), cruise=20.0, seed=14)
    d = diagnose_run(run_of(up), NO_MODES)
    lift = diagnose_lift([d])
    assert lift.rail_events == []
    assert all(j.cause == 'unknown' for j in d.jolts)
    assert any('both directions' in w for w in lift.warnings)
    with pytest.raises(ConfigError):
        diagnose_lift([d], DiagnosisOptions(start_heights=(0.0, 1.0)))


def test_heights_flagged_when_the_run_does_not_end_at_rest() -> None:
    rec, _ = modal_ride(cruise=20.0, seed=15)
    cut = rec.slice(0, int(len(rec) - 3.5 * rec.sample_rate))
    d = diagnose_run(run_of(cut), NO_MODES)
    assert not d.heights_reliable
    assert any(w.startswith('heights: the run does not end at rest') for w in d.warnings)


def test_needs_traces() -> None:
    rec, _ = modal_ride(cruise=5.0, seed=16)
    with pytest.raises(ValueError, match='keep_traces'):
        diagnose_run(analyse(rec)[0])


# Simulated measured rides (hsehv_sim: guide rail with PSD and joint steps, sensor noise)


@pytest.mark.slow
def test_simulated_rides_joints_and_first_mode() -> None:
    """Joints at known heights found within 0.5 m; the first mode of the car within 3 %."""
    sim_car = pytest.importorskip('hsehv_sim.car')
    from hsehv_sim.frequencies import coupled_frequencies
    from hsehv_sim.motion import JerkLimitedTrip
    from hsehv_sim.rail import GuideRailProfile
    from hsehv_sim.ride import simulate_ride

    car = sim_car.KLK2
    travel = 300.0
    rail = GuideRailProfile(offset_sections=(60.0, 150.0, 235.0), seed=3)
    rides = [
        simulate_ride(
            car,
            rail=rail,
            motion=JerkLimitedTrip(travel=travel, speed=7.0, direction=d, start_height=h, dwell=3.0),
            seed=s,
        )
        for d, h, s in ((1, 0.0, 1), (-1, travel, 2))
    ]
    opts = DiagnosisOptions(shoes=(car.l1, car.l2))
    diags = [diagnose_run(run_of(ride_recording(r, f'sim {i}')), opts) for i, r in enumerate(rides)]
    lift = diagnose_lift(diags, opts)
    assert diags[0].travel_m == pytest.approx(travel, abs=0.1)
    assert lift.start_heights[1] == pytest.approx(travel, abs=0.1)
    big = rides[0].joint_crossings(min_step=0.5e-3)
    assert len(big) == 12  # three offset sections: two joints each, two shoes each
    rail_jolts = [e for e in lift.rail_events if e.kind == 'jolt' and e.axis == 'y']
    for c in big:
        assert min(abs(e.height_m - c['centre_height_m']) for e in rail_jolts) < 0.5, c
    joint_heights = sorted({c['joint_height_m'] for c in big})
    assert len(joint_heights) == 6
    for h in joint_heights:
        assert min(abs(j.height_m - h) for j in lift.joints) < 0.5, (h, [j.height_m for j in lift.joints])
    f1, _ = coupled_frequencies(car.k, car.l1, car.l2, m=car.m, J=car.J)
    first = min((m for m in lift.modes if m.axis == 'y'), key=lambda m: m.f_hz)
    assert first.f_hz == pytest.approx(float(f1), rel=0.03)
    assert first.shoe_distance_m == pytest.approx(car.L, rel=0.05)
    assert not [m for m in lift.modes if m.axis == 'x']  # x is sensor noise only


# The real OTIS rides, through the command line


def cli(*args: str, timeout: float = 900) -> subprocess.CompletedProcess[str]:
    return run_module('hsehv_analysis', *args, timeout=timeout)


@pytest.fixture
def otis() -> list[Path]:
    files = [OTIS / 'otis_up_1022.txt', OTIS / 'otis_down_1022.txt']
    if not all(f.is_file() for f in files):
        pytest.skip(f'OTIS recordings absent: {OTIS}')
    return files


@pytest.mark.slow
def test_otis_up_and_down(otis: list[Path], tmp_path: Path) -> None:
    out = cli(*map(str, otis), '--diagnose', '--json', '--plot', str(tmp_path))
    assert out.returncode == 0, out.stderr
    assert 'Traceback' not in out.stderr
    doc = json.loads(out.stdout)
    runs = doc['runs']
    assert [r['diagnostics']['direction'] for r in runs] == ['up', 'down']
    for r in runs:
        dg = r['diagnostics']
        travel = dg['travel_m']
        assert abs(travel) == pytest.approx(r['motion']['distance_m'], abs=0.5)
        assert dg['events'], 'events listed'
        for e in dg['events'] + dg['jolts']:
            assert min(0.0, travel) - 0.5 <= e['height_m'] <= max(0.0, travel) + 0.5
            assert e['cause'] in ('rail', 'car/drive', 'unknown')
        for axis in 'xyz':
            peaks = dg['spectrum'][axis]['peaks']
            assert len(peaks) == 5
            assert all(0.3 <= p['f_hz'] <= 80.0 and p['amplitude_mg'] > 0 for p in peaks)
        for m in dg['modes']:
            assert m['axis'] in 'xy' and m['f_uncertainty_hz'] > 0 and 0 < m['zeta'] < 0.5
    # the up export ends 0.16 s after the stop: heights flagged, not trusted silently
    assert any('does not end at rest' in w for w in runs[0]['diagnostics']['warnings'])
    lift = doc['diagnostics']
    assert lift['start_heights_m'][1] == pytest.approx(runs[0]['diagnostics']['travel_m'], abs=1e-3)
    assert {m['kind'] for m in lift['matching']} <= {'event', 'jolt'}
    pngs = sorted(p.name for p in tmp_path.glob('*.png'))
    assert 'lift_height.png' in pngs
    assert 'otis_up_1022_000_diagnosis.png' in pngs and 'otis_down_1022_000_diagnosis.png' in pngs
    # the JSON lists each file's figures, its diagnosis figures with them (were left out)
    listed = {Path(p).name for f in doc['files'] for p in f['plots']}
    assert {'otis_up_1022_000_diagnosis.png', 'otis_down_1022_000_diagnosis.pdf'} <= listed, listed
    text = cli(*map(str, otis), '--diagnose')
    assert text.returncode == 0, text.stderr
    assert '== diagnosis across 2 runs' in text.stdout


@pytest.mark.slow
def test_cli_bad_diagnosis_options(tmp_path: Path) -> None:
    rec, _ = modal_ride(cruise=5.0, seed=17, fs=256.0)
    path = tmp_path / 'ride.txt'
    write_evimp1(path, rec)
    for args in (
        ('--event-threshold', 'lots'),
        ('--event-threshold', '2'),
        ('--start-heights', '0,1'),
        ('--shoes', '3'),
        ('--start-heights', 'a'),
    ):
        out = cli(str(path), '--diagnose', *args)
        assert out.returncode == 2, (args, out.stderr)
        assert out.stderr.startswith('error: ') and out.stderr.count('\n') == 1, out.stderr
    ok = cli(str(path), '--diagnose', '--json', '--event-threshold', '3mg')
    assert ok.returncode == 0, ok.stderr
    dg = json.loads(ok.stdout)['runs'][0]['diagnostics']
    assert dg['event_thresholds_mg']['y'] == pytest.approx(3.0)
    assert run_diagnostics_to_dict  # the JSON shape is the library's


@pytest.mark.slow
def test_phone_at_26_hz_is_honest() -> None:
    """A real phyphox ride (26.5 Hz, z only): no jolts and no x, y results, each said; no traceback."""
    path = OTIS.parent / 'phyphox_bht_berlin' / 'derived_phyphox_series0_xyz.csv'
    if not path.is_file():
        pytest.skip(f'phyphox recording absent: {path}')
    out = cli(str(path), '--diagnose', '--json')
    assert out.returncode == 0, out.stderr
    dg = json.loads(out.stdout)['runs'][0]['diagnostics']
    assert dg['jolts'] == []
    assert any(w.startswith('jolts: sample rate 26.5') for w in dg['warnings']), dg['warnings']
    axes = set(dg['spectrum']) - {'window_s', 'resolution_hz', 'method'}
    assert axes <= {'z'}  # x and y are 0 in every sample: absent, never a spectrum of zeros
    if axes:
        assert dg['spectrum']['z']['band_hz'][1] == pytest.approx(26.5 / 2, rel=0.01)
    else:  # the run the stillness-aware rest level finds has too short a constant-speed region
        assert any(w.startswith('spectrum: ') for w in dg['warnings']), dg['warnings']
    assert all(e['axis'] == 'z' for e in dg['events'])
    assert dg['modes'] == []


@pytest.mark.slow
@pytest.mark.parametrize('seed', [4, 5, 6])
def test_rail_events_are_rail_features_not_noise(seed: int) -> None:
    """Three rides (up, down, up) over a rail with three sections off line: at least half of the rail
    events lie at a crossing of a large joint step, none on x (sensor noise only), every joint found,
    events ranked by severity with their signal-to-noise ratio and the runs that agree."""
    sim_car = pytest.importorskip('hsehv_sim.car')
    from hsehv_sim.motion import JerkLimitedTrip
    from hsehv_sim.rail import GuideRailProfile
    from hsehv_sim.ride import simulate_ride

    car = sim_car.KLK2
    travel = 300.0
    rail = GuideRailProfile(offset_sections=(60.0, 150.0, 235.0), seed=seed)
    legs = ((1, 0.0), (-1, travel), (1, 0.0))
    rides = [
        simulate_ride(
            car,
            rail=rail,
            motion=JerkLimitedTrip(travel=travel, speed=7.0, direction=d, start_height=h, dwell=3.0),
            seed=10 * seed + i,
        )
        for i, (d, h) in enumerate(legs)
    ]
    opts = DiagnosisOptions(shoes=(car.l1, car.l2), modes=False, start_heights=tuple(h for _, h in legs))
    diags = [diagnose_run(run_of(ride_recording(r, f'sim {i}')), opts) for i, r in enumerate(rides)]
    lift = diagnose_lift(diags, opts)
    crossings = [c['centre_height_m'] for c in rides[0].joint_crossings(min_step=0.5e-3)]
    rail_events = lift.rail_events
    assert rail_events
    at_joint = [e for e in rail_events if min(abs(e.height_m - h) for h in crossings) < 0.5]
    where = [(e.kind, e.axis, round(e.height_m, 2)) for e in rail_events]
    assert len(at_joint) >= 0.5 * len(rail_events), where
    assert not [e for e in rail_events if e.axis == 'x']
    assert not [e for d in diags for e in d.events if e.axis == 'x']
    for d in diags:
        assert d.noise_floors['x'] > 0 and all(e.snr >= d.event_min_snr[e.axis] for e in d.events)
    joints = sorted({c['joint_height_m'] for c in rides[0].joint_crossings(min_step=0.5e-3)})
    for h in joints:
        assert min(abs(j.height_m - h) for j in lift.joints) < 0.5, (h, [j.height_m for j in lift.joints])
    # ranked by severity, each with its confidence
    for kind in ('event', 'jolt'):
        peaks = [e.peak for e in rail_events if e.kind == kind]
        assert peaks == sorted(peaks, reverse=True)
    for e in rail_events:
        assert e.snr > 0 and 2 <= e.n_runs <= e.n_runs_passing <= 3


@pytest.mark.slow
def test_white_noise_gives_no_mode_across_seeds() -> None:
    """Sensor noise alone, seed after seed, gives no mode (was: 7 of 60 records of 36 s at 256 Hz gave
    one, e.g. 11.79 Hz zeta 0.009 at seed 5; a simulated ride's x, noise only, gave 3.12 Hz)."""
    from hsehv_analysis.diagnosis.modal import estimate_modes

    fs = 256.0
    for seed in (5, 16, 18, 22, 26, 35, 52):  # the seeds that gave a mode
        x = 0.0005 * 9.80665 * np.random.default_rng(seed).standard_normal(int(36 * fs))
        modes, notes = estimate_modes([(x, 1)], fs, axis='x', speed=7.0)
        assert modes == [], (seed, modes)
        assert any(n.startswith('modes x:') for n in notes), (seed, notes)


def test_the_figure_says_what_an_event_needs(monkeypatch, tmp_path) -> None:
    """The height panels' titles give the pk-pk an event needs: the threshold or, when larger, the
    noise floor times the signal-to-noise ratio required (was: the threshold alone, so a real ride's
    z panel said ">= 10.2 mg" beside 15-20 mg peaks that were no events, the floor's 33 mg ruling)."""
    import re

    from hsehv_analysis.diagnosis import diagplot
    from hsehv_core.units import MG

    rec, _ = modal_ride(impulses=(40.0,), cruise=30.0, seed=11, impulse_gain=400.0)
    d = diagnose_run(run_of(rec), NO_MODES)
    figs = []
    monkeypatch.setattr(diagplot, '_save', lambda fig, directory, name: figs.append(fig) or [])
    diagplot.plot_run_diagnostics(d, tmp_path)
    titles = [a.get_title() for a in figs[0].axes if 'events (red)' in a.get_title()]
    assert len(titles) == 3
    for axis, title in zip(('x', 'y', 'z'), titles, strict=True):
        said = float(re.search(r'pk-pk >= ([0-9.]+) mg', title).group(1))
        need = max(d.event_thresholds[axis], d.noise_floors[axis] * d.event_min_snr[axis]) / MG
        assert said == pytest.approx(need, abs=0.051), (axis, title)
        assert all(e.pkpk / MG >= said - 0.051 for e in d.events if e.axis == axis)
    assert any(d.noise_floors[a] * d.event_min_snr[a] > d.event_thresholds[a] for a in 'xyz')
