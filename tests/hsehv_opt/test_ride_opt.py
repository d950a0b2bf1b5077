"""Optimising the car that was measured: identification -> ride model -> workflow -> verification."""

import json

import numpy as np
import pytest

from hsehv_analysis.iso.analysis import analyse
from hsehv_analysis.recordings.recording import Recording
from hsehv_analysis.recordings.simride import ride_recording, write_ride
from hsehv_opt.config import OptimiserConfig
from hsehv_opt.identify import IdentificationError, identify
from hsehv_opt.ride_opt import RideModel, optimise_from_ride, ride_bounds
from hsehv_sim.car import KLK2, CarParameters
from hsehv_sim.motion import JerkLimitedTrip
from hsehv_sim.rail import GuideRailProfile
from hsehv_sim.ride import simulate_ride
from hsehv_sim.trip import simulate_trip

GEOM = {'m': 1535.0, 'J': 8090.0, 'l1': 2.8, 'l2': 3.7}


@pytest.fixture(scope='module')
def ride_path(tmp_path_factory):
    rail = GuideRailProfile(roughness_scale=0.1, joint_rms=0.1e-3, offset_sections=(100.0,), seed=3)
    ride = simulate_ride(
        KLK2, rail=rail, motion=JerkLimitedTrip(travel=500.0, speed=7.0, start_height=3.7), seed=3
    )
    return write_ride(ride, tmp_path_factory.mktemp('ride') / 'before')


@pytest.fixture(scope='module')
def ident(ride_path):
    return identify(ride_path, **GEOM)


@pytest.mark.slow
def test_ride_model_is_the_iso_analysis_of_each_design_on_each_rail(ident):
    cfg = OptimiserConfig(mass=1535.0, inertia=8090.0, lower_shoe_distance=3.7, speed=ident.speed)
    model = RideModel(ident, cfg.space(), seeds=(5, 6), travel=120.0)
    x = np.array([[1.5e5, 3000.0, 6.5], [3e5, 8000.0, 6.7]])
    got = model.per_rail(x, load=400.0)
    for i, (k, c, L) in enumerate(x):
        car = CarParameters(m=1535.0, J=8090.0, k=k, c=c, l1=L - 3.7, l2=3.7, load=400.0)
        for j, rail in enumerate(model.rails):
            trip = simulate_trip(car, rail=rail, motion=model.motion, dt=model.dt)
            rec = Recording(
                times=trip.t,
                x=0 * trip.t,
                y=trip.floor_acceleration,
                z=trip.vertical_acceleration,
                sample_rate=1 / model.dt,
            )
            assert got[i, j] == pytest.approx(analyse(rec)[0].vibration['y'].pp.max_pkpk, rel=1e-6)
    assert model.evaluations == 2
    # the rails carry the identified joint steps and PSD
    assert model.rails[0].joint_rms == pytest.approx(ident.joint_rms)


@pytest.mark.slow
def test_optimise_the_measured_car(ident):
    res = optimise_from_ride(OptimiserConfig(generations=100, population=60), ident, **GEOM)
    d = res.as_dict(front_limit=10)
    fr = d['from_ride']
    lo, hi = ride_bounds(ident)
    assert fr['bounds'] == {'lower': list(lo), 'upper': list(hi)}
    # the chosen design, verified over the same rails, beats the measured car
    assert fr['chosen_d1'] < 0.8 * fr['measured_d1']
    assert d['chosen']['d1_verified'] == pytest.approx(fr['chosen_d1'], rel=1e-9)
    t = fr['tradeoff']
    # a real trade-off along the front; k and c inside their bounds; a variable on a bound is there
    # because d1 is worse at mid-range (its optimum lies beyond the bound), and says so
    assert t['front_is_tradeoff'], t
    pos = t['chosen_position_in_bounds']
    assert 0.02 < pos['k'] < 0.98 and 0.02 < pos['c'] < 0.98
    assert all(t['bound_sensitivity'][n] > 0.0 for n in t['chosen_on_bounds'] if n in t['bound_sensitivity'])
    assert t['genuine'] == (not t['bound_limited'])
    assert t['front_width']['d1_relative'] > 0.05 and t['front_width']['d2_hz'] > 0.5
    json.dumps(d, default=float)


@pytest.mark.slow
def test_an_untrusted_identification_is_not_optimised():
    rail = GuideRailProfile(roughness_scale=0.1, seed=2)
    ride = simulate_ride(
        KLK2,
        rail=rail,
        motion=JerkLimitedTrip(travel=150.0, speed=7.0, start_height=3.7),
        noise_rms=5e-3 * 9.80665,
        seed=2,
    )
    with pytest.raises(IdentificationError, match='could not be identified'):
        optimise_from_ride(OptimiserConfig(), ride_recording(ride), **GEOM)


def test_cli_from_ride_needs_the_car(ride_path, capsys):
    from hsehv_opt.cli import main

    assert main(['optimise', '--from-ride', str(ride_path), '--m', '1535']) == 2
    err = capsys.readouterr().err.strip()
    assert '--J --l1 --l2' in err and len(err.splitlines()) == 1
