"""~/identify and ~/optimise with ride_path on the installed optimiser node, over DDS."""

from __future__ import annotations

import os

import pytest

from hsehv_analysis.recordings.simride import write_ride

pytestmark = pytest.mark.ros


@pytest.fixture(scope='module')
def ride_bag(tmp_path_factory):
    from hsehv_sim.car import KLK2
    from hsehv_sim.motion import JerkLimitedTrip
    from hsehv_sim.rail import GuideRailProfile
    from hsehv_sim.ride import simulate_ride

    rail = GuideRailProfile(roughness_scale=0.1, joint_rms=0.1e-3, offset_sections=(100.0,), seed=3)
    ride = simulate_ride(
        KLK2, rail=rail, motion=JerkLimitedTrip(travel=500.0, speed=7.0, start_height=3.7), seed=3
    )
    return write_ride(ride, tmp_path_factory.mktemp('rides') / 'before')


@pytest.fixture
def optimiser(start_node, rclpy_node):
    from hsehv_msgs.srv import Evaluate, Identify, Optimise

    proc = start_node('hsehv_opt', 'optimiser', '--ros-args', '-p', 'max_pareto:=20')
    node = rclpy_node
    clients = {
        'identify': node.create_client(Identify, '/optimiser/identify'),
        'optimise': node.create_client(Optimise, '/optimiser/optimise'),
        'evaluate': node.create_client(Evaluate, '/optimiser/evaluate'),
    }
    ok = node.spin_until(lambda: all(c.service_is_ready() for c in clients.values()), 20.0)
    assert ok, f'services did not appear; node output:\n{proc.output()}'
    node.proc = proc
    return node, clients


def call(node, client, request, timeout=120.0):
    fut = client.call_async(request)
    assert node.spin_until(fut.done, timeout), 'no answer in time'
    return fut.result()


def identify_request(path, **fields):
    from hsehv_msgs.srv import Identify

    req = Identify.Request(path=str(path), upper_shoe_distance=2.8)
    for k, v in fields.items():
        setattr(req, k, v)
    return req


def test_identify_then_optimise_the_measured_car(optimiser, ride_bag):
    from hsehv_msgs.srv import Optimise

    node, cl = optimiser
    # optimise before identify: refused, it needs the identification (l1 is not in the request)
    res = call(node, cl['optimise'], Optimise.Request(ride_path=str(ride_bag), seed=-1, generations=50))
    assert not res.success and '~/identify' in res.message
    res = call(node, cl['identify'], identify_request(ride_bag, topic='/car/imu'))
    assert res.success, res.message
    assert res.k == pytest.approx(1.0e5, rel=0.05) and res.c == pytest.approx(1000.0, rel=0.25)
    assert res.mode_frequency[0] == pytest.approx(2.51, rel=0.03) and len(res.mode_damping) == 2
    assert len(res.rail_wavenumber) == len(res.rail_psd) > 20 and res.fit > 0.9
    res = call(
        node,
        cl['optimise'],
        Optimise.Request(
            ride_path=str(ride_bag), ride_topic='/car/imu', seed=-1, generations=60, population=40
        ),
        timeout=300.0,
    )
    assert res.success, res.message
    assert '(a trade-off)' in res.message and 'NOT' not in res.message
    assert res.chosen_d1_verified > 0 and len(res.pareto) <= 20
    assert 1.0e5 * 0.5 * 0.95 < res.chosen.k < 1.0e5 * 4 * 1.05
    assert node.proc.proc.poll() is None


def test_identify_refuses_bad_paths_without_echoing_content(optimiser, tmp_path):
    node, cl = optimiser
    fifo = tmp_path / 'pipe.csv'
    os.mkfifo(fifo)
    secret = 'time,x,y,z\n0,0,0,0\nTOPSECRET-LINE,1,2,3\n'
    bad = tmp_path / 'bad.csv'
    bad.write_text(secret)
    for path, reason in (
        (fifo, 'not a regular file'),
        (tmp_path / 'missing.csv', 'no such file'),
        (bad, 'not a readable recording'),
    ):
        res = call(node, cl['identify'], identify_request(path), timeout=30.0)
        assert not res.success and reason in res.message, res.message
        assert 'TOPSECRET' not in res.message
    res = call(node, cl['identify'], identify_request(bad, upper_shoe_distance=0.0), timeout=30.0)
    assert not res.success and 'l1' in res.message
    assert 'TOPSECRET' not in node.proc.output()
    assert node.proc.proc.poll() is None  # still serving
