"""Command line: ``python -m hsehv_analysis FILE... [options]``.

Every file gets its result or one error line on stderr; the exit code is 2 if any file failed
(after all were printed), 0 otherwise. Options are checked before any file is read.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

from hsehv_analysis.diagnosis.files import diagnose_file, finish_diagnosis
from hsehv_analysis.diagnosis.options import add_diagnosis_arguments, diagnosis_options
from hsehv_analysis.errors import AnalysisError, ConfigError, describe
from hsehv_analysis.iso.analysis import AnalysisOptions
from hsehv_analysis.iso.boundaries import MODES, BoundaryOptions
from hsehv_analysis.iso.report import text_table
from hsehv_analysis.recordings.files import FileOptions, FileResult, analyse_path
from hsehv_analysis.recordings.sources import TIME_UNITS, SourceOptions
from hsehv_core import schema
from hsehv_core.cliargs import OneLineParser, finite


def parser() -> argparse.ArgumentParser:
    """Return the argument parser."""
    p = OneLineParser(
        prog='python -m hsehv_analysis',
        description='ISO 18738-1 ride-quality analysis of bags (folder, .mcap, .db3), EVIMP1, phone-app '
        'exports (phyphox, Science Journal, Physics Toolbox, SensorLog) and CSV files.',
        epilog='Many recordings into one table, locally or on a Dask cluster: python -m hsehv_analysis '
        'fleet FOLDER ... (fleet --help).',
    )
    p.add_argument('files', nargs='+', metavar='FILE')
    p.add_argument(
        '--topic',
        help='acceleration topic (Imu, AccelStamped or CarState); default: every '
        'acceleration topic of the bag, each reported on its own',
    )
    p.add_argument('--sound-topic', help='sound-level topic (std_msgs/Float64, dB(A))')
    p.add_argument('--boundaries', default='velocity_plateau', choices=MODES, help='boundary mode')
    p.add_argument('--fraction', type=finite, default=0.95, help='velocity_plateau: fraction of v_max')
    p.add_argument('--manual', help='manual boundaries: t0,t1,t2,t3 [s from the first sample]')
    p.add_argument('--start', type=finite, help='analyse from this time on [s from the first sample]')
    p.add_argument('--end', type=finite, help='analyse up to this time [s from the first sample]')
    p.add_argument(
        '--limits', help='limit preset (oem_app, gb_t_10058, paper) or a YAML file; default: no verdict'
    )
    p.add_argument('--axes', default='x,y,z', help='source axes for X,Y,Z with signs, e.g. "-y,x,z"')
    p.add_argument(
        '--gravity',
        default='auto',
        help='auto (subtract the rest level), none, or a value [m/s^2] to subtract from z',
    )
    p.add_argument('--stamp', default='header', choices=('header', 'log'), help='bag time source')
    p.add_argument(
        '--columns',
        help='CSV columns: "t=NAME,x=NAME,y=NAME,z=NAME,sound=NAME" (header names '
        'or 1-based numbers); unmapped axes are absent',
    )
    p.add_argument(
        '--time-unit',
        choices=tuple(TIME_UNITS),
        help="unit of the CSV time column (default: s, or the app format's own)",
    )
    p.add_argument('--accel-unit', choices=('m/s2', 'g', 'mg'), help='unit of the CSV acceleration columns')
    p.add_argument(
        '--empty-cells',
        choices=('interpolate', 'reject'),
        help='CSV empty cells: interpolate (asynchronous rows) or reject (default, except for '
        'Science Journal and Physics Toolbox exports)',
    )
    p.add_argument('--json', action='store_true', help='print one JSON object')
    p.add_argument('--plot', metavar='DIR', help='write one PNG and PDF figure per run into DIR')
    add_diagnosis_arguments(p)
    return p


def _manual(text: str) -> tuple[float, ...]:
    try:
        return tuple(float(v) for v in text.split(','))
    except ValueError:
        msg = f'manual boundaries need four times t0,t1,t2,t3 [s], got {text[:60]!r}'
        raise ConfigError(msg) from None


def options_from(args: argparse.Namespace) -> FileOptions:
    """Build and check the options (raises ConfigError before any file is read)."""
    manual = _manual(args.manual) if args.manual else None
    bopts = BoundaryOptions(
        mode='manual' if manual is not None else args.boundaries, fraction=args.fraction, manual=manual
    )  # type: ignore[arg-type]
    gravity: str | float = args.gravity
    if gravity not in ('auto', 'none'):
        try:
            gravity = float(gravity)
        except ValueError:
            msg = f'--gravity must be auto, none or a number [m/s^2], got {args.gravity[:40]!r}'
            raise ConfigError(msg) from None
        if not (math.isfinite(gravity) and abs(gravity) < 100.0):
            msg = f'--gravity must be a finite value below 100 m/s^2, got {args.gravity[:40]!r}'
            raise ConfigError(msg)
    analysis = AnalysisOptions(
        boundaries=bopts, limits=args.limits, gravity=gravity, keep_traces=bool(args.plot) or args.diagnose
    )
    source = SourceOptions(
        topic=args.topic,
        sound_topic=args.sound_topic,
        axes=args.axes,
        stamp=args.stamp,
        columns=args.columns,
        time_unit=args.time_unit,
        accel_unit=args.accel_unit,
        empty_cells=args.empty_cells,
    )
    return FileOptions(analysis=analysis, source=source, start=args.start, end=args.end, plot_dir=args.plot)


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; return the exit code (2 if any input was bad, one line on stderr per file)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ['fleet']:
        from hsehv_analysis.fleet import main as fleet_main

        return fleet_main(argv[1:])
    args = parser().parse_args(argv)
    try:
        options = options_from(args)
        dopts = diagnosis_options(args) if args.diagnose else None
    except AnalysisError as err:
        print(f'error: {describe(err)}', file=sys.stderr)
        return 2
    results: list[FileResult] = []
    files: list[dict[str, Any]] = []
    diags: list[tuple[dict[str, Any], list[list[Any]]]] = []
    failed = 0
    try:
        for name in args.files:
            try:
                res = analyse_path(name, options=options)
            except AnalysisError as err:
                failed += 1
                line = describe(err).splitlines()[0] if str(err) else type(err).__name__
                if not line.startswith(name):
                    line = f'{name}: {line}'
                print(f'error: {line}', file=sys.stderr, flush=True)
                files.append({'source': name, 'error': line, 'streams': []})
                continue
            results.append(res)
            found = diagnose_file(res, dopts, args.plot) if dopts is not None else None
            files.append(res.to_dict())  # after the diagnosis: its figures are in res.plots
            if found is not None:
                diags.append((files[-1], found))
            for r in res.runs:
                r.traces = None
            if not args.json:
                print(text_table(res.runs), flush=True)
                for s in res.streams:
                    if s.error:
                        print(f'== {res.source}  topic {s.topic or "-"}: {s.error}', flush=True)
    except KeyboardInterrupt:
        return 130
    try:
        lift = finish_diagnosis(diags, dopts, args.plot, text=not args.json) if dopts is not None else None
    except AnalysisError as err:
        print(f'error: {describe(err)}', file=sys.stderr)
        return 2
    if args.json:
        runs = [r for f in files for s in f['streams'] for r in s['runs']]
        for f in files:
            for s in f['streams']:
                for r in s['runs']:
                    r.setdefault('format', f.get('format'))
        doc: dict[str, Any] = {'schema': schema.RIDE, 'files': files, 'runs': runs}
        if lift is not None:
            doc['diagnostics'] = lift
        print(json.dumps(doc, indent=1))
    return 2 if failed else 0


if __name__ == '__main__':
    sys.exit(main())
