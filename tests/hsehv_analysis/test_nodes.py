"""Recorder and analyser nodes over DDS (private domain, loopback)."""

from __future__ import annotations

import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from hsehv_analysis.iso.analysis import analyse
from hsehv_analysis.recordings.bagwriter import write_bag
from hsehv_analysis.recordings.synthetic import trip

REPO = Path(__file__).resolve().parents[2]
LIB = REPO / 'install' / 'hsehv_analysis' / 'lib' / 'hsehv_analysis'

pytestmark = [
    pytest.mark.ros,
    pytest.mark.skipif(not (LIB / 'recorder').exists(), reason='workspace not built'),
]


@pytest.fixture
def node_ctx(ros_env_for: dict[str, str]):
    import rclpy

    ctx = rclpy.Context()
    # The domain goes to this context only: the process environment stays the run's.
    rclpy.init(context=ctx, domain_id=int(ros_env_for['ROS_DOMAIN_ID']))
    node = rclpy.create_node('test_driver', context=ctx)
    from rclpy.executors import SingleThreadedExecutor

    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    yield node, ex
    node.destroy_node()
    rclpy.shutdown(context=ctx)


def spin_until(ex, cond, timeout: float) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        ex.spin_once(timeout_sec=0.02)
        if cond():
            return True
    return cond()


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_recorder_keeps_every_acknowledged_message(node_ctx, ros_env_for, tmp_path: Path, sig: int) -> None:
    from rosbags.rosbag2 import Reader
    from std_msgs.msg import Float64, UInt64

    node, ex = node_ctx
    bag = tmp_path / 'rec'
    proc = subprocess.Popen(
        [str(LIB / 'recorder'), '--ros-args', '-p', 'topics:=[data]', '-p', f'output:={bag}'],
        env=ros_env_for,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    acks: list[int] = []
    node.create_subscription(UInt64, 'recorder/count', lambda m: acks.append(m.data), 100)
    pub = node.create_publisher(Float64, 'data', 100)
    try:
        assert spin_until(ex, lambda: pub.get_subscription_count() > 0, 20), 'recorder did not subscribe'
        time.sleep(0.5)
        i = 0
        while not acks or acks[-1] < 150:
            pub.publish(Float64(data=float(i)))
            i += 1
            ex.spin_once(timeout_sec=0.005)
            assert i < 20000
        proc.send_signal(sig)
        out, _ = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, out
    with Reader(bag) as reader:
        from rosbags.typesys import Stores, get_typestore

        ts = get_typestore(Stores.ROS2_JAZZY)
        values = [ts.deserialize_cdr(raw, c.msgtype).data for c, _, raw in reader.messages()]
    assert len(values) >= max(acks)
    assert values == [float(k) for k in range(i)]  # every message sent before the signal, in order
    assert f'with {len(values)} messages' in out


def test_analyser_live_and_service(node_ctx, ros_env_for, tmp_path: Path) -> None:
    from builtin_interfaces.msg import Time
    from hsehv_msgs.msg import RideQuality
    from hsehv_msgs.srv import AnalyseBag
    from sensor_msgs.msg import Imu

    node, ex = node_ctx
    proc = subprocess.Popen(
        [str(LIB / 'analyser'), '--ros-args', '-p', 'sample_rate:=256.0', '-p', 'timeout:=1.0'],
        env=ros_env_for,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    got: list[RideQuality] = []
    node.create_subscription(RideQuality, 'ride_quality', got.append, 10)
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    reliable = QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=10000, reliability=ReliabilityPolicy.RELIABLE
    )
    pub = node.create_publisher(Imu, 'car/imu', reliable)
    try:
        assert spin_until(ex, lambda: pub.get_subscription_count() > 0, 20), 'analyser did not subscribe'
        time.sleep(0.5)
        tr = trip(fs=256.0, cruise=3.0, t_start=100.0)
        rec = tr.recording
        for k in range(len(rec)):
            m = Imu()
            t = rec.times[k]
            sec, nanosec = divmod(int(round(t * 1e9)), 1_000_000_000)
            m.header.stamp = Time(sec=sec, nanosec=nanosec)
            m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z = (
                rec.x[k],
                rec.y[k],
                rec.z[k],
            )
            pub.publish(m)
            if k % 256 == 0:
                ex.spin_once(timeout_sec=0.0)
        bad = Imu()
        bad.linear_acceleration.z = float('nan')
        pub.publish(bad)
        assert spin_until(ex, lambda: bool(got), 20), 'no RideQuality received'
        ref = analyse(rec)[0]
        live = got[0]
        assert live.boundary_mode == 'velocity_plateau'
        assert live.y.max_peak_to_peak == pytest.approx(ref.vibration['y'].pp.max_pkpk, rel=0.02)
        assert live.v_max == pytest.approx(ref.motion.v_max, rel=0.01)
        assert live.jerk_max == pytest.approx(ref.motion.jerk_max, rel=0.08)  # shorter live post-roll

        write_bag(tmp_path / 'bag', rec)
        cli = node.create_client(AnalyseBag, 'analyser/analyse_bag')
        assert cli.wait_for_service(timeout_sec=10)
        for path, ok in (
            (str(tmp_path / 'bag'), True),
            (str(tmp_path / 'missing'), False),
            (str(tmp_path / 'bag'), True),
        ):
            fut = cli.call_async(AnalyseBag.Request(path=path))
            assert spin_until(ex, fut.done, 30)
            resp = fut.result()
            assert resp.success is ok, resp.message
            if ok:
                assert len(resp.runs) == 1
                assert resp.runs[0].y.max_peak_to_peak == pytest.approx(
                    ref.vibration['y'].pp.max_pkpk, rel=1e-6
                )
            else:
                assert resp.message
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
    assert np.isfinite(live.z.max_peak_to_peak)
