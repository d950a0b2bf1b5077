"""Checks on paths before anything is opened or written (command lines, nodes, libraries).

Special files are refused without opening them (a FIFO would block a reader forever); an output
folder is probed with a real temporary file, so a command fails before its work rather than after.
Messages name the path and what is wrong with it, never a file's content.
"""

from __future__ import annotations

import os
import stat
import tempfile
from collections.abc import Sequence
from pathlib import Path

WRITE_PROBE_PREFIX = '.hsehv-write-test-'
"""Name prefix of the empty file that :func:`probe_write` creates and removes."""


class PathRefused(ValueError):
    """A path may not be opened or written; the message says why."""


def special_kind(mode: int) -> str | None:
    """What a ``st_mode`` is when it is neither a regular file nor a folder ("a FIFO", "a device",
    "a socket", "not a regular file"); None for a regular file or a folder."""
    if stat.S_ISREG(mode) or stat.S_ISDIR(mode):
        return None
    if stat.S_ISFIFO(mode):
        return 'a FIFO'
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return 'a device'
    if stat.S_ISSOCK(mode):
        return 'a socket'
    return 'not a regular file'


def probe_write(folder: Path | str) -> None:
    """Create and remove an empty file in ``folder``; OSError if files cannot be written there."""
    fd, probe = tempfile.mkstemp(prefix=WRITE_PROBE_PREFIX, dir=folder)
    os.close(fd)
    os.unlink(probe)


def prepare_output_dir(directory: Path | str, what: str) -> Path:
    """Create ``directory`` if needed and check that files can be written into it (a real probe);
    PathRefused naming ``what`` (e.g. "--plot") otherwise."""
    path = Path(directory)
    if path.exists() and not path.is_dir():
        msg = f'{what} {path}: exists and is not a folder'
        raise PathRefused(msg)
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe_write(path)
    except OSError as err:
        msg = f'{what} {path}: cannot write there ({err.strerror or type(err).__name__})'
        raise PathRefused(msg) from None
    return path


def resolve_allowed(
    path: str | os.PathLike[str], allowed_dirs: Sequence[str], *, root_itself: bool
) -> tuple[str, Path]:
    """The path as given and resolved; PathRefused if empty or outside ``allowed_dirs`` (when given).
    ``root_itself``: an allowed directory itself is inside."""
    text = os.fspath(path)
    if not text:
        raise PathRefused('no path given')
    resolved = Path(text).expanduser().resolve()
    if allowed_dirs:
        roots = [Path(d).expanduser().resolve() for d in allowed_dirs]
        inside = (root_itself and resolved in roots) or any(root in resolved.parents for root in roots)
        if not inside:
            raise PathRefused(f'{text}: outside the allowed directories ({", ".join(map(str, roots))})')
    return text, resolved
