"""rail_profile and simulator as separate processes over DDS (loopback, private domain)."""

from __future__ import annotations

import contextlib
import dataclasses
import signal
import time
from pathlib import Path

import numpy as np
import pytest

from helpers import RefusingPublisher, ros_args, run_to_exit

pytestmark = pytest.mark.ros

rclpy = pytest.importorskip('rclpy')
from hsehv_msgs.msg import ShoeExcitation  # noqa: E402
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue  # noqa: E402
from rcl_interfaces.srv import SetParameters  # noqa: E402
from sensor_msgs.msg import Imu  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from hsehv_sim.car import KLK2, CarParameters  # noqa: E402
from hsehv_sim.motion import JerkLimitedTrip  # noqa: E402
from hsehv_sim.rail import SineProfile  # noqa: E402
from hsehv_sim.trip import simulate_sampled, simulate_trip  # noqa: E402

TRIP = [
    'motion.travel:=10.0',
    'motion.speed:=2.0',
    'motion.dwell:=0.5',
    'time_scale:=5.0',
    'profile.amplitude_right:=0.0003',
]
MOTION = JerkLimitedTrip(travel=10.0, speed=2.0, acceleration=1.0, jerk=1.5, dwell=0.5, start_height=3.7)
RAIL = SineProfile(1e-3, 3e-4, 5.0)


class Listener:
    """Collects Imu samples and excitation blocks."""

    def __init__(self, node):
        from hsehv_ros.qos import STREAM_QOS

        self.imu: list[tuple[float, float, float, float]] = []
        self.blocks: list[ShoeExcitation] = []
        self.first_wall = self.last_wall = None
        self.imu_sub = node.create_subscription(Imu, 'car/imu', self._on_imu, STREAM_QOS)
        node.create_subscription(ShoeExcitation, 'shoe_excitation', self.blocks.append, STREAM_QOS)

    def wait_for_simulator(self, node, sim) -> None:
        assert node.spin_until(lambda: self.imu_sub.get_publisher_count() >= 1, 30.0), sim.output()

    def _on_imu(self, m: Imu) -> None:
        if self.first_wall is None:
            self.first_wall = time.monotonic()
        self.imu.append(
            (
                m.header.stamp.sec + m.header.stamp.nanosec * 1e-9,
                m.linear_acceleration.x,
                m.linear_acceleration.y,
                m.linear_acceleration.z,
            )
        )
        self.last_wall = time.monotonic()

    def trip(self, number: int):
        blocks = [b for b in self.blocks if b.trip == number]
        u = np.concatenate([np.asarray(b.displacement).reshape(-1, 4) for b in blocks])
        ud = np.concatenate([np.asarray(b.velocity).reshape(-1, 4) for b in blocks])
        return blocks, u, ud


def call(node, client, request, timeout=10.0):
    assert client.wait_for_service(timeout_sec=timeout), f'{client.srv_name} not available'
    future = client.call_async(request)
    assert node.spin_until(future.done, timeout), f'{client.srv_name} did not answer'
    return future.result()


def set_param(node, target: str, name: str, value: float):
    client = node.create_client(SetParameters, f'/{target}/set_parameters')
    req = SetParameters.Request(
        parameters=[
            Parameter(
                name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
            )
        ]
    )
    return call(node, client, req).results[0]


