"""The ride case says whether the joints its diagnosis found are joints of the rail (no ROS)."""

from __future__ import annotations

import numpy as np

from hsehv_bringup.ride_case import _joints_line, joints_off_rail

RAIL = {'joint_spacing_m': 5.0}


def test_found_joints_are_matched_to_the_rail_joints() -> None:
    true = np.arange(0.0, 300.0, 5.0) + 0.01
    assert joints_off_rail([14.957, 29.944, 100.3], true) == []
    assert joints_off_rail([14.957, 32.5], true) == [32.5]
    assert joints_off_rail([7.0], np.array([])) == [7.0]


def test_the_report_says_all_found_are_joints_or_names_those_that_are_not() -> None:
    """(was: before 2 and after 18 joints listed, nothing said of what they are)"""
    ok = _joints_line({'joints_found_off_rail_m': []}, {'joints_found_off_rail_m': []}, RAIL)
    assert 'Every joint found lies within 0.5 m of a joint of the rail' in ok
    assert 'a changed guide changes how many it finds' in ok
    bad = _joints_line({'joints_found_off_rail_m': []}, {'joints_found_off_rail_m': [32.5]}, RAIL)
    assert 'after: 1 found more than 0.5 m from any joint of the rail ([32.5] m)' in bad
    assert 'Every joint' not in bad
