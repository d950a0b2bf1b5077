"""PNG figures of a run (matplotlib, Agg backend): front, surrogate vs true model, HV convergence."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def _pyplot():
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    return plt


def _finish(plt, fig, ax, path: Path) -> Path:
    """Legend, grid, layout; save as PNG and close."""
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_front(result, path: Path) -> Path:
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 4.5))
    F = result.front_F
    ax.plot(
        result.reference_front[:, 0],
        result.reference_front[:, 1],
        '-',
        color='0.7',
        lw=3,
        label='dense reference front',
    )
    ax.plot(F[:, 0], F[:, 1], '.', ms=3, label=f'{result.config.algorithm} front ({len(F)})')
    ax.plot(
        result.chosen_F[0],
        result.chosen_F[1],
        'r*',
        ms=14,
        label=f'chosen (lambda = {result.config.weight:g}, mu = {result.chosen_mu:.3f})',
    )
    if np.isfinite(result.chosen_d1_verified):
        ax.plot(result.chosen_d1_verified, result.chosen_F[1], 'kx', ms=10, label='chosen, true d1')
    ax.set_xlabel('d1 peak-to-peak acceleration [m/s$^2$]')
    ax.set_ylabel('d2 = -f1 [Hz]')
    return _finish(plt, fig, ax, path)


def plot_surrogate(result, path: Path) -> Path:
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(5, 5))
    pred_tr = result.surrogate.predict(result.x_train)
    ax.plot(result.y_train, pred_tr, 'o', mfc='none', label=f'training (R$^2$ = {result.r2_train:.4f})')
    if len(result.x_test):
        pred = result.surrogate.predict(result.x_test)
        ax.plot(result.y_test, pred, 's', label=f'test (R$^2$ = {result.r2_test:.4f})')
    lo = min(result.y_train.min(), pred_tr.min())
    hi = max(result.y_train.max(), pred_tr.max())
    ax.plot([lo, hi], [lo, hi], 'k-', lw=0.8)
    ax.set_xlabel('d1 true model [m/s$^2$]')
    ax.set_ylabel(f'd1 surrogate ({result.surrogate.kind}) [m/s$^2$]')
    return _finish(plt, fig, ax, path)


def plot_convergence(result, path: Path) -> Path:
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    h = np.array([[p.generation, p.hypervolume] for p in result.moga.history])
    if len(h):
        ax.plot(h[:, 0], h[:, 1], '-', label=result.config.algorithm)
    ax.axhline(result.reference_hypervolume, color='k', ls='--', lw=0.8, label='reference front')
    ax.set_xlabel('generation')
    ax.set_ylabel('hypervolume [m/s$^2$ Hz]')
    ax.set_title(f'reference point {np.round(result.reference_point, 4).tolist()}', fontsize=9)
    return _finish(plt, fig, ax, path)


def plot_all(result, directory: str | Path) -> list[Path]:
    """Write front.png, surrogate.png and convergence.png into ``directory``."""
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    return [
        plot_front(result, d / 'front.png'),
        plot_surrogate(result, d / 'surrogate.png'),
        plot_convergence(result, d / 'convergence.png'),
    ]
