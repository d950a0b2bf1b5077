"""Writing rosbag2 bags: crash-safe raw recording (:class:`BagWriter`) and acceleration samples.

:class:`BagWriter` is what the recorder node writes with. Every :meth:`BagWriter.flush` (the recorder
calls it at least once a second) puts what was written on disk: MCAP closes the pending chunk and
syncs the file, sqlite3 commits (write-ahead log, checkpointed often). A process killed between two
flushes loses only what came after the last one, and the bag it leaves is read directly by
:class:`hsehv_analysis.recordings.bagreader.BagSource` and repaired by :mod:`hsehv_analysis.repair`.
A full disk
closes the bag with what fitted (a small reserve file is kept in the bag folder and given up for the
index) and raises :class:`DiskFullError`. :func:`check_output` refuses an existing or unwritable
output path before anything is created.

:class:`AccelBagWriter` and :func:`write_bag` write acceleration samples (Imu with orientation marked
unknown, AccelStamped or CarState) and sound levels, for tests, benchmarks and conversions.
"""

from __future__ import annotations

import errno
import os
import sqlite3
from collections.abc import Sequence
from contextlib import suppress
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from rosbags.interfaces import Connection, Qos
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys.store import Typestore

from hsehv_analysis.errors import RecordingError, UnsupportedFormatError
from hsehv_analysis.recordings.cdr import layout
from hsehv_analysis.recordings.recording import Recording
from hsehv_analysis.recordings.repair import RESERVE_NAME, RepairError, repair, repair_hint
from hsehv_analysis.recordings.typestore import (
    CARSTATE,
    FLOAT64,
    IMU,
    carstate_block,
    make_message,
    typestore,
)

STORAGES = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}
"""Storage names accepted by the writers."""
RESERVE_BYTES = 256 * 1024
"""Space held in the bag folder while recording, released for the index when the disk fills up."""
SQLITE_COMMIT_BYTES = 64 * 1024
"""sqlite3: message bytes after which :meth:`BagWriter.write` commits on its own, and the write-ahead
log's checkpoint size. What is committed but not yet in the database (at most about twice this)
must fit in the reserve when the disk fills up, whatever the flush rate of the caller."""
_FULL = (errno.ENOSPC, errno.EDQUOT, errno.EFBIG)


class OutputPathError(RecordingError):
    """The output path exists already or cannot be created; nothing was written."""


class DiskFullError(RecordingError):
    """The disk filled up while recording; the bag was closed with what fitted."""


def _existing_ancestor(path: Path) -> Path:
    p = path.parent
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def check_output(path: Path | str, *, free_bytes: int = 2 * RESERVE_BYTES) -> Path:
    """``path`` if a new bag may be created there, else OutputPathError with one line.

    Checks, before anything is created: the path does not exist, its nearest existing folder is a
    writable folder on a writable file system, and at least ``free_bytes`` are free there.
    """
    path = Path(path).expanduser()
    if path.exists() or path.is_symlink():
        msg = f'output {path} exists already: choose another name (nothing was written)'
        raise OutputPathError(msg)
    base = _existing_ancestor(path.absolute())
    if not base.is_dir():
        msg = f'cannot create {path}: {base} is not a folder'
        raise OutputPathError(msg)
    try:
        st = os.statvfs(base)
    except OSError as err:
        msg = f'cannot create {path}: {base}: {err.strerror}'
        raise OutputPathError(msg) from None
    if st.f_flag & os.ST_RDONLY:
        msg = f'cannot create {path}: {base} is on a read-only file system'
        raise OutputPathError(msg)
    if not os.access(base, os.W_OK | os.X_OK):
        msg = f'cannot create {path}: folder {base} is not writable'
        raise OutputPathError(msg)
    free = st.f_bavail * st.f_frsize
    if free < free_bytes:
        msg = f'cannot create {path}: only {free // 1024} KiB free in {base}'
        raise OutputPathError(msg)
    return path


def is_disk_full(err: BaseException) -> bool:
    """True if ``err`` says the disk (or quota, or file size limit) is full."""
    if isinstance(err, OSError):
        return err.errno in _FULL
    if isinstance(err, sqlite3.Error):
        return getattr(err, 'sqlite_errorcode', None) == sqlite3.SQLITE_FULL or 'full' in str(err)
    return False


