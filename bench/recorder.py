"""Benchmark of the recorder node against stop signals and SIGKILL; prints ONE JSON object.

Real nodes over real DDS (installed rail_profile, simulator and recorder), in a private network
namespace where possible:

- ``recorder_lost_on_sigint``: a 100 m trip at time scale 10 (1 kHz Imu published at about 10 kHz);
  SIGINT to the recorder the moment this process sees the trip's last car/state block; the Imu the
  simulator sent (the sample count it logs at the end of the trip) minus those in the bag. Worst of the runs
  (--quick: 1 run, else 3). 0 expected.
- ``recorder_kept_after_sigkill_fraction``: a trip in real time, SIGKILL to the recorder mid-trip (once
  its ``~/count`` passed 4000, 8000, 12000); messages read from the bag it left (without repair) over
  the count the recorder had published just before. Worst of the runs over MCAP and sqlite3. >= 0.9
  expected (the loss is at most one flush period, 0.25 s).

Run: ``. scripts/env.sh && python bench/recorder.py [--quick]``.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(REPO / 'src' / 'hsehv_analysis'), str(REPO / 'src' / 'hsehv_core')]


def exe(package: str, name: str) -> str:
    return str(REPO / 'install' / package / 'lib' / package / name)


class Graph:
    """Node processes of one scenario and an in-process rclpy node that watches them."""

    def __init__(self, tmp: Path) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.tmp = tmp
        tmp.mkdir(parents=True, exist_ok=True)
        self.env = dict(os.environ, ROS_LOG_DIR=str(tmp / 'roslog'), PYTHONUNBUFFERED='1')
        self.procs: list[subprocess.Popen] = []
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(f'bench_recorder_{os.getpid()}', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def start(self, package: str, name: str, *args: str) -> subprocess.Popen:
        log = (self.tmp / f'{name}-{len(self.procs)}.log').open('w')
        proc = subprocess.Popen(
            [exe(package, name), *args], env=self.env, stdout=log, stderr=subprocess.STDOUT
        )
        self.procs.append(proc)
        return proc

    def spin_until(self, predicate, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)
            if predicate():
                return True
        return predicate()

    def close(self) -> None:
        for proc in self.procs:
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        for proc in self.procs:
            try:
                proc.wait(15)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.shutdown()


def _qos():
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10000, reliability=ReliabilityPolicy.RELIABLE)


def _bag_count(bag: Path) -> int:
    from hsehv_analysis.recordings.bagreader import BagSource

    return sum(len(r) for r in BagSource(bag, topic='/car/imu').chunks())


def _sent_by_simulator(log: Path, timeout: float = 30.0) -> int:
    import re

    end = time.monotonic() + timeout
    while time.monotonic() < end:
        found = re.search(r'trip \d+ done: (\d+) samples so far', log.read_text())
        if found:
            return int(found.group(1))
        time.sleep(0.05)
    raise RuntimeError('simulator did not report the trip')


def sigint_at_trip_end(tmp: Path) -> dict[str, int]:
    from hsehv_msgs.msg import CarState

    g = Graph(tmp)
    try:
        ended: list[bool] = []
        g.node.create_subscription(CarState, 'car/state', lambda m: m.trip_end and ended.append(True), _qos())
        bag = tmp / 'sigint'
        rec = g.start(
            'hsehv_analysis', 'recorder', '--ros-args', '-p', 'topics:=[car/imu]', '-p', f'output:={bag}'
        )
        g.start('hsehv_sim', 'simulator')
        sim_log = tmp / 'simulator-1.log'
        if not g.spin_until(lambda: g.node.count_subscribers('car/imu') >= 1, 60):
            raise RuntimeError('recorder did not subscribe')
        g.start('hsehv_sim', 'rail_profile', '--ros-args', '-p', 'time_scale:=10.0')
        if not g.spin_until(lambda: bool(ended), 300):
            raise RuntimeError('trip did not end')
        rec.send_signal(signal.SIGINT)  # the moment this process sees the trip's last block
        rec.wait(120)
        sent = _sent_by_simulator(sim_log)
        got = _bag_count(bag)
        return {'sent': sent, 'in_bag': got, 'lost': sent - got, 'rc': rec.returncode}
    finally:
        g.close()


def sigkill_mid_trip(tmp: Path, storage: str, after: int) -> dict[str, float]:
    from std_msgs.msg import UInt64

    g = Graph(tmp)
    try:
        counts = [0]
        g.node.create_subscription(UInt64, 'recorder/count', lambda m: counts.__setitem__(0, m.data), 100)
        bag = tmp / f'kill_{storage}_{after}'
        rec = g.start(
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
        g.start('hsehv_sim', 'simulator')
        if not g.spin_until(lambda: g.node.count_subscribers('car/imu') >= 1, 60):
            raise RuntimeError('recorder did not subscribe')
        g.start('hsehv_sim', 'rail_profile', '--ros-args', '-p', 'motion.travel:=150.0')
        if not g.spin_until(lambda: counts[0] >= after, 120):
            raise RuntimeError(f'recorder count stayed at {counts[0]}')
        received = counts[0]
        rec.kill()
        rec.wait(10)
        kept = _bag_count(bag)
        return {'received': received, 'kept': kept, 'fraction': kept / received}
    finally:
        g.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--quick', action='store_true', help='one SIGINT run, one SIGKILL point per storage')
    args = ap.parse_args()
    os.environ.setdefault('ROS_DOMAIN_ID', str(random.randint(100, 200)))
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    with tempfile.TemporaryDirectory(prefix='hsehv_bench_recorder_') as d:
        tmp = Path(d)
        sigint = [sigint_at_trip_end(tmp / f's{i}') for i in range(1 if args.quick else 3)]
        points = [4000] if args.quick else [4000, 8000, 12000]
        kills = {s: [sigkill_mid_trip(tmp / f'k{s}{p}', s, p) for p in points] for s in ('mcap', 'sqlite3')}
    print(
        json.dumps(
            {
                'recorder_lost_on_sigint': max(r['lost'] for r in sigint),
                'recorder_sigint_runs': sigint,
                'recorder_kept_after_sigkill_fraction': round(
                    min(k['fraction'] for ks in kills.values() for k in ks), 4
                ),
                'recorder_sigkill_runs': kills,
            },
            indent=1,
        )
    )


if __name__ == '__main__':
    if os.environ.get('HSEHV_NETNS') != '1':
        os.execvp('bash', ['bash', str(REPO / 'scripts' / 'in-netns.sh'), sys.executable, *sys.argv])
    main()
