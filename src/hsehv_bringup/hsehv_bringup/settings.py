"""The study's settings (config/study.yaml), the optimise fields its requests carry, and its error.

Shared by :mod:`hsehv_bringup.study` and :mod:`hsehv_bringup.ride_case`.
"""

from __future__ import annotations

from pathlib import Path

import yaml

from .graph import config_file

SEARCH_FIELDS = (
    'population',
    'generations',
    'crossover',
    'mutation',
    'train_samples',
    'test_samples',
    'algorithm',
    'weight',
    'seed',
)
"""The study's optimise settings that every Optimise request and goal it sends carries."""


def search_fields(settings: dict) -> dict:
    """The SEARCH_FIELDS of the study's optimise settings, as keyword arguments of a request."""
    return {name: settings['optimise'][name] for name in SEARCH_FIELDS}


class StudyError(RuntimeError):
    """A step of the study failed; the message says which and why."""


def load_settings(path: Path | None) -> dict:
    """Study settings: the installed config/study.yaml, or ``path``."""
    path = path or config_file('hsehv_bringup', 'study.yaml')
    try:
        return yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise StudyError(f'cannot read study settings {path}: {exc}') from exc


__all__ = ['SEARCH_FIELDS', 'StudyError', 'load_settings', 'search_fields']
