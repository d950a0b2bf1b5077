"""User sample files: CSV with columns k, c, L, d1 in SI units (header required)."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from hsehv_opt.errors import InvalidSamplesError

COLUMNS = ('k', 'c', 'L', 'd1')


def read_samples(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """(designs (n, 3) SI, d1 (n,)) from a CSV file; raise InvalidSamplesError with the reason."""
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise InvalidSamplesError(f'cannot read samples {p}: {exc.strerror or exc}') from exc
    reader = csv.DictReader(
        line for line in text.splitlines() if line.strip() and not line.lstrip().startswith('#')
    )
    header = [h.strip() for h in (reader.fieldnames or [])]
    missing = [c for c in COLUMNS if c not in header]
    if missing:
        raise InvalidSamplesError(
            f'samples {p} lack column(s) {", ".join(missing)}; need header '
            f'{",".join(COLUMNS)} (SI: N/m, N s/m, m, m/s^2)'
        )
    rows = []
    for i, row in enumerate(reader, start=2):
        row = {k.strip(): v for k, v in row.items() if k is not None}
        try:
            rows.append([float(row[c]) for c in COLUMNS])
        except (TypeError, ValueError):
            raise InvalidSamplesError(f'samples {p} line {i}: non-numeric value') from None
    arr = np.array(rows, dtype=float).reshape(-1, 4)
    if not np.all(np.isfinite(arr)):
        raise InvalidSamplesError(f'samples {p} contain non-finite values')
    if len(arr) < 10:
        raise InvalidSamplesError(f'samples {p} hold {len(arr)} rows; a full quadratic needs >= 10')
    if np.any(arr[:, 0] < 1e3):
        raise InvalidSamplesError(f'samples {p}: k must be in N/m (SI); values below 1000 look like kN/m')
    return arr[:, :3], arr[:, 3]


def write_samples(path: str | Path, x: np.ndarray, d1: np.ndarray) -> None:
    """Write designs and d1 as a k,c,L,d1 CSV (SI)."""
    with Path(path).open('w', newline='') as fh:
        w = csv.writer(fh)
        w.writerow(COLUMNS)
        for xi, yi in zip(np.asarray(x), np.asarray(d1)):
            w.writerow([repr(float(v)) for v in (*xi, yi)])
