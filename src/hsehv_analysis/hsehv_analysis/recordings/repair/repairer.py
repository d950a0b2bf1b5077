"""Repair a bag left by a crash in place, so that every rosbag2 reader (rosbags, ``ros2 bag``) reads it.

MCAP: the file is cut after its last complete record (a chunk cut by the crash is rewritten with the
complete messages it holds, a message index cut after the last chunk is rebuilt) and gets its summary,
footer and embedded rosbag2 metadata, written as :mod:`mcap.records`. sqlite3: the write-ahead log is
checkpointed and the database switched back to a rollback journal. Both get a ``metadata.yaml``.
"""

from __future__ import annotations

import os
import sqlite3
from collections import defaultdict
from contextlib import suppress
from dataclasses import dataclass
from io import BytesIO
from pathlib import Path

import yaml
from mcap.opcode import Opcode
from mcap.records import (
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    McapRecord,
    MessageIndex,
    Metadata,
    MetadataIndex,
    Statistics,
    SummaryOffset,
)
from rosbags.interfaces import Connection, ConnectionExtRosbag2, MessageDefinition, Qos

from hsehv_analysis.recordings.repair.crashed import channel_qos, schema_definition
from hsehv_analysis.recordings.repair.mcap_scan import (
    ChunkInfo,
    McapScan,
    chunk_records,
    iter_records,
    message_head,
    read_record,
    record_bytes,
    scan_mcap,
)
from hsehv_analysis.recordings.repair.qos import dump_qos
from hsehv_analysis.recordings.repair.storage import (
    MAGIC,
    REPAIR_COMMAND,
    RESERVE_NAME,
    RepairError,
    repair_hint,
    sqlite_sidecars,
    sqlite_topics,
    storage_file,
)
from hsehv_analysis.recordings.typestore import bag_typestore


@dataclass
class TopicCount:
    """One topic of a repaired bag."""

    topic: str
    msgtype: str
    serialization_format: str
    qos: list[Qos]
    digest: str
    count: int


def _digest(msgtype: str, msgdef: MessageDefinition) -> str:
    """The RIHS01 type hash of ``msgtype`` from its definition ('' for a type without definition)."""
    try:
        conn = Connection(0, '', msgtype, msgdef, '', 0, ConnectionExtRosbag2('cdr', []), None)
        return bag_typestore([conn]).hash_rihs01(msgtype)
    except Exception:  # a type without definition has no hash to give
        return ''


def metadata_text(
    *, storage: str, file_name: str, topics: list[TopicCount], start: int, end: int, document: bool
) -> str:
    """The rosbag2 (version 9) metadata of a bag, as ``metadata.yaml`` (document) or as embedded text."""
    count = sum(t.count for t in topics)
    start = start if count else 0
    duration = max(0, end - start) if count else 0
    info = {
        'version': 9,
        'storage_identifier': storage,
        'relative_file_paths': [file_name],
        'duration': {'nanoseconds': duration},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': count,
        'topics_with_message_count': [
            {
                'topic_metadata': {
                    'name': t.topic,
                    'type': t.msgtype,
                    'serialization_format': t.serialization_format,
                    'offered_qos_profiles': dump_qos(t.qos),
                    'type_description_hash': t.digest,
                },
                'message_count': t.count,
            }
            for t in topics
        ],
        'compression_format': '',
        'compression_mode': '',
        'files': [
            {
                'path': file_name,
                'starting_time': {'nanoseconds_since_epoch': start},
                'duration': {'nanoseconds': duration},
                'message_count': count,
            }
        ],
        'custom_data': {'repaired_by': REPAIR_COMMAND},
        'ros_distro': 'rosbags',
    }
    return yaml.safe_dump(
        {'rosbag2_bagfile_information': info} if document else info,
        default_flow_style=False,
        allow_unicode=True,
    )


def _write_metadata_yaml(folder: Path, text: str) -> None:
    tmp = folder / 'metadata.yaml.tmp'
    tmp.write_text(text, 'utf8')
    tmp.replace(folder / 'metadata.yaml')


def _write_or_fail(folder: Path, text: str) -> None:
    try:
        _write_metadata_yaml(folder, text)
    except OSError as err:
        msg = f'{folder}: cannot write metadata.yaml ({err.strerror})'
        raise RepairError(msg) from None


# ---------------------------------------------------------------------------------------------------
# MCAP: new index records, summary and footer


