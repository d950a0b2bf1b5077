"""Steps 3-6 of the identification: modes -> coarse grid -> Whittle fit -> rail PSD -> simulated fit."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import optimize, signal

from hsehv_analysis.iso.analysis import analyse
from hsehv_analysis.recordings.recording import Recording
from hsehv_opt.errors import InvalidInputError
from hsehv_opt.identify.model import (
    _initial_coefficients,
    _RunModel,
    _whittle_residuals,
    output_only_modes,
    stiffness_from_modes,
)
from hsehv_opt.identify.result import Identification, IdentificationError, IdentifyOptions
from hsehv_opt.identify.spectra import load_recording, run_spectra
from hsehv_sim.car import CarParameters
from hsehv_sim.frequencies import (
    coupled_frequencies,
    damped_modes,
    decoupled_frequencies,
)
from hsehv_sim.motion import ConstantSpeed, JerkLimitedTrip
from hsehv_sim.trip import simulate_trip


@dataclass
class _Fit:
    """The refined fit of step 4: k, c, joints' variance, rail polynomial, relative 1-sigma of k and c."""

    k: float
    c: float
    joint2: float
    coef: np.ndarray
    k_rel: float
    c_rel: float


def _check_car(m: float, J: float, l1: float, l2: float) -> None:
    for name, value in (('m', m), ('J', J), ('l1', l1), ('l2', l2)):
        if not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0.0:
            raise InvalidInputError(f'{name} must be a finite number > 0, got {value!r}')


def coarse_grid_starts(
    models: list[_RunModel], options: IdentifyOptions, from_modes: dict[str, float], noise: float
) -> list[tuple[float, float]]:
    """Step 4a: (k, c) starts of the fit: from the output-only modes, then the 4 best of a coarse grid."""
    k_lo, k_hi = options.k_range
    c_lo, c_hi = options.c_range
    deg = int(options.poly_degree)
    starts = []
    if from_modes:
        km = min(max(from_modes['k_n_m'], k_lo * 1.01), k_hi / 1.01)
        cm = min(max(from_modes['c_n_s_m'], c_lo * 1.01), c_hi / 1.01)
        starts.append((km, cm))
    grid = []
    for kg in np.geomspace(k_lo, k_hi, 36):
        for cg in np.geomspace(c_lo, c_hi, 12):
            _, mse = _initial_coefficients(models, kg, cg, noise, deg)
            grid.append((mse, kg, cg))
    grid.sort()
    starts += [(kg, cg) for _, kg, cg in grid[:4]]
    return starts


def whittle_fit(
    models: list[_RunModel], starts: list[tuple[float, float]], options: IdentifyOptions, noise: float
) -> _Fit:
    """Step 4b: k, c, rail PSD (and joints) fitted together by the Whittle likelihood, best of the starts."""
    k_lo, k_hi = options.k_range
    c_lo, c_hi = options.c_range
    deg = int(options.poly_degree)
    with_joints = options.joint_spacing > 0

    def unpack(theta):
        j2 = math.exp(theta[2]) if with_joints else 0.0
        return math.exp(theta[0]), math.exp(theta[1]), j2, np.asarray(theta[2 + with_joints :])

    def resid(theta):
        k, c, j2, coef = unpack(theta)
        return _whittle_residuals(models, k, c, coef, noise, j2)

    j_bounds = ([math.log(1e-14)], [math.log(1e-5)]) if with_joints else ([], [])
    lower = [math.log(k_lo), math.log(c_lo)] + j_bounds[0] + [-np.inf] * (deg + 1)
    upper = [math.log(k_hi), math.log(c_hi)] + j_bounds[1] + [np.inf] * (deg + 1)
    best = None
    for k0, c0 in starts:
        coef0, _ = _initial_coefficients(models, k0, c0, noise, deg)
        for j0 in (1e-12, 1e-8) if with_joints else (None,):
            theta0 = np.concatenate([[math.log(k0), math.log(c0)], [math.log(j0)] if j0 else [], coef0])
            try:
                res = optimize.least_squares(
                    resid, theta0, bounds=(lower, upper), method='trf', x_scale='jac', max_nfev=300
                )
            except (ValueError, FloatingPointError):
                continue
            if np.isfinite(res.cost) and (best is None or res.cost < best.cost):
                best = res
    if best is None:
        raise IdentificationError('the spectrum fit did not converge')
    k, c, joint2, coef = unpack(best.x)
    # covariance of log k, log c: Gauss-Newton, scaled by the reduced deviance (model misfit) and by
    # 2 for the correlation of neighbouring Welch bins (Hann window, 50 % overlap)
    jac = best.jac
    dof = max(1, jac.shape[0] - jac.shape[1])
    scale = max(1.0, 2.0 * best.cost / dof) * 2.0
    try:
        cov = np.linalg.inv(jac.T @ jac) * scale
        k_rel, c_rel = (float(math.sqrt(max(cov[i, i], 0.0))) for i in (0, 1))
    except np.linalg.LinAlgError:
        k_rel = c_rel = float('inf')
    return _Fit(k, c, joint2, coef, k_rel, c_rel)


