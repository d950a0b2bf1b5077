"""Choice of one design from a front: min-max normalisation and weighted sum (eq 35-36).

The functions live in :mod:`hsehv_core.pareto` (shared with hsehv_control's tuning); this module keeps
their hsehv_opt names, and :func:`validate_weight` raises hsehv_opt's InvalidInputError for the
configuration."""

from __future__ import annotations

from hsehv_core import pareto
from hsehv_core.pareto import Selection, comprehensive_values, minmax_normalise, select
from hsehv_opt.errors import InvalidInputError

__all__ = ['Selection', 'comprehensive_values', 'minmax_normalise', 'select', 'validate_weight']


def validate_weight(weight: float) -> float:
    """lambda of eq 36 must lie strictly inside (0, 1) (InvalidInputError)."""
    try:
        return pareto.validate_weight(weight)
    except ValueError as exc:
        raise InvalidInputError(str(exc)) from None
