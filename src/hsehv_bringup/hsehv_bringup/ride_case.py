"""The realistic case of the study: from a recorded ride to a cause and a guide-system change.

1. A ride of the KLK2 (Table 1 design) up and down the hoistway over a realistic guide rail: random
   irregularity with the FRA class 6 alignment PSD scaled by ``roughness_scale`` (Hamid et al.,
   FRA DOT/FRA/ORD-83/03), rail joints every rail length with random steps, and one rail section
   set off line; measured as an instrument would (256 Hz, anti-alias filter, sensor noise) by
   :func:`hsehv_sim.ride.simulate_ride` and written to an MCAP bag (the stand-in for a measurement).
2. The analyser's ``~/analyse_bag`` gives the ISO 18738 ride quality of the bag.
3. Diagnosis (:mod:`hsehv_analysis.diagnosis.diagnose`): events and jolts located by height, up and down runs
   matched, rail joints found.
4. The optimiser's ``~/identify`` gives k, c, the modes and the rail PSD seen by the shoes.
5. ``~/optimise`` with ``ride_path`` optimises that car under that rail; the chosen design is ridden
   again over the same rail and recorded, analysed and diagnosed the same way.
6. Figures (vibration against height before and after, rail PSD, a readable Pareto front) and a
   section of the report.
"""

from __future__ import annotations

import math
import shutil
import time
from pathlib import Path

import numpy as np
from hsehv_msgs.srv import AnalyseBag, Identify, Optimise

from hsehv_analysis.diagnosis.diagnose import DiagnosisOptions, diagnose_lift, diagnose_run
from hsehv_analysis.diagnosis.diagplot import plot_lift
from hsehv_analysis.diagnosis.modal import ModalOptions
from hsehv_analysis.iso.analysis import AnalysisOptions, iter_runs
from hsehv_analysis.recordings.bagreader import BagSource
from hsehv_analysis.recordings.simride import write_ride
from hsehv_core.units import MG
from hsehv_sim.car import CarParameters
from hsehv_sim.motion import JerkLimitedTrip
from hsehv_sim.rail import GuideRailProfile
from hsehv_sim.ride import join_rides, simulate_ride

from .report import readable_axes
from .settings import StudyError, search_fields


def _say(msg: str) -> None:
    print(f'[study] ride case: {msg}', flush=True)


def _rail(cfg: dict):
    return GuideRailProfile(
        roughness_scale=float(cfg['roughness_scale']),
        joint_rms=float(cfg['joint_rms']),
        joint_spacing=float(cfg['joint_spacing']),
        offset_sections=tuple(float(h) for h in cfg['offset_sections']),
        section_offset=float(cfg['section_offset']),
        seed=int(cfg['seed']),
        length=float(cfg['travel']) + 60.0,
    )


def _ride(car, rail, cfg: dict, seed: int):
    """An up run and a down run over the whole travel, recorded in one go."""
    travel, l2 = float(cfg['travel']), car.l2
    kw = {
        'travel': travel,
        'speed': float(cfg['speed']),
        'acceleration': float(cfg['acceleration']),
        'jerk': float(cfg['jerk']),
        'dwell': float(cfg['dwell']),
    }
    noise = float(cfg['noise_mg']) * MG
    rides = [
        simulate_ride(
            car,
            rail=rail,
            motion=JerkLimitedTrip(direction=d, start_height=h, **kw),
            sample_rate=float(cfg['sample_rate']),
            noise_rms=noise,
            seed=seed + i,
        )
        for i, (d, h) in enumerate(((1, l2), (-1, l2 + travel)))
    ]
    return join_rides(rides, gap=float(cfg['gap']))


def _diagnose(bag: Path, car, cfg: dict):
    """Diagnosis of every run of the bag and across them (joints by height)."""
    modal = ModalOptions() if cfg.get('diagnose_modes', True) else ModalOptions(min_duration_s=1.0e6)
    opts = DiagnosisOptions(shoes=(car.l1, car.l2), modal=modal)
    src = BagSource(bag, topic='/car/imu')
    runs = [diagnose_run(r, opts) for r in iter_runs(src.chunks(), AnalysisOptions(keep_traces=True))]
    return runs, diagnose_lift(runs, opts)


