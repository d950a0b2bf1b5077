"""Tuning: a pymoo front of ride quality against actuator force, constraints, refusals."""

from __future__ import annotations

import json

import numpy as np
import pytest

from helpers import run_module
from hsehv_control.errors import ControllerError, TuneCancelled
from hsehv_control.evaluate import evaluate, make_rail
from hsehv_control.tune import tune_controller
from hsehv_sim.car import KLK2


def ride(**kw):
    return {
        'car': KLK2,
        'rail': make_rail('guide_rail', seed=0, travel=25.0),
        'speed': 7.0,
        'travel': 25.0,
        'force_limit': 300.0,
    } | kw


@pytest.mark.slow
def test_tune_skyhook_front():
    res = tune_controller(controller='skyhook', ride=ride(), pop_size=4, generations=2, seed=1)
    assert res.variables == ['gain']
    assert len(res.F) >= 1 and res.evaluations == 8
    assert np.all(np.diff(res.F[:, 0]) >= 0) and np.all(np.diff(res.F[:, 1]) <= 0)  # a front
    assert np.all(res.F[:, 1] <= 0.99 * 300.0)
    assert np.all(res.F[:, 0] < res.passive)
    assert set(res.chosen_design) == {'gain'}


def test_tune_refusals():
    with pytest.raises(ControllerError, match='nothing to tune'):
        tune_controller(controller='none', ride=ride())
    with pytest.raises(ControllerError, match='bounds of gain'):
        tune_controller(controller='skyhook', ride=ride(), variables={'gain': (5.0, 1.0)})
    with pytest.raises(ControllerError, match='objective'):
        tune_controller(controller='skyhook', ride=ride(), objective='rms')
    with pytest.raises(ControllerError, match='force_limit must be > 0'):
        tune_controller(controller='skyhook', ride=ride(force_limit=0.0))


def test_tune_saturating_force_limit_is_infeasible():
    # 0.5 N: every design reaches the limit
    with pytest.raises(ControllerError, match='no feasible design'):
        tune_controller(controller='skyhook', ride=ride(force_limit=0.5), pop_size=2, generations=1)


@pytest.mark.slow
def test_tune_reports_each_generation_and_stops_when_cancelled():
    seen: list = []
    res = tune_controller(
        controller='skyhook',
        ride=ride(),
        pop_size=2,
        generations=2,
        progress=lambda g, n: seen.append((g, n)),
        shoe_bounds={'k': (9.0e4, 1.1e5), 'c': (900.0, 1100.0)},
        tune_shoes=True,
    )
    assert seen == [(1, 2), (2, 4)]
    k = res.X[:, res.variables.index('k')]
    assert np.all((k >= 9.0e4 * (1 - 1e-9)) & (k <= 1.1e5 * (1 + 1e-9)))
    rides: list = []
    with pytest.raises(TuneCancelled, match='after 1 rides'):
        tune_controller(
            controller='skyhook',
            ride=ride(),
            pop_size=4,
            generations=2,
            cancel=lambda: rides.append(1) or len(rides) > 1,
        )


@pytest.mark.slow
def test_tune_command_line_json():
    done = run_module(
        'hsehv_control',
        'tune',
        '--controller',
        'skyhook',
        '--travel',
        '25',
        '--pop-size',
        '3',
        '--generations',
        '1',
        '--json',
    )
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout)
    assert out['controller'] == 'skyhook' and out['front'] and 'gain' in out['chosen']
    bad = run_module('hsehv_control', 'tune', '--controller', 'skyhook', '--var', 'gain=3')
    assert bad.returncode == 2 and 'NAME=LOW:HIGH' in bad.stderr


@pytest.mark.slow
def test_tune_shoes_reports_the_given_cars_passive():
    res = tune_controller(
        controller='skyhook', ride=ride(), tune_shoes=True, pop_size=2, generations=1, seed=2
    )
    assert res.variables == ['gain', 'k', 'c'] and res.notes
    assert res.passive == evaluate(controller='none', **ride()).passive.a95


def test_tuned_shoes_keep_the_plants_mismatch(monkeypatch):
    """With tune_shoes, the controller is designed on the tuned shoes of the car it is given; the plant
    keeps its difference from that car (its k and c the tuned ones times plant/car), so the design
    never rides on the plant's true shoes (was: the plant's k and c set to the design's, the mismatch
    gone and the controller designed on the plant's true k and c)."""
    from dataclasses import replace

    from hsehv_control import tune

    seen = []

    def fake_evaluate(**kw):
        seen.append((kw['car'], kw['plant']))
        raise ControllerError('stop here')

    monkeypatch.setattr(tune, 'evaluate', fake_evaluate)
    plant = replace(KLK2, k=1.2 * KLK2.k, c=0.7 * KLK2.c, m=1.1 * KLK2.m)
    problem = tune.ControllerProblem(
        controller='skyhook',
        bounds={'gain': (100.0, 10000.0), 'k': (5e4, 5e5), 'c': (500.0, 5000.0)},
        ride=ride(plant=plant),
        options=None,
        objective='a95',
        effort='peak',
        shoes=('k', 'c'),
    )
    problem.one(np.log10([1000.0, 2.0e5, 2000.0]))
    car, rode = seen[0]
    assert (car.k, car.c) == pytest.approx((2.0e5, 2000.0))
    assert (rode.k, rode.c) == pytest.approx((2.0e5 * 1.2, 2000.0 * 0.7))
    assert rode.m == plant.m and car.m == KLK2.m
