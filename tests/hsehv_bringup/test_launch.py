"""The launch plan (what hsehv.launch.py starts) and the start-up race it prevents, over real DDS."""

from __future__ import annotations

import ast
import math
import time
from pathlib import Path

import pytest

from hsehv_bringup.launch_plan import ARGUMENTS, LaunchArgumentError, plan

REPO = Path(__file__).resolve().parents[2]
DEFAULT_CAR = REPO / 'src' / 'hsehv_sim' / 'config' / 'simulator.yaml'


def by_exe(nodes):
    return {n.executable: n for n in nodes}


def merged(spec) -> dict:
    out: dict = {}
    for p in spec.parameters:
        if isinstance(p, dict):
            out.update(p)
    return out


def test_plan_defaults_wait_for_the_analyser():
    nodes = plan({}, default_car=DEFAULT_CAR)
    assert [n.executable for n in nodes] == ['simulator', 'analyser', 'optimiser', 'rail_profile']
    rail = merged(by_exe(nodes)['rail_profile'])
    assert rail['wait_for'] == ['shoe_excitation=1', 'car/imu=1']
    assert rail['time_scale'] == 1.0 and rail['motion.travel'] == 100.0 and rail['profile.type'] == 'sine'
    assert (rail['shoe_l1'], rail['shoe_l2']) == (2.8, 3.7)
    assert by_exe(nodes)['simulator'].parameters == []  # the node loads its own YAML


def test_plan_arguments_integer_time_scale_record_and_car_file(tmp_path):
    car = tmp_path / 'car.yaml'
    car.write_text('simulator:\n  ros__parameters:\n    m: 2000.0\n    J: 9000\n    l1: 3.0\n    l2: 3.5\n')
    nodes = by_exe(
        plan(
            {
                'time_scale': '2',
                'travel': '70',
                'speed': '5.5',
                'profile': 'random',
                'record': 'true',
                'bag': str(tmp_path / 'bag'),
                'car': str(car),
            },
            default_car=DEFAULT_CAR,
        )
    )
    rail = merged(nodes['rail_profile'])
    assert rail['time_scale'] == 2.0 and isinstance(rail['time_scale'], float)
    assert rail['motion.travel'] == 70.0 and rail['motion.speed'] == 5.5 and rail['profile.type'] == 'random'
    assert rail['wait_for'] == ['shoe_excitation=1', 'car/imu=2', 'car/state=1']
    assert (rail['shoe_l1'], rail['shoe_l2']) == (3.0, 3.5)
    assert nodes['simulator'].parameters == [str(car)]
    assert merged(nodes['recorder']) == {'topics': ['car/imu', 'car/state'], 'output': str(tmp_path / 'bag')}
    opt = merged(nodes['optimiser'])
    assert (opt['mass'], opt['inertia'], opt['lower_shoe_distance'], opt['speed']) == (
        2000.0,
        9000.0,
        3.5,
        5.5,
    )


def test_plan_controller_starts_the_guide_controller_and_sets_the_simulator_active(tmp_path):
    car = tmp_path / 'car.yaml'
    car.write_text('simulator:\n  ros__parameters:\n    m: 2000.0\n    J: 9000\n    l1: 3.0\n    l2: 3.5\n')
    nodes = plan({'controller': 'lqr', 'record': 'true', 'car': str(car)}, default_car=DEFAULT_CAR)
    assert [n.executable for n in nodes] == [
        'simulator',
        'guide_controller',
        'analyser',
        'recorder',
        'optimiser',
        'rail_profile',
    ]
    nodes = by_exe(nodes)
    assert nodes['simulator'].parameters == [str(car), {'active': True}]
    ctl = nodes['guide_controller']
    assert ctl.package == 'hsehv_control'
    assert merged(ctl) == {
        'controller': 'lqr',
        'm': 2000.0,
        'J': 9000.0,
        'k': 100000.0,
        'c': 1000.0,
        'l1': 3.0,
        'l2': 3.5,
        'load': 0.0,
    }
    assert merged(nodes['analyser'])['guide_state_topic'] == 'car/state'
    assert merged(nodes['recorder'])['topics'] == ['car/imu', 'car/state', 'guide/sensors', 'guide/force']
    rail = merged(nodes['rail_profile'])
    # the analyser's car/state subscription is one more; the first trip waits for the controller too
    assert rail['wait_for'] == ['shoe_excitation=1', 'car/imu=2', 'car/state=2', 'guide/sensors=1']
    passive = by_exe(plan({'controller': 'none'}, default_car=DEFAULT_CAR))
    assert 'guide_controller' in passive and merged(passive['guide_controller'])['controller'] == 'none'
    assert 'guide_controller' not in by_exe(plan({}, default_car=DEFAULT_CAR))
    mapped = by_exe(plan({'controller': 'lqr_map', 'rail_map': '/maps/rail.csv'}, default_car=DEFAULT_CAR))
    assert merged(mapped['guide_controller'])['rail_map'] == '/maps/rail.csv'