def test_imu_stream_rate_gaps_and_values_match_library(start_node, rclpy_node):
    listener = Listener(rclpy_node)
    sim = start_node('hsehv_sim', 'simulator')
    listener.wait_for_simulator(rclpy_node, sim)
    rail = start_node('hsehv_sim', 'rail_profile', *ros_args(*TRIP, 'wait_for:=[shoe_excitation=2]'))
    n = int(round(MOTION.duration / 1e-3)) + 1
    assert rclpy_node.spin_until(lambda: len(listener.imu) >= n, 120.0), (
        f'{len(listener.imu)} of {n} Imu samples, {len(listener.blocks)} blocks\n'
        f'{sim.output()}\n{rail.output()}'
    )
    stamps = np.array([s[0] for s in listener.imu])
    # the set rate, no gaps, no duplicates
    np.testing.assert_allclose(np.diff(stamps), 1e-3, atol=2e-9)
    assert len(listener.imu) == n
    # not faster than time_scale allows (the stream is paced, not dumped)
    assert listener.last_wall - listener.first_wall >= 0.8 * MOTION.duration / 5.0
    imu = np.array(listener.imu)
    assert np.all(imu[:, 1] == 0.0)
    # y equals the library run on the very samples the node received, and the library's own trip
    blocks, u, ud = listener.trip(1)
    assert u.shape == (n, 4)
    lib = simulate_sampled(KLK2, u, ud, 1e-3, start='equilibrium')
    np.testing.assert_allclose(imu[:, 2], lib.point_acceleration, rtol=0, atol=1e-12)
    whole = simulate_trip(KLK2, rail=RAIL, motion=MOTION, dt=1e-3)
    np.testing.assert_allclose(imu[:, 2], whole.floor_acceleration, rtol=0, atol=1e-12)
    np.testing.assert_allclose(imu[:, 3], whole.vertical_acceleration, atol=1e-12)
    assert np.ptp(imu[:, 2]) > 1e-3


def test_design_change_applies_from_next_trip_and_bad_values_are_refused(start_node, rclpy_node):
    listener = Listener(rclpy_node)
    sim = start_node('hsehv_sim', 'simulator')
    listener.wait_for_simulator(rclpy_node, sim)
    rail = start_node('hsehv_sim', 'rail_profile', *ros_args(*TRIP, 'wait_for:=[shoe_excitation=2]'))
    n = int(round(MOTION.duration / 1e-3)) + 1
    assert rclpy_node.spin_until(lambda: len(listener.imu) >= 100, 30.0), sim.output() + rail.output()
    # invalid values are refused with the reason, while a trip runs
    bad = set_param(rclpy_node, 'simulator', 'c', -10.0)
    assert not bad.successful and 'c' in bad.reason
    bad = set_param(rclpy_node, 'rail_profile', 'profile.wavelength', 0.0)
    assert not bad.successful
    good = set_param(rclpy_node, 'simulator', 'k', 2.5e5)
    assert good.successful
    start = rclpy_node.create_client(Trigger, '/rail_profile/start_trip')
    busy = call(rclpy_node, start, Trigger.Request())
    assert not busy.success and 'still running' in busy.message
    assert rclpy_node.spin_until(lambda: len(listener.imu) >= n, 60.0)
    # trip 1 used the old design although k changed mid-trip
    _, u1, ud1 = listener.trip(1)
    np.testing.assert_allclose(
        np.array(listener.imu)[:n, 2],
        simulate_sampled(KLK2, u1, ud1, 1e-3, start='equilibrium').point_acceleration,
        atol=1e-12,
    )
    ok = call(rclpy_node, start, Trigger.Request())
    assert ok.success, ok.message
    assert rclpy_node.spin_until(lambda: len(listener.imu) >= 2 * n, 60.0), sim.output()
    _, u2, ud2 = listener.trip(2)
    new = CarParameters(**(KLK2.as_dict() | {'k': 2.5e5}))
    np.testing.assert_allclose(
        np.array(listener.imu)[n : 2 * n, 2],
        simulate_sampled(new, u2, ud2, 1e-3, start='equilibrium').point_acceleration,
        atol=1e-12,
    )
    assert sim.proc.poll() is None and rail.proc.poll() is None


