"""Open any supported input as one or more streams of recording chunks.

Inputs: rosbag2 bags (folder, .mcap, .db3; also left by a crash), ROS 1 bags (.bag), EVIMP1 text,
phone-app CSV exports (phyphox, Science Journal, Physics Toolbox Sensor Suite, SensorLog; see
:mod:`hsehv_analysis.recordings.phone`) and generic CSV.
A bag gives one stream per acceleration topic; every other input gives one stream. Only regular
files and folders are opened: FIFOs, devices and sockets are refused before anything is read.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hsehv_analysis.errors import ConfigError, TopicNotFoundError
from hsehv_analysis.recordings.bagreader import BagSource, OpenBag, open_bag
from hsehv_analysis.recordings.bulkread import bulk_blocks
from hsehv_analysis.recordings.csvfile import csv_layout, iter_csv
from hsehv_analysis.recordings.detect import Detected, check_input_path, detect, detect_format
from hsehv_analysis.recordings.eva import iter_evimp1, read_header
from hsehv_analysis.recordings.options import TIME_UNITS, SourceOptions
from hsehv_analysis.recordings.recording import Recording, parse_axes
from hsehv_analysis.recordings.typestore import ACCEL_TYPES


@dataclass
class Stream:
    """One analysable stream of a source: a bag topic, or the whole of a file."""

    source: str
    """File or folder path."""
    format: str
    """rosbag2, ros1, evimp1, csv, phyphox, science_journal, physics_toolbox or sensorlog."""
    open: Callable[[], Iterator[Recording]]
    """Return a fresh iterator over the stream's chunks."""
    topic: str = ''
    """Acceleration topic (bags); empty for files without topics."""
    msgtype: str = ''
    frame: str = ''
    """frame_id of the first message (bags); empty when the source has no frames."""
    sample_rate: float = 0.0
    """Nominal sample rate [Hz]; 0: from the stamps."""
    summary: Callable[[], list[str]] = field(default=list)
    """Warnings known only after reading (skipped messages)."""
    dropped: Callable[[], int] | None = None
    """Running count of samples the reader dropped (malformed, out of order), or None."""


def _map_axes(chunks: Iterator[Recording], spec: str) -> Iterator[Recording]:
    mapping = parse_axes(spec)
    for rec in chunks:
        cols = (rec.x, rec.y, rec.z)
        mapped = [sign * cols[i] for i, sign in mapping]
        absent = frozenset('xyz'[k] for k, (i, _) in enumerate(mapping) if 'xyz'[i] in rec.absent)
        yield Recording(
            rec.times,
            *mapped,
            sound=rec.sound,
            source=rec.source,
            sample_rate=rec.sample_rate,
            origin=rec.origin,
            warnings=rec.warnings,
            absent=absent,
        )


def bag_streams(path: Path, options: SourceOptions) -> list[Stream]:
    """Return one stream per acceleration topic of a rosbag2 bag (or the --topic one)."""
    probe = BagSource(path, topic=options.topic, sound_topic=options.sound_topic)
    bag = open_bag(path)  # the same error messages as reading
    reader = bag.reader
    try:
        conns = [c for c in reader.connections if c.msgtype in ACCEL_TYPES]
        if options.topic:
            probe._select(reader)  # raises TopicNotFoundError with the topic list
            want = '/' + options.topic.lstrip('/')
            conns = [c for c in conns if '/' + c.topic.lstrip('/') == want]
        if not conns:
            probe._select(reader)  # raises with the list of topics found
            msg = f'{path}: no acceleration topic'
            raise TopicNotFoundError(msg)
        topics: dict[str, Any] = {}
        for c in conns:
            topics.setdefault(c.topic, c)
        frames = {t: _first_frame(bag, c) for t, c in topics.items()}
    finally:
        reader.close()
    out = []
    for topic, conn in topics.items():
        src = BagSource(
            path, topic=topic, sound_topic=options.sound_topic, axes=options.axes, stamp=options.stamp
        )
        out.append(
            Stream(
                source=str(path),
                format='ros1' if bag.encoding == 'ros1' else 'rosbag2',
                open=src.chunks,
                topic=topic,
                msgtype=conn.msgtype,
                frame=frames[topic],
                summary=src.summary_warnings,
                dropped=lambda src=src: src.dropped,
            )
        )
    return out


def _first_frame(bag: OpenBag, conn: Any) -> str:
    deserialize = bag.store.deserialize_ros1 if bag.encoding == 'ros1' else bag.store.deserialize_cdr
    try:
        blocks = bulk_blocks(bag.reader, [conn], None, store=bag.store) if bag.encoding == 'cdr' else None
        if blocks is not None:  # the same first message, without rosbags' per-message merge
            for block in blocks:
                raw = block.buf[block.starts[0] : block.starts[0] + block.sizes[0]].tobytes()
                return str(deserialize(raw, conn.msgtype).header.frame_id)
            return ''
        for _, _, raw in bag.reader.messages(connections=[conn]):
            return str(deserialize(raw, conn.msgtype).header.frame_id)
    except Exception:  # a corrupt first message: the reader reports it later
        return ''
    return ''


def open_streams(path: Path | str, options: SourceOptions | None = None) -> list[Stream]:
    """Return the streams of an input (one per acceleration topic of a bag, one otherwise)."""
    options = options or SourceOptions()
    path = Path(path)
    return _streams(detect(path), options)


def _streams(found: Detected, options: SourceOptions) -> list[Stream]:
    """The streams of a detected input."""
    path, fmt = found.path, found.format
    if fmt == 'bag':
        return bag_streams(path, options)
    if options.topic:
        msg = f'{path}: --topic applies to bags only ({fmt} files have no topics)'
        raise ConfigError(msg)
    if fmt == 'evimp1':

        def opener() -> Iterator[Recording]:
            return iter_evimp1(path)

        rate = read_header(path)
    else:
        layout = csv_layout(path, fmt, options, table=found.table)
        rate = layout.sample_rate

        def opener() -> Iterator[Recording]:
            return iter_csv(path, layout)

    if options.axes != 'x,y,z':
        base = opener

        def opener() -> Iterator[Recording]:
            return _map_axes(base(), options.axes)

    return [Stream(source=str(path), format=fmt, open=opener, sample_rate=rate)]


def open_chunks(
    path: Path | str,
    options: SourceOptions | None = None,
) -> tuple[Iterator[Recording], float, BagSource | None]:
    """Return (chunk iterator, nominal sample rate or 0, the bag source if a bag) of the first stream.

    Kept for callers that want one stream; :func:`open_streams` gives all of them.
    """
    options = options or SourceOptions()
    path = Path(path)
    found = detect(path)
    if found.format == 'bag':
        src = BagSource(
            path, topic=options.topic, sound_topic=options.sound_topic, axes=options.axes, stamp=options.stamp
        )
        return src.chunks(), 0.0, src
    stream = _streams(found, options)[0]
    return stream.open(), stream.sample_rate, None


__all__ = [
    'TIME_UNITS',
    'Detected',
    'SourceOptions',
    'Stream',
    'check_input_path',
    'detect',
    'detect_format',
    'open_chunks',
    'open_streams',
]