def _analyse(client, bag: Path):
    res = client.call(
        client.analyse_bag,
        AnalyseBag.Request(path=str(bag), topic='/car/imu'),
        120.0,
        'analyse_bag (ride case)',
    )
    if not res.success or not res.runs:
        raise StudyError(f'analyse_bag on {bag}: {res.message}')
    return list(res.runs)


def _write_bag(ride, bag: Path) -> Path:
    if bag.exists():
        shutil.rmtree(bag)
    bag.parent.mkdir(parents=True, exist_ok=True)
    return write_ride(ride, bag)


def run(client, out: Path, settings: dict) -> dict:
    """The whole ride case on a running graph (analyser and optimiser); returns its summary."""
    cfg = settings['ride']
    t0 = time.monotonic()
    car0 = CarParameters(**{k: float(v) for k, v in cfg['car'].items()})
    rail = _rail(cfg)
    steps = rail.joints(0.0, float(cfg['travel']) + 10.0)
    big = [float(h) for h, s in zip(*steps) if np.max(np.abs(s)) >= 0.5 * float(cfg['section_offset'])]
    _say(
        f'riding the initial design up and down {cfg["travel"]:g} m over a random rail '
        f'(FRA class 6 x {cfg["roughness_scale"]:g}, joints every {cfg["joint_spacing"]:g} m, '
        f'steps rms {1e3 * float(cfg["joint_rms"]):.2f} mm; large steps at {big} m)'
    )
    before_bag = _write_bag(_ride(car0, rail, cfg, seed=int(cfg['seed'])), out / 'bags' / 'ride_before')
    before_rq = _analyse(client, before_bag)
    t_diag = time.monotonic()
    before_diag, before_lift = _diagnose(before_bag, car0, cfg)
    _say(
        f'diagnosed in {time.monotonic() - t_diag:.1f} s: joints at '
        f'{[round(j.height_m + car0.l2, 2) for j in before_lift.joints]} m (rail heights)'
    )
    req = Identify.Request(
        path=str(before_bag),
        topic='/car/imu',
        mass=car0.m,
        inertia=car0.J,
        upper_shoe_distance=car0.l1,
        lower_shoe_distance=car0.l2,
    )
    ident = client.call(client.identify_srv, req, 300.0, 'identify')
    if not ident.success:
        raise StudyError(f'identify: {ident.message}')
    _say(f'identified: {ident.message}')
    oreq = Optimise.Request(ride_path=str(before_bag), ride_topic='/car/imu', **search_fields(settings))
    res = client.call(client.optimise_srv, oreq, 900.0, 'optimise from the ride')
    if not res.success:
        raise StudyError(f'optimise from the ride: {res.message}')
    ch = res.chosen
    _say(f'optimised: {res.message}')
    car1 = CarParameters(m=car0.m, J=car0.J, k=ch.k, c=ch.c, l1=ch.shoe_distance - car0.l2, l2=car0.l2)
    after_bag = _write_bag(_ride(car1, rail, cfg, seed=int(cfg['seed'])), out / 'bags' / 'ride_after')
    after_rq = _analyse(client, after_bag)
    after_diag, after_lift = _diagnose(after_bag, car1, cfg)
    # what the diagnosis points at: the rail section off line, realigned (same rail otherwise)
    fixed = _rail(dict(cfg, offset_sections=[]))
    fixed_bag = _write_bag(
        _ride(car1, fixed, cfg, seed=int(cfg['seed'])), out / 'bags' / 'ride_after_realigned'
    )
    fixed_rq = _analyse(client, fixed_bag)
    figures = _figures(out, cfg, rail, car0, before_diag, before_lift, after_diag, after_lift, ident, res)
    summary = _summary(cfg, rail, car0, car1, before_rq, after_rq, before_lift, after_lift, ident, res, big)
    summary['table']['after_realigned'] = {
        'k_n_m': car1.k,
        'c_n_s_m': car1.c,
        'L_m': car1.L,
        'runs': len(fixed_rq),
        'y_max_pkpk_mg': max(r.y.max_peak_to_peak for r in fixed_rq) / MG,
        'y_a95_mg': max(r.y.a95_peak_to_peak for r in fixed_rq) / MG,
    }
    summary['figures'] = [p.relative_to(out).as_posix() for p in figures]
    summary['bags'] = [p.relative_to(out).as_posix() for p in (before_bag, after_bag, fixed_bag)]
    summary['wall_s'] = round(time.monotonic() - t0, 1)
    tab = summary['table']
    _say(
        f'done in {summary["wall_s"]} s: y ISO max pk-pk {tab["before"]["y_max_pkpk_mg"]:.2f} mg -> '
        f'{tab["after"]["y_max_pkpk_mg"]:.2f} mg with the chosen shoes -> '
        f'{tab["after_realigned"]["y_max_pkpk_mg"]:.2f} mg with the section off line realigned too'
    )
    return summary


