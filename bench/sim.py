#!/usr/bin/env python3
"""Simulator benchmarks; prints one JSON object.

- pim_speedup_vs_solve_ivp: one design, 10 s at 1 kHz from rest, precise integration (whole state
  history) against scipy solve_ivp (DOP853, rtol 1e-10), both timed in this process; the errors of
  both against a tighter solve_ivp run are printed so the accuracy can be compared.
- batch_10k_seconds: 10,000 designs, 10 s from rest at 1 kHz, peak-to-peak of each.
- steady_designs_per_second: closed-form steady-state peak-to-peak of 1,000,000 designs.
- node_samples_dropped: rail_profile -> simulator as processes at time_scale 10, 1 kHz, 60 s of
  simulated constant-speed run; excitation samples the simulator missed, and Imu samples a
  subscriber here did not receive.

Run: ``. scripts/env.sh && python bench/sim.py [--quick] [--no-nodes]`` (make bench runs it).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / 'src' / 'hsehv_sim'))

from hsehv_sim.car import KLK2  # noqa: E402
from hsehv_sim.sine import peak_to_peak_sine, sine_response  # noqa: E402
from hsehv_sim.steady import steady_peak_to_peak  # noqa: E402


def best_of(fn, repeat: int) -> tuple[float, object]:
    best, out = float('inf'), None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def solve_ivp_acceleration(rtol: float, atol: float, duration=10.0, dt=1e-3):
    car = KLK2
    kappa, v, a1 = 2 * np.pi / 5.0, 7.0, 1e-3
    w = kappa * v
    minv = np.linalg.inv(car.mass_matrix())
    K, C, B = car.stiffness_matrix(), car.damping_matrix(), car.input_matrix()

    def rhs(t, z):
        up, low = kappa * (v * t + car.L), kappa * v * t
        d = np.array([a1 * np.sin(up), a1 * np.sin(low), 0.0, 0.0])
        dd = np.array([a1 * w * np.cos(up), a1 * w * np.cos(low), 0.0, 0.0])
        q = B @ (car.k * d + car.c * dd)
        return np.concatenate([z[2:], minv @ (q - K @ z[:2] - C @ z[2:])])

    t = np.arange(int(round(duration / dt)) + 1) * dt
    sol = solve_ivp(rhs, (0, duration), np.zeros(4), method='DOP853', t_eval=t, rtol=rtol, atol=atol)
    return np.array([rhs(ti, zi)[3 - 1] for ti, zi in zip(t, sol.y.T)])


def bench_pim(repeat: int) -> dict:
    ref = solve_ivp_acceleration(1e-13, 1e-16)
    t_pim, resp = best_of(lambda: sine_response(KLK2), repeat)
    t_ivp, ivp = best_of(lambda: solve_ivp_acceleration(1e-10, 1e-13), repeat)
    scale = np.abs(ref).max()
    return {
        'pim_seconds': t_pim,
        'solve_ivp_seconds': t_ivp,
        'pim_speedup_vs_solve_ivp': t_ivp / t_pim,
        'pim_max_rel_error': float(np.abs(resp.acceleration[:, 0] - ref).max() / scale),
        'solve_ivp_max_rel_error': float(np.abs(ivp - ref).max() / scale),
    }


def bench_batch(n: int) -> dict:
    rng = np.random.default_rng(0)
    k, c, L = rng.uniform(2e5, 5e5, n), rng.uniform(500, 5000, n), rng.uniform(6.4, 6.7, n)
    peak_to_peak_sine(k[:10], c[:10], L[:10] - 3.7, 3.7)  # warm-up
    t, _ = best_of(lambda: peak_to_peak_sine(k, c, L - 3.7, 3.7, duration=10.0, dt=1e-3), 2)
    return {'batch_designs': n, 'batch_10k_seconds': t * 10000 / n}


def bench_steady(n: int) -> dict:
    rng = np.random.default_rng(1)
    k, c, L = rng.uniform(2e5, 5e5, n), rng.uniform(500, 5000, n), rng.uniform(6.4, 6.7, n)
    t, _ = best_of(lambda: steady_peak_to_peak(k, c, L - 3.7, 3.7), 3)
    return {'steady_designs_per_second': n / t}


NODE_SCRIPT = r"""
import sys, threading, time
import rclpy
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import Imu
sys.path.insert(0, sys.argv[2])
from hsehv_ros.qos import STREAM_QOS
rclpy.init()
node = rclpy.create_node('bench_counter')
count = [0]
node.create_subscription(Imu, 'car/imu', lambda m: count.__setitem__(0, count[0] + 1), STREAM_QOS, raw=True)
ex = SingleThreadedExecutor(); ex.add_node(node)
threading.Thread(target=ex.spin, daemon=True).start()
expected, end = int(sys.argv[1]), time.monotonic() + float(sys.argv[3])
while count[0] < expected and time.monotonic() < end:
    time.sleep(0.05)
