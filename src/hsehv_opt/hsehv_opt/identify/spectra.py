"""Steps 1-2 of the identification: the recording read whole, each run's constant-speed PSD, the noise."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy import signal

from hsehv_analysis.errors import AnalysisError
from hsehv_analysis.iso.analysis import AnalysisOptions, analyse
from hsehv_analysis.recordings.recording import Recording
from hsehv_analysis.recordings.sources import SourceOptions, open_chunks
from hsehv_opt.identify.result import IdentificationError, IdentifyOptions, RunSpectrum


def load_recording(path: str | Path, topic: str | None = None):
    """Read a whole recording into one hsehv_analysis Recording (bag, EVA-625 export, CSV)."""
    try:
        chunks, rate, _ = open_chunks(path, SourceOptions(topic=topic or None))
        parts = [c for c in chunks if len(c)]
    except AnalysisError as exc:
        raise IdentificationError(str(exc)) from exc
    if not parts:
        raise IdentificationError(f'{path}: no samples')
    cat = lambda name: np.concatenate([getattr(c, name) for c in parts])
    return Recording(
        times=cat('times'),
        x=cat('x'),
        y=cat('y'),
        z=cat('z'),
        source=str(path),
        sample_rate=rate or parts[0].sample_rate,
        origin=parts[0].origin,
    )


def run_spectra(rec, options: IdentifyOptions) -> tuple[list[RunSpectrum], float, str, list[str]]:
    """Constant-speed PSD of every usable run, the noise floor and warnings."""

    try:
        runs = analyse(rec, AnalysisOptions(keep_traces=True))
    except AnalysisError as exc:
        raise IdentificationError(str(exc)) from exc
    fs = float(rec.sample_rate)
    if fs < 4.0 * options.band[1]:
        raise IdentificationError(
            f'sample rate {fs:g} Hz is too low: the fit band up to {options.band[1]:g} Hz needs at least '
            f'{4.0 * options.band[1]:g} Hz (4 times its top)'
        )
    t_rel = rec.times - rec.origin
    warnings: list[str] = []
    spectra: list[RunSpectrum] = []
    busy = np.zeros(t_rel.size, bool)
    for run in runs:
        b = run.boundaries.times
        busy |= (t_rel >= b[0] - 0.5) & (t_rel <= b[3] + 3.0)
        t1, t2 = b[1], b[2]
        if t2 - t1 < options.min_cruise:
            warnings.append(
                f'run {run.index}: constant speed for {t2 - t1:.1f} s only (< {options.min_cruise:g} s): '
                'not used'
            )
            continue
        tr = run.traces
        cruise = (tr.t >= t1) & (tr.t <= t2)
        vel = tr.vel[cruise]
        v = float(np.mean(vel))
        if abs(v) <= 0.0 or np.std(vel) > 0.05 * abs(v):
            warnings.append(f'run {run.index}: speed not constant between boundaries 1 and 2: not used')
            continue
        sel = (t_rel >= t1) & (t_rel <= t2)
        y = rec.y[sel]
        nper = int(min(round(options.segment * fs), y.size // 2))
        if nper < 4.0 * fs:
            warnings.append(f'run {run.index}: Welch segments of {nper / fs:.1f} s, coarse resolution')
        f, p = signal.welch(y, fs=fs, nperseg=nper, detrend='linear')
        band = (f >= options.band[0]) & (f <= options.band[1])
        segs = 2.0 * y.size / nper - 1.0
        m = run.motion
        spectra.append(
            RunSpectrum(
                run_index=run.index,
                speed=v,
                start=t1,
                duration=t2 - t1,
                f=f[band],
                psd=p[band],
                segments=segs,
                nperseg=nper,
                sample_rate=fs,
                max_pkpk=float(run.vibration['y'].pp.max_pkpk),
                motion={
                    'v_max': float(m.v_max),
                    'a_max': float(m.a_max),
                    'jerk_max': float(m.jerk_max),
                    'travel': float(abs(tr.vel).sum() / fs) if tr.vel.size else 0.0,
                    'direction': 1.0 if v > 0 else -1.0,
                },
            )
        )
    if not spectra:
        raise IdentificationError(
            'no run with a constant-speed region long enough to identify the car'
            + (f' ({"; ".join(warnings)})' if warnings else '')
        )
    rest = ~busy
    if np.count_nonzero(rest) >= 1.0 * fs:
        y0 = rec.y[rest]
        f0, p0 = signal.welch(y0 - np.mean(y0), fs=fs, nperseg=int(min(1.0 * fs, y0.size)))
        hi = f0 >= min(options.band[0], 1.0)
        noise = float(np.median(p0[hi]))
        source = f'median PSD of {np.count_nonzero(rest) / fs:.1f} s at rest'
    else:
        f_all = spectra[0].f
        noise = float(np.median(spectra[0].psd[f_all >= 0.8 * options.band[1]]))
        source = f'median PSD of the run above {0.8 * options.band[1]:g} Hz (less than 1 s at rest)'
        warnings.append('less than 1 s at rest: noise floor taken from the top of the band')
    return spectra, noise, source, warnings


# --- model -------------------------------------------------------------------------------------
