"""Format detection: which reader a path needs, decided once from the path and the file's head.

:func:`detect` checks the path (special files refused before opening), looks at the file's first
bytes and lines once, and returns a :class:`Detected`: the format name and, for delimited text,
the sniffed table that the CSV reader goes on with, so that the file is not sniffed again.
"""

from __future__ import annotations

import os
import stat
from dataclasses import dataclass
from pathlib import Path

from hsehv_analysis.errors import RecordingError, UnsupportedFormatError
from hsehv_analysis.recordings.bagreader import ROS1_MAGIC
from hsehv_analysis.recordings.eva import MAGIC as EVIMP1_MAGIC
from hsehv_analysis.recordings.phone import which
from hsehv_analysis.recordings.textio import Table, sniff
from hsehv_core.paths import special_kind


def check_input_path(path: Path) -> str:
    """Return "dir" or "file" for an existing regular file or folder; raise RecordingError otherwise.

    Special files are refused without opening them (a FIFO would block the reader forever).
    """
    try:
        st = os.stat(path)
    except FileNotFoundError:
        msg = f'{path}: no such file or directory'
        raise RecordingError(msg) from None
    except OSError as err:
        msg = f'{path}: cannot access: {err.strerror or err}'
        raise RecordingError(msg) from None
    if stat.S_ISDIR(st.st_mode):
        return 'dir'
    kind = special_kind(st.st_mode)
    if kind is not None:
        msg = f'{path}: is {kind}; only regular files and bag folders are read'
        raise RecordingError(msg)
    if not os.access(path, os.R_OK):
        msg = f'{path}: permission denied'
        raise RecordingError(msg)
    if st.st_size == 0:
        msg = f'{path}: file is empty'
        raise RecordingError(msg)
    return 'file'


@dataclass
class Detected:
    """What :func:`detect` found: the format, and for delimited text the table it sniffed."""

    path: Path
    format: str
    """"bag", "evimp1", "csv" or a phone-app format name (see :mod:`hsehv_analysis.recordings.phone`)."""
    table: Table | None = None
    """The sniffed head of a text file (delimiter, header, first data line); None for bags, EVIMP1
    and text that could not be sniffed."""


def _magic(path: Path) -> bytes:
    """The file's first bytes (enough for every magic this reader knows); b'' if it cannot be read."""
    try:
        with path.open('rb') as f:
            return f.read(max(len(ROS1_MAGIC), len(EVIMP1_MAGIC)))
    except OSError:
        return b''


def detect(path: Path) -> Detected:
    """Decide the format of an input once: path checks, the first bytes, then the text head."""
    kind = check_input_path(path)
    if kind == 'dir':
        bag_files = any(path.glob('*.mcap')) or any(path.glob('*.db3'))
        if not (path / 'metadata.yaml').is_file() and not bag_files:
            msg = f'{path}: directory is not a rosbag2 bag (no metadata.yaml)'
            raise UnsupportedFormatError(msg)
        return Detected(path, 'bag')
    if path.suffix in ('.mcap', '.db3', '.bag'):
        return Detected(path, 'bag')
    magic = _magic(path)
    if magic.startswith(ROS1_MAGIC):
        return Detected(path, 'bag')
    if magic.startswith(EVIMP1_MAGIC.encode()):
        return Detected(path, 'evimp1')
    try:
        table: Table | None = sniff(path)
    except RecordingError:
        table = None
    phone = which(table.header) if table is not None and table.header else None
    if phone is not None:
        return Detected(path, phone, table)
    if path.suffix.lower() in ('.csv', '.tsv', '.txt'):
        return Detected(path, 'csv', table)
    msg = f'{path}: unsupported format (expected a bag folder, .mcap, .db3, ROS 1 .bag, EVIMP1 text or .csv)'
    raise UnsupportedFormatError(msg)


def detect_format(path: Path) -> str:
    """Return "bag", "evimp1", "csv" or a phone-app format name (see hsehv_analysis.recordings.phone)."""
    return detect(path).format


__all__ = ['Detected', 'check_input_path', 'detect', 'detect_format']
