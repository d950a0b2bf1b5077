#!/usr/bin/env python3
"""Active guide in the ROS graph: lockstep speed and agreement with the in-process evaluation.

Prints one JSON object:

- ``lockstep_round_trips_per_s``: samples per wall second of a constant-speed ride through
  rail_profile -> simulator (active) <-> guide_controller over DDS (separate processes, loopback),
  per controller: each sample is one guide/sensors -> guide/force round trip plus the plant step,
  the controller step and the simulator's car/imu and car/state publishing. Timed in a subscriber
  here from the first to the last CarState block (rail_profile runs at time_scale 1000, so the
  excitation is never what waits).
- ``graph_vs_inprocess``: the same ride (rail, rail seed, sensor seed, nominal KLK2 controller on a
  mismatched plant, default actuator) through the graph and through
  ``hsehv_control.evaluate.evaluate`` in this process: relative difference of Wd A95 and max pk-pk,
  largest difference of the applied forces [N], samples unanswered.
- ``cpu_us_per_round_trip``: per controller, the CPU time (all threads, from /proc) of the simulator,
  the guide_controller and rail_profile between the first and the last CarState block, per sample
  [us]: what the loop costs, which a loaded machine inflates less than the wall rate.
- ``bare_echo_round_trips_per_s``: a bare echo over the same QoS between two processes (no plant, no
  controller, nothing else published): what DDS and the scheduler of this machine allow at the time;
  with ``load_average_1min`` it tells a loaded machine from a slow loop.

Run: ``. scripts/env.sh && python bench/control_graph.py [--quick]`` (after ``make setup``; runs itself
in a private network namespace).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import random
import sys
import tempfile
import threading
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np

REPO = Path(__file__).resolve().parents[1]
for pkg in ('hsehv_sim', 'hsehv_control', 'hsehv_analysis', 'hsehv_opt', 'hsehv_bringup', 'hsehv_ros'):
    sys.path.insert(0, str(REPO / 'src' / pkg))

from hsehv_bringup.graph import Graph  # noqa: E402
from hsehv_control.evaluate import evaluate, make_rail, ride_figures  # noqa: E402
from hsehv_sim.car import KLK2  # noqa: E402

PLANT = dataclasses.replace(KLK2, m=KLK2.m * 1.08, k=KLK2.k * 0.9, c=KLK2.c * 1.2)
SPEED = 7.0
SEED = 3


def cpu_seconds(pid: int) -> float:
    """CPU time (user + system, all threads) of a running process [s]."""
    with open(f'/proc/{pid}/stat') as f:
        fields = f.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def graph_ride(controller: str, travel: float, log_dir: Path) -> dict:
    """One constant-speed ride through the graph; the CarState blocks and the wall time of the loop."""
    import rclpy
    from hsehv_msgs.msg import CarState
    from rclpy.executors import SingleThreadedExecutor

    from hsehv_ros.qos import STREAM_QOS

    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=int(os.environ['ROS_DOMAIN_ID']))
    node = rclpy.create_node('bench_control_graph', context=context)
    blocks: list[tuple[float, CarState]] = []
    procs: dict[str, int] = {}
    cpu: list[dict[str, float]] = []  # CPU of each node at the first and at the last block [s]

    def on_state(m: CarState) -> None:
        if not blocks or m.trip_end:
            cpu.append({name: cpu_seconds(pid) for name, pid in procs.items()})
        blocks.append((time.monotonic(), m))

    node.create_subscription(CarState, 'car/state', on_state, STREAM_QOS)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    spin = threading.Thread(target=executor.spin, daemon=True)
    spin.start()
    graph = Graph(log_dir=log_dir / controller, env=dict(os.environ))
    try:
        procs['simulator'] = graph.start(
            'hsehv_sim', 'simulator', m=PLANT.m, k=PLANT.k, c=PLANT.c, active=True, answer_timeout=5.0
        ).proc.pid
        procs['guide_controller'] = graph.start(
            'hsehv_control', 'guide_controller', controller=controller
        ).proc.pid
        procs['rail_profile'] = graph.start(
            'hsehv_sim',
            'rail_profile',
            **{
                'profile.type': 'random',
                'profile.seed': SEED,
                'motion.type': 'constant',
                'motion.speed': SPEED,
                'motion.duration': travel / SPEED,
                'time_scale': 1000.0,
                'wait_for': ['shoe_excitation=1', 'car/state=1', 'guide/sensors=1'],
                'wait_timeout': 300.0,
            },
        ).proc.pid
        end = time.monotonic() + 1800.0
        while time.monotonic() < end and not any(m.trip_end for _, m in blocks):
            time.sleep(0.05)
        if not any(m.trip_end for _, m in blocks):
            msg = f'{controller}: the ride did not end (logs in {log_dir})'
            raise RuntimeError(msg)
        time.sleep(0.5)
        problems = graph.stop_all()
    finally:
        graph.stop_all()
        executor.shutdown()
        spin.join(5.0)
        node.destroy_node()
        rclpy.shutdown(context=context)
    samples = [m for _, m in blocks if len(m.trip_time)]
    n = sum(len(m.trip_time) for m in samples)
    wall = blocks[-1][0] - blocks[0][0]
    first = len(samples[0].trip_time)
    ride = SimpleNamespace(
        t=np.concatenate([np.asarray(m.trip_time) for m in samples]),
        ay=np.concatenate([np.asarray(m.y_ddot) for m in samples]),
        force=np.concatenate([np.asarray(m.force).reshape(-1, 4) for m in samples]),
    )
    ride.command = ride.force
    return {
        'ride': ride,
        'samples': n,
        'round_trips_per_s': (n - first) / wall if wall > 0 else float('nan'),
        'cpu_us_per_round_trip': {
            name: round((cpu[-1][name] - cpu[0][name]) / (n - first) * 1e6, 1)
            for name in procs
            if name in cpu[0] and name in cpu[-1]
        },
        'unanswered': int(sum(m.force_missing for m in samples)),
        'problems': problems,
    }


ECHO = """
import sys, time, rclpy
from hsehv_msgs.msg import GuideForce, GuideSensors
from hsehv_ros.lockstep import LOCKSTEP_QOS, DirectSubscription
rclpy.init()
node = rclpy.create_node('bench_echo')
sub = DirectSubscription(node, GuideSensors, 'bench/sensors', LOCKSTEP_QOS)
pub = node.create_publisher(GuideForce, 'bench/force', LOCKSTEP_QOS)
out = GuideForce()
end = time.monotonic() + float(sys.argv[1])
while time.monotonic() < end and rclpy.ok():
    try:
        m = sub.take()
    except Exception:  # the context went down with SIGTERM
        break
    if m is None:
        sub.wait(0.1)
        continue
    out.header = m.header
    out.sequence = m.sequence
    pub.publish(out)
