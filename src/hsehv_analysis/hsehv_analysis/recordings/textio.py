"""Delimited numeric text tables read in chunks of rows (bounded memory, exact line numbers).

The layout (comment lines, header, delimiter, decimal comma) is sniffed from the first lines; rows
are then parsed chunk by chunk with numpy's C parser, and a chunk it refuses is parsed again row by
row to say which line and which column is wrong. Error messages name the line (1-based, counting
every line of the file) and the column, never the content of the cell.
"""

from __future__ import annotations

import csv
import io
import itertools
import math
import re
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt

from hsehv_analysis.errors import RecordingError

FloatArray = npt.NDArray[np.float64]

CHUNK_ROWS = 65536
"""Rows parsed per chunk."""
SNIFF_LINES = 64
_NUMBER = re.compile(r'^[\s"]*[-+]?(\d+([.,]\d*)?|[.,]\d+)([eE][-+]?\d+)?[\s"]*$')


@dataclass
class Table:
    """Layout of a delimited text table."""

    path: Path
    delimiter: str | None
    """Field separator; None: runs of whitespace."""
    decimal_comma: bool
    header: list[str] | None
    """Column names as written (quotes removed), or None when the first row holds numbers."""
    data_line: int
    """Line number (1-based) of the first data row."""
    comments: list[str] = field(default_factory=list)
    """Comment lines ("#") before the header, without the "#"."""
    skip_lines: int = 0
    """Lines before the data that are not comments or header (e.g. EVIMP1 magic and rate)."""
    label: str = ''
    """Format name put before "line N" in messages, e.g. "EVIMP1 "."""


def _open(path: Path) -> io.TextIOWrapper:
    try:
        return path.open('r', encoding='utf-8-sig', errors='strict', newline='')
    except OSError as err:
        msg = f'{path}: cannot read: {err.strerror or err}'
        raise RecordingError(msg) from None


def _split(line: str, delimiter: str | None) -> list[str]:
    if delimiter is None:
        return line.split()
    return next(csv.reader([line], delimiter=delimiter))


def head_lines(path: Path, n: int = SNIFF_LINES) -> list[str]:
    """Return up to n first lines (without line ends); raise RecordingError if not UTF-8 text."""
    with _open(path) as f:
        try:
            return [line.rstrip('\r\n') for line in itertools.islice(f, n)]
        except UnicodeDecodeError:
            msg = f'{path}: not a text file (not UTF-8)'
            raise RecordingError(msg) from None


def sniff(path: Path, *, skip_lines: int = 0, delimiter: str | None = '') -> Table:
    """Find comment lines, header, delimiter and decimal separator from the first lines.

    ``delimiter=''`` detects ",", ";" or tab from the header; None means whitespace.
    """
    lines = head_lines(path, SNIFF_LINES + skip_lines)
    comments: list[str] = []
    idx = skip_lines
    while idx < len(lines) and (not lines[idx].strip() or lines[idx].lstrip().startswith('#')):
        if lines[idx].strip():
            comments.append(lines[idx].lstrip()[1:].strip())
        idx += 1
    if idx >= len(lines):
        msg = f'{path}: holds no data rows'
        raise RecordingError(msg)
    first = lines[idx]
    if delimiter == '':
        counts = {d: first.count(d) for d in (',', ';', '\t')}
        delimiter = max(counts, key=lambda d: counts[d]) if max(counts.values()) else None
    fields = _split(first, delimiter)
    header: list[str] | None = [f.strip().strip('"').strip() for f in fields]
    data_line = idx + 2
    if all(_NUMBER.match(f) for f in fields if f.strip()) and any(f.strip() for f in fields):
        header, data_line = None, idx + 1
    sample = next((ln for ln in lines[data_line - 1 :] if ln.strip() and not ln.lstrip().startswith('#')), '')
    decimal_comma = delimiter not in (',', None) and bool(re.search(r'\d,\d', sample))
    return Table(path, delimiter, decimal_comma, header, data_line, comments, skip_lines)


def column_name(table: Table, index: int) -> str:
    """Return the number (1-based) of column index (0-based) for messages: never its name, which was
    read from the file (that goes in :func:`column_detail`)."""
    return f'{index + 1}'


