"""Live analysis without ROS: raw CDR messages in, analysed runs out (the core of the analyser node).

:class:`LiveAnalysis` takes batches of serialised messages as a raw subscription delivers them
(``sensor_msgs/msg/Imu``, ``geometry_msgs/msg/AccelStamped`` or ``hsehv_msgs/msg/CarState``
blocks), decodes them with numpy at fixed CDR offsets (rosbags only for odd layouts), keeps them
on one clock (:class:`~hsehv_analysis.iso.clock.StreamClock`: duplicates, stamps going back and
stamps far from the stream's clock are dropped and counted), detects runs with the same
:class:`~hsehv_analysis.iso.runs.RunSegmenter` as the file analysis and analyses each with
:func:`~hsehv_analysis.iso.analysis.analyse_segment`. Every result carries its loss accounting: the
samples its stamps call for, the samples missing and the samples dropped while it was received.

CarState blocks carry their trip: a new ``trip_id`` starts detection afresh (the simulator starts
every trip at rest), and a trip first seen at a sample other than its first is reported incomplete.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from hsehv_analysis.errors import AnalysisError, ConfigError
from hsehv_analysis.iso.analysis import MAX_MISSING_FRACTION, AnalysisOptions, RunResult, analyse_segment
from hsehv_analysis.iso.clock import StreamClock
from hsehv_analysis.iso.runs import RunSegmenter, Segment
from hsehv_analysis.iso.vibration import peak_to_peak
from hsehv_analysis.iso.weighting import Biquads
from hsehv_analysis.recordings.cdr import decode_batch, decode_carstate_blocks
from hsehv_analysis.recordings.recording import parse_axes
from hsehv_analysis.recordings.typestore import ACCEL, CARSTATE, IMU

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

KINDS = {'imu': IMU, 'accel': ACCEL, 'car_state': CARSTATE}
"""The analyser's ``type`` parameter values and the message types they stand for."""

RATE_SAMPLES = 64
"""Samples on the stream's clock from which the nominal rate is estimated when none is given [1]."""

MAX_DT_ERROR = 1e-3
"""A CarState block whose dt differs from the nominal period by more than this fraction is malformed [1]."""