def test_malformed_excitation_is_rejected_and_the_node_keeps_running(start_node, rclpy_node):
    from hsehv_ros.qos import STREAM_QOS

    listener = Listener(rclpy_node)
    sim = start_node('hsehv_sim', 'simulator')
    listener.wait_for_simulator(rclpy_node, sim)
    pub = rclpy_node.create_publisher(ShoeExcitation, 'shoe_excitation', STREAM_QOS)
    assert rclpy_node.spin_until(lambda: pub.get_subscription_count() >= 1, 20.0)
    time.sleep(1.0)  # both ends of the new pair must have matched before a volatile publish
    bad = ShoeExcitation(
        trip=1,
        first_sequence=0,
        dt=1e-3,
        trip_time=[0.0, 1e-3],
        car_height=[0.0, 0.0],
        car_speed=[0.0, 0.0],
        car_acceleration=[0.0, 0.0],
        displacement=[0.0] * 5,
        velocity=[0.0] * 8,
    )
    pub.publish(bad)
    nan = ShoeExcitation(
        trip=1,
        first_sequence=0,
        dt=1e-3,
        trip_time=[0.0],
        car_height=[0.0],
        car_speed=[0.0],
        car_acceleration=[0.0],
        displacement=[float('nan'), 0, 0, 0],
        velocity=[0.0] * 4,
    )
    pub.publish(nan)
    good = ShoeExcitation(
        trip=1,
        first_sequence=0,
        dt=1e-3,
        trip_time=[0.0, 1e-3],
        car_height=[0.0, 0.0],
        car_speed=[0.0, 0.0],
        car_acceleration=[0.0, 0.0],
        displacement=[1e-3] * 8,
        velocity=[0.0] * 8,
        trip_end=True,
    )
    pub.publish(good)
    assert rclpy_node.spin_until(lambda: len(listener.imu) >= 2, 20.0), sim.output()
    time.sleep(0.5)
    log = sim.output()
    assert 'inconsistent block' in log and 'non-finite' in log
    assert sim.proc.poll() is None


@pytest.mark.parametrize(
    ('exe', 'params', 'needle'),
    [
        ('simulator', ['initial_state:=sideways'], 'initial_state'),
        ('simulator', ['k:=-5.0'], 'k'),
        ('rail_profile', ['profile.type:=zigzag'], 'profile.type'),
        ('rail_profile', ['motion.type:=elevator'], 'motion.type'),
        ('rail_profile', ['wait_for:=[car/imu=many]'], 'wait_for'),
        ('rail_profile', ['time_scale:=fast'], 'time_scale'),
    ],
)
def test_bad_start_parameters_exit_2_with_one_line(executable, ros_env_for, exe, params, needle):
    rc, out = run_to_exit(executable, ros_env_for, 'hsehv_sim', exe, *params)
    lines = [line for line in out.splitlines() if line.strip()]
    assert rc == 2, out
    assert len(lines) == 1 and lines[0].startswith(f'{exe}: ') and needle in lines[0], out
    assert 'Traceback' not in out


def test_integer_values_for_float_parameters_and_unknown_names(start_node, rclpy_node):
    from rcl_interfaces.srv import GetParameters

    sim = start_node('hsehv_sim', 'simulator', *ros_args('time_scal:=2.0'))
    rail = start_node('hsehv_sim', 'rail_profile', *ros_args('time_scale:=2', 'auto_start:=false'))
    get = rclpy_node.create_client(GetParameters, '/rail_profile/get_parameters')
    value = call(rclpy_node, get, GetParameters.Request(names=['time_scale']), timeout=30.0).values[0]
    # hsehv_ros keeps a start-up integer as the integer it was given (dynamic typing); it is used as 2.0
    assert (value.double_value, value.integer_value) in ((2.0, 0), (0.0, 2)), rail.output()
    started = call(
        rclpy_node, rclpy_node.create_client(Trigger, '/rail_profile/start_trip'), Trigger.Request()
    )
    assert started.success and started.message.endswith('time scale 2'), started.message
    # ros2 param set /simulator k 300000 sends an integer
    client = rclpy_node.create_client(SetParameters, '/simulator/set_parameters')
    req = SetParameters.Request(
        parameters=[
            Parameter(
                name='k', value=ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=300000)
            )
        ]
    )
    res = call(rclpy_node, client, req, timeout=30.0).results[0]
    assert res.successful, res.reason
    get_sim = rclpy_node.create_client(GetParameters, '/simulator/get_parameters')
    k = call(rclpy_node, get_sim, GetParameters.Request(names=['k'])).values[0]
    assert k.type == ParameterType.PARAMETER_DOUBLE and k.double_value == 300000.0
    assert rclpy_node.spin_until(lambda: 'unknown parameter time_scal ignored' in sim.output(), 10.0), (
        sim.output()
    )
    assert 'known: ' in sim.output() and 'initial_state' in sim.output()


SECRET = 'root:$6$SECRET-HASH-42$abc:19000:0:99999:7:::'


def _no_echo(text: str, secret_lines: list[str]) -> None:
    for line in secret_lines:
        assert line not in text, f'a line of the file was echoed:\n{text}'
        for part in [p for p in line.replace(',', ':').split(':') if len(p) >= 6]:
            assert part not in text, f'{part!r} echoed:\n{text}'


