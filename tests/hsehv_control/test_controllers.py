"""Controllers: each designs itself from the car it is given; bad input is one ControllerError line."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from hsehv_control.controllers import CONTROLLERS, ControllerError, make_controller
from hsehv_control.railmap import RailMap
from hsehv_sim.active.sensors import SensorReading
from hsehv_sim.car import KLK2

DT = 1.0e-3
FLAT_MAP = RailMap(height=np.array([0.0, 500.0]), deviation=np.zeros((2, 4)))


def reading(ay=0.0, gap=(0.0, 0.0, 0.0, 0.0), height=10.0):
    return SensorReading(dt=DT, car_height=height, car_speed=7.0, ay=ay, atheta=0.0, gap=np.array(gap, float))


@pytest.mark.parametrize('name', CONTROLLERS)
def test_every_controller_answers_within_the_limit(name):
    ctl = make_controller(name, car=KLK2, dt=DT, force_limit=5.0, rail_map=FLAT_MAP)
    assert ctl.name == name
    assert isinstance(ctl.options, dict)
    rng = np.random.default_rng(0)
    for _ in range(300):
        f = ctl.step(reading(ay=rng.normal(0, 0.5), gap=rng.normal(0, 2e-3, 4)))
        assert f.shape == (4,) and np.all(np.isfinite(f)) and np.max(np.abs(f)) <= 5.0
    ctl.reset()


def test_passive_is_zero():
    ctl = make_controller('none', car=KLK2, dt=DT, force_limit=300.0)
    assert np.all(ctl.step(reading(ay=1.0, gap=(1e-3,) * 4)) == 0.0)


def test_designed_from_the_car_it_is_given():
    a = make_controller('lqr', car=KLK2, dt=DT, force_limit=300.0)
    b = make_controller('lqr', car=replace(KLK2, k=2.0e5), dt=DT, force_limit=300.0)
    assert not np.allclose(a.gain, b.gain)
    sa = make_controller('skyhook', car=KLK2, dt=DT, force_limit=300.0)
    sb = make_controller('skyhook', car=replace(KLK2, m=3000.0), dt=DT, force_limit=300.0)
    assert sb.options['gain'] > sa.options['gain']


def test_skyhook_pushes_against_the_velocity():
    ctl = make_controller('skyhook', car=KLK2, dt=DT, force_limit=300.0, options={'gain': 1000.0})
    for _ in range(10):
        f = ctl.step(reading(ay=1.0))  # accelerating towards +y: velocity > 0
    assert np.all(f < 0.0)
    assert ctl.options['gain'] == 1000.0


def test_map_cancels_the_mapped_rail():
    m = RailMap(height=np.array([0.0, 500.0]), deviation=np.full((2, 4), 1e-3))
    ctl = make_controller('map', car=KLK2, dt=DT, force_limit=300.0, rail_map=m)
    assert np.allclose(ctl.step(reading()), -KLK2.k * 1e-3)


@pytest.mark.parametrize(
    ('kwargs', 'match'),
    [
        ({'force_limit': 0.0}, 'force_limit must be > 0'),
        ({'force_limit': -5.0}, 'force_limit must be > 0'),
        ({'force_limit': float('nan')}, 'force_limit must be > 0'),
        ({'options': {'gap_weight': float('nan')}}, 'gap_weight must be finite'),
        ({'options': {'force_weight': -1.0}}, 'force_weight must be finite and >= 0'),
        ({'options': {'bogus': 1.0}}, 'unknown option'),
        ({'options': {'gap_weight': 'x'}}, 'must be a number'),
        ({'options': {'leak_hz': 0.0}}, 'no LQR|no Kalman|unstable'),
        ({'options': {'speed': 0.0}}, 'speed and bandwidth_hz must be > 0'),
        ({'car': 'KLK2'}, 'CarParameters car is needed'),
    ],
)
def test_bad_input_is_one_line(kwargs, match):
    kw = {'car': KLK2, 'dt': DT, 'force_limit': 300.0} | kwargs
    with pytest.raises(ControllerError, match=match) as err:
        make_controller('lqr', **kw)
    assert '\n' not in str(err.value)


def test_bad_names_and_missing_map():
    with pytest.raises(ControllerError, match='unknown controller'):
        make_controller('pid', car=KLK2, dt=DT, force_limit=300.0)
    for name in ('map', 'lqr_map'):
        with pytest.raises(ControllerError, match='needs a rail map'):
            make_controller(name, car=KLK2, dt=DT, force_limit=300.0)
    with pytest.raises(ControllerError, match='gain must be finite'):
        make_controller('skyhook', car=KLK2, dt=DT, force_limit=300.0, options={'gain': float('nan')})


def test_lqr_design_is_stable():
    ctl = make_controller('lqr', car=KLK2, dt=DT, force_limit=300.0)
    assert 0.0 < ctl.spectral_radius < 1.0


@pytest.mark.parametrize('name', CONTROLLERS)
def test_a_bad_sample_does_not_poison_the_controller(name):
    ctl = make_controller(name, car=KLK2, dt=DT, force_limit=300.0, rail_map=FLAT_MAP)
    for _ in range(20):
        ctl.step(reading(ay=0.01, gap=(1e-4,) * 4))
    bad = SensorReading(
        dt=DT,
        car_height=float('nan'),
        car_speed=7.0,
        ay=float('nan'),
        atheta=0.0,
        gap=np.array([np.nan, 0.0, 0.0, 0.0]),
    )
    assert np.all(np.isfinite(ctl.step(bad)))
    f = ctl.step(reading(ay=0.01, gap=(1e-4,) * 4))
    assert np.all(np.isfinite(f)) and np.max(np.abs(f)) <= 300.0


@pytest.mark.parametrize('name', ['lqr', 'lqr_map'])
def test_lqr_step_is_its_kalman_update_regulator_and_prediction(name):
    """The one-product step equals the textbook form: xf = X + K (meas - H X), c = clip(-G xf),
    X' = aa xf + ba c; through the first sample (estimate from the gaps), saturation and a bad sample."""
    ctl = make_controller(name, car=KLK2, dt=DT, force_limit=20.0, rail_map=FLAT_MAP)
    x = np.zeros(ctl.na)
    started = False
    rng = np.random.default_rng(1)
    saturated = 0
    for i in range(2000):
        r = reading(ay=rng.normal(0, 0.05), gap=rng.normal(0, 1e-3, 4), height=5.0 + 0.007 * i)
        if i == 700:
            r.ay = float('nan')
        f = ctl.step(r)
        meas = np.array([r.ay, r.atheta, *r.gap])
        if not np.all(np.isfinite(meas)):
            meas = ctl.h_aug @ x
        elif not started:
            x[4:8] = r.gap
            started = True
        xf = x + ctl.k_aug @ (meas - ctl.h_aug @ x)
        c = np.clip(-(ctl.gain @ xf), -20.0, 20.0)
        x = ctl.aa @ xf + ctl.ba @ c
        np.testing.assert_allclose(f, c, rtol=0, atol=1e-9)
        saturated += int(np.max(np.abs(c)) == 20.0)
    assert saturated > 10


