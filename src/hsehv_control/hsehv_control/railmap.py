"""A rail map: the rail deviation seen by each guide shoe, by car height, from an earlier ride.

The map is what rail-map feedforward uses (the idea of Otis US5544721: store the car's horizontal
motion by height and use it to correct the car). It is built from a *measured* ride, never from the
simulated rail: the gap sensor at a shoe reads the rail deviation minus the shoe's displacement, and
the shoe's displacement is the double integral of the measured accelerations (``y - p theta`` at a
shoe ``p`` above the mass centre), taken offline in the frequency domain with a high-pass (the
integration drifts below it; the car follows the rail there anyway). So a recorded ride gives an
estimate of the rail at each shoe by height: :meth:`RailMap.from_ride`.

Files (:meth:`RailMap.load`, :meth:`RailMap.save`): CSV with the header
``height_m,u0_m,u1_m,u2_m,u3_m`` (car mass-centre height and the deviation at shoes 1-4, SI), or
JSON ``{"height_m": [...], "deviation_m": [[u0, u1, u2, u3], ...]}``.
"""

from __future__ import annotations

import bisect
import csv
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import ControllerError

COLUMNS = ('height_m', 'u0_m', 'u1_m', 'u2_m', 'u3_m')
"""Columns of a rail-map CSV."""
DEFAULT_GRID = 0.02
"""Height spacing of a map built from a ride [m]."""
DEFAULT_HIGHPASS_HZ = 0.3
"""Corner of the high-pass of the double integration of a ride's accelerations [Hz]."""


