"""Zero-crossing peak-to-peak statistics."""

from __future__ import annotations

import numpy as np
import pytest

from hsehv_analysis.iso.vibration import HalfCycles, half_cycle_peaks, nearest_rank, peak_to_peak
from hsehv_analysis.iso.weighting import analog_response, apply_exact


def test_nearest_rank() -> None:
    values = np.arange(1, 21, dtype=float)
    assert nearest_rank(values) == 19.0  # ceil(0.95 * 20) = 19th value
    assert nearest_rank(np.arange(1, 101, dtype=float)) == 95.0
    assert np.isnan(nearest_rank([]))


def test_half_cycles_drop_edges() -> None:
    data = np.array([0.5, 1.0, -2.0, -1.0, 3.0, -0.5, -4.0, 1.0])
    peaks, _ = half_cycle_peaks(data)
    assert peaks.tolist() == [1.0, 2.0, 3.0, 4.0, 1.0]
    res = peak_to_peak(data, 1.0)
    # First and last half-cycle dropped: peaks 2, 3, 4 -> pp 5, 7.
    assert res.n == 2
    assert res.max_pkpk == 7.0


@pytest.mark.parametrize(
    'name,freq,fs',
    [('Wd', 1.0, 256.0), ('Wd', 3.7, 256.0), ('Wk', 6.0, 256.0), ('Wk', 10.0, 512.0)],
)
def test_sine_gives_twice_weighted_amplitude(name: str, freq: float, fs: float) -> None:
    amp = 0.08
    t = np.arange(int(40 * fs)) / fs
    w = apply_exact(amp * np.sin(2 * np.pi * freq * t + 0.2), fs, name)
    res = peak_to_peak(w[int(10 * fs) : int(30 * fs)], fs)
    expect = 2 * amp * abs(analog_response(freq, name))
    assert res.max_pkpk == pytest.approx(expect, rel=5e-3)
    assert res.a95 == pytest.approx(expect, rel=5e-3)
    assert res.n == pytest.approx(2 * freq * 20, abs=3)


def test_burst_in_noise() -> None:
    fs = 512.0
    rng = np.random.default_rng(3)
    t = np.arange(int(30 * fs)) / fs
    # A 4 Hz burst with a 1.5 s Hann envelope centred at 15.5 s (a hard onset would ring the filter).
    env = np.where(np.abs(t - 15.5) < 0.75, np.cos(np.pi * (t - 15.5) / 1.5) ** 2, 0.0)
    x = 0.002 * rng.standard_normal(t.size) + env * 0.1 * np.sin(2 * np.pi * 4 * t)
    w = apply_exact(x, fs, 'Wd')
    res = peak_to_peak(w[int(8 * fs) : int(24 * fs)], fs)
    expect = 2 * 0.1 * abs(analog_response(4.0, 'Wd'))
    assert res.max_pkpk == pytest.approx(expect, rel=0.03)
    assert 15.0 <= 8 + res.max_time <= 16.0
    # The burst is a few % of the half-cycles: A95 stays at the noise level.
    assert res.a95 < 0.5 * res.max_pkpk
    assert res.n > 100


def test_hysteresis_merges_small_half_cycles() -> None:
    t = np.arange(1000) / 100.0
    clean = np.sin(2 * np.pi * t + 0.1)
    glitched = clean.copy()
    glitched[25::100] = -0.01  # a tiny spurious sign change inside every positive half-cycle
    ref = peak_to_peak(clean, 100.0)
    off = peak_to_peak(glitched, 100.0)
    on = peak_to_peak(glitched, 100.0, hysteresis=0.1)
    assert off.n > ref.n
    assert ref.n - 1 <= on.n <= ref.n  # the tiny last half-cycle may drop too
    assert on.max_pkpk == pytest.approx(ref.max_pkpk)


def test_half_cycle_peak_indices_are_each_half_cycles_first_maximum() -> None:
    """The vectorised indices equal argmax per half-cycle, ties and zeros included."""
    rng = np.random.default_rng(4)
    for n in (1, 2, 7, 500, 4000):
        data = np.round(rng.standard_normal(n) * 3) / 3  # many ties and exact zeros
        peaks, where = half_cycle_peaks(data)
        sign = data >= 0
        starts = np.concatenate([[0], np.flatnonzero(sign[1:] != sign[:-1]) + 1])
        ends = np.append(starts[1:], n)
        expect = [s + int(np.argmax(np.abs(data[s:e]))) for s, e in zip(starts, ends)]
        np.testing.assert_array_equal(where, expect)
        np.testing.assert_array_equal(peaks, np.abs(data[expect]))


@pytest.mark.parametrize('hysteresis', [0.0, 0.05])
def test_windows_of_shared_half_cycles_equal_each_window_split_again(hysteresis: float) -> None:
    """HalfCycles.window is peak_to_peak of the window's own samples, bit for bit, for every window:
    ties, exact zeros, a sign change on the window's first or last sample, windows with fewer than
    two inner half-cycles, empty ones and ones past the end."""
    rng = np.random.default_rng(3)
    fs = 512.0
    data = np.round(apply_exact(rng.standard_normal(6000), fs, 'Wd'), 2)  # rounded: ties and zeros
    data[1000:1040] = 0.0
    cycles = HalfCycles(data, hysteresis=hysteresis)
    changes = np.flatnonzero((data[1:] >= 0) != (data[:-1] >= 0)) + 1
    windows = [(int(a), int(b)) for a, b in rng.integers(0, data.size, size=(300, 2))]
    windows += [(int(c), int(c) + 400) for c in changes[:20]] + [
        (int(c) - 400, int(c)) for c in changes[40:60]
    ]
    windows += [(int(c) - 1, int(c)) for c in changes[:10]] + [
        (500, 500),
        (900, 899),
        (5000, 7000),
        (0, 5999),
    ]
    for i1, i2 in windows:
        expect = peak_to_peak(data[i1 : i2 + 1], fs, hysteresis=hysteresis)
        got = cycles.window(i1, i2, fs)
        assert repr(got) == repr(expect), (i1, i2)


def test_windows_of_a_signal_with_nan_are_split_again() -> None:
    data = np.sin(np.arange(4000) / 7.0)
    data[1500] = np.nan
    cycles = HalfCycles(data)
    for i1, i2 in [(100, 3000), (1600, 3900), (0, 1400)]:
        assert repr(cycles.window(i1, i2, 256.0)) == repr(peak_to_peak(data[i1 : i2 + 1], 256.0))
