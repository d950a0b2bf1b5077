"""Precise integration: the 2^N exponential, exact sine stepping, linear loads, streaming."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from hsehv_sim.car import KLK2, CarParameters
from hsehv_sim.pim import StreamingIntegrator, transition_matrix
from hsehv_sim.sine import sine_response, sine_system
from hsehv_sim.statespace import CarSystem, state_matrix
from hsehv_sim.steady import steady_peak_to_peak
from hsehv_sim.trip import simulate_sampled


@pytest.mark.parametrize('dt', [1e-4, 1e-3, 1e-2, 0.1])
def test_2n_exponential_matches_expm(dt):
    h = state_matrix(KLK2)
    np.testing.assert_allclose(transition_matrix(h, dt), expm(h * dt), rtol=1e-12, atol=1e-14)


def _reference(car, speed=7.0, amplitude=1e-3, amplitude_right=0.0, wavelength=5.0, duration=10.0, dt=1e-3):
    """solve_ivp of M x'' + C x' + K x = Q(t) with eq 13 excitation, DOP853 at tight tolerance."""
    kappa = 2 * np.pi / wavelength
    w = kappa * speed
    minv = np.linalg.inv(car.mass_matrix())
    K, C, B = car.stiffness_matrix(), car.damping_matrix(), car.input_matrix()

    def u(t):
        up, low = kappa * (speed * t + car.L), kappa * speed * t
        d = np.array(
            [
                amplitude * np.sin(up),
                amplitude * np.sin(low),
                amplitude_right * np.sin(up),
                amplitude_right * np.sin(low),
            ]
        )
        v = w * np.array(
            [
                amplitude * np.cos(up),
                amplitude * np.cos(low),
                amplitude_right * np.cos(up),
                amplitude_right * np.cos(low),
            ]
        )
        return d, v

    def rhs(t, z):
        d, v = u(t)
        q = B @ (car.k * d + car.c * v)
        return np.concatenate([z[2:], minv @ (q - K @ z[:2] - C @ z[2:])])

    t = np.arange(int(round(duration / dt)) + 1) * dt
    sol = solve_ivp(rhs, (0, duration), np.zeros(4), t_eval=t, method='DOP853', rtol=1e-12, atol=1e-15)
    acc = np.array([rhs(ti, zi)[2:] for ti, zi in zip(t, sol.y.T)])
    return sol.y.T, acc


@pytest.mark.slow
@pytest.mark.parametrize(
    'car', [KLK2, CarParameters(m=1535, J=8090, k=3.2e5, c=4200, l1=3.0, l2=3.7, load=800)]
)
def test_sine_stepping_matches_solve_ivp(car):
    ref_state, ref_acc = _reference(car, amplitude_right=0.4e-3)
    resp = sine_response(car, amplitude_right=0.4e-3)
    scale = np.abs(ref_acc[:, 0]).max()
    assert np.abs(resp.acceleration[:, 0] - ref_acc[:, 0]).max() / scale <= 1e-9
    assert np.abs(resp.state[:, 0] - ref_state[:, 0]).max() / np.abs(ref_state[:, 0]).max() <= 1e-9


def test_steady_start_is_the_closed_form_periodic_solution():
    resp = sine_response(KLK2, start='steady', duration=20.0)
    closed = steady_peak_to_peak(KLK2.k, KLK2.c, KLK2.l1, KLK2.l2, m=KLK2.m, J=KLK2.J)
    sampled = resp.point_acceleration.max() - resp.point_acceleration.min()
    assert sampled == pytest.approx(float(closed), rel=1e-6)


def test_rest_start_decays_to_the_steady_state():
    resp = sine_response(KLK2, duration=60.0)
    system, _ = sine_system(
        KLK2.k, KLK2.c, KLK2.l1, KLK2.l2, m=KLK2.m, J=KLK2.J, speed=7.0, amplitude=1e-3, wavelength=5.0
    )
    steady = np.imag(system.acc[0] * np.exp(1j * system.omega * resp.t))
    tail = resp.t > 50
    assert np.abs(resp.point_acceleration[tail] - steady[tail]).max() < 1e-6 * np.abs(steady).max()


def test_linear_load_converges_to_exact_at_second_order():
    errors = []
    for dt in (2e-3, 1e-3, 5e-4):
        exact = sine_response(KLK2, dt=dt, duration=5.0)
        sampled = simulate_sampled(KLK2, exact.excitation, _velocity(exact, KLK2), dt)
        errors.append(np.abs(sampled.acceleration[:, 0] - exact.acceleration[:, 0]).max())
    assert errors[0] / errors[1] == pytest.approx(4.0, rel=0.15)
    assert errors[1] / errors[2] == pytest.approx(4.0, rel=0.15)
    assert errors[1] < 1e-5


def _velocity(resp, car, speed=7.0, wavelength=5.0, amplitude=1e-3):
    kappa = 2 * np.pi / wavelength
    up, low = kappa * (speed * resp.t + car.L), kappa * speed * resp.t
    w = kappa * speed
    return np.stack([amplitude * w * np.cos(up), amplitude * w * np.cos(low), 0 * up, 0 * low], axis=-1)


def test_streaming_in_blocks_equals_one_call():
    system = CarSystem(KLK2)
    rng = np.random.default_rng(1)
    r = system.load(rng.normal(size=(500, 4)) * 1e-3, rng.normal(size=(500, 4)) * 1e-2)
    whole = StreamingIntegrator(system.h, 1e-3).push(r)[0]
    stream = StreamingIntegrator(system.h, 1e-3)
    parts = [stream.push(r[i : i + 13])[0] for i in range(0, 500, 13)]
    np.testing.assert_array_equal(np.concatenate(parts), whole)


def test_streaming_gap_bridges_with_one_long_step():
    system = CarSystem(KLK2)
    t = np.arange(400) * 1e-3
    u = np.stack([np.sin(2 * np.pi * 2 * t)] * 4, axis=-1) * 1e-3
    ud = np.stack([2 * np.pi * 2 * np.cos(2 * np.pi * 2 * t)] * 4, axis=-1) * 1e-3
    r = system.load(u, ud)
    full = StreamingIntegrator(system.h, 1e-3).push(r)[0]
    gap = StreamingIntegrator(system.h, 1e-3)
    gap.push(r[:200])
    after = gap.push(r[203:], skipped=3)[0]
    assert np.abs(after - full[203:]).max() < 1e-3 * np.abs(full).max()
    assert gap.steps == 399


def test_equilibrium_start_keeps_a_parked_car_still():
    # shoes displaced by a constant rail deviation, car at rest: no motion from equilibrium,
    # ringing from y = 0
    u = np.tile([1e-3, -5e-4, 2e-4, 0.0], (15000, 1))
    still = simulate_sampled(KLK2, u, np.zeros_like(u), 1e-3, start='equilibrium')
    assert np.abs(still.acceleration).max() < 1e-12
    assert np.abs(still.state[:, 2:]).max() < 1e-15
    ringing = simulate_sampled(KLK2, u, np.zeros_like(u), 1e-3, start='rest')
    assert np.abs(ringing.acceleration[:, 0]).max() > 1e-2
    np.testing.assert_allclose(ringing.state[-1], still.state[0], atol=1e-9)
