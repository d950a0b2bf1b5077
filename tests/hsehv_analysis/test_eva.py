"""EVIMP1 reading/writing and the golden EVA-625 recording."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hsehv_analysis import MG
from hsehv_analysis.errors import RecordingError, UnsupportedFormatError
from hsehv_analysis.iso.analysis import analyse
from hsehv_analysis.recordings.eva import read_evimp1, write_evimp1
from hsehv_analysis.recordings.synthetic import trip


def test_golden_recording_matches_the_eva_report(golden_path: Path) -> None:
    rec = read_evimp1(golden_path)
    assert rec.sample_rate == 256.0
    assert len(rec) == 6988
    runs = analyse(rec)
    assert len(runs) == 1
    run = runs[0]
    vib = {a: r.pp.max_pkpk / MG for a, r in run.vibration.items()}
    assert vib['x'] == pytest.approx(8.2, rel=0.04)
    assert vib['y'] == pytest.approx(12.9, rel=0.04)
    assert vib['z'] == pytest.approx(22.2, rel=0.04)
    assert run.motion.v_max == pytest.approx(1.5, abs=0.05)
    assert run.sound is not None
    assert run.sound.lpa_max == pytest.approx(71.7, abs=0.2)
    # A95 is lower than the maximum, as the README says.
    assert all(r.pp.a95 < r.pp.max_pkpk for r in run.vibration.values())
    assert run.boundaries.mode == 'velocity_plateau'


def test_write_read_round_trip(tmp_path: Path) -> None:
    tr = trip(fs=256.0, sound=True)
    path = tmp_path / 'trip.txt'
    write_evimp1(path, tr.recording)
    back = read_evimp1(path)
    assert back.sample_rate == 256.0
    assert np.allclose(back.z, tr.recording.z, atol=1e-5 * MG * 1e3)
    assert back.sound is not None


@pytest.mark.parametrize(
    'text,error',
    [
        ('', UnsupportedFormatError),
        ('EVIMP1\n', RecordingError),
        ('EVIMP1\nfast\n1 2 3 4\n', RecordingError),
        ('EVIMP1\n256\n', RecordingError),
        ('EVIMP1\n256\n1 2 3 4\n1 2 x 4\n', RecordingError),
        ('EVIMP1\n256\n1 2\n3 4\n', RecordingError),
    ],
)
def test_bad_files(tmp_path: Path, text: str, error: type[Exception]) -> None:
    path = tmp_path / 'bad.txt'
    path.write_text(text)
    with pytest.raises(error):
        read_evimp1(path)
