"""Command line: ``python -m hsehv_opt {optimise,identify,table2,evaluate,compare,direct,sweep}``.

Bad input exits with status 2 and one line on stderr; progress of long runs goes to stderr.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Sequence

import numpy as np

from hsehv_core import schema
from hsehv_core.cliargs import EXIT_BAD_INPUT, OneLineParser, add_connect_timeout
from hsehv_core.jsonable import jsonable
from hsehv_core.paths import PathRefused, prepare_output_dir, special_kind
from hsehv_core.schema import tagged
from hsehv_opt.errors import CancelledError, OptimiserError

MAX_POPULATION = 100_000
"""Largest population accepted (each generation holds parents and offspring: 2 x population designs)."""
MAX_GENERATIONS = 1_000_000
"""Largest number of generations accepted (the convergence record keeps one value per generation)."""
MAX_SAMPLES_BYTES = 100 * 2**20
"""Largest --samples file read [B]."""
OUTSIDE_TOLERANCE = 0.10
"""User samples further outside the design bounds than this fraction of the bound span are refused."""


def _regular_file(path: str, option: str) -> None:
    """Refuse FIFOs, devices and folders before opening (a FIFO would block the read forever)."""
    import os
    import stat

    try:
        st = os.stat(path)
    except OSError as exc:
        raise OptimiserError(f'cannot read {option} {path}: {exc.strerror or exc}') from None
    kind = 'a folder' if stat.S_ISDIR(st.st_mode) else special_kind(st.st_mode)
    if kind is not None:
        raise OptimiserError(f'{option} {path} is {kind}; a regular file is needed')
    if option == '--samples' and st.st_size > MAX_SAMPLES_BYTES:
        raise OptimiserError(
            f'--samples {path} is {st.st_size / 2**20:.0f} MiB; at most '
            f'{MAX_SAMPLES_BYTES / 2**20:.0f} MiB of samples are read'
        )


def _output_dir(path: str) -> None:
    """Create the --plot folder and check that files can be written there, before any work."""
    try:
        prepare_output_dir(path, '--plot')
    except PathRefused as exc:
        raise OptimiserError(str(exc)) from None


def _check_sizes(args) -> None:
    pop = getattr(args, 'population', None)
    if pop is not None and pop > MAX_POPULATION:
        raise OptimiserError(
            f'population {pop} would hold {2 * pop * 3 * 8 / 2**30:.3g} GiB of designs per '
            f'generation; at most {MAX_POPULATION} is accepted'
        )
    gen = getattr(args, 'generations', None)
    if gen is not None and gen > MAX_GENERATIONS:
        raise OptimiserError(f'generations {gen}: at most {MAX_GENERATIONS} is accepted')


def check_samples(x: np.ndarray, d1: np.ndarray, space) -> list[str]:
    """Refuse user samples with negative d1 or far outside the design bounds; warn when slightly outside."""
    if np.any(d1 < 0):
        i = int(np.argmax(d1 < 0))
        raise OptimiserError(
            f'samples row {i + 2}: d1 must be >= 0 (a peak-to-peak acceleration), got {d1[i]:g}'
        )
    lo, hi = np.asarray(space.lower), np.asarray(space.upper)
    span = hi - lo
    below = (lo - x) / span
    above = (x - hi) / span
    out = np.maximum(below, above)
    names = ('k [N/m]', 'c [N s/m]', 'L [m]')
    far = out > OUTSIDE_TOLERANCE
    if far.any():
        i, j = np.argwhere(far)[0]
        raise OptimiserError(
            f'{int(far.any(axis=1).sum())} samples lie outside the design bounds by more than '
            f'{OUTSIDE_TOLERANCE:.0%} of the span (first: row {i + 2}, {names[j]} = {x[i, j]:g}, bounds '
            f'{lo[j]:g}-{hi[j]:g}); the surrogate is fitted inside the bounds'
        )
    warnings = []
    if (out > 0).any():
        warnings.append(
            f'{int((out > 0).any(axis=1).sum())} samples lie slightly outside the design bounds '
            f'(within {OUTSIDE_TOLERANCE:.0%} of the span); the surrogate extrapolates there'
        )
    return warnings


def _config(args):
    from hsehv_opt.config import load_config

    _check_sizes(args)
    if getattr(args, 'config', None):
        _regular_file(args.config, '--config')
    cfg = load_config(args.config) if args.config else load_config()
    changes = {}
    for key in (
        'algorithm',
        'engine',
        'seed',
        'generations',
        'population',
        'objective',
        'surrogate',
        'weight',
    ):
        v = getattr(args, key, None)
        if v is not None:
            changes[key] = v
    if getattr(args, 'use_d3', False):
        changes['use_d3'] = True
    if getattr(args, 'coupled', False):
        changes['coupled_frequencies'] = True
    return cfg.replace(**changes)


def _progress_printer(quiet: bool):
    t0 = time.perf_counter()

    def hook(phase, prog):
        if quiet:
            return
        if prog is None:
            print(f'[{time.perf_counter() - t0:7.2f} s] {phase}', file=sys.stderr, flush=True)
        elif prog.generation % 50 == 0 or prog.generation == prog.generations:
            print(
                f'[{time.perf_counter() - t0:7.2f} s] generation {prog.generation}/'
                f'{prog.generations}, {prog.evaluations} evaluations, HV {prog.hypervolume:.6g}',
                file=sys.stderr,
                flush=True,
            )

    return hook


def cmd_optimise(args) -> int:
    from hsehv_opt.samples import read_samples
    from hsehv_opt.workflow import run

    if args.from_ride:
        return cmd_optimise_ride(args)
    cfg = _config(args)
    if args.plot:
        _output_dir(args.plot)
    warnings: list[str] = []
    samples = None
    if args.samples:
        _regular_file(args.samples, '--samples')
        samples = read_samples(args.samples)
        warnings += check_samples(samples[0], samples[1], cfg.space())
    for w in warnings:
        print(f'hsehv_opt: warning: {w}', file=sys.stderr, flush=True)
    res = run(cfg, samples=samples, progress=_progress_printer(args.quiet))
    out = res.to_dict(front_limit=args.front_limit)
    r2 = out['surrogate'].get('r2_test')
    if r2 is not None and math.isfinite(r2) and r2 < 0:
        w = (
            f'surrogate R^2 on the {out["surrogate"].get("n_test")} simulated test samples is {r2:.3g} (< 0: '
            'worse than their mean); the samples disagree with the simulator and the optimum is not '
            'trustworthy'
        )
        print(f'hsehv_opt: warning: {w}', file=sys.stderr, flush=True)
        warnings.append(w)
    out['warnings'] = warnings
    if args.plot:
        from hsehv_opt.plots import plot_all

        out['plots'] = [str(p) for p in plot_all(res, args.plot)]
    if args.json:
        print(json.dumps(jsonable(tagged(schema.OPTIMISE, out)), indent=1))
        return 0
    c = out['chosen']
    s = out['surrogate']
    print(f'objective      {cfg.objective}: {res.objective_note}')
    print(
        f'surrogate      {s["kind"]}, R^2 train {s["r2_train"]:.4f}, test {s["r2_test"]:.4f} '
        f'(max |error| {s["test_max_abs_error"]:.4g} m/s^2, {s["n_train"]} + {s["n_test"]} samples)'
    )
    print(
        f'search         {cfg.algorithm} ({cfg.ga().resolved_engine}), '
        f'{out["population"]} x {out["generations"]}, '
        f'{out["evaluations"]} evaluations, front {out["front_size"]} points'
    )
    print(
        f'hypervolume    {out["hypervolume"]:.6g} (reference {out["reference_point"]}, '
        f'ratio to dense front {out["hv_ratio_to_reference"]:.5f})'
    )
    print(
        f'chosen         k = {c["k_kn_m"]:.2f} kN/m, c = {c["c_n_s_m"]:.1f} N s/m, '
        f'L = {c["L_m"]:.4f} m, mu = {c["mu"]:.3f}'
    )
    print(
        f'               d1 = {c["d1"]:.4f} (surrogate), {c["d1_verified"]:.4f} m/s^2 (true), '
        f'd2 = {c["d2"]:.3f} Hz'
    )
    print('load sweep     load [kg]   d1 [m/s^2]  f1 f2 eq17 [Hz]  f1 f2 coupled [Hz]')
    for r in out['load_sweep']:
        print(
            f'               {r["load"]:8.0f}   {r["d1"]:.4f}      {r["f1_decoupled"]:.3f} '
            f'{r["f2_decoupled"]:.3f}    {r["f1_coupled"]:.3f} {r["f2_coupled"]:.3f}'
        )
    print(f'wall time      {out["wall_s"]:.2f} s')
    return 0


def cmd_optimise_ride(args) -> int:
    from hsehv_opt.errors import InvalidInputError
    from hsehv_opt.ride_opt import optimise_from_ride

    missing = [f'--{n}' for n in ('m', 'J', 'l1', 'l2') if getattr(args, n) is None]
    if missing:
        raise InvalidInputError(f'--from-ride needs the car: {" ".join(missing)}')
    cfg = _config(args)
    res = optimise_from_ride(
        cfg,
        args.from_ride,
        m=args.m,
        J=args.J,
        l1=args.l1,
        l2=args.l2,
        topic=args.ride_topic,
        lower=args.lower,
        upper=args.upper,
        identify_options=_identify_options(args),
        progress=_progress_printer(args.quiet),
    )
    out = res.as_dict(front_limit=args.front_limit)
    if args.plot:
        from hsehv_opt.plots import plot_all

        out['plots'] = [str(p) for p in plot_all(res.result, args.plot)]
    for w in res.warnings:
        print(f'hsehv_opt: warning: {w}', file=sys.stderr)
    if args.json:
        print(json.dumps(jsonable(tagged(schema.OPTIMISE_RIDE, out)), indent=1))
        return 0
    print_identification(res.identification)
    fr = out['from_ride']
    c = out['chosen']
    s = out['surrogate']
    t = fr['tradeoff']
    m = fr['measured_design']
    print(f'objective      {res.result.objective_note}')
    print(
        f'bounds         k {fr["bounds"]["lower"][0] / 1e3:.0f}-{fr["bounds"]["upper"][0] / 1e3:.0f} kN/m, '
        f'c {fr["bounds"]["lower"][1]:.0f}-{fr["bounds"]["upper"][1]:.0f} N s/m, '
        f'L {fr["bounds"]["lower"][2]:.2f}-{fr["bounds"]["upper"][2]:.2f} m (around the measured design)'
    )
    print(
        f'surrogate      {s["kind"]}, R^2 train {s["r2_train"]:.3f}, test {s["r2_test"]:.3f} '
        f'(max |error| {s["test_max_abs_error"]:.4f} m/s^2)'
    )
    print(
        f'measured       k = {m["k_n_m"] / 1e3:.1f} kN/m, c = {m["c_n_s_m"]:.0f} N s/m, '
        f'L = {m["L_m"]:.3f} m: '
        f'd1 {fr["measured_d1"]:.4f} m/s^2 over the same rails'
    )
    print(
        f'chosen         k = {c["k_kn_m"]:.1f} kN/m, c = {c["c_n_s_m"]:.0f} N s/m, L = {c["L_m"]:.3f} m: '
        f'd1 {fr["chosen_d1"]:.4f} m/s^2 verified ({100 * fr["improvement"]:.0f} % lower), '
        f'{c["d1"]:.4f} by the surrogate, f1 {-c["d2"]:.2f} Hz (coupled, empty car)'
    )
    pos = t['chosen_position_in_bounds']
    print(
        f'trade-off      front of {t["front_size"]} designs, d1 {t["front_width"]["d1_m_s2"]:.4f} m/s^2 '
        f'({100 * t["front_width"]["d1_relative"]:.0f} %) and f1 {t["front_width"]["d2_hz"]:.2f} Hz wide; '
        f'chosen at k {pos["k"]:.2f}, c {pos["c"]:.2f}, L {pos["L"]:.2f} of the bounds (0 lower, 1 upper): '
        f'{"genuine" if t["genuine"] else "a trade-off" if t["front_is_tradeoff"] else "NOT a trade-off"}'
        + ''.join(
            f'; {n} bound-limited (d1 {100 * t["bound_sensitivity"][n]:+.1f} % at mid-range)'
            for n in t['bound_limited']
        )
    )
    print(f'wall time      {fr["wall_s"]:.1f} s')
    return 0


def cmd_table2(args) -> int:
    from hsehv_opt.studies.table2 import table2_report

    rep = table2_report(
        generations=args.generations, seed=args.seed, weight=args.weight if args.weight else 0.6
    )
    if args.json:
        print(json.dumps(jsonable(tagged(schema.PAPER_TABLE2, rep)), indent=1))
        return 0
    print('Table 2 fit (x1 = k in kN/m)      fit            eq 31 printed   rel. diff')
    for r in rep['coefficients']:
        flag = '  <- misprint in eq 31' if r['misprint'] else ''
        print(f'  {r["term"]:8s}  {r["fit"]:+.5e}   {r["eq31_printed"]:+.5e}   {r["rel_diff"]:+.2e}{flag}')
    print(f'R^2 on the 30 rows: {rep["r2_train"]:.4f}')
    e = rep['eq32']
    print(
        f'eq 32 refit: p1 = {e["p1"]:.4f}, p2 = {e["p2"]:.4f}, R^2 = {e["r2"]:.4f} '
        f'(paper {e["paper_p1"]}, {e["paper_p2"]})'
    )
    print(
        f'front ends: {np.round(rep["front_ends_paper_units"], 2).tolist()} with (d1, d2) '
        f'{np.round(rep["front_ends_objectives"], 4).tolist()}'
    )
    print(
        f'chosen (lambda = {rep["weight"]}): {np.round(rep["chosen_paper_units"], 2).tolist()}, '
        f'(d1, d2) = {np.round(rep["chosen_objectives"], 4).tolist()}, mu = {rep["chosen_mu"]:.3f}'
    )
    print(
        f'paper eq 37 design {rep["paper_eq37_design"]}: d1 by the fit '
        f'{rep["paper_design_d1_by_fit"]:.4f}; same k with c = 5000: '
        f'{rep["same_k_c5000_d1_by_fit"]:.4f} (dominates it)'
    )
    return 0


def cmd_evaluate(args) -> int:
    from hsehv_opt.workflow import evaluate_design

    cfg = _config(args)
    out = evaluate_design(cfg, [args.k, args.c, args.L], args.load)
    print(json.dumps(jsonable(tagged(schema.EVALUATE, out)), indent=1))
    return 0


def cmd_compare(args) -> int:
    from dataclasses import asdict

    from hsehv_opt.indicators import reference_point
    from hsehv_opt.problem import DesignProblem
    from hsehv_opt.studies.comparison import compare_algorithms
    from hsehv_opt.workflow import reference_front_for, run

    cfg = _config(args).replace(generations=1)
    res = run(cfg, progress=_progress_printer(True))  # samples + surrogate (1-generation search)
    problem = DesignProblem(
        cfg.space(), res.surrogate.predict, coupled=cfg.coupled_frequencies, threshold=cfg.min_frequency
    )
    _, ref_F = reference_front_for(problem, cfg.space(), cfg.reference_grid)
    ref_pt = reference_point(ref_F)
    base = _config(args).ga()
    rows = compare_algorithms(
        problem, ref_F, ref_pt, args.algorithms.split(','), range(1, args.seeds + 1), base
    )
    out = {'reference_point': ref_pt, 'rows': [asdict(r) for r in rows]}
    print(json.dumps(jsonable(tagged(schema.COMPARE, out)), indent=1))
    return 0


def cmd_direct(args) -> int:
    from hsehv_opt.studies.direct import direct_optimise, surrogate_vs_direct
    from hsehv_opt.studies.sweep import dask_client
    from hsehv_opt.workflow import run

    cfg = _config(args)
    with dask_client(
        args.scheduler, 0 if args.scheduler is None else None, connect_timeout_s=args.connect_timeout
    ) as client:
        res = run(cfg, progress=_progress_printer(args.quiet))
        d = direct_optimise(cfg, progress=None, client=client)
    out = {
        'direct_wall_s': d.wall_s,
        'direct_hv_ratio': d.hv_ratio,
        'direct_true_evaluations': d.true_evaluations,
        'direct_chosen': {
            'k_n_m': d.chosen_x[0],
            'c_n_s_m': d.chosen_x[1],
            'L_m': d.chosen_x[2],
            'd1': d.chosen_F[0],
            'd2': d.chosen_F[1],
        },
        'surrogate_chosen': res.to_dict(front_limit=0)['chosen'],
        'comparison': surrogate_vs_direct(res, d),
    }
    print(json.dumps(jsonable(tagged(schema.DIRECT, out)), indent=1))
    return 0


def _identify_options(args):
    from hsehv_opt.identify import IdentifyOptions

    return IdentifyOptions(point=args.point)


def print_identification(ident, file=None) -> None:
    """Human-readable summary of an identification."""
    file = file or sys.stdout
    d = ident.as_dict()
    p = lambda *a: print(*a, file=file)
    p(
        f'recording      {d["source"]}: {len(d["runs"])} run(s) used, '
        + ', '.join(f'{r["speed_m_s"]:+.2f} m/s for {r["constant_speed_s"]:.1f} s' for r in d['runs'])
    )
    p(f'k              {ident.k / 1e3:.1f} kN/m +- {ident.k_std / 1e3:.1f} (1 sigma)')
    p(f'c              {ident.c:.0f} N s/m +- {ident.c_std:.0f}')
    for i, m in enumerate(ident.modes, 1):
        p(
            f'mode {i}         {m["f_hz"]:.3f} Hz +- {m["f_std_hz"]:.3f} (damped), zeta {m["zeta"]:.3f}; '
            f'undamped coupled {m["undamped_hz"]:.3f} Hz, eq 17 {ident.decoupled_hz[i - 1]:.3f} Hz'
        )
    oo = ', '.join(f'{m["f_hz"]:.2f} Hz (zeta {m["zeta"]:.2f})' for m in ident.output_only_modes) or 'none'
    fm = ident.from_modes
    via = (
        (
            f' -> k {fm["k_n_m"] / 1e3:.0f} kN/m, c {fm["c_n_s_m"]:.0f} N s/m by the coupled eigenproblem '
            '(start of the spectrum fit)'
        )
        if fm
        else ''
    )
    p(f'peaks          {oo}{via}')
    r = d['rail']
    p(
        f'rail           rms {r["rms_in_band_mm"]:.3f} mm over {r["band_cycles_per_m"][0]:.3f}-'
        f'{r["band_cycles_per_m"][1]:.3f} cycles/m, joint steps rms {r["joint_step_rms_mm"]:.3f} mm '
        f'every {r["joint_spacing_m"]:g} m'
    )
    p(
        f'fit            R^2 {ident.fit:.3f} of the log spectra, {ident.fit_db:.2f} dB rms; '
        f'ISO max pk-pk (y) measured {ident.iso_max_pp_measured:.4f}, '
        f'simulated {ident.iso_max_pp_simulated:.4f} m/s^2'
    )
    p(f'noise          {d["noise_rms_mg"]:.2f} mg rms ({ident.noise_source})')
    p(f'trusted        {"yes" if ident.trusted else "NO"}')


def cmd_identify(args) -> int:
    from hsehv_opt.identify import identify

    ident = identify(
        args.file,
        m=args.m,
        J=args.J,
        l1=args.l1,
        l2=args.l2,
        topic=args.topic,
        options=_identify_options(args),
    )
    if args.json:
        print(json.dumps(jsonable(tagged(schema.IDENTIFY, ident.as_dict())), indent=1))
    else:
        print_identification(ident)
    for w in ident.warnings:
        print(f'hsehv_opt: warning: {w}', file=sys.stderr)
    if not ident.trusted:
        print('hsehv_opt: the identification is not trusted (see the warnings)', file=sys.stderr)
        return EXIT_BAD_INPUT
    return 0


def _car_arguments(p, required: bool) -> None:
    p.add_argument('--m', type=float, required=required, help='car mass during the ride [kg]')
    p.add_argument('--J', type=float, required=required, help='moment of inertia [kg m^2]')
    p.add_argument('--l1', type=float, required=required, help='mass centre to the upper shoes [m]')
    p.add_argument('--l2', type=float, required=required, help='mass centre to the lower shoes [m]')
    p.add_argument(
        '--point', type=float, default=0.0, help='sensor height above the mass centre [m] (default 0)'
    )


def _common(p) -> None:
    p.add_argument('--config', help='YAML config (plain mapping or ROS params file)')
    p.add_argument('--algorithm', choices=('nsga2', 'spea2', 'smsemoa', 'moead'))
    p.add_argument(
        '--engine',
        choices=('auto', 'pymoo', 'arrays'),
        help='auto: array NSGA-II for nsga2, pymoo objects otherwise',
    )
    p.add_argument('--seed', type=int)
    p.add_argument('--generations', type=int)
    p.add_argument('--population', type=int)
    p.add_argument('--objective', choices=('paper_pp', 'steady_pp', 'iso_max_pp', 'iso_a95'))
    p.add_argument('--surrogate', choices=('rsm', 'rsm_rbf', 'auto'))
    p.add_argument('--weight', type=float, help='lambda of eq 36, in (0, 1)')
    p.add_argument('--use-d3', action='store_true', help='keep d3 as a third objective')
    p.add_argument('--coupled', action='store_true', help='coupled natural frequencies')
    p.add_argument('--quiet', action='store_true', help='no progress on stderr')


def build_parser() -> argparse.ArgumentParser:
    ap = OneLineParser(
        prog='python -m hsehv_opt',
        description="Guide-system optimisation (k, c, L) of the paper's car or of a car identified from "
        'a recorded ride: surrogate + multi-objective GA, verified by the true model.',
    )
    sub = ap.add_subparsers(dest='command', required=True, parser_class=OneLineParser)
    p = sub.add_parser('optimise', help='LHS + surrogate + MOGA + selection + verification')
    _common(p)
    p.add_argument('--samples', help='CSV k,c,L,d1 (SI) replacing the LHS training set')
    p.add_argument('--json', action='store_true', help='print one JSON object')
    p.add_argument('--plot', metavar='DIR', help='write front/surrogate/convergence PNGs')
    p.add_argument('--front-limit', type=int, default=None, help='at most this many front points')
    p.add_argument(
        '--from-ride',
        metavar='FILE',
        help='optimise the car measured in this recording (identified car and rail)',
    )
    _car_arguments(p, required=False)
    p.add_argument('--ride-topic', help="acceleration topic in the ride's bag")
    p.add_argument(
        '--lower',
        type=float,
        nargs=3,
        metavar=('K', 'C', 'L'),
        help='--from-ride bounds [N/m, N s/m, m] (default: around the measured design)',
    )
    p.add_argument('--upper', type=float, nargs=3, metavar=('K', 'C', 'L'))
    p.set_defaults(func=cmd_optimise)
    p = sub.add_parser('identify', help='identify k, c and the rail PSD from a recorded ride')
    p.add_argument('file', help='bag folder, .mcap, .db3, EVA-625 export or CSV')
    _car_arguments(p, required=True)
    p.add_argument('--topic', help='acceleration topic in a bag (default: the only one)')
    p.add_argument('--json', action='store_true', help='print one JSON object')
    p.set_defaults(func=cmd_identify)
    p = sub.add_parser('table2', help="fit the paper's Table 2 and compare with eq 31")
    p.add_argument('--generations', type=int, default=200)
    p.add_argument('--seed', type=int, default=1)
    p.add_argument('--weight', type=float, default=0.6)
    p.add_argument('--json', action='store_true')
    p.set_defaults(func=cmd_table2)
    p = sub.add_parser('evaluate', help='one design by the true model')
    _common(p)
    p.add_argument('--k', type=float, required=True, help='[N/m]')
    p.add_argument('--c', type=float, required=True, help='[N s/m]')
    p.add_argument('--L', type=float, required=True, help='[m]')
    p.add_argument('--load', type=float, default=0.0, help='[kg]')
    p.set_defaults(func=cmd_evaluate)
    p = sub.add_parser('compare', help='Table-5-style comparison of algorithms over seeds')
    _common(p)
    p.add_argument('--algorithms', default='nsga2,spea2,smsemoa,moead')
    p.add_argument('--seeds', type=int, default=10)
    p.set_defaults(func=cmd_compare)
    p = sub.add_parser('direct', help='NSGA-II on the true model vs the surrogate optimum')
    _common(p)
    p.add_argument('--scheduler', help='Dask scheduler for the true-model evaluations (tcp://host:8786)')
    add_connect_timeout(p)
    p.set_defaults(func=cmd_direct)
    # dispatched by main() before this parser (hsehv_opt.studies.sweep has its own): listed for --help
    sub.add_parser(
        'sweep',
        help='the true model over a grid or a Latin hypercube of (k, c, L), locally or on Dask '
        '(sweep --help)',
        add_help=False,
    )
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ['sweep']:
        from hsehv_opt.studies.sweep import main as sweep_main

        return sweep_main(argv[1:])
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except CancelledError as exc:
        print(f'hsehv_opt: cancelled: {exc}', file=sys.stderr)
        return 1
    except (OptimiserError, ValueError) as exc:
        print(f'hsehv_opt: error: {exc}', file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print('hsehv_opt: interrupted', file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into a pager or head that closed early
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