@pytest.mark.parametrize('case', ['passwd_like', 'bad_number', 'binary', 'fifo', 'outside', 'etc_shadow'])
def test_survey_errors_never_echo_the_file(executable, ros_env_for, tmp_path, case):
    import os

    path = tmp_path / 'survey.csv'
    secret = [SECRET]
    params = ['profile.type:=survey']
    needle = ''
    if case == 'passwd_like':
        path.write_text(SECRET + '\nbin:x:1:1::/bin:/usr/sbin/nologin\n')
        needle = 'line 1'
    elif case == 'bad_number':
        secret = ['SECRET-VALUE-42,0.001,0.0']
        path.write_text('height,left,right\n0.0,0.0,0.0\nSECRET-VALUE-42,0.001,0.0\n')
        needle = 'line 3'
    elif case == 'binary':
        path.write_bytes(b'\x89PNG\r\n\x1a\n' + b'SECRET-BYTES-42' * 10)
        secret = ['SECRET-BYTES-42']
        needle = 'not a text file'
    elif case == 'fifo':
        path = tmp_path / 'pipe.csv'
        os.mkfifo(path)
        needle = 'not a regular file'
    elif case == 'outside':
        path.write_text('height,left,right\n0,0,0\n1000,0,0\n')
        (tmp_path / 'allowed').mkdir()
        params.append(f'survey_dirs:=[{tmp_path / "allowed"}]')
        needle = 'outside the allowed directories'
    else:
        path = Path('/etc/shadow')
        if not path.is_file():
            pytest.skip('no /etc/shadow here')
        try:
            secret = [line for line in path.read_text().splitlines() if line.strip()]
        except OSError:
            secret = []
    params.append(f'profile.survey_path:={path}')
    rc, out = run_to_exit(executable, ros_env_for, 'hsehv_sim', 'rail_profile', *params)
    assert rc == 2 and out.startswith('rail_profile: ') and needle in out, out
    _no_echo(out, secret)


def test_survey_change_at_run_time_refused_without_echo(start_node, rclpy_node, tmp_path):
    path = tmp_path / 'shadow.csv'
    path.write_text(SECRET + '\n')
    rail = start_node('hsehv_sim', 'rail_profile', *ros_args('auto_start:=false'))
    client = rclpy_node.create_client(SetParameters, '/rail_profile/set_parameters')
    req = SetParameters.Request(
        parameters=[
            Parameter(
                name='profile.type',
                value=ParameterValue(type=ParameterType.PARAMETER_STRING, string_value='survey'),
            ),
            Parameter(
                name='profile.survey_path',
                value=ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=str(path)),
            ),
        ]
    )
    results = call(rclpy_node, client, req, timeout=30.0).results
    assert not any(r.successful for r in results), rail.output()
    reason = ' '.join(r.reason for r in results)
    assert 'line 1' in reason
    _no_echo(reason + rail.output(), [SECRET])


def test_first_trip_waits_for_named_subscribers_then_times_out(start_node, rclpy_node):
    listener = Listener(rclpy_node)  # subscribes shoe_excitation (and car/imu, published by nobody)
    rclpy_node.destroy_subscription(listener.imu_sub)
    # 10 s: time for rail_profile to discover our shoe_excitation subscription on a loaded machine
    rail = start_node(
        'hsehv_sim',
        'rail_profile',
        *ros_args(*TRIP, 'wait_for:=[shoe_excitation=1, car/imu=1]', 'wait_timeout:=10.0'),
    )
    assert rclpy_node.spin_until(lambda: 'waits for subscribers' in rail.output(), 30.0), rail.output()
    assert 'car/imu 0 of 1' in rail.output()
    assert not listener.blocks
    assert rclpy_node.spin_until(lambda: len(listener.blocks) > 10, 30.0), rail.output()
    assert 'without all its subscribers: car/imu 0 of 1' in rail.output()
    assert listener.blocks[0].first_sequence == 0 and listener.blocks[0].trip_id > 0


