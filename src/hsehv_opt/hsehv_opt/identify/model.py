"""The model of the identification: the acceleration PSD of a run for (k, c, rail PSD), its Whittle
residuals, and the output-only modes (half-power peak picking) that start the fit."""

from __future__ import annotations

import numpy as np
from scipy import signal

from hsehv_opt.identify.result import N_REF, RunSpectrum
from hsehv_sim.car import CarParameters
from hsehv_sim.frequencies import (
    coupled_frequencies,
)
from hsehv_sim.response import rail_transfer


class _RunModel:
    """Expected Welch PSD of one run: the model PSD smeared by the window's spectral kernel."""

    OVERSAMPLE = 8
    HALF = 4  # kernel half width in bins

    def __init__(self, run: RunSpectrum, car: CarParameters, point: float, joint_spacing: float):

        self.run = run
        df = run.sample_rate / run.nperseg
        ov = self.OVERSAMPLE
        half = self.HALF * ov
        win = signal.get_window('hann', run.nperseg)
        w2 = np.abs(np.fft.fft(win, ov * run.nperseg)) ** 2
        kern = np.concatenate([w2[-half:], w2[: half + 1]])
        self.kernel = kern / kern.sum()
        self.fine = run.f[0] + df / ov * np.arange(-half, (run.f.size - 1) * ov + half + 1)
        self.fine = np.maximum(self.fine, 1e-3)
        self.v = abs(run.speed)
        self.x = np.log(self.fine / self.v / N_REF)
        self.car = car
        self.point = point
        n = self.fine / self.v
        # one-sided PSD of sections of length L off line by independent offsets, per unit step
        # variance (steps rms^2 = 2 offset variance): L sinc^2(n L)
        self.joint_shape = joint_spacing * np.sinc(n * joint_spacing) ** 2 if joint_spacing > 0 else 0.0 * n

    def h2(self, k: float, c: float, f: np.ndarray | None = None) -> np.ndarray:
        """|H|^2 from the rail to the measured point at frequencies f [Hz] (default: the fine grid)."""
        car = self.car
        h = rail_transfer(
            self.fine if f is None else f,
            k=k,
            c=c,
            m=car.m,
            J=car.J,
            l1=car.l1,
            l2=car.l2,
            speed=self.run.speed,
            point=self.point,
        )
        return np.abs(h) ** 2

    def expected(self, k: float, c: float, coef: np.ndarray, noise: float, joint2: float = 0.0) -> np.ndarray:
        s_n = np.exp(np.polyval(coef[::-1], self.x)) + joint2 * self.joint_shape
        fine = 2.0 * self.h2(k, c) * s_n / self.v
        smeared = np.convolve(fine, self.kernel, mode='valid')[:: self.OVERSAMPLE]
        return smeared[: self.run.f.size] + noise

    def plain(self, k: float, c: float) -> np.ndarray:
        """2 |H|^2 / v at the run's own frequencies (no smearing)."""
        return 2.0 * self.h2(k, c, self.run.f) / self.v


def _whittle_residuals(models: list[_RunModel], k, c, coef, noise, joint2=0.0) -> np.ndarray:
    out = []
    for mod in models:
        e = mod.expected(k, c, coef, noise, joint2)
        r = mod.run.psd / e
        dev = 2.0 * mod.run.segments * np.maximum(r - 1.0 - np.log(r), 0.0)
        out.append(np.sign(r - 1.0) * np.sqrt(dev))
    return np.concatenate(out)


def _initial_coefficients(models: list[_RunModel], k, c, noise, degree: int) -> np.ndarray:
    """log S_n by linear least squares on log((P - noise) / (2 |H|^2 / v)), bins above the noise."""
    xs, ys = [], []
    for mod in models:
        p = mod.run.psd - noise
        ok = p > noise
        if np.count_nonzero(ok) < degree + 2:
            ok = mod.run.psd > 0
            p = mod.run.psd
        xs.append(np.log(mod.run.f[ok] / mod.v / N_REF))
        ys.append(np.log(p[ok] / np.maximum(mod.plain(k, c)[ok], 1e-300)))
    x, y = np.concatenate(xs), np.concatenate(ys)
    a = np.vander(x, degree + 1, increasing=True)
    coef, *_ = np.linalg.lstsq(a, y, rcond=None)
    return coef, float(np.mean((a @ coef - y) ** 2))


def output_only_modes(run: RunSpectrum, noise: float, max_modes: int = 2) -> list[dict[str, float]]:
    """The strongest resonance peaks of a measured PSD with their half-power damping ratios."""

    f, p = run.f, run.psd
    smooth = np.convolve(p, np.ones(3) / 3.0, mode='same')
    peaks, _ = signal.find_peaks(smooth, prominence=0.0)
    if peaks.size == 0:
        return []
    order = np.argsort(smooth[peaks] - np.maximum(noise, 0.0))[::-1]
    out = []
    for i in peaks[order]:
        top = smooth[i]
        if top < 3.0 * noise:
            continue
        half = top / 2.0
        lo = i
        while lo > 0 and smooth[lo] > half:
            lo -= 1
        hi = i
        while hi < f.size - 1 and smooth[hi] > half:
            hi += 1
        f_lo = np.interp(half, [smooth[lo], smooth[lo + 1]], [f[lo], f[lo + 1]]) if lo < i else f[lo]
        f_hi = np.interp(half, [smooth[hi], smooth[hi - 1]], [f[hi], f[hi - 1]]) if hi > i else f[hi]
        df = f[1] - f[0]
        out.append(
            {
                'f_hz': float(f[i]),
                'zeta': float(max(f_hi - f_lo, df) / (2.0 * f[i])),
                'resolution_hz': float(df),
            }
        )
        if len(out) == max_modes:
            break
    return sorted(out, key=lambda m: m['f_hz'])


def stiffness_from_modes(modes: list[dict[str, float]], car: CarParameters) -> dict[str, float]:
    """k and c from modal frequencies and damping ratios through the coupled eigenproblem.

    The coupled eigenfrequencies scale as sqrt(k): f_i = g_i sqrt(k) with g_i those at k = 1 N/m;
    peaks are matched to the mode whose g_i ratio fits, and k is their least-squares value. With
    C = (c/k) K every mode has zeta_i = (c / k) omega_i / 2, so c = 2 k zeta_i / omega_i (mean)."""
    if not modes:
        return {}
    g1, g2 = (float(v) for v in coupled_frequencies(1.0, car.l1, car.l2, m=car.m, J=car.J))
    freqs = [m['f_hz'] for m in modes]
    if len(freqs) >= 2:
        pair = (modes[0], modes[1])
        gs = (g1, g2)
        # the two peaks far from the mode ratio g2/g1: use the stronger one as the first mode
        if not 0.6 < (freqs[1] / freqs[0]) / (g2 / g1) < 1.6:
            pair, gs = (modes[0],), (g1,)
    else:
        pair, gs = (modes[0],), (g1,)
    fs = np.array([m['f_hz'] for m in pair])
    g = np.array(gs)
    k = float((g @ fs / (g @ g)) ** 2)
    ratios = [2.0 * k * m['zeta'] / (2.0 * np.pi * m['f_hz']) for m in pair]
    return {'k_n_m': k, 'c_n_s_m': float(np.mean(ratios)), 'modes_used': len(pair)}
