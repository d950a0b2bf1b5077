"""Motion metrics of synthetic trips."""

from __future__ import annotations

import numpy as np
import pytest

from hsehv_analysis.iso.analysis import analyse
from hsehv_analysis.iso.motion import lsq_slope
from hsehv_analysis.recordings.synthetic import trip


def test_lsq_slope_of_a_line() -> None:
    fs = 100.0
    t = np.arange(500) / fs
    slope = lsq_slope(3.0 * t + 1.0, fs)
    assert np.nanmax(np.abs(slope - 3.0)) < 1e-9
    assert np.isnan(slope[0])


@pytest.mark.parametrize('v,a,j', [(2.5, 1.0, 1.0), (-6.0, 1.2, 0.8)])
def test_s_curve_metrics(v: float, a: float, j: float) -> None:
    tr = trip(v=v, a=a, j=j, z_amp=0.01, z_freq=8.0)
    m = analyse(tr.recording)[0].motion
    assert m.jerk_max == pytest.approx(j, rel=0.02)
    assert m.v_max == pytest.approx(abs(v), rel=0.005)
    assert m.a_max == pytest.approx(a, rel=0.02)
    assert m.d_max == pytest.approx(a, rel=0.02)
    assert m.distance == pytest.approx(tr.distance, rel=0.005)
    assert m.direction == (1 if v > 0 else -1)
    assert m.duration == pytest.approx(tr.boundaries[3] - tr.boundaries[0], abs=0.04)
