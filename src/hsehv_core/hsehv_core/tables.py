"""Tables by the file's extension: Parquet (``.parquet``, ``.pq``) or CSV (``.csv``), written
atomically (a temporary file beside the target, then renamed), through pyarrow."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any


def table_format(path: Path | str) -> str:
    """Return "parquet" or "csv" from the path's extension; raise ValueError otherwise."""
    suffix = Path(path).suffix.lower()
    if suffix in ('.parquet', '.pq'):
        return 'parquet'
    if suffix == '.csv':
        return 'csv'
    msg = f'{path}: the table must end in .parquet, .pq or .csv'
    raise ValueError(msg)


def write_arrow_table(table: Any, path: Path | str) -> None:
    """Write a ``pyarrow.Table`` atomically to Parquet or CSV (by the extension; ValueError for another)."""
    path = Path(path)
    fmt = table_format(path)
    tmp = path.with_name(f'.{path.name}.{os.getpid()}.tmp')
    try:
        if fmt == 'parquet':
            import pyarrow.parquet as pq  # pyarrow only when a table is written

            pq.write_table(table, tmp)
        else:
            import pyarrow.csv as pacsv

            pacsv.write_csv(table, tmp)
        tmp.replace(path)
    finally:
        tmp.unlink(missing_ok=True)
