"""Figures of the diagnosis: one per run (spectra, events against height) and one per lift (vibration
against hoistway height, up and down runs overlaid). PNG and PDF, matplotlib's Agg backend."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from hsehv_analysis.diagnosis.lift import LiftDiagnostics
from hsehv_analysis.diagnosis.options import AXES
from hsehv_analysis.diagnosis.run import RunDiagnostics
from hsehv_core.units import MG

AXIS_LABEL = {'x': 'X (front-back)', 'y': 'Y (side-side)', 'z': 'Z (vertical)'}
AXIS_WEIGHTING_NAME = {'x': 'Wd', 'y': 'Wd', 'z': 'Wk'}


def _plt():
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    return plt


def _save(fig, directory: Path | str, name: str) -> list[Path]:
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    paths = [directory / f'{name}.png', directory / f'{name}.pdf']
    for p in paths:
        fig.savefig(p, dpi=110)
    _plt().close(fig)
    return paths


def plot_run_diagnostics(diag: RunDiagnostics, directory: Path | str, stem: str = 'run') -> list[Path]:
    """Write the diagnosis figure of one run: PSD per axis with its peaks and modes, and the weighted
    vibration against the car's position with the events and jolts. Returns the paths."""
    plt = _plt()
    fig = plt.figure(figsize=(8.27, 11.69))
    grid = fig.add_gridspec(2, 1, height_ratios=[1.0, 1.5], hspace=0.3)
    top = grid[0].subgridspec(1, 3, wspace=0.35)
    for col, axis in enumerate(AXES):
        ax = fig.add_subplot(top[0, col])
        s = diag.spectrum.get(axis)
        if s is None or not s.f.size:
            ax.text(
                0.5,
                0.5,
                'no spectrum\n(see warnings)',
                ha='center',
                va='center',
                transform=ax.transAxes,
                fontsize=8,
            )
        else:
            keep = s.f > 0
            ax.loglog(s.f[keep], s.psd[keep] / MG**2, lw=0.7, color='tab:blue')
            lines = []
            for rank, p in enumerate(s.peaks, start=1):
                k = int(np.argmin(np.abs(s.f - p.f_hz)))
                ax.plot(s.f[k], s.psd[k] / MG**2, 'v', color='tab:red', ms=4)
                ax.annotate(
                    str(rank),
                    (s.f[k], s.psd[k] / MG**2),
                    fontsize=6,
                    color='tab:red',
                    xytext=(0, 4),
                    textcoords='offset points',
                    ha='center',
                )
                lines.append(f'{rank}: {p.f_hz:.2f} Hz, {p.amplitude / MG:.2f} mg')
            for m in diag.modes:
                if m.axis == axis:
                    ax.axvline(m.f_hz, color='tab:green', lw=0.8, ls='--')
                    lines.append(f'mode {m.f_hz:.2f} Hz, zeta {m.zeta:.3f}')
            ax.text(
                0.03,
                0.03,
                '\n'.join(lines),
                transform=ax.transAxes,
                fontsize=6,
                va='bottom',
                ha='left',
                bbox={'boxstyle': 'round', 'fc': 'white', 'alpha': 0.8, 'lw': 0.3},
            )
        ax.set_title(f'{AXIS_LABEL[axis]}', fontsize=8)
        ax.set_xlabel('frequency [Hz]', fontsize=7)
        if col == 0:
            ax.set_ylabel('PSD, unweighted [mg$^2$/Hz]', fontsize=7)
        ax.tick_params(which='both', labelsize=6)
        ax.grid(alpha=0.3, which='both', lw=0.3)
    low = grid[1].subgridspec(3, 1, hspace=0.5)
    h = diag.height if diag.height is not None else np.zeros(0)
    for row, axis in enumerate(AXES):
        ax = fig.add_subplot(low[row, 0])
        w = diag.weighted.get(axis)
        if w is not None and h.size:
            ax.plot(h, w / MG, lw=0.4, color='tab:blue')
        thr = diag.event_thresholds.get(axis)
        for e in diag.events:
            if e.axis == axis:
                ax.axvline(e.height_m, color='tab:red', lw=0.6, alpha=0.6)
        for j in diag.jolts:
            if j.axis == axis:
                ax.plot(j.height_m, 0.0, '^', color='tab:orange', ms=4)
        title = f'{AXIS_LABEL[axis]}, {AXIS_WEIGHTING_NAME[axis]}-weighted [mg]'
        if thr is not None:
            # what an event needs: the threshold and the signal-to-noise ratio (the larger one rules)
            need = thr
            floor, snr = diag.noise_floors.get(axis), diag.event_min_snr.get(axis)
            if floor is not None and snr is not None and math.isfinite(floor * snr):
                need = max(thr, floor * snr)
            title += f'; events (red): pk-pk >= {need / MG:.1f} mg; jolts: triangles'
        ax.set_title(title, fontsize=8)
        ax.set_ylabel('[mg]', fontsize=7)
        ax.tick_params(which='both', labelsize=6)
        ax.grid(alpha=0.3, lw=0.3)
        if row == 2:
            ax.set_xlabel('car position from the start floor [m] (+ up)', fontsize=7)
    modes = ', '.join(f'{m.axis} {m.f_hz:.2f} Hz (zeta {m.zeta:.3f})' for m in diag.modes) or 'none'
    fig.suptitle(
        f'Diagnosis: {Path(diag.source).name} run {diag.index} '
        f'({"up" if diag.direction > 0 else "down"}, {abs(diag.travel_m):.1f} m)\nmodes: {modes}',
        fontsize=9,
    )
    return _save(fig, directory, f'{stem}_{diag.index:03d}_diagnosis')


