"""The command line ``python -m hsehv_analysis fleet`` (:func:`main`)."""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from hsehv_analysis.errors import AnalysisError
from hsehv_analysis.fleet.journal import plan_fleet
from hsehv_analysis.fleet.report import write_report
from hsehv_analysis.fleet.schedule import check_workers, run_fleet
from hsehv_analysis.fleet.table import METRICS
from hsehv_analysis.fleet.task import FleetOptions
from hsehv_analysis.iso.analysis import AnalysisOptions
from hsehv_analysis.iso.boundaries import MODES, BoundaryOptions
from hsehv_analysis.recordings.recording import parse_axes
from hsehv_analysis.recordings.sources import SourceOptions
from hsehv_core.cliargs import EXIT_BAD_INPUT, OneLineParser, add_cluster_arguments
from hsehv_core.cluster import dask_client
from hsehv_core.tables import table_format


def parser() -> argparse.ArgumentParser:
    """Return the argument parser of ``python -m hsehv_analysis fleet``."""
    p = OneLineParser(
        prog='python -m hsehv_analysis fleet',
        description='Analyse every recording under the folders on a Dask cluster into one table.',
    )
    p.add_argument('dirs', nargs='+', metavar='DIR', help='folders to search (or single recordings)')
    p.add_argument('--out', required=True, metavar='TABLE', help='the table: .parquet/.pq or .csv')
    add_cluster_arguments(p)
    p.add_argument(
        '--memory-limit', default='auto', help='per local worker, e.g. 2GiB (default: a share of the RAM)'
    )
    p.add_argument(
        '--allowed-failures',
        type=int,
        metavar='K',
        help='local cluster: a file is failed after killing K + 1 workers (default: Dask, 3)',
    )
    p.add_argument('--force', action='store_true', help='analyse every file again')
    p.add_argument('--retry-failed', action='store_true', help='analyse the files that failed before again')
    p.add_argument(
        '--lift-level',
        type=int,
        default=1,
        metavar='L',
        help='lift id = the L-th folder below DIR (0: DIR itself), unless the file names it',
    )
    p.add_argument('--report', metavar='DIR', help='write the fleet report (figures, report.md) into DIR')
    p.add_argument(
        '--report-metric',
        default='y_max_pkpk_m_s2',
        choices=METRICS,
        help='the metric the report ranks lifts by and plots against date',
    )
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
                raise ValueError(
                    '--diagnose needs hsehv_analysis.diagnosis.diagnose, '
                    'which this installation does not have'
                )
        for d in args.dirs:
            if not Path(d).exists():
                raise ValueError(f'{d}: no such file or directory')
        options = FleetOptions(
            analysis=AnalysisOptions(
                boundaries=BoundaryOptions(mode=args.boundaries, fraction=args.fraction),
                limits=args.limits,
                gravity=args.gravity,
            ),
            source=SourceOptions(
                topic=args.topic, sound_topic=args.sound_topic, axes=args.axes, stamp=args.stamp
            ),
            diagnose=args.diagnose,
        )
        parse_axes(args.axes)
    except (ValueError, AnalysisError) as err:
        print(f'{prog}: error: {err}', file=sys.stderr)
        return EXIT_BAD_INPUT
    t0 = time.perf_counter()
    try:
        plan = plan_fleet(
            args.dirs,
            table,
            force=args.force,
            retry_failed=args.retry_failed,
            exclude=[args.report] if args.report else (),
        )
        cluster = (
            dask_client(
                args.scheduler,
                args.workers,
                memory_limit=args.memory_limit,
                allowed_failures=args.allowed_failures,
                connect_timeout_s=args.connect_timeout,
            )
            if plan.todo
            else contextlib.nullcontext(None)
        )
        with cluster as client:
            if client is not None:
                for w in check_workers(client, [e.path for e in plan.todo[:3]]):
                    print(f'{prog}: warning: {w}', file=sys.stderr)
            summary, rows = run_fleet(
                plan, options=options, client=client, lift_level=args.lift_level, progress=not args.quiet
            )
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
        paths = write_report(rows, args.report, metric=args.report_metric)
        print(f'report     {", ".join(str(p) for p in paths)}')
    if summary.interrupted:
        return 130
    return EXIT_BAD_INPUT if summary.failed_in_table else 0