def test_restarted_rail_profile_is_a_new_trip_and_the_cut_trip_is_incomplete(start_node, rclpy_node):
    from hsehv_msgs.msg import CarState

    from hsehv_ros.qos import STREAM_QOS

    states: list[CarState] = []
    rclpy_node.create_subscription(CarState, 'car/state', states.append, STREAM_QOS)
    listener = Listener(rclpy_node)
    sim = start_node('hsehv_sim', 'simulator')
    listener.wait_for_simulator(rclpy_node, sim)
    long_trip = ['motion.travel:=200.0', 'motion.speed:=2.0', 'time_scale:=5.0']
    first = start_node('hsehv_sim', 'rail_profile', *ros_args(*long_trip, 'wait_for:=[shoe_excitation=2]'))
    assert rclpy_node.spin_until(lambda: len(states) > 300, 60.0), first.output() + sim.output()
    first.proc.kill()  # SIGKILL: no goodbye on the graph
    first.proc.wait()
    cut_id = states[0].trip_id
    second = start_node('hsehv_sim', 'rail_profile', *ros_args(*TRIP, 'wait_for:=[shoe_excitation=2]'))
    n = int(round(MOTION.duration / 1e-3)) + 1

    def new_trip_states():
        return [s for s in states if s.trip_id != cut_id]

    assert rclpy_node.spin_until(lambda: any(s.trip_end for s in new_trip_states()), 60.0), (
        sim.output() + second.output()
    )
    # the cut trip: closed by an empty trip_end block that says how far it got
    cut = [s for s in states if s.trip_id == cut_id]
    assert cut[-1].trip_end and len(cut[-1].trip_time) == 0
    got = sum(len(s.trip_time) for s in cut)
    assert cut[-1].first_sequence == got < cut[-1].trip_samples
    log = sim.output()
    assert f'trip 1 (id {cut_id}) ended early: {got} of {cut[-1].trip_samples} samples' in log
    # the new trip 1 is taken whole, from its first sample, not dropped as out of order
    new = new_trip_states()
    assert new[0].trip == 1 and new[0].trip_id > cut_id and new[0].first_sequence == 0
    assert sum(len(s.trip_time) for s in new) == n == new[0].trip_samples
    assert [s.first_sequence for s in new] == list(range(0, n, 10))
    assert 'out-of-order' not in log and 'joined trip' not in log


def test_second_publisher_on_the_streams_is_warned(start_node, rclpy_node):
    sims = [start_node('hsehv_sim', 'simulator') for _ in range(2)]
    rails = [start_node('hsehv_sim', 'rail_profile', *ros_args('auto_start:=false')) for _ in range(2)]
    for node in sims:  # each warning when discovery brings the second publisher, in any order
        for topic in ('/car/imu', '/shoe_excitation'):
            seen = rclpy_node.spin_until(lambda n=node, t=topic: f'2 publishers on {t}' in n.output(), 120.0)
            assert seen, node.output()
    for node in rails:
        said = '2 publishers on /shoe_excitation'
        assert rclpy_node.spin_until(lambda n=node, s=said: s in n.output(), 120.0), node.output()


def test_restarted_rail_profile_is_not_a_second_publisher(start_node, rclpy_node):
    """A rail_profile killed and started again: one publisher, the dead one on the books until its
    DDS lease ends (was: '2 publishers on /shoe_excitation' from the simulator and the new one)."""
    sim = start_node('hsehv_sim', 'simulator')
    first = start_node('hsehv_sim', 'rail_profile', *ros_args('auto_start:=false'))
    assert rclpy_node.spin_until(lambda: rclpy_node.count_publishers('/shoe_excitation') == 1, 60.0)
    time.sleep(1.0)  # the simulator's graph check sees it too
    first.proc.kill()  # SIGKILL: no goodbye on the graph
    first.proc.wait()
    second = start_node('hsehv_sim', 'rail_profile', *ros_args('auto_start:=false'))
    assert rclpy_node.spin_until(lambda: rclpy_node.count_publishers('/shoe_excitation') == 2, 60.0)
    # two on the books until the lease of the killed one ends, then one
    assert rclpy_node.spin_until(lambda: rclpy_node.count_publishers('/shoe_excitation') == 1, 90.0)
    time.sleep(2.0)
    for node in (sim, second):
        assert 'publishers on /shoe_excitation' not in node.output(), node.output()