def _trusted(fit: _Fit, modes: list[dict[str, float]], options: IdentifyOptions, warnings: list[str]) -> bool:
    """Whether the fit can be trusted; the reasons why not are added to ``warnings``."""
    trusted = True
    k_lo, k_hi = options.k_range
    c_lo, c_hi = options.c_range
    for name, val, lo, hi in (('k', fit.k, k_lo, k_hi), ('c', fit.c, c_lo, c_hi)):
        if val <= lo * 1.02 or val >= hi / 1.02:
            warnings.append(f'{name} = {val:.4g} lies on its search bound [{lo:g}, {hi:g}]: not identified')
            trusted = False
    if not fit.k_rel <= options.max_k_uncertainty:
        warnings.append(
            f'k uncertain by {100 * fit.k_rel:.1f} % (> {100 * options.max_k_uncertainty:g} %): '
            'record a longer constant-speed run or several runs'
        )
        trusted = False
    if modes and modes[0]['f_hz'] > options.band[1] or (modes and modes[0]['f_hz'] < options.band[0]):
        warnings.append('the first mode lies outside the fitted band')
        trusted = False
    return trusted


def rail_psd(
    models: list[_RunModel], fit: _Fit, noise: float
) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
    """Step 5: (wavenumbers, rail PSD seen by the shoes, model PSD of each run): the inverse of the
    transfer function where it is not in a notch and the signal is above the noise."""
    rail_n, rail_s, model_psd = [], [], []
    for mod in models:
        r = mod.run
        e = mod.expected(fit.k, fit.c, fit.coef, noise, fit.joint2)
        model_psd.append(e)
        plain = mod.plain(fit.k, fit.c)
        # not in a notch of the shoe lead/lag: |H|^2 at least 10 % of its maximum within +-15 %
        env = np.array([plain[(r.f >= 0.85 * fi) & (r.f <= 1.15 * fi)].max() for fi in r.f])
        ok = (r.psd > 2.0 * noise) & (plain > 0.1 * env)
        rail_n.append(r.f[ok] / abs(r.speed))
        rail_s.append((r.psd[ok] - noise) / plain[ok])
    order = np.argsort(np.concatenate(rail_n))
    return np.concatenate(rail_n)[order], np.concatenate(rail_s)[order], model_psd


