"""JSON-ready dicts of a run's and a lift's diagnosis (SI units, vibration also in mg)."""

from __future__ import annotations

from typing import Any

from hsehv_analysis.diagnosis.lift import LiftDiagnostics
from hsehv_analysis.diagnosis.run import RunDiagnostics
from hsehv_core import schema
from hsehv_core.jsonable import finite_or_none
from hsehv_core.units import MG


def _num(value: float | None, scale: float = 1.0, digits: int = 6) -> float | None:
    return finite_or_none(value, scale, digits)


def run_diagnostics_to_dict(d: RunDiagnostics) -> dict[str, Any]:
    """Return a JSON-ready dict of one run's diagnosis (SI units, vibration also in mg)."""
    spectrum: dict[str, Any] = {
        'window_s': list(d.spectrum_window_s) if d.spectrum_window_s else None,
        'resolution_hz': _num(d.spectrum_resolution_hz),
        'method': 'Welch, Hann, 50 % overlap, unweighted acceleration between boundaries 1 and 2; '
        'amplitude of the sine carrying the peak bin +- 2 bins',
    }
    for axis, s in d.spectrum.items():
        spectrum[axis] = {
            'band_hz': [_num(s.band[0]), _num(s.band[1])],
            'peaks': [
                {
                    'f_hz': _num(p.f_hz, digits=4),
                    'amplitude_mg': _num(p.amplitude, MG, 3),
                    'amplitude_m_s2': _num(p.amplitude),
                }
                for p in s.peaks
            ],
        }
    return {
        'direction': 'up' if d.direction > 0 else 'down',
        'travel_m': _num(d.travel_m, digits=3),
        'speed_m_s': _num(d.speed_m_s, digits=4),
        'start_height_m': _num(d.start_height_m, digits=3),
        'velocity_drift_m_s': _num(d.velocity_drift_m_s, digits=4),
        'heights_reliable': d.heights_reliable,
        'spectrum': spectrum,
        'event_thresholds_mg': {a: _num(v, MG, 3) for a, v in d.event_thresholds.items()},
        'noise_floor_mg': {a: _num(v, MG, 4) for a, v in d.noise_floors.items()},
        'event_min_snr': {a: _num(v, digits=2) for a, v in d.event_min_snr.items()},
        'events': [
            {
                'axis': e.axis,
                't_s': _num(e.t_s, digits=4),
                'height_m': _num(e.height_m, digits=3),
                'pkpk_mg': _num(e.pkpk, MG, 3),
                'snr': _num(e.snr, digits=2),
                'cause': e.cause,
            }
            for e in d.events
        ],
        'jolts': [
            {
                'axis': j.axis,
                't_s': _num(j.t_s, digits=4),
                'height_m': _num(j.height_m, digits=3),
                'amplitude_mg': _num(j.amplitude, MG, 3),
                'snr': _num(j.snr, digits=2),
                'cause': j.cause,
            }
            for j in d.jolts
        ],
        'modes': [m.to_dict() for m in d.modes],
        'warnings': list(d.warnings),
    }


def lift_diagnostics_to_dict(lift: LiftDiagnostics) -> dict[str, Any]:
    """Return a JSON-ready dict of the diagnosis across runs."""
    return {
        'schema': schema.DIAGNOSIS,
        'alignment': lift.alignment,
        'start_heights_m': [_num(h, digits=3) for h in lift.start_heights],
        'rail_events': [
            {
                'kind': e.kind,
                'axis': e.axis,
                'height_m': _num(e.height_m, digits=3),
                'spread_m': _num(e.spread_m, digits=3),
                'n_up': e.n_up,
                'n_down': e.n_down,
                'peak_mg': _num(e.peak, MG, 3),
                'snr': _num(e.snr, digits=2),
                'runs': e.runs,
                'n_runs': e.n_runs,
                'n_runs_passing': e.n_runs_passing,
            }
            for e in lift.rail_events
        ],
        'joints': [
            {
                'axis': j.axis,
                'height_m': _num(j.height_m, digits=3),
                'upper_shoe_at_m': _num(j.upper_shoe_at_m, digits=3),
                'lower_shoe_at_m': _num(j.lower_shoe_at_m, digits=3),
            }
            for j in lift.joints
        ],
        'modes': [m.to_dict() for m in lift.modes],
        'matching': list(lift.matching),
        'warnings': list(lift.warnings),
    }
