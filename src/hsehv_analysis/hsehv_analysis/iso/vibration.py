"""Zero-crossing peak-to-peak statistics of a weighted vibration signal (ISO 18738-1)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


@dataclass
class PeakToPeak:
    """Peak-to-peak statistics of one axis [m/s^2]."""

    max_pkpk: float
    a95: float
    n: int
    max_time: float
    """Time of the later of the two peaks of the maximum, relative to the signal's first sample [s]."""


def nearest_rank(values: npt.ArrayLike, percent: float = 95.0) -> float:
    """Return the nearest-rank percentile: sorted(values)[ceil(p/100 N) - 1]; NaN when empty."""
    arr = np.sort(np.asarray(values, dtype=np.float64))
    if arr.size == 0:
        return math.nan
    rank = max(1, math.ceil(percent / 100.0 * arr.size))
    return float(arr[rank - 1])


def _starts(data: FloatArray) -> npt.NDArray[np.int64]:
    """The first sample of every half-cycle: 0 and every sign change (zero counts as positive)."""
    sign = data >= 0
    return np.concatenate([[0], np.nonzero(sign[1:] != sign[:-1])[0] + 1])


def half_cycle_peaks(
    data: FloatArray, hysteresis: float = 0.0, *, starts: npt.NDArray[np.int64] | None = None
) -> tuple[FloatArray, npt.NDArray[np.int64]]:
    """Split at sign changes; return each half-cycle's max |a| and its sample index.

    Zero counts as positive. With ``hysteresis`` > 0 (an option; ISO 18738-1 is not known to
    specify one) half-cycles whose peak stays below it are merged into their neighbours.
    ``starts``: the half-cycles' first samples (:func:`_starts` of ``data``), if the caller has them.
    """
    if data.size == 0:
        return np.zeros(0), np.zeros(0, dtype=np.int64)
    sign = data >= 0
    starts = _starts(data) if starts is None else starts
    mag = np.abs(data)
    peaks = np.maximum.reduceat(mag, starts)
    ends = np.concatenate([starts[1:], [data.size]])
    # Index of each half-cycle's first maximum (argmax per half-cycle), without a Python loop.
    seg = np.repeat(np.arange(starts.size), ends - starts)
    at = np.flatnonzero(mag == peaks[seg])
    first = np.concatenate([[True], seg[at][1:] != seg[at][:-1]]) if at.size else np.zeros(0, bool)
    where = at[first].astype(np.int64)
    if where.size != starts.size:  # a NaN in the signal: argmax per half-cycle as numpy defines it
        where = np.array([s + int(np.argmax(mag[s:e])) for s, e in zip(starts, ends)], dtype=np.int64)
    if hysteresis > 0 and peaks.size:
        keep = peaks >= hysteresis
        peaks, where, signs = peaks[keep], where[keep], sign[where[keep]]
        if peaks.size:
            # Merge neighbours of equal sign left after dropping small half-cycles.
            group = np.concatenate([[0], np.cumsum(signs[1:] != signs[:-1])])
            merged = np.zeros(group[-1] + 1)
            np.maximum.at(merged, group, peaks)
            idx = np.zeros(group[-1] + 1, dtype=np.int64)
            for g, p, w in zip(group, peaks, where):
                if p >= merged[g]:
                    idx[g] = w
            peaks, where = merged, idx
    return peaks, where


class HalfCycles:
    """The half-cycles of one whole weighted signal, from which the peak-to-peak statistics of any of
    its windows are taken without splitting the window again.

    A window's inner half-cycles (its first and last are cut by it and dropped) are the signal's
    half-cycles that start after the window's first sample and end at or before its last: the same
    samples, so the same peaks and the same first maximum. :meth:`window` therefore returns exactly
    what :func:`peak_to_peak` returns for the window's samples. That holds for finite signals without
    hysteresis (which merges neighbours and so depends on the window's edges); otherwise
    :meth:`window` computes the window as :func:`peak_to_peak` does.
    """

    def __init__(self, data: npt.ArrayLike, *, hysteresis: float = 0.0) -> None:
        self.data = np.asarray(data, dtype=np.float64)
        self.hysteresis = hysteresis
        self.shared = hysteresis <= 0 and bool(np.all(np.isfinite(self.data)))
        if self.shared:
            self.starts = _starts(self.data)
            self.peaks, self.where = half_cycle_peaks(self.data, starts=self.starts)

    def window(self, i1: int, i2: int, fs: float) -> PeakToPeak:
        """:func:`peak_to_peak` of ``data[i1 : i2 + 1]``."""
        if not self.shared:
            return peak_to_peak(self.data[i1 : i2 + 1], fs, hysteresis=self.hysteresis)
        # inner half-cycles k: starts[k] > i1 and starts[k + 1] <= i2 (a sign change inside the window)
        lo = int(np.searchsorted(self.starts, i1, side='right'))
        # the last start <= i2 ends the last inner half-cycle
        hi = int(np.searchsorted(self.starts, i2, side='right')) - 1
        peaks, where = self.peaks[lo:hi], self.where[lo:hi] - i1
        return _from_peaks(peaks, where, fs)


def _from_peaks(peaks: FloatArray, where: npt.NDArray[np.int64], fs: float) -> PeakToPeak:
    """The statistics of a window's inner half-cycles (their peaks and the peaks' sample indices)."""
    if peaks.size < 2:
        return PeakToPeak(math.nan, math.nan, 0, math.nan)
    pp = peaks[:-1] + peaks[1:]
    k = int(np.argmax(pp))
    return PeakToPeak(float(pp[k]), nearest_rank(pp), int(pp.size), float(where[k + 1]) / fs)


def peak_to_peak(data: npt.ArrayLike, fs: float, *, hysteresis: float = 0.0) -> PeakToPeak:
    """Return max peak-to-peak, A95 (nearest rank) and N of a weighted signal window.

    The first and last half-cycles (cut by the window) are dropped; pp_k = peak_k + peak_k+1.
    """
    arr = np.asarray(data, dtype=np.float64)
    peaks, where = half_cycle_peaks(arr, hysteresis)
    return _from_peaks(peaks[1:-1], where[1:-1], fs)
