"""Output-only estimation of a lift car's horizontal modes from the ride (no input measured).

Method: a modal model of the acceleration PSD is fitted to the Welch PSD of the constant-speed
region (Hann segments, 50 % overlap), in the log domain, with the leakage of the Hann window
modelled (the model PSD is convolved with the window's spectral kernel before it is compared, so
a segment shorter than a mode's decay does not bias frequency or damping). The model is

    P(f) = G exp(alpha ln f + beta ln^2 f) |sum_i (a_i + b_i exp(-j 2 pi f T)) / D_i(f)|^2 + N0,
    D_i(f) = 1 - (f / f_i)^2 + 2 j zeta_i f / f_i,

the response of modes i (natural frequency f_i, damping ratio zeta_i) to a rail irregularity with
a smooth spectrum (G, alpha, beta: a power law with curvature, f in Hz) that reaches the car
twice: through the upper guide shoes and, T = L / v later, through the lower ones (L: shoe
distance, v: speed). The delayed second input is an echo: it puts zeros into the response
spectrum every v / L Hz, and without them in the model a PSD peak sits up to ~5 % off its mode
(for the paper's car at 7 m/s: 2.40 Hz for a 2.52 Hz mode). Going down the lower
shoes lead: a_i and b_i swap. N0 is the sensor noise floor. T is the quefrency of the strongest
peak of the power cepstrum (the spectrum of the detrended log PSD) for shoe distances
``shoe_distance_range`` at the measured speed; the model with that delay competes with the model
without it (b_i = 0) and with the model without any mode (power law and noise floor only). The
number of modes (0 to ``max_modes``), the initial frequencies (combinations of the most prominent
PSD peaks) and the delay are chosen by the Bayesian information criterion. Records of several
runs of one car (up and down) are fitted together.

Uncertainty: standard uncertainties of f_i and zeta_i from a delete-a-group jackknife over the
Welch segments (up to 8 groups; each refit leaves one group out), which needs at least 4 segments;
with fewer, from the
Jacobian of the log-PSD fit with the residual variance (marked in ``uncertainty_method``). Both
are statistical only: a model that does not fit the car (e.g. more than ``max_modes`` modes in the
band, non-proportional damping) biases the estimate beyond them.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy import optimize, signal

FloatArray = npt.NDArray[np.float64]

F_REF = 1.0
MAX_JACKKNIFE = 8
"""Largest number of jackknife groups (delete-a-group jackknife over the Welch segments)."""


@dataclass
class Mode:
    """One estimated mode."""

    axis: str
    f_hz: float
    """Natural frequency [Hz]."""
    zeta: float
    """Damping ratio [1]."""
    f_std_hz: float
    """Standard uncertainty of f_hz [Hz]."""
    zeta_std: float
    """Standard uncertainty of zeta [1]."""
    uncertainty_method: str
    shoe_delay_s: float | None = None
    """Delay between upper- and lower-shoe inputs the fit chose [s]; None: no-delay model."""
    shoe_distance_m: float | None = None
    """That delay times the speed: the guide-shoe distance seen in the ride [m]."""

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""

        def num(v: float | None, d: int = 5) -> float | None:
            return None if v is None or not math.isfinite(v) else round(float(v), d)

        return {
            'axis': self.axis,
            'f_hz': num(self.f_hz, 4),
            'zeta': num(self.zeta, 4),
            'f_uncertainty_hz': num(self.f_std_hz, 4),
            'zeta_uncertainty': num(self.zeta_std, 4),
            'uncertainty_method': self.uncertainty_method,
            'shoe_delay_s': num(self.shoe_delay_s, 4),
            'shoe_distance_m': num(self.shoe_distance_m, 3),
        }


@dataclass
class ModalOptions:
    """Options of the modal fit."""

    band: tuple[float, float] = (0.5, 15.0)
    """Band searched for modes [Hz]."""
    max_modes: int = 2
    """Largest number of modes fitted per axis."""
    segment_s: float = 8.0
    """Longest Welch segment [s]."""
    min_duration_s: float = 20.0
    """Shortest data that gets modes [s]: on simulated rides 16 s gave 6 % rms error in the first mode
    with uncertainties that did not cover it, 74 s gave 2.4 % (bench/diagnose.py)."""
    shoe_distance_range: tuple[float, float] = (1.5, 15.0)
    """Shoe distances searched for the input delay (cepstrum) [m]."""
    max_zeta: float = 0.5
    """Modes fitted with more damping than this are not reported [1]."""
    min_echo: float = 3.0
    """Cepstral significance from which the shoe-delay model competes [1]."""
    min_evidence: float = 10.0
    """BIC advantage the best model needs over the model without modes (10: strong evidence) [1]."""
    max_relative_uncertainty: float = 0.1
    """Modes whose frequency uncertainty exceeds this fraction of their frequency are not reported [1]."""
    max_zeta_relative_uncertainty: float = 0.5
    """Modes whose damping uncertainty exceeds this fraction of their damping are not reported [1]: on
    white noise alone (36 s at 256 Hz, seeds 0-59) 7 records gave a mode, its damping uncertain by
    52 % to 640 %, a chance peak of the periodogram; the true modes of the simulated rides in the
    tests come out uncertain by 10-35 % (about sqrt(1 / (2 pi f zeta T)) for a record of T s)."""


@dataclass
class _Record:
    f: FloatArray
    psd: FloatArray
    segs: FloatArray
    """Per-segment periodograms (K, nf)."""
    df: float
    nper: int
    swap: bool


def _kernel(nper: int, half_bins: int = 4, over: int = 4) -> tuple[FloatArray, FloatArray]:
    """Offsets [bins] and weights of the Hann window's power kernel (sums to 1)."""
    w = signal.windows.hann(nper, sym=False)
    nf = over * nper
    power = np.abs(np.fft.fft(w, nf)) ** 2
    d = np.fft.fftfreq(nf) * nper
    keep = np.abs(d) <= half_bins
    order = np.argsort(d[keep])
    return d[keep][order], power[keep][order] / power[keep].sum()


