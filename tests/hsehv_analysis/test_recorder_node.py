"""The installed recorder over real DDS: stop signals, SIGKILL, a full disk, refused outputs.

Every test starts the recorder executable (and, where a trip is needed, the installed rail_profile and
simulator) in the private test domain and reads what it wrote with the library and with rosbags.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from hsehv_analysis.recordings.bagreader import BagSource
from hsehv_analysis.repair import REPAIR_COMMAND

REPO = Path(__file__).resolve().parents[2]
LIB_PATH = f'{REPO / "src" / "hsehv_core"}:{REPO / "src" / "hsehv_analysis"}'
"""PYTHONPATH of a library-only process: hsehv_analysis and what it needs."""

pytestmark = [pytest.mark.ros]


def _stream_qos():
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10000, reliability=ReliabilityPolicy.RELIABLE)


def _imu(i: int):
    from sensor_msgs.msg import Imu

    m = Imu()
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(1_000_000_000 + i * 1_000_000, 1_000_000_000)
    m.header.frame_id = 'car'
    m.linear_acceleration.y = float(i)  # the message's own sequence number
    return m


def _bag_values(bag: Path) -> list[float]:
    """linear_acceleration.y of every Imu in a (closed) bag, in log-time order, read by rosbags."""
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        return [
            reader.deserialize(raw, c.msgtype).linear_acceleration.y
            for c, _, raw in reader.messages()
            if c.msgtype == 'sensor_msgs/msg/Imu'
        ]


def _one_line(text: str) -> str:
    lines = [ln for ln in text.strip().splitlines() if ln.strip()]
    assert len(lines) == 1, text
    assert 'Traceback' not in text
    return lines[0]


class Counts:
    """What the test node saw of the recorder's ``~/count``."""

    def __init__(self, node) -> None:
        from std_msgs.msg import UInt64

        self.values: list[int] = []
        self.sub = node.create_subscription(
            UInt64, 'recorder/count', lambda m: self.values.append(m.data), 100
        )

    @property
    def last(self) -> int:
        return self.values[-1] if self.values else 0


def _wait_exit(proc: subprocess.Popen, timeout: float = 60.0) -> int:
    try:
        return proc.wait(timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        pytest.fail('recorder did not exit')


# ---------------------------------------------------------------------------------------------------
# A stop signal the moment a trip ends: every Imu the simulator sent is in the bag


def _sent_by_simulator(sim, timeout: float = 30.0) -> int:
    """The Imu count the simulator logs when a trip ends (one Imu per integrated sample)."""
    import re

    end = time.monotonic() + timeout
    while time.monotonic() < end:
        found = re.search(r'trip \d+ done: (\d+) samples so far', sim.output())
        if found:
            return int(found.group(1))
        time.sleep(0.05)
    pytest.fail(f'simulator did not report the trip: {sim.output()[-500:]}')


@pytest.mark.slow
@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_signal_at_trip_end_keeps_every_imu_sent(start_node, rclpy_node, tmp_path: Path, sig: int) -> None:
    from hsehv_msgs.msg import CarState

    node = rclpy_node
    ended = []
    node.create_subscription(
        CarState, 'car/state', lambda m: m.trip_end and ended.append(True), _stream_qos()
    )
    bag = tmp_path / 'trip'
    rec = start_node(
        'hsehv_analysis', 'recorder', '--ros-args', '-p', 'topics:=[car/imu]', '-p', f'output:={bag}'
    )
    sim = start_node('hsehv_sim', 'simulator')
    assert node.spin_until(lambda: node.count_subscribers('car/imu') >= 1, 60), rec.output()
    start_node('hsehv_sim', 'rail_profile', '--ros-args', '-p', 'time_scale:=10.0')
    assert node.spin_until(lambda: bool(ended), 180), 'trip did not end'
    rec.proc.send_signal(sig)  # the moment the test sees the trip's last car/state block
    rc = _wait_exit(rec.proc)
    out = rec.output()
    assert rc == 0, out
    assert 'Traceback' not in out
    sent = _sent_by_simulator(sim)
    assert sent > 15000  # a 100 m trip at 1 kHz
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        stamps = [reader.deserialize(raw, c.msgtype).header.stamp for c, _, raw in reader.messages()]
    got = np.array([s.sec * 1_000_000_000 + s.nanosec for s in stamps], dtype=np.int64)
    assert got.size == sent, f'{sent - got.size} of {sent} Imu missing from the bag'
    np.testing.assert_array_equal(
        np.sort(got), np.arange(sent) * 1_000_000
    )  # every sample of the trip, 1 ms apart
    assert f'with {sent} messages (received {sent}' in out


# ---------------------------------------------------------------------------------------------------
# SIGKILL mid-trip: the bag keeps what was flushed, is read directly, and is repaired


@pytest.mark.slow
@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_sigkill_mid_trip_bag_read_then_repaired(
    start_node, rclpy_node, tmp_path: Path, storage: str
) -> None:
    node = rclpy_node
    counts = Counts(node)
    bag = tmp_path / 'killed'
    rec = start_node(
        'hsehv_analysis',
        'recorder',
        '--ros-args',
        '-p',
        'topics:=[car/imu]',
        '-p',
        f'output:={bag}',
        '-p',
        f'storage:={storage}',
    )
    start_node('hsehv_sim', 'simulator')
    assert node.spin_until(lambda: node.count_subscribers('car/imu') >= 1, 60), rec.output()
    start_node('hsehv_sim', 'rail_profile')  # real time: a 100 m trip takes about 19 s
    assert node.spin_until(lambda: counts.last >= 4500, 120), f'recorder count {counts.last}'
    rec.proc.kill()
    rec.proc.wait(10)
    received = counts.last
    assert not (bag / 'metadata.yaml').exists()

    src = BagSource(bag, topic='/car/imu')
    kept = sum(len(r) for r in src.chunks())
    warnings = ' '.join(src.summary_warnings())
    assert kept >= 0.9 * received, f'{kept} of {received} received kept'
    assert f'{REPAIR_COMMAND} {bag}' in warnings

    cli = subprocess.run(
        [sys.executable, '-m', 'hsehv_analysis.repair', str(bag)],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, 'PYTHONPATH': LIB_PATH},
    )
    assert cli.returncode == 0, cli.stderr
    assert f'{kept} messages' in _one_line(cli.stdout)
    from rosbags.rosbag2 import Reader

    with Reader(bag) as reader:  # a normal bag again
        assert reader.message_count == kept
        assert sum(1 for _ in reader.messages()) == kept
    again = BagSource(bag, topic='/car/imu')
    assert sum(len(r) for r in again.chunks()) == kept
    assert not any('repair' in w for w in again.summary_warnings())


