"""Sound-level metrics."""

from __future__ import annotations

import numpy as np
import pytest

from hsehv_analysis.iso.sound import sound_levels


def test_levels() -> None:
    s = sound_levels([60.0, 60.0, 70.0, 60.0])
    assert s.lpa_max == 70.0
    assert s.lpa_eq == pytest.approx(10 * np.log10((3 * 1e6 + 1e7) / 4))
    assert np.isnan(sound_levels([]).lpa_max)


def test_evimp1_without_sound_reports_no_level_not_0_dba(tmp_path):
    """An EVIMP1 export written without a sound channel holds noise 0: that is no measurement."""
    from hsehv_analysis.iso.analysis import analyse
    from hsehv_analysis.recordings.eva import read_evimp1, write_evimp1
    from hsehv_analysis.recordings.synthetic import trip

    rec = trip(fs=256.0).recording
    assert rec.sound is None
    path = tmp_path / 'nosound.txt'
    write_evimp1(path, rec)
    runs = analyse(read_evimp1(path))
    assert runs and runs[0].sound is None
    assert any('no sound level' in w for w in runs[0].warnings)
