"""Accuracy of the identification and the optimisation from a ride; prints ONE JSON object on stdout.

Rides are simulated with a known design and a known rail (hsehv_sim.rail.GuideRailProfile: FRA class
6 alignment PSD x 0.1, random steps of 0.1 mm rms at the joints every 5 m, one section 1 mm off line
at 100 m), measured as an instrument would (hsehv_sim.ride: 256 Hz, FIR anti-alias filter, 0.5 mg
rms sensor noise per axis), one 500 m up trip at 7 m/s each. For every design and seed:
relative errors of k, c and the first (damped) mode, the reported 1-sigma uncertainty of k, the fit
R^2 and whether the result says it can be trusted. Acceptance: |k| <= 5 %, |c| <= 25 %, |f1| <= 3 %.

``optimisation``: the measured-car optimisation of one ride (the KLK2): measured and chosen d1 over
the same rails, where the chosen design lies in the bounds, the front width and the trade-off rule.

Usage: python bench/identify.py [--quick] [--seeds N]
(--quick: 2 seeds per design and a 100-generation search; about 1 minute on 2 cores.)
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
for sub in ('hsehv_core', 'hsehv_opt', 'hsehv_sim', 'hsehv_analysis'):
    sys.path.insert(0, str(ROOT / 'src' / sub))

import numpy as np  # noqa: E402

from hsehv_analysis.recordings.simride import ride_recording  # noqa: E402
from hsehv_opt.config import OptimiserConfig  # noqa: E402
from hsehv_opt.identify import identify  # noqa: E402
from hsehv_opt.ride_opt import optimise_from_ride  # noqa: E402
from hsehv_sim.car import CarParameters  # noqa: E402
from hsehv_sim.frequencies import damped_modes  # noqa: E402
from hsehv_sim.motion import JerkLimitedTrip  # noqa: E402
from hsehv_sim.rail import GuideRailProfile  # noqa: E402
from hsehv_sim.ride import simulate_ride  # noqa: E402

GEOM = {'m': 1535.0, 'J': 8090.0, 'l1': 2.8, 'l2': 3.7}
DESIGNS = ((1.0e5, 1000.0), (2.0e5, 2000.0), (3.0e5, 4000.0))


def ride(car: CarParameters, seed: int):
    rail = GuideRailProfile(roughness_scale=0.1, joint_rms=0.1e-3, offset_sections=(100.0,), seed=seed)
    return simulate_ride(
        car, rail=rail, motion=JerkLimitedTrip(travel=500.0, speed=7.0, start_height=3.7), seed=seed
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--quick', action='store_true')
    ap.add_argument('--seeds', type=int)
    args = ap.parse_args()
    seeds = range(1, 1 + (args.seeds or (2 if args.quick else 6)))
    cases = []
    for k, c in DESIGNS:
        car = CarParameters(k=k, c=c, **GEOM)
        f1 = damped_modes(car)[0].damped_hz
        for seed in seeds:
            t0 = time.perf_counter()
            ident = identify(ride_recording(ride(car, seed)), **GEOM)
            cases.append(
                {
                    'k_n_m': k,
                    'c_n_s_m': c,
                    'zeta1': damped_modes(car)[0].damping_ratio,
                    'seed': seed,
                    'k_error': ident.k / k - 1.0,
                    'k_std_reported': ident.k_std / ident.k,
                    'c_error': ident.c / c - 1.0,
                    'f1_error': ident.modes[0]['f_hz'] / f1 - 1.0,
                    'fit': ident.fit,
                    'trusted': ident.trusted,
                    'wall_s': time.perf_counter() - t0,
                }
            )
            print(
                f'k {k:g} c {c:g} seed {seed}: k {cases[-1]["k_error"]:+.3f} c {cases[-1]["c_error"]:+.3f} '
                f'f1 {cases[-1]["f1_error"]:+.3f}',
                file=sys.stderr,
                flush=True,
            )
    per_design = []
    for k, c in DESIGNS:
        rows = [r for r in cases if r['k_n_m'] == k and r['c_n_s_m'] == c]
        per_design.append(
            {
                'k_n_m': k,
                'c_n_s_m': c,
                'zeta1': rows[0]['zeta1'],
                'rides': len(rows),
                'k_max_abs_error': max(abs(r['k_error']) for r in rows),
                'k_rms_error': float(np.sqrt(np.mean([r['k_error'] ** 2 for r in rows]))),
                'k_std_reported_mean': float(np.mean([r['k_std_reported'] for r in rows])),
                'c_max_abs_error': max(abs(r['c_error']) for r in rows),
                'f1_max_abs_error': max(abs(r['f1_error']) for r in rows),
                'fit_min': min(r['fit'] for r in rows),
                'all_trusted': all(r['trusted'] for r in rows),
                'accepted': all(
                    abs(r['k_error']) <= 0.05 and abs(r['c_error']) <= 0.25 and abs(r['f1_error']) <= 0.03
                    for r in rows
                ),
            }
        )
    klk2 = CarParameters(k=1.0e5, c=1000.0, **GEOM)
    t0 = time.perf_counter()
    cfg = OptimiserConfig(generations=100 if args.quick else 500)
    res = optimise_from_ride(cfg, ride_recording(ride(klk2, 3)), **GEOM)
    opt = res.as_dict(front_limit=0)
    fr = opt['from_ride']
    out = {
        'identification_wall_s_mean': float(np.mean([r['wall_s'] for r in cases])),
        'per_design': per_design,
        'cases': cases,
        'optimisation': {
            'measured_d1': fr['measured_d1'],
            'chosen_d1': fr['chosen_d1'],
            'improvement': fr['improvement'],
            'chosen': {k: opt['chosen'][k] for k in ('k_n_m', 'c_n_s_m', 'L_m', 'd1', 'd1_verified')},
            'r2_test': opt['surrogate']['r2_test'],
            'bounds': fr['bounds'],
            'tradeoff': fr['tradeoff'],
            'wall_s': time.perf_counter() - t0,
        },
    }
    print(json.dumps(out, indent=1))
    return 0


if __name__ == '__main__':
    sys.exit(main())