# ---------------------------------------------------------------------------------------------------
# Stop signals while messages flow: exit 0, no traceback, no gap in the bag


@pytest.mark.parametrize('sig,times', [(signal.SIGINT, 2), (signal.SIGTERM, 1)])
def test_signals_while_messages_flow(start_node, rclpy_node, tmp_path: Path, sig: int, times: int) -> None:
    from sensor_msgs.msg import Imu

    node = rclpy_node
    counts = Counts(node)
    bag = tmp_path / 'flow'
    rec = start_node(
        'hsehv_analysis', 'recorder', '--ros-args', '-p', 'topics:=[data]', '-p', f'output:={bag}'
    )
    pub = node.create_publisher(Imu, 'data', _stream_qos())
    assert node.spin_until(lambda: pub.get_subscription_count() >= 1, 60), rec.output()
    i = 0
    while counts.last < 2000 and i < 200000:
        pub.publish(_imu(i))
        i += 1
        if i % 200 == 0:
            time.sleep(0.01)
    for _ in range(times):
        rec.proc.send_signal(sig)
        for _ in range(100):  # messages keep flowing while the recorder stops
            pub.publish(_imu(i))
            i += 1
        time.sleep(0.05)
    rc = _wait_exit(rec.proc)
    out = rec.output()
    assert rc == 0, out
    assert 'Traceback' not in out
    values = _bag_values(bag)
    assert len(values) >= counts.last
    assert values == [float(k) for k in range(len(values))]  # a prefix of what was sent: no gap


# ---------------------------------------------------------------------------------------------------
# Start-up refusals: one line, exit 2, nothing created


def _run_recorder(executable, env, *args: str, timeout: float = 60.0) -> subprocess.CompletedProcess[str]:
    path = executable('hsehv_analysis', 'recorder')
    return subprocess.run(
        [str(path), '--ros-args', *args], env=env, capture_output=True, text=True, timeout=timeout
    )


@pytest.mark.parametrize(
    'param,words',
    [
        ('storage:=zip', 'storage'),
        ('reliability:=sometimes', 'reliability'),
        ('flush_period:=5.0', 'flush_period'),
        ('topics:=[]', 'topics'),
        ('topics:=[bad topic]', 'topics'),
    ],
)
def test_invalid_parameter_exit_2_one_line(
    executable, ros_env_for, tmp_path: Path, param: str, words: str
) -> None:
    out = _run_recorder(executable, ros_env_for, '-p', f'output:={tmp_path / "bag"}', '-p', param)
    assert out.returncode == 2, out.stdout + out.stderr
    line = _one_line(out.stderr)
    assert line.startswith('recorder: ') and words in line, line
    assert not (tmp_path / 'bag').exists()


