"""rail_profile and simulator as separate processes over DDS (loopback, private domain)."""

from __future__ import annotations

import time

import numpy as np
import pytest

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

TRIP = ['motion.travel:=10.0', 'motion.speed:=2.0', 'motion.dwell:=0.5', 'time_scale:=5.0',
        'profile.amplitude_right:=0.0003']
MOTION = JerkLimitedTrip(travel=10.0, speed=2.0, acceleration=1.0, jerk=1.5, dwell=0.5, start_height=3.7)
RAIL = SineProfile(1e-3, 3e-4, 5.0)


def ros_args(*params: str) -> list[str]:
    out = ['--ros-args']
    for p in params:
        out += ['-p', p]
    return out


class Listener:
    """Collects Imu samples and excitation blocks."""

    def __init__(self, node):
        from hsehv_sim.nodes.qos import STREAM_QOS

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
        self.imu.append((m.header.stamp.sec + m.header.stamp.nanosec * 1e-9, m.linear_acceleration.x,
                         m.linear_acceleration.y, m.linear_acceleration.z))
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
    req = SetParameters.Request(parameters=[Parameter(name=name, value=ParameterValue(
        type=ParameterType.PARAMETER_DOUBLE, double_value=value))])
    return call(node, client, req).results[0]


def test_imu_stream_rate_gaps_and_values_match_library(start_node, rclpy_node):
    listener = Listener(rclpy_node)
    sim = start_node('hsehv_sim', 'simulator')
    listener.wait_for_simulator(rclpy_node, sim)
    rail = start_node('hsehv_sim', 'rail_profile', *ros_args(*TRIP, 'wait_for_subscribers:=2'))
    n = int(round(MOTION.duration / 1e-3)) + 1
    assert rclpy_node.spin_until(lambda: len(listener.imu) >= n, 60.0), (
        f'{len(listener.imu)} of {n} Imu samples, {len(listener.blocks)} blocks\n{sim.output()}\n{rail.output()}')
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
    rail = start_node('hsehv_sim', 'rail_profile', *ros_args(*TRIP, 'wait_for_subscribers:=2'))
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
    np.testing.assert_allclose(np.array(listener.imu)[:n, 2], simulate_sampled(KLK2, u1, ud1, 1e-3, start='equilibrium').point_acceleration,
                               atol=1e-12)
    ok = call(rclpy_node, start, Trigger.Request())
    assert ok.success, ok.message
    assert rclpy_node.spin_until(lambda: len(listener.imu) >= 2 * n, 60.0), sim.output()
    _, u2, ud2 = listener.trip(2)
    new = CarParameters(**(KLK2.as_dict() | {'k': 2.5e5}))
    np.testing.assert_allclose(np.array(listener.imu)[n:2 * n, 2], simulate_sampled(new, u2, ud2, 1e-3, start='equilibrium').point_acceleration,
                               atol=1e-12)
    assert sim.proc.poll() is None and rail.proc.poll() is None


def test_malformed_excitation_is_rejected_and_the_node_keeps_running(start_node, rclpy_node):
    from hsehv_sim.nodes.qos import STREAM_QOS

    listener = Listener(rclpy_node)
    sim = start_node('hsehv_sim', 'simulator')
    listener.wait_for_simulator(rclpy_node, sim)
    pub = rclpy_node.create_publisher(ShoeExcitation, 'shoe_excitation', STREAM_QOS)
    assert rclpy_node.spin_until(lambda: pub.get_subscription_count() >= 1, 20.0)
    time.sleep(1.0)  # both ends of the new pair must have matched before a volatile publish
    bad = ShoeExcitation(trip=1, first_sequence=0, dt=1e-3, trip_time=[0.0, 1e-3], car_height=[0.0, 0.0],
                         car_speed=[0.0, 0.0], car_acceleration=[0.0, 0.0], displacement=[0.0] * 5,
                         velocity=[0.0] * 8)
    pub.publish(bad)
    nan = ShoeExcitation(trip=1, first_sequence=0, dt=1e-3, trip_time=[0.0], car_height=[0.0], car_speed=[0.0],
                         car_acceleration=[0.0], displacement=[float('nan'), 0, 0, 0], velocity=[0.0] * 4)
    pub.publish(nan)
    good = ShoeExcitation(trip=1, first_sequence=0, dt=1e-3, trip_time=[0.0, 1e-3], car_height=[0.0, 0.0],
                          car_speed=[0.0, 0.0], car_acceleration=[0.0, 0.0], displacement=[1e-3] * 8,
                          velocity=[0.0] * 8, trip_end=True)
    pub.publish(good)
    assert rclpy_node.spin_until(lambda: len(listener.imu) >= 2, 20.0), sim.output()
    time.sleep(0.5)
    log = sim.output()
    assert 'inconsistent block' in log and 'non-finite' in log
    assert sim.proc.poll() is None
