"""Fleet report: the distribution of each metric over the fleet, the worst lifts, metrics against date.

Input: the rows of a fleet table (:func:`hsehv_analysis.fleet.read_table`). Output, in one folder:
``metrics.png|pdf`` (a histogram per metric, complete and incomplete runs stacked), ``worst_lifts.png|pdf``
(the lifts with the highest worst run), ``trend.png|pdf`` (the metric against date for the worst lifts
with dates), ``lifts.csv`` (one line per lift) and ``report.md`` (counts, the worst lifts, the failed files).
Vibration is shown in mg (1 mg = 9.80665e-3 m/s^2), everything else in SI units.
"""

from __future__ import annotations

import csv
import datetime as dt
import math
import statistics
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from hsehv_core.units import MG

#: Metric column -> (label, scale to the unit shown, unit shown).
LABELS = {
    'x_max_pkpk_m_s2': ('X max pk-pk (Wd)', 1 / MG, 'mg'),
    'y_max_pkpk_m_s2': ('Y max pk-pk (Wd)', 1 / MG, 'mg'),
    'z_max_pkpk_m_s2': ('Z max pk-pk (Wk)', 1 / MG, 'mg'),
    'x_a95_m_s2': ('X A95 (Wd)', 1 / MG, 'mg'),
    'y_a95_m_s2': ('Y A95 (Wd)', 1 / MG, 'mg'),
    'z_a95_m_s2': ('Z A95 (Wk)', 1 / MG, 'mg'),
    'v_max_m_s': ('V max', 1.0, 'm/s'),
    'a_max_m_s2': ('A max', 1.0, 'm/s^2'),
    'd_max_m_s2': ('D max', 1.0, 'm/s^2'),
    'jerk_max_m_s3': ('Jerk max', 1.0, 'm/s^3'),
    'distance_m': ('Distance', 1.0, 'm'),
    'duration_s': ('Duration', 1.0, 's'),
    'lpa_max_dba': ('LpA max', 1.0, 'dB(A)'),
}
TOP = 20
TREND_LIFTS = 10


def _label(metric: str) -> str:
    name, _, unit = LABELS.get(metric, (metric, 1.0, ''))
    return f'{name} [{unit}]' if unit else name


def _value(row: dict[str, Any], metric: str) -> float | None:
    v = row.get(metric)
    if v is None or not math.isfinite(float(v)):
        return None
    return float(v) * LABELS.get(metric, ('', 1.0, ''))[1]


def _when(row: dict[str, Any]) -> dt.datetime | None:
    return row.get('run_start_utc') or row.get('recording_start_utc')


def lift_summary(rows: Sequence[dict[str, Any]], metric: str = 'y_max_pkpk_m_s2') -> list[dict[str, Any]]:
    """One entry per lift, worst first: runs, complete runs, worst/median of ``metric`` over its
    complete runs (in the unit shown), the file and date of the worst run, failed files."""
    by_lift: dict[str, list[dict[str, Any]]] = defaultdict(list)
    failed: dict[str, int] = defaultdict(int)
    for r in rows:
        lift = r.get('lift_id') or '(unknown)'
        if r.get('status') == 'ok':
            by_lift[lift].append(r)
        elif r.get('status') == 'failed':
            failed[lift] += 1
    out = []
    for lift in set(by_lift) | set(failed):
        runs = by_lift.get(lift, [])
        good = [(v, r) for r in runs if r.get('complete') and (v := _value(r, metric)) is not None]
        worst = max(good, key=lambda p: p[0]) if good else (None, {})
        out.append(
            {
                'lift_id': lift,
                'runs': len(runs),
                'complete_runs': len(good),
                'failed_files': failed.get(lift, 0),
                'worst': worst[0],
                'median': statistics.median(v for v, _ in good) if good else None,
                'worst_file': worst[1].get('file'),
                'worst_date': _when(worst[1]),
            }
        )
    out.sort(key=lambda e: (e['worst'] is None, -(e['worst'] or 0.0), e['lift_id']))
    return out


def _save(fig: Any, directory: Path, stem: str) -> list[Path]:
    import matplotlib.pyplot as plt

    paths = [directory / f'{stem}.png', directory / f'{stem}.pdf']
    for p in paths:
        fig.savefig(p, dpi=120)
    plt.close(fig)
    return paths


