"""Car motion: constant speed and jerk-limited trips."""

import numpy as np
import pytest

from hsehv_sim.errors import InvalidParameterError
from hsehv_sim.motion import ConstantSpeed, JerkLimitedTrip, motion_from_config


@pytest.mark.parametrize('travel,speed', [(100.0, 7.0), (20.0, 7.0), (3.0, 7.0), (500.0, 10.0)])
def test_trip_starts_and_stops_at_rest_within_limits(travel, speed):
    trip = JerkLimitedTrip(travel=travel, speed=speed, acceleration=1.0, jerk=1.5, dwell=1.0)
    t = np.linspace(0, trip.duration, 200001)
    h, v, a = trip.state(t)
    assert h[-1] == pytest.approx(travel, rel=1e-9)
    assert v[0] == 0 and abs(v[-1]) < 1e-9 and abs(a[-1]) < 1e-9
    assert np.max(np.abs(v)) <= speed * (1 + 1e-9)
    assert np.max(np.abs(a)) <= 1.0 + 1e-9
    jerk = np.diff(a) / np.diff(t)
    assert np.max(np.abs(jerk)) <= 1.5 * (1 + 1e-6)
    np.testing.assert_allclose(np.gradient(h, t), v, atol=1e-4)


def test_boundaries_bracket_the_constant_speed_region():
    trip = JerkLimitedTrip(travel=100, speed=7, acceleration=1, jerk=1.5)
    b0, b1, b2, b3 = trip.boundaries()
    t = np.linspace(b1 + 1e-6, b2 - 1e-6, 1000)
    assert np.allclose(trip.state(t)[1], 7.0)
    assert trip.state(np.array([b0 - 0.1]))[1][0] == 0.0
    assert b3 == pytest.approx(trip.duration - trip.dwell)


def test_downward_trip_mirrors_upward():
    up = JerkLimitedTrip(travel=50, start_height=100, direction=1)
    down = JerkLimitedTrip(travel=50, start_height=100, direction=-1)
    t = np.linspace(0, up.duration, 1000)
    np.testing.assert_allclose(down.state(t)[0] - 100, -(up.state(t)[0] - 100))


def test_constant_speed():
    h, v, a = ConstantSpeed(speed=7.0, duration=10.0, start_height=3.7).state(np.array([0.0, 1.0]))
    assert list(h) == [3.7, 10.7] and list(v) == [7.0, 7.0] and list(a) == [0.0, 0.0]


@pytest.mark.parametrize(
    'cfg,reason',
    [
        ({'type': 'trip', 'travel': -1}, 'travel'),
        ({'type': 'trip', 'jerk': 0}, 'jerk'),
        ({'type': 'trip', 'direction': 2}, 'direction'),
        ({'type': 'constant', 'speed': 0}, 'speed'),
        ({'type': 'lift'}, 'unknown motion'),
        ({'type': 'trip', 'colour': 3}, 'bad fields'),
    ],
)
def test_bad_motion(cfg, reason):
    with pytest.raises(InvalidParameterError, match=reason):
        motion_from_config(cfg)
