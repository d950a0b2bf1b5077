"""hsehv_core: the helpers every package shares (parser, paths, one line, JSON, tables, progress)."""

from __future__ import annotations

import argparse
import io
import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

from hsehv_core import MG
from hsehv_core.cliargs import EXIT_BAD_INPUT, OneLineParser, finite, positive
from hsehv_core.jsonable import finite_or_none, jsonable
from hsehv_core.paths import PathRefused, prepare_output_dir, probe_write, resolve_allowed, special_kind
from hsehv_core.progress import Progress
from hsehv_core.tables import table_format, write_arrow_table
from hsehv_core.text import one_line


def test_mg_is_a_thousandth_of_standard_gravity():
    assert MG == 9.80665e-3


def test_parser_errors_are_one_line_exit_2(capsys):
    p = OneLineParser(prog='x')
    p.add_argument('--v', type=finite)
    with pytest.raises(SystemExit) as exc:
        p.parse_args(['--v', 'nan'])
    assert exc.value.code == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and 'must be finite' in err


@pytest.mark.parametrize('text', ['0', '-1', 'inf', 'x'])
def test_positive_refuses(text):
    with pytest.raises(argparse.ArgumentTypeError):
        positive(text)


def test_one_line_collapses_white_space_and_names_an_empty_error():
    assert one_line(ValueError('a\n  b\tc ')) == 'a b c'
    assert one_line(KeyError()) == 'KeyError'


def test_jsonable_numbers():
    out = jsonable({'a': np.float64('nan'), 'b': np.arange(2), 'c': (np.bool_(True), math.inf)})
    assert json.dumps(out, allow_nan=False) == '{"a": null, "b": [0, 1], "c": [true, null]}'
    assert finite_or_none(None) is None and finite_or_none(float('inf')) is None
    assert finite_or_none(2 * MG, MG, 3) == 2.0


def test_special_files_are_named_without_opening(tmp_path: Path):
    fifo = tmp_path / 'f'
    os.mkfifo(fifo)
    assert special_kind(fifo.stat().st_mode) == 'a FIFO'
    assert special_kind(tmp_path.stat().st_mode) is None
    assert special_kind(os.stat('/dev/null').st_mode) == 'a device'


def test_output_dir_probe(tmp_path: Path):
    out = prepare_output_dir(tmp_path / 'new' / 'dir', '--plot')
    assert out.is_dir() and not list(out.iterdir())  # the probe file is removed
    (tmp_path / 'file').write_text('x')
    with pytest.raises(PathRefused, match='not a folder'):
        prepare_output_dir(tmp_path / 'file', '--plot')
    ro = tmp_path / 'ro'
    ro.mkdir()
    ro.chmod(0o500)
    try:
        if os.access(ro, os.W_OK):
            pytest.skip('running as root: permissions are not enforced')
        with pytest.raises(OSError):
            probe_write(ro)
        with pytest.raises(PathRefused, match='cannot write there'):
            prepare_output_dir(ro, '--plot')
    finally:
        ro.chmod(0o700)


def test_allowed_dirs(tmp_path: Path):
    assert (
        resolve_allowed(tmp_path / 'a', [str(tmp_path)], root_itself=False)[1] == (tmp_path / 'a').resolve()
    )
    with pytest.raises(PathRefused, match='outside the allowed'):
        resolve_allowed('/etc/passwd', [str(tmp_path)], root_itself=False)
    with pytest.raises(PathRefused, match='no path'):
        resolve_allowed('', [], root_itself=False)


@pytest.mark.parametrize('name', ['t.parquet', 't.pq', 't.csv'])
def test_tables_by_extension_atomic(tmp_path: Path, name: str):
    import pyarrow as pa
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    table = pa.table({'a': [1.0, None], 'b': ['x', 'y']})
    path = tmp_path / name
    write_arrow_table(table, path)
    back = pacsv.read_csv(path) if table_format(path) == 'csv' else pq.read_table(path)
    assert back.column('b').to_pylist() == ['x', 'y']
    assert [p.name for p in tmp_path.iterdir()] == [name]  # no temporary file left


def test_table_extension_refused(tmp_path: Path):
    with pytest.raises(ValueError, match=r'\.parquet, \.pq or \.csv'):
        table_format(tmp_path / 't.xlsx')


def test_progress_line_not_a_terminal():
    out = io.StringIO()
    bar = Progress(20, out, unit='files')
    for i in range(20):
        bar.update(failed=i == 0)
    lines = out.getvalue().splitlines()
    assert 2 <= len(lines) <= 11  # every 10 %, not every file
    assert lines[-1].startswith('[' + '#' * 30 + '] 20/20 files, 1 failed')
