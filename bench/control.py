"""Active guide control against passive; prints ONE JSON object on stdout.

For each controller (skyhook, lqr = LQG, map = rail-map feedforward, lqr_map), designed on the
nominal KLK2 (hsehv_sim.car.KLK2): rides at constant speed (7 and 10 m/s) over the realistic guide
rail of the ride case (hsehv_control.evaluate.make_rail('guide_rail'): FRA class 6 alignment PSD
x 0.1, joints every 5 m with 0.1 mm rms steps, one section set 1 mm off line at mid-travel), one per
rail seed (60 m rides: 8.6 s at 7 m/s, 6 s at 10 m/s, figures after 1 s), with the default
actuator (2 ms delay, 20 Hz lag, 300 N) and noisy sensors (0.3 mg,
1e-3 rad/s^2, 10 um rms). Figures: ``a95_reduction`` and ``pkpk_reduction`` (1 - active / passive
of the Wd-weighted side-to-side acceleration's A95 and max pk-pk, hsehv_analysis), their minimum and
mean over the seeds, and the peak actuator force. The map controllers' map comes from an earlier
passive ride of the plant over the same rail, measured by its sensors (other noise seed).

``robustness``: the same controllers, still designed on the nominal car, ride plants with m +10 %,
k -20 % / +20 %, c -30 % / +30 % (the 4 corners): the smallest reduction, whether any ride was
worse than passive, the peak force. Goals (issue 18): reduction >= 0.80 (A95) and >= 0.70 (pk-pk)
nominal; >= 0.60 and never worse than passive with the mismatch; every force within 300 N.

Usage: python bench/control.py [--quick] [--seeds N] [--robust-seeds N] [--travel M] [--jobs N] [--verbose]
(default: 6 seeds, 2 for robustness, 60 m rides; --quick: 2 seeds, 1 for robustness, 40 m rides.)
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
for sub in ('hsehv_control', 'hsehv_opt', 'hsehv_sim', 'hsehv_analysis'):
    sys.path.insert(0, str(ROOT / 'src' / sub))

import numpy as np  # noqa: E402

from hsehv_control.evaluate import evaluate, make_rail  # noqa: E402
from hsehv_sim.car import KLK2  # noqa: E402

CONTROLLERS = ('skyhook', 'lqr', 'map', 'lqr_map')
SPEEDS = (7.0, 10.0)
MISMATCH = tuple(
    replace(KLK2, m=1.1 * KLK2.m, k=fk * KLK2.k, c=fc * KLK2.c) for fk in (0.8, 1.2) for fc in (0.7, 1.3)
)
"""Plants of the robustness figures: m +10 %, k -20/+20 %, c -30/+30 %."""


def task(args: tuple) -> tuple:
    """Every controller on one plant, speed and rail seed (one passive ride and one map shared)."""
    plant_index, speed, seed, travel = args
    plant = KLK2 if plant_index < 0 else MISMATCH[plant_index]
    rail = make_rail('guide_rail', seed=seed, travel=travel)
    kw = dict(car=KLK2, plant=plant, rail=rail, speed=speed, travel=travel, sensor_seed=seed)
    passive = rail_map = None
    rows = {}
    for name in CONTROLLERS:
        t0 = time.monotonic()
        ev = evaluate(
            controller=name, passive=passive, rail_map=rail_map if name in ('map', 'lqr_map') else None, **kw
        )
        passive = ev.passive_ride
        rail_map = ev.rail_map or rail_map
        rows[name] = {
            'a95': ev.a95_reduction,
            'pkpk': ev.pkpk_reduction,
            'force_peak_n': float(np.max(ev.active.force_peak)),
            'force_rms_n': float(np.max(ev.active.force_rms)),
            'command_peak_n': ev.active.command_peak,
            'missing': ev.active_ride.missing,
            'wall_s': time.monotonic() - t0,
        }
    return plant_index, speed, seed, ev.passive.a95 / 9.80665e-3, rows


def summary(results: list) -> dict:
    """Reductions (min, mean), worse-than-passive, forces of each controller over ``results``."""
    out = {}
    for name in CONTROLLERS:
        r = [res[4][name] for res in results]
        a = np.array([x['a95'] for x in r])
        p = np.array([x['pkpk'] for x in r])
        out[name] = {
            'a95_reduction_min': float(a.min()),
            'a95_reduction_mean': float(a.mean()),
            'pkpk_reduction_min': float(p.min()),
            'pkpk_reduction_mean': float(p.mean()),
            'worse_than_passive': bool(np.any(a < 0.0) or np.any(p < 0.0)),
            'force_peak_n': max(x['force_peak_n'] for x in r),
            'force_rms_n': max(x['force_rms_n'] for x in r),
            'command_peak_n': max(x['command_peak_n'] for x in r),
            'missing': sum(x['missing'] for x in r),
            'rides': len(r),
        }
        for speed in SPEEDS:
            sa = [x[4][name]['a95'] for x in results if x[1] == speed]
            sp = [x[4][name]['pkpk'] for x in results if x[1] == speed]
            out[name][f'a95_reduction_mean_{speed:g}_m_s'] = float(np.mean(sa))
            out[name][f'pkpk_reduction_mean_{speed:g}_m_s'] = float(np.mean(sp))
    return out


def library_figures(args, log) -> dict:
    seeds = list(range(1, 1 + (args.seeds or (2 if args.quick else 6))))
    rseeds = seeds[: (args.robust_seeds or (1 if args.quick else 2))]
    travel = args.travel or (40.0 if args.quick else 60.0)
    t0 = time.monotonic()
    tasks = [(-1, v, s, travel) for v in SPEEDS for s in seeds]
    tasks += [(i, v, s, travel) for i in range(len(MISMATCH)) for v in SPEEDS for s in rseeds]
    results = []

    def done(res):
        results.append(res)
        for name, row in res[4].items():
            log(
                f'plant {res[0]:2d} {name:8s} {res[1]:4.1f} m/s seed {res[2]}: A95 {row["a95"]:.3f} '
                f'pk-pk {row["pkpk"]:.3f} peak {row["force_peak_n"]:.0f} N ({row["wall_s"]:.1f} s)'
            )

    if args.jobs > 1:
        import multiprocessing as mp

        with mp.get_context('spawn').Pool(args.jobs) as pool:
            for res in pool.imap_unordered(task, tasks):
                done(res)
    else:
        for t in tasks:
            done(task(t))
    nominal = [r for r in results if r[0] < 0]
    robust = [r for r in results if r[0] >= 0]
    passive = [r[3] for r in nominal]
    return {
        'rail': 'guide_rail (ride case): FRA class 6 x 0.1, 5 m joints (0.1 mm rms), 1 mm off at mid-travel',
        'speeds_m_s': list(SPEEDS),
        'seeds': seeds,
        'robustness_seeds': rseeds,
        'travel_m': travel,
        'actuator': {'delay_s': 0.002, 'bandwidth_hz': 20.0, 'force_limit_n': 300.0},
        'sensors': {'ay_noise_mg': 0.3, 'atheta_noise_rad_s2': 1e-3, 'gap_noise_um': 10.0},
        'nominal': {'controllers': summary(nominal), 'passive_a95_mg': [min(passive), max(passive)]},
        'robustness': {'plants': [p.as_dict() for p in MISMATCH], 'controllers': summary(robust)},
        'goals': {'a95_reduction': 0.80, 'pkpk_reduction': 0.70, 'robust_reduction': 0.60, 'force_n': 300.0},
        'wall_s': round(time.monotonic() - t0, 1),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--quick', action='store_true')
    ap.add_argument('--seeds', type=int)
    ap.add_argument(
        '--robust-seeds', type=int, help='rail seeds of the robustness rides (default 2, quick 1)'
    )
    ap.add_argument('--travel', type=float, help='ride length [m] (default 60, quick 40)')
    ap.add_argument('--jobs', type=int, default=2, help='worker processes (default 2)')
    ap.add_argument('--verbose', action='store_true', help='one line per ride on stderr')
    args = ap.parse_args()
    log = (lambda s: print(s, file=sys.stderr, flush=True)) if args.verbose else (lambda s: None)
    out = {'library': library_figures(args, log)}
    print(json.dumps(out, indent=2))
    return 0


if __name__ == '__main__':
    sys.exit(main())
