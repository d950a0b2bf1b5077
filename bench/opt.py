"""Benchmark of hsehv_opt; prints ONE JSON object on stdout (progress on stderr).

* end_to_end_s: 40 simulator samples, fit (refine loop), NSGA-II 100 x 500, selection,
  verification (Table 4 load sweep) - the default config (target <= 5 s); also with pymoo's own
  NSGA2 objects (engine "pymoo").
* hv_ratio_to_reference: front hypervolume / hypervolume of the dense reference front of the same
  surrogate (target >= 0.999).
* direct_true_model_s: NSGA-II 100 x 500 on the true model (batch simulator), with its HV ratio
  against a dense reference front of the true model, and the distance of the surrogate optimum.
* table5: per algorithm, HV (ratio), GD, spacing, evaluations and wall time averaged over seeds.

Usage: python bench/opt.py [--quick] [--seeds N]
(--quick: 2 seeds, 100 generations in table5, one end-to-end run, no pymoo-engine repeat; about
1 minute. The full run takes about 25 minutes on 2 cores, 15 of them MOEA/D, whose pymoo
implementation evaluates one offspring at a time.)
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
for sub in ('hsehv_core', 'hsehv_opt', 'hsehv_sim', 'hsehv_analysis'):
    sys.path.insert(0, str(ROOT / 'src' / sub))

import numpy as np  # noqa: E402

from hsehv_opt.algorithms import GASettings  # noqa: E402
from hsehv_opt.config import OptimiserConfig  # noqa: E402
from hsehv_opt.problem import DesignProblem  # noqa: E402
from hsehv_opt.studies.comparison import compare_algorithms  # noqa: E402
from hsehv_opt.studies.direct import direct_optimise, surrogate_vs_direct, true_reference  # noqa: E402
from hsehv_opt.workflow import run  # noqa: E402


def log(msg: str) -> None:
    print(f'[bench/opt] {msg}', file=sys.stderr, flush=True)


def clean(obj):
    if isinstance(obj, dict):
        return {k: clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [clean(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.ndarray):
        return clean(obj.tolist())
    return obj


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--quick', action='store_true')
    ap.add_argument('--seeds', type=int, default=None, help='seeds per algorithm in table5')
    args = ap.parse_args()
    out: dict = {'quick': args.quick}
    cfg = OptimiserConfig()

    log('end to end (default config)')
    run(cfg.replace(generations=5))  # warm-up: imports, caches
    times = []
    for _ in range(1 if args.quick else 3):
        t0 = time.perf_counter()
        res = run(cfg)
        times.append(time.perf_counter() - t0)
    d = res.to_dict(front_limit=0)
    out['end_to_end_s'] = min(times)
    out['end_to_end_runs_s'] = times
    out['end_to_end_timings_s'] = res.timings
    out['hv_ratio_to_reference'] = d['hv_ratio_to_reference']
    out['front_size'] = d['front_size']
    out['r2_test'] = res.r2_test
    out['surrogate_kind'] = res.surrogate.kind
    out['chosen'] = d['chosen']
    out['reference_point'] = d['reference_point']
    out['engine'] = d['engine']
    out['true_evaluations'] = res.true_evaluations
    if not args.quick:
        log("end to end with pymoo's NSGA2 objects")
        t0 = time.perf_counter()
        res_p = run(cfg.replace(engine='pymoo'))
        out['end_to_end_pymoo_engine_s'] = time.perf_counter() - t0
        out['hv_ratio_to_reference_pymoo_engine'] = res_p.to_dict(front_limit=0)['hv_ratio_to_reference']

    log('direct NSGA-II on the true model')
    t0 = time.perf_counter()
    ref = true_reference(cfg)
    t_ref = time.perf_counter() - t0
    direct = direct_optimise(cfg, reference=ref)
    out['direct_true_model_s'] = direct.wall_s
    out['direct_reference_front_s'] = t_ref
    out['direct_reference_evaluations'] = ref[2]
    out['direct_hv_ratio'] = direct.hv_ratio
    out['direct_true_evaluations'] = direct.true_evaluations
    out['direct_chosen'] = {
        'k_n_m': direct.chosen_x[0],
        'c_n_s_m': direct.chosen_x[1],
        'L_m': direct.chosen_x[2],
        'd1': direct.chosen_F[0],
        'd2': direct.chosen_F[1],
    }
    out['surrogate_vs_direct'] = surrogate_vs_direct(res, direct)

    seeds = range(1, 1 + (args.seeds or (2 if args.quick else 10)))
    gens = 100 if args.quick else 500
    log(f'table 5: {len(seeds)} seeds x {gens} generations')
    problem = DesignProblem(cfg.space(), res.surrogate.predict)
    rows = []
    base = GASettings(generations=gens)
    for name, engine in (
        ('nsga2', 'arrays'),
        ('nsga2', 'pymoo'),
        ('spea2', 'pymoo'),
        ('smsemoa', 'pymoo'),
        ('moead', 'pymoo'),
    ):
        log(f'  {name} ({engine})')
        (row,) = compare_algorithms(
            problem,
            res.reference_front,
            res.reference_point,
            [name],
            seeds,
            dataclasses.replace(base, engine=engine),
        )
        r = dataclasses.asdict(row)
        r['engine'] = engine
        rows.append(r)
    out['table5'] = {
        'seeds': len(seeds),
        'generations': gens,
        'population': 100,
        'reference_point': res.reference_point,
        'rows': rows,
    }
    print(json.dumps(clean(out), indent=1))
    return 0


if __name__ == '__main__':
    sys.exit(main())
