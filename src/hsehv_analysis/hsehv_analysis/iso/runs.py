"""Run detection: a causal, chunked state machine that cuts a stream of samples into lift runs.

Run detection (:class:`RunSegmenter`) is causal and chunked, and gives the same runs for any chunk
sizes; the live analyser and the file analysis use this one class, so a ride's numbers do not
depend on where the data came from or on what happened long before or after the ride.

**Rest level.** The level of x, y, z that a run's accelerations are measured from (gravity and
sensor offsets) is taken only from *still windows*: ``rest_window_s`` of samples whose z has a
standard deviation of at most ``rest_std`` and whose least-squares line changes by at most
``rest_std`` across the window (low variance and no trend). It is re-established from the last
still window before each run, never from the first samples seen, never from samples in motion.

**Trust.** A run is ``complete`` only if the car was still for at least ``settle_s`` right before
it, it ended still at its rest level with the velocity back near zero, and nothing cut it. An
accelerometer alone cannot tell rest from constant-speed travel (both are still), so the detector
assumes that a stream starts, or restarts after a time jump or a silence, with the car at rest. If
it sees lift-like motion before the first still window (an analyser started mid-trip), the runs
after it are reported incomplete until a still stretch of ``confirm_rest_s`` (longer than any
constant-speed phase) proves the car at rest. If the first still window is a constant acceleration
(started during one), the trip's constant speed, deceleration and rest all speed the car up as seen
from that level; a still stretch speeding it up ``SECOND_ACCEL_RATIO`` times harder than any before
it in the run (no lift trip does that) cuts the run, and the first still stretch after it (the rest at
the end of that trip) is the new rest level. A run is cut, and reported incomplete, at a time
jump of more than ``jump_s``, when its velocity exceeds ``max_speed`` (the rest level was wrong),
when it stays still for ``confirm_rest_s`` without coming back to zero velocity, after
``max_run_s``, and when the sensor is handled (z more than ``handling_accel`` from the rest level).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from hsehv_analysis.errors import ConfigError
from hsehv_analysis.recordings.recording import Recording

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


@dataclass
class SegmenterOptions:
    """Parameters of run detection (SI units)."""

    threshold: float = 0.05
    """|smoothed z - rest level| that starts a run [m/s^2]."""
    smoothing_s: float = 0.25
    """Trailing moving-average window of the detector [s]."""
    pre_s: float = 4.0
    """Samples kept before the trigger, for the weighting filters to settle; never more than the
    still stretch before the run [s]."""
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
    rest_window_s: float = 0.5
    """Length of the windows in which stillness is judged and the rest level measured [s]."""
    rest_std: float = 0.05
    """Largest standard deviation of z in a still window, and largest change of its least-squares
    line across the window [m/s^2]."""
    settle_s: float = 0.5
    """Still time needed right before a run for the run to be complete [s]."""
    confirm_rest_s: float = 120.0
    """A still stretch this long is rest, not constant-speed travel: longer than any constant-speed
    phase of the lift [s]. It ends the doubt after a mid-trip start, and cuts a run that stays still
    this long without its velocity coming back to zero."""
    jump_s: float = 1.0
    """A step between consecutive stamps longer than this (either way) is a time jump: the run in
    progress is cut and detection starts afresh [s]."""
    max_speed: float = 25.0
    """|velocity| no lift reaches; beyond it the rest level was wrong and the run is cut [m/s]."""
    handling_accel: float = 3.0
    """|smoothed z - rest level| beyond any lift's acceleration: the sensor is being handled [m/s^2]."""

    def __post_init__(self) -> None:
        """Validate."""
        for name in (
            'threshold',
            'smoothing_s',
            'still_s',
            'v_rest',
            'max_run_s',
            'rest_window_s',
            'rest_std',
            'confirm_rest_s',
            'jump_s',
            'max_speed',
            'handling_accel',
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                msg = f'segmenter option {name} must be a positive number, got {value!r}'
                raise ConfigError(msg)
        for name in ('pre_s', 'settle_s', 'rest_fraction', 'min_peak_v'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                msg = f'segmenter option {name} must be >= 0, got {value!r}'
                raise ConfigError(msg)
        if self.handling_accel <= self.threshold:
            msg = f'handling_accel ({self.handling_accel}) must exceed threshold ({self.threshold})'
            raise ConfigError(msg)


@dataclass
class Segment:
    """One detected run, with the rest level measured before it."""

    recording: Recording
    baseline: tuple[float, float, float]
    complete: bool
    """True when the run can be trusted: still before it, ended at rest, not cut (notes say why not)."""
    index: int
    notes: list[str] = field(default_factory=list)
    ended_at_rest: bool = True
    """The car was still at the end (velocity drift may be removed), whether or not the run is complete."""
    pre_roll: int = 0
    """Samples of the recording before the sample that started the run (the rest before it) [1]."""


HANDLING_ONSET_S = 1.0
"""A run cut by sensor handling within this time of its trigger is no run: it is skipped [s]."""

SECOND_ACCEL_RATIO = 1.5
"""A lift speeds up once per trip: from rest, at one constant acceleration. A still window in a run
that speeds the car up (offset from the rest level in the direction of the velocity) more than this
many times harder than every such window before it in the run proves the rest level wrong: the data started
during an acceleration, and the first stretch was the trip's constant speed or rest [1]."""

_END, _FINISH, _JUMP, _SPEED, _STEADY, _MAX_RUN, _HANDLING, _TWICE = (
    'end',
    'finish',
    'jump',
    'speed',
    'steady',
    'max_run',
    'handling',
    'twice',
)


class RunSegmenter:
    """Causal, chunked run detector; memory holds only the current run and the pre-roll.

    Feed samples with ``push`` (any chunk size), collect finished runs from its return value, and
    call ``finish`` at the end of the data (``reset`` after it to start afresh, as after a
    silence). A run starts when the trailing moving average of z, minus the rest level, exceeds
    ``threshold``; it ends when the car has been still (small acceleration and velocity near zero)
    for ``still_s``. See the module docstring for the rest level and when a run is complete.
    """

    def __init__(self, fs: float, options: SegmenterOptions | None = None, *, source: str = '') -> None:
        """Initialise for nominal sample rate fs [Hz]."""
        if not (math.isfinite(fs) and fs > 0):
            msg = f'sample rate must be a positive number, got {fs!r}'
            raise ConfigError(msg)
        self.fs = float(fs)
        self.options = options or SegmenterOptions()
        o = self.options
        self.source = source
        self.origin: float | None = None
        self.runs = 0
        self.jumps = 0
        """Time jumps seen [1]."""
        self.handled = 0
        """Stretches of sensor handling skipped [1]."""
        self._w = max(1, round(o.smoothing_s * self.fs))
        self._win = max(2, round(o.rest_window_s * self.fs))
        self._pre_n = max(1, round(o.pre_s * self.fs))
        self._still_n = max(1, round(o.still_s * self.fs))
        self._max_n = max(1, round(o.max_run_s * self.fs))
        self._settle_n = round(o.settle_s * self.fs)
        # still flags in a row that make a confirmed still stretch (a flag per window end)
        self._confirm_flags = max(1, round(o.confirm_rest_s * self.fs) - self._win + 1)
        self._tail_len = max(self._w, self._win) - 1
        self._has_sound: bool | None = None
        self._t_last: float | None = None
        self._carry_notes: list[str] = []
        self._reset()

    # public

    @property
    def baseline(self) -> tuple[float, float, float]:
        """Current rest level of x, y, z [m/s^2] (zeros before the first still window)."""
        if self._rest is None:
            return (0.0, 0.0, 0.0)
        return (float(self._rest[0]), float(self._rest[1]), float(self._rest[2]))

    @property
    def settled(self) -> bool:
        """True once a rest level has been measured since the last reset."""
        return self._rest is not None

    @property
    def joined(self) -> bool:
        """True while runs cannot be trusted because motion was seen before the first rest."""
        return self._joined

    def push(
        self,
        times: npt.ArrayLike,
        x: npt.ArrayLike,
        y: npt.ArrayLike,
        z: npt.ArrayLike,
        sound: npt.ArrayLike | None = None,
    ) -> list[Segment]:
        """Add samples (times in seconds of the source clock); return the runs that ended within them."""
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
        t = cols[0]
        prev = t[0] if self._t_last is None else self._t_last
        steps = np.diff(t, prepend=prev)
        jumps = np.flatnonzero(np.abs(steps) > self.options.jump_s)
        out: list[Segment] = []
        start = 0
        for j in jumps:
            self._process([c[start:j] for c in cols], out)
            self._jump(float(steps[j]), float(t[j]), out)
            start = int(j)
        self._process([c[start:] for c in cols], out)
        self._t_last = float(t[-1])
        return out

    def finish(self) -> list[Segment]:
        """End of data: return the run in progress, if it is one."""
        out: list[Segment] = []
        if self.moving:
            self._close(_FINISH, out)
        return out

    def reset(self) -> None:
        """Forget the rest level and the pre-roll (after ``finish``): the next data is a fresh stream."""
        if self.moving:
            msg = 'reset() while a run is open: call finish() first'
            raise RuntimeError(msg)
        self._reset()

    def doubt(self, note: str) -> None:
        """Distrust the runs to come until a still stretch of confirm_rest_s (or a reset); note why."""
        self._joined = True
        self._joined_note = note

    def note(self, text: str) -> None:
        """Attach a note to the next run."""
        self._carry_notes = [*self._carry_notes[-9:], text]

    # internals

    def _reset(self) -> None:
        self.moving = False
        self._tail = np.zeros((3, 0))
        self._rest: FloatArray | None = None
        self._joined = False
        self._joined_note = ''
        self._dev_lo = math.inf
        self._dev_hi = -math.inf
        self._chunks: list[tuple[FloatArray, ...]] = []
        self._buffered = 0
        self._abs = 0
        self._still_run = 0
        self._last_still = -1
        self._last_still_len = 0
        self._last_still_mean: FloatArray | None = None
        self._v = 0.0
        self._z_prev = 0.0
        self._still = 0
        self._peak_v = 0.0
        self._trusted = False
        self._run_notes: list[str] = []
        self._run_carried: list[str] = []
        self._run_baseline = (0.0, 0.0, 0.0)
        self._cursor = 0
        self._trigger = 0
        self._pre_roll = 0
        self._accel_sign = 0.0
        self._accel_max = 0.0
        self._twice = (0.0, 0.0)
        self._skip_still = False
        self._cut_note = ''

    def _jump(self, step: float, at: float, out: list[Segment]) -> None:
        self.jumps += 1
        note = f'time jump of {step:+.3f} s at t = {at:.3f} s'
        if self.moving:
            self._close(_JUMP, out, note=f'{note}: run cut')
        self._reset()
        self._carry_notes = [*self._carry_notes[-9:], f'{note} before this run: detection started afresh']
        self._t_last = None

    def _process(self, cols: list[FloatArray], out: list[Segment]) -> None:
        n = cols[0].size
        if n == 0:
            return
        m = self._tail.shape[1]
        ext = np.empty((3, m + n))
        ext[:, :m] = self._tail
        for k, c in enumerate(cols[1:4]):
            ext[k, m:] = _ffill(c, self._tail[k, -1] if m else None)
        base = self._abs  # absolute index (since the last reset) of the first sample of this chunk
        # z's trailing average over w samples and its still windows of win, from running sums
        ref = float(ext[2, 0])
        dz = ext[2] - ref
        cz, c2, c1 = _cumsum0(dz), _cumsum0(dz**2), _cumsum0(np.arange(dz.size, dtype=np.float64) * dz)
        w, win, size = self._w, self._win, dz.size + 1
        hi = np.arange(m + 1, m + n + 1)
        lo = hi - win
        valid: npt.NDArray[np.bool_] | None = None
        if m + 1 >= max(w, win):  # the tail is whole (the usual case): slices of the sums
            top, low = slice(m + 1, None), slice(m + 1 - win, size - win)
            smooth = (cz[top] - cz[m + 1 - w : size - w]) / float(w) + ref
        else:  # shorter after a reset
            valid, lo, lo_w = lo >= 0, np.maximum(lo, 0), np.maximum(hi - w, 0)
            top, low = hi, lo  # type: ignore[assignment]
            smooth = (cz[hi] - cz[lo_w]) / (hi - lo_w) + ref
        s0 = cz[top] - cz[low]
        mean = s0 / win
        var = (c2[top] - c2[low]) / win - mean * mean
        jbar = (lo + hi - 1) / 2.0
        slope = ((c1[top] - c1[low]) - jbar * s0) / (win * (win * win - 1) / 12.0)
        limit = self.options.rest_std
        still = (var <= limit * limit) & (np.abs(slope * (win - 1)) <= limit)
        still &= True if valid is None else valid
        means = np.empty((3, n))
        means[2] = mean + ref
        for k in (0, 1):
            ck = _cumsum0(ext[k])
            means[k] = (ck[top] - ck[low]) / win
        # consecutive still flags ending at each sample, carried over chunks
        idx = np.arange(n)
        last_off = np.maximum.accumulate(np.where(~still, idx, -1))
        runlen = np.where(last_off < 0, self._still_run + idx + 1, idx - last_off)
        runlen[~still] = 0
        ctx = _Chunk(cols, ext[2, m:], smooth, still, runlen, means, base)
        pos = 0
        while pos < n:
            pos = self._moving(ctx, pos, out) if self.moving else self._idle(ctx, pos)
        self._tail = ext[:, -self._tail_len :] if self._tail_len else np.zeros((3, 0))
        self._still_run = int(runlen[-1])
        self._abs = base + n

    def _note_still(self, c: _Chunk, start: int, stop: int) -> None:
        flags = np.flatnonzero(c.still[start:stop])
        if flags.size:
            k = start + int(flags[-1])
            self._last_still = c.base + k
            self._last_still_len = int(c.runlen[k])
            self._last_still_mean = c.means[:, k].copy()

    def _idle(self, c: _Chunk, pos: int) -> int:
        n = c.still.size
        o = self.options
        if self._rest is None and self._skip_still:
            # the run was cut inside a constant acceleration: its still windows are not rest
            loud = np.flatnonzero(~c.still[pos:])
            stop = n if loud.size == 0 else pos + int(loud[0])
            self._append(c.cols, pos, stop)
            self._trim_preroll()
            if loud.size:
                self._skip_still = False
            if stop > pos:
                return stop
        if self._rest is None:
            flags = np.flatnonzero(c.still[pos:])
            stop = n if flags.size == 0 else pos + int(flags[0]) + 1
            self._dev_lo = min(self._dev_lo, float(np.min(c.smooth[pos:stop])))
            self._dev_hi = max(self._dev_hi, float(np.max(c.smooth[pos:stop])))
            self._note_still(c, pos, stop)
            self._append(c.cols, pos, stop)
            self._trim_preroll()
            if flags.size:
                self._settle(c.means[:, stop - 1])
            return stop
        assert self._rest is not None
        # the rest level at each sample: the latest still window ending there or before
        latest = np.maximum.accumulate(np.where(c.still[pos:], np.arange(pos, n), -1))
        level = np.where(latest >= 0, c.means[2][np.maximum(latest, 0)], self._rest[2])
        dev = np.abs(c.smooth[pos:] - level) > o.threshold
        trig = int(np.argmax(dev)) if dev.any() else -1
        stop = n if trig < 0 else pos + trig
        if stop > pos:
            self._note_still(c, pos, stop)
            flags = np.flatnonzero(c.still[pos:stop])
            if flags.size:
                self._rest = c.means[:, pos + int(flags[-1])].copy()
                if self._joined and int(np.max(c.runlen[pos:stop])) >= self._confirm_flags:
                    self._joined = False
                    self._carry_notes.append(
                        f'a still stretch of {o.confirm_rest_s:g} s confirmed the car at rest after '
                        'the doubt: '
                        f'{self._joined_note}'
                    )
            self._append(c.cols, pos, stop)
            self._trim_preroll()
        if trig >= 0:
            self._start(c.base + stop)
        return stop

    def _settle(self, level: FloatArray) -> None:
        o = self.options
        self._rest = level.copy()
        dev = max(abs(self._dev_hi - level[2]), abs(self._dev_lo - level[2]))
        if self._cut_note:
            # the motion before this still window was the end of the trip whose run was cut
            self._carry_notes.append(
                f'rest level re-established at the first still stretch after the run before was cut '
                f'({self._cut_note})'
            )
            self._cut_note = ''
        elif math.isfinite(dev) and o.threshold < dev <= o.handling_accel:
            self._joined = True
            self._joined_note = (
                f'motion before the first still window (up to {dev:.3f} m/s^2 from the rest level): '
                'the data probably started mid-trip'
            )
        self._dev_lo, self._dev_hi = math.inf, -math.inf

    def _start(self, trigger: int) -> None:
        o = self.options
        assert self._rest is not None
        self.moving = True
        self._v = 0.0
        self._still = 0
        self._peak_v = 0.0
        self._z_prev = float(self._rest[2])
        self._run_baseline = self.baseline
        self._trigger = trigger
        self._accel_sign, self._accel_max = 0.0, 0.0
        self._run_carried = self._carry_notes
        self._carry_notes = []
        notes = list(self._run_carried)
        stretch = self._last_still_len + self._win - 1 if self._last_still >= 0 else 0
        recent = self._last_still >= 0 and trigger - self._last_still <= self._win + self._w
        rest_ok = recent and stretch >= self._settle_n
        if not recent:
            notes.append('the car was not still right before the run: rest level not re-established')
        elif not rest_ok:
            notes.append(f'only {stretch / self.fs:.2f} s still before the run (settle_s = {o.settle_s:g} s)')
        if self._joined:
            notes.append(self._joined_note)
        self._trusted = rest_ok and not self._joined
        self._run_notes = notes
        if recent:
            # the pre-roll starts where the car became still, so that handling or a previous run
            # before it never enters this run's velocity
            first = self._last_still - stretch + 1
            self._trim_to(min(self._pre_n, trigger - first))
            # The rest level of the run: the still window ending a lag before the trigger (the
            # motion starts up to a smoothing window before the trigger and must not bias it), or
            # the stretch's first window if the stretch is shorter.
            first_end = self._last_still - self._last_still_len + 1
            end = max(first_end, min(self._last_still, trigger - 1 - self._w - self._win // 2))
            back = trigger - end  # samples from the window's last sample to the trigger, inclusive
            if back + self._win - 1 <= self._buffered:
                cols = [np.concatenate([ch[k] for ch in self._chunks]) for k in (1, 2, 3)]
                stop = self._buffered - back + 1
                level = np.array([float(np.mean(col[stop - self._win : stop])) for col in cols])
                self._rest = level
                self._run_baseline = self.baseline
                self._z_prev = float(level[2])
        self._pre_roll = self._buffered

    def _moving(self, c: _Chunk, pos: int, out: list[Segment]) -> int:
        o = self.options
        assert self._rest is not None
        n = c.still.size
        room = self._max_n - self._buffered
        stop_limit = min(n, pos + max(room, 1))
        rest_z = float(self._rest[2])
        za = c.z[pos:stop_limit] - rest_z
        prev = np.concatenate([[self._z_prev - rest_z], za[:-1]])
        v = self._v + np.cumsum((za + prev) * (0.5 / self.fs))
        speed = np.abs(v)
        peak = np.maximum.accumulate(speed)
        np.maximum(peak, self._peak_v, out=peak)
        v_rest = np.maximum(o.v_rest, o.rest_fraction * peak)
        dev = np.abs(c.smooth[pos:stop_limit] - rest_z)
        quiet = (dev < o.threshold) & (speed < v_rest)
        # still windows that speed the car up: offset from the rest level in the velocity's direction
        off = c.means[2][pos:stop_limit] - rest_z
        speeding = c.still[pos:stop_limit] & (np.abs(off) > o.threshold) & (np.sign(off) == np.sign(v))
        hits = np.flatnonzero(speeding)
        sign = self._accel_sign or (float(np.sign(off[hits[0]])) if hits.size else 0.0)
        mag = np.where(speeding & (np.sign(off) == sign), np.abs(off), 0.0)
        # the hardest such stretch before each sample: a gradual jerk never doubles it at once
        before = np.maximum.accumulate(np.concatenate([[self._accel_max], mag[:-1]]))
        twice = (mag > 0) & (before > 0) & (mag > SECOND_ACCEL_RATIO * before)
        # length of the run of consecutive quiet samples ending at each index, with carry
        idx = np.arange(quiet.size)
        last_loud = np.maximum.accumulate(np.where(~quiet, idx, -1))
        count = np.where(last_loud < 0, self._still + idx + 1, idx - last_loud)
        count[~quiet] = 0
        events = {
            _END: count >= self._still_n,
            _SPEED: speed > o.max_speed,
            _STEADY: c.runlen[pos:stop_limit] >= self._confirm_flags,
            _HANDLING: dev > o.handling_accel,
            _TWICE: twice,
        }
        first = {k: int(np.argmax(e)) for k, e in events.items() if e.any()}
        kind = min(first, key=lambda k: first[k]) if first else None
        end = first[kind] + 1 if kind else quiet.size
        if kind == _HANDLING:
            end = first[kind]  # the handled samples are not part of the run
        self._cursor = c.base + pos + end
        if hits.size and hits[0] < end:
            self._accel_sign = sign
            self._accel_max = max(self._accel_max, float(np.max(mag[:end])))
        if kind == _TWICE:
            self._twice = (float(off[end - 1]), sign * float(before[end - 1]))
        if end:
            self._peak_v = max(self._peak_v, float(peak[end - 1]))
            self._v = float(v[end - 1])
            self._z_prev = float(c.z[pos + end - 1])
            self._still = int(count[end - 1])
        self._note_still(c, pos, pos + end)
        self._append(c.cols, pos, pos + end)
        if kind is not None:
            self._close(kind, out)
        elif self._buffered >= self._max_n:
            self._close(_MAX_RUN, out)
        return pos + end

    def _close(self, kind: str, out: list[Segment], note: str = '') -> None:
        o = self.options
        self.moving = False
        chunks, self._chunks = self._chunks, []
        self._buffered = 0
        at_rest = kind in (_END, _STEADY) or (
            kind == _FINISH and self._still >= min(self._still_n, round(0.25 * self.fs))
        )
        bump = self._peak_v < o.min_peak_v or not chunks
        if kind == _HANDLING:
            # handling that starts within a second of the trigger was the trigger: no run at all
            bump = bump or self._cursor - self._trigger < HANDLING_ONSET_S * self.fs
            self.handled += 1
            self._rest = None  # the sensor may sit differently afterwards: settle again
            self._joined = False
            self._dev_lo, self._dev_hi = math.inf, -math.inf
            if bump:
                self._carry_notes.append('sensor handling skipped before this run')
                return
        elif bump:
            if kind in (_END, _STEADY):
                # a bump, not a run: keep its tail as pre-roll
                self._chunks = chunks
                self._buffered = sum(ch[0].size for ch in chunks)
                self._trim_preroll()
            self._carry_notes = self._run_carried + self._carry_notes
            return
        cols = [np.concatenate([ch[i] for ch in chunks]) for i in range(len(chunks[0]))]
        notes = list(self._run_notes)
        if note:
            notes.append(note)
        if kind == _FINISH and not at_rest:
            notes.append(self._unfinished_note())
        elif kind == _SPEED:
            notes.append(
                f'velocity beyond max_speed = {o.max_speed:g} m/s: the rest level was wrong; run cut'
            )
        elif kind == _STEADY:
            notes.append(
                f'still for {o.confirm_rest_s:g} s without the velocity coming back to zero: '
                'the run did not start at rest; run cut'
            )
        elif kind == _MAX_RUN:
            notes.append(f'run cut after max_run_s = {o.max_run_s:g} s')
        elif kind == _HANDLING:
            notes.append(
                f'sensor handled (z more than {o.handling_accel:g} m/s^2 from the rest level): run cut'
            )
        elif kind == _TWICE:
            notes.append(
                f'the car speeds up a second time and harder ({self._twice[0]:+.3f} m/s^2 after '
                f"{self._twice[1]:+.3f} m/s^2 from the run's rest level: the data started during an "
                'acceleration, that level was not rest; no lift trip speeds up twice): run cut'
            )
        complete = self._trusted and at_rest and kind in (_END, _FINISH)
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
        out.append(Segment(rec, self._run_baseline, complete, self.runs, notes, at_rest, self._pre_roll))
        self.runs += 1
        if kind in (_END, _STEADY):
            # the end of this run is the pre-roll of the next one; its still stretch the new rest
            keep = min(self._pre_n, cols[0].size)
            self._chunks = [tuple(col[-keep:].copy() for col in cols)]
            self._buffered = keep
            if self._last_still_mean is not None and self._last_still >= self._cursor - self._still_n:
                self._rest = self._last_still_mean.copy()
            if kind == _STEADY:
                self._joined = False
        elif kind == _TWICE:
            # the car is in the deceleration of the trip the data joined: the next still stretch
            # after it is the rest at the end of that trip
            self._rest = None
            self._joined = False
            self._skip_still = True
            self._cut_note = 'it sped up twice: the data started during an acceleration'
            self._dev_lo, self._dev_hi = math.inf, -math.inf
        elif kind in (_SPEED, _MAX_RUN):
            self._rest = None
            self._joined = True
            self._joined_note = f'the run before was cut ({notes[-1]}): whether the car is at rest is unknown'
            self._dev_lo, self._dev_hi = math.inf, -math.inf

    def _unfinished_note(self) -> str:
        """Why a run open at the end of the data is incomplete: moving, or still at another level."""
        o = self.options
        assert self._rest is not None
        mean = self._last_still_mean  # the last still window, if it ends the data (within a smoothing)
        if mean is not None and self._last_still >= max(self._trigger, self._cursor - self._w - 1):
            offset = float(mean[2] - self._rest[2])
            if abs(offset) > o.threshold:
                held = (self._last_still_len + self._win - 1) / self.fs
                return (
                    f'recording ends with the car still for {held:.1f} s at {offset:+.3f} m/s^2 from '
                    "the run's rest level: the data started during an acceleration (that level was "
                    'not rest) or ends during one; run incomplete'
                )
        return 'recording ends while the car is moving: run incomplete'

    def _append(self, cols: list[FloatArray], start: int, stop: int) -> None:
        if stop > start:
            self._chunks.append(tuple(col[start:stop] for col in cols))
            self._buffered += stop - start

    def _trim_preroll(self) -> None:
        self._trim_to(self._pre_n)

    def _trim_to(self, keep: int) -> None:
        excess = self._buffered - max(keep, 0)
        while excess > 0 and self._chunks:
            first = self._chunks[0]
            size = first[0].size
            if size <= excess:
                self._chunks.pop(0)
                self._buffered -= size
                excess -= size
            else:
                self._chunks[0] = tuple(col[excess:] for col in first)
                self._buffered -= excess
                excess = 0


@dataclass
class _Chunk:
    """Per-sample arrays of one processed chunk."""

    cols: list[FloatArray]
    z: FloatArray
    smooth: FloatArray
    still: npt.NDArray[np.bool_]
    runlen: IntArray
    means: FloatArray
    base: int


def _cumsum0(data: FloatArray) -> FloatArray:
    """0 followed by the running sum of ``data``."""
    out = np.zeros(data.size + 1)
    np.cumsum(data, out=out[1:])
    return out


def _ffill(data: FloatArray, seed: float | None) -> FloatArray:
    """Non-finite values replaced by the previous finite one (or seed, or the first finite one)."""
    bad = ~np.isfinite(data)
    if not bad.any():
        return data
    idx = np.where(bad, -1, np.arange(data.size))
    np.maximum.accumulate(idx, out=idx)
    good = data[~bad]
    fill = seed if seed is not None and math.isfinite(seed) else (float(good[0]) if good.size else 0.0)
    return np.where(idx >= 0, data[np.maximum(idx, 0)], fill)
