"""Wd/Wk weighting against the ISO 8041-1 Annex B design goals."""

from __future__ import annotations

import numpy as np
import pytest

from hsehv_analysis.iso.weighting import (
    Biquads,
    analog_response,
    apply_exact,
    digital_response,
    motion_lowpass,
)

FREQ = np.array([0.1, 0.2512, 0.5012, 1.0, 1.995, 3.981, 6.310, 10.0, 15.85, 31.62, 63.10, 100.0])
TABLE = {
    'Wd': [0.06242, 0.3682, 0.854, 1.011, 0.8913, 0.5143, 0.3226, 0.2017, 0.1266, 0.06299, 0.02946, 0.01414],
    'Wk': [0.03121, 0.1832, 0.4188, 0.4825, 0.5308, 0.9648, 1.054, 0.9884, 0.7743, 0.4031, 0.1857, 0.08873],
}


@pytest.mark.parametrize('name', ['Wd', 'Wk'])
def test_exact_form_matches_annex_b(name: str) -> None:
    err = np.abs(np.abs(analog_response(FREQ, name)) / TABLE[name] - 1)
    assert err.max() <= 1e-3, err


@pytest.mark.parametrize('fs', [256.0, 512.0, 1000.0])
@pytest.mark.parametrize('name', ['Wd', 'Wk'])
def test_digital_form_within_half_percent_to_16_hz(name: str, fs: float) -> None:
    band = FREQ <= 16
    err = np.abs(np.abs(digital_response(name, fs, FREQ[band])) / np.array(TABLE[name])[band] - 1)
    assert err.max() <= 5e-3, err


@pytest.mark.parametrize('name,freq', [('Wd', 1.0), ('Wk', 6.31)])
def test_exact_application_of_a_sine(name: str, freq: float) -> None:
    fs = 256.0
    t = np.arange(int(40 * fs)) / fs
    x = 0.1 * np.sin(2 * np.pi * freq * t)
    y = apply_exact(x, fs, name)
    mid = slice(int(15 * fs), int(25 * fs))
    amp = np.sqrt(2) * np.std(y[mid])
    assert amp == pytest.approx(0.1 * abs(analog_response(freq, name)), rel=2e-3)


def test_live_cascade_settles_to_exact_amplitude() -> None:
    fs = 512.0
    t = np.arange(int(30 * fs)) / fs
    x = 0.2 * np.sin(2 * np.pi * 2.0 * t)
    filt = Biquads.weighting('Wk', fs)
    y = np.concatenate([filt(c) for c in np.array_split(x, 37)])
    tail = y[int(20 * fs) :]
    assert np.sqrt(2) * np.std(tail) == pytest.approx(0.2 * abs(analog_response(2.0, 'Wk')), rel=5e-3)


def test_motion_lowpass_keeps_ramps_and_removes_vibration() -> None:
    fs = 512.0
    t = np.arange(int(10 * fs)) / fs
    ramp = np.clip(t - 2, 0, 3)
    out = motion_lowpass(ramp + 0.1 * np.sin(2 * np.pi * 40 * t), fs)
    mid = (t > 3) & (t < 4.5)
    assert np.max(np.abs(out[mid] - ramp[mid])) < 2e-3


def test_motion_lowpass_designs_its_filter_once_per_rate(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every run of a recording is low-passed at the same rate: the Butterworth design (2 ms, a sixth of
    a run's analysis) is made once, and the filter is the one scipy designs."""
    from scipy import signal

    from hsehv_analysis.iso import weighting

    fs = 512.0 + 1e-3  # a rate no other test has used
    want = signal.butter(2, weighting.MOTION_CUTOFF_HZ, btype='low', fs=fs, output='sos')
    calls = []
    real = signal.butter
    monkeypatch.setattr(signal, 'butter', lambda *a, **k: calls.append(a) or real(*a, **k))
    x = np.sin(np.arange(4000) / 50.0)
    first = weighting.motion_lowpass(x, fs)
    for _ in range(3):
        assert np.array_equal(weighting.motion_lowpass(x, fs), first)
    assert len(calls) <= 1
    sos = weighting.motion_sos(fs)
    assert np.array_equal(sos, want)
    sos[0, 0] = 99.0  # the caller's copy
    assert np.array_equal(weighting.motion_sos(fs), want)