class _Model:
    """The modal PSD model with m modes; delay T (None: no delayed input)."""

    def __init__(self, m: int, delay: float | None) -> None:
        self.m = m
        self.delay = delay

    @property
    def n_params(self) -> int:
        per = 4 if self.delay is not None else 3
        return per * self.m - (1 if self.m else 0) + 4

    def unpack(
        self, th: FloatArray
    ) -> tuple[list[tuple[float, float, float, float]], float, float, float, float]:
        modes = []
        pos = 0
        for i in range(self.m):
            f_i, lz = th[pos], th[pos + 1]
            pos += 2
            a = 1.0 if i == 0 else th[pos]
            pos += 0 if i == 0 else 1
            b = 0.0
            if self.delay is not None:
                b = th[pos]
                pos += 1
            modes.append((float(f_i), float(math.exp(lz)), float(a), float(b)))
        lg, alpha, beta, ln0 = th[pos : pos + 4]
        return modes, float(lg), float(alpha), float(beta), float(ln0)

    def psd(self, th: FloatArray, f: FloatArray, swap: bool) -> FloatArray:
        modes, lg, alpha, beta, ln0 = self.unpack(th)
        acc = np.zeros(f.shape, dtype=np.complex128)
        delay = np.exp(-2j * np.pi * f * self.delay) if self.delay is not None else None
        for f_i, z, a, b in modes:
            r = f / f_i
            d = 1.0 - r * r + 2j * z * r
            if delay is None:
                acc += a / d
            else:
                acc += ((b + a * delay) if swap else (a + b * delay)) / d
        lf = np.log(f / F_REF)
        return np.exp(lg + alpha * lf + beta * lf * lf) * np.abs(acc) ** 2 + np.exp(ln0)

    def initial(self, freqs: list[float], zetas: list[float], level: float, floor: float) -> FloatArray:
        th: list[float] = []
        for i in range(self.m):
            th += [freqs[i], math.log(zetas[i])]
            if i:
                th.append(0.5)
            if self.delay is not None:
                th.append(0.3)
        th += [math.log(level), 0.0, 0.0, math.log(floor)]
        return np.array(th)

    def bounds(self, band: tuple[float, float], max_zeta: float) -> tuple[FloatArray, FloatArray]:
        lo: list[float] = []
        hi: list[float] = []
        for i in range(self.m):
            lo += [band[0], math.log(1e-3)]
            hi += [band[1], math.log(max(2 * max_zeta, 0.9))]
            if i:
                lo.append(-np.inf)
                hi.append(np.inf)
            if self.delay is not None:
                lo.append(-np.inf)
                hi.append(np.inf)
        lo += [-np.inf, -12.0, -3.0, -np.inf]
        hi += [np.inf, 12.0, 3.0, np.inf]
        return np.array(lo), np.array(hi)


