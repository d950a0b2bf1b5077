"""Trip excitation: shoes at their own heights as the car moves, from the shoe distances alone."""

import numpy as np
import pytest

from hsehv_sim.car import KLK2
from hsehv_sim.errors import InvalidParameterError
from hsehv_sim.excitation import shoe_excitation
from hsehv_sim.motion import JerkLimitedTrip
from hsehv_sim.rail import SineProfile
from hsehv_sim.trip import simulate_trip, trip_excitation

RAIL = SineProfile(amplitude_left=1e-3, amplitude_right=2e-4, wavelength=5.0)
MOTION = JerkLimitedTrip(travel=30.0, speed=5.0, start_height=KLK2.l2)


def test_trip_excitation_needs_only_the_shoe_distances():
    t, height, speed, accel, u, u_dot = trip_excitation(RAIL, MOTION, l1=2.8, l2=3.7, dt=2e-3)
    assert t.size == int(round(MOTION.duration / 2e-3)) + 1
    np.testing.assert_allclose(t[1] - t[0], 2e-3)
    ref_u, ref_ud = shoe_excitation(RAIL, height, speed, 2.8, 3.7)
    np.testing.assert_array_equal(u, ref_u)
    np.testing.assert_array_equal(u_dot, ref_ud)
    # the lower shoes start at height 0 on the sine, the upper ones L above
    assert u[0, 1] == pytest.approx(0.0, abs=1e-15)
    assert u[0, 0] == pytest.approx(1e-3 * np.sin(2 * np.pi * 6.5 / 5.0))


def test_simulate_trip_reads_the_excitation_of_its_car():
    trip = simulate_trip(KLK2, rail=RAIL, motion=MOTION, dt=2e-3)
    *_, u, u_dot = trip_excitation(RAIL, MOTION, l1=KLK2.l1, l2=KLK2.l2, dt=2e-3)
    np.testing.assert_array_equal(trip.displacement, u)
    np.testing.assert_array_equal(trip.velocity, u_dot)


@pytest.mark.parametrize(
    'kwargs,reason',
    [({'l1': 0.0}, 'l1'), ({'l2': -1.0}, 'l2'), ({'dt': 0.0}, 'dt'), ({'l1': float('nan')}, 'l1')],
)
def test_bad_shoe_distances_are_rejected(kwargs, reason):
    with pytest.raises(InvalidParameterError, match=reason):
        trip_excitation(RAIL, MOTION, **({'l1': 2.8, 'l2': 3.7, 'dt': 1e-3} | kwargs))