def _message_indexes(entries: dict[int, list[tuple[int, int]]]) -> list[tuple[int, bytes]]:
    return [(cid, record_bytes(MessageIndex(cid, entries[cid]))) for cid in sorted(entries)]


def _new_chunk(
    records: list[tuple[int, bytes]],
) -> tuple[bytes, list[tuple[int, bytes]], int, int, dict[int, int]]:
    """An uncompressed chunk record of ``records`` and its message index records."""
    buf = BytesIO()
    entries: dict[int, list[tuple[int, int]]] = defaultdict(list)
    t0, t1 = 2**63 - 1, 0
    for op, rec in records:
        if op == Opcode.MESSAGE:
            cid, t = message_head(rec)
            t0, t1 = min(t0, t), max(t1, t)
            entries[cid].append((t, buf.tell()))
        buf.write(_raw_record(op, rec))
    data = buf.getvalue()
    chunk = Chunk(
        compression='',
        data=data,
        message_end_time=t1,
        message_start_time=t0,
        uncompressed_crc=0,
        uncompressed_size=len(data),
    )
    counts = {cid: len(v) for cid, v in entries.items()}
    return record_bytes(chunk), _message_indexes(entries), t0, t1, counts


def _raw_record(op: int, content: bytes) -> bytes:
    """A record from its opcode and content, as found in the file (kept byte for byte)."""
    return bytes([op]) + len(content).to_bytes(8, 'little') + content


def _chunk_index(c: ChunkInfo) -> ChunkIndex:
    return ChunkIndex(
        chunk_length=c.length,
        chunk_start_offset=c.start,
        compression=c.compression,
        compressed_size=c.compressed_size,
        message_end_time=c.message_end_time,
        message_index_length=c.message_index_length,
        message_index_offsets=dict(sorted(c.message_indexes.items(), key=lambda x: x[1])),
        message_start_time=c.message_start_time,
        uncompressed_size=c.uncompressed_size,
    )


def _summary(scan: McapScan, metadata_text: str, at: int) -> bytes:
    """Metadata record, DataEnd, summary, summary offsets and footer, to be written at offset ``at``."""
    out = BytesIO()
    metadata_start = at
    out.write(record_bytes(Metadata('rosbag2', {'serialized_metadata': metadata_text})))
    metadata_len = out.tell()
    out.write(record_bytes(DataEnd(0)))
    summary_start = at + out.tell()
    groups: list[SummaryOffset] = []

    def group(op: int, records: list[McapRecord]) -> None:
        if records:
            start = at + out.tell()
            out.write(record_bytes(*records))
            groups.append(
                SummaryOffset(group_opcode=op, group_start=start, group_length=at + out.tell() - start)
            )

    group(Opcode.SCHEMA, [s for _, s in sorted(scan.schemas.items())])
    group(Opcode.CHANNEL, [c for _, c in sorted(scan.channels.items())])
    group(Opcode.CHUNK_INDEX, [_chunk_index(c) for c in scan.chunks])
    group(Opcode.METADATA_INDEX, [MetadataIndex(offset=metadata_start, length=metadata_len, name='rosbag2')])
    stats = Statistics(
        attachment_count=0,
        channel_count=len(scan.channels),
        channel_message_counts=dict(sorted(scan.counts.items())),
        chunk_count=len(scan.chunks),
        message_count=scan.message_count,
        message_end_time=scan.end_time,
        message_start_time=scan.start_time if scan.message_count else 0,
        metadata_count=1,
        schema_count=len(scan.schemas),
    )
    group(Opcode.STATISTICS, [stats])
    summary_offset_start = at + out.tell()
    out.write(record_bytes(*groups))
    out.write(
        record_bytes(
            Footer(summary_start=summary_start, summary_offset_start=summary_offset_start, summary_crc=0)
        )
    )
    out.write(MAGIC)
    return out.getvalue()


# ---------------------------------------------------------------------------------------------------
# Repair


@dataclass
class RepairResult:
    """What :func:`repair` did."""

    path: Path
    storage: str
    messages: int
    topics: int
    actions: list[str]

    def line(self) -> str:
        """One line for the command line."""
        what = '; '.join(self.actions) if self.actions else 'nothing to repair'
        topics = f'{self.topics} topic' + ('' if self.topics == 1 else 's')
        return f'{self.path}: {self.messages} messages on {topics}; {what}'