def test_existing_output_exit_2_one_line(executable, ros_env_for, tmp_path: Path) -> None:
    bag = tmp_path / 'taken'
    bag.mkdir()
    (bag / 'keep.txt').write_text('mine')
    out = _run_recorder(executable, ros_env_for, '-p', f'output:={bag}')
    assert out.returncode == 2, out.stdout + out.stderr
    assert 'exists' in _one_line(out.stderr)
    assert sorted(p.name for p in bag.iterdir()) == ['keep.txt']


def _mount_namespace_or_skip() -> None:
    probe = subprocess.run(
        [
            'unshare',
            '-m',
            'bash',
            '-c',
            'd=$(mktemp -d) && mount -t tmpfs -o size=64k tmpfs "$d"'
            ' && umount "$d"; rc=$?; rmdir "$d"; exit $rc',
        ],
        capture_output=True,
        text=True,
    )
    if shutil.which('unshare') is None or probe.returncode != 0:
        pytest.skip(f'no private mount namespace with tmpfs here (unshare -m: {probe.stderr.strip()[:80]})')


def _in_tmpfs(executable, mount: Path, options: str, args: list[str], copy_to: Path | None) -> list[str]:
    """Command running the recorder with a fresh tmpfs at ``mount`` (private mount namespace).

    What the recorder wrote is copied to ``copy_to`` before the namespace and its tmpfs go away.
    """
    copy = f'cp -a "$M"/. "{copy_to}"/;' if copy_to is not None else ''
    script = f'M="{mount}"; mount -t tmpfs -o {options} tmpfs "$M" || exit 99; "$@"; rc=$?; {copy} exit $rc'
    return [
        'unshare',
        '-m',
        'bash',
        '-c',
        script,
        '_',
        str(executable('hsehv_analysis', 'recorder')),
        '--ros-args',
        *args,
    ]


def test_read_only_output_folder_exit_2_one_line(executable, ros_env_for, tmp_path: Path) -> None:
    _mount_namespace_or_skip()
    mount = tmp_path / 'ro'
    mount.mkdir()
    cmd = _in_tmpfs(executable, mount, 'ro,size=256k', ['-p', f'output:={mount / "bag"}'], None)
    out = subprocess.run(cmd, env=ros_env_for, capture_output=True, text=True, timeout=60)
    assert out.returncode == 2, out.stdout + out.stderr
    assert 'read-only' in _one_line(out.stderr)


@pytest.mark.slow
@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_full_disk_closes_the_bag_with_what_fitted(
    executable, ros_env_for, rclpy_node, tmp_path: Path, storage: str
) -> None:
    _mount_namespace_or_skip()
    from sensor_msgs.msg import Imu

    node = rclpy_node
    mount = tmp_path / 'small'
    mount.mkdir()
    saved = tmp_path / 'saved'
    saved.mkdir()
    cmd = _in_tmpfs(
        executable,
        mount,
        'size=1536k',
        ['-p', 'topics:=[data]', '-p', f'output:={mount / "bag"}', '-p', f'storage:={storage}'],
        saved,
    )
    log = tmp_path / 'recorder.log'
    with log.open('w') as f:
        proc = subprocess.Popen(cmd, env=ros_env_for, stdout=f, stderr=subprocess.STDOUT)
    try:
        pub = node.create_publisher(Imu, 'data', _stream_qos())
        assert node.spin_until(lambda: pub.get_subscription_count() >= 1, 60), log.read_text()
        i = 0
        deadline = time.monotonic() + 120
        while proc.poll() is None and time.monotonic() < deadline:
            pub.publish(_imu(i))
            i += 1
            if i % 100 == 0:
                time.sleep(0.02)  # about 4 kHz
        rc = _wait_exit(proc, 60)
    finally:
        if proc.poll() is None:
            proc.kill()
    out = log.read_text()
    assert rc == 1, out
    assert 'Traceback' not in out
    errors = [ln for ln in out.splitlines() if 'disk full' in ln]
    assert len(errors) == 1, out
    bag = saved / 'bag'
    assert (bag / 'metadata.yaml').is_file(), out  # closed: a normal bag
    values = _bag_values(bag)
    assert len(values) > 1000
    assert values == [float(k) for k in range(len(values))]  # everything up to what fitted, no gap
    assert f'with the {len(values)} messages that fitted' in errors[0], errors[0]
