"""A bag that was not closed, read up to its last complete message.

MCAP through the tolerant scan of :mod:`.mcap_scan` (the messages of a cut uncompressed chunk are
read up to the last complete one); sqlite3 through SQLite itself, read-only, which applies the
write-ahead log that rosbags' ``immutable`` open would ignore.
"""

from __future__ import annotations

import sqlite3
from collections.abc import Iterator, Sequence
from pathlib import Path

from mcap.opcode import Opcode
from mcap.records import Channel, Schema
from rosbags.interfaces import (
    Connection,
    ConnectionExtRosbag2,
    MessageDefinition,
    MessageDefinitionFormat,
    Qos,
)

from hsehv_analysis.recordings.repair.mcap_scan import McapScan, iter_mcap_messages, message_head, scan_mcap
from hsehv_analysis.recordings.repair.qos import parse_qos_text
from hsehv_analysis.recordings.repair.storage import (
    ENCODINGS,
    RepairError,
    needs_recovery,
    repair_hint,
    sqlite_topics,
    storage_file,
)


def channel_qos(channel: Channel) -> list[Qos]:
    """The QoS profiles rosbag2 keeps in an MCAP channel's metadata (none if absent or unreadable)."""
    return parse_qos_text(channel.metadata.get('offered_qos_profiles', ''))


def schema_definition(schema: Schema | None) -> MessageDefinition:
    """The message definition an MCAP schema holds (an empty one without schema)."""
    if schema is None:
        return MessageDefinition(MessageDefinitionFormat.NONE, '')
    return MessageDefinition(
        ENCODINGS.get(schema.encoding, MessageDefinitionFormat.NONE), schema.data.decode(errors='replace')
    )


class CrashedBag:
    """A bag that was not closed, read up to its last complete message.

    The same small interface as rosbags' readers: :attr:`connections`, :attr:`message_count`,
    :meth:`messages` yielding (connection, log time [ns], raw data), :meth:`close`. :attr:`reason`
    says what was found wrong; :attr:`warning` is the sentence to show a user.
    """

    def __init__(self, path: Path | str) -> None:
        """Open the bag folder or storage file ``path``."""
        self.path = Path(path)
        self.file = storage_file(self.path)
        self.reason = needs_recovery(self.path) or 'not closed'
        self.connections: list[Connection] = []
        self._db: sqlite3.Connection | None = None
        self._scan: McapScan | None = None
        if self.file.suffix == '.mcap':
            self._open_mcap()
        elif self.file.suffix == '.db3':
            self._open_sqlite()
        else:
            msg = f'{self.file}: not a rosbag2 storage file (.mcap or .db3)'
            raise RepairError(msg)

    @property
    def warning(self) -> str:
        """One sentence for the user: what was read and how to repair the bag."""
        return (
            f'bag was not closed ({self.reason}; a recorder crash?): read up to its last complete '
            f'message ({self.message_count} messages); `{repair_hint(self.path)}` rebuilds its index'
        )

    def _open_mcap(self) -> None:
        scan = scan_mcap(self.file)
        self._scan = scan
        partial: dict[int, int] = {}
        for op, rec in scan.partial_records:
            if op == Opcode.MESSAGE:
                cid, _ = message_head(rec)
                partial[cid] = partial.get(cid, 0) + 1
        for cid, ch in sorted(scan.channels.items()):
            schema = scan.schemas.get(ch.schema_id)
            self.connections.append(
                Connection(
                    cid,
                    ch.topic,
                    schema.name if schema is not None else '',
                    schema_definition(schema),
                    '',
                    scan.counts.get(cid, 0) + partial.get(cid, 0),
                    ConnectionExtRosbag2(ch.message_encoding, channel_qos(ch)),
                    self,
                )
            )
        self.message_count = scan.message_count + scan.partial_messages

    def _open_sqlite(self) -> None:
        try:
            db = sqlite3.connect(f'file:{self.file}?mode=ro', uri=True)
            topics = sqlite_topics(db, self.file)
        except sqlite3.Error as err:
            msg = f'{self.file}: cannot read the database ({err}); `{repair_hint(self.path)}` may recover it'
            raise RepairError(msg) from None
        for t in topics:
            ext = ConnectionExtRosbag2(t.serialization_format, t.qos)
            self.connections.append(
                Connection(t.id, t.topic, t.msgtype, t.msgdef, t.digest, t.count, ext, self)
            )
        self.message_count = sum(c.msgcount for c in self.connections)
        self._db = db

    def messages(self, connections: Sequence[Connection] = ()) -> Iterator[tuple[Connection, int, bytes]]:
        """(connection, log time [ns], raw data) of the complete messages on ``connections`` (all: empty)."""
        wanted = {c.id: c for c in (connections or self.connections)}
        if self._scan is not None:
            for cid, log_time, data in iter_mcap_messages(self.file, self._scan.data_start):
                conn = wanted.get(cid)
                if conn is not None:
                    yield conn, log_time, data
            return
        assert self._db is not None
        ids = ','.join(str(int(i)) for i in wanted)
        try:
            for cid, log_time, data in self._db.execute(
                f'SELECT topic_id, timestamp, data FROM messages WHERE topic_id IN ({ids}) '
                'ORDER BY timestamp, id'
            ):
                yield wanted[cid], int(log_time), bytes(data)
        except sqlite3.Error as err:
            msg = f'{self.file}: database read failed ({err}); `{repair_hint(self.path)}` may recover it'
            raise RepairError(msg) from None

    def close(self) -> None:
        """Release the file."""
        if self._db is not None:
            self._db.close()
            self._db = None

    def __enter__(self) -> CrashedBag:
        """Context manager entry."""
        return self

    def __exit__(self, *exc: object) -> None:
        """Close on exit."""
        self.close()
