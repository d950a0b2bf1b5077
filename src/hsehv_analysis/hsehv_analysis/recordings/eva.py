"""EVIMP1: the PMT EVA-625 text export.

Line 1 is the magic ``EVIMP1``, line 2 the sample rate [Hz], then one line per sample with
``x y z noise``: acceleration in mg (gravity removed, +z up) and the A-weighted level in dB(A).
Files are read in chunks of rows (bounded memory); a bad row is reported with its line number.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from hsehv_analysis.errors import RecordingError, UnsupportedFormatError
from hsehv_analysis.recordings.recording import Recording
from hsehv_analysis.recordings.textio import CHUNK_ROWS, Table, head_lines, iter_rows
from hsehv_core.units import MG

MAGIC = 'EVIMP1'


def is_evimp1(path: Path | str) -> bool:
    """Return True if the file starts with the EVIMP1 magic."""
    try:
        with Path(path).open('rb') as f:
            return f.read(len(MAGIC)) == MAGIC.encode()
    except OSError:
        return False


MAX_RATE_HZ = 1e6


def read_header(path: Path | str) -> float:
    """Check the magic and return the sample rate [Hz] of line 2."""
    path = Path(path)
    lines = head_lines(path, 3)
    if not lines or lines[0].strip() != MAGIC:
        msg = f'{path}: not an EVIMP1 file (no {MAGIC} magic)'
        raise UnsupportedFormatError(msg)
    if len(lines) < 2:
        msg = f'{path}: EVIMP1 file truncated: no sample rate line'
        raise RecordingError(msg)
    try:
        fs = float(lines[1])
    except ValueError:
        msg = f'{path}: EVIMP1 line 2 must be the sample rate [Hz], a number'
        raise RecordingError(msg) from None
    if not (math.isfinite(fs) and 0 < fs <= MAX_RATE_HZ):
        msg = f'{path}: EVIMP1 sample rate on line 2 must be in (0, {MAX_RATE_HZ:g}] Hz, got {fs:g}'
        raise RecordingError(msg)
    return fs


def iter_evimp1(path: Path | str, *, chunk_rows: int = CHUNK_ROWS) -> Iterator[Recording]:
    """Yield an EVIMP1 file as recordings of at most chunk_rows samples (SI units)."""
    path = Path(path)
    fs = read_header(path)
    lines = head_lines(path, 3)
    if len(lines) < 3 or not lines[2].strip():
        msg = f'{path}: EVIMP1 file holds no samples'
        raise RecordingError(msg)
    table = Table(path, None, False, None, 3, skip_lines=2, label='EVIMP1 ')
    ncols = len(lines[2].split())
    if ncols not in (3, 4):
        msg = f'{path}: EVIMP1 line 3: rows need 4 columns (x y z noise), got {ncols}'
        raise RecordingError(msg)
    usecols = list(range(ncols))
    start = 0
    for rows in iter_rows(table, usecols):
        data = rows.values
        n = data.shape[0]
        times = (start + np.arange(n)) / fs
        start += n
        yield Recording(
            times=times,
            x=data[:, 0] * MG,
            y=data[:, 1] * MG,
            z=data[:, 2] * MG,
            sound=data[:, 3] if ncols == 4 else None,
            source=str(path),
            sample_rate=fs,
            origin=0.0,
        )
    if start == 0:
        msg = f'{path}: EVIMP1 file holds no samples'
        raise RecordingError(msg)


def read_evimp1(path: Path | str) -> Recording:
    """Read a whole EVIMP1 file into one recording (SI units)."""
    parts = list(iter_evimp1(path))
    cat = [np.concatenate([getattr(p, k) for p in parts]) for k in ('times', 'x', 'y', 'z')]
    sound = np.concatenate([p.sound for p in parts]) if parts[0].sound is not None else None
    return Recording(*cat, sound=sound, source=parts[0].source, sample_rate=parts[0].sample_rate, origin=0.0)


def write_evimp1(path: Path | str, rec: Recording, *, sample_rate: float | None = None) -> None:
    """Write a uniformly sampled recording as EVIMP1 (mg, 3 decimals; noise 0 without sound)."""
    fs = sample_rate or rec.sample_rate
    if fs <= 0:
        msg = 'EVIMP1 needs a sample rate'
        raise RecordingError(msg)
    noise = rec.sound if rec.sound is not None else np.zeros(len(rec))
    rows = np.column_stack([rec.x / MG, rec.y / MG, rec.z / MG, noise])
    with Path(path).open('w', encoding='ascii') as f:
        f.write(f'{MAGIC}\n{fs:g}\n')
        np.savetxt(f, rows, fmt='%.6g', delimiter=' ')