def column_detail(table: Table, index: int) -> str:
    """The header name of column index (0-based), for an error's ``detail``; '' without a header."""
    if table.header and index < len(table.header):
        return f'column {index + 1} is {table.header[index]!r}'
    return ''


@dataclass
class Rows:
    """A chunk of parsed rows."""

    values: FloatArray
    """(n, len(usecols)) floats; empty cells are NaN when allowed."""
    lines: npt.NDArray[np.int64]
    """Line number of each row (1-based)."""


def iter_rows(
    table: Table,
    usecols: list[int],
    *,
    allow_empty: bool = False,
    empty_hint: str = '',
    converters: dict[int, Callable[[str], float]] | None = None,
    chunk_rows: int = CHUNK_ROWS,
    what: str = 'row',
) -> Iterator[Rows]:
    """Yield the data rows of a table in chunks, as floats of the columns usecols.

    Rows with fewer fields than needed, cells that are not numbers and (unless allow_empty) empty
    cells raise RecordingError naming the line and the column. ``converters`` maps a position in
    usecols to a function for cells that are not plain numbers (e.g. clock times).
    """
    need = max(usecols) + 1
    converters = converters or {}
    with _open(table.path) as f:
        lineno = 0
        for _ in range(table.data_line - 1):
            if not f.readline():
                return
            lineno += 1
        while True:
            try:
                raw = list(itertools.islice(f, chunk_rows))
            except UnicodeDecodeError:
                msg = f'{table.path}: after line {lineno}: not UTF-8 text'
                raise RecordingError(msg) from None
            if not raw:
                return
            numbers = np.arange(lineno + 1, lineno + 1 + len(raw), dtype=np.int64)
            lineno += len(raw)
            keep = [i for i, ln in enumerate(raw) if ln.strip() and not ln.lstrip().startswith('#')]
            if not keep:
                continue
            lines = [raw[i] for i in keep]
            numbers = numbers[keep]
            if table.decimal_comma:
                lines = [ln.replace(',', '.') for ln in lines]
            values = None
            if not converters:
                try:
                    values = np.loadtxt(
                        lines,
                        delimiter=table.delimiter,
                        usecols=usecols,
                        ndmin=2,
                        dtype=np.float64,
                        comments=None,
                        quotechar='"',
                    )
                except ValueError:
                    values = None
                if values is not None and values.shape != (len(lines), len(usecols)):
                    values = None
            if values is None:
                values = _slow(
                    table, lines, numbers, usecols, need, allow_empty, empty_hint, converters, what
                )
            yield Rows(values, numbers)


def _slow(
    table: Table,
    lines: list[str],
    numbers: npt.NDArray[np.int64],
    usecols: list[int],
    need: int,
    allow_empty: bool,
    empty_hint: str,
    converters: dict[int, Callable[[str], float]],
    what: str,
) -> FloatArray:
    out = np.empty((len(lines), len(usecols)))
    for r, (line, num) in enumerate(zip(lines, numbers)):
        fields = _split(line.rstrip('\r\n'), table.delimiter)
        if len(fields) < need:
            cut = ' (file cut mid-line?)' if r == len(lines) - 1 else ''
            msg = f'{table.path}: {table.label}line {num}: {len(fields)} fields, expected {need}{cut}'
            raise RecordingError(msg)
        for k, c in enumerate(usecols):
            cell = fields[c].strip().strip('"').strip()
            if not cell:
                if allow_empty:
                    out[r, k] = math.nan
                    continue
                where = f'{table.label}line {num}, column {column_name(table, c)}'
                msg = f'{table.path}: {where}: empty cell{empty_hint}'
                raise RecordingError(msg, detail=column_detail(table, c))
            try:
                out[r, k] = converters[k](cell) if k in converters else float(cell)
            except (ValueError, OverflowError):
                msg = f'{table.path}: {table.label}line {num}, column {column_name(table, c)}: not a number'
                raise RecordingError(msg, detail=column_detail(table, c)) from None
    return out


__all__ = ['CHUNK_ROWS', 'Rows', 'Table', 'column_detail', 'column_name', 'head_lines', 'iter_rows', 'sniff']
