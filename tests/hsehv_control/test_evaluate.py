"""evaluate: the trace agrees with an independent re-simulation from its own inputs (issue 18's
"done when"); the command line's output and refusals."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy import signal

from helpers import run_module
from hsehv_control.evaluate import TRACE_COLUMNS, evaluate, make_rail
from hsehv_sim.car import KLK2

TRAVEL = '25'  # 3.6 s at 7 m/s: 2.6 s of figures after the 1 s settling time


def read_trace(path):
    header = path.read_text().splitlines()[0].split(',')
    return header, np.loadtxt(path, delimiter=',', skiprows=1)


def resimulate(car, data):
    """The car's equations written out here (M q'' + c G q' + k G q = B (k u + c v) + B f), the rail
    linear between samples and the force held over each step, integrated by scipy.signal.lsim."""
    m, J, k, c, l1, l2 = car.m, car.J, car.k, car.c, car.l1, car.l2
    Mi = np.diag([1.0 / m, 1.0 / J])
    G = np.array([[4.0, 2.0 * (l2 - l1)], [2.0 * (l2 - l1), 2.0 * (l1**2 + l2**2)]])
    B = np.array([[1.0, 1.0, 1.0, 1.0], [-l1, l2, -l1, l2]])
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-Mi @ (k * G), -Mi @ (c * G)]])
    Bw = np.vstack([np.zeros((2, 8)), np.hstack([Mi @ B * k, Mi @ B * c])])
    Bf = np.vstack([np.zeros((2, 4)), Mi @ B])
    # the trace's state columns: y, y', theta, theta' (TRACE_COLUMNS); the model's: y, theta, y', theta'
    t, w, f, z0 = data[:, 0], data[:, 1:9], data[:, 9:13], data[0, [13, 15, 14, 16]]
    _, _, z_rail = signal.lsim((A, Bw, np.eye(4), np.zeros((4, 8))), w, t, X0=z0, interp=True)
    _, _, z_force = signal.lsim((A, Bf, np.eye(4), np.zeros((4, 4))), f, t, interp=False)
    z = z_rail + z_force
    ay = (z @ A.T + w @ Bw.T + f @ Bf.T)[:, 2]
    return z, ay


@pytest.mark.parametrize('controller', ['lqr', pytest.param('skyhook', marks=pytest.mark.slow)])
def test_trace_agrees_with_an_independent_resimulation(tmp_path, controller):
    trace = tmp_path / 'trace.csv'
    done = run_module(
        'hsehv_control',
        'evaluate',
        '--travel',
        TRAVEL,
        '--controller',
        controller,
        '--plant-k',
        '120000',
        '--trace',
        str(trace),
        '--json',
    )
    assert done.returncode == 0, done.stderr
    header, data = read_trace(trace)
    assert header == TRACE_COLUMNS
    assert np.allclose(np.diff(data[:, 0]), 1e-3)
    assert np.max(np.abs(data[:, 9:13])) > 1.0  # the controller did push
    plant = type(KLK2)(**(KLK2.as_dict() | {'k': 120000.0}))
    z, ay = resimulate(plant, data)  # z: [y, theta, y', theta']
    for name, i in (('y_m', 0), ('theta_rad', 1), ('yd_m_s', 2), ('thetad_rad_s', 3)):
        ref = data[:, header.index(name)]
        assert np.max(np.abs(z[:, i] - ref)) <= 1e-6 * np.max(np.abs(ref)), name
    # each rate column is the derivative of its displacement column (was: theta's column was y's rate)
    for pos, rate in (('y_m', 'yd_m_s'), ('theta_rad', 'thetad_rad_s')):
        slope = np.gradient(data[:, header.index(pos)], data[:, 0])
        ref = data[:, header.index(rate)]
        assert np.max(np.abs(slope - ref)) <= 0.02 * np.max(np.abs(ref)), (pos, rate)
    assert np.max(np.abs(ay - data[:, 17])) <= 1e-6 * np.max(np.abs(data[:, 17]))
    out = json.loads(done.stdout)
    assert out['plant']['k'] == 120000.0 and out['car']['k'] == KLK2.k
    assert out['missing_commands'] == 0
    assert max(out['active']['force_peak_n']) <= 300.0


@pytest.mark.slow
def test_passive_trace_has_zero_forces(tmp_path):
    trace = tmp_path / 'none.csv'
    done = run_module(
        'hsehv_control', 'evaluate', '--travel', TRAVEL, '--controller', 'none', '--trace', str(trace)
    )
    assert done.returncode == 0, done.stderr
    assert 'Wd A95' in done.stdout
    _, data = read_trace(trace)
    assert np.all(data[:, 9:13] == 0.0)
    z, ay = resimulate(KLK2, data)
    assert np.max(np.abs(ay - data[:, 17])) <= 1e-6 * np.max(np.abs(data[:, 17]))


@pytest.mark.slow
@pytest.mark.parametrize(
    ('args', 'match'),
    [
        (['--force-limit', '0'], 'force-limit must be > 0'),
        (['--force-limit', '-3'], 'force-limit must be > 0'),
        (['--option', 'gap_weight=nan'], 'must be finite'),
        (['--option', 'bogus=1'], 'unknown option'),
        (['--controller', 'pid'], 'invalid choice'),
        (['--m', '-5'], 'm must be > 0'),
        (['--travel', '1'], 'too short'),
        (['--rail-map', '/nonexistent/map.csv', '--controller', 'map'], 'cannot read rail map'),
        (['--trace', '/nonexistent/dir/trace.csv'], '--trace /nonexistent/dir/trace.csv: cannot write'),
    ],
)
def test_bad_input_exit_2_one_line(args, match):
    done = run_module('hsehv_control', 'evaluate', '--travel', TRAVEL, *args)
    assert done.returncode == 2, done.stdout + done.stderr
    assert match in done.stderr
    assert done.stderr.count('\n') == 1


@pytest.mark.slow
def test_map_controller_builds_its_map_from_an_earlier_measured_ride(tmp_path):
    rail = make_rail('guide_rail', seed=1, travel=30.0)
    ev = evaluate(car=KLK2, controller='map', rail=rail, speed=7.0, travel=30.0)
    assert ev.rail_map is not None and 'earlier passive ride' in ev.notes[0]
    assert ev.a95_reduction > 0.5
    assert np.max(ev.active.force_peak) <= 300.0


@pytest.mark.slow
@pytest.mark.parametrize('controller', ['lqr', 'lqr_map'])
def test_issue_bar_on_a_plant_it_has_never_seen(controller):
    """Designed on the nominal KLK2, riding m +10 %, k -20 %, c +30 % with noisy sensors and the default
    actuator: A95 -70 % and max pk-pk -60 % at least, every force within 300 N, every sample answered."""
    plant = type(KLK2)(**(KLK2.as_dict() | {'m': 1.1 * KLK2.m, 'k': 0.8 * KLK2.k, 'c': 1.3 * KLK2.c}))
    rail = make_rail('guide_rail', seed=5, travel=80.0)
    ev = evaluate(
        car=KLK2, plant=plant, controller=controller, rail=rail, speed=7.0, travel=80.0, sensor_seed=5
    )
    assert ev.a95_reduction >= 0.70
    assert ev.pkpk_reduction >= 0.60
    assert np.max(ev.active.force_peak) <= 300.0 and ev.active.command_peak <= 300.0
    assert ev.active_ride.missing == 0


def test_text_output_names_the_cars_in_units() -> None:
    """(was: "lqr on {'m': 1535.0, 'J': 8090.0, ...} designed for {...}", two Python dicts)"""
    done = run_module('hsehv_control', 'evaluate', '--travel', TRAVEL)
    assert done.returncode == 0, done.stderr
    first = done.stdout.splitlines()[0]
    assert '{' not in first, first
    assert first.startswith('lqr on the car m 1535 kg, J 8090 kg m^2, k 100000 N/m, c 1000 N s/m'), first
    assert 'l1 2.8 m, l2 3.7 m' in first and 'designed for' in first
