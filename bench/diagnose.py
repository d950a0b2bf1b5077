"""Accuracy of the ride diagnosis on simulated measured rides; prints ONE JSON object.

For each seed: the KLK2 car (paper Table 1) rides up and down ``--travel`` m at ``--speed`` m/s over
a guide rail with the FRA class 6 alignment PSD and three sections 1 mm off line (six joints with
large steps), recorded at 256 Hz with 0.5 mg noise (``hsehv_sim.ride.simulate_ride``). Measured
against the truth: the first mode fitted to both runs together (error [%], the stated standard
uncertainty [%], damping against the model's), the shoe distance the echo gives, the heights of the
six joints on the rail (largest error [m]), joint crossings found as rail jolts, rail jolts that are
no crossing of a large step, rail events (all, at a crossing of a large step, on the noise-only x
axis), and the time of one diagnosis (per run and across runs) relative to
the duration of the rides.

    python bench/diagnose.py --seeds 5 [--travel 300] [--speed 7]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
for pkg in ('hsehv_core', 'hsehv_sim', 'hsehv_analysis'):
    sys.path.insert(0, str(ROOT / 'src' / pkg))

import numpy as np  # noqa: E402

from hsehv_analysis.diagnosis.diagnose import DiagnosisOptions, diagnose_lift, diagnose_run  # noqa: E402
from hsehv_analysis.iso.analysis import AnalysisOptions, analyse  # noqa: E402
from hsehv_analysis.recordings.simride import ride_recording  # noqa: E402
from hsehv_sim.car import KLK2  # noqa: E402
from hsehv_sim.frequencies import coupled_frequencies, damped_modes  # noqa: E402
from hsehv_sim.motion import JerkLimitedTrip  # noqa: E402
from hsehv_sim.rail import GuideRailProfile  # noqa: E402
from hsehv_sim.ride import simulate_ride  # noqa: E402


def one(seed: int, travel: float, speed: float) -> dict:
    car = KLK2
    sections = tuple(float(5 * round(travel * f / 5)) for f in (0.2, 0.5, 0.78))
    rail = GuideRailProfile(offset_sections=sections, seed=seed)
    rides = [
        simulate_ride(
            car,
            rail=rail,
            motion=JerkLimitedTrip(travel=travel, speed=speed, direction=d, start_height=h, dwell=3.0),
            seed=100 + seed + i,
        )
        for i, (d, h) in enumerate(((1, 0.0), (-1, travel)))
    ]
    opts = DiagnosisOptions(shoes=(car.l1, car.l2))
    t0 = time.perf_counter()
    diags = [
        diagnose_run(
            analyse(ride_recording(r, f'seed {seed} run {i}'), AnalysisOptions(keep_traces=True))[0], opts
        )
        for i, r in enumerate(rides)
    ]
    lift = diagnose_lift(diags, opts)
    elapsed = time.perf_counter() - t0
    f1 = float(coupled_frequencies(car.k, car.l1, car.l2, m=car.m, J=car.J)[0])
    zeta1 = damped_modes(car)[0].damping_ratio
    ys = sorted((m for m in lift.modes if m.axis == 'y'), key=lambda m: m.f_hz)
    first = ys[0] if ys else None
    crossings = rides[0].joint_crossings(min_step=0.5e-3)
    jolts = [e for e in lift.rail_events if e.kind == 'jolt' and e.axis == 'y']
    found = sum(
        1 for c in crossings if jolts and min(abs(e.height_m - c['centre_height_m']) for e in jolts) < 0.5
    )
    extra = sum(1 for e in jolts if not any(abs(e.height_m - c['centre_height_m']) < 0.5 for c in crossings))
    joint_truth = sorted({c['joint_height_m'] for c in crossings})
    joint_err = [min((abs(j.height_m - h) for j in lift.joints), default=float('inf')) for h in joint_truth]
    centres = [c['centre_height_m'] for c in crossings]
    at_joint = [e for e in lift.rail_events if centres and min(abs(e.height_m - h) for h in centres) < 0.5]
    duration = sum(r.t[-1] for r in rides)
    return {
        'seed': seed,
        'first_mode_hz': first.f_hz if first else None,
        'first_mode_true_hz': f1,
        'first_mode_error_pct': 100 * (first.f_hz - f1) / f1 if first else None,
        'first_mode_stated_uncertainty_pct': 100 * first.f_std_hz / f1 if first else None,
        'zeta': first.zeta if first else None,
        'zeta_true': zeta1,
        'shoe_distance_m': first.shoe_distance_m if first else None,
        'shoe_distance_true_m': car.L,
        'joints_true': len(joint_truth),
        'joints_found_within_0_5_m': sum(1 for e in joint_err if e < 0.5),
        'joint_height_max_error_m': max(joint_err) if joint_err else None,
        'crossings': len(crossings),
        'crossings_found_as_rail_jolts': found,
        'rail_jolts_not_at_a_large_step': extra,
        'rail_events': len(lift.rail_events),
        'rail_events_at_a_large_step': len(at_joint),
        'rail_events_x': sum(1 for e in lift.rail_events if e.axis == 'x'),
        'x_modes_reported': sum(1 for m in lift.modes if m.axis == 'x'),
        'diagnosis_s': elapsed,
        'diagnosis_time_per_ride_time': elapsed / duration,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--seeds', type=int, default=5)
    ap.add_argument('--travel', type=float, default=300.0)
    ap.add_argument('--speed', type=float, default=7.0)
    args = ap.parse_args()
    rows = [one(s, args.travel, args.speed) for s in range(args.seeds)]
    err = np.array([r['first_mode_error_pct'] for r in rows if r['first_mode_error_pct'] is not None])
    unc = np.array(
        [r['first_mode_stated_uncertainty_pct'] for r in rows if r['first_mode_error_pct'] is not None]
    )
    print(
        json.dumps(
            {
                'travel_m': args.travel,
                'speed_m_s': args.speed,
                'seeds': args.seeds,
                'first_mode_found': int(err.size),
                'first_mode_max_abs_error_pct': float(np.max(np.abs(err))) if err.size else None,
                'first_mode_rms_error_pct': float(np.sqrt(np.mean(err**2))) if err.size else None,
                'first_mode_mean_stated_uncertainty_pct': float(np.mean(unc)) if unc.size else None,
                'joint_height_max_error_m': max(r['joint_height_max_error_m'] for r in rows),
                'joints_found': sum(r['joints_found_within_0_5_m'] for r in rows),
                'joints_true': sum(r['joints_true'] for r in rows),
                'rail_jolts_not_at_a_large_step': sum(r['rail_jolts_not_at_a_large_step'] for r in rows),
                'rail_events': sum(r['rail_events'] for r in rows),
                'rail_events_at_a_large_step': sum(r['rail_events_at_a_large_step'] for r in rows),
                'rail_events_x': sum(r['rail_events_x'] for r in rows),
                'runs': rows,
            },
            indent=1,
        )
    )


if __name__ == '__main__':
    main()
