"""CSV recordings: a header row naming the columns, one sample per row, read in chunks.

Recognised columns (case-insensitive): time ``t``/``time``/``timestamp`` [s]; ``x``, ``y``, ``z``
(also ``ax``/``acc_x``...) in m/s^2, with a ``_mg`` or ``_g`` suffix or a unit in parentheses
(``ax (m/s^2)``, ``az (g)``) for other units; sound ``sound``/``noise``/``lpa``/``dba`` [dB(A)].
Without a time column a ``# sample_rate: <Hz>`` comment line is required. ``--columns`` maps any
header (``t=relative_time,z=AccZ``, names or 1-based numbers), ``--time-unit`` and ``--accel-unit``
give the units. Axes that are not in the file are reported as absent. Phone-app exports are
recognised by their headers (:mod:`hsehv_analysis.recordings.phone`). Empty cells are an error naming line
and column unless the rows are asynchronous (``--empty-cells interpolate``, the default for
Science Journal and Physics Toolbox): then the rows holding the vertical axis are the samples and
the other axes are interpolated linearly at their times.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from hsehv_analysis.errors import ConfigError, RecordingError
from hsehv_analysis.recordings import phone
from hsehv_analysis.recordings.detect import detect
from hsehv_analysis.recordings.options import TIME_UNITS
from hsehv_analysis.recordings.recording import Recording
from hsehv_analysis.recordings.textio import (
    CHUNK_ROWS,
    Table,
    _split,
    column_detail,
    column_name,
    head_lines,
    iter_rows,
    sniff,
)
from hsehv_core.units import MG

if TYPE_CHECKING:
    from hsehv_analysis.recordings.options import SourceOptions

FloatArray = npt.NDArray[np.float64]

_TIME = ('t', 'time', 'timestamp', 'time_s', 't_s')
_SOUND = ('sound', 'noise', 'lpa', 'dba', 'sound_dba', 'noise_dba', 'lpa_dba')
_UNITS = {
    '': 1.0,
    'm/s^2': 1.0,
    'm/s²': 1.0,
    'm/s2': 1.0,
    'ms2': 1.0,
    'm_s2': 1.0,
    'g': 1000.0 * MG,
    'mg': MG,
}
MAX_RATE_HZ = 1e6
"""Largest sample rate accepted [Hz]."""
HOLD_ROWS = 4 * CHUNK_ROWS
"""Rows waiting for a value of another axis before that axis is held (interpolate mode)."""


def _axis(name: str) -> tuple[str, float] | None:
    m = re.fullmatch(r'(?:a|acc_?|accel_?)?([xyz])(?:_?(mg|g|m_s2|ms2))?(?:\s*[(\[]([^)\]]*)[)\]])?', name)
    if not m:
        return None
    unit = (m.group(2) or m.group(3) or '').strip()
    if unit not in _UNITS:
        return None
    return m.group(1), _UNITS[unit]


def parse_rate(text: str, where: str) -> float:
    """Return a sample rate [Hz] from text; raise RecordingError unless a number in (0, 1e6]."""
    try:
        fs = float(text)
    except ValueError:
        msg = f'{where}: sample rate must be a number [Hz]'
        raise RecordingError(msg) from None
    if not (math.isfinite(fs) and 0 < fs <= MAX_RATE_HZ):
        msg = f'{where}: sample rate must be in (0, {MAX_RATE_HZ:g}] Hz, got {fs:g}'
        raise RecordingError(msg)
    return fs


@dataclass
class CsvLayout:
    """What to read from a CSV file and how to convert it to SI units."""

    table: Table
    format: str = 'csv'
    time: int | None = None
    time_scale: float = 1.0
    clock_time: bool = False
    axes: dict[str, tuple[int, float]] = field(default_factory=dict)
    """Present axes: axis -> (column, factor to m/s^2)."""
    sound: int | None = None
    sample_rate: float = 0.0
    fill: bool = False
    gravity_included: bool = False
    notes: list[str] = field(default_factory=list)

    @property
    def primary(self) -> str:
        """Axis whose rows are the samples when rows are asynchronous."""
        return 'z' if 'z' in self.axes else next(iter(self.axes))


def _column_ref(table: Table, ref: str, key: str) -> int:
    ref = ref.strip()
    if ref.isdigit():
        i = int(ref) - 1
        if i < 0 or (table.header is not None and i >= len(table.header)):
            msg = f'--columns {key}={ref}: no such column'
            raise ConfigError(msg)
        return i
    names = [h.strip().lower() for h in (table.header or [])]
    if ref.lower() not in names:
        have = ', '.join(table.header or []) or 'none (no header row: use column numbers)'
        msg = f'--columns {key}={ref}: no such column in {table.path}'
        raise ConfigError(msg, detail=f'columns: {have}')
    return names.index(ref.lower())


def _apply_columns(lay: CsvLayout, spec: str, accel_scale: float | None) -> None:
    lay.axes = {}
    lay.time = None
    lay.sound = None
    for part in spec.split(','):
        if not part.strip():
            continue
        key, sep, ref = part.partition('=')
        key = key.strip().lower()
        if not sep or key not in ('t', 'time', 'x', 'y', 'z', 'sound'):
            msg = f'--columns must be like "t=time,x=ax,y=ay,z=az,sound=noise"; got {part.strip()!r}'
            raise ConfigError(msg)
        col = _column_ref(lay.table, ref, key)
        if key in ('t', 'time'):
            lay.time = col
        elif key == 'sound':
            lay.sound = col
        else:
            lay.axes[key] = (col, accel_scale if accel_scale is not None else 1.0)
    lay.clock_time = False


def csv_layout(
    path: Path, fmt: str = 'csv', options: SourceOptions | None = None, *, table: Table | None = None
) -> CsvLayout:
    """Decide which columns of a CSV file to read (options: --columns and units).

    ``table``: the file's head as format detection sniffed it; None: sniffed here.
    """
    if table is None:
        table = sniff(path)
    lay = CsvLayout(table, format=fmt)
    for line in table.comments:
        m = re.match(r'\s*(?:sample_rate|sample rate|rate)\s*[:=]\s*(\S+)', line, re.IGNORECASE)
        if m:
            lay.sample_rate = parse_rate(m.group(1).rstrip('Hhz'), f'{path}: "# sample_rate" line')
    accel_scale = None
    if options is not None and options.accel_unit is not None:
        accel_scale = {'m/s2': 1.0, 'g': 1000.0 * MG, 'mg': MG}[options.accel_unit]
    if fmt in phone.FORMATS:
        ph = phone.layout(table, fmt)
        lay.time, lay.time_scale, lay.clock_time = ph.time, ph.time_scale, ph.clock_time
        lay.axes, lay.fill, lay.gravity_included = dict(ph.axes), ph.fill, ph.gravity_included
        lay.notes = list(ph.notes)
    elif table.header is not None:
        for i, h in enumerate(table.header):
            name = h.strip().lower()
            if name in _TIME or _time_unit(name) is not None:
                lay.time = i
                lay.time_scale = _time_unit(name) or 1.0
            elif name in _SOUND:
                lay.sound = i
            elif (ax := _axis(name)) is not None:
                lay.axes[ax[0]] = (i, ax[1] if accel_scale is None else accel_scale)
    if options is not None and options.columns:
        _apply_columns(lay, options.columns, accel_scale)
    elif accel_scale is not None:
        lay.axes = {a: (c, accel_scale) for a, (c, _) in lay.axes.items()}
    if options is not None and options.time_unit is not None:
        lay.time_scale = TIME_UNITS[options.time_unit]
    if options is not None and options.empty_cells is not None:
        lay.fill = options.empty_cells == 'interpolate'
    if not lay.axes:
        have = ', '.join(table.header) if table.header else 'no header row'
        shape = f'{len(table.header)} columns' if table.header else 'no header row'
        msg = (
            f'{path}: no acceleration column found ({shape}); name them x, y, z (m/s^2) '
            'or map them with --columns "t=NAME,x=NAME,y=NAME,z=NAME"'
        )
        raise RecordingError(msg, detail=f'columns: {have}')
    if 'z' not in lay.axes:
        msg = (
            f'{path}: no vertical axis z (found {", ".join(sorted(lay.axes))}): runs are found from the '
            'vertical acceleration; map one with --columns or --axes'
        )
        raise RecordingError(msg)
    if lay.time is None and lay.sample_rate <= 0:
        msg = f'{path}: CSV needs a time column or a "# sample_rate: <Hz>" line'
        raise RecordingError(msg)
    if lay.time is not None and not lay.clock_time:
        lay.clock_time = _looks_like_clock(table, lay.time)
    return lay


def _time_unit(name: str) -> float | None:
    m = re.fullmatch(r'(?:t|time|timestamp)\s*(?:_|\s*[(\[])\s*(s|ms|us|µs|ns)\s*[)\]]?', name)
    if not m:
        return None
    return {'s': 1.0, 'ms': 1e-3, 'us': 1e-6, 'µs': 1e-6, 'ns': 1e-9}[m.group(1)]


def _looks_like_clock(table: Table, col: int) -> bool:
    for line in head_lines(table.path, table.data_line + 3)[table.data_line - 1 :]:
        if line.strip() and not line.lstrip().startswith('#'):
            fields = _split(line, table.delimiter)
            return col < len(fields) and bool(re.fullmatch(r'\s*\d{1,2}:\d{2}:\d{2}[:.]\d+\s*', fields[col]))
    return False


def _clock(cell: str) -> float:
    """Seconds of the day of a clock time HH:MM:SS:mmm or HH:MM:SS.mmm."""
    m = re.fullmatch(r'(\d{1,2}):(\d{2}):(\d{2})[:.](\d+)', cell)
    if not m:
        raise ValueError(cell)
    h, mi, s, frac = m.groups()
    return int(h) * 3600 + int(mi) * 60 + int(s) + int(frac) / 10 ** len(frac)


class _Filler:
    """Streamed linear interpolation of empty cells at the rows of the primary axis."""

    def __init__(self, k: int, primary: int, path: Path) -> None:
        self.k, self.primary, self.path = k, primary, path
        self.t = np.zeros(0)
        self.v = np.zeros((0, k))
        self.lines = np.zeros(0, dtype=np.int64)
        self.last_t = np.full(k, np.nan)
        self.last_v = np.full(k, np.nan)
        self.prev_time = -math.inf
        self.held = 0

    def push(
        self, t: FloatArray, v: FloatArray, lines: npt.NDArray[np.int64], final: bool
    ) -> tuple[FloatArray, FloatArray]:
        t = np.concatenate([self.t, t])
        v = np.vstack([self.v, v])
        lines = np.concatenate([self.lines, lines])
        if t.size:
            back = np.flatnonzero(np.diff(np.concatenate([[self.prev_time], t])) < 0)
            if back.size:
                msg = (
                    f'{self.path}: line {lines[back[0]]}: time goes back; empty cells can be interpolated '
                    'only in time order'
                )
                raise RecordingError(msg)
            self.prev_time = float(t[-1])
        valid = ~np.isnan(v)
        if final:
            end = t.size
        else:
            last = [int(np.flatnonzero(valid[:, c])[-1]) if valid[:, c].any() else -1 for c in range(self.k)]
            end = min(last) + 1
            if t.size - end > HOLD_ROWS:
                self.held += t.size - CHUNK_ROWS - end
                end = t.size - CHUNK_ROWS
        rows = np.flatnonzero(valid[:end, self.primary])
        out = np.empty((rows.size, self.k))
        for c in range(self.k):
            sel = np.flatnonzero(valid[:, c])
            st, sv = t[sel], v[sel, c]
            if math.isfinite(self.last_t[c]):
                st, sv = np.concatenate([[self.last_t[c]], st]), np.concatenate([[self.last_v[c]], sv])
            out[:, c] = np.interp(t[rows], st, sv) if st.size else np.nan
            before = sel[sel < end]
            if before.size:
                self.last_t[c], self.last_v[c] = t[before[-1]], v[before[-1], c]
        self.t, self.v, self.lines = t[end:], v[end:], lines[end:]
        return t[rows], out


def iter_csv(path: Path | str, layout: CsvLayout) -> Iterator[Recording]:
    """Yield a CSV file as recordings of at most one chunk of rows each (SI units)."""
    path = Path(path)
    table = layout.table
    axes = sorted(layout.axes)
    usecols: list[int] = []
    time_pos = sound_pos = None
    if layout.time is not None:
        time_pos = len(usecols)
        usecols.append(layout.time)
    axis_pos = {}
    for a in axes:
        axis_pos[a] = len(usecols)
        usecols.append(layout.axes[a][0])
    if layout.sound is not None:
        sound_pos = len(usecols)
        usecols.append(layout.sound)
    converters = {time_pos: _clock} if layout.clock_time and time_pos is not None else None
    absent = frozenset('xyz') - set(axes)
    hint = ' (rows of several sensors? use --empty-cells interpolate)'
    filler = None
    if layout.fill:
        # The primary axis first, then the other axes and sound: interpolated at its rows.
        order = [axis_pos[layout.primary]] + [
            p for p in [*axis_pos.values(), sound_pos] if p is not None and p != axis_pos[layout.primary]
        ]
        filler = _Filler(len(order), 0, path)
    notes = list(layout.notes)
    if layout.fill:
        notes.append(
            f'asynchronous rows: {", ".join(a for a in axes if a != layout.primary) or "no other axis"} '
            f'interpolated at the {layout.primary} sample times'
        )
    origin: float | None = None
    index = 0
    count = 0
    chunks = iter_rows(table, usecols, allow_empty=layout.fill, empty_hint=hint, converters=converters)
    pending = next(chunks, None)
    while pending is not None:
        rows = pending
        pending = next(chunks, None)
        vals = rows.values
        if time_pos is not None:
            t = vals[:, time_pos] * layout.time_scale
            bad = ~np.isfinite(t)
            if bad.any():
                what = 'empty' if np.isnan(vals[bad.argmax(), time_pos]) else 'not finite'
                where = f'line {rows.lines[bad.argmax()]}, column {column_name(table, layout.time)}'
                msg = f'{path}: {where}: time {what}'
                raise RecordingError(msg, detail=column_detail(table, layout.time))
        else:
            t = (index + np.arange(vals.shape[0])) / layout.sample_rate
        index += vals.shape[0]
        if filler is not None:
            held = filler.held
            t, filled = filler.push(t, vals[:, order], rows.lines, final=pending is None)
            if filler.held > held:
                notes.append(
                    f'{filler.held} rows without a value of every axis for {HOLD_ROWS} rows: '
                    'those axes were held at their last value'
                )
            cols = {p: filled[:, j] for j, p in enumerate(order)}
        else:
            cols = {p: vals[:, p] for p in range(vals.shape[1])}
        if t.size == 0:
            continue
        if origin is None:
            origin = float(t[0])
            if layout.gravity_included:
                notes.extend(_orientation({a: cols[axis_pos[a]] * layout.axes[a][1] for a in axes}, t))
        zero = np.zeros(t.size)
        data = {a: cols[axis_pos[a]] * layout.axes[a][1] if a in axis_pos else zero for a in 'xyz'}
        count += t.size
        yield Recording(
            times=t,
            x=data['x'],
            y=data['y'],
            z=data['z'],
            sound=cols[sound_pos] if sound_pos is not None else None,
            source=str(path),
            sample_rate=layout.sample_rate,
            origin=origin,
            warnings=list(notes),
            absent=absent,
        )
    if count == 0:
        msg = f'{path}: CSV file holds no samples'
        raise RecordingError(msg)


def _orientation(cols: dict[str, FloatArray], t: FloatArray) -> list[str]:
    """Warn when the rest level says the phone's z axis is not vertical (gravity on other axes)."""
    head = t <= t[0] + 1.0
    g = {a: float(np.nanmean(v[head])) for a, v in cols.items()}
    total = math.sqrt(sum(v * v for v in g.values()))
    if len(g) < 3 or total == 0 or not math.isfinite(total):
        return []
    if g['z'] < 0.8 * total:
        return [
            (
                'gravity is not along +z at the start '
                f'(x {g["x"]:.2f}, y {g["y"]:.2f}, z {g["z"]:.2f} m/s^2): '
                'the phone was not lying flat face up; map its vertical axis with --axes'
            )
        ]
    return []


def read_csv(path: Path | str, options: SourceOptions | None = None) -> Recording:
    """Read a whole CSV recording into one recording."""
    path = Path(path)
    found = detect(path)
    lay = csv_layout(path, found.format, options, table=found.table)
    parts = list(iter_csv(path, lay))
    cat = [np.concatenate([getattr(p, k) for p in parts]) for k in ('times', 'x', 'y', 'z')]
    sound = np.concatenate([p.sound for p in parts]) if parts[0].sound is not None else None
    return Recording(
        *cat,
        sound=sound,
        source=str(path),
        sample_rate=parts[0].sample_rate,
        origin=parts[0].origin,
        warnings=parts[-1].warnings,
        absent=parts[0].absent,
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
