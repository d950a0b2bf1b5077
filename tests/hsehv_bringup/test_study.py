"""The main job in a reduced form: the whole study over real node processes, checked by its outputs."""

from __future__ import annotations

import json
import math
import subprocess

import numpy as np
import pytest

from hsehv_sim.car import KLK2, KLK2_RATED_LOAD
from hsehv_sim.frequencies import decoupled_frequencies

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def _nodes_running(marker: str) -> list[str]:
    out = subprocess.run(['ps', '-eo', 'pid,args'], capture_output=True, text=True).stdout
    return [line for line in out.splitlines() if marker in line and 'ps -eo' not in line]


def test_study_end_to_end_twice(ros_env_for, tmp_path, executable):
    study = executable('hsehv_bringup', 'study')
    out = tmp_path / 'out'
    env = dict(ros_env_for)
    res = subprocess.run(
        [str(study), '--out', str(out), '--generations', '60', '--time-scale', '2', '--travel', '70'],
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['processes_left'] == []
    assert summary['unclean_stops'] == []  # every node exited 0 on SIGINT, no traceback in its log
    assert not _nodes_running(str(out)), 'a node process outlived the study'
    # files exist and parse
    for name in ('before', 'after'):
        assert (out / 'bags' / name / 'metadata.yaml').is_file()
        assert list((out / 'bags' / name).glob('*.mcap'))
        for kind in ('live', 'bag'):
            rq = json.loads((out / 'ride_quality' / f'{name}_{kind}.json').read_text())
            assert all(
                math.isfinite(v)
                for v in (
                    rq['y']['max_peak_to_peak'],
                    rq['y']['a95_peak_to_peak'],
                    rq['v_max'],
                    rq['distance'],
                )
            )
            assert rq['v_max'] == pytest.approx(7.0, rel=0.01)  # a 70 m trip still reaches the rated 7 m/s
    for fig in ('before_after.png', 'pareto_front.png', 'trip_before_000.png', 'trip_after_000.pdf'):
        assert (out / 'figures' / fig).stat().st_size > 10_000
    report = (out / 'report.md').read_text()
    assert 'figures/pareto_front.png' in report and 'Table 4' in report
    # the paper's "after" d1 is its surrogate's prediction, said beside its own simulated value
    assert '0.184 (its surrogate; 0.179 simulated)' in report
    trips = summary['trips']
    b, a = trips['before'], trips['after']
    for row in (a, b):
        assert all(math.isfinite(v) for v in row.values() if isinstance(v, float))
        assert row['recorded_messages'] >= row['samples']
    # the optimised design beats the initial one on d1 and on the recorded trip
    assert a['d1_m_s2'] < b['d1_m_s2']
    assert a['iso_max_pkpk_y_m_s2'] < b['iso_max_pkpk_y_m_s2']
    # live and bag analyses agree
    assert a['iso_max_pkpk_y_live_m_s2'] == pytest.approx(a['iso_max_pkpk_y_m_s2'], rel=1e-6)
    # and satisfies the eq 21 frequency constraints at full load
    f1, f2 = decoupled_frequencies(
        a['k_n_m'], a['L_m'] - KLK2.l2, KLK2.l2, m=KLK2.m, J=KLK2.J, load=KLK2_RATED_LOAD
    )
    assert f1 > 2.0 and f2 > 2.0
    sweep = summary['load_sweep']
    assert [r['load_kg'] for r in sweep] == [0.0, 400.0, 800.0, 1200.0, 1600.0]
    assert np.all(np.diff([r['f1_decoupled_hz'] for r in sweep]) < 0)
    assert summary['optimisation']['r2_test'] > 0.9
    # the realistic case: a ride over a random rail with joints, diagnosed, identified, optimised
    ride = summary['ride']
    joints = ride['table']['before']['joints_found_m']
    for step in ride['rail']['large_steps_at_m']:  # the two joints of the section set off line
        assert min(abs(j - step) for j in joints) < 0.5, (step, joints)
    assert ride['identified']['k_n_m'] == pytest.approx(KLK2.k, rel=0.05)
    assert ride['identified']['c_n_s_m'] == pytest.approx(KLK2.c, rel=0.25)
    assert '(a trade-off)' in ride['optimised']['message'] and 'NOT' not in ride['optimised']['message']
    t = ride['table']
    # every joint the diagnosis found, before and after the change, is a joint of the rail
    assert t['before']['joints_found_off_rail_m'] == [] and t['after']['joints_found_off_rail_m'] == []
    assert t['after']['y_max_pkpk_mg'] < t['before']['y_max_pkpk_mg']
    assert t['after_realigned']['y_max_pkpk_mg'] < t['after']['y_max_pkpk_mg']
    for fig in (
        'ride_vibration_height.png',
        'ride_pareto_front.png',
        'ride_rail_psd.png',
        'ride_before_height.png',
    ):
        assert (out / 'figures' / fig).stat().st_size > 10_000
    assert 'A realistic case' in report
    for bag in ride['bags']:
        assert (out / bag / 'metadata.yaml').is_file()
    # the third case: the same car with active guides, in lockstep through the graph
    active = summary['active']
    t = active['table']
    assert list(t) == ['none', 'skyhook', 'lqr', 'lqr_map']
    assert active['design']['k'] == ride['identified']['k_n_m']  # designed for the identified car
    assert active['design_source'] == 'identified'
    assert t['none']['force_peak_n'] == 0.0
    for name in ('skyhook', 'lqr', 'lqr_map'):
        assert t[name]['a95_mg'] < t['none']['a95_mg'], name
        assert 0.0 < t[name]['command_peak_n'] <= 300.0
    assert t['lqr']['a95_reduction'] > 0.5
    for fig in ('active_vibration_height.png', 'active_forces.png'):
        assert (out / 'figures' / fig).stat().st_size > 10_000
    assert 'Active guides in the ROS graph' in report
    for bag in active['bags']:
        assert (out / bag / 'metadata.yaml').is_file()
    # the graph can run again right away in the same place
    again = subprocess.run(
        [
            str(study),
            '--out',
            str(out),
            '--generations',
            '10',
            '--time-scale',
            '3',
            '--travel',
            '70',
            '--no-ride',
            '--no-active',
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert again.returncode == 0, again.stderr[-2000:]
    assert json.loads((out / 'summary.json').read_text())['processes_left'] == []
    assert not _nodes_running(str(out))
