"""The fleet table: its columns (schema) and its Parquet/CSV reading and writing."""

from __future__ import annotations

import datetime as dt
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from hsehv_core.jsonable import jsonable
from hsehv_core.tables import table_format, write_arrow_table

TABLE_SUFFIXES = ('.parquet', '.pq', '.csv')


def _schema():
    import pyarrow as pa

    ts = pa.timestamp('us', tz='UTC')
    f64, i64, s = pa.float64(), pa.int64(), pa.string()
    cols = [
        ('status', s),
        ('file', s),
        ('file_size_bytes', i64),
        ('file_mtime_ns', i64),
        ('format', s),
        ('topic', s),
        ('frame', s),
        ('lift_id', s),
        ('lift_id_source', s),
        ('run', i64),
        ('direction', s),
        ('run_start_utc', ts),
        ('recording_start_utc', ts),
        ('recording_start_source', s),
        ('sample_rate_hz', f64),
        ('boundary_mode', s),
        ('t0_s', f64),
        ('t1_s', f64),
        ('t2_s', f64),
        ('t3_s', f64),
    ]
    for axis in 'xyz':
        cols += [
            (f'{axis}_max_pkpk_m_s2', f64),
            (f'{axis}_a95_m_s2', f64),
            (f'{axis}_n', i64),
            (f'{axis}_max_pkpk_spread', f64),
            (f'{axis}_a95_spread', f64),
        ]
    cols += [
        ('v_max_m_s', f64),
        ('v95_m_s', f64),
        ('a_max_m_s2', f64),
        ('a95_m_s2', f64),
        ('d_max_m_s2', f64),
        ('d95_m_s2', f64),
        ('jerk_max_m_s3', f64),
        ('distance_m', f64),
        ('duration_s', f64),
        ('lpa_max_dba', f64),
        ('lpa_eq_dba', f64),
        ('limit_preset', s),
        ('limits_pass', pa.bool_()),
        ('limits_failed', s),
        ('complete', pa.bool_()),
        ('samples_expected', i64),
        ('samples_missing', i64),
        ('samples_dropped', i64),
        ('warnings', s),
        ('error', s),
        ('diagnostics', s),
        ('analysis_s', f64),
    ]
    return pa.schema(cols)


def columns() -> list[str]:
    """Column names of the fleet table, in order."""
    return list(_schema().names)


#: Metrics of a run row (SI units), in the order reports show them.
METRICS = (
    'x_max_pkpk_m_s2',
    'y_max_pkpk_m_s2',
    'z_max_pkpk_m_s2',
    'x_a95_m_s2',
    'y_a95_m_s2',
    'z_a95_m_s2',
    'v_max_m_s',
    'a_max_m_s2',
    'd_max_m_s2',
    'jerk_max_m_s3',
    'distance_m',
    'duration_s',
    'lpa_max_dba',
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

        table = pacsv.read_csv(
            path,
            convert_options=pacsv.ConvertOptions(
                column_types=schema, strings_can_be_null=True, quoted_strings_can_be_null=False
            ),
        )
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