@dataclass(frozen=True)
class RailMap:
    """Rail deviation at shoes 1-4 [m] against the car's mass-centre height [m] (increasing)."""

    height: np.ndarray
    """Car mass-centre heights [m], (n,), strictly increasing."""
    deviation: np.ndarray
    """Rail deviation seen by shoes 1-4 at those heights [m], (n, 4)."""
    source: str = ''

    def __post_init__(self):
        h = np.asarray(self.height, dtype=float)
        d = np.asarray(self.deviation, dtype=float)
        where = f' ({self.source})' if self.source else ''
        if h.ndim != 1 or h.size < 2 or d.shape != (h.size, 4):
            msg = f'a rail map needs at least 2 heights and 4 deviations per height{where}'
            raise ControllerError(msg)
        if not (np.all(np.isfinite(h)) and np.all(np.isfinite(d))):
            msg = f'a rail map holds non-finite values{where}'
            raise ControllerError(msg)
        if np.any(np.diff(h) <= 0.0):
            msg = f'rail map heights must increase strictly{where}'
            raise ControllerError(msg)
        object.__setattr__(self, 'height', h)
        object.__setattr__(self, 'deviation', d)
        object.__setattr__(self, '_slope', np.gradient(d, h, axis=0))
        object.__setattr__(self, '_heights', h.tolist())  # bisect on a list: a fast per-sample lookup

    def _where(self, height: float) -> tuple[int, float]:
        h = self._heights
        i = min(max(bisect.bisect_left(h, height) - 1, 0), len(h) - 2)
        return i, min(max((height - h[i]) / (h[i + 1] - h[i]), 0.0), 1.0)

    def at(self, height: float) -> np.ndarray:
        """Deviation at shoes 1-4 [m] for the car at ``height`` [m] (linear between map heights, the
        end values beyond them)."""
        i, w = self._where(height)
        return (1.0 - w) * self.deviation[i] + w * self.deviation[i + 1]

    def rate(self, height: float, speed: float) -> np.ndarray:
        """Rate of the deviation at shoes 1-4 [m/s] for the car at ``height`` moving at ``speed``
        (0 beyond the map)."""
        return self.at_rate(height, speed)[1]

    def at_rate(self, height: float, speed: float) -> tuple[np.ndarray, np.ndarray]:
        """(:meth:`at`, :meth:`rate`) with one lookup."""
        i, w = self._where(height)
        d, s = self.deviation, self._slope
        inside = self._heights[0] <= height <= self._heights[-1]
        rate = ((1.0 - w) * s[i] + w * s[i + 1]) * (speed if inside else 0.0)
        return (1.0 - w) * d[i] + w * d[i + 1], rate

    @property
    def covers(self) -> tuple[float, float]:
        """(lowest, highest) car height of the map [m]."""
        return float(self.height[0]), float(self.height[-1])

    # -- from a measured ride ---------------------------------------------------------------------
    @classmethod
    def from_ride(
        cls,
        *,
        dt: float,
        height: np.ndarray,
        ay: np.ndarray,
        atheta: np.ndarray,
        gap: np.ndarray,
        l1: float,
        l2: float,
        grid: float = DEFAULT_GRID,
        highpass_hz: float = DEFAULT_HIGHPASS_HZ,
        source: str = 'measured ride',
    ) -> RailMap:
        """Map from a measured ride: sample period ``dt`` [s], car height (N,) [m], measured
        side-to-side and angular accelerations (N,) [m/s^2, rad/s^2] and gaps at shoes 1-4 (N, 4) [m]
        (e.g. :class:`hsehv_sim.active.plant.ActiveResult`'s ``measured_*``). Shoe displacements are the
        accelerations integrated twice in the frequency domain above ``highpass_hz``; the rail at a
        shoe is gap + shoe displacement, averaged in bins of ``grid`` metres of car height."""
        height = np.asarray(height, dtype=float)
        ay = np.asarray(ay, dtype=float)
        atheta = np.asarray(atheta, dtype=float)
        gap = np.asarray(gap, dtype=float)
        n = height.size
        if n < 16 or ay.shape != (n,) or atheta.shape != (n,) or gap.shape != (n, 4):
            msg = 'a rail map needs a ride of at least 16 samples: height, ay, atheta (N,) and gap (N, 4)'
            raise ControllerError(msg)
        for name, value in (('dt', dt), ('grid', grid), ('highpass_hz', highpass_hz), ('l1', l1), ('l2', l2)):
            if not math.isfinite(value) or value <= 0.0:
                msg = f'{name} must be > 0, got {value!r}'
                raise ControllerError(msg)
        if not all(np.all(np.isfinite(a)) for a in (height, ay, atheta, gap)):
            msg = 'the ride holds non-finite samples'
            raise ControllerError(msg)
        y = integrate_twice(ay, dt, highpass_hz)
        theta = integrate_twice(atheta, dt, highpass_hz)
        p = np.array([l1, -l2, l1, -l2])
        rail = gap + (y[:, None] - theta[:, None] * p)
        lo, hi = float(height.min()), float(height.max())
        if hi - lo < 2.0 * grid:
            msg = f'the ride covers {hi - lo:g} m of height: too little for a map of {grid:g} m bins'
            raise ControllerError(msg)
        edges = np.arange(lo, hi + grid, grid)
        idx = np.clip(np.searchsorted(edges, height, side='right') - 1, 0, edges.size - 2)
        count = np.bincount(idx, minlength=edges.size - 1)
        sums = np.stack(
            [np.bincount(idx, weights=rail[:, j], minlength=edges.size - 1) for j in range(4)], axis=1
        )
        keep = count > 0
        centres = 0.5 * (edges[:-1] + edges[1:])
        return cls(height=centres[keep], deviation=sums[keep] / count[keep, None], source=source)

    # -- files ------------------------------------------------------------------------------------
    def save(self, path: str | Path) -> Path:
        """Write the map: ``.json`` gives JSON, anything else CSV (see the module)."""
        path = Path(path)
        if path.suffix.lower() == '.json':
            path.write_text(
                json.dumps({'height_m': self.height.tolist(), 'deviation_m': self.deviation.tolist()})
            )
        else:
            with path.open('w', newline='') as fh:
                w = csv.writer(fh)
                w.writerow(COLUMNS)
                for h, d in zip(self.height, self.deviation):
                    w.writerow([repr(float(h))] + [repr(float(v)) for v in d])
        return path

    @classmethod
    def load(cls, path: str | Path) -> RailMap:
        """Read a map written by :meth:`save` (CSV or JSON). Errors name the file and the line, never
        its content."""
        path = Path(path)
        try:
            text = path.read_text()
        except OSError as exc:
            msg = f'cannot read rail map {path}: {exc.strerror or exc}'
            raise ControllerError(msg) from exc
        except UnicodeDecodeError:
            msg = f'{path}: not a text file (a rail map is CSV or JSON)'
            raise ControllerError(msg) from None
        if path.suffix.lower() == '.json':
            try:
                data = json.loads(text)
                h = np.asarray(data['height_m'], dtype=float)
                d = np.asarray(data['deviation_m'], dtype=float)
            except (ValueError, KeyError, TypeError):
                msg = f'{path}: not a rail map (JSON with height_m and deviation_m [[u0..u3], ...] expected)'
                raise ControllerError(msg) from None
            return cls(height=h, deviation=d, source=str(path))
        rows = []
        for lineno, row in enumerate(csv.reader(text.splitlines()), start=1):
            if not row or row[0].strip().startswith('#'):
                continue
            if lineno == 1 and row[0].strip() == COLUMNS[0]:
                continue
            if len(row) != 5:
                msg = f'{path}: line {lineno}: expected 5 comma-separated numbers ({",".join(COLUMNS)})'
                raise ControllerError(msg)
            try:
                rows.append([float(v) for v in row])
            except ValueError:
                msg = f'{path}: line {lineno}: not a number'
                raise ControllerError(msg) from None
        if not rows:
            msg = f'{path}: no data rows'
            raise ControllerError(msg)
        data = np.array(rows)
        return cls(height=data[:, 0], deviation=data[:, 1:], source=str(path))


def integrate_twice(a: np.ndarray, dt: float, highpass_hz: float) -> np.ndarray:
    """Displacement from acceleration sampled every ``dt`` s, offline: ``-A / w^2`` in the frequency
    domain (the record, mean removed, zero-padded to twice its length) above ``highpass_hz``, with a
    raised-cosine taper over the octave below it. Motion below the band is not recovered; a record
    cut in the middle of a motion leaks into the low bins near its ends."""
    a = np.asarray(a, dtype=float)
    n = a.size
    nfft = 2 * n
    spec = np.fft.rfft(a - a.mean(), nfft)
    f = np.fft.rfftfreq(nfft, dt)
    gain = np.zeros_like(f)
    band = f >= highpass_hz
    gain[band] = 1.0
    taper = (f >= 0.5 * highpass_hz) & ~band
    gain[taper] = 0.5 - 0.5 * np.cos(np.pi * (f[taper] / (0.5 * highpass_hz) - 1.0))
    w2 = (2.0 * np.pi * np.where(f > 0, f, 1.0)) ** 2
    return np.fft.irfft(spec * np.where(f > 0, -gain / w2, 0.0), nfft)[:n]