"""


def transport_baseline(n: int) -> float:
    """Round trips per second of a bare echo over the lockstep QoS between this process and another
    (no plant, no controller, no other topics): the ceiling the machine's DDS and scheduler allow now."""
    import subprocess

    import rclpy
    from hsehv_msgs.msg import GuideForce, GuideSensors

    from hsehv_ros.lockstep import LOCKSTEP_QOS, DirectSubscription

    echo = subprocess.Popen([sys.executable, '-c', ECHO, '600'], env=dict(os.environ))
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=int(os.environ['ROS_DOMAIN_ID']))
    node = rclpy.create_node('bench_ping', context=context)
    try:
        sub = DirectSubscription(node, GuideForce, 'bench/force', LOCKSTEP_QOS)
        pub = node.create_publisher(GuideSensors, 'bench/sensors', LOCKSTEP_QOS)
        end = time.monotonic() + 120.0
        while (pub.get_subscription_count() < 1 or sub.publisher_count() < 1) and time.monotonic() < end:
            time.sleep(0.05)
        time.sleep(0.5)
        msg = GuideSensors()
        t0 = time.monotonic()
        for i in range(n):
            msg.sequence = i
            pub.publish(msg)
            while True:
                got = sub.take_within(10.0)
                if got is None:
                    raise RuntimeError('the echo did not answer within 10 s')
                if got.sequence == i:
                    break
        return n / (time.monotonic() - t0)
    finally:
        echo.terminate()
        try:
            echo.wait(10)
        except subprocess.TimeoutExpired:
            echo.kill()
            echo.wait(10)
        node.destroy_node()
        rclpy.shutdown(context=context)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--quick', action='store_true', help='a 21 m ride instead of 70 m')
    args = ap.parse_args()
    os.environ.setdefault('ROS_DOMAIN_ID', str(random.randint(110, 200)))
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    travel = 21.0 if args.quick else 70.0
    out: dict = {'ride': {'travel_m': travel, 'speed_m_s': SPEED, 'rail': 'random', 'rail_seed': SEED}}
    rates = {}
    with tempfile.TemporaryDirectory(prefix='bench_control_graph_') as tmp:
        runs = {}
        for controller in ('none', 'lqr'):
            runs[controller] = graph_ride(controller, travel, Path(tmp))
            rates[controller] = round(runs[controller]['round_trips_per_s'], 1)
    out['lockstep_round_trips_per_s'] = rates
    out['cpu_us_per_round_trip'] = {c: run['cpu_us_per_round_trip'] for c, run in runs.items()}
    out['bare_echo_round_trips_per_s'] = round(transport_baseline(500 if args.quick else 2000), 1)
    ref = evaluate(
        car=KLK2,
        plant=PLANT,
        controller='lqr',
        rail=make_rail('random', seed=SEED, travel=travel),
        speed=SPEED,
        travel=travel,
    )
    lqr = runs['lqr']
    fig = ride_figures(lqr['ride'])
    out['graph_vs_inprocess'] = {
        'a95_graph_m_s2': fig.a95,
        'a95_inprocess_m_s2': ref.active.a95,
        'a95_rel_diff': abs(fig.a95 / ref.active.a95 - 1.0),
        'max_pkpk_rel_diff': abs(fig.max_pkpk / ref.active.max_pkpk - 1.0),
        'force_max_abs_diff_n': float(np.max(np.abs(lqr['ride'].force - ref.active_ride.force))),
        'samples': lqr['samples'],
        'unanswered': lqr['unanswered'],
    }
    out['a95_reduction_graph'] = 1.0 - fig.a95 / ref.passive.a95
    out['peak_force_graph_n'] = float(np.max(np.abs(lqr['ride'].force)))
    out['unclean_stops'] = runs['none']['problems'] + lqr['problems']
    out['cpu_count'] = os.cpu_count()
    out['load_average_1min'] = os.getloadavg()[0]
    print(json.dumps(out))


if __name__ == '__main__':
    if os.environ.get('HSEHV_NETNS') != '1':
        os.execvp('bash', ['bash', str(REPO / 'scripts' / 'in-netns.sh'), sys.executable, *sys.argv])
    main()
