"""Identification of the car (k, c) and the rail from a ride, on rides simulated with a known design
and a known rail (random FRA irregularity + joint steps + one section off line), measured as an
instrument would (256 Hz, FIR anti-alias, 0.5 mg sensor noise). Acceptance: k within 5 %, c within
25 %, first mode within 3 %."""

from pathlib import Path

import numpy as np
import pytest

from hsehv_analysis.recordings.simride import ride_recording, write_ride
from hsehv_opt.identify import (
    IdentificationError,
    IdentifyOptions,
    identify,
    output_only_modes,
    stiffness_from_modes,
)
from hsehv_sim.car import KLK2, CarParameters
from hsehv_sim.frequencies import coupled_frequencies, damped_modes
from hsehv_sim.motion import JerkLimitedTrip
from hsehv_sim.rail import GuideRailProfile, fra_alignment_psd
from hsehv_sim.ride import simulate_ride

GEOM = {'m': 1535.0, 'J': 8090.0, 'l1': 2.8, 'l2': 3.7}
SCALE = 0.1


def _rail(seed):
    return GuideRailProfile(roughness_scale=SCALE, joint_rms=0.1e-3, offset_sections=(100.0,), seed=seed)


def _ride(car, seed, travel=500.0, direction=1, noise=0.5e-3 * 9.80665):
    start = 3.7 if direction > 0 else travel + 3.7
    motion = JerkLimitedTrip(travel=travel, speed=7.0, direction=direction, start_height=start)
    return simulate_ride(car, rail=_rail(seed), motion=motion, noise_rms=noise, seed=seed)


def _check(ident, car):
    f1 = damped_modes(car)[0].damped_hz
    assert ident.k == pytest.approx(car.k, rel=0.05)
    assert ident.c == pytest.approx(car.c, rel=0.25)
    assert ident.modes[0]['f_hz'] == pytest.approx(f1, rel=0.03)
    assert ident.trusted, ident.warnings
    assert ident.fit > 0.9
    # the rail seen by the shoes: within a factor 2 of the true random part where it dominates
    band = (ident.rail_wavenumber > 0.15) & (ident.rail_wavenumber < 1.0)
    ratio = ident.rail_psd[band] / fra_alignment_psd(ident.rail_wavenumber[band], SCALE)
    assert 0.5 < np.median(ratio) < 2.0


@pytest.mark.slow
def test_klk2_from_a_bag(tmp_path):
    ride = _ride(KLK2, seed=3)
    path = write_ride(ride, tmp_path / 'before')
    ident = identify(path, topic='/car/imu', **GEOM)
    _check(ident, KLK2)
    assert ident.runs[0].speed == pytest.approx(7.0, rel=0.01)
    assert ident.k_std / ident.k < 0.05
    d = ident.as_dict()
    assert d['k_n_m'] == ident.k and len(d['rail']['wavenumber_cycles_per_m']) == ident.rail_psd.size


@pytest.mark.slow
def test_stiffer_car_moving_down_from_csv(tmp_path):
    car = CarParameters(k=2.0e5, c=2000.0, **GEOM)
    path = write_ride(_ride(car, seed=5, direction=-1), tmp_path / 'down.csv')
    ident = identify(path, **GEOM)
    _check(ident, car)
    assert ident.runs[0].speed < 0


@pytest.mark.slow
def test_sensor_above_the_mass_centre():
    ride_car = CarParameters(k=1.5e5, c=1500.0, **GEOM)
    motion = JerkLimitedTrip(travel=500.0, speed=7.0, start_height=3.7)
    ride = simulate_ride(ride_car, rail=_rail(7), motion=motion, point=-1.2, seed=7)
    ident = identify(ride_recording(ride), options=IdentifyOptions(point=-1.2), **GEOM)
    _check(ident, ride_car)


def test_stiffness_from_exact_modes_inverts_the_coupled_eigenproblem():
    car = CarParameters(k=2.3e5, c=3100.0, **GEOM)
    f = coupled_frequencies(car.k, car.l1, car.l2, m=car.m, J=car.J)
    zeta = [m.damping_ratio for m in damped_modes(car)]
    got = stiffness_from_modes(
        [{'f_hz': float(f[0]), 'zeta': zeta[0]}, {'f_hz': float(f[1]), 'zeta': zeta[1]}], car
    )
    assert got['k_n_m'] == pytest.approx(car.k, rel=1e-9)
    assert got['c_n_s_m'] == pytest.approx(car.c, rel=1e-9)
    # eq 17 inverted would give another k: the coupling matters
    f_eq17 = np.sqrt(4 * car.k / car.m) / (2 * np.pi)
    assert abs(f_eq17 - f[0]) / f[0] > 0.01


@pytest.mark.slow
def test_output_only_peaks_are_near_the_modes_but_biased():
    ride = _ride(KLK2, seed=3)
    ident = identify(ride_recording(ride), **GEOM)
    peaks = output_only_modes(ident.runs[0], ident.noise_psd)
    assert peaks and all(0.5 < p['f_hz'] < 6.0 for p in peaks)


@pytest.mark.slow
def test_a_noisy_short_ride_is_not_trusted():
    ride = _ride(KLK2, seed=2, travel=150.0, noise=5e-3 * 9.80665)
    ident = identify(ride_recording(ride), **GEOM)
    assert not ident.trusted
    assert ident.warnings