def test_lqr_recovers_from_a_bad_first_sample():
    """A non-finite first reading is predicted over; the estimate starts at the first good one
    (before, its NaN gaps seeded the estimate and every later answer was NaN)."""
    ctl = make_controller('lqr', car=KLK2, dt=DT, force_limit=300.0)
    assert np.all(np.isfinite(ctl.step(reading(ay=float('nan'), gap=(np.nan,) * 4))))
    for _ in range(20):
        f = ctl.step(reading(ay=0.01, gap=(1e-4,) * 4))
    assert np.all(np.isfinite(f)) and np.max(np.abs(f)) > 0.0


@pytest.mark.parametrize('name', ['map', 'lqr_map'])
def test_the_map_looks_ahead_by_the_actuator_it_is_given(name):
    """preview_s = delay + 1/(2 pi bandwidth) of the actuator given, for map as for lqr_map (was: map
    always took the default 2 ms / 20 Hz actuator, whatever --actuator-delay and -bandwidth said)."""
    from hsehv_control.evaluate import evaluate, make_rail

    ev = evaluate(
        car=KLK2,
        controller=name,
        rail=make_rail('guide_rail', seed=0, travel=25.0),
        speed=7.0,
        travel=25.0,
        delay_s=0.01,
        bandwidth_hz=5.0,
    )
    assert ev.options['preview_s'] == pytest.approx(0.01 + 1.0 / (2.0 * np.pi * 5.0))


def test_minus_one_is_automatic_where_the_default_is_and_nowhere_else():
    """The node's parameters document -1 as "automatic" (skyhook gain, map preview); the library takes
    it too (was: "must be finite and >= 0"); other negative values stay refused."""
    sky = make_controller('skyhook', car=KLK2, dt=DT, force_limit=300.0, options={'gain': -1.0})
    assert sky.options['gain'] == pytest.approx(0.7 * np.sqrt(KLK2.k * KLK2.m))
    with pytest.raises(ControllerError, match='gain must be finite and >= 0 \\(or -1: automatic\\)'):
        make_controller('skyhook', car=KLK2, dt=DT, force_limit=300.0, options={'gain': -2.0})
    with pytest.raises(ControllerError, match='force_weight must be finite and >= 0, got -1.0'):
        make_controller('lqr', car=KLK2, dt=DT, force_limit=300.0, options={'force_weight': -1.0})


def test_a_missing_map_names_the_ways_to_give_one():
    for name in ('map', 'lqr_map'):
        with pytest.raises(ControllerError) as err:
            make_controller(name, car=KLK2, dt=DT, force_limit=300.0)
        assert '--map-from-ride' not in str(err.value)
        assert '--rail-map FILE' in str(err.value) and 'rail_map' in str(err.value)
