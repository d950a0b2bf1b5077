"""ISO 18738 objectives (iso_max_pp, iso_a95) of one design: a whole trip by hsehv_sim.trip,
the Wd-weighted horizontal acceleration in the constant-speed region by hsehv_analysis.

Both packages are imported lazily, so hsehv_opt works without them for the paper objective.
"""

from __future__ import annotations

import numpy as np

from hsehv_opt.errors import DependencyMissingError
from hsehv_opt.space import DesignSpace


def iso_objective(space: DesignSpace, x: np.ndarray, load: float, objective: str,
                  dt: float) -> float:
    """ISO d1 [m/s^2] of design ``x`` = (k, c, L) at ``load`` [kg]."""
    try:
        from hsehv_sim.car import CarParameters
        from hsehv_sim.trip import simulate_trip
    except ImportError as exc:
        raise DependencyMissingError(f"hsehv_sim.trip is needed for {objective}: {exc}") from exc
    try:
        import hsehv_analysis.iso as iso  # type: ignore[import-not-found]
    except ImportError as exc:
        raise DependencyMissingError(
            f"{objective} needs hsehv_analysis (ISO 18738 metrics), not importable: {exc}") from exc
    f = space.fixed
    car = CarParameters(m=f.m, J=f.J, k=float(x[0]), c=float(x[1]), l1=float(x[2]) - f.l2,
                        l2=f.l2, load=float(load)).validate()
    trip = simulate_trip(car, dt=dt)
    metrics = iso.horizontal_metrics(np.asarray(trip.t), np.asarray(trip.floor_acceleration))
    return float(metrics.max_peak_to_peak if objective == "iso_max_pp" else metrics.a95)
