"""JSON-ready numbers: NaN and infinity -> null, numpy -> Python (JSON has neither)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def jsonable(obj: Any) -> Any:
    """``obj`` as plain JSON data: mappings and sequences (numpy arrays included) converted item by
    item, numpy scalars as Python numbers, non-finite floats as None (JSON has no NaN or infinity)."""
    if isinstance(obj, dict):
        return {key: jsonable(value) for key, value in obj.items()}
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (list, tuple)):
        return [jsonable(value) for value in obj]
    if isinstance(obj, (float, np.floating)):
        value = float(obj)
        return value if math.isfinite(value) else None
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def finite_or_none(value: Any, scale: float = 1.0, digits: int | None = None) -> float | None:
    """``value / scale`` as a float (rounded to ``digits`` when given), or None when absent or not finite."""
    if value is None:
        return None
    v = float(value) / scale
    if not math.isfinite(v):
        return None
    return round(v, digits) if digits is not None else v
