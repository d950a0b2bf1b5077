"""A recording's lift and date: from its path, or from its metadata and clock."""

from __future__ import annotations

import contextlib
import datetime as dt
import re
from pathlib import Path
from typing import Any

from hsehv_analysis.fleet.discovery import FileEntry

#: Source clocks at or after this are absolute (UNIX time): 2001-09-09 [s].
ABSOLUTE_CLOCK_S = 1.0e9


ABSOLUTE_CLOCK_MAX_S = 4.1e9


METADATA_LIFT_KEYS = ('lift_id', 'lift', 'elevator_id')


METADATA_START_KEYS = ('start_time', 'recording_start')


_DATE_RE = re.compile(
    r'(?<!\d)(?P<y>(?:19|20)\d\d)-?(?P<m>[01]\d)-?(?P<d>[0-3]\d)'
    r'(?:[T_ .-]?(?P<H>[0-2]\d)[-:.]?(?P<M>[0-5]\d)(?:[-:.]?(?P<S>[0-5]\d))?)?(?!\d)',
)


def lift_from_path(entry: FileEntry, level: int = 1) -> str | None:
    """Lift id from the folder layout: the ``level``-th folder below the root (0: the root itself)."""
    path, root = Path(entry.path), Path(entry.root)
    if level == 0:
        return root.name or None
    try:
        parts = path.relative_to(root).parts[:-1]
    except ValueError:
        return None
    return parts[level - 1] if len(parts) >= level else None


def date_from_path(entry: FileEntry) -> dt.datetime | None:
    """The date (and time of day, when given) in the deepest folder or file name below the root that
    holds one (``2024-03-15``, ``20240315``, ``2024-03-15T10-30-00``...), taken as UTC."""
    path, root = Path(entry.path), Path(entry.root)
    try:
        parts = path.relative_to(root).parts
    except ValueError:
        parts = (path.name,)
    for part in reversed(parts):
        for m in reversed(list(_DATE_RE.finditer(part))):
            try:
                return dt.datetime(
                    int(m['y']),
                    int(m['m']),
                    int(m['d']),
                    int(m['H'] or 0),
                    int(m['M'] or 0),
                    int(m['S'] or 0),
                    tzinfo=dt.UTC,
                )
            except ValueError:
                continue
    return None


def file_metadata(path: str) -> dict[str, Any]:
    """Lift id and recording start from the file's own metadata, when it has them.

    rosbag2 folders: ``custom_data`` of metadata.yaml (``lift_id``; ``start_time`` ISO 8601) and the
    bag's ``starting_time`` (log clock, wall time) when absolute. CSV: ``# lift_id: ...`` and
    ``# start_time: ...`` comment lines before the header.
    """
    p = Path(path)
    out: dict[str, Any] = {'lift_id': None, 'recording_start': None, 'recording_start_source': None}
    custom: dict[str, Any] = {}
    if p.is_dir():
        import yaml

        try:
            text = (p / 'metadata.yaml').read_text(encoding='utf-8')
            info = yaml.safe_load(text)['rosbag2_bagfile_information']
        except Exception:  # the analysis reports an unreadable bag itself
            return out
        if not isinstance(info, dict):
            return out
        custom = info.get('custom_data') if isinstance(info.get('custom_data'), dict) else {}
        start = info.get('starting_time')
        ns = start.get('nanoseconds_since_epoch') if isinstance(start, dict) else None
        if isinstance(ns, int) and ABSOLUTE_CLOCK_S <= ns * 1e-9 <= ABSOLUTE_CLOCK_MAX_S:
            out['recording_start'] = dt.datetime.fromtimestamp(ns * 1e-9, tz=dt.UTC)
            out['recording_start_source'] = 'bag starting_time'
    elif p.suffix.lower() in ('.csv', '.tsv'):
        with contextlib.suppress(OSError, UnicodeDecodeError), p.open(encoding='utf-8') as f:
            for _, line in zip(range(50), f):
                if not line.lstrip().startswith('#'):
                    break
                m = re.match(r'\s*#\s*([A-Za-z_]+)\s*[:=]\s*(.*?)\s*$', line)
                if m:
                    custom[m.group(1).lower()] = m.group(2)
    for key in METADATA_LIFT_KEYS:
        if str(custom.get(key) or '').strip():
            out['lift_id'] = str(custom[key]).strip()
            break
    for key in METADATA_START_KEYS:
        if custom.get(key):
            with contextlib.suppress(ValueError, TypeError):
                when = dt.datetime.fromisoformat(str(custom[key]))
                out['recording_start'] = when.replace(tzinfo=when.tzinfo or dt.UTC).astimezone(dt.UTC)
                out['recording_start_source'] = f'metadata {key}'
                break
    return out