JOINT_MATCH_M = 0.5
"""How close a joint the diagnosis found must lie to a joint of the simulated rail to be one [m]."""


def joints_off_rail(found: list[float], true: np.ndarray, tol: float = JOINT_MATCH_M) -> list[float]:
    """The heights in ``found`` [m] farther than ``tol`` from every height in ``true`` [m]: joints the
    diagnosis reports where the rail has none."""
    true = np.sort(np.asarray(true, dtype=float))
    if true.size == 0:
        return list(found)
    out = []
    for h in found:
        i = int(np.searchsorted(true, h))
        near = min(abs(h - true[j]) for j in (i - 1, i) if 0 <= j < true.size)
        if near > tol:
            out.append(h)
    return out


def _summary(cfg, rail, car0, car1, before_rq, after_rq, before_lift, after_lift, ident, res, big) -> dict:
    true_joints = rail.joints(0.0, float(cfg['travel']) + car0.l2 + 10.0)[0]

    def side(car, rq, lift):
        found = [round(j.height_m + car0.l2, 3) for j in lift.joints]
        return {
            'k_n_m': car.k,
            'c_n_s_m': car.c,
            'L_m': car.L,
            'y_max_pkpk_mg': max(r.y.max_peak_to_peak for r in rq) / MG,
            'y_a95_mg': max(r.y.a95_peak_to_peak for r in rq) / MG,
            'runs': len(rq),
            'joints_found_m': found,
            'joints_found_off_rail_m': joints_off_rail(found, true_joints),
        }

    n_tab = np.geomspace(0.1, 2.0, 12)
    return {
        'rail': {
            'psd': 'FRA class 6 alignment (Hamid et al., FRA DOT/FRA/ORD-83/03, 1983) x roughness_scale',
            'roughness_scale': float(cfg['roughness_scale']),
            'rms_2_10m_mm': 1e3
            * math.sqrt(np.trapezoid(rail.psd(np.linspace(0.1, 0.5, 400)), np.linspace(0.1, 0.5, 400))),
            'joint_spacing_m': float(cfg['joint_spacing']),
            'joint_rms_mm': 1e3 * float(cfg['joint_rms']),
            'large_steps_at_m': big,
        },
        'identified': {
            'k_n_m': ident.k,
            'c_n_s_m': ident.c,
            'modes_hz': list(ident.mode_frequency),
            'zeta': list(ident.mode_damping),
            'fit': ident.fit,
            'message': ident.message,
            'rail_psd_true_at': {'n_cycles_per_m': n_tab.tolist(), 'psd': rail.psd(n_tab).tolist()},
        },
        'optimised': {
            'message': res.message,
            'r2_test': res.r2_test,
            'pareto_size': res.pareto_size or len(res.pareto),
            'chosen_d1_surrogate': res.chosen.d1,
            'chosen_d1_verified': res.chosen_d1_verified,
        },
        'table': {'before': side(car0, before_rq, before_lift), 'after': side(car1, after_rq, after_lift)},
    }


