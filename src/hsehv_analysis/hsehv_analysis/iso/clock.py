"""The stream clock: keeps a live stream's integer-nanosecond stamps on one clock (:class:`StreamClock`)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from hsehv_analysis.errors import ConfigError

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


class StreamClock:
    """Keeps a live stream on one clock: drops samples far from it, takes a real time jump.

    Stamps are integer nanoseconds. A sample is on the clock when it follows the last accepted
    stamp by more than 0 and at most ``jump_s``; one going back by less than that is out of order
    (dropped). Any other sample (a stamp like sec = 2^31 - 1, or from a block with a huge dt) is
    held back as a candidate: when at least ``confirm_n`` candidates spanning at least
    ``confirm_s`` follow each other on a clock of their own, that clock is taken (a real time jump,
    or the stream's start) and the candidates are released; when a sample on the old clock comes
    first, they were outliers and are dropped. So one bad sample can never move the clock, and the
    stream's first samples are confirmed the same way.

    ``keep_late``: a sample going back by at most ``jump_s`` (or repeating a stamp) is passed on
    instead of dropped, for a file whose rows are sorted afterwards; only far samples are dropped.
    """

    def __init__(
        self, *, jump_s: float = 1.0, confirm_n: int = 8, confirm_s: float = 0.05, keep_late: bool = False
    ) -> None:
        """Set the jump threshold [s], what confirms a new clock (samples, span [s]), keep_late."""
        if not (jump_s > 0 and confirm_n >= 1 and confirm_s >= 0):
            msg = 'jump_s must be > 0, confirm_n >= 1, confirm_s >= 0'
            raise ConfigError(msg)
        self.jump_ns = int(jump_s * 1e9)
        self.confirm_n = int(confirm_n)
        self.confirm_ns = int(confirm_s * 1e9)
        self.keep_late = keep_late
        self.last: int | None = None
        """Last accepted stamp [ns]."""
        self.out_of_order = 0
        """Samples dropped because they went back in time or repeated a stamp [1]."""
        self.far = 0
        """Samples dropped because they were far from the stream's clock [1]."""
        self.jumps = 0
        """New clocks taken after the first one [1]."""
        self._cand_t: list[int] = []
        self._cand_rows: list[FloatArray] = []

    @property
    def dropped(self) -> int:
        """All samples dropped so far [1]."""
        return self.out_of_order + self.far

    @property
    def pending(self) -> int:
        """Samples held back as candidates of a new clock [1]."""
        return len(self._cand_t)

    def finish(self) -> int:
        """End of the stream: drop the candidates still held back (never confirmed); their count."""
        n = len(self._cand_t)
        self.far += n
        self._cand_t, self._cand_rows = [], []
        return n

    _BLOCK = 4096
    """Samples checked at once for a clean stretch (vectorised); anomalies go one by one."""

    def push(self, stamps: npt.ArrayLike, rows: npt.ArrayLike) -> tuple[IntArray, FloatArray]:
        """Return the samples taken from this batch (stamps [ns], rows), in order."""
        t = np.asarray(stamps, dtype=np.int64)
        data = np.asarray(rows, dtype=np.float64)
        if t.size == 0:
            return t, data
        parts_t: list[IntArray] = []
        parts_rows: list[FloatArray] = []
        i = 0
        while i < t.size:
            k = self._clean(t[i : i + self._BLOCK])
            if k:
                parts_t.append(t[i : i + k])
                parts_rows.append(data[i : i + k])
                i += k
                continue
            got_t, got_rows = self._one(int(t[i]), data[i])
            if got_t:
                parts_t.append(np.asarray(got_t, dtype=np.int64))
                parts_rows.append(np.asarray(got_rows))
            i += 1
        if not parts_t:
            return np.zeros(0, dtype=np.int64), np.zeros((0, *data.shape[1:]))
        if len(parts_t) == 1:
            return parts_t[0], parts_rows[0]
        return np.concatenate(parts_t), np.concatenate(parts_rows)

    def _clean(self, block: IntArray) -> int:
        """Take the leading samples of ``block`` that are on the clock at once; how many."""
        if self._cand_t:
            return 0
        if self.last is None:
            # The stream's start: a forward stretch long enough to confirm a clock of its own.
            steps = np.diff(block)
            bad = np.flatnonzero((steps <= 0) | (steps > self.jump_ns))
            k = int(bad[0]) + 1 if bad.size else int(block.size)
            if k < self.confirm_n or int(block[k - 1] - block[0]) < self.confirm_ns:
                return 0
            self.last = int(block[k - 1])
            return k
        if self.keep_late:  # within jump_s of the latest stamp before it, either way
            ahead = np.maximum.accumulate(np.concatenate([[self.last], block]))[:-1]
            ok = np.abs(block - ahead) <= self.jump_ns
        else:
            steps = np.diff(block, prepend=self.last)
            ok = (steps > 0) & (steps <= self.jump_ns)
        bad = np.flatnonzero(~ok)
        k = int(bad[0]) if bad.size else int(block.size)
        if k:
            self.last = max(self.last, int(block[:k].max()))
        return k

    def _one(self, s: int, row: FloatArray) -> tuple[list[int], list[FloatArray]]:
        """One sample that is not plainly on the clock; the samples it releases."""
        if self.last is not None:
            d = s - self.last
            if 0 < d <= self.jump_ns:
                if self._cand_t:
                    self.far += len(self._cand_t)
                    self._cand_t, self._cand_rows = [], []
                self.last = s
                return [s], [row]
            if -self.jump_ns <= d <= 0:
                if self.keep_late and not self._cand_t:
                    return [s], [row]
                self.out_of_order += 1
                return [], []
        if self._cand_t:
            d = s - self._cand_t[-1]
            if not 0 < d <= self.jump_ns:
                if -self.jump_ns <= d <= 0:
                    self.out_of_order += 1
                    return [], []
                self.far += len(self._cand_t)
                self._cand_t, self._cand_rows = [], []
        self._cand_t.append(s)
        self._cand_rows.append(row)
        if len(self._cand_t) >= self.confirm_n and self._cand_t[-1] - self._cand_t[0] >= self.confirm_ns:
            if self.last is not None:
                self.jumps += 1
            out_t, out_rows = self._cand_t, self._cand_rows
            self.last = out_t[-1]
            self._cand_t, self._cand_rows = [], []
            return out_t, out_rows
        return [], []
