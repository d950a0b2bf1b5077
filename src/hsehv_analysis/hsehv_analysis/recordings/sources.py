"""Open any supported input as one or more streams of recording chunks.

Inputs: rosbag2 bags (folder, .mcap, .db3; also left by a crash), ROS 1 bags (.bag), EVIMP1 text,
phone-app CSV exports (phyphox, Science Journal, Physics Toolbox Sensor Suite, SensorLog; see
:mod:`hsehv_analysis.recordings.phone`) and generic CSV.
A bag gives one stream per acceleration topic; every other input gives one stream. Only regular
files and folders are opened: FIFOs, devices and sockets are refused before anything is read.
"""

from __future__ import annotations

import os
import stat
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hsehv_analysis.errors import ConfigError, RecordingError, TopicNotFoundError, UnsupportedFormatError
from hsehv_analysis.recordings.bagreader import BagSource, OpenBag, is_ros1_bag, open_bag
from hsehv_analysis.recordings.bulkread import bulk_blocks
from hsehv_analysis.recordings.recording import Recording, parse_axes
from hsehv_analysis.recordings.typestore import ACCEL_TYPES
from hsehv_core.paths import special_kind

TIME_UNITS = {'s': 1.0, 'ms': 1e-3, 'us': 1e-6, 'ns': 1e-9}
"""Time units of CSV time columns and their factor to seconds."""


@dataclass
class SourceOptions:
    """Reader options."""

    topic: str | None = None
    """Bag acceleration topic; None: every acceleration topic of the bag, each analysed on its own."""
    sound_topic: str | None = None
    axes: str = 'x,y,z'
    """Source axes for ISO X, Y, Z with signs, e.g. "-y,x,z"."""
    stamp: str = 'header'
    """Bag time source: header stamps or log (receive) times."""
    columns: str | None = None
    """CSV column mapping "t=NAME,x=NAME,y=NAME,z=NAME,sound=NAME" (names or 1-based numbers)."""
    time_unit: str | None = None
    """Unit of the CSV time column: s, ms, us or ns; None: the format's own or s."""
    accel_unit: str | None = None
    """Unit of the CSV acceleration columns: m/s2, g or mg; None: from the header or m/s2."""
    empty_cells: str | None = None
    """CSV empty cells: "interpolate" (asynchronous rows) or "reject"; None: the format's default."""

    def __post_init__(self) -> None:
        """Validate."""
        parse_axes(self.axes)
        if self.stamp not in ('header', 'log'):
            msg = f'stamp must be header or log, got {self.stamp!r}'
            raise ConfigError(msg)
        if self.time_unit is not None and self.time_unit not in TIME_UNITS:
            msg = f'time unit must be one of {", ".join(TIME_UNITS)}, got {self.time_unit!r}'
            raise ConfigError(msg)
        if self.accel_unit is not None and self.accel_unit not in ('m/s2', 'g', 'mg'):
            msg = f'acceleration unit must be m/s2, g or mg, got {self.accel_unit!r}'
            raise ConfigError(msg)
        if self.empty_cells is not None and self.empty_cells not in ('interpolate', 'reject'):
            msg = f'empty cells must be interpolate or reject, got {self.empty_cells!r}'
            raise ConfigError(msg)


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


def detect_format(path: Path) -> str:
    """Return "bag", "evimp1", "csv" or a phone-app format name (see hsehv_analysis.recordings.phone)."""
    kind = check_input_path(path)
    if kind == 'dir':
        bag_files = any(path.glob('*.mcap')) or any(path.glob('*.db3'))
        if not (path / 'metadata.yaml').is_file() and not bag_files:
            msg = f'{path}: directory is not a rosbag2 bag (no metadata.yaml)'
            raise UnsupportedFormatError(msg)
        return 'bag'
    if path.suffix in ('.mcap', '.db3', '.bag') or is_ros1_bag(path):
        return 'bag'
    from hsehv_analysis.recordings.eva import is_evimp1  # noqa: PLC0415

    if is_evimp1(path):
        return 'evimp1'
    from hsehv_analysis.recordings.phone import detect_phone  # noqa: PLC0415

    phone = detect_phone(path)
    if phone is not None:
        return phone
    if path.suffix.lower() in ('.csv', '.tsv', '.txt'):
        return 'csv'
    msg = f'{path}: unsupported format (expected a bag folder, .mcap, .db3, ROS 1 .bag, EVIMP1 text or .csv)'
    raise UnsupportedFormatError(msg)


