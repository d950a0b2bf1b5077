"""ISO 18738 objectives (iso_max_pp, iso_a95) of one design: a whole trip by hsehv_sim.trip,
the Wd-weighted horizontal acceleration in the constant-speed region by hsehv_analysis.
"""

from __future__ import annotations

import numpy as np

from hsehv_analysis.iso.analysis import analyse
from hsehv_analysis.recordings.recording import Recording
from hsehv_opt.space import DesignSpace
from hsehv_sim.car import CarParameters
from hsehv_sim.motion import JerkLimitedTrip
from hsehv_sim.rail import SineProfile
from hsehv_sim.trip import simulate_trip


def iso_objective(
    space: DesignSpace, x: np.ndarray, *, load: float, objective: str, dt: float, travel: float = 200.0
) -> float:
    """ISO d1 [m/s^2] of design ``x`` = (k, c, L) at ``load`` [kg]: a jerk-limited trip of
    ``travel`` m at the rated speed over the sine rail, sampled every ``dt`` s, analysed as a
    recording (y = side-to-side = the model's horizontal axis, z = the trip's vertical
    acceleration); d1 is the y axis' maximum peak-to-peak or A95 between boundaries 1 and 2."""
    f = space.fixed
    car = CarParameters(
        m=f.m, J=f.J, k=float(x[0]), c=float(x[1]), l1=float(x[2]) - f.l2, l2=f.l2, load=float(load)
    )
    rail = SineProfile(amplitude_left=f.amplitude, amplitude_right=f.amplitude_right, wavelength=f.wavelength)
    # lower shoes at height 0 at the start, as rail_profile's default start_height = l2
    motion = JerkLimitedTrip(travel=float(travel), speed=f.speed, start_height=f.l2)
    trip = simulate_trip(car, rail=rail, motion=motion, dt=dt)
    t = np.asarray(trip.t, float)
    rec = Recording(
        times=t,
        x=np.zeros_like(t),
        y=np.asarray(trip.floor_acceleration, float),
        z=np.asarray(trip.vertical_acceleration, float),
        sample_rate=1.0 / dt,
        source='hsehv_opt simulated trip',
    )
    runs = analyse(rec)
    pp = runs[0].vibration['y'].pp
    return float(pp.max_pkpk if objective == 'iso_max_pp' else pp.a95)