def identify(
    source,
    *,
    m: float,
    J: float,
    l1: float,
    l2: float,
    topic: str | None = None,
    options: IdentifyOptions | None = None,
) -> Identification:
    """Identify k, c and the rail PSD from a recording (path or hsehv_analysis Recording)."""

    options = (options or IdentifyOptions()).validate()
    _check_car(m, J, l1, l2)
    rec = load_recording(source, topic) if isinstance(source, (str, Path)) else source
    # 1-2. constant-speed runs, their PSD and the noise floor
    spectra, noise, noise_source, warnings = run_spectra(rec, options)
    base = CarParameters(m=float(m), J=float(J), k=1.0e5, c=1.0e3, l1=float(l1), l2=float(l2)).validate()
    models = [_RunModel(r, base, options.point, float(options.joint_spacing)) for r in spectra]
    longest = max(spectra, key=lambda r: r.duration)

    # 3. output-only modes and k, c from them through the coupled eigenproblem
    oo_modes = output_only_modes(longest, noise)
    from_modes = stiffness_from_modes(oo_modes, base)

    # 4. refined fit: starts from the modes and from the best points of a coarse (k, c) grid
    fit = whittle_fit(models, coarse_grid_starts(models, options, from_modes, noise), options, noise)
    k, c = fit.k, fit.c
    car = CarParameters(m=float(m), J=float(J), k=k, c=c, l1=float(l1), l2=float(l2)).validate()
    modes = [
        {
            'f_hz': md.damped_hz,
            'undamped_hz': md.undamped_hz,
            'zeta': md.damping_ratio,
            'f_std_hz': 0.5 * fit.k_rel * md.undamped_hz,
        }
        for md in damped_modes(car)
    ]
    f1c, f2c = (float(v) for v in coupled_frequencies(k, l1, l2, m=m, J=J))
    f1d, f2d = (float(v) for v in decoupled_frequencies(k, l1, l2, m=m, J=J))
    trusted = _trusted(fit, modes, options, warnings)

    # 5. rail PSD seen by the shoes: inverse of the transfer function
    rail_n_all, rail_s_all, model_psd = rail_psd(models, fit, noise)
    v_all = [abs(r.speed) for r in spectra]
    rail_band = (options.band[0] / max(v_all), options.band[1] / min(v_all))
    if rail_n_all.size < 5:
        warnings.append('the signal is above the noise floor in too few bins to estimate the rail PSD')
        trusted = False

    ident = Identification(
        k=k,
        c=c,
        k_std=fit.k_rel * k,
        c_std=fit.c_rel * c,
        car=car,
        modes=modes,
        coupled_hz=(f1c, f2c),
        decoupled_hz=(f1d, f2d),
        output_only_modes=oo_modes,
        from_modes=from_modes,
        rail_coefficients=np.asarray(fit.coef, float),
        rail_band=rail_band,
        joint_rms=math.sqrt(fit.joint2),
        joint_spacing=float(options.joint_spacing),
        rail_wavenumber=rail_n_all,
        rail_psd=rail_s_all,
        noise_psd=noise,
        noise_source=noise_source,
        fit=float('nan'),
        fit_db=float('nan'),
        iso_max_pp_measured=max(r.max_pkpk for r in spectra),
        iso_max_pp_simulated=float('nan'),
        runs=spectra,
        trusted=trusted,
        warnings=warnings,
        source=str(getattr(rec, 'source', '')),
        model_psd=model_psd,
    )

    # 6. fit: simulate the identified car over rails drawn from the identified PSD
    _simulated_fit(ident, options)
    gap = iso_gap_note(ident.iso_max_pp_measured, ident.iso_max_pp_simulated)
    if gap:
        ident.warnings.append(gap)
    if not ident.fit >= options.min_fit:
        ident.warnings.append(
            f'the simulated spectrum reproduces the measured one poorly (R^2 {ident.fit:.2f} '
            f'< {options.min_fit:g})'
        )
        ident.trusted = False
    return ident


ISO_GAP = 0.25
"""Relative difference of the measured ISO max pk-pk from the simulated one (the identified car over
rails drawn from the identified PSD) beyond which the result says so [1]. Measured on simulated
500 m rides: 0.92-1.10 over a random rail with joints, 1.52 with a 1 mm section off line."""