@pytest.mark.parametrize(
    ('args', 'needle'),
    [
        ({'controller': 'pid'}, 'controller:='),
        ({'controller': 'map'}, 'rail_map:='),
        ({'time_scale': 'fast'}, 'time_scale'),
        ({'time_scale': '0'}, 'outside'),
        ({'travel': 'nan'}, 'travel'),
        ({'profile': 'zigzag'}, 'profile'),
        ({'profile': 'survey'}, 'survey:='),
        ({'record': 'maybe'}, 'record'),
        ({'car': '/nonexistent/car.yaml'}, 'car:='),
    ],
)
def test_plan_refuses_bad_arguments_with_the_reason(args, needle):
    with pytest.raises(LaunchArgumentError) as info:
        plan(args, default_car=DEFAULT_CAR)
    assert needle in str(info.value)


def test_launch_file_declares_every_argument_of_the_plan():
    source = (REPO / 'src' / 'hsehv_bringup' / 'launch' / 'hsehv.launch.py').read_text()
    tree = ast.parse(source)
    names = {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)}
    assert {'ARGUMENTS', 'plan', 'DeclareLaunchArgument', 'OpaqueFunction'} <= names
    assert len({a[0] for a in ARGUMENTS}) == len(ARGUMENTS)


@pytest.mark.ros
@pytest.mark.slow
def test_rail_profile_first_analyser_two_seconds_later_still_gets_a_whole_first_run(
    ros_env_for, tmp_path, rclpy_node
):
    """The README launch, started in the worst order: rail_profile first, the analyser 2 s after the
    others. Trip 1 waits for the analyser, so the analyser sees the whole trip from rest to rest."""
    from hsehv_msgs.msg import RideQuality

    from hsehv_bringup.graph import Graph

    results: list = []
    rclpy_node.create_subscription(RideQuality, '/ride_quality', results.append, 10)
    nodes = by_exe(plan({'time_scale': '5', 'travel': '10', 'speed': '2'}, default_car=DEFAULT_CAR))
    with Graph(log_dir=tmp_path / 'logs', env=ros_env_for) as graph:
        rail = graph.start_spec(nodes['rail_profile'])
        graph.start_spec(nodes['simulator'])
        assert rclpy_node.spin_until(lambda: rclpy_node.count_subscribers('/shoe_excitation') >= 1, 30.0)
        time.sleep(2.0)  # the late analyser of the issue
        assert 'trip 1 waits for subscribers' in rail.log.read_text()
        assert 'car/imu 0 of 1' in rail.log.read_text()
        analyser = graph.start_spec(nodes['analyser'])
        assert rclpy_node.spin_until(lambda: results, 90.0), analyser.log.read_text() + rail.log.read_text()
        left = graph.stop_all()
    rq = results[0]
    assert rq.run_index == 0
    # the whole 10 m trip at 2 m/s, from rest to rest
    assert rq.distance == pytest.approx(10.0, rel=0.02)
    assert rq.v_max == pytest.approx(2.0, rel=0.02)
    assert math.isfinite(rq.y.max_peak_to_peak) and rq.y.max_peak_to_peak > 0
    assert left == [], left