def _figures(
    out, cfg, rail, car0, before_diag, before_lift, after_diag, after_lift, ident, res
) -> list[Path]:
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    figs = out / 'figures'
    figs.mkdir(parents=True, exist_ok=True)
    paths: list[Path] = []
    paths += plot_lift(before_diag, before_lift, figs, stem='ride_before')
    paths += plot_lift(after_diag, after_lift, figs, stem='ride_after')
    # y against height, before and after, with the joints found and the steps put in
    fig, ax = plt.subplots(figsize=(10, 4.2))
    for diag, colour, name in ((before_diag, 'tab:red', 'before'), (after_diag, 'tab:blue', 'after')):
        for r in diag:
            if r.height is None or 'y' not in r.weighted:
                continue
            label = f'{name} ({"up" if r.direction > 0 else "down"})'
            ax.plot(
                r.start_height_m + r.height + car0.l2,
                r.weighted['y'] / MG,
                lw=0.4,
                color=colour,
                alpha=0.8 if r.direction > 0 else 0.45,
                label=label,
            )
    heights, steps = rail.joints(0.0, float(cfg['travel']) + car0.l2 + 10.0)
    for h, s in zip(heights, steps):
        if np.max(np.abs(s)) >= 0.5 * float(cfg['section_offset']):
            ax.axvline(h, color='k', lw=1.0, ls='--')
    for j in before_lift.joints:
        ax.axvline(j.height_m + car0.l2, color='tab:green', lw=2.0, alpha=0.5)
    ax.set_xlabel(
        'height of the car mass centre above the lowest landing [m] (dashed: large rail steps put '
        'in; green: joints found)'
    )
    ax.set_ylabel('y, Wd-weighted [mg]')
    ax.set_title(
        'Side-to-side vibration against height, up and down, before and after the change', fontsize=10
    )
    ax.legend(fontsize=7, ncol=4, loc='upper right')
    readable_axes(ax, nx=10)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    p = figs / 'ride_vibration_height.png'
    fig.savefig(p, dpi=130)
    plt.close(fig)
    paths.append(p)
    # rail PSD: identified (inverse of the transfer function) against the one put in
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    n = np.asarray(ident.rail_wavenumber)
    ax.loglog(n, np.asarray(ident.rail_psd), '.', ms=3, color='tab:blue', label='identified from the ride')
    grid = np.geomspace(max(n.min(), 0.02), n.max(), 200) if n.size else np.geomspace(0.1, 2.0, 200)
    ax.loglog(
        grid, rail.psd(grid), color='k', lw=1.2, label=f'put in: FRA class 6 x {cfg["roughness_scale"]:g}'
    )
    ax.set_xlabel('spatial frequency [cycles/m]')
    ax.set_ylabel('rail deviation PSD [m^2/(cycle/m)]')
    ax.set_title(f'Rail seen by the shoes (fit R^2 {ident.fit:.3f})', fontsize=10)
    ax.grid(alpha=0.3, which='both')
    ax.legend(fontsize=8)
    fig.tight_layout()
    p = figs / 'ride_rail_psd.png'
    fig.savefig(p, dpi=130)
    plt.close(fig)
    paths.append(p)
    # Pareto front of the measured car, readable ticks
    d1 = np.array([d.d1 for d in res.pareto])
    f1 = -np.array([d.d2 for d in res.pareto])
    k = np.array([d.k for d in res.pareto]) / 1e3
    fig, ax = plt.subplots(figsize=(7.0, 4.8))
    sc = ax.scatter(f1, d1, c=k, s=14, cmap='viridis', label='Pareto front (surrogate)')
    fig.colorbar(sc, ax=ax, label='k [kN/m]')
    ax.scatter(
        [-res.chosen.d2],
        [res.chosen.d1],
        s=120,
        marker='*',
        color='tab:red',
        zorder=3,
        label=f'chosen: k {res.chosen.k / 1e3:.0f} kN/m, c {res.chosen.c:.0f} N s/m, '
        f'L {res.chosen.shoe_distance:.2f} m',
    )
    ax.scatter(
        [-res.chosen.d2],
        [res.chosen_d1_verified],
        s=50,
        marker='x',
        color='tab:red',
        zorder=3,
        label='chosen, verified by simulation',
    )
    ax.set_xlabel('f1 = -d2: first natural frequency, coupled, empty car [Hz]')
    ax.set_ylabel('d1: ISO max pk-pk, y (Wd) [m/s^2]')
    ax.set_title('Measured car under the identified rail: d1 against f1', fontsize=10)
    readable_axes(ax)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc='upper left')
    fig.tight_layout()
    p = figs / 'ride_pareto_front.png'
    fig.savefig(p, dpi=130)
    plt.close(fig)
    paths.append(p)
    return paths