class BagWriter:
    """A rosbag2 bag of raw messages, written so that a crash or a full disk keeps what was flushed."""

    def __init__(self, path: Path | str, *, storage: str = 'mcap', reserve: int = RESERVE_BYTES) -> None:
        """Create the bag (storage ``mcap`` or ``sqlite3``); OutputPathError if it cannot be."""
        if storage not in STORAGES:
            msg = f'storage must be one of {", ".join(STORAGES)}, got {storage!r}'
            raise UnsupportedFormatError(msg)
        self.path = check_output(path, free_bytes=2 * reserve)
        self.storage = storage
        self.count = 0
        """Messages given to :meth:`write`."""
        self.flushed = 0
        """Messages on disk as of the last :meth:`flush`."""
        self.closed = False
        self._uncommitted = 0
        self._writer = Writer(self.path, version=9, storage_plugin=STORAGES[storage])
        try:
            self._writer.open()
        except Exception as err:  # mkdir or file creation refused after the checks
            msg = f'cannot create {self.path}: {getattr(err, "strerror", None) or err}'
            raise OutputPathError(msg) from None
        self._reserve = self.path / RESERVE_NAME
        try:
            if storage == 'sqlite3':
                db = self._db
                db.execute('PRAGMA journal_mode=WAL')  # commits survive a crash of the process
                db.execute('PRAGMA synchronous=NORMAL')  # and are cheap
                # Keep the log small: it must fit in the reserve at the end.
                db.execute(f'PRAGMA wal_autocheckpoint={SQLITE_COMMIT_BYTES // 4096}')
            else:
                self._flush_mcap()
            with self._reserve.open('wb') as f:
                f.write(b'\0' * reserve)
                f.flush()
                os.fsync(f.fileno())
        except (OSError, sqlite3.Error) as err:
            self._abort_storage()
            msg = f'cannot create {self.path}: {getattr(err, "strerror", None) or err}'
            raise OutputPathError(msg) from None

    @property
    def _db(self) -> sqlite3.Connection:
        return self._writer.storage.conn  # type: ignore[union-attr]

    def add_connection(
        self, topic: str, msgtype: str, *, store: Typestore, offered_qos_profiles: Sequence[Qos] = ()
    ) -> Connection:
        """Add a topic; its definition and hash come from ``store``."""
        return self._guard(
            lambda: self._writer.add_connection(
                topic, msgtype, typestore=store, offered_qos_profiles=offered_qos_profiles
            )
        )

    def write(self, conn: Connection, timestamp: int, data: bytes | memoryview) -> None:
        """Append one raw message (log time ``timestamp`` [ns])."""
        self._guard(lambda: self._writer.write(conn, timestamp, data))
        self.count += 1
        if self.storage == 'sqlite3':
            self._uncommitted += len(data)
            if self._uncommitted > SQLITE_COMMIT_BYTES:
                self.flush()

    def flush(self) -> None:
        """Put everything written so far on disk (MCAP: close the chunk, sync; sqlite3: commit)."""
        if self.closed:
            return
        self._guard(self._flush_mcap if self.storage == 'mcap' else self._db.commit)
        self.flushed = self.count
        self._uncommitted = 0

    def _flush_mcap(self) -> None:
        storage: Any = self._writer.storage
        if storage.chunk.msgs:
            storage.close_chunk()
        storage.bio.flush()
        os.fsync(storage.bio.fileno())

    def _guard(self, action: Any) -> Any:
        try:
            return action()
        except (OSError, sqlite3.Error) as err:
            if not is_disk_full(err):
                raise
            raise self._close_full() from err

    def _close_full(self) -> DiskFullError:
        """The disk is full: give up the unflushed messages, close the bag with what is on disk."""
        self._abort_storage()
        with suppress(OSError):
            self._reserve.unlink()
        try:
            result = repair(self.path)
            kept = f'closed it with the {result.messages} messages that fitted'
        except RepairError as rerr:
            kept = f'could not close it ({rerr}); `{repair_hint(self.path)}` once there is space'
        return DiskFullError(f'disk full writing {self.path}: {kept} ({self.count} received)')

    def _abort_storage(self) -> None:
        self.closed = True
        storage: Any = self._writer.storage
        self._writer.storage = None
        if storage is None:
            return
        if self.storage == 'mcap':
            with suppress(Exception):
                storage.bio.raw.close()  # without flushing the buffer that did not fit
            with suppress(Exception):
                storage.bio.close()
        else:
            with suppress(Exception):
                storage.conn.rollback()
            with suppress(Exception):
                storage.conn.close()

    def close(self) -> int:
        """Flush, write the index and metadata.yaml; return the number of messages in the bag."""
        if self.closed:
            return self.flushed
        self.flush()
        with suppress(OSError):
            self._reserve.unlink()
        try:
            if self.storage == 'sqlite3':
                self._db.execute('PRAGMA wal_checkpoint(TRUNCATE)')
                self._db.execute('PRAGMA journal_mode=DELETE')  # a plain database, as ros2 bag writes it
            self._writer.close()
        except (OSError, sqlite3.Error) as err:
            if not is_disk_full(err):
                raise
            raise self._close_full() from err
        self.closed = True
        self.flushed = self.count
        return self.count

    def __enter__(self) -> BagWriter:
        """Context manager entry."""
        return self

    def __exit__(self, *exc: object) -> None:
        """Close on exit."""
        self.close()