@pytest.mark.ros
@pytest.mark.slow
def test_controller_lqr_launch_rides_active_and_the_analyser_has_no_guide_warning(
    ros_env_for, tmp_path, rclpy_node
):
    """``controller:=lqr`` as the launch file starts it: the whole trip rides the active guide, every
    sample answered, the analyser reports the run without an active-guide warning, and the recorder
    keeps the guide topics."""
    from hsehv_msgs.msg import RideQuality
    from rosbags.highlevel import AnyReader

    from hsehv_bringup.graph import Graph

    results: list = []
    rclpy_node.create_subscription(RideQuality, '/ride_quality', results.append, 10)
    args = {
        'time_scale': '20',
        'travel': '10',
        'speed': '2',
        'controller': 'lqr',
        'record': 'true',
        'bag': str(tmp_path / 'bag'),
        'wait_timeout': '120',
    }
    nodes = by_exe(plan(args, default_car=DEFAULT_CAR))
    with Graph(log_dir=tmp_path / 'logs', env=ros_env_for) as graph:
        started = {exe: graph.start_spec(nodes[exe]) for exe in ('simulator', 'guide_controller', 'analyser')}
        for exe in ('recorder', 'rail_profile'):
            graph.start_spec(nodes[exe])
        # The analyser reports the trip once the car has stopped; the simulator still rides the dwell
        # after it. Stopping the graph then would cut every stream at a different sample. (Not a
        # car/state subscription of this test's: rail_profile's wait_for counts that topic's
        # subscribers, and would start the trip before the recorder had subscribed.)
        ended = lambda: 'trip 1 done:' in started['simulator'].output()  # after its last CarState
        assert rclpy_node.spin_until(lambda: results and ended(), 300.0), '\n'.join(
            n.log.read_text()[-1500:] for n in graph.nodes
        )
        left = graph.stop_all()
    rq = results[0]
    assert rq.distance == pytest.approx(10.0, rel=0.02)
    assert not [w for w in rq.warnings if 'active guide' in w], rq.warnings
    assert left == [], left
    # The car's states as the recorder kept them: rail_profile waits for the recorder's and the
    # analyser's subscriptions, not for this test's, whose first blocks may go before it is matched.
    with AnyReader([tmp_path / 'bag']) as reader:
        topics = {c.topic: c.msgcount for c in reader.connections}
        states = [
            reader.deserialize(raw, c.msgtype)
            for c, _, raw in reader.messages([c for c in reader.connections if c.topic == '/car/state'])
        ]
    blocks = [s for s in states if len(s.trip_time)]
    assert blocks and all(s.active for s in blocks)
    assert sum(s.force_missing for s in blocks) == 0
    n = sum(len(s.trip_time) for s in blocks)
    # the whole trip: the recorder subscribed before it started (rail_profile waited for it)
    assert blocks[-1].trip_end and n == blocks[-1].trip_samples
    assert topics['/guide/sensors'] == topics['/guide/force'] == n


def test_the_readme_car_file_is_a_car_file_the_launch_reads(tmp_path):
    """The README's "Your own car" block, as a user would save it: its values reach rail_profile's
    shoes and the optimiser's car, the keys it leaves out keep the KLK2's."""
    import yaml

    readme = (REPO / 'README.md').read_text()
    block = readme.split('**Your own car.**', 1)[1].split('```yaml\n', 1)[1].split('```', 1)[0]
    car = tmp_path / 'my_car.yaml'
    car.write_text(block)
    values = yaml.safe_load(block)['simulator']['ros__parameters']
    nodes = by_exe(plan({'car': str(car)}, default_car=DEFAULT_CAR))
    rail, opt = merged(nodes['rail_profile']), merged(nodes['optimiser'])
    assert (rail['shoe_l1'], rail['shoe_l2']) == (values['l1'], values['l2'])
    car_on_optimiser = (opt['mass'], opt['inertia'], opt['lower_shoe_distance'])
    assert car_on_optimiser == (values['m'], values['J'], values['l2'])
    assert values != yaml.safe_load(DEFAULT_CAR.read_text())['simulator']['ros__parameters']
    assert 'k' not in values  # left out: the simulator keeps its own