def _mcap_topics(scan: McapScan) -> list[TopicCount]:
    out = []
    for cid, ch in sorted(scan.channels.items()):
        schema = scan.schemas.get(ch.schema_id)
        name = schema.name if schema is not None else ''
        out.append(
            TopicCount(
                ch.topic,
                name,
                ch.message_encoding,
                channel_qos(ch),
                _digest(name, schema_definition(schema)),
                scan.counts.get(cid, 0),
            )
        )
    return out


def _reindex_last_chunk(scan: McapScan, file: Path, cut_at: int, tail: bytearray) -> None:
    """The crash cut the message index after the last chunk: index it anew into ``tail``."""
    last = scan.chunks[-1]
    with file.open('rb') as f:
        f.seek(last.start)
        chunk = f.read(last.length)
    _, records = chunk_records(chunk[9:], partial=False)
    entries: dict[int, list[tuple[int, int]]] = defaultdict(list)
    for off, op, rec in iter_records(records):
        if op == Opcode.MESSAGE:
            cid, log_time = message_head(rec)
            entries[cid].append((log_time, off))
    last.message_indexes = {}
    for cid, blob in _message_indexes(entries):
        last.message_indexes[cid] = cut_at + len(tail)
        tail += blob
    last.message_index_length = len(tail)
    last.index_complete = True


def _rewrite_partial_chunk(scan: McapScan, cut_at: int, tail: bytearray) -> None:
    """Append to ``tail`` a new chunk of the complete messages of the chunk cut by the crash."""
    blob, indexes, t0, t1, counts = _new_chunk(scan.partial_records)
    chunk = read_record(Chunk, blob[9:])
    info = ChunkInfo(cut_at + len(tail), len(blob), t0, t1, '', len(chunk.data), chunk.uncompressed_size)
    info.counts = counts
    for cid, n in counts.items():
        scan.counts[cid] += n
    scan.start_time, scan.end_time = min(scan.start_time, t0), max(scan.end_time, t1)
    tail += blob
    for cid, ib in indexes:
        info.message_indexes[cid] = cut_at + len(tail)
        tail += ib
    info.message_index_length = cut_at + len(tail) - (info.start + info.length)
    info.index_complete = True
    scan.chunks.append(info)


def _footer_only(file: Path, scan: McapScan, err: OSError) -> None:
    """No room for the index (a full disk): a footer without summary (60 bytes) still makes the file a
    valid MCAP that readers scan; the messages of a cut chunk are given up."""
    try:
        with file.open('r+b') as f:
            f.truncate(scan.end if scan.partial_chunk is None else min(scan.end, scan.partial_chunk))
            f.seek(0, os.SEEK_END)
            f.write(record_bytes(DataEnd(0), Footer(0, 0, 0)) + MAGIC)
            f.flush()
            os.fsync(f.fileno())
    except OSError:
        msg = f'{file}: cannot write the index ({err.strerror}); free some space and repair again'
        raise RepairError(msg) from None


def _repair_mcap(path: Path, file: Path) -> RepairResult:
    scan = scan_mcap(file)
    folder = path if path.is_dir() else None
    actions: list[str] = []
    if scan.loose_messages:
        msg = f'{file}: messages outside chunks (not written by rosbags): cannot repair in place'
        raise RepairError(msg)
    if not scan.footer or not scan.summary_start:
        tail = bytearray()
        cut_at = scan.end
        if scan.chunks and not scan.chunks[-1].index_complete:
            last = scan.chunks[-1]
            cut_at = last.start + last.length
            _reindex_last_chunk(scan, file, cut_at, tail)
            actions.append('rebuilt the message index of the last chunk')
        if scan.partial_chunk is not None:
            cut_at = min(cut_at, scan.partial_chunk) if not tail else cut_at
            kept = scan.partial_messages
            if scan.partial_compression:
                actions.append(f'dropped a {scan.partial_compression} chunk cut by the crash (unreadable)')
            elif scan.partial_records:
                _rewrite_partial_chunk(scan, cut_at, tail)
                actions.append(f'rewrote the chunk cut by the crash with its {kept} complete messages')
        dropped = scan.size - cut_at
        if dropped:
            actions.insert(0, f'cut {dropped} bytes after the last complete record')
        meta = metadata_text(
            storage='mcap',
            file_name=file.name,
            topics=_mcap_topics(scan),
            start=scan.start_time,
            end=scan.end_time,
            document=False,
        )
        summary = _summary(scan, meta, cut_at + len(tail))
        try:
            with file.open('r+b') as f:
                f.truncate(cut_at)
                f.seek(cut_at)
                f.write(bytes(tail))
                f.write(summary)
                f.flush()
                os.fsync(f.fileno())
            actions.append('wrote summary and footer')
        except OSError as err:
            _footer_only(file, scan, err)
            scan = scan_mcap(file)
            actions = [a for a in actions if not a.startswith(('rewrote', 'rebuilt'))]
            actions.append(
                f'no room for the index ({err.strerror}): wrote a footer only; '
                f'free some space and run `{repair_hint(path)}` again for a full index'
            )
    topics = _mcap_topics(scan)
    if folder is not None and not (folder / 'metadata.yaml').is_file():
        text = metadata_text(
            storage='mcap',
            file_name=file.name,
            topics=topics,
            start=scan.start_time,
            end=scan.end_time,
            document=True,
        )
        _write_or_fail(folder, text)
        actions.append('wrote metadata.yaml')
    return RepairResult(path, 'mcap', scan.message_count, len(topics), actions)


