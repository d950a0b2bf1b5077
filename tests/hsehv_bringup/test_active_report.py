"""The active case's report says where its controllers' car came from (no ROS: the summary only)."""

from __future__ import annotations

import pytest

from hsehv_bringup.active_case import report_section


def _summary(source: str) -> dict:
    row = {
        'a95_mg': 5.0,
        'max_pkpk_mg': 9.0,
        'cycles': 4,
        'force_peak_n': 0.0,
        'force_rms_n': 0.0,
        'round_trips_per_s': 900.0,
        'a95_reduction': 0.0,
    }
    return {
        'table': {'none': row, 'lqr': {**row, 'a95_mg': 2.0, 'a95_reduction': 0.6, 'force_peak_n': 120.0}},
        'design': {'m': 1535.0, 'J': 8090.0, 'k': 98800.0, 'c': 1040.0, 'l1': 2.8, 'l2': 3.7},
        'design_source': source,
        'section_m': [80.0, 108.0],
        'speed_m_s': 7.0,
        'figures': [],
        'bags': ['active/none', 'active/lqr'],
        'rail_map': '',
    }


def test_designed_for_the_identified_car_says_so() -> None:
    text = report_section(_summary('identified'))
    assert 'designed for the identified car (k 98800 N/m, c 1040 N s/m)' in text


def test_without_a_ride_it_does_not_claim_an_identified_car() -> None:
    """``study --no-ride``: nothing identified, the car file's values (was: "designed for the
    identified car", and the ride case car named as if it had been ridden)."""
    text = report_section(_summary('car file'))
    assert 'identified car' not in text and 'Nothing was identified' in text
    assert 'the ride case car' not in text.lower()
    assert "designed for the car file's values (k 98800 N/m, c 1040 N s/m)" in text
    assert 'not a test of a controller on a car it was not designed for' in text


def test_an_unknown_design_source_is_refused() -> None:
    with pytest.raises(ValueError, match='design_source'):
        report_section(_summary('guess'))