def _record(data: FloatArray, fs: float, options: ModalOptions, swap: bool) -> _Record | None:
    n = data.size
    nper = min(int(round(options.segment_s * fs)), n // 2)
    if nper < 16:
        return None
    f, t, sxx = signal.spectrogram(
        data,
        fs,
        window='hann',
        nperseg=nper,
        noverlap=nper // 2,
        detrend='constant',
        scaling='density',
        mode='psd',
    )
    segs = sxx.T  # (K, nf)
    keep = (f >= options.band[0] * 0.7) & (f <= min(options.band[1] * 1.3, 0.45 * fs))
    if keep.sum() < 8:
        return None
    return _Record(f[keep], segs[:, keep].mean(axis=0), segs[:, keep], float(f[1] - f[0]), nper, swap)


class _Fitter:
    def __init__(self, records: list[_Record], options: ModalOptions) -> None:
        self.records = records
        self.options = options
        self.kernels = {r.nper: _kernel(r.nper) for r in records}
        self.grids = []
        for r in records:
            dd, kk = self.kernels[r.nper]
            grid = np.abs(r.f[:, None] - dd[None, :] * r.df)
            self.grids.append((np.maximum(grid, 1e-6), kk))

    def expected(self, model: _Model, th: FloatArray, k: int) -> FloatArray:
        grid, kk = self.grids[k]
        r = self.records[k]
        return model.psd(th, grid.ravel(), r.swap).reshape(grid.shape) @ kk

    def residual(self, model: _Model, th: FloatArray, psds: list[FloatArray]) -> FloatArray:
        out = []
        for k, p in enumerate(psds):
            e = self.expected(model, th, k)
            out.append(np.log(np.maximum(e, 1e-300)) - np.log(np.maximum(p, 1e-300)))
        return np.concatenate(out)

    def fit(
        self, model: _Model, th0: FloatArray, psds: list[FloatArray] | None = None
    ) -> optimize.OptimizeResult:
        psds = psds if psds is not None else [r.psd for r in self.records]
        lo, hi = model.bounds(self.options.band, self.options.max_zeta)
        th0 = np.clip(th0, lo + 1e-9, hi - 1e-9)
        return optimize.least_squares(
            lambda th: self.residual(model, th, psds), th0, bounds=(lo, hi), x_scale='jac', max_nfev=400
        )


def _candidates(recs: list[_Record], band: tuple[float, float], count: int) -> list[float]:
    """Frequencies of the most prominent peaks of the mean log PSD in the band (lightly smoothed)."""
    rec = recs[0]
    logp = np.mean([np.log(np.maximum(np.interp(rec.f, r.f, r.psd), 1e-300)) for r in recs], axis=0)
    inband = (rec.f >= band[0]) & (rec.f <= band[1])
    if inband.sum() < 3:
        return []
    smooth = np.convolve(logp, np.ones(3) / 3, mode='same')
    idx, props = signal.find_peaks(np.where(inband, smooth, -1e300), prominence=0.2)
    order = np.argsort(props['prominences'])[::-1][:count]
    return sorted(float(rec.f[idx[i]]) for i in order)


def shoe_delay(
    recs: list[_Record], band: tuple[float, float], t_range: tuple[float, float]
) -> tuple[float, float]:
    """Return (delay [s], significance) of the strongest echo in the cepstrum of the log PSD.

    The delayed second input ripples the log PSD with a period of 1 / T Hz; the power cepstrum (the
    spectrum of the detrended log PSD) peaks at quefrency T. Significance: the peak over the median
    of the cepstrum in the searched range (about 1-2 for none, > 5 for a clear echo).
    """
    acc = None
    q = None
    for r in recs:
        sel = (r.f >= band[0]) & (r.f <= band[1])
        if sel.sum() < 16:
            continue
        lp = np.log(np.maximum(r.psd[sel], 1e-300))
        fb = r.f[sel]
        lp = lp - np.polyval(np.polyfit(fb, lp, 3), fb)
        nfft = max(4096, 8 * lp.size)
        cep = np.abs(np.fft.rfft(lp * np.hanning(lp.size), nfft))
        qq = np.fft.rfftfreq(nfft, r.df)
        if acc is None:
            acc, q = cep, qq
        else:
            acc = acc + np.interp(q, qq, cep)
    if acc is None or q is None:
        return math.nan, 0.0
    hi = min(t_range[1], 0.5 / max(r.df for r in recs) * 0.9)
    sel = (q >= t_range[0]) & (q <= hi)
    if sel.sum() < 8:
        return math.nan, 0.0
    k = int(np.argmax(acc[sel]))
    return float(q[sel][k]), float(acc[sel][k] / np.median(acc[sel]))


def estimate_modes(
    records: list[tuple[FloatArray, int]],
    fs: float,
    *,
    axis: str,
    speed: float | None = None,
    options: ModalOptions | None = None,
) -> tuple[list[Mode], list[str]]:
    """Estimate the modes of one horizontal axis from one or more constant-speed records.

    Args:
        records: (acceleration [m/s^2], direction +1 up / -1 down) per run, same axis, same car.
        fs: Sample rate [Hz].
        axis: Axis name for the results.
        speed: Constant speed of the records [m/s]; None: no shoe-delay model.
        options: Fit options.

    Returns:
        (modes, warnings): no mode and a warning where the data do not allow an estimate.

    """
    options = options or ModalOptions()
    notes: list[str] = []
    total = sum(d.size for d, _ in records) / fs
    if total < options.min_duration_s:
        notes.append(
            f'modes {axis}: {total:.2f} s of constant speed, less than {options.min_duration_s:g} s: no modes'
        )
        return [], notes
    band = (options.band[0], min(options.band[1], 0.4 * fs))
    if band[1] <= 2 * band[0]:
        notes.append(f'modes {axis}: sample rate {fs:g} Hz too low for the mode band: no modes')
        return [], notes
    recs = [
        r for r in (_record(np.asarray(d, float), fs, options, d_ < 0) for d, d_ in records) if r is not None
    ]
    if not recs:
        notes.append(f'modes {axis}: records too short for a spectrum: no modes')
        return [], notes
    if max(float(np.max(r.psd)) for r in recs) <= 0:
        notes.append(f'modes {axis}: no signal: no modes')
        return [], notes
    fitter = _Fitter(recs, options)
    cands = _candidates(recs, band, options.max_modes + 2)
    if not cands:
        notes.append(f'modes {axis}: no spectral peak in {band[0]:g}-{band[1]:g} Hz: no modes')
        return [], notes
    n_bins = sum(r.f.size for r in recs)
    allp = np.concatenate([r.psd for r in recs])
    level = float(np.median(allp))
    floor = float(np.min(allp))
    delays: list[float | None] = [None]
    if speed is not None and math.isfinite(speed) and speed > 0.05:
        lo, hi = options.shoe_distance_range
        delay, significance = shoe_delay(recs, (0.5, min(25.0, 0.4 * fs)), (lo / speed, hi / speed))
        if math.isfinite(delay) and significance >= options.min_echo:
            delays.append(delay)
    best: tuple[float, _Model, optimize.OptimizeResult] | None = None
    bic_none = math.inf
    for m in range(options.max_modes + 1):
        for picks in itertools.combinations(cands[: options.max_modes + 1], m):
            for delay in delays if m else [None]:
                model = _Model(m, delay)
                th0 = model.initial(sorted(picks), [0.05] * m, level, floor)
                try:
                    res = fitter.fit(model, th0)
                except (ValueError, FloatingPointError):
                    continue
                rss = float(np.sum(res.fun**2))
                bic = n_bins * math.log(max(rss, 1e-300) / n_bins) + model.n_params * math.log(n_bins)
                if m == 0:
                    bic_none = bic
                if best is None or bic < best[0]:
                    best = (bic, model, res)
    if best is None:
        notes.append(f'modes {axis}: the modal fit did not converge: no modes')
        return [], notes
    bic, model, res = best
    if model.m == 0 or bic_none - bic < options.min_evidence:
        notes.append(
            f'modes {axis}: no resonance stands out of the spectrum (a power law and the noise floor '
            'fit it as well): no modes'
        )
        return [], notes
    th = res.x
    stds, method = _uncertainty(fitter, model, res, notes, axis)
    modes_out: list[Mode] = []
    fitted, *_ = model.unpack(th)
    for i, (f_i, z, _, _) in enumerate(fitted):
        f_std, z_std = stds[i]
        if not band[0] < f_i < band[1] or z > options.max_zeta:
            notes.append(
                f'modes {axis}: a fitted mode at {f_i:.2f} Hz (zeta {z:.2f}) is at the band edge or '
                'overdamped: not reported'
            )
            continue
        if not f_std <= options.max_relative_uncertainty * f_i:
            notes.append(
                f'modes {axis}: a fitted mode at {f_i:.2f} Hz is not resolved (uncertainty '
                f'{f_std:.2f} Hz > {100 * options.max_relative_uncertainty:g} %): not reported'
            )
            continue
        if not z_std <= options.max_zeta_relative_uncertainty * z:
            notes.append(
                f'modes {axis}: a peak at {f_i:.2f} Hz is no resolved mode (damping {z:.3f} +- {z_std:.3f}, '
                f'more than {100 * options.max_zeta_relative_uncertainty:g} % uncertain): a chance peak of '
                'the spectrum, not reported'
            )
            continue
        modes_out.append(
            Mode(
                axis,
                f_i,
                z,
                f_std,
                z_std,
                method,
                model.delay,
                None if model.delay is None or speed is None else model.delay * speed,
            )
        )
    modes_out.sort(key=lambda mo: mo.f_hz)
    return modes_out, notes


def _uncertainty(
    fitter: _Fitter, model: _Model, res: optimize.OptimizeResult, notes: list[str], axis: str
) -> tuple[list[tuple[float, float]], str]:
    k_total = sum(r.segs.shape[0] for r in fitter.records)
    th = res.x
    fitted, *_ = model.unpack(th)
    index = _mode_param_index(model)
    if k_total >= 4:
        reps = []
        groups = min(k_total, MAX_JACKKNIFE)
        label = np.arange(k_total) * groups // k_total
        for drop in range(groups):
            psds = []
            pos = 0
            for r in fitter.records:
                k = r.segs.shape[0]
                keep = [i for i in range(k) if label[pos + i] != drop]
                pos += k
                psds.append(r.segs[keep].mean(axis=0) if keep else r.psd)
            try:
                rr = fitter.fit(model, th, psds)
            except (ValueError, FloatingPointError):
                continue
            reps.append(rr.x)
        if len(reps) >= 3:
            reps_a = np.array(reps)
            n = reps_a.shape[0]
            out = []
            for fi, zi in index:
                fvals = reps_a[:, fi]
                zvals = np.exp(reps_a[:, zi])
                f_std = math.sqrt((n - 1) / n * float(np.sum((fvals - fvals.mean()) ** 2)))
                z_std = math.sqrt((n - 1) / n * float(np.sum((zvals - zvals.mean()) ** 2)))
                out.append((f_std, z_std))
            return out, f'jackknife over {n} groups of Welch segments'
    jac = res.jac
    dof = max(1, jac.shape[0] - jac.shape[1])
    s2 = float(np.sum(res.fun**2)) / dof
    try:
        cov = np.linalg.pinv(jac.T @ jac) * s2
    except np.linalg.LinAlgError:
        notes.append(f'modes {axis}: no uncertainty (singular fit)')
        return [(math.nan, math.nan)] * model.m, 'none'
    out = []
    for (fi, zi), (_, z, _, _) in zip(index, fitted):
        out.append((math.sqrt(max(cov[fi, fi], 0.0)), z * math.sqrt(max(cov[zi, zi], 0.0))))
    notes.append(f'modes {axis}: only {k_total} Welch segments: uncertainty from the fit Jacobian')
    return out, 'fit Jacobian (residual variance)'


def _mode_param_index(model: _Model) -> list[tuple[int, int]]:
    out = []
    pos = 0
    for i in range(model.m):
        out.append((pos, pos + 1))
        pos += 2 + (0 if i == 0 else 1) + (1 if model.delay is not None else 0)
    return out


__all__ = ['ModalOptions', 'Mode', 'estimate_modes']