def plot_distributions(rows: Sequence[dict[str, Any]], directory: Path) -> list[Path]:
    """A histogram per metric over all runs (complete and incomplete stacked)."""
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    ok = [r for r in rows if r.get('status') == 'ok']
    metrics = [m for m in LABELS if any(_value(r, m) is not None for r in ok)]
    if not metrics:
        return []
    ncol = 3
    nrow = math.ceil(len(metrics) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(11.0, 2.6 * nrow + 0.8), squeeze=False)
    for ax, m in zip(axes.flat, metrics):
        comp = [v for r in ok if r.get('complete') and (v := _value(r, m)) is not None]
        inc = [v for r in ok if not r.get('complete') and (v := _value(r, m)) is not None]
        ax.hist(
            [comp, inc],
            bins=30,
            stacked=True,
            color=['tab:blue', 'tab:orange'],
            label=[f'complete ({len(comp)})', f'incomplete ({len(inc)})'],
        )
        ax.set_xlabel(_label(m), fontsize=9)
        ax.set_ylabel('runs', fontsize=9)
        if comp:
            med = statistics.median(comp)
            ax.axvline(med, color='k', lw=0.8, ls='--')
            ax.set_title(f'median {med:.3g}, max {max(comp):.3g}', fontsize=8)
        ax.xaxis.set_major_locator(MaxNLocator(nbins=5))
        ax.tick_params(labelsize=8)
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(metrics) :]:
        ax.axis('off')
    axes.flat[0].legend(fontsize=7)
    fig.suptitle(f'Fleet: distribution of each metric over {len(ok)} runs', fontsize=11)
    fig.tight_layout()
    return _save(fig, directory, 'metrics')


def plot_worst_lifts(lifts: Sequence[dict[str, Any]], metric: str, directory: Path) -> list[Path]:
    """Horizontal bars: the worst run of the TOP lifts (median as a dot)."""
    import matplotlib.pyplot as plt

    top = [e for e in lifts if e['worst'] is not None][:TOP]
    if not top:
        return []
    fig, ax = plt.subplots(figsize=(9.0, max(3.5, 1.2 + 0.32 * len(top))))
    y = range(len(top))[::-1]
    ax.barh(list(y), [e['worst'] for e in top], color='tab:red', alpha=0.75, label='worst complete run')
    ax.plot([e['median'] for e in top], list(y), 'o', color='k', ms=4, label='median')
    ax.set_yticks(list(y), [f'{e["lift_id"]} ({e["complete_runs"]} runs)' for e in top], fontsize=8)
    ax.set_xlabel(_label(metric), fontsize=9)
    ax.grid(axis='x', alpha=0.3)
    ax.legend(fontsize=8, loc='lower right')
    ax.set_title(f'The {len(top)} worst lifts of {len(lifts)} by {_label(metric)}', fontsize=10)
    fig.tight_layout()
    return _save(fig, directory, 'worst_lifts')


def plot_trend(
    rows: Sequence[dict[str, Any]], lifts: Sequence[dict[str, Any]], metric: str, directory: Path
) -> list[Path]:
    """``metric`` against date, one line per lift, for the worst lifts that have dates."""
    import matplotlib.dates as mdates
    import matplotlib.pyplot as plt

    series: dict[str, list[tuple[dt.datetime, float]]] = defaultdict(list)
    for r in rows:
        if r.get('status') != 'ok' or not r.get('complete'):
            continue
        if (w := _when(r)) and (v := _value(r, metric)) is not None:
            series[r.get('lift_id') or '(unknown)'].append((w, v))
    dated = [e['lift_id'] for e in lifts if e['lift_id'] in series]
    if not dated:
        return []
    shown = dated[:TREND_LIFTS]
    fig, ax = plt.subplots(figsize=(10.0, 5.0))
    for lift in shown:
        pts = sorted(series[lift])
        ax.plot([p[0] for p in pts], [p[1] for p in pts], 'o-', ms=3.5, lw=1.0, label=lift)
    loc = mdates.AutoDateLocator()
    ax.xaxis.set_major_locator(loc)
    ax.xaxis.set_major_formatter(mdates.ConciseDateFormatter(loc))
    ax.set_ylabel(_label(metric), fontsize=9)
    ax.set_xlabel('date of the run (UTC)', fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2, title='lift', title_fontsize=8)
    more = f' (the {len(shown)} worst of {len(dated)} lifts with dates)' if len(dated) > len(shown) else ''
    ax.set_title(f'{_label(metric)} against date per lift{more}', fontsize=10)
    fig.tight_layout()
    return _save(fig, directory, 'trend')