SHORT_TRIP = (
    'motion.type:=constant',
    'motion.speed:=7.0',
    'motion.duration:=0.2',
    'time_scale:=1000.0',
    'wait_for:=[shoe_excitation=0]',
)
"""A 0.2 s trip at once, waiting for nobody: for rail_profile run in this process."""


@contextlib.contextmanager
def rail_profile_here(ros_domain: int, *params: str):
    """(node, executor, spin_until) of a rail_profile made in this process, with its own context."""
    from rclpy.executors import SingleThreadedExecutor

    from hsehv_sim.nodes.rail_profile import RailProfileNode

    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=ros_domain, args=ros_args(*SHORT_TRIP, *params))
    executor = SingleThreadedExecutor(context=context)
    node = RailProfileNode(context=context)
    executor.add_node(node)

    def spin_until(predicate, timeout: float = 30.0) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end and not predicate():
            executor.spin_once(timeout_sec=0.01)
        return predicate()

    try:
        yield node, spin_until
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)


def test_idle_rail_profile_stops_its_tick_until_the_next_trip(ros_domain):
    """A rail_profile whose trip is all published (no repeat) stops its 5 ms publishing tick (idle,
    it spun about 15 % of a core at time_scale 1000 and took that from the active guide's lockstep
    loop); ~/start_trip and a change to repeat:=true start it again."""
    from rclpy.parameter import Parameter as RclpyParameter

    with rail_profile_here(ros_domain, 'pause:=0.0') as (node, spin_until):

        def sent() -> bool:
            return node.trip is not None and node.trip['next'] >= node.trip['t'].size

        assert spin_until(lambda: node.trip_number == 1 and sent())
        assert spin_until(node.timer.is_canceled, 5.0), 'the tick still runs with nothing to publish'
        response = node._on_start_trip(Trigger.Request(), Trigger.Response())
        assert response.success, response.message
        assert not node.timer.is_canceled()
        assert spin_until(lambda: node.trip_number == 2 and sent())
        assert spin_until(node.timer.is_canceled, 5.0)
        assert node.set_parameters([RclpyParameter('repeat', value=True)])[0].successful
        assert spin_until(lambda: node.trip_number >= 3), 'repeat:=true did not start the next trip'


def test_a_stopped_simulator_says_what_it_missed(start_node, rclpy_node):
    """A subscriber that stops acknowledging (the simulator SIGSTOPped: a process that gets no CPU)
    is not waited for: the reliable keep-last writer overwrites the oldest of its 10000 blocks
    behind it (measured: rail_profile is not slowed). What the simulator missed it says, counted by
    sequence, and its counts add up to the trip. (hsehv_ros.qos, docs/live-analysis.md)"""
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    from hsehv_ros.qos import STREAM_DEPTH

    got: list = []
    keep_up = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10**5, reliability=ReliabilityPolicy.RELIABLE)
    rclpy_node.create_subscription(ShoeExcitation, 'shoe_excitation', got.append, keep_up)
    sim = start_node('hsehv_sim', 'simulator')
    assert rclpy_node.spin_until(lambda: rclpy_node.count_subscribers('shoe_excitation') >= 2, 60)
    motion = dataclasses.replace(MOTION, travel=30.0)
    n = int(round(motion.duration / 1e-3)) + 1
    assert n > STREAM_DEPTH + 10  # one block per sample: more than the writer's history holds
    params = ['motion.travel:=30.0', *TRIP[1:3], 'time_scale:=2.0', 'samples_per_message:=1']
    rail = start_node('hsehv_sim', 'rail_profile', *ros_args(*params, 'wait_for:=[shoe_excitation=2]'))
    # stopped once the simulator has begun the trip (stopped before, it would match rail_profile's
    # writer only after the trip, and a volatile reader is sent nothing written before it matched;
    # stopped before its first block, it joins the trip late and ignores it: seen once in a full run,
    # the test's own first block is no sign that the simulator had its own)
    assert rclpy_node.spin_until(lambda: 'trip 1 (id' in sim.output(), 60), rail.output() + sim.output()
    sim.proc.send_signal(signal.SIGSTOP)
    try:  # the rest of the trip goes out while the simulator is stopped: rail_profile is not held back
        assert len(got) < n - STREAM_DEPTH - 10, 'stopped too late to overflow the history'
        assert rclpy_node.spin_until(lambda: len(got) >= n, 120), f'{len(got)} of {n}\n{rail.output()}'
    finally:
        sim.proc.send_signal(signal.SIGCONT)
    assert 'trip 1 (id' in rail.output()
    assert rclpy_node.spin_until(lambda: 'trip 1 done' in sim.output(), 120), sim.output()[-2000:]
    line = next(ln for ln in sim.output().splitlines() if 'trip 1 done' in ln)
    samples = int(line.split(' samples so far')[0].rsplit(' ', 1)[1])
    missing = int(line.split(' missing')[0].rsplit(' ', 1)[1])
    assert 0 < missing < n and samples == n - missing, line
    assert 'excitation samples missing' in sim.output()
    assert rail.proc.poll() is None and sim.proc.poll() is None


