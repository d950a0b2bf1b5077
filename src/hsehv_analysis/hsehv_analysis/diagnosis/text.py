"""The readable text summary of a diagnosis (:func:`diagnosis_text`)."""

from __future__ import annotations

import math

from hsehv_analysis.diagnosis.lift import LiftDiagnostics
from hsehv_analysis.diagnosis.run import RunDiagnostics
from hsehv_core.units import MG


def diagnosis_text(runs: list[RunDiagnostics], lift: LiftDiagnostics) -> str:
    """Return a readable summary of the diagnosis of runs and of the lift."""
    out = []
    for d in runs:
        out.append(
            f'== diagnosis: {d.source}  run {d.index}  ({"up" if d.direction > 0 else "down"}, '
            f'{abs(d.travel_m):.2f} m at {d.speed_m_s:.2f} m/s, from {d.start_height_m:.2f} m in the '
            "hoistway; heights below from the run's start)"
        )
        for axis, sp in d.spectrum.items():
            peaks = ', '.join(f'{p.f_hz:.2f} Hz {p.amplitude / MG:.2f} mg' for p in sp.peaks) or 'none'
            out.append(f'  {axis} spectral peaks: {peaks}')
        for m in d.modes:
            out.append(
                f'  {m.axis} mode: {m.f_hz:.3f} +- {m.f_std_hz:.3f} Hz, zeta {m.zeta:.3f} +- {m.zeta_std:.3f}'
            )
        thr = ', '.join(
            f'{a} {v / MG:.2f} mg and snr {d.event_min_snr.get(a, math.nan):.1f} over a noise floor of '
            f'{d.noise_floors.get(a, math.nan) / MG:.3f} mg'
            for a, v in d.event_thresholds.items()
        )
        out.append(f'  events ({len(d.events)}; thresholds {thr}):')
        for e in sorted(d.events, key=lambda e: -e.pkpk)[:10]:
            out.append(
                f'    {e.axis} t {e.t_s:8.3f} s  height {e.height_m:8.2f} m  pk-pk {e.pkpk / MG:7.2f} mg '
                f'(snr {e.snr:.1f})  {e.cause}'
            )
        if len(d.events) > 10:
            out.append(f'    ... {len(d.events) - 10} more (largest shown; all in --json)')
        out.append(f'  jolts ({len(d.jolts)}):')
        for j in d.jolts:
            out.append(
                f'    {j.axis} t {j.t_s:8.3f} s  height {j.height_m:8.2f} m  {j.amplitude / MG:7.2f} mg '
                f'({j.snr:.1f} sigma)  {j.cause}'
            )
        out += [f'  warning: {w}' for w in d.warnings]
    if len(runs) > 1:
        out.append(f'== diagnosis across {len(runs)} runs ({lift.alignment})')
        for e in lift.rail_events:
            out.append(
                f'  rail {e.kind:5s} {e.axis} at {e.height_m:8.2f} m (+- {e.spread_m:.2f} m, {e.n_up} up, '
                f'{e.n_down} down, {e.n_runs} of {e.n_runs_passing} runs, peak {e.peak / MG:.2f} mg, '
                f'snr {e.snr:.1f})'
            )
        for j in lift.joints:
            out.append(
                f'  joint on the rail at {j.height_m:8.2f} m ({j.axis}; shoes crossed it with the car at '
                f'{j.upper_shoe_at_m:.2f} and {j.lower_shoe_at_m:.2f} m)'
            )
        for m in lift.modes:
            out.append(
                f'  {m.axis} mode (all runs): {m.f_hz:.3f} +- {m.f_std_hz:.3f} Hz, zeta {m.zeta:.3f} '
                f'+- {m.zeta_std:.3f}'
            )
        out += [f'  warning: {w}' for w in lift.warnings]
    return '\n'.join(out)
