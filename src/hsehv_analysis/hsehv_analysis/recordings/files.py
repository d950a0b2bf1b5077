"""Analyse one input path (file or bag folder): the per-file work of the CLI and of fleet runners.

``analyse_path(path, options=FileOptions(...))`` opens the input, analyses every acceleration
stream it holds (each topic of a bag, or the whole of a file), run by run and in bounded memory,
and returns a :class:`FileResult`. Bad input raises a subclass of
:class:`hsehv_analysis.errors.AnalysisError` whose message is one line naming the path; callers
that process many files catch it per file (see ``__main__``)::

    from hsehv_analysis.errors import AnalysisError, describe
    from hsehv_analysis.recordings.files import FileOptions, analyse_path

    for path in paths:
        try:
            result = analyse_path(path, options=FileOptions())
        except AnalysisError as err:
            print(f'error: {describe(err)}')
        else:
            doc = result.to_dict()
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from hsehv_analysis.errors import AnalysisError, ConfigError, NoRunError, RecordingError
from hsehv_analysis.iso.analysis import AnalysisOptions, RunResult, analyse_segment, iter_runs
from hsehv_analysis.iso.boundaries import manual_segment
from hsehv_analysis.iso.report import check_output_dir, plot_run, run_to_dict
from hsehv_analysis.recordings.recording import Recording
from hsehv_analysis.recordings.sources import SourceOptions, Stream, open_streams


@dataclass
class FileOptions:
    """How to read and analyse one input."""

    analysis: AnalysisOptions = field(default_factory=AnalysisOptions)
    source: SourceOptions = field(default_factory=SourceOptions)
    start: float | None = None
    """Analyse only samples from this time on [s from the source's first sample]."""
    end: float | None = None
    """Analyse only samples up to this time [s from the source's first sample]."""
    plot_dir: Path | str | None = None
    """Write one PNG and PDF figure per run here (None: no figures)."""

    def __post_init__(self) -> None:
        """Validate the crop window."""
        for name in ('start', 'end'):
            v = getattr(self, name)
            if v is not None and not (isinstance(v, (int, float)) and math.isfinite(v) and 0 <= v < 1e9):
                msg = f'--{name} must be a time in [0, 1e9) s from the first sample, got {v}'
                raise ConfigError(msg)
        if self.start is not None and self.end is not None and self.end <= self.start:
            msg = f'--end ({self.end} s) must be after --start ({self.start} s)'
            raise ConfigError(msg)
        if self.plot_dir is not None:
            check_output_dir(self.plot_dir)


@dataclass
class StreamResult:
    """Results of one stream: a bag topic, or a whole file."""

    topic: str
    frame: str
    msgtype: str
    runs: list[RunResult]
    error: str | None = None
    """Why this stream gave no result (e.g. no run found), or None."""


@dataclass
class FileResult:
    """Results of one input path."""

    source: str
    format: str
    streams: list[StreamResult]
    plots: list[Path] = field(default_factory=list)

    @property
    def runs(self) -> list[RunResult]:
        """All runs of all streams."""
        return [r for s in self.streams for r in s.runs]

    def to_dict(self) -> dict[str, Any]:
        """Return a JSON-ready dict (runs as in hsehv_analysis.iso.report.run_to_dict)."""
        return {
            'source': self.source,
            'format': self.format,
            'error': None,
            'streams': [
                {
                    'topic': s.topic or None,
                    'frame': s.frame or None,
                    'msgtype': s.msgtype or None,
                    'error': s.error,
                    'runs': [run_to_dict(r) for r in s.runs],
                }
                for s in self.streams
            ],
            'plots': [str(p) for p in self.plots],
        }


def crop(
    chunks: Iterable[Recording], start: float | None, end: float | None, *, source: str = ''
) -> Iterator[Recording]:
    """Keep the samples between start and end [s from the source's first sample]; stop reading after end."""
    if start is None and end is None:
        yield from chunks
        return
    lo = -math.inf if start is None else start
    hi = math.inf if end is None else end
    origin = None
    last = -math.inf
    kept = 0
    for rec in chunks:
        if len(rec) == 0:
            continue
        if origin is None:
            origin = float(rec.origin if rec.origin is not None else rec.times[0])
        rel = rec.times - origin
        last = max(last, float(rel.max()))
        keep = (rel >= lo) & (rel <= hi)
        if keep.any():
            kept += int(keep.sum())
            idx = np.flatnonzero(keep)
            yield Recording(
                rec.times[idx],
                rec.x[idx],
                rec.y[idx],
                rec.z[idx],
                sound=None if rec.sound is None else rec.sound[idx],
                source=rec.source,
                sample_rate=rec.sample_rate,
                origin=origin,
                warnings=rec.warnings,
                absent=rec.absent,
            )
        if rel.min() > hi:
            break
    if not kept:
        span = f'0-{last:.3f} s' if math.isfinite(last) else 'no samples'
        msg = f'{source}: no samples between --start {start} and --end {end} s (the recording spans {span})'
        raise RecordingError(msg)


def _analyse_stream(stream: Stream, options: FileOptions, stem: str, plots: list[Path]) -> list[RunResult]:
    chunks = crop(stream.open(), options.start, options.end, source=stream.source)
    aopts = options.analysis
    if options.plot_dir is not None and not aopts.keep_traces:
        aopts = replace(aopts, keep_traces=True)
    if aopts.boundaries.mode == 'manual':
        found: Iterable[RunResult] = [analyse_segment(manual_segment(chunks, aopts.boundaries), aopts)]
    else:
        found = iter_runs(chunks, aopts, sample_rate=stream.sample_rate, dropped=stream.dropped)
    runs = []
    for r in found:
        r.topic = stream.topic
        r.frame = stream.frame
        if options.plot_dir is not None:
            plots.extend(plot_run(r, options.plot_dir, stem=stem))
            if not options.analysis.keep_traces:
                r.traces = None
        runs.append(r)
    late = stream.summary()
    for r in runs:
        r.warnings.extend(w for w in late if w not in r.warnings)
    return runs


def analyse_path(path: Path | str, *, options: FileOptions | None = None) -> FileResult:
    """Analyse every acceleration stream of one input; raise AnalysisError (one line) on bad input.

    A stream without a run is reported with its reason; the call raises NoRunError only when no
    stream holds a run.
    """
    options = options or FileOptions()
    path = Path(path)
    streams = open_streams(path, options.source)
    results: list[StreamResult] = []
    plots: list[Path] = []
    no_run: list[str] = []
    threshold = options.analysis.segmenter.threshold
    for st in streams:
        stem = path.stem or path.name or 'run'
        if len(streams) > 1:
            stem += '_' + st.topic.strip('/').replace('/', '_')
        runs = _analyse_stream(st, options, stem, plots)
        err = None
        if not runs:
            err = f'no run found (no vertical motion above {threshold} m/s^2)'
            no_run.append(st.topic)
        results.append(StreamResult(st.topic, st.frame, st.msgtype, runs, err))
    if len(no_run) == len(streams):
        where = f' on {", ".join(no_run)}' if any(no_run) else ''
        msg = f'{path}: no run found{where} (no vertical motion above {threshold} m/s^2)'
        raise NoRunError(msg)
    return FileResult(str(path), streams[0].format, results, plots)


__all__ = ['AnalysisError', 'FileOptions', 'FileResult', 'StreamResult', 'analyse_path', 'crop']