def _map_axes(chunks: Iterator[Recording], spec: str) -> Iterator[Recording]:
    mapping = parse_axes(spec)
    for rec in chunks:
        cols = (rec.x, rec.y, rec.z)
        mapped = [sign * cols[i] for i, sign in mapping]
        absent = frozenset('xyz'[k] for k, (i, _) in enumerate(mapping) if 'xyz'[i] in rec.absent)
        yield Recording(rec.times, *mapped, sound=rec.sound, source=rec.source, sample_rate=rec.sample_rate,
                        origin=rec.origin, warnings=rec.warnings, absent=absent)


def bag_streams(path: Path, options: SourceOptions) -> list[Stream]:
    """Return one stream per acceleration topic of a rosbag2 bag (or the --topic one)."""
    probe = BagSource(path, topic=options.topic, sound_topic=options.sound_topic)
    bag = open_bag(path)  # the same error messages as reading
    reader = bag.reader
    try:
        conns = [c for c in reader.connections if c.msgtype in ACCEL_TYPES]
        if options.topic:
            probe._select(reader)  # noqa: SLF001 - raises TopicNotFoundError with the topic list
            want = '/' + options.topic.lstrip('/')
            conns = [c for c in conns if '/' + c.topic.lstrip('/') == want]
        if not conns:
            probe._select(reader)  # noqa: SLF001 - raises with the list of topics found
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
        src = BagSource(path, topic=topic, sound_topic=options.sound_topic, axes=options.axes,
                        stamp=options.stamp)
        out.append(Stream(
            source=str(path), format='ros1' if bag.encoding == 'ros1' else 'rosbag2', open=src.chunks,
            topic=topic, msgtype=conn.msgtype,
            frame=frames[topic], summary=src.summary_warnings,
            dropped=lambda src=src: src.dropped,
        ))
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
    except Exception:  # noqa: BLE001 - a corrupt first message: the reader reports it later
        return ''
    return ''


def open_streams(path: Path | str, options: SourceOptions | None = None) -> list[Stream]:
    """Return the streams of an input (one per acceleration topic of a bag, one otherwise)."""
    options = options or SourceOptions()
    path = Path(path)
    fmt = detect_format(path)
    if fmt == 'bag':
        return bag_streams(path, options)
    if options.topic:
        msg = f'{path}: --topic applies to bags only ({fmt} files have no topics)'
        raise ConfigError(msg)
    if fmt == 'evimp1':
        from hsehv_analysis.recordings.eva import iter_evimp1  # noqa: PLC0415

        def opener() -> Iterator[Recording]:
            return iter_evimp1(path)
        rate = _evimp1_rate(path)
    else:
        from hsehv_analysis.recordings.csvfile import csv_layout, iter_csv  # noqa: PLC0415

        layout = csv_layout(path, fmt, options)
        rate = layout.sample_rate

        def opener() -> Iterator[Recording]:
            return iter_csv(path, layout)
    if options.axes != 'x,y,z':
        base = opener

        def opener() -> Iterator[Recording]:
            return _map_axes(base(), options.axes)
    return [Stream(source=str(path), format=fmt, open=opener, sample_rate=rate)]


def _evimp1_rate(path: Path) -> float:
    from hsehv_analysis.recordings.eva import read_header

    return read_header(path)


def open_chunks(
    path: Path | str, options: SourceOptions | None = None,
) -> tuple[Iterator[Recording], float, BagSource | None]:
    """Return (chunk iterator, nominal sample rate or 0, the bag source if a bag) of the first stream.

    Kept for callers that want one stream; :func:`open_streams` gives all of them.
    """
    options = options or SourceOptions()
    path = Path(path)
    if detect_format(path) == 'bag':
        src = BagSource(path, topic=options.topic, sound_topic=options.sound_topic, axes=options.axes,
                        stamp=options.stamp)
        return src.chunks(), 0.0, src
    stream = open_streams(path, options)[0]
    return stream.open(), stream.sample_rate, None


__all__ = ['TIME_UNITS', 'SourceOptions', 'Stream', 'check_input_path', 'detect_format', 'open_chunks',
           'open_streams']