def test_a_refused_publish_keeps_the_block_and_rail_profile_goes_on(ros_domain, capfd):
    """A writer that refuses a block ("cannot publish data": its history full after its max blocking
    time, seen with a simulator slower than time_scale) does not end rail_profile (was: the RCLError
    out of the timer, the node dead mid-trip): the block is sent again on the next tick, every block
    goes out once and in order, and the wait is said once."""
    sent: list[int] = []
    with rail_profile_here(ros_domain) as (node, spin_until):
        # the eighth block refused five times
        refusing = RefusingPublisher(
            node.publisher,
            at=lambda m: len(sent) == 7,
            times=5,
            record=lambda m: sent.append(m.first_sequence),
            forward=False,
        )
        node.publisher = refusing
        assert spin_until(lambda: node.trip is not None and node.trip['next'] >= node.trip['t'].size)
        n, block = node.trip['t'].size, int(node.params['samples_per_message'])
        assert sent == list(range(0, n, block)) and refusing.left == 0
    err = capfd.readouterr().err
    assert err.count('waiting') == 1 and 'cannot publish data' in err, err


def test_a_refused_publish_keeps_the_simulators_output_whole(ros_domain, capfd):
    """The simulator's writers refusing (a subscriber behind, as in the rail_profile test above): the
    node waits and sends the refused CarState and Imu once the writer takes them; every block of the
    trip comes out once and in order, every sample's Imu once, and each wait is said once."""
    from rclpy.executors import SingleThreadedExecutor

    from hsehv_sim.nodes.rail_profile import RailProfileNode
    from hsehv_sim.nodes.simulator import SimulatorNode

    states: list[tuple[int, int, bool]] = []
    imus: list[int] = []

    context = rclpy.context.Context()
    rclpy.init(
        context=context, domain_id=ros_domain, args=ros_args(*SHORT_TRIP, 'wait_for:=[shoe_excitation=1]')
    )
    executor = SingleThreadedExecutor(context=context)
    sim = SimulatorNode(context=context)
    # the fifth CarState refused three times, the 42nd Imu four times
    sim.state_pub = RefusingPublisher(
        sim.state_pub,
        at=lambda m: len(states) == 4,
        times=3,
        record=lambda m: states.append((m.first_sequence, len(m.trip_time), m.trip_end)),
    )
    sim.imu_pub = RefusingPublisher(
        sim.imu_pub,
        at=lambda m: len(imus) == 41,
        times=4,
        record=lambda m: imus.append(m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec),
    )
    rail = RailProfileNode(context=context)
    for node in (sim, rail):
        executor.add_node(node)
    try:
        end = time.monotonic() + 30.0
        while time.monotonic() < end and not (states and states[-1][2]):
            executor.spin_once(timeout_sec=0.01)
        n = rail.trip['t'].size
    finally:
        executor.shutdown()
        for node in (rail, sim):
            node.destroy_node()
        rclpy.shutdown(context=context)
    assert states and states[-1][2], states
    assert sim.state_pub.left == 0 and sim.imu_pub.left == 0
    firsts = [f for f, _, _ in states]
    assert firsts == sorted(set(firsts)) and firsts[0] == 0
    assert all(f + k == g for (f, k, _), g in zip(states, firsts[1:], strict=False))
    assert sum(k for _, k, _ in states) == n
    assert len(imus) == n and len(set(imus)) == n and imus == sorted(imus)
    err = capfd.readouterr().err
    assert err.count('car/state: publish refused') == 1 and err.count('car/imu: publish refused') == 1, err
