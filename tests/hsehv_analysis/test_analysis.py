"""Warnings and input repair of the analysis."""

from __future__ import annotations

import numpy as np
import pytest

from hsehv_analysis.errors import NoRunError, RecordingError
from hsehv_analysis.iso.analysis import AnalysisOptions, analyse
from hsehv_analysis.recordings.recording import Recording
from hsehv_analysis.recordings.synthetic import trip


def test_warnings_low_rate_irregular_nonfinite_clipping() -> None:
    tr = trip(fs=200.0, cruise=1.0)
    r = tr.recording
    rng = np.random.default_rng(1)
    t = r.times + rng.uniform(-0.3, 0.3, r.times.size) / 200.0
    z = r.z.copy()
    z[1500] = np.nan
    y = r.y.copy()
    y[2000:2010] = y[2000:2010].max() + 0.5
    run = analyse(Recording(t, r.x, y, z, source='w'))[0]
    text = ' '.join(run.warnings)
    assert 'below 256 Hz' in text
    assert 'irregular timestamps' in text
    assert 'non-finite' in text
    assert 'clipping on y' in text
    assert 'short constant-speed region' in text
    assert 'N = ' in text


def test_clean_trip_has_no_warnings() -> None:
    assert analyse(trip().recording)[0].warnings == []


def test_digital_weighting_close_to_exact() -> None:
    rec = trip(fs=512.0).recording
    ex = analyse(rec)[0]
    dg = analyse(rec, AnalysisOptions(weighting_method='digital'))[0]
    assert dg.vibration['y'].pp.max_pkpk == pytest.approx(ex.vibration['y'].pp.max_pkpk, rel=0.03)


def test_no_run_and_empty() -> None:
    t = np.arange(5000) / 256.0
    with pytest.raises(NoRunError):
        analyse(Recording(t, 0 * t, 0 * t, 0.001 * np.sin(t), source='still'))
    with pytest.raises(RecordingError):
        analyse(Recording(np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(0)))
