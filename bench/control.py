"""Active guide control against passive; prints ONE JSON object on stdout.

For each controller (skyhook, lqr = LQG, map = rail-map feedforward, lqr_map), designed on the
nominal KLK2 (hsehv_sim.car.KLK2): rides at constant speed (7 and 10 m/s) over the realistic guide
rail of the ride case (hsehv_control.evaluate.make_rail('guide_rail'): FRA class 6 alignment PSD
x 0.1, joints every 5 m with 0.1 mm rms steps, the section from 100 m set 1 mm off line), one per
rail seed, with the default actuator (2 ms delay, 20 Hz lag, 300 N) and noisy sensors (0.3 mg,
1e-3 rad/s^2, 10 um rms). Figures: ``a95_reduction`` and ``pkpk_reduction`` (1 - active / passive
of the Wd-weighted side-to-side acceleration's A95 and max pk-pk, hsehv_analysis), their minimum and
mean over the seeds, and the peak actuator force. The map controllers' map comes from an earlier
passive ride of the plant over the same rail, measured by its sensors (other noise seed).

``robustness``: the same controllers, still designed on the nominal car, ride plants with m +10 %,
k -20 % / +20 %, c -30 % / +30 % (the 4 corners): the smallest reduction, whether any ride was
worse than passive, the peak force. Goals (issue 18): reduction >= 0.80 (A95) and >= 0.70 (pk-pk)
nominal; >= 0.60 and never worse than passive with the mismatch; every force within 300 N.

Usage: python bench/control.py [--quick] [--seeds N] [--travel M]
(--quick: 2 seeds, 60 m rides, robustness on 1 seed; a few minutes on a loaded 2-core machine.)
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


def rides(plant, seeds, travel, log) -> dict:
    """Every controller on ``plant`` over ``seeds`` at both speeds: reductions and forces."""
    out = {
        name: {'a95': [], 'pkpk': [], 'force_peak_n': 0.0, 'force_rms_n': 0.0, 'missing': 0}
        for name in CONTROLLERS
    }
    passive_mg = []
    for speed in SPEEDS:
        for seed in seeds:
            rail = make_rail('guide_rail', seed=seed, travel=travel)
            kw = dict(car=KLK2, plant=plant, rail=rail, speed=speed, travel=travel, sensor_seed=seed)
            passive = rail_map = None
            for name in CONTROLLERS:
                t0 = time.monotonic()
                ev = evaluate(
                    controller=name,
                    passive=passive,
                    rail_map=rail_map if name in ('map', 'lqr_map') else None,
                    **kw,
                )
                passive = ev.passive_ride
                if ev.rail_map is not None:
                    rail_map = ev.rail_map
                o = out[name]
                o['a95'].append(ev.a95_reduction)
                o['pkpk'].append(ev.pkpk_reduction)
                o['force_peak_n'] = max(o['force_peak_n'], float(np.max(ev.active.force_peak)))
                o['force_rms_n'] = max(o['force_rms_n'], float(np.max(ev.active.force_rms)))
                o['missing'] += ev.active_ride.missing
                log(
                    f'{name:8s} {speed:4.1f} m/s seed {seed}: A95 {ev.a95_reduction:.3f} pk-pk '
                    f'{ev.pkpk_reduction:.3f} peak {np.max(ev.active.force_peak):.0f} N '
                    f'({time.monotonic() - t0:.1f} s)'
                )
            passive_mg.append(ev.passive.a95 / 9.80665e-3)
    for o in out.values():
        a, p = np.array(o.pop('a95')), np.array(o.pop('pkpk'))
        o.update(
            a95_reduction_min=float(a.min()),
            a95_reduction_mean=float(a.mean()),
            pkpk_reduction_min=float(p.min()),
            pkpk_reduction_mean=float(p.mean()),
            worse_than_passive=bool(np.any(a < 0.0) or np.any(p < 0.0)),
            rides=int(a.size),
        )
    return {'controllers': out, 'passive_a95_mg': [float(min(passive_mg)), float(max(passive_mg))]}


def library_figures(args, log) -> dict:
    seeds = list(range(1, 1 + (args.seeds or (2 if args.quick else 6))))
    travel = args.travel or (60.0 if args.quick else 150.0)
    t0 = time.monotonic()
    nominal = rides(KLK2, seeds, travel, log)
    robust = {'plants': [p.as_dict() for p in MISMATCH], 'controllers': {}}
    rseeds = seeds[:1] if args.quick else seeds
    per_plant = [rides(p, rseeds, travel, log)['controllers'] for p in MISMATCH]
    for name in CONTROLLERS:
        rows = [pp[name] for pp in per_plant]
        robust['controllers'][name] = {
            'a95_reduction_min': min(r['a95_reduction_min'] for r in rows),
            'pkpk_reduction_min': min(r['pkpk_reduction_min'] for r in rows),
            'a95_reduction_mean': float(np.mean([r['a95_reduction_mean'] for r in rows])),
            'pkpk_reduction_mean': float(np.mean([r['pkpk_reduction_mean'] for r in rows])),
            'worse_than_passive': any(r['worse_than_passive'] for r in rows),
            'force_peak_n': max(r['force_peak_n'] for r in rows),
            'missing': sum(r['missing'] for r in rows),
        }
    return {
        'rail': 'guide_rail (ride case): FRA class 6 x 0.1, joints every 5 m (0.1 mm rms), 1 mm off at 100 m',
        'speeds_m_s': list(SPEEDS),
        'seeds': seeds,
        'robustness_seeds': rseeds,
        'travel_m': travel,
        'actuator': {'delay_s': 0.002, 'bandwidth_hz': 20.0, 'force_limit_n': 300.0},
        'nominal': nominal,
        'robustness': robust,
        'goals': {'a95_reduction': 0.80, 'pkpk_reduction': 0.70, 'robust_reduction': 0.60, 'force_n': 300.0},
        'wall_s': round(time.monotonic() - t0, 1),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--quick', action='store_true')
    ap.add_argument('--seeds', type=int)
    ap.add_argument('--travel', type=float, help='ride length [m] (default 150, quick 60)')
    ap.add_argument('--verbose', action='store_true', help='one line per ride on stderr')
    args = ap.parse_args()
    log = (lambda s: print(s, file=sys.stderr, flush=True)) if args.verbose else (lambda s: None)
    out = {'library': library_figures(args, log)}
    print(json.dumps(out, indent=2))
    return 0


if __name__ == '__main__':
    sys.exit(main())
