"""Diagnosis options and their command-line arguments (``python -m hsehv_analysis --diagnose``)."""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass, field

from hsehv_analysis.diagnosis.modal import ModalOptions
from hsehv_analysis.errors import ConfigError
from hsehv_core.units import MG

AXES = ('x', 'y', 'z')


HORIZONTAL = ('x', 'y')


CAUSES = ('rail', 'car/drive', 'unknown')


MIN_SPECTRUM_S = 2.0
"""Shortest constant-speed region that gets a spectrum [s]."""


DRIFT_WARN_FRACTION = 0.05
"""Velocity drift (end velocity before drift removal) above which heights are flagged, as a fraction
of the run's maximum speed [1]."""


@dataclass
class DiagnosisOptions:
    """What to diagnose and how (SI units)."""

    event_threshold: float = 0.5
    """Events: fraction of the axis's max pk-pk (0 < f <= 1)."""
    event_threshold_abs: float | None = None
    """Events: absolute threshold [m/s^2]; overrides ``event_threshold`` if set."""
    event_false_alarm: float = 0.01
    """Events: chance of one noise event on an axis over a whole run [1]: sets the signal-to-noise
    ratio an event needs above its axis's noise floor (see :func:`event_min_snr`)."""
    spectrum_band: tuple[float, float] = (0.3, 80.0)
    """Band of the spectral peaks [Hz]; the upper end is capped by the Nyquist frequency."""
    spectrum_segment_s: float = 8.0
    """Longest Welch segment [s]; shorter regions use half their length (three averages)."""
    n_peaks: int = 5
    """Spectral peaks reported per axis."""
    jolt_highpass: float = 10.0
    """Corner of the zero-phase 4th-order Butterworth high-pass of the jolt detector [Hz]."""
    jolt_snr: float = 5.0
    """Jolt threshold in robust standard deviations of the high-passed signal [1]."""
    jolt_separation_s: float = 0.2
    """Jolts closer than this are one jolt [s]."""
    match_tolerance: float = 0.5
    """Same height in both directions within this [m]."""
    start_heights: tuple[float, ...] | None = None
    """Hoistway height of each run's start floor [m], in run order; None: chained (see diagnose_lift)."""
    shoes: tuple[float, float] | None = None
    """Distances from the height reference up to the upper and down to the lower guide shoes [m]:
    rail jolts L = sum apart become joints."""
    modal: ModalOptions = field(default_factory=ModalOptions)
    modes: bool = True
    """Estimate modes (the slowest part: about a second per axis and run)."""

    def __post_init__(self) -> None:
        """Validate."""
        if not 0.0 < self.event_threshold <= 1.0:
            msg = f'event threshold must be a fraction in (0, 1], got {self.event_threshold}'
            raise ConfigError(msg)
        if not 0.0 < self.event_false_alarm < 1.0:
            msg = f'event false-alarm probability must be in (0, 1), got {self.event_false_alarm}'
            raise ConfigError(msg)
        if self.event_threshold_abs is not None and not self.event_threshold_abs > 0:
            msg = f'absolute event threshold must be > 0 m/s^2, got {self.event_threshold_abs}'
            raise ConfigError(msg)
        lo, hi = self.spectrum_band
        if not 0.0 < lo < hi:
            msg = f'spectrum band must be 0 < low < high, got {self.spectrum_band}'
            raise ConfigError(msg)
        if self.match_tolerance <= 0 or self.jolt_snr <= 0 or self.jolt_highpass <= 0:
            msg = 'match tolerance, jolt threshold and jolt high-pass must be > 0'
            raise ConfigError(msg)
        if self.shoes is not None and (len(self.shoes) != 2 or min(self.shoes) <= 0):
            msg = f'shoes must be two distances > 0 m (upper, lower), got {self.shoes}'
            raise ConfigError(msg)


def parse_floats(text: str | None, what: str, count: int | None = None) -> tuple[float, ...] | None:
    """Parse comma-separated numbers; None for None; ConfigError naming ``what`` otherwise."""
    if text is None:
        return None
    try:
        values = tuple(float(v) for v in text.split(','))
    except ValueError:
        msg = f'{what} must be comma-separated numbers, got {text!r}'
        raise ConfigError(msg) from None
    if not all(math.isfinite(v) for v in values) or (count is not None and len(values) != count):
        msg = f'{what} must be {count or "some"} finite comma-separated numbers, got {text!r}'
        raise ConfigError(msg)
    return values


def add_diagnosis_arguments(p: argparse.ArgumentParser) -> None:
    """Add the diagnosis options to the command line of ``python -m hsehv_analysis``."""
    p.add_argument(
        '--diagnose',
        action='store_true',
        help='add diagnostics: spectral peaks, events, jolts and modes per run; rail or car/drive '
        'across the runs (docs/diagnosis.md)',
    )
    p.add_argument(
        '--event-threshold',
        default='0.5',
        metavar='T',
        help='diagnose: event threshold, a fraction of the max pk-pk (0.5), a percentage (50%%) or '
        'a level (12mg)',
    )
    p.add_argument(
        '--start-heights',
        metavar='H,...',
        help="diagnose: hoistway height [m] of each run's start floor, in run order; default: "
        'each run starts where the previous one ended',
    )
    p.add_argument(
        '--shoes',
        metavar='UPPER,LOWER',
        help='diagnose: distances [m] up to the upper and down to the lower guide shoes: rail '
        'jolts one shoe distance apart become joints',
    )


def diagnosis_options(args: argparse.Namespace) -> DiagnosisOptions:
    """Return the diagnosis options of a parsed command line (ConfigError on bad values)."""
    fraction, absolute = parse_threshold(args.event_threshold)
    return DiagnosisOptions(
        event_threshold=fraction,
        event_threshold_abs=absolute,
        start_heights=parse_floats(args.start_heights, 'start heights'),
        shoes=parse_floats(args.shoes, 'shoes', count=2),
    )  # type: ignore[arg-type]


def parse_threshold(text: str) -> tuple[float, float | None]:
    """Parse an event threshold: ``0.5`` (fraction of max pk-pk) or ``12mg`` (absolute).

    Returns (fraction, absolute [m/s^2] or None).
    """
    t = text.strip().lower()
    try:
        if t.endswith('mg'):
            return 0.5, float(t[:-2]) * MG
        if t.endswith('%'):
            return float(t[:-1]) / 100.0, None
        return float(t), None
    except ValueError:
        msg = f'event threshold must be a fraction (0.5), a percentage (50%) or a level (12mg), got {text!r}'
        raise ConfigError(msg) from None
