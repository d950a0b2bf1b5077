"""Rail map: built from a measured ride (never the simulated rail), files, bad files."""

from __future__ import annotations

import numpy as np
import pytest

from hsehv_control.errors import ControllerError
from hsehv_control.railmap import RailMap, integrate_twice
from hsehv_sim.active.plant import simulate_active
from hsehv_sim.car import KLK2
from hsehv_sim.motion import ConstantSpeed
from hsehv_sim.rail import GuideRailProfile


def test_integrate_twice_recovers_a_motion_from_rest_to_rest():
    dt = 1e-3
    t = np.arange(20000) * dt
    x = 1e-3 * np.sin(2 * np.pi * 2.0 * t) * np.sin(np.pi * t / t[-1]) ** 2
    a = np.gradient(np.gradient(x, dt), dt)
    est = integrate_twice(a, dt, 0.3)
    assert np.max(np.abs(est - x)) < 2e-5


def test_map_from_a_measured_ride_tracks_the_rail():
    rail = GuideRailProfile(roughness_scale=0.1, seed=4, length=120.0)
    ride = simulate_active(
        KLK2, rail=rail, motion=ConstantSpeed(speed=7.0, duration=8.0, start_height=KLK2.l2), controller=None
    )
    m = RailMap.from_ride(
        dt=1e-3,
        height=ride.height,
        ay=ride.measured_ay,
        atheta=ride.measured_atheta,
        gap=ride.measured_gap,
        l1=KLK2.l1,
        l2=KLK2.l2,
    )
    est = np.array([m.at(h) for h in ride.height])
    # the map is the rail relative to the car's slow path: compare the parts above 0.5 Hz
    from scipy import signal

    sos = signal.butter(2, 0.5, 'highpass', fs=1000.0, output='sos')
    err = signal.sosfiltfilt(sos, est - ride.u, axis=0)[1000:-1000]
    ref = signal.sosfiltfilt(sos, ride.u, axis=0)[1000:-1000]
    assert np.sqrt(np.mean(err**2)) < 0.2 * np.sqrt(np.mean(ref**2))


def test_files_round_trip(tmp_path):
    m = RailMap(height=np.array([0.0, 1.0, 2.5]), deviation=np.arange(12.0).reshape(3, 4) * 1e-4)
    for name in ('map.csv', 'map.json'):
        back = RailMap.load(m.save(tmp_path / name))
        assert np.array_equal(back.height, m.height) and np.array_equal(back.deviation, m.deviation)
    assert np.allclose(m.at(0.5), 0.5 * (m.deviation[0] + m.deviation[1]))
    lin = RailMap(
        height=np.array([0.0, 1.0, 2.0]), deviation=np.outer([0.0, 1.0, 2.0], [1e-4, 2e-4, 0.0, -1e-4])
    )
    assert np.allclose(lin.rate(0.7, 3.0), 3.0 * np.array([1e-4, 2e-4, 0.0, -1e-4]))
    assert np.allclose(lin.at(5.0), lin.deviation[-1]) and np.all(lin.rate(5.0, 3.0) == 0.0)


@pytest.mark.parametrize(
    ('text', 'match'),
    [
        ('height_m,u0_m,u1_m,u2_m,u3_m\n0,1,2,3\n', 'line 2: expected 5'),
        ('height_m,u0_m,u1_m,u2_m,u3_m\n0,1,2,3,secret\n', 'line 2: not a number'),
        ('height_m,u0_m,u1_m,u2_m,u3_m\n', 'no data rows'),
        ('0,0,0,0,0\n0,0,0,0,0\n', 'increase strictly'),
    ],
)
def test_bad_files_one_line_without_content(tmp_path, text, match):
    p = tmp_path / 'bad.csv'
    p.write_text(text)
    with pytest.raises(ControllerError, match=match) as err:
        RailMap.load(p)
    assert 'secret' not in str(err.value) and '\n' not in str(err.value)
    with pytest.raises(ControllerError, match='cannot read'):
        RailMap.load(tmp_path / 'missing.csv')
