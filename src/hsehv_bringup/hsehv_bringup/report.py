"""Outputs of the study: RideQuality JSON, figures, the before/after table and the Markdown report."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from hsehv_analysis.iso.analysis import AnalysisOptions, iter_runs
from hsehv_analysis.iso.report import plot_run
from hsehv_analysis.recordings.bagreader import BagSource
from hsehv_core.jsonable import jsonable
from hsehv_core.schema import RIDE_QUALITY, tagged
from hsehv_sim import paper
from hsehv_sim.car import KLK2
from hsehv_sim.peaks import max_min
from hsehv_sim.sine import peak_to_peak_sine


def message_to_dict(msg) -> dict:
    """A ROS message as plain JSON-able data (nested messages and arrays included)."""
    out = {}
    for name in msg.get_fields_and_field_types():
        value = getattr(msg, name)
        if hasattr(value, 'get_fields_and_field_types'):
            out[name] = message_to_dict(value)
        elif isinstance(value, (list, tuple, np.ndarray)) or type(value).__name__ == 'array':
            out[name] = [
                message_to_dict(v) if hasattr(v, 'get_fields_and_field_types') else jsonable(v) for v in value
            ]
        else:
            out[name] = jsonable(value)
    return out


def unweighted_pkpk(trip: dict, rq) -> float:
    """Max - min of the unweighted floor acceleration between boundaries 1 and 2 (the paper's measure)."""
    t = trip['state']['trip_time']
    y = trip['state']['floor_acceleration']
    b1, b2 = rq.boundary_times[1], rq.boundary_times[2]
    window = (t >= b1) & (t <= b2)
    return max_min(y[window])


def readable_axes(ax, nx: int = 5, ny: int = 5) -> None:
    """At most a few ticks per axis, with an offset or a power of ten for a narrow range, so that
    tick labels never overlap (a front 2e-5 m/s^2 wide otherwise prints 0.0403175 ... side by side)."""
    from matplotlib.ticker import MaxNLocator, ScalarFormatter

    ax.xaxis.set_major_locator(MaxNLocator(nbins=nx))
    ax.yaxis.set_major_locator(MaxNLocator(nbins=ny))
    for axis in (ax.xaxis, ax.yaxis):
        fmt = ScalarFormatter(useOffset=True)
        fmt.set_powerlimits((-3, 4))
        axis.set_major_formatter(fmt)


def before_after_figure(before: dict, after: dict):
    """The floor acceleration of the two trips with their boundaries, one above the other on the same
    time and acceleration scales (an engineer compares them by eye)."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 1, figsize=(10, 6), sharex=True, sharey=True)
    for a, trip in zip(ax, (before, after)):
        st, rq = trip['state'], trip['bag_result']
        a.plot(st['trip_time'], st['floor_acceleration'], lw=0.5, label='floor acceleration y (unweighted)')
        for i, tb in enumerate(rq.boundary_times):
            a.axvline(tb, color='0.3', ls='--', lw=0.7)
            a.annotate(str(i), (tb, 1.01), xycoords=('data', 'axes fraction'), fontsize=8)
        a.set_ylabel('[m/s^2]')
        a.set_title(
            f'{trip["name"]}: ISO max pk-pk (Wd) {rq.y.max_peak_to_peak:.4f} m/s^2, '
            f'A95 {rq.y.a95_peak_to_peak:.4f} m/s^2',
            fontsize=9,
        )
        a.grid(alpha=0.3)
    ax[1].set_xlabel('trip time [s]')
    fig.tight_layout()
    return fig


def _plots(out: Path, before: dict, after: dict, opt) -> list[Path]:
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    figs = out / 'figures'
    figs.mkdir(parents=True, exist_ok=True)
    paths: list[Path] = []
    for trip in (before, after):
        src = BagSource(Path(trip['bag']), topic='/car/imu')
        for run in iter_runs(src.chunks(), AnalysisOptions(keep_traces=True)):
            paths += plot_run(run, figs, stem=f'trip_{trip["name"]}')
    fig = before_after_figure(before, after)
    p = figs / 'before_after.png'
    fig.savefig(p, dpi=120)
    plt.close(fig)
    paths.append(p)
    # Pareto front with the chosen point
    d1 = np.array([d.d1 for d in opt.pareto])
    f1 = -np.array([d.d2 for d in opt.pareto])
    fig, a = plt.subplots(figsize=(6.5, 4.5))
    a.scatter(d1, f1, s=12, label='Pareto front (surrogate)')
    a.scatter(
        [opt.chosen.d1],
        [-opt.chosen.d2],
        s=60,
        color='tab:red',
        marker='*',
        label=f'chosen, lambda = {0.6:g}: k {opt.chosen.k / 1e3:.1f} kN/m',
    )
    a.set_xlabel('d1: peak-to-peak horizontal acceleration [m/s^2]')
    a.set_ylabel('f1 = -d2 [Hz]')
    readable_axes(a)
    a.grid(alpha=0.3)
    a.legend(fontsize=8)
    fig.tight_layout()
    p = figs / 'pareto_front.png'
    fig.savefig(p, dpi=120)
    plt.close(fig)
    paths.append(p)
    return paths


def write_outputs(
    out: Path, settings: dict, designs: dict, evals: dict, before: dict, after: dict, opt, sweep: list
) -> dict:
    """Write everything into ``out``; return the summary."""
    rq_dir = out / 'ride_quality'
    rq_dir.mkdir(parents=True, exist_ok=True)
    for trip in (before, after):
        for kind in ('live', 'bag_result'):
            (rq_dir / f'{trip["name"]}_{"live" if kind == "live" else "bag"}.json').write_text(
                json.dumps(tagged(RIDE_QUALITY, message_to_dict(trip[kind])), indent=2)
            )
    objective = settings['optimise']['objective']
    tr = settings['trip']
    rows = {}
    for name, trip in (('before', before), ('after', after)):
        ev = evals[name]
        d = designs[name]
        rq = trip['bag_result']
        paper_pp = float(
            peak_to_peak_sine(
                d['k'],
                d['c'],
                d['L'] - KLK2.l2,
                KLK2.l2,
                speed=tr['speed'],
                amplitude=tr['amplitude_left'],
                wavelength=tr['wavelength'],
            )
        )
        rows[name] = {
            'k_n_m': d['k'],
            'c_n_s_m': d['c'],
            'L_m': d['L'],
            'd1_objective': objective,
            'd1_m_s2': ev.d1_true,
            'd1_paper_pp_m_s2': paper_pp,
            'iso_max_pkpk_y_m_s2': rq.y.max_peak_to_peak,
            'iso_a95_y_m_s2': rq.y.a95_peak_to_peak,
            'iso_max_pkpk_y_live_m_s2': trip['live'].y.max_peak_to_peak,
            'unweighted_pkpk_y_m_s2': unweighted_pkpk(trip, rq),
            'f1_decoupled_hz': ev.f1_decoupled,
            'f2_decoupled_hz': ev.f2_decoupled,
            'f1_coupled_hz': ev.f1_coupled,
            'f2_coupled_hz': ev.f2_coupled,
            'samples': trip['samples'],
            'recorded_messages': trip['recorded'],
        }
    b, a = rows['before'], rows['after']
    p_opt, p_f = paper.OPTIMUM, paper.TABLE1_FREQUENCIES_HZ
    lines = [
        '| | before | after | paper before | paper after |',
        '|---|---|---|---|---|',
        f'| k [kN/m] | {b["k_n_m"] / 1e3:.2f} | {a["k_n_m"] / 1e3:.2f} | {KLK2.k / 1e3:g} | {p_opt["k"] / 1e3:g} |',
        f'| c [N s/m] | {b["c_n_s_m"]:.1f} | {a["c_n_s_m"]:.1f} | {KLK2.c:g} | {p_opt["c"]:g} |',
        f'| L [m] | {b["L_m"]:.3f} | {a["L_m"]:.3f} | {KLK2.L:g} | {p_opt["L"]:g} |',
        f'| d1 = {objective} (the optimised objective, true model) [m/s^2] | {b["d1_m_s2"]:.4f} | '
        f'{a["d1_m_s2"]:.4f} | | |',
        f"| paper's d1: unweighted pk-pk, 10 s from rest, const. speed [m/s^2] | {b['d1_paper_pp_m_s2']:.4f} | "
        f'{a["d1_paper_pp_m_s2"]:.4f} | {paper.PP_AT_7_M_S:.3f} (Fig 4d) | {p_opt["d1_surrogate"]:.3f} '
        f'(its surrogate; {p_opt["d1_verified"]:.3f} simulated) |',
        f'| y unweighted max-min, constant-speed region of the trip [m/s^2] | {b["unweighted_pkpk_y_m_s2"]:.4f} | '
        f'{a["unweighted_pkpk_y_m_s2"]:.4f} | | |',
        f'| y ISO max pk-pk (Wd), from the bag [m/s^2] | {b["iso_max_pkpk_y_m_s2"]:.4f} | '
        f'{a["iso_max_pkpk_y_m_s2"]:.4f} | | {paper.PROTOTYPE_ISO["max_pkpk"]:.3f} (prototype) |',
        f'| y ISO max pk-pk (Wd), live [m/s^2] | {b["iso_max_pkpk_y_live_m_s2"]:.4f} | '
        f'{a["iso_max_pkpk_y_live_m_s2"]:.4f} | | |',
        f'| y ISO A95 (Wd), from the bag [m/s^2] | {b["iso_a95_y_m_s2"]:.4f} | {a["iso_a95_y_m_s2"]:.4f} | | '
        f'{paper.PROTOTYPE_ISO["a95"]:.3f} (prototype) |',
        f'| f1 eq 17 / coupled [Hz] | {b["f1_decoupled_hz"]:.3f} / {b["f1_coupled_hz"]:.3f} | '
        f'{a["f1_decoupled_hz"]:.3f} / {a["f1_coupled_hz"]:.3f} | {p_f[0]:.2f} | {p_opt["f1"]:.2f} |',
        f'| f2 eq 17 / coupled [Hz] | {b["f2_decoupled_hz"]:.3f} / {b["f2_coupled_hz"]:.3f} | '
        f'{a["f2_decoupled_hz"]:.3f} / {a["f2_coupled_hz"]:.3f} | {p_f[1]:.2f} | {p_opt["f2"]:.2f} |',
    ]
    table = '\n'.join(lines)
    sweep_rows = [
        {
            'load_kg': load,
            'd1_m_s2': ev.d1_true,
            'f1_decoupled_hz': ev.f1_decoupled,
            'f2_decoupled_hz': ev.f2_decoupled,
            'f1_coupled_hz': ev.f1_coupled,
            'f2_coupled_hz': ev.f2_coupled,
        }
        for load, ev in sweep
    ]
    sweep_table = '\n'.join(
        [
            f'| load [kg] | d1 ({objective}) [m/s^2] | f1 eq 17 [Hz] | f1 coupled [Hz] | f2 eq 17 [Hz] | f2 coupled [Hz] |',
            '|---|---|---|---|---|---|',
        ]
        + [
            f'| {r["load_kg"]:g} | {r["d1_m_s2"]:.4f} | {r["f1_decoupled_hz"]:.3f} | '
            f'{r["f1_coupled_hz"]:.3f} | {r["f2_decoupled_hz"]:.3f} | {r["f2_coupled_hz"]:.3f} |'
            for r in sweep_rows
        ]
    )
    figures = _plots(out, before, after, opt)
    opt_summary = {
        'chosen': {
            'k_n_m': opt.chosen.k,
            'c_n_s_m': opt.chosen.c,
            'L_m': opt.chosen.shoe_distance,
            'd1': opt.chosen.d1,
            'd2': opt.chosen.d2,
            'd1_verified': opt.chosen_d1_verified,
            'mu': opt.chosen_mu,
        },
        'r2_train': opt.r2_train,
        'r2_test': opt.r2_test,
        'hypervolume': opt.hypervolume,
        'reference_point': list(opt.reference_point),
        'evaluations': opt.evaluations,
        'true_evaluations': opt.true_evaluations,
        'wall_time_s': opt.wall_time,
        'front_size': len(opt.pareto),
        'message': opt.message,
    }
    rel = lambda p: p.relative_to(out).as_posix()
    md = [
        '# hsehv study: the KLK2 of Qiu et al. (2020), end to end over ROS 2',
        '',
        f'Trip: {settings["trip"]["travel"]:g} m at {settings["trip"]["speed"]:g} m/s (jerk-limited, rest to rest), '
        f'sine rail A1 = {settings["trip"]["amplitude_left"] * 1e3:g} mm, wavelength {settings["trip"]["wavelength"]:g} m, '
        f'{settings["trip"]["sample_rate"]:g} Hz, time scale {settings["trip"]["time_scale"]:g}. '
        'Nodes: rail_profile -> simulator -> analyser and recorder; optimiser behind its services.',
        '',
        '## Before and after (Table 3)',
        '',
        table,
        '',
        f"d1 is the objective the optimiser minimised ({objective}); the paper's own d1 (unweighted, from rest, "
        'modelling choices in docs/reproduction.md) is shown beside it. The ISO values are Wd-weighted '
        'zero-crossing peak-to-peak values of the recorded trip between boundaries 1 and 2, from the MCAP bag '
        'and live.',
        '',
        '## Optimisation',
        '',
        f'R^2 train {opt.r2_train:.4f}, test {opt.r2_test:.4f}; hypervolume {opt.hypervolume:.5g} against '
        f'{[round(float(v), 4) for v in opt.reference_point]}; {opt.evaluations} surrogate evaluations, {opt.true_evaluations} '
        f'true-model evaluations, {opt.wall_time:.2f} s; chosen mu = {opt.chosen_mu:.3f}. {opt.message}',
        '',
        f'![Pareto front]({rel(out / "figures" / "pareto_front.png")})',
        '',
        '## Load sweep of the chosen design (Table 4)',
        '',
        sweep_table,
        '',
        '## Trips',
        '',
        f'![before/after]({rel(out / "figures" / "before_after.png")})',
        '',
    ]
    md += [f'- [{rel(p)}]({rel(p)})' for p in figures if p.suffix in ('.png', '.pdf')]
    md += [
        '',
        '## Files',
        '',
        '- bags: ' + ', '.join(f'[{rel(t["bag"])}]({rel(t["bag"])})' for t in (before, after)),
        '- RideQuality: ' + ', '.join(f'[{rel(p)}]({rel(p)})' for p in sorted(rq_dir.glob('*.json'))),
        '- [summary.json](summary.json)',
        '',
    ]
    (out / 'report.md').write_text('\n'.join(md))
    return {
        'table': table,
        'load_sweep': sweep_rows,
        'trips': rows,
        'optimisation': opt_summary,
        'figures': [rel(p) for p in figures],
    }
