"""Vertical kinematics: velocity and distance from z, and detection of runs in a long recording."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
from scipy.signal import lfilter

from .recording import Recording

FloatArray = npt.NDArray[np.float64]


def integrate(data: FloatArray, fs: float) -> FloatArray:
    """Return the cumulative trapezoidal integral of data, starting at 0."""
    out = np.empty_like(data)
    if data.size == 0:
        return out
    out[0] = 0.0
    np.cumsum((data[1:] + data[:-1]) * (0.5 / fs), out=out[1:])
    return out


def velocity(accel: FloatArray, fs: float, *, at_rest_end: bool = True) -> FloatArray:
    """Return vertical velocity [m/s] from acceleration [m/s^2], starting at rest.

    Drift removal: a run starts and ends at rest, so a linear ramp is subtracted that brings the
    final velocity to zero; this equals removing a constant acceleration offset. With
    ``at_rest_end=False`` (a recording cut during motion) only the start is assumed at rest.
    """
    v = integrate(accel, fs)
    if at_rest_end and v.size > 1:
        v -= np.linspace(0.0, v[-1], v.size)
    return v


def distance(vel: FloatArray, fs: float) -> FloatArray:
    """Return travelled height [m] from velocity, 0 at the first sample."""
    return integrate(vel, fs)


@dataclass
class SegmenterOptions:
    """Parameters of run detection (SI units)."""

    threshold: float = 0.05
    """|smoothed z - rest level| that starts a run [m/s^2]."""
    smoothing_s: float = 0.25
    """Trailing moving-average window of the detector [s]."""
    pre_s: float = 4.0
    """Samples kept before the trigger, for the weighting filters to settle [s]."""
    still_s: float = 1.0
    """Time the car must be still (|a| below threshold and |v| below v_rest) to end a run [s]."""
    v_rest: float = 0.05
    """|velocity| below which the car counts as still [m/s]; the detector uses
    max(v_rest, rest_fraction * peak |v| so far), so that a small offset error integrated over a
    long run cannot keep a run open."""
    rest_fraction: float = 0.2
    """See v_rest."""
    min_peak_v: float = 0.1
    """Runs whose peak |velocity| stays below this are discarded as bumps [m/s]."""
    max_run_s: float = 1800.0
    """A run longer than this is cut (and reported as incomplete) [s]."""
    rest_tau_s: float = 5.0
    """Time constant of the rest-level (gravity and offset) estimate [s]."""


@dataclass
class Segment:
    """One detected run, with the rest level measured before it."""

    recording: Recording
    baseline: tuple[float, float, float]
    complete: bool
    index: int
    notes: list[str] = field(default_factory=list)


class RunSegmenter:
    """Causal, chunked run detector; memory holds only the current run and the pre-roll.

    Feed samples with ``push`` (any chunk size), collect finished runs from its return value, and
    call ``finish`` at the end of the data. A run starts when the trailing moving average of z,
    minus the rest level, exceeds ``threshold``; it ends when the car has been still (small
    acceleration and velocity near zero) for ``still_s``. The rest level of x, y, z (gravity and
    sensor offsets) is an exponential average over the samples between runs.
    """

    def __init__(self, fs: float, options: SegmenterOptions | None = None, *, source: str = '') -> None:
        """Initialise for nominal sample rate fs [Hz]."""
        self.fs = float(fs)
        self.options = options or SegmenterOptions()
        self.source = source
        self.origin: float | None = None
        self.moving = False
        self.runs = 0
        self._w = max(1, round(self.options.smoothing_s * self.fs))
        self._pre_n = max(1, round(self.options.pre_s * self.fs))
        self._still_n = max(1, round(self.options.still_s * self.fs))
        self._max_n = max(1, round(self.options.max_run_s * self.fs))
        self._tail = np.zeros(0)
        self._baseline: FloatArray | None = None
        self._chunks: list[tuple[FloatArray, ...]] = []
        self._buffered = 0
        self._has_sound: bool | None = None
        self._v = 0.0
        self._z_prev = 0.0
        self._still = 0
        self._peak_v = 0.0

    @property
    def baseline(self) -> tuple[float, float, float]:
        """Current rest level of x, y, z [m/s^2]."""
        if self._baseline is None:
            return (0.0, 0.0, 0.0)
        return (float(self._baseline[0]), float(self._baseline[1]), float(self._baseline[2]))

    def push(
        self,
        times: npt.ArrayLike,
        x: npt.ArrayLike,
        y: npt.ArrayLike,
        z: npt.ArrayLike,
        sound: npt.ArrayLike | None = None,
    ) -> list[Segment]:
        """Add samples; return the runs that ended within them."""
        cols = [np.asarray(c, dtype=np.float64) for c in (times, x, y, z)]
        n = cols[0].size
        if n == 0:
            return []
        if self._has_sound is None:
            self._has_sound = sound is not None
        if self._has_sound:
            cols.append(np.full(n, np.nan) if sound is None else np.asarray(sound, dtype=np.float64))
        if self.origin is None:
            self.origin = float(cols[0][0])
        if self._baseline is None:
            head = slice(0, min(n, max(1, round(0.5 * self.fs))))
            self._baseline = np.array([float(np.nanmean(c[head])) for c in cols[1:4]])
        zc = np.nan_to_num(cols[3], nan=float(self._baseline[2]))
        ext = np.concatenate([self._tail, zc])
        csum = np.concatenate([[0.0], np.cumsum(ext)])
        hi = np.arange(self._tail.size + 1, ext.size + 1)
        lo = np.maximum(hi - self._w, 0)
        smooth = (csum[hi] - csum[lo]) / (hi - lo)
        self._tail = ext[-(self._w - 1):] if self._w > 1 else np.zeros(0)

        out: list[Segment] = []
        pos = 0
        while pos < n:
            if self.moving:
                pos = self._moving(cols, zc, smooth, pos, out)
            else:
                pos = self._idle(cols, smooth, pos)
        return out

    def finish(self) -> list[Segment]:
        """End of data: return the run in progress, if it is one."""
        out: list[Segment] = []
        if self.moving:
            # Ended at rest if the still condition held for at least a quarter second.
            complete = self._still >= min(self._still_n, round(0.25 * self.fs))
            seg = self._close(complete)
            if seg is not None:
                if not complete:
                    seg.notes.append('recording ends while the car is moving: run incomplete')
                out.append(seg)
        return out

    # internals

    def _append(self, cols: list[FloatArray], start: int, stop: int) -> None:
        if stop > start:
            self._chunks.append(tuple(c[start:stop] for c in cols))
            self._buffered += stop - start

    def _trim_preroll(self) -> None:
        excess = self._buffered - self._pre_n
        while excess > 0 and self._chunks:
            first = self._chunks[0]
            size = first[0].size
            if size <= excess:
                self._chunks.pop(0)
                self._buffered -= size
                excess -= size
            else:
                self._chunks[0] = tuple(c[excess:] for c in first)
                self._buffered -= excess
                excess = 0

    def _idle(self, cols: list[FloatArray], smooth: FloatArray, pos: int) -> int:
        assert self._baseline is not None
        dev = np.abs(smooth[pos:] - self._baseline[2]) > self.options.threshold
        trig = int(np.argmax(dev)) if dev.any() else -1
        stop = cols[0].size if trig < 0 else pos + trig
        if stop > pos:
            # Per-sample exponential average, so that results do not depend on chunk sizes.
            alpha = 1.0 - math.exp(-1.0 / (self.options.rest_tau_s * self.fs))
            for k in range(3):
                seg = cols[k + 1][pos:stop]
                seg = np.where(np.isfinite(seg), seg, self._baseline[k])
                out, _ = lfilter([alpha], [1.0, alpha - 1.0], seg, zi=[(1.0 - alpha) * self._baseline[k]])
                self._baseline[k] = out[-1]
        self._append(cols, pos, stop)
        self._trim_preroll()
        if trig >= 0:
            self.moving = True
            self._v = 0.0
            self._still = 0
            self._peak_v = 0.0
            self._z_prev = float(self._baseline[2])
        return stop

    def _moving(
        self,
        cols: list[FloatArray],
        zc: FloatArray,
        smooth: FloatArray,
        pos: int,
        out: list[Segment],
    ) -> int:
        assert self._baseline is not None
        n = cols[0].size
        room = self._max_n - self._buffered
        stop_limit = min(n, pos + max(room, 1))
        za = zc[pos:stop_limit] - self._baseline[2]
        prev = np.concatenate([[self._z_prev - self._baseline[2]], za[:-1]])
        v = self._v + np.cumsum((za + prev) * (0.5 / self.fs))
        peak = np.maximum.accumulate(np.abs(v))
        np.maximum(peak, self._peak_v, out=peak)
        v_rest = np.maximum(self.options.v_rest, self.options.rest_fraction * peak)
        quiet = (np.abs(smooth[pos:stop_limit] - self._baseline[2]) < self.options.threshold) & (
            np.abs(v) < v_rest
        )
        # Length of the run of consecutive quiet samples ending at each index, with carry.
        idx = np.arange(quiet.size)
        last_loud = np.maximum.accumulate(np.where(~quiet, idx, -1))
        count = np.where(last_loud < 0, self._still + idx + 1, idx - last_loud)
        count[~quiet] = 0
        done = np.nonzero(count >= self._still_n)[0]
        end = int(done[0]) + 1 if done.size else quiet.size
        if end:
            self._peak_v = max(self._peak_v, float(np.max(np.abs(v[:end]))))
            self._v = float(v[end - 1])
            self._z_prev = float(zc[pos + end - 1])
            self._still = int(count[end - 1])
        self._append(cols, pos, pos + end)
        if done.size:
            seg = self._close(True)
            if seg is not None:
                out.append(seg)
        elif self._buffered >= self._max_n:
            seg = self._close(False)
            if seg is not None:
                seg.notes.append(f'run cut after max_run_s = {self.options.max_run_s} s')
                out.append(seg)
        return pos + end

    def _close(self, complete: bool) -> Segment | None:
        self.moving = False
        chunks, self._chunks = self._chunks, []
        self._buffered = 0
        if self._peak_v < self.options.min_peak_v or not chunks:
            # A bump, not a run: keep its tail as pre-roll.
            self._chunks = chunks
            self._buffered = sum(c[0].size for c in chunks)
            self._trim_preroll()
            return None
        cols = [np.concatenate([c[i] for c in chunks]) for i in range(len(chunks[0]))]
        rec = Recording(
            times=cols[0],
            x=cols[1],
            y=cols[2],
            z=cols[3],
            sound=cols[4] if len(cols) > 4 else None,
            source=self.source,
            sample_rate=self.fs,
            origin=self.origin,
        )
        seg = Segment(rec, self.baseline, complete, self.runs)
        self.runs += 1
        # The end of this run is the pre-roll of the next one.
        keep = min(self._pre_n, cols[0].size)
        self._chunks = [tuple(c[-keep:].copy() for c in cols)]
        self._buffered = keep
        return seg
