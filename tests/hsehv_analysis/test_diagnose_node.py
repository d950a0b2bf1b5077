"""The installed analyser with ``diagnose:=true`` over real DDS: one RideDiagnostics per run, the same as
the library's diagnosis of the same samples; none without the parameter."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hsehv_analysis.diagnosis.diagnose import DiagnosisOptions, diagnose_run
from hsehv_analysis.iso.analysis import AnalysisOptions, analyse
from hsehv_analysis.recordings.recording import Recording
from hsehv_analysis.recordings.synthetic import trip

pytestmark = [pytest.mark.ros]

FS = 256.0
IMPULSE_TIMES = (9.0, 12.5)


def _ride() -> Recording:
    """A 256 Hz trip with two sharp horizontal knocks (jolts) and a sway (events: a Hann-windowed
    1.5 Hz burst of 0.6 m/s^2 for 1 s, above the weighted noise floor) during the constant speed."""
    tr = trip(fs=FS, cruise=6.0, t_start=100.0, seed=3)
    rec = tr.recording
    y = rec.y.copy()
    for t in IMPULSE_TIMES:
        k = int(round(t * FS))
        y[k] += 0.08
        y[k + 1] -= 0.04
    rel = rec.times - rec.times[0]
    sway = (rel >= 10.0) & (rel < 11.0)
    y[sway] += 0.6 * np.sin(2 * np.pi * 1.5 * (rel[sway] - 10.0)) * np.sin(np.pi * (rel[sway] - 10.0)) ** 2
    return Recording(rec.times, rec.x, y, rec.z, source='knocks', sample_rate=FS, origin=rec.origin)


def _publish(node, rec: Recording) -> None:
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import Imu

    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10000, reliability=ReliabilityPolicy.RELIABLE)
    pub = node.create_publisher(Imu, 'car/imu', qos)
    assert node.spin_until(lambda: pub.get_subscription_count() > 0, 30), 'analyser did not subscribe'
    for k in range(len(rec)):
        m = Imu()
        m.header.stamp.sec, m.header.stamp.nanosec = divmod(int(round(rec.times[k] * 1e9)), 1_000_000_000)
        m.linear_acceleration.x = float(rec.x[k])
        m.linear_acceleration.y = float(rec.y[k])
        m.linear_acceleration.z = float(rec.z[k])
        pub.publish(m)


def test_analyser_publishes_the_library_diagnosis(start_node, rclpy_node) -> None:
    from hsehv_msgs.msg import RideDiagnostics, RideQuality

    rec = _ride()
    got: list[RideDiagnostics] = []
    quality: list[RideQuality] = []
    rclpy_node.create_subscription(RideDiagnostics, 'ride_diagnostics', got.append, 10)
    rclpy_node.create_subscription(RideQuality, 'ride_quality', quality.append, 10)
    analyser = start_node(
        'hsehv_analysis',
        'analyser',
        '--ros-args',
        '-p',
        'diagnose:=true',
        '-p',
        f'sample_rate:={FS}',
        '-p',
        'timeout:=1.0',
    )
    _publish(rclpy_node, rec)
    assert rclpy_node.spin_until(lambda: got, 120), 'no RideDiagnostics'
    assert len(quality) == 1
    msg = got[0]
    offline = diagnose_run(analyse(rec, AnalysisOptions(keep_traces=True))[0], DiagnosisOptions())
    assert msg.direction == 1 and msg.run_index == 0
    assert math.isclose(
        msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9, offline.end_stamp, abs_tol=1e-6
    )
    # the knocks, at their heights, as the library finds them
    ys = [(t, h) for a, t, h in zip(msg.jolt_axis, msg.jolt_time, msg.jolt_height) if a == 'y']
    want = [(j.t_s, j.height_m) for j in offline.jolts if j.axis == 'y']
    assert len(ys) == len(want) == len(IMPULSE_TIMES)
    # times to the sample; heights to 1 mm (the live run's rest level comes from its own pre-roll)
    np.testing.assert_allclose(np.array(ys)[:, 0], np.array(want)[:, 0], atol=1e-9)
    np.testing.assert_allclose(np.array(ys)[:, 1], np.array(want)[:, 1], atol=1e-3)
    for (t, _), t_true in zip(ys, IMPULSE_TIMES):
        assert abs(t - t_true) < 2.0 / FS
    assert offline.events and len(msg.event_time) == len(offline.events)
    np.testing.assert_allclose(msg.event_time, [e.t_s for e in offline.events], atol=1e-9)
    np.testing.assert_allclose(msg.event_peak_to_peak, [e.pkpk for e in offline.events], rtol=1e-5)
    assert len(msg.peak_frequency) == 15 and set(msg.peak_axis) == {'x', 'y', 'z'}
    # 6 s of constant speed: no modes, and the message says why
    assert list(msg.mode_frequency) == []
    assert any(w.startswith('modes y:') for w in msg.warnings)
    assert msg.heights_reliable
    # a tool that joins after the ride is sent the diagnosis too (transient-local results)
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    late: list[RideDiagnostics] = []
    qos = QoSProfile(
        depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
    )
    rclpy_node.create_subscription(RideDiagnostics, 'ride_diagnostics', late.append, qos)
    assert rclpy_node.spin_until(lambda: late, 30), 'a late subscriber got no diagnosis'
    assert len(late) == 1 and list(late[0].jolt_time) == list(msg.jolt_time)
    analyser.stop()


def test_no_diagnostics_without_the_parameter(start_node, rclpy_node) -> None:
    from hsehv_msgs.msg import RideDiagnostics, RideQuality

    got: list[RideDiagnostics] = []
    quality: list[RideQuality] = []
    rclpy_node.create_subscription(RideDiagnostics, 'ride_diagnostics', got.append, 10)
    rclpy_node.create_subscription(RideQuality, 'ride_quality', quality.append, 10)
    start_node('hsehv_analysis', 'analyser', '--ros-args', '-p', f'sample_rate:={FS}', '-p', 'timeout:=1.0')
    _publish(rclpy_node, _ride())
    assert rclpy_node.spin_until(lambda: quality, 120), 'no RideQuality'
    assert rclpy_node.count_publishers('ride_diagnostics') == 0
    assert got == []
