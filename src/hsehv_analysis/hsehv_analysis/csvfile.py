"""CSV recordings: a header row naming the columns, one sample per row.

Recognised columns (case-insensitive): time ``t``/``time``/``timestamp`` [s]; ``x``, ``y``, ``z``
(also ``ax``/``acc_x``...) in m/s^2, or with a ``_mg`` suffix in mg; sound ``sound``/``noise``/
``lpa``/``dba`` [dB(A)]. Without a time column a ``# sample_rate: <Hz>`` comment line is required.
"""

from __future__ import annotations

import csv
import re
from pathlib import Path

import numpy as np

from . import MG
from .errors import RecordingError
from .recording import Recording

_TIME = ('t', 'time', 'timestamp', 'time_s', 't_s')
_SOUND = ('sound', 'noise', 'lpa', 'dba', 'sound_dba', 'noise_dba', 'lpa_dba')


def _axis(name: str) -> tuple[str, float] | None:
    m = re.fullmatch(r'(?:a|acc_?|accel_?)?([xyz])(?:_?(mg|m_s2|ms2|m/s\^2))?', name)
    if not m:
        return None
    return m.group(1), MG if m.group(2) == 'mg' else 1.0


def read_csv(path: Path | str) -> Recording:
    """Read a CSV recording."""
    path = Path(path)
    try:
        text = path.read_text(encoding='utf-8')
    except (OSError, UnicodeDecodeError) as err:
        msg = f'{path}: cannot read CSV file: {err}'
        raise RecordingError(msg) from None
    fs = 0.0
    lines = []
    for line in text.splitlines():
        if line.lstrip().startswith('#'):
            m = re.search(r'sample_rate\s*[:=]\s*([0-9.eE+-]+)', line)
            if m:
                fs = float(m.group(1))
            continue
        if line.strip():
            lines.append(line)
    if not lines:
        msg = f'{path}: CSV file is empty'
        raise RecordingError(msg)
    rows = list(csv.reader(lines))
    header = [h.strip().lower() for h in rows[0]]
    cols: dict[str, tuple[int, float]] = {}
    for i, h in enumerate(header):
        if h in _TIME:
            cols['t'] = (i, 1.0)
        elif h in _SOUND:
            cols['sound'] = (i, 1.0)
        elif (ax := _axis(h)) is not None:
            cols[ax[0]] = (i, ax[1])
    missing = [a for a in 'xyz' if a not in cols]
    if missing:
        msg = f'{path}: CSV header needs columns x, y, z (missing {", ".join(missing)}; header {rows[0]})'
        raise RecordingError(msg)
    if len(rows) < 2:
        msg = f'{path}: CSV file holds no samples'
        raise RecordingError(msg)
    try:
        data = np.array([[float(v) for v in r] for r in rows[1:]], dtype=np.float64)
    except ValueError as err:
        msg = f'{path}: corrupt CSV row: {err}'
        raise RecordingError(msg) from None
    if data.ndim != 2 or data.shape[1] != len(header):
        msg = f'{path}: CSV rows must have {len(header)} fields'
        raise RecordingError(msg)
    if 't' in cols:
        times = data[:, cols['t'][0]]
    elif fs > 0:
        times = np.arange(data.shape[0]) / fs
    else:
        msg = f'{path}: CSV needs a time column or a "# sample_rate: <Hz>" line'
        raise RecordingError(msg)

    def col(name: str) -> np.ndarray:
        i, scale = cols[name]
        return data[:, i] * scale

    return Recording(
        times=times, x=col('x'), y=col('y'), z=col('z'),
        sound=data[:, cols['sound'][0]] if 'sound' in cols else None,
        source=str(path), sample_rate=fs,
    )


def write_csv(path: Path | str, rec: Recording) -> None:
    """Write a recording as CSV (time [s], x, y, z [m/s^2], optional sound [dB(A)])."""
    cols = [rec.times, rec.x, rec.y, rec.z]
    names = ['time', 'x', 'y', 'z']
    if rec.sound is not None:
        cols.append(rec.sound)
        names.append('sound')
    fmt = ['%.9f'] + ['%.10g'] * (len(cols) - 1)
    np.savetxt(path, np.column_stack(cols), delimiter=',', header=','.join(names), comments='', fmt=fmt)
