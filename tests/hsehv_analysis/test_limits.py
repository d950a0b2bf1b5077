"""Limit presets and verdicts."""

from __future__ import annotations

from pathlib import Path

import pytest

from hsehv_analysis import MG
from hsehv_analysis.errors import ConfigError
from hsehv_analysis.iso.analysis import AnalysisOptions, analyse
from hsehv_analysis.iso.limits import evaluate, get_preset, load_presets
from hsehv_analysis.recordings.synthetic import trip


def test_presets() -> None:
    presets = load_presets()
    assert {'oem_app', 'gb_t_10058', 'paper'} <= set(presets)
    assert not presets['gb_t_10058'].verified
    oem = {lim.metric: lim.value for lim in presets['oem_app'].limits}
    assert oem['z.max_peak_to_peak'] == pytest.approx(15 * MG)


def test_no_default_verdict_and_chosen_preset() -> None:
    tr = trip(y_amp=0.2)
    run = analyse(tr.recording)[0]
    assert run.verdicts == [] and run.limit_preset == ''
    run = analyse(tr.recording, AnalysisOptions(limits='paper'))[0]
    assert run.limit_preset == 'paper'
    verdict = {v.metric: v.passed for v in run.verdicts}
    assert verdict['y.max_peak_to_peak'] is (run.vibration['y'].pp.max_pkpk <= 0.25)
    run = analyse(tr.recording, AnalysisOptions(limits='gb_t_10058'))[0]
    assert any('unverified' in w for w in run.warnings)


def test_custom_yaml(tmp_path: Path) -> None:
    path = tmp_path / 'mine.yaml'
    path.write_text('limits:\n  y.max_peak_to_peak: {value: 1, unit: mg}\n  lpa_max: 40\n')
    preset = get_preset(str(path))
    verdicts = evaluate(preset, {'y.max_peak_to_peak': 2 * MG, 'lpa_max': float('nan')})
    assert [(v.metric, v.passed) for v in verdicts] == [('y.max_peak_to_peak', False)]
    path.write_text('limits:\n  bogus: 1\n')
    with pytest.raises(ConfigError):
        get_preset(str(path))


def test_the_text_report_gives_each_verdict_its_value_and_limit() -> None:
    """(was: "oem_app: y.max_peak_to_peak  FAIL", with neither the value nor the limit)"""
    from hsehv_analysis.iso.report import text_table

    run = analyse(trip(seed=1).recording, AnalysisOptions(limits='oem_app'))[0]
    text = text_table([run])
    y = next(v for v in run.verdicts if v.metric == 'y.max_peak_to_peak')
    row = next(ln for ln in text.splitlines() if 'oem_app: y.max_peak_to_peak' in ln)
    verdict = 'pass' if y.passed else 'FAIL'
    assert f'{verdict}: {y.value / MG:.2f} mg {"<=" if y.passed else ">"} 10 mg' in row, row
