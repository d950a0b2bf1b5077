"""Limit presets and verdicts. There is no default verdict: limits apply only when chosen."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from hsehv_analysis.errors import ConfigError
from hsehv_core.share import package_file
from hsehv_core.units import MG

UNITS = {'m/s^2': 1.0, 'mg': MG, 'dBA': 1.0, 'dB(A)': 1.0, 'm/s^3': 1.0, 'm/s': 1.0}
METRICS = (
    'x.max_peak_to_peak',
    'y.max_peak_to_peak',
    'z.max_peak_to_peak',
    'x.a95_peak_to_peak',
    'y.a95_peak_to_peak',
    'z.a95_peak_to_peak',
    'lpa_max',
    'lpa_eq',
    'a_max',
    'd_max',
    'jerk_max',
    'v_max',
)


@dataclass(frozen=True)
class Limit:
    """One limit: metric <= value (value in SI units or dB(A))."""

    metric: str
    value: float
    unit: str


@dataclass(frozen=True)
class LimitPreset:
    """A named set of limits."""

    name: str
    description: str
    verified: bool
    limits: tuple[Limit, ...]


@dataclass(frozen=True)
class Verdict:
    """Result of one limit."""

    metric: str
    value: float
    limit: float
    passed: bool
    unit: str = 'm/s^2'
    """The preset's unit of this limit, for display (value and limit are SI)."""

    def describe(self) -> str:
        """``pass: 8.47 mg <= 10 mg`` or ``FAIL: 12.90 mg > 10 mg``, in the preset's unit."""
        scale = UNITS.get(self.unit, 1.0)
        shown = {'dBA': 'dB(A)'}.get(self.unit, self.unit)
        return (
            f'{"pass" if self.passed else "FAIL"}: {self.value / scale:.2f} {shown} '
            f'{"<=" if self.passed else ">"} {self.limit / scale:g} {shown}'
        )


def default_limits_file() -> Path:
    """Return the limits.yaml shipped with this copy of the package (installed share, or the source
    tree when run from source: :func:`hsehv_core.share.package_file`)."""
    return package_file('hsehv_analysis', 'config/limits.yaml')


def _parse(name: str, body: Any) -> LimitPreset:
    if not isinstance(body, dict) or not isinstance(body.get('limits'), dict):
        msg = f'limit preset {name!r} needs a "limits" mapping'
        raise ConfigError(msg)
    limits = []
    for metric, spec in body['limits'].items():
        if metric not in METRICS:
            msg = f'limit preset {name!r}: unknown metric {metric!r}'
            raise ConfigError(msg)
        if isinstance(spec, (int, float)):
            spec = {'value': spec, 'unit': 'dBA' if metric.startswith('lpa') else 'm/s^2'}
        unit = str(spec.get('unit', 'm/s^2'))
        if unit not in UNITS:
            msg = f'limit preset {name!r}: unknown unit {unit!r}'
            raise ConfigError(msg)
        try:
            value = float(spec['value']) * UNITS[unit]
        except (KeyError, TypeError, ValueError):
            msg = f'limit preset {name!r}: {metric} needs a numeric value'
            raise ConfigError(msg) from None
        limits.append(Limit(metric, value, unit))
    return LimitPreset(
        name, str(body.get('description', '')), bool(body.get('verified', False)), tuple(limits)
    )


def load_presets(path: Path | str | None = None) -> dict[str, LimitPreset]:
    """Load presets from a YAML file (default: the shipped config/limits.yaml)."""
    path = Path(path) if path else default_limits_file()
    try:
        doc = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as err:
        msg = f'cannot read limits file {path}: {err}'
        raise ConfigError(msg) from None
    if isinstance(doc, dict) and 'presets' in doc:
        doc = doc['presets']
    if not isinstance(doc, dict):
        msg = f'limits file {path} holds no presets'
        raise ConfigError(msg)
    if 'limits' in doc:
        return {path.stem: _parse(path.stem, doc)}
    return {str(k): _parse(str(k), v) for k, v in doc.items()}


def get_preset(name: str) -> LimitPreset:
    """Return a preset by name, or the only/first preset of a custom YAML file path."""
    if name.endswith(('.yaml', '.yml')) or Path(name).is_file():
        presets = load_presets(name)
        return next(iter(presets.values()))
    presets = load_presets()
    try:
        return presets[name]
    except KeyError:
        msg = f'unknown limit preset {name!r}; known: {", ".join(sorted(presets))} or a YAML file'
        raise ConfigError(msg) from None


def evaluate(preset: LimitPreset, metrics: dict[str, float]) -> list[Verdict]:
    """Apply a preset to a flat metric dict; metrics that are missing or NaN are left out."""
    out = []
    for lim in preset.limits:
        value = metrics.get(lim.metric, math.nan)
        if math.isfinite(value):
            out.append(Verdict(lim.metric, value, lim.value, value <= lim.value, lim.unit))
    return out