def test_no_constant_speed_region_is_an_error():
    ride = _ride(KLK2, seed=2, travel=60.0)
    with pytest.raises(IdentificationError, match='constant-speed'):
        identify(ride_recording(ride), **GEOM)


def test_bad_car_is_refused():
    with pytest.raises(ValueError, match='J'):
        identify(ride_recording(_ride(KLK2, seed=1, travel=60.0)), m=1535.0, J=-1.0, l1=2.8, l2=3.7)


# --- command line ------------------------------------------------------------------------------


@pytest.mark.slow
def test_cli_identify_json(tmp_path, capsys):
    import json

    from hsehv_opt.cli import main

    path = write_ride(_ride(KLK2, seed=4), tmp_path / 'ride.csv')
    assert (
        main(['identify', str(path), '--m', '1535', '--J', '8090', '--l1', '2.8', '--l2', '3.7', '--json'])
        == 0
    )
    out = json.loads(capsys.readouterr().out)
    assert out['trusted'] is True
    # the 1 mm section off line raises the measured peak above the random rail's: said, k unaffected
    assert out['iso_max_pp_measured_m_s2'] > 1.25 * out['iso_max_pp_simulated_m_s2']
    assert any('events the random rail does not hold' in w for w in out['warnings']), out['warnings']
    assert out['k_n_m'] == pytest.approx(KLK2.k, rel=0.05)
    assert out['modes'][0]['f_hz'] == pytest.approx(damped_modes(KLK2)[0].damped_hz, rel=0.03)
    assert out['rail']['model_psd_m2_per_cycle_per_m']


@pytest.mark.parametrize(
    'content, reason',
    [
        (None, 'no such file'),
        ('time,x,y,z\n' + ''.join(f'{i / 256},0,0,0\n' for i in range(2560)), 'no run'),
    ],
)
def test_cli_identify_bad_input_one_line_exit_2(tmp_path, capsys, content, reason):
    from hsehv_opt.cli import main

    path = tmp_path / 'bad.csv'
    if content is not None:
        path.write_text(content)
    assert main(['identify', str(path), '--m', '1535', '--J', '8090', '--l1', '2.8', '--l2', '3.7']) == 2
    err = capsys.readouterr().err.strip()
    assert reason in err.lower() and len(err.splitlines()) == 1 and 'Traceback' not in err


@pytest.mark.slow
def test_cli_untrusted_result_exits_2_with_warnings(tmp_path, capsys):
    from hsehv_opt.cli import main

    path = write_ride(_ride(KLK2, seed=2, travel=150.0, noise=5e-3 * 9.80665), tmp_path / 'noisy.csv')
    assert main(['identify', str(path), '--m', '1535', '--J', '8090', '--l1', '2.8', '--l2', '3.7']) == 2
    captured = capsys.readouterr()
    assert 'trusted        NO' in captured.out
    assert 'not trusted' in captured.err


def test_a_random_rail_alone_gives_no_peak_warning(tmp_path):
    """Without the section off line the measured and simulated peaks agree within ISO_GAP."""
    rail = GuideRailProfile(roughness_scale=SCALE, joint_rms=0.1e-3, offset_sections=(), seed=4)
    motion = JerkLimitedTrip(travel=500.0, speed=7.0, start_height=3.7)
    ride = simulate_ride(KLK2, rail=rail, motion=motion, noise_rms=0.5e-3 * 9.80665, seed=4)
    ident = identify(write_ride(ride, tmp_path / 'ride.csv'), **GEOM)
    assert ident.trusted, ident.warnings
    assert not any('ISO max pk-pk' in w for w in ident.warnings), ident.warnings


@pytest.mark.parametrize(
    ('measured', 'simulated', 'says'),
    [(0.18, 0.118, 'above'), (0.118, 0.112, None), (0.08, 0.118, 'below'), (float('nan'), 0.1, None)],
)
def test_iso_gap_note(measured, simulated, says):
    from hsehv_opt.identify.fit import iso_gap_note

    note = iso_gap_note(measured, simulated)
    assert (note is None) if says is None else (f'% {says} the identified car' in note)
    if says == 'above':  # where to look, with a command this tool does not have as an option
        assert 'python -m hsehv_analysis RECORDING --diagnose locates them' in note


def test_a_50_hz_phone_ride_is_refused_with_the_rate_it_needs(capsys):
    """The real skyscraper ride (Science Journal, 50 Hz): one line that says what rate the fit needs
    (was: "50 Hz is too low for a band up to 15 Hz", which 50 Hz covers)."""
    from hsehv_opt.cli import main

    repo = Path(__file__).resolve().parents[2]
    path = (
        repo / '..' / 'shared/data/realdata/elevator/science_journal_skyscraper/skyscrapper_up.csv'
    ).resolve()
    if not path.is_file():
        pytest.skip(f'{path} not found (the shared recordings beside the clone)')
    assert main(['identify', str(path), '--m', '1535', '--J', '8090', '--l1', '2.8', '--l2', '3.7']) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert 'sample rate 50 Hz is too low: the fit band up to 15 Hz needs at least 60 Hz' in err, err