def write_report(
    rows: Sequence[dict[str, Any]], directory: Path | str, *, metric: str = 'y_max_pkpk_m_s2'
) -> list[Path]:
    """Write the figures, ``lifts.csv`` and ``report.md`` into ``directory``; return the paths."""
    import matplotlib

    matplotlib.use('Agg')
    if metric not in LABELS:
        msg = f'unknown report metric {metric!r}; one of {", ".join(LABELS)}'
        raise ValueError(msg)
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    lifts = lift_summary(rows, metric)
    paths = plot_distributions(rows, directory)
    worst = plot_worst_lifts(lifts, metric, directory)
    trend = plot_trend(rows, lifts, metric, directory)
    paths += worst + trend
    unit = LABELS[metric][2]
    with (directory / 'lifts.csv').open('w', newline='', encoding='utf-8') as f:
        w = csv.writer(f)
        w.writerow(
            [
                'lift_id',
                'runs',
                'complete_runs',
                'failed_files',
                f'worst_{unit}',
                f'median_{unit}',
                'worst_file',
                'worst_date_utc',
            ]
        )
        for e in lifts:
            w.writerow(
                [
                    e['lift_id'],
                    e['runs'],
                    e['complete_runs'],
                    e['failed_files'],
                    '' if e['worst'] is None else f'{e["worst"]:.6g}',
                    '' if e['median'] is None else f'{e["median"]:.6g}',
                    e['worst_file'] or '',
                    e['worst_date'].isoformat() if e['worst_date'] else '',
                ]
            )
    paths.append(directory / 'lifts.csv')
    ok = [r for r in rows if r.get('status') == 'ok']
    failed = [r for r in rows if r.get('status') == 'failed']
    files = {r['file'] for r in rows}
    lines = [
        '# Fleet report',
        '',
        (
            f'{len(files)} files, {len(ok)} runs ({sum(1 for r in ok if not r.get("complete"))} incomplete), '
            f'{len(failed)} failed files, {len(lifts)} lifts. '
            f'Ranked by {_label(metric)} over complete runs.'
        ),
        '',
        '![metrics](metrics.png)',
        '',
    ]
    if worst:
        lines += ['![worst lifts](worst_lifts.png)', '']
    if trend:
        lines += ['![trend](trend.png)', '']
    else:
        lines += ['No run has a known date (absolute stamps, file metadata or a date in the path).', '']
    lines += [
        f'| lift | runs | complete | worst [{unit}] | median [{unit}] | date of the worst (UTC) |',
        '|---|---|---|---|---|---|',
    ]
    for e in lifts[:TOP]:
        worst_v = '-' if e['worst'] is None else f'{e["worst"]:.3g}'
        med = '-' if e['median'] is None else f'{e["median"]:.3g}'
        when = e['worst_date'].strftime('%Y-%m-%d %H:%M') if e['worst_date'] else '-'
        lines.append(f'| {e["lift_id"]} | {e["runs"]} | {e["complete_runs"]} | {worst_v} | {med} | {when} |')
    if failed:
        lines += ['', f'## Failed files ({len(failed)})', '']
        lines += [f'- `{r["file"]}`: {r.get("error") or "?"}' for r in failed[:100]]
        if len(failed) > 100:
            lines.append(f'- ... and {len(failed) - 100} more (status = failed in the table)')
    (directory / 'report.md').write_text('\n'.join(lines) + '\n', encoding='utf-8')
    paths.append(directory / 'report.md')
    return paths


__all__ = ['LABELS', 'lift_summary', 'plot_distributions', 'plot_trend', 'plot_worst_lifts', 'write_report']
