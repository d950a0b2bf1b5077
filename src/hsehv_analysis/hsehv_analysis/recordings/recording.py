"""Recording container: uniformly or irregularly sampled x, y, z acceleration and sound."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from hsehv_analysis.errors import RecordingError

FloatArray = npt.NDArray[np.float64]


@dataclass
class Recording:
    """Acceleration recording in SI units.

    Attributes:
        times: Sample times in the source clock [s], increasing.
        x: Front-back acceleration [m/s^2].
        y: Side-to-side acceleration [m/s^2].
        z: Vertical acceleration, gravity removed, + up [m/s^2].
        sound: A-weighted sound level [dB(A)] per sample, or None.
        source: Where the data came from (file path, topic).
        sample_rate: Nominal sample rate [Hz]; 0 means derive from times.
        origin: Time of the source's first sample [s]; boundary times are reported from it.
        warnings: Warnings collected while reading.
        absent: Axes ("x", "y", "z") the source does not have; their arrays hold zeros and results
            for them are reported as absent.

    """

    times: FloatArray
    x: FloatArray
    y: FloatArray
    z: FloatArray
    sound: FloatArray | None = None
    source: str = ''
    sample_rate: float = 0.0
    origin: float | None = None
    warnings: list[str] = field(default_factory=list)
    absent: frozenset[str] = frozenset()

    def __post_init__(self) -> None:
        """Validate shapes and fill derived fields."""
        self.times = np.asarray(self.times, dtype=np.float64)
        self.x = np.asarray(self.x, dtype=np.float64)
        self.y = np.asarray(self.y, dtype=np.float64)
        self.z = np.asarray(self.z, dtype=np.float64)
        if self.sound is not None:
            self.sound = np.asarray(self.sound, dtype=np.float64)
        n = self.times.size
        arrays = [self.x, self.y, self.z] + ([self.sound] if self.sound is not None else [])
        if any(a.ndim != 1 or a.size != n for a in arrays) or self.times.ndim != 1:
            msg = 'times, x, y, z (and sound) must be 1-D arrays of equal length'
            raise RecordingError(msg)
        if self.origin is None:
            self.origin = float(self.times[0]) if n else 0.0
        if self.sample_rate <= 0 and n > 1:
            dt = float(np.median(np.diff(self.times)))
            self.sample_rate = 1.0 / dt if dt > 0 else 0.0

    def __len__(self) -> int:
        """Return the number of samples."""
        return int(self.times.size)

    @property
    def duration(self) -> float:
        """Time from first to last sample [s]."""
        return float(self.times[-1] - self.times[0]) if len(self) else 0.0

    def slice(self, start: int, stop: int) -> Recording:
        """Return samples start:stop as a new recording with the same origin."""
        return Recording(
            times=self.times[start:stop],
            x=self.x[start:stop],
            y=self.y[start:stop],
            z=self.z[start:stop],
            sound=None if self.sound is None else self.sound[start:stop],
            source=self.source,
            sample_rate=self.sample_rate,
            origin=self.origin,
            warnings=list(self.warnings),
            absent=self.absent,
        )


def parse_axes(spec: str) -> list[tuple[int, float]]:
    """Parse an axis mapping such as "x,y,z" or "-y,x,z" into (source index, sign) for X, Y, Z."""
    parts = [p.strip() for p in spec.split(',')]
    names = {'x': 0, 'y': 1, 'z': 2}
    out = []
    for p in parts:
        sign = -1.0 if p.startswith('-') else 1.0
        name = p.lstrip('+-')
        if name not in names:
            break
        out.append((names[name], sign))
    if len(out) != 3 or len({i for i, _ in out}) != 3:
        msg = f'axis mapping must name x, y and z once each, like "x,y,z" or "-y,x,z"; got {spec!r}'
        raise RecordingError(msg)
    return out
