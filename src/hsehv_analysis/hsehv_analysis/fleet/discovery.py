"""Finding the recordings under some folders: a bag folder is one recording, every recognised file another."""

from __future__ import annotations

import os
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

from hsehv_analysis.errors import RecordingError, UnsupportedFormatError
from hsehv_analysis.recordings.sources import detect_format

#: Suffixes that name a recording even when the file cannot be recognised (an empty .csv is a
#: failed recording, an empty notes.txt is not a recording).
RECORDING_SUFFIXES = ('.mcap', '.db3', '.csv', '.tsv', '.bag')


@dataclass(frozen=True)
class FileEntry:
    """One recording found under a root folder."""

    path: str
    """Absolute path (a bag folder for rosbag2 folders)."""
    root: str
    """The folder it was found under (as given, absolute)."""
    size: int
    """Bytes (a bag folder: the sum of its files)."""
    mtime_ns: int
    """Modification time [ns] (a bag folder: the newest of its files)."""

    @property
    def key(self) -> tuple[str, int, int]:
        """What a re-run compares to decide that a file is already done."""
        return (self.path, self.size, self.mtime_ns)


def _stat_entry(path: Path, root: Path) -> FileEntry:
    if path.is_dir():
        size, mtime = 0, path.stat().st_mtime_ns
        for f in path.iterdir():
            if f.is_file():
                st = f.stat()
                size += st.st_size
                mtime = max(mtime, st.st_mtime_ns)
    else:
        st = path.stat()
        size, mtime = st.st_size, st.st_mtime_ns
    return FileEntry(str(path), str(root), int(size), int(mtime))


def is_recording(path: Path) -> bool:
    """True if the analyser would read this file or folder as a recording (by format, not content).

    Text that is neither EVIMP1 nor a phone-app export counts only with a .csv or .tsv name (a plain
    .txt is read as CSV when named on the command line, but a folder's notes.txt is not a recording).
    """
    if path.is_dir():
        return (path / 'metadata.yaml').is_file()
    if not path.is_file():
        return False
    try:
        fmt = detect_format(path)
    except UnsupportedFormatError:
        return False
    except RecordingError:
        return path.suffix.lower() in RECORDING_SUFFIXES
    return fmt != 'csv' or path.suffix.lower() in ('.csv', '.tsv')


def find_recordings(roots: Iterable[Path | str], *, exclude: Iterable[Path | str] = ()) -> list[FileEntry]:
    """Every recording under the roots (files named directly are taken as they are), sorted by path.

    A folder holding ``metadata.yaml`` is one rosbag2 bag and is not entered; hidden entries (names
    starting with ".") are skipped; folders are entered once even through symbolic links.
    """
    skip = {Path(p).resolve() for p in exclude}
    found: dict[str, FileEntry] = {}
    for root_arg in roots:
        root = Path(os.path.abspath(root_arg))  # absolute, without '..' (symbolic links kept)
        if not root.exists():
            msg = f'{root_arg}: no such file or directory'
            raise FileNotFoundError(msg)
        if root.is_file() or (root / 'metadata.yaml').is_file():
            found.setdefault(str(root), _stat_entry(root, root.parent))
            continue
        seen: set[Path] = set()
        for entry in _walk(root, seen, skip):
            found.setdefault(str(entry), _stat_entry(entry, root))
    return [found[k] for k in sorted(found)]


def _walk(folder: Path, seen: set[Path], skip: set[Path]) -> Iterator[Path]:
    real = folder.resolve()
    if real in seen:
        return
    seen.add(real)
    try:
        children = sorted(folder.iterdir())
    except OSError:
        return
    for child in children:
        if child.name.startswith('.') or child.resolve() in skip:
            continue
        if child.is_dir():
            if (child / 'metadata.yaml').is_file():
                yield child
            else:
                yield from _walk(child, seen, skip)
        elif is_recording(child):
            yield child