def plot_lift(
    runs: list[RunDiagnostics], lift: LiftDiagnostics, directory: Path | str, stem: str = 'lift'
) -> list[Path]:
    """Write the figure of weighted vibration against hoistway height, up runs and down runs overlaid,
    with the rail events. Returns the paths."""
    plt = _plt()
    fig, axes = plt.subplots(3, 1, figsize=(11.69, 8.27), sharex=True)
    for ax, axis in zip(axes, AXES):
        for r in runs:
            if r.height is None or axis not in r.weighted:
                continue
            colour = 'tab:blue' if r.direction > 0 else 'tab:red'
            label = f'run {r.index} {"up" if r.direction > 0 else "down"} ({Path(r.source).name})'
            ax.plot(
                r.start_height_m + r.height,
                r.weighted[axis] / MG,
                lw=0.4,
                color=colour,
                alpha=0.7,
                label=label,
            )
        for e in lift.rail_events:
            if e.axis == axis:
                half = max(e.spread_m, 0.25)
                ax.axvspan(
                    e.height_m - half,
                    e.height_m + half,
                    color='tab:green' if e.kind == 'jolt' else 'tab:olive',
                    alpha=0.35,
                    lw=0,
                )
        for j in lift.joints:
            if j.axis == axis:
                ax.axvline(j.height_m, color='k', lw=0.8, ls=':')
        ax.set_ylabel(f'{AXIS_WEIGHTING_NAME[axis]} [mg]', fontsize=8)
        ax.set_title(f'{AXIS_LABEL[axis]}', fontsize=8, loc='left')
        ax.tick_params(which='both', labelsize=7)
        ax.grid(alpha=0.3, lw=0.3)
    axes[0].legend(fontsize=6, loc='upper right', ncol=2)
    axes[-1].set_xlabel(
        'hoistway height [m] (rail events: green = jolts, olive = pk-pk events; dotted: joints)', fontsize=8
    )
    fig.suptitle(f'Vibration against hoistway height, up (blue) and down (red); {lift.alignment}', fontsize=9)
    fig.tight_layout()
    return _save(fig, directory, f'{stem}_height')


__all__ = ['plot_lift', 'plot_run_diagnostics']
