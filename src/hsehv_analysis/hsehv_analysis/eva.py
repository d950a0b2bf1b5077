"""EVIMP1: the PMT EVA-625 text export.

Line 1 is the magic ``EVIMP1``, line 2 the sample rate [Hz], then one line per sample with
``x y z noise``: acceleration in mg (gravity removed, +z up) and the A-weighted level in dB(A).
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from . import MG
from .errors import RecordingError, UnsupportedFormatError
from .recording import Recording

MAGIC = 'EVIMP1'


def is_evimp1(path: Path | str) -> bool:
    """Return True if the file starts with the EVIMP1 magic."""
    try:
        with Path(path).open('rb') as f:
            return f.read(len(MAGIC)) == MAGIC.encode()
    except OSError:
        return False


def read_evimp1(path: Path | str) -> Recording:
    """Read an EVIMP1 file into a recording (SI units)."""
    path = Path(path)
    try:
        text = path.read_text(encoding='ascii', errors='strict')
    except (OSError, UnicodeDecodeError) as err:
        msg = f'{path}: cannot read EVIMP1 file: {err}'
        raise RecordingError(msg) from None
    lines = text.splitlines()
    if not lines or lines[0].strip() != MAGIC:
        msg = f'{path}: not an EVIMP1 file (no {MAGIC} magic)'
        raise UnsupportedFormatError(msg)
    if len(lines) < 2:
        msg = f'{path}: EVIMP1 file truncated: no sample rate line'
        raise RecordingError(msg)
    try:
        fs = float(lines[1])
    except ValueError:
        msg = f'{path}: EVIMP1 line 2 must be the sample rate, got {lines[1][:40]!r}'
        raise RecordingError(msg) from None
    if not 0 < fs < 1e6:
        msg = f'{path}: invalid EVIMP1 sample rate {fs}'
        raise RecordingError(msg)
    body = '\n'.join(lines[2:])
    try:
        data = np.loadtxt(io.StringIO(body), dtype=np.float64, ndmin=2) if body.strip() else np.zeros((0, 4))
    except ValueError as err:
        msg = f'{path}: corrupt EVIMP1 sample line: {err}'
        raise RecordingError(msg) from None
    if data.shape[0] == 0:
        msg = f'{path}: EVIMP1 file holds no samples'
        raise RecordingError(msg)
    if data.shape[1] not in (3, 4):
        msg = f'{path}: EVIMP1 rows need 4 columns (x y z noise), got {data.shape[1]}'
        raise RecordingError(msg)
    times = np.arange(data.shape[0]) / fs
    return Recording(
        times=times,
        x=data[:, 0] * MG,
        y=data[:, 1] * MG,
        z=data[:, 2] * MG,
        sound=data[:, 3] if data.shape[1] == 4 else None,
        source=str(path),
        sample_rate=fs,
        origin=0.0,
    )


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