class AccelBagWriter:
    """Write acceleration (and sound) samples into a new rosbag2 bag, chunk by chunk."""

    def __init__(
        self,
        path: Path | str,
        *,
        storage: str = 'mcap',
        topic: str = '/car/imu',
        msgtype: str = IMU,
        sound_topic: str | None = None,
        frame_id: str = 'car',
    ) -> None:
        """Open the bag (storage "mcap" or "sqlite3")."""
        if storage not in STORAGES:
            msg = f'storage must be mcap or sqlite3, got {storage!r}'
            raise UnsupportedFormatError(msg)
        self.msgtype = msgtype
        self.frame_id = frame_id
        ts = typestore()
        self.writer = Writer(Path(path), version=9, storage_plugin=STORAGES[storage])
        self.writer.open()
        self.conn = self.writer.add_connection(topic, msgtype, typestore=ts)
        self.sound_conn = (
            self.writer.add_connection(sound_topic, FLOAT64, typestore=ts) if sound_topic else None
        )
        if msgtype == CARSTATE:
            return
        self.layout = layout(msgtype, len(frame_id.encode()))
        self.template = np.frombuffer(
            bytes(ts.serialize_cdr(make_message(msgtype, 0, 0.0, 0.0, 0.0, frame_id), msgtype)),
            dtype=np.uint8,
        )

    def write(
        self,
        times: npt.ArrayLike,
        x: npt.ArrayLike,
        y: npt.ArrayLike,
        z: npt.ArrayLike,
        sound: npt.ArrayLike | None = None,
    ) -> None:
        """Append samples (times in seconds of the source clock)."""
        ns = np.round(np.asarray(times, dtype=np.float64) * 1e9).astype(np.int64)
        n = ns.size
        ts = typestore()
        if self.msgtype == CARSTATE:
            dt = float(np.median(np.diff(ns))) * 1e-9 if n > 1 else 0.0
            for start in range(0, n, 64):
                blk = slice(start, start + 64)
                msg = carstate_block(
                    int(ns[start]), np.asarray(y)[blk], np.asarray(z)[blk], dt, self.frame_id
                )
                self.writer.write(self.conn, int(ns[start]), bytes(ts.serialize_cdr(msg, CARSTATE)))
            return
        arr = np.tile(self.template, (n, 1))
        lay = self.layout
        arr[:, lay.sec : lay.sec + 4] = (ns // 1_000_000_000).astype('<i4').view(np.uint8).reshape(n, 4)
        arr[:, lay.nsec : lay.nsec + 4] = (ns % 1_000_000_000).astype('<u4').view(np.uint8).reshape(n, 4)
        cols = [np.asarray(c, dtype='<f8') for c in (x, y, z)]
        for k, off in enumerate(lay.xyz):
            if off is not None:
                arr[:, off : off + 8] = np.ascontiguousarray(cols[k]).view(np.uint8).reshape(n, 8)
        levels = None if sound is None or self.sound_conn is None else np.asarray(sound, dtype=np.float64)
        for i in range(n):
            t = int(ns[i])
            if levels is not None:
                self.writer.write(
                    self.sound_conn,
                    t,
                    bytes(ts.serialize_cdr(ts.types[FLOAT64](data=float(levels[i])), FLOAT64)),
                )
            self.writer.write(self.conn, t, arr[i].tobytes())

    def close(self) -> None:
        """Finish the bag."""
        self.writer.close()

    def __enter__(self) -> AccelBagWriter:
        """Context manager entry."""
        return self

    def __exit__(self, *exc: object) -> None:
        """Close on exit."""
        self.close()


def write_bag(path: Path | str, rec: Recording, **kwargs: Any) -> None:
    """Write a whole recording into a new bag (see AccelBagWriter for options)."""
    with AccelBagWriter(path, **kwargs) as w:
        for start in range(0, len(rec), 8192):
            stop = start + 8192
            w.write(
                rec.times[start:stop],
                rec.x[start:stop],
                rec.y[start:stop],
                rec.z[start:stop],
                None if rec.sound is None else rec.sound[start:stop],
            )


__all__ = [
    'STORAGES',
    'AccelBagWriter',
    'BagWriter',
    'DiskFullError',
    'OutputPathError',
    'check_output',
    'write_bag',
]
