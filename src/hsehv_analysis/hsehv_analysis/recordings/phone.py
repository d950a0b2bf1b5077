"""Phone-app CSV exports, recognised by their header rows.

=================  ====================================================================================
format             header (what is read)
=================  ====================================================================================
phyphox            ``"Time (s)"`` [s] and ``"Linear Acceleration x (m/s^2)"``... (gravity removed),
                   ``"Acceleration x (m/s^2)"``... (with gravity), or one ``"Acceleration (m/s²)"``
                   column (custom elevator experiments: taken as the vertical axis z, x and y absent).
                   Comma, tab or semicolon separated, decimal point or comma.
science_journal    ``relative_time`` [ms from the start] or ``timestamp`` [ms since 1970], ``AccX``,
                   ``AccY``, ``AccZ`` [m/s^2, with gravity]. Rows are asynchronous (one sensor per row,
                   other cells empty): the rows holding z are the samples, x and y are interpolated at
                   their times. ``LinearAccelerometerSensor`` is a magnitude and is not used.
physics_toolbox    ``time`` [s, or a clock time HH:MM:SS:mmm] with ``gFx, gFy, gFz`` [g, with gravity]
                   or ``ax, ay, az`` [m/s^2, gravity removed], optionally with units in parentheses;
                   ``TgF``/``aT`` (magnitudes) are not used. ``#`` metadata lines are skipped.
sensorlog          ``accelerometerTimestamp_sinceReboot(s)`` [s] and ``accelerometerAccelerationX(G)``...
                   [g, with gravity, iOS sign convention: -1 g on z lying face up]; multiplied by
                   -9.80665 so that z reads +g at rest like the other formats. Without the raw
                   accelerometer, ``motionUserAcceleration{X,Y,Z}(G)`` (gravity removed) is used
                   with the same sign change.
=================  ====================================================================================

Only the phyphox and Science Journal layouts were checked against real exports (the recordings in
``../shared/data/realdata/elevator``); the Physics Toolbox and SensorLog layouts follow the apps'
documented headers. The axes are the phone's: z is vertical only when the phone lies flat; a
warning says so when the rest level shows otherwise (use ``--axes``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

from hsehv_analysis.errors import RecordingError, UnsupportedFormatError
from hsehv_analysis.recordings.textio import Table, sniff
from hsehv_core.units import MG

G0 = MG * 1000.0
"""Standard gravity [m/s^2]."""
FORMATS = ('phyphox', 'science_journal', 'physics_toolbox', 'sensorlog')


@dataclass
class PhoneLayout:
    """Columns of a phone export (0-based indices) and how to convert them to SI."""

    format: str
    time: int | None
    time_scale: float = 1.0
    clock_time: bool = False
    axes: dict[str, tuple[int, float]] = field(default_factory=dict)
    """axis -> (column, factor to m/s^2)."""
    gravity_included: bool = False
    fill: bool = False
    """Rows are asynchronous: empty cells are interpolated by default."""
    notes: list[str] = field(default_factory=list)


def _norm(name: str) -> str:
    return re.sub(r'\s+', ' ', name.strip().strip('"').strip()).lower()


def _find(header: list[str], *names: str) -> int | None:
    low = [_norm(h) for h in header]
    for n in names:
        if n in low:
            return low.index(n)
    return None


def _unit_free(name: str) -> tuple[str, str]:
    """Split "ax (m/s^2)" into ("ax", "m/s^2")."""
    m = re.fullmatch(r'(.*?)\s*[(\[]([^)\]]*)[)\]]\s*', name)
    return (m.group(1).strip(), m.group(2).strip()) if m else (name.strip(), '')


def which(header: list[str]) -> str | None:
    """Return the phone format a header row belongs to, or None."""
    low = [_norm(h) for h in header]
    if (
        low
        and low[0] == 'time (s)'
        and any('(m/s' in h or h.startswith(('pressure', 'velocity')) for h in low[1:])
    ):
        return 'phyphox'
    if low[:2] == ['event', 'experiment time']:
        return 'phyphox'
    if (
        low
        and low[0] in ('relative_time', 'timestamp')
        and any(h in ('accx', 'accy', 'accz', 'linearaccelerometersensor') for h in low)
    ):
        return 'science_journal'
    if any(
        h.startswith(('accelerometeracceleration', 'motionuseracceleration', 'loggingtime(txt)')) for h in low
    ):
        return 'sensorlog'
    bare = [_unit_free(h)[0] for h in low]
    if (
        bare
        and bare[0] == 'time'
        and (
            any(h in ('gfx', 'gfy', 'gfz', 'tgf') for h in bare)
            or ('at' in bare and any(h in ('ax', 'ay', 'az') for h in bare))
        )
    ):
        return 'physics_toolbox'
    return None


def detect_phone(path: Path) -> str | None:
    """Return the phone-app format of a file from its header, or None."""
    try:
        table = sniff(path)
    except RecordingError:
        return None
    return which(table.header) if table.header else None


def layout(table: Table, fmt: str) -> PhoneLayout:
    """Return the columns to read for a phone export."""
    header = table.header or []
    low = [_norm(h) for h in header]
    path = table.path
    if fmt == 'phyphox':
        if low[:2] == ['event', 'experiment time']:
            msg = f'{path}: phyphox time-reference file (start/pause events), not a measurement'
            raise RecordingError(msg)
        out = PhoneLayout(fmt, time=0)
        for prefix, grav in (('linear acceleration', False), ('acceleration', True)):
            cols = {a: _find(header, f'{prefix} {a} (m/s^2)', f'{prefix} {a} (m/s²)') for a in 'xyz'}
            if any(c is not None for c in cols.values()):
                out.axes = {a: (c, 1.0) for a, c in cols.items() if c is not None}
                out.gravity_included = grav
                return out
        one = _find(
            header,
            'acceleration (m/s²)',
            'acceleration (m/s^2)',
            'linear acceleration (m/s^2)',
            'linear acceleration (m/s²)',
        )
        if one is not None:
            out.axes = {'z': (one, 1.0)}
            out.notes.append(
                'phyphox single-axis export: its acceleration column is taken as the vertical '
                'axis z; x and y are absent'
            )
            return out
        msg = f'{path}: phyphox export without an acceleration column'
        raise RecordingError(msg, detail=f'columns: {", ".join(header)}')
    if fmt == 'science_journal':
        out = PhoneLayout(fmt, time=0, time_scale=1e-3, gravity_included=True, fill=True)
        for a in 'xyz':
            c = _find(header, f'acc{a}')
            if c is not None:
                out.axes[a] = (c, 1.0)
        if not out.axes:
            msg = (
                f'{path}: Science Journal export without AccX/AccY/AccZ columns '
                '(LinearAccelerometerSensor is a magnitude, not an axis)'
            )
            raise RecordingError(msg)
        return out
    if fmt == 'physics_toolbox':
        out = PhoneLayout(fmt, time=0)
        bare = [_unit_free(h)[0].lower() for h in header]
        for names, scale, grav in ((('gfx', 'gfy', 'gfz'), G0, True), (('ax', 'ay', 'az'), 1.0, False)):
            cols = {a: (bare.index(n) if n in bare else None) for a, n in zip('xyz', names)}
            if any(c is not None for c in cols.values()):
                out.axes = {a: (c, scale) for a, c in cols.items() if c is not None}
                out.gravity_included = grav
                break
        if not out.axes:
            msg = f'{path}: Physics Toolbox export without gFx/gFy/gFz or ax/ay/az columns'
            raise RecordingError(msg)
        out.fill = True  # multi-record exports interleave sensors row by row
        return out
    if fmt == 'sensorlog':
        t = _find(header, 'accelerometertimestamp_sincereboot(s)')
        out = PhoneLayout(fmt, time=t, gravity_included=True)
        cols = {a: _find(header, f'accelerometeracceleration{a}(g)') for a in 'xyz'}
        if not any(c is not None for c in cols.values()):
            cols = {a: _find(header, f'motionuseracceleration{a}(g)') for a in 'xyz'}
            out.gravity_included = False
            out.time = _find(header, 'motiontimestamp_sincereboot(s)')
        out.axes = {a: (c, -G0) for a, c in cols.items() if c is not None}
        if not out.axes or out.time is None:
            msg = f'{path}: SensorLog export without accelerometer columns and their timestamp'
            raise RecordingError(msg)
        out.notes.append('SensorLog (iOS) axes multiplied by -9.80665: z reads +g at rest face up')
        return out
    msg = f'unknown phone format {fmt!r}'
    raise UnsupportedFormatError(msg)


__all__ = ['FORMATS', 'G0', 'PhoneLayout', 'detect_phone', 'layout', 'which']
