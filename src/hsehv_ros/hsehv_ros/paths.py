"""Installed share files, and checks on file paths that arrive in requests or parameters.

A path named by a DDS peer is checked before anything is opened: it must lie inside one of the
allowed directories (when a list is configured), exist, and be a regular file (or a directory where
that is expected, e.g. a bag folder). A path a request may write must lie inside a configured
directory (none configured: writing is refused) and must not name an existing file unless
overwriting is allowed. FIFOs, devices and sockets are refused at once, so a request
can never block the node. Messages name the path and what is wrong with it, never its content.
"""

from __future__ import annotations

import os
import stat
from collections.abc import Sequence
from pathlib import Path
from typing import IO

from hsehv_core.paths import PathRefused, resolve_allowed as _resolve
from hsehv_core.share import package_file

__all__ = ['PathRefused', 'check_readable', 'check_writable', 'share_file']


def share_file(package: str, relative: str) -> Path:
    """``share/<package>/<relative>`` of the installed package (the source tree's when the package
    runs from source): :func:`hsehv_core.share.package_file`."""
    return package_file(package, relative)


def check_readable(
    path: str | os.PathLike[str], *, allowed_dirs: Sequence[str] = (), directories: bool = False
) -> Path:
    """The resolved ``path`` if it may be read, else :class:`PathRefused` with the reason.

    ``allowed_dirs``: when not empty, the path must resolve inside one of them.
    ``directories``: accept a directory (a bag folder) as well as a regular file.
    """
    text, resolved = _resolve(path, allowed_dirs, root_itself=True)
    try:
        mode = resolved.stat().st_mode
    except FileNotFoundError:
        raise PathRefused(f'{text}: no such file or directory') from None
    except OSError as exc:
        raise PathRefused(f'{text}: cannot be accessed ({exc.strerror})') from None
    if stat.S_ISDIR(mode):
        if not directories:
            raise PathRefused(f'{text}: is a directory, a file is expected')
    elif not stat.S_ISREG(mode):
        raise PathRefused(f'{text}: not a regular file (FIFO, device or socket)')
    if not os.access(resolved, os.R_OK):
        raise PathRefused(f'{text}: not readable')
    return resolved


def check_writable(
    path: str | os.PathLike[str], *, allowed_dirs: Sequence[str], overwrite: bool = False
) -> Path:
    """The resolved ``path`` if a regular file may be written there, else :class:`PathRefused`.

    Writing is allowed only inside ``allowed_dirs`` (none: every path is refused), after ``..`` and
    symlinks are resolved; an existing file only when ``overwrite``. Write with :func:`open_new`.
    """
    if not allowed_dirs:
        raise PathRefused(f'{os.fspath(path)}: writing files is not allowed (no directories configured)')
    text, resolved = _resolve(path, allowed_dirs, root_itself=False)
    if resolved.exists():
        if not resolved.is_file():
            raise PathRefused(f'{text}: exists and is not a regular file')
        if not overwrite:
            raise PathRefused(f'{text}: exists, and overwriting is not allowed')
    parent = resolved.parent
    if not parent.is_dir():
        raise PathRefused(f'{text}: folder {parent} does not exist')
    if not os.access(parent, os.W_OK):
        raise PathRefused(f'{text}: folder {parent} is not writable')
    return resolved


def open_new(path: Path, *, overwrite: bool = False, newline: str | None = None) -> IO[str]:
    """Open the path :func:`check_writable` returned for writing text, without following a symlink
    put there since; an existing file (created since the check) is refused unless ``overwrite``.
    OSError (FileExistsError, or ELOOP for a symlink) otherwise."""
    flags = os.O_WRONLY | os.O_CREAT | os.O_NOFOLLOW | (os.O_TRUNC if overwrite else os.O_EXCL)
    fd = os.open(path, flags, 0o644)
    return open(fd, 'w', newline=newline)  # the caller closes it
