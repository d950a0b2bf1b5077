"""Where a bag's storage file is, whether it was closed, and the sqlite3 topics table.

Shared by the crashed-bag reader (:mod:`.crashed`) and the repairer (:mod:`.repairer`).
"""

from __future__ import annotations

import os
import sqlite3
from dataclasses import dataclass
from pathlib import Path

from rosbags.interfaces import MessageDefinition, MessageDefinitionFormat, Qos

from hsehv_analysis.errors import RecordingError
from hsehv_analysis.recordings.repair.qos import parse_qos_text

MAGIC = b'\x89MCAP0\r\n'
RESERVE_NAME = '.hsehv-reserve'
"""A file of free space the recorder keeps in the bag folder for the index; removed on repair."""
REPAIR_COMMAND = 'python -m hsehv_analysis.repair'
ENCODINGS = {
    'ros2msg': MessageDefinitionFormat.MSG,
    'ros2idl': MessageDefinitionFormat.IDL,
    'omgidl': MessageDefinitionFormat.IDL,
}
"""MCAP schema and rosbag2 message-definition encodings, as rosbags' definition formats."""


class RepairError(RecordingError):
    """A bag cannot be read or repaired; the message says why in one line."""


def repair_hint(path: Path | str) -> str:
    """The command that repairs the bag at ``path``."""
    return f'{REPAIR_COMMAND} {path}'


def storage_files(path: Path) -> list[Path]:
    """The storage files of a bag folder (``*.mcap``, ``*.db3``), sorted by name."""
    return sorted(p for p in path.iterdir() if p.suffix in ('.mcap', '.db3') and p.is_file())


def storage_file(path: Path) -> Path:
    """The one storage file of a bag folder, or the file itself; RepairError if there is not one."""
    if not path.is_dir():
        return path
    files = storage_files(path)
    if not files:
        msg = f'{path}: no .mcap or .db3 file in the folder'
        raise RepairError(msg)
    if len(files) > 1:
        names = ', '.join(p.name for p in files[:5]) + (', ...' if len(files) > 5 else '')
        msg = f'{path}: {len(files)} storage files and no metadata.yaml ({names}): name one file'
        raise RepairError(msg)
    return files[0]


def sqlite_sidecars(db: Path) -> list[Path]:
    """The SQLite write-ahead log or rollback journal left next to ``db``."""
    return [p for p in (Path(f'{db}-wal'), Path(f'{db}-journal')) if p.exists()]


def needs_recovery(path: Path) -> str | None:
    """Why the bag at ``path`` (folder or storage file) was not closed, or None if it looks closed."""
    try:
        db = storage_file(path)
    except RepairError:
        return None
    if path.is_dir() and not (path / 'metadata.yaml').is_file():
        return 'no metadata.yaml'
    if db.suffix == '.db3':
        side = sqlite_sidecars(db)
        if side and side[0].stat().st_size > 0:
            return f'{side[0].name} left beside it'
        return None
    if db.suffix == '.mcap':
        try:
            with db.open('rb') as f:
                f.seek(0, os.SEEK_END)
                if f.tell() < len(MAGIC) * 2:
                    return 'file too short'
                f.seek(-len(MAGIC), os.SEEK_END)
                if f.read(len(MAGIC)) != MAGIC:
                    return 'MCAP without footer'
        except OSError:
            return None
    return None


@dataclass
class SqliteTopic:
    """One row of a rosbag2 sqlite3 ``topics`` table, with its message count and definition."""

    id: int
    topic: str
    msgtype: str
    serialization_format: str
    qos: list[Qos]
    digest: str
    count: int
    msgdef: MessageDefinition


def sqlite_topics(db: sqlite3.Connection, path: Path) -> list[SqliteTopic]:
    """The topics of a rosbag2 sqlite3 database (any schema version) with their message counts."""
    tables = {r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type='table'")}
    if not {'topics', 'messages'} <= tables:
        msg = f'{path}: not a rosbag2 sqlite3 database (no topics/messages tables)'
        raise RepairError(msg)
    cols = {r[1] for r in db.execute('PRAGMA table_info(topics)')}
    defs: dict[str, tuple[str, str]] = {}
    if 'message_definitions' in tables:
        query = 'SELECT topic_type, encoding, encoded_message_definition FROM message_definitions'
        defs = {name: (enc, text) for name, enc, text in db.execute(query)}
    qos_col = 'offered_qos_profiles' if 'offered_qos_profiles' in cols else "''"
    hash_col = 'type_description_hash' if 'type_description_hash' in cols else "''"
    rows = db.execute(
        f'SELECT topics.id, name, type, serialization_format, {qos_col}, {hash_col}, count(messages.id) '
        'FROM topics LEFT JOIN messages ON topics.id = messages.topic_id '
        'GROUP BY topics.id ORDER BY topics.id',
    ).fetchall()
    out = []
    for cid, topic, msgtype, fmt, qos, digest, count in rows:
        enc, text = defs.get(msgtype, ('', ''))
        msgdef = MessageDefinition(ENCODINGS.get(enc, MessageDefinitionFormat.NONE), text)
        out.append(SqliteTopic(cid, topic, msgtype, fmt, parse_qos_text(qos), digest or '', count, msgdef))
    return out