def _repair_sqlite(path: Path, file: Path) -> RepairResult:
    folder = path if path.is_dir() else None
    actions: list[str] = []
    side = sqlite_sidecars(file)
    try:
        db = sqlite3.connect(str(file))
        try:
            rows = sqlite_topics(db, file)
            check = db.execute('PRAGMA quick_check').fetchone()[0]
            if check != 'ok':
                msg = f'{file}: database is corrupt ({check}); cannot repair'
                raise RepairError(msg)
            mode = db.execute('PRAGMA journal_mode').fetchone()[0]
            if mode == 'wal':
                db.execute('PRAGMA wal_checkpoint(TRUNCATE)')
                db.execute('PRAGMA journal_mode=DELETE')
                actions.append('applied the write-ahead log')
            elif side:
                actions.append(f'rolled back the unfinished transaction in {side[0].name}')
            t0, t1 = db.execute('SELECT MIN(timestamp), MAX(timestamp) FROM messages').fetchone()
            topics = [
                TopicCount(
                    t.topic,
                    t.msgtype,
                    t.serialization_format,
                    t.qos,
                    t.digest or _digest(t.msgtype, t.msgdef),
                    t.count,
                )
                for t in rows
            ]
            tables = {r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type='table'")}
            start, end = (int(t0), int(t1)) if t0 is not None else (0, 0)
            if 'metadata' in tables and db.execute('SELECT count(*) FROM metadata').fetchone()[0] == 0:
                embedded = metadata_text(
                    storage='sqlite3',
                    file_name=file.name,
                    topics=topics,
                    start=start,
                    end=end,
                    document=False,
                )
                db.execute(
                    'INSERT INTO metadata(metadata_version, metadata) VALUES(?, ?)', (9, embedded.strip())
                )
                db.commit()
                actions.append('wrote the metadata row')
        finally:
            db.close()
    except sqlite3.Error as err:
        msg = f'{file}: cannot repair the database ({err})'
        raise RepairError(msg) from None
    for p in sqlite_sidecars(file):
        if p.stat().st_size == 0:
            with suppress(OSError):
                p.unlink()
    with suppress(OSError):
        Path(f'{file}-shm').unlink()
    if folder is not None and not (folder / 'metadata.yaml').is_file():
        text = metadata_text(
            storage='sqlite3', file_name=file.name, topics=topics, start=start, end=end, document=True
        )
        _write_or_fail(folder, text)
        actions.append('wrote metadata.yaml')
    return RepairResult(path, 'sqlite3', sum(t.count for t in topics), len(topics), actions)


def repair(path: Path | str) -> RepairResult:
    """Repair the bag folder (or storage file) at ``path`` in place; RepairError if it cannot."""
    path = Path(path)
    if not path.exists():
        msg = f'{path}: no such file or directory'
        raise RepairError(msg)
    if not path.is_dir() and not path.is_file():
        msg = f'{path}: not a regular file or folder'
        raise RepairError(msg)
    if path.is_dir():
        with suppress(OSError):
            (path / RESERVE_NAME).unlink()  # gives the space back first: the index may need it
    file = storage_file(path)
    if not os.access(file, os.W_OK) or (path.is_dir() and not os.access(path, os.W_OK)):
        msg = f'{path}: not writable; copy the bag to a writable place and repair the copy'
        raise RepairError(msg)
    if file.suffix == '.mcap':
        return _repair_mcap(path, file)
    if file.suffix == '.db3':
        return _repair_sqlite(path, file)
    msg = f'{file}: not a rosbag2 storage file (.mcap or .db3)'
    raise RepairError(msg)
