"""cdr.Fields: every way of reading values at many positions gives the bytes' values.

The positions of rows in sqlite3 leaf pages (equal runs one stride below the other, the runs whole
pages apart, pages of another B-tree between) are read through one (pages, rows) view; these tests
hold it against plain per-position reads, and show that positions that only nearly follow that
pattern, or whose view would leave the buffer, are still read right."""

from __future__ import annotations

import numpy as np
import pytest

from hsehv_analysis.recordings.cdr import Fields


def _expected(buf: np.ndarray, pos: np.ndarray, offset: int, dtype: str) -> np.ndarray:
    width = np.dtype(dtype).itemsize
    return np.array(
        [np.frombuffer(buf[p + offset : p + offset + width].tobytes(), dtype=dtype)[0] for p in pos]
    )


def _pages(rng, *, pages: int, runs: int, step: int, page: int = 4096, first: int = 3763) -> np.ndarray:
    """Row positions as SQLite lays equal rows out: from the page's end down, pages with gaps."""
    numbers = np.cumsum(rng.integers(1, 3, pages)) - 1  # some pages of another tree between
    return (numbers[:, None] * page + first + step * np.arange(runs)[None, :]).reshape(-1)


@pytest.mark.parametrize('step', [-333, -40, 40, 333])
@pytest.mark.parametrize(('offset', 'dtype'), [(0, '<f8'), (5, '>u8'), (3, '<i4'), (1, 'u1'), (7, '<u4')])
def test_rows_of_pages_read_through_the_view_are_the_bytes_values(step, offset, dtype):
    rng = np.random.default_rng(abs(step) + offset)
    pos = _pages(
        rng, pages=40, runs=11 if abs(step) > 100 else 50, step=step, first=3763 if step < 0 else 100
    )
    buf = rng.integers(0, 256, int(pos.max()) + 400, dtype=np.uint8)
    fields = Fields(buf, pos)
    assert fields._grid is not None, 'the page pattern was not recognised'
    got = fields.get(offset, np.dtype(dtype).itemsize, dtype)
    np.testing.assert_array_equal(got, _expected(buf, pos, offset, dtype))


@pytest.mark.parametrize(
    'spoil',
    ['one_row_moved', 'last_page_short', 'run_at_an_odd_start', 'pages_out_of_order', 'single_page'],
)
def test_positions_that_break_the_page_pattern_are_read_right(spoil):
    rng = np.random.default_rng(7)
    pos = _pages(rng, pages=30, runs=11, step=-333)
    if spoil == 'one_row_moved':
        pos[100] += 1
    elif spoil == 'last_page_short':
        pos = pos[:-4]
    elif spoil == 'run_at_an_odd_start':
        pos[11 * 5 : 11 * 6] += 3
    elif spoil == 'pages_out_of_order':
        pos = np.concatenate([pos[11:22], pos[:11], pos[22:]])
    else:
        pos = pos[:11]
    buf = rng.integers(0, 256, int(pos.max()) + 400, dtype=np.uint8)
    got = Fields(buf, pos).get(2, 8, '<f8')
    np.testing.assert_array_equal(got.view('<u8'), _expected(buf, pos, 2, '<f8').view('<u8'))


def test_a_view_that_would_leave_the_buffer_falls_back_to_reading_each_position():
    rng = np.random.default_rng(3)
    pos = _pages(rng, pages=20, runs=11, step=-333)
    buf = rng.integers(0, 256, int(pos.max()) + 8, dtype=np.uint8)  # the last value ends the buffer
    fields = Fields(buf, pos)
    np.testing.assert_array_equal(fields.get(0, 8, '>u8'), _expected(buf, pos, 0, '>u8'))
    with pytest.raises(IndexError):
        fields.get(1, 8, '>u8')  # one byte past the end: refused, never read from beyond the buffer
