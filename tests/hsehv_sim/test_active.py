"""The plant with active guides: force input of the integrator, actuator, sensors, the stepper."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from hsehv_sim.active.actuator import ActuatorModel
from hsehv_sim.active.plant import ActiveRide, simulate_active
from hsehv_sim.active.sensors import GuideSensorModel
from hsehv_sim.car import KLK2
from hsehv_sim.errors import InvalidParameterError
from hsehv_sim.motion import ConstantSpeed
from hsehv_sim.pim import StreamingIntegrator
from hsehv_sim.rail import GuideRailProfile
from hsehv_sim.statespace import CarSystem
from hsehv_sim.trip import simulate_trip

DT = 1.0e-3


def _loads(n=400, seed=0):
    rng = np.random.default_rng(seed)
    u = np.cumsum(rng.normal(0, 1e-5, (n, 4)), axis=0)
    v = np.gradient(u, DT, axis=0)
    return u, v


def test_held_zero_is_bit_identical_to_passive():
    system = CarSystem(KLK2)
    u, v = _loads()
    r = system.load(u, v)
    a = StreamingIntegrator(system.h, DT, start='equilibrium').push(r)
    b = StreamingIntegrator(system.h, DT, start='equilibrium').push(r, held=np.zeros_like(r))
    assert np.array_equal(a[0], b[0])
    assert np.array_equal(a[1], b[1])


def test_force_enters_eq9():
    """Q += [f1 + f2 + f3 + f4, l2 (f2 + f4) - l1 (f1 + f3)]."""
    system = CarSystem(KLK2)
    f = np.array([10.0, 20.0, 30.0, 40.0])
    r = system.force_load(f)
    q = np.array([f.sum(), KLK2.l2 * (f[1] + f[3]) - KLK2.l1 * (f[0] + f[2])])
    assert np.allclose(r[:2], 0.0)
    assert np.allclose(r[2:], q / np.array([KLK2.m, KLK2.J]))


def test_held_force_matches_solve_ivp():
    system = CarSystem(KLK2)
    n = 300
    rng = np.random.default_rng(1)
    f = rng.normal(0, 100.0, (n, 4))
    held = system.force_load(f)
    integ = StreamingIntegrator(system.h, DT)
    z, _ = integ.push(np.zeros((n, 4)), held=held)  # row i: the force over the step ending at i
    zi = np.zeros(4)
    for i in range(1, n):
        sol = solve_ivp(lambda t, x, q=held[i]: system.h @ x + q, (0, DT), zi, rtol=1e-12, atol=1e-16)
        zi = sol.y[:, -1]
        assert np.allclose(z[i], zi, rtol=1e-8, atol=1e-14)


def test_actuator_delay_lag_saturation():
    act = ActuatorModel(dt=DT, delay_s=0.002, bandwidth_hz=20.0, force_limit=300.0)
    assert act.delay_samples == 2
    out = np.array([act.push(np.full(4, 100.0))[0] for _ in range(50)])
    assert out[0] == 0.0 and out[1] == 0.0  # two samples of delay
    pole = np.exp(-2 * np.pi * 20.0 * DT)
    assert np.allclose(out[2:], 100.0 * (1.0 - pole ** np.arange(1, 49)))
    act.reset()
    big = np.array([act.push(np.array([1e4, -1e4, 0.0, 50.0])) for _ in range(400)])
    assert np.max(np.abs(big)) <= 300.0
    assert np.allclose(big[-1], [300.0, -300.0, 0.0, 50.0])
    with pytest.raises(ValueError, match='non-finite'):
        act.push(np.array([np.nan, 0, 0, 0]))
    for bad in ({'force_limit': 0.0}, {'bandwidth_hz': -1.0}, {'delay_s': float('nan')}):
        with pytest.raises(InvalidParameterError):
            ActuatorModel(dt=DT, **bad)


def test_sensors_read_gap_and_noise():
    s = GuideSensorModel(car=KLK2, dt=DT, ay_noise=0.0, atheta_noise=0.0, gap_noise=0.0)
    z = np.array([1e-3, 2e-4, 0.0, 0.0])
    rd = s.read(state=z, accel=np.array([0.1, 0.2]), rail_u=np.full(4, 5e-4), car_height=10.0, car_speed=7.0)
    shoe = z[0] - np.array([KLK2.l1, -KLK2.l2, KLK2.l1, -KLK2.l2]) * z[1]
    assert np.allclose(rd.gap, 5e-4 - shoe)
    assert (rd.ay, rd.atheta, rd.car_height, rd.car_speed) == (0.1, 0.2, 10.0, 7.0)
    noisy = GuideSensorModel(car=KLK2, dt=DT, seed=3)
    reads = [
        noisy.read(state=np.zeros(4), accel=np.zeros(2), rail_u=np.zeros(4), car_height=0.0, car_speed=0.0)
        for _ in range(20000)
    ]
    assert np.std([r.ay for r in reads]) == pytest.approx(0.3e-3 * 9.80665, rel=0.03)
    assert np.std([r.atheta for r in reads]) == pytest.approx(1e-3, rel=0.03)
    assert np.std([r.gap for r in reads]) == pytest.approx(10e-6, rel=0.03)
    noisy.reset()
    again = noisy.read(
        state=np.zeros(4), accel=np.zeros(2), rail_u=np.zeros(4), car_height=0.0, car_speed=0.0
    )
    assert again.ay == reads[0].ay  # the seed decides the noise


def _ride_setup(duration=3.0):
    rail = GuideRailProfile(roughness_scale=0.1, seed=2, length=80.0)
    return rail, ConstantSpeed(speed=7.0, duration=duration, start_height=KLK2.l2)


def test_passive_active_ride_is_the_passive_trip():
    rail, motion = _ride_setup()
    res = simulate_active(KLK2, rail=rail, motion=motion, controller=None)
    trip = simulate_trip(KLK2, rail=rail, motion=motion, dt=DT)
    scale = np.max(np.abs(trip.response.state), axis=0)
    assert np.all(np.abs(res.state - trip.response.state) <= 1e-9 * scale)
    assert np.allclose(
        res.acceleration, trip.response.acceleration, rtol=0, atol=1e-9 * np.max(np.abs(res.ay))
    )
    assert np.all(res.force == 0.0) and res.missing == 0


def test_missing_and_nonfinite_commands_hold_zero():
    rail, motion = _ride_setup(1.0)
    answers = iter([None, np.array([np.nan, 0, 0, 0]), np.ones(3)] + [np.full(4, 10.0)] * 5000)
    res = simulate_active(KLK2, rail=rail, motion=motion, controller=lambda r: next(answers))
    assert res.missing == 3
    assert np.all(res.command[:3] == 0.0) and np.all(res.command[3:] == 10.0)
    assert np.all(res.force[:5] == 0.0) and res.force[-1, 0] > 9.0


def test_stepper_refuses_mismatched_periods():
    with pytest.raises(InvalidParameterError, match='samples every'):
        ActiveRide(KLK2, dt=DT, actuator=ActuatorModel(dt=2 * DT))


def test_stepper_by_hand_reports_the_applied_force():
    ride = ActiveRide(KLK2, dt=DT, actuator=ActuatorModel(dt=DT, delay_s=0.0))
    zero = np.zeros(4)
    reading = ride.start(u=zero, v=zero, height=0.0, speed=7.0)
    assert np.all(ride.force == 0.0) and reading.car_speed == 7.0
    for _ in range(5):
        reading = ride.advance(np.full(4, 100.0), u=zero, v=zero, height=0.0, speed=7.0)
    res = ride.result()
    assert np.array_equal(ride.force, res.force[-1]) and ride.force[0] > 0.0
    assert reading.ay > 0.0  # pushed towards +y, read with the force that acted
    with pytest.raises(RuntimeError, match='before start'):
        ActiveRide(KLK2, dt=DT).advance(zero, u=zero, v=zero, height=0.0, speed=7.0)
