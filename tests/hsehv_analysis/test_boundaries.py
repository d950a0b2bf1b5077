"""Boundary placement on synthetic S-curve trips."""

from __future__ import annotations

import pytest

from hsehv_analysis.errors import ConfigError
from hsehv_analysis.iso.analysis import AnalysisOptions, analyse
from hsehv_analysis.iso.boundaries import BoundaryOptions
from hsehv_analysis.recordings.synthetic import trip


@pytest.mark.parametrize('v', [2.5, -4.0])
def test_jerk_mode_within_20_ms(v: float) -> None:
    tr = trip(v=v, a=1.0, j=1.0, z_amp=0.01, z_freq=8.0, fs=512.0)
    run = analyse(tr.recording, AnalysisOptions(boundaries=BoundaryOptions(mode='jerk')))[0]
    for got, want in zip(run.boundaries.times, tr.boundaries):
        assert got == pytest.approx(want, abs=0.02)
    assert run.boundaries.mode == 'jerk'


def test_plateau_mode_inner_boundaries_in_the_jerk_phase() -> None:
    tr = trip(v=2.5, a=1.0, j=1.0)
    run = analyse(tr.recording)[0]
    b = run.boundaries
    assert b.mode == 'velocity_plateau'
    assert b.times[0] == pytest.approx(tr.boundaries[0], abs=0.02)
    assert b.times[3] == pytest.approx(tr.boundaries[3], abs=0.02)
    tj = 1.0
    assert tr.boundaries[1] - tj < b.times[1] < tr.boundaries[1]
    assert tr.boundaries[2] < b.times[2] < tr.boundaries[2] + tj


def test_distance_and_manual_modes() -> None:
    tr = trip(v=2.5, a=1.0, j=1.0)
    run = analyse(
        tr.recording, AnalysisOptions(boundaries=BoundaryOptions(mode='distance', distance_fraction=0.25))
    )[0]
    t0, t1, t2, t3 = run.boundaries.times
    assert t0 < t1 < t2 < t3
    manual = (5.0, 9.0, 15.0, 20.0)
    run = analyse(tr.recording, AnalysisOptions(boundaries=BoundaryOptions(mode='manual', manual=manual)))[0]
    assert run.boundaries.times == pytest.approx(manual, abs=1 / 512)


def test_bad_options() -> None:
    with pytest.raises(ConfigError):
        BoundaryOptions(mode='magic')
    with pytest.raises(ConfigError):
        BoundaryOptions(mode='manual', manual=(3.0, 2.0, 1.0, 0.0))
