"""Fleet analysis: every recording under some folders, analysed on a Dask cluster, into one table.

``python -m hsehv_analysis fleet DIR... --out TABLE [--workers N | --scheduler ADDRESS]``

* :func:`find_recordings` walks the folders: a folder with ``metadata.yaml`` is one bag, every other
  file the analyser recognises (MCAP, sqlite3, EVIMP1, CSV) is one recording.
* :func:`analyse_file` is the task one worker runs for one file: the library's analysis of every run,
  flattened to table rows (SI units, units in the column names), or one row with the file's one-line
  error. It never raises for a bad file.
* :func:`run_fleet` schedules the files on a Dask client (or runs them in this process), appends each
  finished file to a journal next to the table, and merges everything into the table at the end.
  A worker that dies mid-file loses nothing: the scheduler retries the file on another worker; a file
  that kills ``allowed-failures + 1`` workers comes back as ``KilledWorker`` and is reported failed.
* A re-run with the same table skips files already done (same path, size and mtime), unless forced.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import datetime as dt
import hashlib
import json
import math
import os
import re
import sys
import time
import uuid
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hsehv_analysis.errors import AnalysisError, RecordingError, UnsupportedFormatError, describe
from hsehv_analysis.iso.analysis import AnalysisOptions, RunResult
from hsehv_analysis.iso.boundaries import MODES, BoundaryOptions
from hsehv_analysis.recordings.files import FileOptions, FileResult, analyse_path
from hsehv_analysis.recordings.sources import SourceOptions, detect_format
from hsehv_core.cliargs import EXIT_BAD_INPUT, OneLineParser, add_cluster_arguments
from hsehv_core.cluster import dask_client
from hsehv_core.jsonable import finite_or_none as _num, jsonable
from hsehv_core.progress import Progress
from hsehv_core.tables import table_format, write_arrow_table

TABLE_SUFFIXES = ('.parquet', '.pq', '.csv')
#: Suffixes that name a recording even when the file cannot be recognised (an empty .csv is a
#: failed recording, an empty notes.txt is not a recording).
RECORDING_SUFFIXES = ('.mcap', '.db3', '.csv', '.tsv', '.bag')
#: Source clocks at or after this are absolute (UNIX time): 2001-09-09 [s].
ABSOLUTE_CLOCK_S = 1.0e9
ABSOLUTE_CLOCK_MAX_S = 4.1e9
METADATA_LIFT_KEYS = ('lift_id', 'lift', 'elevator_id')
METADATA_START_KEYS = ('start_time', 'recording_start')

_DATE_RE = re.compile(
    r'(?<!\d)(?P<y>(?:19|20)\d\d)-?(?P<m>[01]\d)-?(?P<d>[0-3]\d)'
    r'(?:[T_ .-]?(?P<H>[0-2]\d)[-:.]?(?P<M>[0-5]\d)(?:[-:.]?(?P<S>[0-5]\d))?)?(?!\d)',
)


# ---------------------------------------------------------------------------------------------
# The table


def _schema():
    import pyarrow as pa

    ts = pa.timestamp('us', tz='UTC')
    f64, i64, s = pa.float64(), pa.int64(), pa.string()
    cols = [
        ('status', s), ('file', s), ('file_size_bytes', i64), ('file_mtime_ns', i64), ('format', s),
        ('topic', s), ('frame', s), ('lift_id', s), ('lift_id_source', s), ('run', i64), ('direction', s),
        ('run_start_utc', ts), ('recording_start_utc', ts), ('recording_start_source', s),
        ('sample_rate_hz', f64), ('boundary_mode', s),
        ('t0_s', f64), ('t1_s', f64), ('t2_s', f64), ('t3_s', f64),
    ]
    for axis in 'xyz':
        cols += [(f'{axis}_max_pkpk_m_s2', f64), (f'{axis}_a95_m_s2', f64), (f'{axis}_n', i64),
                 (f'{axis}_max_pkpk_spread', f64), (f'{axis}_a95_spread', f64)]
    cols += [
        ('v_max_m_s', f64), ('v95_m_s', f64), ('a_max_m_s2', f64), ('a95_m_s2', f64),
        ('d_max_m_s2', f64), ('d95_m_s2', f64), ('jerk_max_m_s3', f64), ('distance_m', f64),
        ('duration_s', f64), ('lpa_max_dba', f64), ('lpa_eq_dba', f64),
        ('limit_preset', s), ('limits_pass', pa.bool_()), ('limits_failed', s),
        ('complete', pa.bool_()), ('samples_expected', i64), ('samples_missing', i64),
        ('samples_dropped', i64), ('warnings', s), ('error', s), ('diagnostics', s), ('analysis_s', f64),
    ]
    return pa.schema(cols)


def columns() -> list[str]:
    """Column names of the fleet table, in order."""
    return list(_schema().names)


#: Metrics of a run row (SI units), in the order reports show them.
METRICS = (
    'x_max_pkpk_m_s2', 'y_max_pkpk_m_s2', 'z_max_pkpk_m_s2', 'x_a95_m_s2', 'y_a95_m_s2', 'z_a95_m_s2',
    'v_max_m_s', 'a_max_m_s2', 'd_max_m_s2', 'jerk_max_m_s3', 'distance_m', 'duration_s', 'lpa_max_dba',
)
TIMESTAMP_COLUMNS = ('run_start_utc', 'recording_start_utc')
SEP = ' | '
"""Separator of the warnings of one run in the ``warnings`` column."""


def write_table(rows: Sequence[dict[str, Any]], path: Path | str) -> None:
    """Write rows atomically to Parquet or CSV (by the extension); missing columns are null."""
    import pyarrow as pa

    schema = _schema()
    data = {name: [jsonable(r.get(name)) for r in rows] for name in schema.names}
    table = pa.table({f.name: pa.array(data[f.name], type=f.type) for f in schema}, schema=schema)
    write_arrow_table(table, path)


def read_table(path: Path | str) -> list[dict[str, Any]]:
    """Read a fleet table written by :func:`write_table` back into rows."""
    path = Path(path)
    schema = _schema()
    if table_format(path) == 'parquet':
        import pyarrow.parquet as pq

        table = pq.read_table(path)
    else:
        import pyarrow.csv as pacsv

        table = pacsv.read_csv(path, convert_options=pacsv.ConvertOptions(
            column_types=schema, strings_can_be_null=True, quoted_strings_can_be_null=False))
    needed = ('status', 'file', 'file_size_bytes', 'file_mtime_ns')
    missing = [n for n in needed if n not in table.column_names]
    if missing:
        msg = f'{path}: not a fleet table (no column {", ".join(missing)})'
        raise ValueError(msg)
    return table.to_pylist()


def _jsonable(value: Any) -> Any:
    if isinstance(value, dt.datetime):
        return value.isoformat()
    return jsonable(value)


# ---------------------------------------------------------------------------------------------
# Finding recordings


@dataclass(frozen=True)
class FileEntry:
    """One recording found under a root folder."""

    path: str
    """Absolute path (a bag folder for rosbag2 folders)."""
    root: str
    """The folder it was found under (as given, absolute)."""
    size: int
    """Bytes (a bag folder: the sum of its files)."""
    mtime_ns: int
    """Modification time [ns] (a bag folder: the newest of its files)."""

    @property
    def key(self) -> tuple[str, int, int]:
        """What a re-run compares to decide that a file is already done."""
        return (self.path, self.size, self.mtime_ns)


def _stat_entry(path: Path, root: Path) -> FileEntry:
    if path.is_dir():
        size, mtime = 0, path.stat().st_mtime_ns
        for f in path.iterdir():
            if f.is_file():
                st = f.stat()
                size += st.st_size
                mtime = max(mtime, st.st_mtime_ns)
    else:
        st = path.stat()
        size, mtime = st.st_size, st.st_mtime_ns
    return FileEntry(str(path), str(root), int(size), int(mtime))


def is_recording(path: Path) -> bool:
    """True if the analyser would read this file or folder as a recording (by format, not content).

    Text that is neither EVIMP1 nor a phone-app export counts only with a .csv or .tsv name (a plain
    .txt is read as CSV when named on the command line, but a folder's notes.txt is not a recording).
    """
    if path.is_dir():
        return (path / 'metadata.yaml').is_file()
    if not path.is_file():
        return False
    try:
        fmt = detect_format(path)
    except UnsupportedFormatError:
        return False
    except RecordingError:
        return path.suffix.lower() in RECORDING_SUFFIXES
    return fmt != 'csv' or path.suffix.lower() in ('.csv', '.tsv')


def find_recordings(roots: Iterable[Path | str], *, exclude: Iterable[Path | str] = ()) -> list[FileEntry]:
    """Every recording under the roots (files named directly are taken as they are), sorted by path.

    A folder holding ``metadata.yaml`` is one rosbag2 bag and is not entered; hidden entries (names
    starting with ".") are skipped; folders are entered once even through symbolic links.
    """
    skip = {Path(p).resolve() for p in exclude}
    found: dict[str, FileEntry] = {}
    for root_arg in roots:
        root = Path(os.path.abspath(root_arg))  # absolute, without '..' (symbolic links kept)
        if not root.exists():
            msg = f'{root_arg}: no such file or directory'
            raise FileNotFoundError(msg)
        if root.is_file() or (root / 'metadata.yaml').is_file():
            found.setdefault(str(root), _stat_entry(root, root.parent))
            continue
        seen: set[Path] = set()
        for entry in _walk(root, seen, skip):
            found.setdefault(str(entry), _stat_entry(entry, root))
    return [found[k] for k in sorted(found)]


def _walk(folder: Path, seen: set[Path], skip: set[Path]) -> Iterator[Path]:
    real = folder.resolve()
    if real in seen:
        return
    seen.add(real)
    try:
        children = sorted(folder.iterdir())
    except OSError:
        return
    for child in children:
        if child.name.startswith('.') or child.resolve() in skip:
            continue
        if child.is_dir():
            if (child / 'metadata.yaml').is_file():
                yield child
            else:
                yield from _walk(child, seen, skip)
        elif is_recording(child):
            yield child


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
                return dt.datetime(int(m['y']), int(m['m']), int(m['d']), int(m['H'] or 0), int(m['M'] or 0),
                                   int(m['S'] or 0), tzinfo=dt.UTC)
            except ValueError:
                continue
    return None


# ---------------------------------------------------------------------------------------------
# One file (runs on a worker)


@dataclass
class FleetOptions:
    """How every file of a fleet is analysed."""

    analysis: AnalysisOptions = field(default_factory=AnalysisOptions)
    source: SourceOptions = field(default_factory=SourceOptions)
    diagnose: bool = False


def analyse_one(path: str, options: FleetOptions) -> FileResult:
    """Every stream and run of one recording, analysed by the library as ``python -m hsehv_analysis
    FILE`` does (:func:`hsehv_analysis.recordings.files.analyse_path`).

    Raises the library's errors (AnalysisError, one line) for a file that cannot be analysed,
    NoRunError when no stream holds a run.
    """
    return analyse_path(path, options=FileOptions(analysis=options.analysis, source=options.source))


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
        except Exception:  # noqa: BLE001 - the analysis reports an unreadable bag itself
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


def run_row(run: RunResult) -> dict[str, Any]:
    """The table row of one run (SI units; absent axes and phases, and non-finite values, are null)."""
    b, m = run.boundaries, run.motion
    row: dict[str, Any] = {
        'status': 'ok', 'topic': run.topic or None, 'frame': run.frame or None, 'run': int(run.index),
        'direction': 'up' if m.direction > 0 else 'down',
        'sample_rate_hz': _num(run.sample_rate), 'boundary_mode': b.mode,
    }
    row.update({f't{i}_s': _num(b.times[i]) for i in range(4)})
    spread = run.sensitivity.spread if run.sensitivity is not None else {}
    for axis, res in run.vibration.items():
        present = getattr(res, 'present', True)
        row[f'{axis}_max_pkpk_m_s2'] = _num(res.pp.max_pkpk) if present else None
        row[f'{axis}_a95_m_s2'] = _num(res.pp.a95) if present else None
        row[f'{axis}_n'] = int(res.pp.n) if present else None
        row[f'{axis}_max_pkpk_spread'] = _num(spread.get(axis, {}).get('max_pkpk'))
        row[f'{axis}_a95_spread'] = _num(spread.get(axis, {}).get('a95'))
    row.update(
        v_max_m_s=_num(m.v_max), v95_m_s=_num(m.v95), a_max_m_s2=_num(m.a_max), a95_m_s2=_num(m.a95),
        d_max_m_s2=_num(m.d_max), d95_m_s2=_num(m.d95), jerk_max_m_s3=_num(m.jerk_max),
        distance_m=_num(m.distance), duration_s=_num(m.duration),
        lpa_max_dba=_num(run.sound.lpa_max) if run.sound else None,
        lpa_eq_dba=_num(run.sound.lpa_eq) if run.sound else None,
        limit_preset=run.limit_preset or None,
        limits_pass=all(v.passed for v in run.verdicts) if run.verdicts else None,
        limits_failed=', '.join(v.metric for v in run.verdicts if not v.passed) or None,
        complete=bool(run.complete), samples_expected=int(run.samples_expected),
        samples_missing=int(run.samples_missing), samples_dropped=int(run.samples_dropped),
        warnings=SEP.join(run.warnings) or None,
    )
    start = run.origin + b.times[0]
    if math.isfinite(start) and ABSOLUTE_CLOCK_S <= start <= ABSOLUTE_CLOCK_MAX_S:
        row['run_start_utc'] = dt.datetime.fromtimestamp(start, tz=dt.UTC)
    return row


def one_line(err: BaseException, path: str = '') -> str:
    """A one-line message for a file's error, without the path (the table has it) and without a
    traceback; errors that are not the library's own say "internal error"."""
    text = describe(err).strip().splitlines()[0] if str(err).strip() else ''
    if path and text.startswith(f'{path}: '):
        text = text[len(path) + 2:]
    if isinstance(err, AnalysisError):
        return text or type(err).__name__
    if isinstance(err, MemoryError):
        return 'out of memory while analysing this file'
    return f'internal error ({type(err).__name__}{": " + text[:300] if text else ""})'


def _diagnostics(run: RunResult) -> str:
    """The diagnose module's result for one run, as JSON (``diagnose_run`` then
    ``run_diagnostics_to_dict``, the module's own JSON form without the traces)."""
    from hsehv_analysis.diagnosis import diagnose  # type: ignore[attr-defined]

    run_fn = getattr(diagnose, 'diagnose_run', None)
    to_dict = getattr(diagnose, 'run_diagnostics_to_dict', None)
    if run_fn is None or to_dict is None:
        msg = 'hsehv_analysis.diagnosis.diagnose has no diagnose_run and run_diagnostics_to_dict'
        raise AnalysisError(msg)
    return json.dumps(to_dict(run_fn(run)), default=_json_default, allow_nan=False)


def _json_default(value: Any) -> Any:
    import numpy as np

    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return str(value)


def analyse_file(path: str, options: FleetOptions | None = None) -> dict[str, Any]:
    """Analyse one recording; return ``{'file', 'format', 'rows', 'error', 'meta', 'seconds'}``.

    The task a worker runs. ``rows`` holds one row per run; ``error`` is the file's one-line error
    (then ``rows`` is empty). Never raises for a bad or hostile file.
    """
    options = options or FleetOptions()
    t0 = time.perf_counter()
    out: dict[str, Any] = {'file': path, 'format': None, 'rows': [], 'error': None, 'meta': {},
                           'seconds': 0.0}
    try:
        out['meta'] = file_metadata(path)
        analysis = options.analysis
        if options.diagnose and not analysis.keep_traces:
            analysis = dataclasses.replace(analysis, keep_traces=True)
        res = analyse_one(path, FleetOptions(analysis, options.source, options.diagnose))
        out['format'] = res.format
        rows = []
        for stream in res.streams:
            if stream.error and not stream.runs:
                rows.append({'status': 'no_run', 'topic': stream.topic or None, 'frame': stream.frame or None,
                             'error': stream.error})
            for run in stream.runs:
                row = run_row(run)
                if options.diagnose:
                    row['diagnostics'] = _diagnostics(run)
                run.traces = None
                rows.append(row)
        out['rows'] = rows
    except Exception as err:  # noqa: BLE001 - every file gets its result or its one-line error
        out['error'] = one_line(err, path)
        out['rows'] = []
    out['seconds'] = time.perf_counter() - t0
    return out


def worker_check(paths: Sequence[str]) -> dict[str, Any]:
    """Run on every worker before the fleet: what it runs and which of ``paths`` it can see."""
    import numpy
    import rosbags

    import hsehv_analysis

    return {
        'python': sys.version.split()[0], 'hsehv_analysis': str(Path(hsehv_analysis.__file__).parent),
        'numpy': numpy.__version__, 'rosbags': getattr(rosbags, '__version__', '?'),
        'missing': [p for p in paths if not os.path.exists(p)],
    }


# ---------------------------------------------------------------------------------------------
# The fleet


@dataclass
class FleetSummary:
    """What a fleet run did."""

    files: int = 0
    """Recordings found."""
    skipped: int = 0
    """Already in the table (same path, size and mtime)."""
    analysed: int = 0
    runs: int = 0
    incomplete_runs: int = 0
    failed: int = 0
    """Files of this run that failed."""
    killed: int = 0
    """Of them, files that killed workers (KilledWorker)."""
    failed_in_table: int = 0
    wall_s: float = 0.0
    interrupted: bool = False

    def lines(self) -> list[str]:
        """Human-readable summary."""
        rate = self.analysed / self.wall_s if self.wall_s > 0 else 0.0
        out = [
            (f'files      {self.files} found, {self.skipped} already done, {self.analysed} analysed '
             f'({rate:.1f} files/s)'),
            f'runs       {self.runs} ({self.incomplete_runs} incomplete)',
            (f'failures   {self.failed} files ({self.killed} killed workers); '
             f'{self.failed_in_table} in the table'),
            f'time       {self.wall_s:.1f} s',
        ]
        if self.interrupted:
            out.append('interrupted: the files done so far are in the table; run again to finish')
        return out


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
        'file': entry.path, 'file_size_bytes': entry.size, 'file_mtime_ns': entry.mtime_ns,
        'format': result.get('format'), 'lift_id': lift, 'lift_id_source': lift_src,
        'recording_start_utc': start, 'recording_start_source': start_src,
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


def plan_fleet(roots: Sequence[Path | str], table: Path | str, *, force: bool = False,
               retry_failed: bool = False, exclude: Iterable[Path | str] = ()) -> FleetPlan:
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
    todo = [e for e in entries
            if force or e.key not in done or (retry_failed and done[e.key] == 'failed')]
    redo = {e.path for e in todo}
    return FleetPlan(table, entries, todo, [r for r in previous if r['file'] not in redo])


def run_fleet(
    roots: Sequence[Path | str] | FleetPlan,
    table: Path | str | None = None,
    *,
    options: FleetOptions | None = None,
    client: Any = None,
    force: bool = False,
    retry_failed: bool = False,
    lift_level: int = 1,
    progress: bool = True,
    task: Callable[[str, FleetOptions], dict[str, Any]] | None = None,
    exclude: Iterable[Path | str] = (),
    batch: int | None = None,
) -> tuple[FleetSummary, list[dict[str, Any]]]:
    """Analyse every recording under ``roots`` into ``table``; return the summary and all table rows.

    ``roots`` may be a :class:`FleetPlan` from :func:`plan_fleet` instead (then ``table``, ``force``,
    ``retry_failed`` and ``exclude`` are the plan's). ``client``: a ``distributed.Client`` (None:
    analyse in this process, one file after the other). ``task``: the per-file function (default
    :func:`analyse_file`; the workers must be able to import it). Each finished file is appended to
    ``TABLE.journal.jsonl`` at once; the table is written at the end (also after Ctrl-C or a lost
    scheduler), then the journal is removed. ``batch``: files per cluster task (None: enough tasks
    for 8 per worker, at most :data:`MAX_BATCH` files each; Dask's cost per task is paid once per
    batch). A batch whose worker dies is retried elsewhere; one that kills workers repeatedly (or
    raises) is split into single files, so that only the file at fault is reported failed.
    """
    t0 = time.perf_counter()
    if isinstance(roots, FleetPlan):
        plan = roots
    else:
        if table is None:
            msg = 'run_fleet needs a table'
            raise ValueError(msg)
        plan = plan_fleet(roots, table, force=force, retry_failed=retry_failed, exclude=exclude)
    options = options or FleetOptions()
    task = task or analyse_file
    journal_path = _journal_path(plan.table)
    summary = FleetSummary(files=len(plan.entries), skipped=len(plan.entries) - len(plan.todo))
    new_rows: list[dict[str, Any]] = []
    bar = Progress(len(plan.todo), enabled=progress)
    with journal_path.open('a', encoding='utf-8') as journal:

        def finish(entry: FileEntry, result: dict[str, Any], killed: bool = False) -> None:
            rows = _file_rows(entry, result, lift_level)
            journal.write(json.dumps({'file': entry.path, 'rows': [{k: _jsonable(v) for k, v in r.items()}
                                                                    for r in rows]}) + '\n')
            journal.flush()
            new_rows.extend(rows)
            failed = rows[0]['status'] == 'failed'
            summary.analysed += 1
            summary.failed += int(failed)
            summary.killed += int(killed)
            ok = [r for r in rows if r['status'] == 'ok']
            summary.runs += len(ok)
            summary.incomplete_runs += sum(1 for r in ok if not r['complete'])
            bar.update(failed)

        try:
            if client is None:
                for e in plan.todo:
                    finish(e, task(e.path, options))
            else:
                _run_on_cluster(client, plan.todo, options, task, finish, batch)
        except KeyboardInterrupt:
            summary.interrupted = True
        finally:
            rows = plan.kept + new_rows
            rows.sort(key=_row_order)
            write_table(rows, plan.table)
    journal_path.unlink(missing_ok=True)
    summary.failed_in_table = len({r['file'] for r in rows if r['status'] == 'failed'})
    summary.wall_s = time.perf_counter() - t0
    return summary, rows


MAX_BATCH = 16
"""Most files in one cluster task (see :func:`run_fleet`)."""


def _batch_size(client: Any, n_files: int) -> int:
    workers = max(1, len(client.scheduler_info().get('workers', {})))
    return max(1, min(MAX_BATCH, n_files // (8 * workers)))


def _run_batch(task: Callable[..., dict[str, Any]], paths: list[str], options: FleetOptions) -> list[Any]:
    """Run ``task`` on each file of a batch, on a worker; one result per file."""
    return [task(path, options) for path in paths]


def _run_on_cluster(client: Any, todo: list[FileEntry], options: FleetOptions,
                    task: Callable[..., dict[str, Any]], finish: Callable[..., None],
                    batch: int | None = None) -> None:
    from distributed import as_completed
    from distributed.scheduler import KilledWorker

    if not todo:
        return
    size = max(1, int(batch)) if batch is not None else _batch_size(client, len(todo))
    tag = uuid.uuid4().hex[:8]
    futures: dict[str, tuple[Any, list[FileEntry]]] = {}
    done = as_completed()

    def submit(entries: list[FileEntry]) -> None:
        digest = hashlib.sha1('\0'.join(e.path for e in entries).encode()).hexdigest()[:12]
        fut = client.submit(_run_batch, task, [e.path for e in entries], options,
                            key=f'hsehv-fleet-{tag}-{len(entries)}-{digest}', pure=False)
        futures[fut.key] = (fut, entries)
        done.add(fut)

    for i in range(0, len(todo), size):
        submit(todo[i:i + size])
    for fut in done:
        entries = futures.pop(fut.key)[1]
        if fut.status == 'finished':
            for entry, result in zip(entries, fut.result()):
                finish(entry, result)
        elif fut.status == 'cancelled':
            msg = f'the cluster cancelled {entries[0].path} (scheduler lost?); the files done so far are kept'
            raise RuntimeError(msg)
        else:
            err = fut.exception()
            if len(entries) > 1:
                for entry in entries:  # find the file that kills workers (or raised): each on its own
                    submit([entry])
            elif isinstance(err, KilledWorker):
                last = getattr(err.last_worker, 'address', err.last_worker)
                msg = (f'killed {err.allowed_failures + 1} workers (retried on another worker each time; '
                       f'last {last}): too big for a worker, or a crash in a library')
                finish(entries[0], {'error': msg}, killed=True)
            else:
                finish(entries[0], {'error': f'task failed on the cluster ({type(err).__name__}: '
                                             f'{str(err).splitlines()[0] if str(err) else ""})'})
        fut.release()


# ---------------------------------------------------------------------------------------------
# The cluster


def check_workers(client: Any, sample: Sequence[str]) -> list[str]:
    """Ask every worker what it runs; return warnings (workers that cannot see the files).

    Raises RuntimeError with one line when a worker cannot import hsehv_analysis.
    """
    try:
        info = client.run(worker_check, list(sample))
    except Exception as err:  # noqa: BLE001 - an import error on a worker comes back as anything
        msg = (f'the workers cannot run hsehv_analysis ({type(err).__name__}: '
               f'{str(err).splitlines()[0] if str(err) else ""}); install it on every worker (docs/fleet.md)')
        raise RuntimeError(msg) from None
    if not info:
        msg = 'the cluster has no worker'
        raise RuntimeError(msg)
    return [f'worker {addr} cannot see {len(i["missing"])} of {len(sample)} sample files '
            f'(e.g. {i["missing"][0]}): workers need the same paths (a shared file system)'
            for addr, i in info.items() if i['missing']]


# ---------------------------------------------------------------------------------------------
# Command line


def parser() -> argparse.ArgumentParser:
    """Return the argument parser of ``python -m hsehv_analysis fleet``."""
    p = OneLineParser(
        prog='python -m hsehv_analysis fleet',
        description='Analyse every recording under the folders on a Dask cluster into one table.')
    p.add_argument('dirs', nargs='+', metavar='DIR', help='folders to search (or single recordings)')
    p.add_argument('--out', required=True, metavar='TABLE', help='the table: .parquet/.pq or .csv')
    add_cluster_arguments(p)
    p.add_argument('--memory-limit', default='auto',
                   help='per local worker, e.g. 2GiB (default: a share of the RAM)')
    p.add_argument('--allowed-failures', type=int, metavar='K',
                   help='local cluster: a file is failed after killing K + 1 workers (default: Dask, 3)')
    p.add_argument('--force', action='store_true', help='analyse every file again')
    p.add_argument('--retry-failed', action='store_true', help='analyse the files that failed before again')
    p.add_argument('--lift-level', type=int, default=1, metavar='L',
                   help='lift id = the L-th folder below DIR (0: DIR itself), unless the file names it')
    p.add_argument('--report', metavar='DIR', help='write the fleet report (figures, report.md) into DIR')
    p.add_argument('--report-metric', default='y_max_pkpk_m_s2', choices=METRICS,
                   help='the metric the report ranks lifts by and plots against date')
    p.add_argument('--diagnose', action='store_true', help="add the diagnose module's result of each run")
    p.add_argument('--quiet', action='store_true', help='no progress bar')
    p.add_argument('--topic', help='acceleration topic in bags (default: the first found)')
    p.add_argument('--sound-topic', help='sound-level topic in bags (std_msgs/Float64, dB(A))')
    p.add_argument('--boundaries', default='velocity_plateau', choices=MODES[:-1], help='boundary mode')
    p.add_argument('--fraction', type=float, default=0.95, help='velocity_plateau: fraction of v_max')
    p.add_argument('--limits', help='limit preset (oem_app, gb_t_10058, paper) or a YAML file')
    p.add_argument('--axes', default='x,y,z', help='source axes for X,Y,Z with signs, e.g. "-y,x,z"')
    p.add_argument('--gravity', default='auto', help='auto, none, or a value [m/s^2] to subtract from z')
    p.add_argument('--stamp', default='header', choices=('header', 'log'), help='bag time source')
    return p


def _check_output(path: Path, what: str, *, directory: bool) -> None:
    if directory:
        if path.exists() and not path.is_dir():
            msg = f'{what} {path}: exists and is not a folder'
            raise ValueError(msg)
        parent = path if path.exists() else path.parent
    else:
        if path.exists() and not path.is_file():
            msg = f'{what} {path}: exists and is not a regular file'
            raise ValueError(msg)
        parent = path.parent
    if not parent.is_dir() or not os.access(parent, os.W_OK):
        msg = f'{what} {path}: folder {parent} does not exist or is not writable'
        raise ValueError(msg)


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``python -m hsehv_analysis fleet``; 0 when every file gave its runs, 2 on bad input or
    when a file in the table failed (the summary says how many)."""
    args = parser().parse_args(argv)
    prog = 'hsehv_analysis fleet'
    try:
        table = Path(args.out)
        table_format(table)
        _check_output(table, 'table', directory=False)
        if args.report:
            _check_output(Path(args.report), 'report', directory=True)
        if args.workers is not None and args.workers < 0:
            raise ValueError(f'--workers must be >= 0, got {args.workers}')
        if args.allowed_failures is not None and args.allowed_failures < 0:
            raise ValueError(f'--allowed-failures must be >= 0, got {args.allowed_failures}')
        if args.lift_level < 0:
            raise ValueError(f'--lift-level must be >= 0, got {args.lift_level}')
        if args.diagnose:
            import importlib.util

            if importlib.util.find_spec('hsehv_analysis.diagnosis.diagnose') is None:
                raise ValueError('--diagnose needs hsehv_analysis.diagnosis.diagnose, '
                                 'which this installation does not have')
        for d in args.dirs:
            if not Path(d).exists():
                raise ValueError(f'{d}: no such file or directory')
        options = FleetOptions(
            analysis=AnalysisOptions(boundaries=BoundaryOptions(mode=args.boundaries, fraction=args.fraction),
                                     limits=args.limits, gravity=args.gravity),
            source=SourceOptions(topic=args.topic, sound_topic=args.sound_topic, axes=args.axes,
                                 stamp=args.stamp),
            diagnose=args.diagnose,
        )
        from hsehv_analysis.recordings.recording import parse_axes

        parse_axes(args.axes)
    except (ValueError, AnalysisError) as err:
        print(f'{prog}: error: {err}', file=sys.stderr)
        return EXIT_BAD_INPUT
    t0 = time.perf_counter()
    try:
        plan = plan_fleet(args.dirs, table, force=args.force, retry_failed=args.retry_failed,
                          exclude=[args.report] if args.report else ())
        cluster = (dask_client(args.scheduler, args.workers, memory_limit=args.memory_limit,
                               allowed_failures=args.allowed_failures, connect_timeout_s=args.connect_timeout)
                   if plan.todo else contextlib.nullcontext(None))
        with cluster as client:
            if client is not None:
                for w in check_workers(client, [e.path for e in plan.todo[:3]]):
                    print(f'{prog}: warning: {w}', file=sys.stderr)
            summary, rows = run_fleet(plan, options=options, client=client, lift_level=args.lift_level,
                                      progress=not args.quiet)
    except (ConnectionError, RuntimeError, ValueError, OSError) as err:
        print(f'{prog}: error: {err}', file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:  # before or after the files (during them, run_fleet keeps what is done)
        print(f'{prog}: interrupted', file=sys.stderr)
        return 130
    for line in summary.lines():
        print(line)
    print(f"total      {time.perf_counter() - t0:.1f} s (with the cluster's start and stop)")
    print(f'table      {table}')
    if args.report:
        from hsehv_analysis.fleet.report import write_report

        paths = write_report(rows, args.report, metric=args.report_metric)
        print(f'report     {", ".join(str(p) for p in paths)}')
    if summary.interrupted:
        return 130
    return EXIT_BAD_INPUT if summary.failed_in_table else 0


__all__ = [
    'FileEntry', 'FleetOptions', 'FleetPlan', 'FleetSummary', 'analyse_file', 'analyse_one',
    'file_metadata', 'find_recordings', 'main', 'plan_fleet', 'read_table',
    'run_fleet', 'run_row', 'write_table',
]
