"""Diagnosis of analysed files, with their figures.

The orchestration behind ``python -m hsehv_analysis --diagnose``: it draws the plots, so it imports
:mod:`~hsehv_analysis.diagnosis.diagplot`, which itself imports only the diagnosis results.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from hsehv_analysis.diagnosis.diagplot import plot_lift, plot_run_diagnostics
from hsehv_analysis.diagnosis.lift import diagnose_lift
from hsehv_analysis.diagnosis.options import DiagnosisOptions
from hsehv_analysis.diagnosis.run import RunDiagnostics, diagnose_run
from hsehv_analysis.diagnosis.serialise import lift_diagnostics_to_dict, run_diagnostics_to_dict
from hsehv_analysis.diagnosis.text import diagnosis_text
from hsehv_analysis.recordings.files import FileResult


def diagnose_file(
    result: FileResult, options: DiagnosisOptions, plot_dir: str | Path | None = None
) -> list[list[RunDiagnostics]]:
    """Diagnose every run of an analysed input (runs with traces), write their figures into plot_dir
    (listed in ``result.plots``), drop the traces. Returns the diagnoses per stream, in the order of
    ``result.streams``."""
    out = []
    path = Path(result.source)
    for stream in result.streams:
        stem = path.stem or path.name or 'run'
        if len(result.streams) > 1:
            stem += '_' + stream.topic.strip('/').replace('/', '_')
        found = []
        for run in stream.runs:
            d = diagnose_run(run, options)
            if plot_dir is not None:
                result.plots.extend(plot_run_diagnostics(d, plot_dir, stem=stem))
            run.traces = None
            found.append(d)
        out.append(found)
    return out


def finish_diagnosis(
    files: list[tuple[dict[str, Any], list[list[RunDiagnostics]]]],
    options: DiagnosisOptions,
    plot_dir: str | Path | None = None,
    *,
    text: bool = False,
) -> dict[str, Any]:
    """Diagnose across all runs of the inputs, add each run's ``diagnostics`` to its JSON dict (the
    ``to_dict`` of its file), write the lift figure, print the text summary if ``text``; return the
    JSON-ready diagnosis across runs."""
    runs = [d for _, streams in files for found in streams for d in found]
    lift = diagnose_lift(runs, options)
    for doc, streams in files:
        for sdoc, found in zip(doc['streams'], streams):
            for rdoc, d in zip(sdoc['runs'], found):
                rdoc['diagnostics'] = run_diagnostics_to_dict(d)
    if plot_dir is not None and len(runs) > 1:
        plot_lift(runs, lift, plot_dir)
    if text:
        print(diagnosis_text(runs, lift), flush=True)
    return lift_diagnostics_to_dict(lift)
