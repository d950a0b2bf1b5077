"""Sound-level metrics."""

from __future__ import annotations

import numpy as np
import pytest

from hsehv_analysis.sound import sound_levels


def test_levels() -> None:
    s = sound_levels([60.0, 60.0, 70.0, 60.0])
    assert s.lpa_max == 70.0
    assert s.lpa_eq == pytest.approx(10 * np.log10((3 * 1e6 + 1e7) / 4))
    assert np.isnan(sound_levels([]).lpa_max)