def iso_gap_note(measured: float, simulated: float) -> str | None:
    """The warning for a measured ISO max pk-pk (y) [m/s^2] far from the ``simulated`` one, else None.

    Well above: events the random rail does not hold (a step, a section off line, a knock) set the
    measured peak. Well below: the identified rail is rougher than the rail ridden. k and c come from
    the spectra's shape, not from that peak.
    """
    if not (measured > 0 and simulated > 0 and math.isfinite(measured) and math.isfinite(simulated)):
        return None
    ratio = measured / simulated
    head = f'ISO max pk-pk (y) measured {measured:.4f} m/s^2, {abs(ratio - 1):.0%} '
    tail = f'the identified car over the identified random rail ({simulated:.4f} m/s^2): '
    if ratio > 1 + ISO_GAP:
        return (
            head + 'above ' + tail + 'events the random rail does not hold (a step, a section off line, a '
            'knock) set the measured peak (python -m hsehv_analysis RECORDING --diagnose locates them); '
            'k and c are not affected'
        )
    if ratio < 1 / (1 + ISO_GAP):
        return (
            head + 'below ' + tail + 'the identified rail is rougher than the rail ridden; designs optimised '
            'over it are judged on too rough a rail'
        )
    return None


def _simulated_fit(ident: Identification, options: IdentifyOptions) -> None:
    """Simulate every run's constant-speed part with the identified car and rail; compare spectra."""

    num, den = 0.0, 0.0
    errs = []
    sims = []
    iso = []
    for r in ident.runs:
        fs = r.sample_rate
        acc = []
        for seed in range(int(options.fit_seeds)):
            rail = ident.rail_profile(seed=1000 + seed, start=-20.0, length=2048.0)
            warm = 5.0
            start = 20.0 if r.speed > 0 else 20.0 + abs(r.speed) * (r.duration + warm) + 10.0
            motion = ConstantSpeed(speed=r.speed, duration=r.duration + warm, start_height=start)
            # sampled at the recording's rate: the band ends far below its Nyquist frequency
            trip = simulate_trip(ident.car, rail=rail, motion=motion, dt=1.0 / fs, point=options.point)
            y = trip.floor_acceleration[round(warm * fs) :]
            rng = np.random.default_rng(seed)
            y = y + rng.normal(0.0, math.sqrt(ident.noise_psd * fs / 2.0), y.size)
            f, p = signal.welch(y, fs=fs, nperseg=min(r.nperseg, y.size // 2), detrend='linear')
            acc.append(np.interp(r.f, f, p))
        sim = np.mean(acc, axis=0)
        sims.append(sim)
        lm, ls = np.log10(r.psd), np.log10(sim)
        num += float(np.sum((ls - lm) ** 2))
        den += float(np.sum((lm - lm.mean()) ** 2))
        errs.append(10.0 * (ls - lm))
    ident.simulated_psd = sims
    ident.fit = 1.0 - num / den if den > 0 else float('nan')
    ident.fit_db = float(np.sqrt(np.mean(np.concatenate(errs) ** 2)))
    # ISO max pk-pk of a whole trip like the longest run, over the identified random rail

    r = max(ident.runs, key=lambda q: q.duration)
    mo = r.motion
    travel = abs(r.speed) * r.duration + (abs(r.speed) ** 2 / max(mo['a_max'], 0.1))
    for seed in range(int(options.fit_seeds)):
        trip_motion = JerkLimitedTrip(
            travel=travel,
            speed=abs(r.speed),
            acceleration=max(mo['a_max'], 0.1),
            jerk=max(mo['jerk_max'], 0.1),
            start_height=20.0,
        )
        trip = simulate_trip(
            ident.car,
            rail=ident.rail_profile(seed=2000 + seed, length=travel + 60.0),
            motion=trip_motion,
            dt=1.0 / 256.0,
            point=options.point,
        )
        t = trip.t
        rec = Recording(
            times=t,
            x=np.zeros_like(t),
            y=trip.floor_acceleration,
            z=trip.vertical_acceleration,
            sample_rate=256.0,
            source='identified car',
        )
        iso.append(float(analyse(rec)[0].vibration['y'].pp.max_pkpk))
    ident.iso_max_pp_simulated = float(np.mean(iso))
