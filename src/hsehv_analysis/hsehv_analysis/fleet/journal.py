"""The journal beside the table, and the resume: which files are done, which to do (:func:`plan_fleet`)."""

from __future__ import annotations

import datetime as dt
import json
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hsehv_analysis.fleet.discovery import FileEntry, find_recordings
from hsehv_analysis.fleet.metadata import date_from_path, lift_from_path
from hsehv_analysis.fleet.table import TIMESTAMP_COLUMNS, columns, read_table
from hsehv_core.jsonable import finite_or_none as _num
from hsehv_core.tables import table_format


def _journal_path(table: Path) -> Path:
    return table.with_name(table.name + '.journal.jsonl')


def _file_rows(entry: FileEntry, result: dict[str, Any], lift_level: int) -> list[dict[str, Any]]:
    meta = result.get('meta') or {}
    lift, lift_src = meta.get('lift_id'), 'metadata'
    if not lift:
        lift, lift_src = lift_from_path(entry, lift_level), 'folder'
    if not lift:
        lift_src = None
    start, start_src = meta.get('recording_start'), meta.get('recording_start_source')
    if start is None:
        start = date_from_path(entry)
        start_src = 'path' if start is not None else None
    common = {
        'file': entry.path,
        'file_size_bytes': entry.size,
        'file_mtime_ns': entry.mtime_ns,
        'format': result.get('format'),
        'lift_id': lift,
        'lift_id_source': lift_src,
        'recording_start_utc': start,
        'recording_start_source': start_src,
        'analysis_s': _num(result.get('seconds')),
    }
    names = columns()
    if result.get('error') or not result.get('rows'):
        rows = [{**common, 'status': 'failed', 'error': result.get('error') or 'no result'}]
    else:
        rows = [{**common, **row} for row in result['rows']]
    return [{name: r.get(name) for name in names} for r in rows]


def _row_order(row: dict[str, Any]) -> tuple[str, str, int]:
    return (row['file'], row.get('topic') or '', -1 if row.get('run') is None else int(row['run']))


def _load_previous(table: Path) -> list[dict[str, Any]]:
    rows = read_table(table) if table.exists() else []
    journal = _journal_path(table)
    if journal.exists():
        done = {}
        with journal.open(encoding='utf-8') as f:
            for line in f:
                try:
                    rec = json.loads(line)
                except json.JSONDecodeError:
                    break  # a line cut by a crash: that file is analysed again
                for row in rec['rows']:
                    for name in TIMESTAMP_COLUMNS:
                        if row.get(name):
                            row[name] = dt.datetime.fromisoformat(row[name])
                done[rec['file']] = rec['rows']
        rows = [r for r in rows if r['file'] not in done] + [r for v in done.values() for r in v]
    return rows


@dataclass
class FleetPlan:
    """What a fleet run will do: the recordings found, those to analyse, the table rows kept."""

    table: Path
    entries: list[FileEntry]
    todo: list[FileEntry]
    kept: list[dict[str, Any]]


def plan_fleet(
    roots: Sequence[Path | str],
    table: Path | str,
    *,
    force: bool = False,
    retry_failed: bool = False,
    exclude: Iterable[Path | str] = (),
) -> FleetPlan:
    """Find the recordings and read the table (and the journal of an interrupted run): a file already
    there with the same path, size and mtime is skipped unless ``force`` (or it failed and
    ``retry_failed``). Rows of files not found under ``roots`` are kept."""
    table = Path(table).absolute()
    table_format(table)
    entries = find_recordings(roots, exclude=[table, _journal_path(table), *exclude])
    previous = _load_previous(table)
    done: dict[tuple[str, int, int], str] = {}
    for r in previous:
        done[(r['file'], int(r['file_size_bytes']), int(r['file_mtime_ns']))] = r['status']
    todo = [e for e in entries if force or e.key not in done or (retry_failed and done[e.key] == 'failed')]
    redo = {e.path for e in todo}
    return FleetPlan(table, entries, todo, [r for r in previous if r['file'] not in redo])