time.sleep(1.0)
print(count[0], flush=True)
"""


def bench_nodes(sim_seconds: float) -> dict:
    env = dict(
        os.environ,
        ROS_DOMAIN_ID=os.environ.get('ROS_DOMAIN_ID', '97'),
        ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
        ROS_LOG_DIR=str(REPO / 'log' / 'ros-bench'),
    )
    lib = REPO / 'install' / 'hsehv_sim' / 'lib' / 'hsehv_sim'
    n = int(round(sim_seconds / 1e-3)) + 1
    timeout = sim_seconds * 1.5 + 30  # a Python subscriber may lag behind a 10 kHz stream
    sim = subprocess.Popen(
        [str(lib / 'simulator')], env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    counter = subprocess.Popen(
        [sys.executable, '-c', NODE_SCRIPT, str(n), str(REPO / 'src' / 'hsehv_sim'), str(timeout)],
        env=env,
        stdout=subprocess.PIPE,
        text=True,
    )
    time.sleep(2.0)
    rail = subprocess.Popen(
        [
            str(lib / 'rail_profile'),
            '--ros-args',
            '-p',
            'time_scale:=10.0',
            '-p',
            'motion.type:=constant',
            '-p',
            f'motion.duration:={sim_seconds}',
            '-p',
            'wait_for:=[shoe_excitation=1]',
        ],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    t0 = time.monotonic()
    received = int(counter.communicate(timeout=timeout + 10)[0].strip() or 0)
    wall = time.monotonic() - t0
    for p in (rail, sim):
        p.send_signal(2)
    sim_out = sim.communicate(timeout=20)[0]
    rail.communicate(timeout=20)
    done = re.findall(r'(\d+) samples so far, (\d+) missing, (\d+) out of order, (\d+) rejected', sim_out)
    samples, missing, ooo, rejected = (int(v) for v in done[-1]) if done else (0, n, 0, 0)
    return {
        'node_sim_seconds': sim_seconds,
        'node_time_scale': 10.0,
        'node_expected_samples': n,
        'node_samples_integrated': samples,
        'node_samples_dropped': missing + ooo + rejected + (n - samples),
        'node_imu_received_by_subscriber': received,
        'node_wall_seconds': round(wall, 2),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--quick', action='store_true', help='smaller sizes (for CI smoke runs)')
    ap.add_argument('--no-nodes', action='store_true', help='skip the ROS node benchmark')
    args = ap.parse_args()
    out = {}
    out.update(bench_pim(repeat=2 if args.quick else 5))
    out.update(bench_batch(2000 if args.quick else 10000))
    out.update(bench_steady(200000 if args.quick else 1000000))
    if not args.no_nodes:
        out.update(bench_nodes(10.0 if args.quick else 60.0))
    out['targets'] = {
        'pim_speedup_vs_solve_ivp': '>= 50',
        'batch_10k_seconds': '<= 2',
        'steady_designs_per_second': '>= 1e6',
        'node_samples_dropped': '0',
    }
    print(json.dumps(out, indent=2))


if __name__ == '__main__':
    if os.environ.get('HSEHV_NETNS') != '1' and '--no-nodes' not in sys.argv:
        os.execvp('bash', ['bash', str(REPO / 'scripts' / 'in-netns.sh'), sys.executable, *sys.argv])
    main()
