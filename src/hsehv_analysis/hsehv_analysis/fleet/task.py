"""The task one worker runs for one file (:func:`analyse_file`): table rows, or the file's one-line error."""

from __future__ import annotations

import dataclasses
import datetime as dt
import json
import math
import os
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import hsehv_analysis
import hsehv_analysis.diagnosis.diagnose
from hsehv_analysis.errors import AnalysisError, describe
from hsehv_analysis.fleet.metadata import ABSOLUTE_CLOCK_MAX_S, ABSOLUTE_CLOCK_S, file_metadata
from hsehv_analysis.fleet.table import SEP
from hsehv_analysis.iso.analysis import AnalysisOptions, RunResult
from hsehv_analysis.recordings.files import FileOptions, FileResult, analyse_path
from hsehv_analysis.recordings.sources import SourceOptions
from hsehv_core.jsonable import finite_or_none as _num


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


def run_row(run: RunResult) -> dict[str, Any]:
    """The table row of one run (SI units; absent axes and phases, and non-finite values, are null)."""
    b, m = run.boundaries, run.motion
    row: dict[str, Any] = {
        'status': 'ok',
        'topic': run.topic or None,
        'frame': run.frame or None,
        'run': int(run.index),
        'direction': 'up' if m.direction > 0 else 'down',
        'sample_rate_hz': _num(run.sample_rate),
        'boundary_mode': b.mode,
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
        v_max_m_s=_num(m.v_max),
        v95_m_s=_num(m.v95),
        a_max_m_s2=_num(m.a_max),
        a95_m_s2=_num(m.a95),
        d_max_m_s2=_num(m.d_max),
        d95_m_s2=_num(m.d95),
        jerk_max_m_s3=_num(m.jerk_max),
        distance_m=_num(m.distance),
        duration_s=_num(m.duration),
        lpa_max_dba=_num(run.sound.lpa_max) if run.sound else None,
        lpa_eq_dba=_num(run.sound.lpa_eq) if run.sound else None,
        limit_preset=run.limit_preset or None,
        limits_pass=all(v.passed for v in run.verdicts) if run.verdicts else None,
        limits_failed=', '.join(v.metric for v in run.verdicts if not v.passed) or None,
        complete=bool(run.complete),
        samples_expected=int(run.samples_expected),
        samples_missing=int(run.samples_missing),
        samples_dropped=int(run.samples_dropped),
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
        text = text[len(path) + 2 :]
    if isinstance(err, AnalysisError):
        return text or type(err).__name__
    if isinstance(err, MemoryError):
        return 'out of memory while analysing this file'
    return f'internal error ({type(err).__name__}{": " + text[:300] if text else ""})'


def _diagnostics(run: RunResult) -> str:
    """The diagnose module's result for one run, as JSON (``diagnose_run`` then
    ``run_diagnostics_to_dict``, the module's own JSON form without the traces)."""
    diagnose = hsehv_analysis.diagnosis.diagnose  # looked up when called: a stand-in module may replace it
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
    out: dict[str, Any] = {
        'file': path,
        'format': None,
        'rows': [],
        'error': None,
        'meta': {},
        'seconds': 0.0,
    }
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
                rows.append(
                    {
                        'status': 'no_run',
                        'topic': stream.topic or None,
                        'frame': stream.frame or None,
                        'error': stream.error,
                    }
                )
            for run in stream.runs:
                row = run_row(run)
                if options.diagnose:
                    row['diagnostics'] = _diagnostics(run)
                run.traces = None
                rows.append(row)
        out['rows'] = rows
    except Exception as err:  # every file gets its result or its one-line error
        out['error'] = one_line(err, path)
        out['rows'] = []
    out['seconds'] = time.perf_counter() - t0
    return out


def worker_check(paths: Sequence[str]) -> dict[str, Any]:
    """Run on every worker before the fleet: what it runs and which of ``paths`` it can see."""
    import numpy
    import rosbags

    return {
        'python': sys.version.split()[0],
        'hsehv_analysis': str(Path(hsehv_analysis.__file__).parent),
        'numpy': numpy.__version__,
        'rosbags': getattr(rosbags, '__version__', '?'),
        'missing': [p for p in paths if not os.path.exists(p)],
    }