def _joints_line(before: dict, after: dict, rail: dict) -> str:
    """What the joints found are: all at joints of the rail, or which are not."""
    off = {
        name: side.get('joints_found_off_rail_m', []) for name, side in (('before', before), ('after', after))
    }
    head = (
        f'The rail has a joint every {rail["joint_spacing_m"]:g} m; the diagnosis lists those whose jolts '
        'stand out of the noise in both directions, so a changed guide changes how many it finds. '
    )
    if not any(off.values()):
        return head + f'Every joint found lies within {JOINT_MATCH_M:g} m of a joint of the rail.'
    return (
        head
        + '; '.join(
            f'{name}: {len(h)} found more than {JOINT_MATCH_M:g} m from any joint of the rail ({h} m)'
            for name, h in off.items()
            if h
        )
        + '.'
    )


def report_section(summary: dict) -> str:
    """Markdown section of the ride case for report.md."""
    t = summary['table']
    b, a, f = t['before'], t['after'], t['after_realigned']
    i = summary['identified']
    r = summary['rail']
    lines = [
        '## A realistic case: from a recorded ride to a guide-system change',
        '',
        (
            f'Rail: random irregularity with the FRA class 6 alignment PSD x {r["roughness_scale"]:g} '
            f'(Hamid et al., FRA DOT/FRA/ORD-83/03, 1983; rms {r["rms_2_10m_mm"]:.2f} mm in 2-10 m '
            f'wavelengths), joints every {r["joint_spacing_m"]:g} m with random steps '
            f'({r["joint_rms_mm"]:.2f} mm rms) and one section off line (large steps at '
            f'{r["large_steps_at_m"]} m). The ride, up and down, is measured as an instrument would '
            '(256 Hz, anti-alias filter, sensor noise; hsehv_sim.ride) and written to an MCAP bag; the '
            'graph analyses it (analyser ~/analyse_bag), the optimiser identifies the car (~/identify) '
            'and optimises it (~/optimise with ride_path); the chosen design rides the same rail again.'
        ),
        '',
        '| | before (measured car) | after (chosen shoes) | after, and the section off line realigned |',
        '|---|---|---|---|',
        (
            f'| k [kN/m] | {b["k_n_m"] / 1e3:.1f} (identified {i["k_n_m"] / 1e3:.1f}) | '
            f'{a["k_n_m"] / 1e3:.1f} | {f["k_n_m"] / 1e3:.1f} |'
        ),
        (
            f'| c [N s/m] | {b["c_n_s_m"]:.0f} (identified {i["c_n_s_m"]:.0f}) | {a["c_n_s_m"]:.0f} | '
            f'{f["c_n_s_m"]:.0f} |'
        ),
        f'| L [m] | {b["L_m"]:.3f} | {a["L_m"]:.3f} | {f["L_m"]:.3f} |',
        (
            f'| y ISO max pk-pk (Wd), worst run, from the bag [mg] | {b["y_max_pkpk_mg"]:.2f} | '
            f'{a["y_max_pkpk_mg"]:.2f} | {f["y_max_pkpk_mg"]:.2f} |'
        ),
        (
            f'| y ISO A95 (Wd), worst run [mg] | {b["y_a95_mg"]:.2f} | {a["y_a95_mg"]:.2f} | '
            f'{f["y_a95_mg"]:.2f} |'
        ),
        (
            f'| rail joints found by height (diagnosis) [m] | {b["joints_found_m"]} | '
            f'{a["joints_found_m"]} | |'
        ),
        '',
        _joints_line(b, a, r),
        '',
        f'Identification: {i["message"]}. Modes {", ".join(f"{f:.3f} Hz" for f in i["modes_hz"])}.',
        '',
        f'Optimisation: {summary["optimised"]["message"]}',
        '',
        '![vibration against height](figures/ride_vibration_height.png)',
        '',
        '![rail PSD](figures/ride_rail_psd.png) ![Pareto front](figures/ride_pareto_front.png)',
        '',
        '- ' + ', '.join(f'[{p}]({p})' for p in summary['figures'] if p.endswith('.png')),
        '- bags: ' + ', '.join(f'[{p}]({p})' for p in summary['bags']),
        '',
    ]
    return '\n'.join(lines)