class LiveAnalysis:
    """Raw acceleration messages in, analysed runs out; the accounting of what was dropped.

    Args:
        kind: ``imu``, ``accel`` or ``car_state``.
        options: How runs are detected and analysed.
        axes: Source axes for X, Y, Z with signs (``-y,x,z``).
        sample_rate: Nominal rate [Hz]; 0: estimated from the first RATE_SAMPLES stamps (CarState:
            from the blocks' dt).
        source: Name of the stream in results (the resolved topic).
        sound: True if a sound level is fed with every batch.

    """

    def __init__(
        self,
        *,
        kind: str,
        options: AnalysisOptions,
        axes: str = 'x,y,z',
        sample_rate: float = 0.0,
        source: str = '',
        sound: bool = False,
    ) -> None:
        """Set up decoding, the stream clock and run detection."""
        if kind not in KINDS:
            msg = f'type must be one of {", ".join(KINDS)}, got {kind!r}'
            raise ConfigError(msg)
        if not (math.isfinite(sample_rate) and sample_rate >= 0):
            msg = f'sample rate must be >= 0, got {sample_rate!r}'
            raise ConfigError(msg)
        self.kind = kind
        self.msgtype = KINDS[kind]
        self.options = options
        self.axes = parse_axes(axes)
        self.fs = float(sample_rate)
        self.source = source
        self.sound = sound
        self.clock = StreamClock(jump_s=options.segmenter.jump_s)
        self.segmenter: RunSegmenter | None = None
        self.received = 0
        """Messages received [1]."""
        self.samples = 0
        """Samples taken into analysis [1]."""
        self.malformed = 0
        """Samples (Imu) or blocks (CarState) that could not be decoded or were not finite [1]."""
        self.overflow = 0
        """Messages the intake could not hold (counted by the caller through :meth:`lost`) [1]."""
        self.results = 0
        self.notices: list[str] = []
        """Lines for the caller's log: runs that could not be formed or cannot be trusted, and why."""
        self._reported = 0
        self._off_clock = 0
        self._said = (0, 0, 0, 0, 0)
        self.trip_returns = 0
        """CarState blocks whose trip_id went back to one of the last few trips (two sources) [1]."""
        self._recent_trips: deque[int] = deque(maxlen=8)
        self._waiting: list[tuple[IntArray, FloatArray]] = []
        self._trip: int | None = None
        self._pending_doubt = ''
        self._live_filter: Biquads | None = None
        self._live: deque[FloatArray] = deque()

    @property
    def dropped(self) -> int:
        """Samples (or messages) received and not analysed, all reasons [1]."""
        return self.malformed + self.clock.dropped + self.overflow

    @property
    def active(self) -> bool:
        """True while data is held that a silence should finish (a run open or a rest level set)."""
        return bool(self._waiting) or (
            self.segmenter is not None and (self.segmenter.moving or self.segmenter.settled)
        )

    def drop_report(self) -> str:
        """One line on the inputs dropped since the last report, with the counts; '' if none.

        The caller says it (throttled: a few seconds apart), so that no dropped input goes unsaid.
        """
        now = (self.malformed, self.clock.out_of_order, self.clock.far, self.overflow, self.trip_returns)
        new = [a - b for a, b in zip(now, self._said, strict=True)]
        if not any(new):
            return ''
        self._said = now
        unit = 'CarState blocks' if self.kind == 'car_state' else 'samples'
        text = (
            f'{sum(new[:4])} inputs dropped since the last report ({new[0]} {unit} malformed or not '
            f'finite, {new[1]} samples with a stamp repeated or going back in time, {new[2]} samples far '
            f'from the stream clock, {new[3]} messages beyond the intake queue); {self.dropped} dropped '
            f'in all, {self.samples} samples analysed'
        )
        if new[4]:
            text += (
                f'; {new[4]} CarState blocks went back to an earlier trip_id (two sources on the topic? '
                'each switch starts detection afresh, so no run can be formed)'
            )
        if new[1] and self.samples == 0:
            text += (
                ': no sample analysed, so no run can be formed; stamps that never advance (a source '
                'that leaves header.stamp at 0) are all dropped'
            )
        elif new[0] and self.samples == 0:
            text += ': no sample analysed, so no run can be formed'
        return text

    def take_notices(self) -> list[str]:
        """The notices since the last call (see ``notices``)."""
        out, self.notices = self.notices, []
        return out

    def lost(self, count: int) -> None:
        """Count messages the intake had to drop (queue full)."""
        self.overflow += int(count)

    def feed(self, raws: Sequence[bytes], level: float = math.nan) -> list[RunResult]:
        """Take a batch of raw messages (and the current sound level [dB(A)]); return finished runs."""
        if not raws:
            return []
        self.received += len(raws)
        if self.kind == 'car_state':
            return self._feed_carstate(raws, level)
        stamps, xyz, bad = decode_batch(self.msgtype, list(raws))
        bad |= ~np.all(np.isfinite(xyz), axis=1)
        if bad.any():
            self.malformed += int(bad.sum())
            stamps, xyz = stamps[~bad], xyz[~bad]
        return self._feed_samples(stamps, xyz, level)

    def idle(self) -> list[RunResult]:
        """The stream fell silent: finish the run in progress and start afresh with the next data."""
        out: list[RunResult] = []
        if self._waiting and self.segmenter is None and self.fs <= 0:
            held = sum(s.size for s, _ in self._waiting)
            self.notices.append(
                f'stream ended after {held} samples, fewer than the {RATE_SAMPLES} that tell the sample '
                'rate: nothing analysed'
            )
            self._waiting = []  # too few samples to tell the rate: nothing to analyse
        if self.segmenter is not None:
            out = self._analyse(self.segmenter.finish())
            self.segmenter.reset()
        return out

    def live_pkpk(self, window_s: float) -> float:
        """Largest peak-to-peak [m/s^2] of Wd-weighted y (causal filter) over the last window_s."""
        if not self._live:
            return math.nan
        newest = self._live[-1][-1, 0]
        while self._live and self._live[0][-1, 0] < newest - window_s:
            self._live.popleft()
        if not self._live:
            return math.nan
        window = np.vstack(list(self._live))
        window = window[window[:, 0] >= newest - window_s]
        return peak_to_peak(window[:, 1], self.fs).max_pkpk

    # internals

    def _feed_carstate(self, raws: Sequence[bytes], level: float) -> list[RunResult]:
        batch = decode_carstate_blocks(raws)
        self.malformed += batch.malformed
        out: list[RunResult] = []
        for k in range(batch.stamp.size):
            y, z, dt = batch.y[k], batch.z[k], float(batch.dt[k])
            n = y.size
            period = 1.0 / self.fs if self.fs > 0 else dt
            ok = (
                n > 0
                and z.size == n
                and math.isfinite(dt)
                and 0 < dt <= 1.0
                and abs(dt - period) <= MAX_DT_ERROR * period
                and bool(np.all(np.isfinite(y)) and np.all(np.isfinite(z)))
            )
            if not ok:
                self.malformed += 1
                continue
            if self.fs <= 0:
                self.fs = 1.0 / dt
            trip = int(batch.trip_id[k])
            if trip != self._trip:
                out += self._new_trip(trip, int(batch.first_sequence[k]), int(batch.trip_samples[k]))
            stamps = batch.stamp[k] + np.rint(np.arange(n) * (dt * 1e9)).astype(np.int64)
            out += self._feed_samples(stamps, np.column_stack([np.zeros(n), y, z]), level)
        return out

    def _new_trip(self, trip: int, first: int, samples: int) -> list[RunResult]:
        out: list[RunResult] = []
        if trip in self._recent_trips:
            self.trip_returns += 1
        if self._trip is not None:
            self._recent_trips.append(self._trip)
        if self._trip is not None and self.segmenter is not None:
            out = self._analyse(self.segmenter.finish())
            self.segmenter.reset()
            self.segmenter.origin = None  # boundary times count from the trip's first sample
        self._trip = trip
        if first and self.segmenter is not None:
            self.segmenter.doubt(
                f'trip {trip} first seen at its sample {first} of {samples}: joined mid-trip'
            )
        elif first:
            self._pending_doubt = (
                f'trip {trip} first seen at its sample {first} of {samples}: joined mid-trip'
            )
        return out

    def _feed_samples(self, stamps: IntArray, xyz: FloatArray, level: float) -> list[RunResult]:
        stamps, xyz = self.clock.push(stamps, xyz)
        if stamps.size == 0:
            return []
        if self.segmenter is None:
            self._waiting.append((stamps, xyz))
            held = sum(s.size for s, _ in self._waiting)
            if self.fs <= 0 and held < RATE_SAMPLES:
                return []
            stamps = np.concatenate([s for s, _ in self._waiting])
            xyz = np.vstack([r for _, r in self._waiting])
            self._waiting = []
            if self.fs <= 0:
                self.fs = 1.0 / float(np.median(np.diff(stamps))) * 1e9
            self.segmenter = RunSegmenter(self.fs, self.options.segmenter, source=self.source)
            self._live_filter = Biquads.weighting('Wd', self.fs)
            if self._pending_doubt:
                self.segmenter.doubt(self._pending_doubt)
                self._pending_doubt = ''
        self.samples += stamps.size
        t = stamps.astype(np.float64) * 1e-9
        x, y, z = (sign * xyz[:, i] for i, sign in self.axes)
        assert self._live_filter is not None
        self._live.append(np.column_stack([t, self._live_filter(y)]))
        sound = np.full(t.size, level) if self.sound else None
        return self._analyse(self.segmenter.push(t, x, y, z, sound))

    def _analyse(self, segs: list[Segment]) -> list[RunResult]:
        out = []
        for seg in segs:
            try:
                run = analyse_segment(seg, self.options)
            except AnalysisError as err:
                self.notices.append(f'run {seg.index} not analysed: {err}')
                if self.segmenter is not None:
                    self.segmenter.note(f'run {seg.index} before this one not analysed: {err}')
                continue
            run.topic = self.source
            if self.segmenter is not None and any('started during travel' in w for w in run.warnings):
                self.segmenter.doubt(
                    f'run {run.index} before this one started during travel: the car may not be at rest'
                )
            now = self.dropped
            run.samples_dropped, self._reported = max(0, now - self._reported), now
            off_now = self.clock.out_of_order + self.clock.far
            off_clock, self._off_clock = off_now - self._off_clock, off_now
            if off_clock > MAX_MISSING_FRACTION * max(run.samples_expected, 1):
                run.complete = False
                why = (
                    f'{off_clock} samples off the stream clock (stamps repeated, going back or far) while '
                    f'run {run.index} was received, more than {MAX_MISSING_FRACTION:.1%} of its '
                    f'{run.samples_expected}: the stream is mixed from two sources (more than one '
                    'publisher on the topic?) and is not one ride; run incomplete'
                )
                run.warnings.append(why)
                self.notices.append(why)
            if run.samples_dropped:
                run.warnings.append(
                    f'{run.samples_dropped} samples dropped while the run was received '
                    f'({self.malformed} malformed, {self.clock.out_of_order} out of order or repeated, '
                    f'{self.clock.far} far from the stream clock, {self.overflow} intake overflow, '
                    'in all so far)'
                )
            self.results += 1
            out.append(run)
        return out
