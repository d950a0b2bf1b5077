"""A simulated measured ride (``hsehv_sim.ride.MeasuredRide``, or anything with ``t``, ``x``, ``y``,
``z`` [s, m/s^2] and ``sample_rate`` [Hz]) as a Recording, and written as CSV or a rosbag2 bag.

The conversion lives here, on the analyser's side, so that the simulator does not import the analyser.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from hsehv_analysis.recordings.bagwriter import write_bag
from hsehv_analysis.recordings.csvfile import write_csv
from hsehv_analysis.recordings.recording import Recording


def ride_recording(ride: Any, source: str = 'hsehv_sim simulated ride') -> Recording:
    """The ride as a :class:`Recording` (arrays copied)."""
    return Recording(
        times=ride.t.copy(),
        x=ride.x.copy(),
        y=ride.y.copy(),
        z=ride.z.copy(),
        source=source,
        sample_rate=ride.sample_rate,
    )


def write_ride(ride: Any, path: str | Path, *, topic: str = '/car/imu', storage: str = 'mcap') -> Path:
    """Write the ride: a ``.csv`` path gives CSV (time, x, y, z [m/s^2]), any other a rosbag2 bag
    folder of sensor_msgs/Imu on ``topic``. Returns the path."""
    path = Path(path)
    rec = ride_recording(ride, source=str(path))
    if path.suffix.lower() == '.csv':
        write_csv(path, rec)
    else:
        write_bag(path, rec, topic=topic, storage=storage)
    return path
