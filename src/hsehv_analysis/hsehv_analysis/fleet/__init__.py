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

Modules, one job each: :mod:`~hsehv_analysis.fleet.table` (columns, Parquet/CSV I/O),
:mod:`~hsehv_analysis.fleet.discovery` (finding recordings), :mod:`~hsehv_analysis.fleet.metadata`
(lift and date), :mod:`~hsehv_analysis.fleet.task` (the per-file task),
:mod:`~hsehv_analysis.fleet.summary` (what a run did), :mod:`~hsehv_analysis.fleet.journal`
(journal and resume), :mod:`~hsehv_analysis.fleet.schedule` (Dask scheduling),
:mod:`~hsehv_analysis.fleet.cli` (the command line) and :mod:`~hsehv_analysis.fleet.report` (the
per-lift report). This package re-exports the public names.
"""

from __future__ import annotations

from hsehv_analysis.fleet.cli import main
from hsehv_analysis.fleet.discovery import FileEntry, find_recordings
from hsehv_analysis.fleet.journal import FleetPlan, plan_fleet
from hsehv_analysis.fleet.metadata import date_from_path, file_metadata, lift_from_path
from hsehv_analysis.fleet.schedule import run_fleet
from hsehv_analysis.fleet.summary import FleetSummary
from hsehv_analysis.fleet.table import columns, read_table, write_table
from hsehv_analysis.fleet.task import FleetOptions, analyse_file, analyse_one, run_row

__all__ = [
    'FileEntry',
    'FleetOptions',
    'FleetPlan',
    'FleetSummary',
    'analyse_file',
    'analyse_one',
    'columns',
    'date_from_path',
    'file_metadata',
    'find_recordings',
    'lift_from_path',
    'main',
    'plan_fleet',
    'read_table',
    'run_fleet',
    'run_row',
    'write_table',
]
