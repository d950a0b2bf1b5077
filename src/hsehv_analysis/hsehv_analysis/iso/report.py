"""Reports: JSON-ready dicts, a text table, and one instrument-style figure per run (PNG + PDF)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from hsehv_analysis.errors import ConfigError
from hsehv_analysis.iso.analysis import RunResult
from hsehv_core.jsonable import jsonable
from hsehv_core.paths import PathRefused, prepare_output_dir
from hsehv_core.units import MG


def run_to_dict(run: RunResult) -> dict[str, Any]:
    """Return a JSON-ready dict of one run (SI units, plus mg for vibration).

    Every time is in seconds from the source's first sample (the key names say so);
    ``first_sample_stamp_s`` gives that sample's time in the source clock. Absent axes and
    phases are null.
    """
    vib: dict[str, Any] = {}
    for axis, res in run.vibration.items():
        pp = res.pp
        vib[axis] = {
            'present': res.present,
            'weighting': res.weighting,
            'max_pkpk_m_s2': jsonable(pp.max_pkpk),
            'a95_m_s2': jsonable(pp.a95),
            'max_pkpk_mg': jsonable(pp.max_pkpk / MG),
            'a95_mg': jsonable(pp.a95 / MG),
            'n': pp.n,
            'max_pkpk_time_from_first_sample_s': jsonable(res.max_time_from_first_sample),
        }
    m = run.motion
    b = run.boundaries
    sens = None
    if run.sensitivity is not None:
        sv = run.sensitivity
        sens = {
            'rules': list(sv.rules),
            'limit': sv.limit,
            'axes': {
                a: {
                    key: {
                        'low_m_s2': jsonable(lo),
                        'high_m_s2': jsonable(hi),
                        'spread': jsonable(sv.spread[a][key]),
                    }
                    for key, (lo, hi) in r.items()
                }
                for a, r in sv.ranges.items()
            },
        }
    return {
        'index': run.index,
        'source': run.source,
        'topic': run.topic or None,
        'frame': run.frame or None,
        'first_sample_stamp_s': jsonable(run.origin),
        'sample_rate_hz': run.sample_rate,
        'complete': run.complete,
        'samples_expected': run.samples_expected,
        'samples_missing': run.samples_missing,
        'samples_dropped': run.samples_dropped,
        'weighting_method': run.weighting_method,
        'motion_filter': run.motion_filter,
        'boundaries': {
            'mode': b.mode,
            'times_from_first_sample_s': [float(t) for t in b.times],
            # Deprecated alias of times_from_first_sample_s (hsehv.ride/1); removed in the next release.
            'times_s': [float(t) for t in b.times],
        },
        'vibration': vib,
        'boundary_sensitivity': sens,
        'motion': {
            'direction': 'up' if m.direction > 0 else 'down',
            'v_max_m_s': jsonable(m.v_max),
            'v95_m_s': jsonable(m.v95),
            'a_max_m_s2': jsonable(m.a_max),
            'a95_m_s2': jsonable(m.a95),
            'd_max_m_s2': jsonable(m.d_max),
            'd95_m_s2': jsonable(m.d95),
            'jerk_max_m_s3': jsonable(m.jerk_max),
            'distance_m': jsonable(m.distance),
            'duration_s': jsonable(m.duration),
            'absent_phases': list(m.absent),
        },
        'sound': {
            'lpa_max_dba': jsonable(run.sound.lpa_max) if run.sound else None,
            'lpa_eq_dba': jsonable(run.sound.lpa_eq) if run.sound else None,
        },
        'limits': {
            'preset': run.limit_preset or None,
            'verdicts': [
                {'metric': v.metric, 'value': jsonable(v.value), 'limit': v.limit, 'pass': v.passed}
                for v in run.verdicts
            ],
        },
        'warnings': list(run.warnings),
    }


def _fmt(value: float | None, spec: str = '.2f') -> str:
    return '-' if value is None or not math.isfinite(value) else format(value, spec)


def metric_rows(run: RunResult) -> list[tuple[str, str]]:
    """Return (label, value) rows of the metrics table."""
    rows = []
    for axis, res in run.vibration.items():
        pp = res.pp
        if not res.present:
            rows.append((f'{axis.upper()} ({res.weighting}) max pk-pk / A95 [mg]', 'absent'))
            continue
        rows.append(
            (
                f'{axis.upper()} ({res.weighting}) max pk-pk / A95 [mg]',
                f'{_fmt(pp.max_pkpk / MG)} / {_fmt(pp.a95 / MG)}  (N={pp.n})',
            )
        )
    m = run.motion
    rows += [
        ('V max / V95 [m/s]', f'{_fmt(m.v_max, ".3f")} / {_fmt(m.v95, ".3f")}'),
        ('A max / A95 [m/s^2]', f'{_fmt(m.a_max, ".3f")} / {_fmt(m.a95, ".3f")}'),
        ('D max / D95 [m/s^2]', f'{_fmt(m.d_max, ".3f")} / {_fmt(m.d95, ".3f")}'),
        ('Jerk max [m/s^3]', _fmt(m.jerk_max, '.3f')),
        ('Distance [m] / duration [s]', f'{_fmt(m.distance)} / {_fmt(m.duration)}'),
    ]
    if run.sound:
        rows.append(
            ('LpA max / LpAeq [dB(A)]', f'{_fmt(run.sound.lpa_max, ".1f")} / {_fmt(run.sound.lpa_eq, ".1f")}')
        )
    b = run.boundaries
    rows.append((f'Boundaries ({b.mode}) [s from first sample]', ' '.join(_fmt(t, '.3f') for t in b.times)))
    sv = run.sensitivity
    if sv is not None and sv.spread:
        worst = max(
            ((v, a, k) for a, d in sv.spread.items() for k, v in d.items() if math.isfinite(v)), default=None
        )
        if worst is not None:
            v, a, k = worst
            lo, hi = sv.ranges[a][k]
            label = 'max pk-pk' if k == 'max_pkpk' else 'A95'
            rows.append(
                (
                    'Boundary sensitivity (largest)',
                    f'{a.upper()} {label} {_fmt(lo / MG)}-{_fmt(hi / MG)} mg ({100 * v:.1f} %) '
                    f'over {len(sv.rules)} rules',
                )
            )
    if not run.complete:
        lost = ''
        if run.samples_missing:
            lost = f'; {run.samples_missing} of {run.samples_expected} samples missing'
        rows.append(('Complete', f'no (see the warnings{lost})'))
    for v in run.verdicts:
        rows.append((f'{run.limit_preset}: {v.metric}', v.describe()))
    return rows


def text_table(runs: list[RunResult]) -> str:
    """Return a readable table of all runs."""
    out = []
    for run in runs:
        out.append(
            f'== {run.source}  topic {run.topic or "-"}  frame {run.frame or "-"}  run {run.index}  '
            f'({run.sample_rate:g} Hz)'
        )
        rows = metric_rows(run)
        width = max(len(r[0]) for r in rows)
        out += [f'  {label:<{width}}  {value}' for label, value in rows]
        out += [f'  warning: {w}' for w in run.warnings]
    return '\n'.join(out)


def check_output_dir(directory: Path | str) -> Path:
    """Create directory if needed and check that files can be written into it; raise ConfigError if not."""
    try:
        return prepare_output_dir(directory, '--plot')
    except PathRefused as err:
        raise ConfigError(str(err)) from None


def plot_run(run: RunResult, directory: Path | str, stem: str = 'run') -> list[Path]:
    """Write the report figure of one run as PNG and PDF; return the paths (needs traces)."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    tr = run.traces
    if tr is None:
        msg = 'run has no traces; analyse with keep_traces=True'
        raise ValueError(msg)
    directory = check_output_dir(directory)
    rows = metric_rows(run)
    fig = plt.figure(figsize=(8.27, 11.69))
    # the table's panel grows with its rows (verdicts, sound, sensitivity) and the table fills it
    grid = fig.add_gridspec(7, 1, height_ratios=[1, 1, 1, 1, 1, 1, max(1.6, 0.19 * len(rows))], hspace=0.45)
    b = run.boundaries
    axes = [fig.add_subplot(grid[0, 0])]
    axes += [fig.add_subplot(grid[i, 0], sharex=axes[0]) for i in range(1, 6)]
    for ax, axis in zip(axes[:3], ('x', 'y', 'z')):
        w = tr.weighted[axis] / MG
        ax.plot(tr.t, w, lw=0.5, color='tab:blue')
        pp = run.vibration[axis].pp
        weighting = run.vibration[axis].weighting
        title = (
            f'{axis.upper()} {weighting}-weighted [mg]: max pk-pk {_fmt(pp.max_pkpk / MG)}, '
            f'A95 {_fmt(pp.a95 / MG)}'
        )
        if math.isfinite(run.vibration[axis].max_time_from_first_sample):
            tm = run.vibration[axis].max_time_from_first_sample
            ax.axvline(tm, color='tab:red', lw=0.8)
            ax.annotate('max pk-pk', (tm, 0), color='tab:red', fontsize=7)
        ax.set_title(title, fontsize=8)
    axes[3].plot(tr.t, tr.vel, color='tab:green', lw=0.8)
    axes[3].set_title(f'velocity [m/s]: max {_fmt(run.motion.v_max, ".3f")}', fontsize=8)
    axes[4].plot(tr.t, tr.accel, color='tab:purple', lw=0.8)
    axes[4].set_title(
        f'acceleration, 10 Hz [m/s^2]: max {_fmt(run.motion.a_max, ".3f")}, '
        f'dec {_fmt(run.motion.d_max, ".3f")}',
        fontsize=8,
    )
    axes[5].plot(tr.t, tr.jerk, color='tab:brown', lw=0.8)
    axes[5].set_title(f'jerk, 0.5 s LSQ [m/s^3]: max {_fmt(run.motion.jerk_max, ".3f")}', fontsize=8)
    axes[5].set_xlabel('time from the first sample of the source [s]', fontsize=8)
    axes[0].set_xlim(float(tr.t[0]), float(tr.t[-1]))
    for ax in axes:
        for i, t in enumerate(b.times):
            ax.axvline(t, color='0.4', ls='--', lw=0.6)
            if ax is axes[0]:
                ax.annotate(str(i), (t, 1.02), xycoords=('data', 'axes fraction'), fontsize=7)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    tab = fig.add_subplot(grid[6, 0])
    tab.axis('off')
    table = tab.table(
        cellText=[[a, v] for a, v in rows], colWidths=[0.55, 0.45], bbox=[0, 0, 1, 1], cellLoc='left'
    )
    table.auto_set_font_size(False)
    table.set_fontsize(7)
    fig.suptitle(
        f'Ride quality (ISO 18738-1 method, hsehv): {Path(run.source).name} run {run.index}', fontsize=10
    )
    paths = [directory / f'{stem}_{run.index:03d}.png', directory / f'{stem}_{run.index:03d}.pdf']
    for p in paths:
        fig.savefig(p, dpi=110)
    plt.close(fig)
    return paths
