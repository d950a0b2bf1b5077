"""Streaming acceleration (and sound) samples out of bags: rosbag2 (MCAP, sqlite3), ROS 1, crashed bags.

Acceleration topics: ``sensor_msgs/msg/Imu`` (linear_acceleration), ``geometry_msgs/msg/AccelStamped``
(accel.linear) and ``hsehv_msgs/msg/CarState`` (x = 0, y = floor_acceleration, z = car_acceleration).
Sound: ``std_msgs/msg/Float64`` in dB(A), held from one message to the next.

``BagSource.chunks`` yields recordings of at most ``chunk`` samples, decoded in batches
(:mod:`hsehv_analysis.recordings.cdr`) with the message definitions the bag carries
(:func:`hsehv_analysis.recordings.typestore.bag_typestore`). A bag left by a crash (no metadata.yaml, an MCAP
without footer, an sqlite3 write-ahead log beside the database) is read up to its last complete
message through :class:`hsehv_analysis.recordings.repair.CrashedBag`, with a warning that names the repair
command. A message that cannot be decoded is counted and skipped. A rosbag2 MCAP or sqlite3 bag is
read in bulk (:func:`hsehv_analysis.recordings.bulkread.bulk_blocks`: the same messages in the same order, in
the same batches, thousands at a time); any other message by message.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from rosbags.interfaces import Connection
from rosbags.rosbag1 import Reader as Reader1
from rosbags.rosbag2 import Reader as Reader2
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Typestore

from hsehv_analysis.errors import RecordingError, TopicNotFoundError, UnsupportedFormatError
from hsehv_analysis.iso.clock import StreamClock
from hsehv_analysis.recordings.bulkread import BagReader, Batch, Batches, bulk_blocks
from hsehv_analysis.recordings.cdr import Encoding, decode_batch, decode_carstate
from hsehv_analysis.recordings.recording import Recording, parse_axes
from hsehv_analysis.recordings.repair import CrashedBag, RepairError, needs_recovery, storage_file
from hsehv_analysis.recordings.typestore import ACCEL_TYPES, CARSTATE, FLOAT64, bag_typestore

ROS1_MAGIC = b'#ROSBAG V2.0\n'
FloatArray = npt.NDArray[np.float64]


def is_ros1_bag(path: Path) -> bool:
    """True if ``path`` is a regular ROS 1 bag file (by its magic line)."""
    if not path.is_file():
        return False
    try:
        with path.open('rb') as f:
            return f.read(len(ROS1_MAGIC)) == ROS1_MAGIC
    except OSError:
        return False


def _first_line(err: BaseException) -> str:
    text = str(err).strip()
    return text.splitlines()[0] if text else type(err).__name__


@dataclass
class OpenBag:
    """An opened bag: its reader, message encoding, typestore and what was noticed while opening."""

    reader: Any
    encoding: Encoding
    store: Typestore
    warnings: list[str]


def open_bag(path: Path) -> OpenBag:
    """Open the bag at ``path`` with the reader that fits it; RecordingError with one line if none does."""
    if not path.exists():
        msg = f'{path}: no such file or directory'
        raise RecordingError(msg)
    if not path.is_file() and not path.is_dir():
        msg = f'{path}: not a regular file or folder (FIFO, device or socket)'
        raise RecordingError(msg)
    warnings: list[str] = []
    try:
        if path.is_file() and (path.suffix == '.bag' or is_ros1_bag(path)):
            reader: Any = Reader1(path)
            reader.open()
            store = bag_typestore(reader.connections, default=get_typestore(Stores.ROS1_NOETIC))
            return OpenBag(reader, 'ros1', store, warnings)
        if path.is_dir() and not (path / 'metadata.yaml').is_file():
            storage_file(path)  # one clear line when the folder holds no or several storage files
        why = needs_recovery(path)
        if why is not None:
            file = storage_file(path)
            if why == 'no metadata.yaml' and needs_recovery(file) is None:
                reader = Reader2(file)  # a complete storage file whose metadata.yaml is missing
                reader.open()
                warnings.append(
                    f'bag folder has no metadata.yaml (read from {file.name}); '
                    f'`python -m hsehv_analysis.repair {path}` writes it'
                )
            else:
                reader = CrashedBag(path)
                warnings.append(reader.warning)
        else:
            reader = BagReader(path)  # rosbags' Reader; an sqlite3 file opened without counting messages
            reader.open()
    except RepairError:
        raise
    except RecordingError:
        raise
    except Exception as err:  # rosbags raises many kinds on corrupt input
        msg = f'{path}: not a readable bag ({type(err).__name__}: {_first_line(err)})'
        raise RecordingError(msg) from None
    return OpenBag(reader, 'cdr', bag_typestore(reader.connections), warnings)


@dataclass
class BagSource:
    """A bag opened for streaming acceleration (and optional sound) samples."""

    path: Path
    topic: str | None = None
    sound_topic: str | None = None
    axes: str = 'x,y,z'
    stamp: str = 'header'
    chunk: int = 8192
    malformed: int = 0
    out_of_order: int = 0
    """Samples dropped because their stamp repeated one or went back [1]."""
    far: int = 0
    """Samples dropped because their stamp was far from the bag's clock (a poison stamp) [1]."""
    msgtype: str = ''
    selected_topic: str = ''
    """The acceleration topic read (set by :meth:`chunks`)."""
    warnings: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        """Accept a string path."""
        self.path = Path(self.path)

    def _select(self, reader: Any) -> tuple[list[Connection], list[Connection] | None]:
        conns = list(reader.connections)
        if self.topic:
            match = [c for c in conns if c.topic in (self.topic, '/' + self.topic.lstrip('/'))]
            if not match:
                have = ', '.join(sorted({f'{c.topic} [{c.msgtype}]' for c in conns})) or 'none'
                msg = f'{self.path}: topic {self.topic!r} not found ({len(conns)} connections in the bag)'
                raise TopicNotFoundError(msg, detail=f'topics: {have}')
            if match[0].msgtype not in ACCEL_TYPES:
                msg = f'{self.path}: topic {self.topic!r} is not of a type in {", ".join(ACCEL_TYPES)}'
                raise TopicNotFoundError(msg, detail=f'its type is {match[0].msgtype}')
        else:
            match = [c for c in conns if c.msgtype in ACCEL_TYPES]
            if not match:
                have = ', '.join(sorted({f'{c.topic} [{c.msgtype}]' for c in conns})) or 'none'
                msg = (
                    f'{self.path}: no acceleration topic ({", ".join(ACCEL_TYPES)}) in the bag '
                    f'(topics: {have})'
                )
                raise TopicNotFoundError(msg)
            match = [c for c in match if c.topic == match[0].topic]
        snd = None
        if self.sound_topic:
            s = [c for c in conns if c.topic in (self.sound_topic, '/' + self.sound_topic.lstrip('/'))]
            if not s:
                msg = f'{self.path}: sound topic {self.sound_topic!r} not found'
                raise TopicNotFoundError(msg)
            if s[0].msgtype != FLOAT64:
                msg = f'{self.path}: sound topic {self.sound_topic!r} must be {FLOAT64}, is {s[0].msgtype}'
                raise TopicNotFoundError(msg)
            snd = s
        self.msgtype = match[0].msgtype
        self.selected_topic = match[0].topic
        return match, snd

    def chunks(self) -> Iterator[Recording]:
        """Yield the acceleration samples as recordings of at most ``chunk`` samples."""
        axes = parse_axes(self.axes)
        bag = open_bag(self.path)
        reader = bag.reader
        self.warnings.extend(w for w in bag.warnings if w not in self.warnings)
        self._store = bag.store
        self._encoding = bag.encoding
        try:
            acc, snd = self._select(reader)
            if self.msgtype == CARSTATE and CARSTATE not in bag.store.fielddefs:
                msg = 'hsehv_msgs message definitions not found (build the workspace or use the source tree)'
                raise UnsupportedFormatError(msg)
            if sum(c.msgcount for c in acc) == 0:
                msg = f'{self.path}: the bag holds no messages on {acc[0].topic}'
                raise RecordingError(msg)
            acc_ids = {c.id for c in acc}
            deserialize = bag.store.deserialize_ros1 if bag.encoding == 'ros1' else bag.store.deserialize_cdr
            raws: list[bytes] = []
            logs: list[int] = []
            sounds: list[float] = []
            level = np.nan
            clock = StreamClock()  # as live: a poison stamp is dropped, it does not drop the rest
            origin = None
            conns = list(acc) + (list(snd) if snd else [])
            blocks = bulk_blocks(reader, acc, snd, store=bag.store) if bag.encoding == 'cdr' else None
            try:
                if blocks is not None:  # the same messages in the same order, thousands at a time
                    bulk = Batches(self, blocks)
                    for batch in bulk:
                        rec, origin = self._emit_arrays(*batch, axes, clock, origin, snd is not None)
                        if rec is not None:
                            yield rec
                for conn, log_ns, raw in () if blocks is not None else reader.messages(connections=conns):
                    if conn.id in acc_ids:
                        raws.append(bytes(raw))
                        logs.append(log_ns)
                        sounds.append(level)
                        if len(raws) >= self.chunk:
                            rec, origin = self._emit(raws, logs, sounds, axes, clock, origin, snd is not None)
                            raws, logs, sounds = [], [], []
                            if rec is not None:
                                yield rec
                    else:
                        try:
                            level = float(deserialize(raw, FLOAT64).data)
                        except Exception:
                            self.malformed += 1
            except (RecordingError, GeneratorExit):
                raise
            except Exception as err:  # truncated or corrupt storage
                msg = f'{self.path}: bag is corrupt or truncated ({type(err).__name__}: {_first_line(err)})'
                raise RecordingError(msg) from None
            last = bulk.last() if blocks is not None else None
            if last is not None:
                rec, origin = self._emit_arrays(*last, axes, clock, origin, snd is not None)
                if rec is not None:
                    yield rec
            if raws:
                rec, origin = self._emit(raws, logs, sounds, axes, clock, origin, snd is not None)
                if rec is not None:
                    yield rec
            clock.finish()
            self.far = clock.far
            if origin is None:
                if self.far:  # decoded, but never 8 in a row on one clock: too few for a ride
                    msg = (
                        f'{self.path}: {self.far} samples on {acc[0].topic}, too few on one clock '
                        f'(at least {clock.confirm_n} in a row) for a ride'
                    )
                else:
                    msg = f'{self.path}: no decodable message on {acc[0].topic} ({self.malformed} malformed)'
                raise RecordingError(msg)
        finally:
            reader.close()

    def _emit(
        self,
        raws: list[bytes],
        logs: list[int],
        sounds: list[float],
        axes: list[tuple[int, float]],
        clock: StreamClock,
        origin: float | None,
        has_sound: bool,
    ) -> tuple[Recording | None, float | None]:
        if self.msgtype == CARSTATE:
            batch = self._decode_blocks(raws, np.asarray(sounds, dtype=np.float64))
        else:
            stamps, xyz, bad = decode_batch(self.msgtype, raws, store=self._store, encoding=self._encoding)
            batch = stamps, xyz, bad, np.asarray(logs, dtype=np.int64), np.asarray(sounds, dtype=np.float64)
        return self._emit_arrays(*batch, axes, clock, origin, has_sound)

    def _decode_blocks(self, raws: list[bytes], sounds: FloatArray) -> Batch:
        """One batch of CarState blocks as samples (each block's stamps from its dt); all at the batch's last
        sound level."""
        stamps, xyz, nbad = decode_carstate(raws, store=self._store)
        self.malformed += nbad
        level = sounds[-1] if sounds.size else np.nan
        return stamps, xyz, np.zeros(stamps.size, dtype=bool), stamps.copy(), np.full(stamps.size, level)

    def _emit_arrays(
        self,
        stamps: npt.NDArray[np.int64],
        xyz: FloatArray,
        bad: npt.NDArray[np.bool_],
        log_ns: npt.NDArray[np.int64],
        sounds: FloatArray,
        axes: list[tuple[int, float]],
        clock: StreamClock,
        origin: float | None,
        has_sound: bool,
    ) -> tuple[Recording | None, float | None]:
        """One batch of decoded messages (stamps [ns], x, y, z, malformed mask, log times, sound levels) as a
        recording on the bag's clock."""
        if bad.any():
            self.malformed += int(bad.sum())
            good = ~bad
            stamps, xyz, log_ns, sounds = stamps[good], xyz[good], log_ns[good], sounds[good]
        if self.stamp == 'log':
            stamps = log_ns
        elif np.all(stamps == 0):
            # Header stamps never filled in (all zero): use the log times. A single zero stamp among
            # others is a valid simulated time 0 (the hsehv simulator starts its clock there).
            stamps = log_ns
        if stamps.size == 0:
            return None, origin
        # One clock: samples going back or repeating a stamp, and stamps far from the clock, dropped.
        stamps, rows = clock.push(stamps, np.column_stack([xyz, sounds]))
        self.out_of_order, self.far = clock.out_of_order, clock.far
        if stamps.size == 0:
            return None, origin
        xyz, level = rows[:, :3], rows[:, 3]
        t = stamps.astype(np.float64) * 1e-9
        if origin is None:
            origin = float(t[0])
        cols = [axes[k][1] * xyz[:, axes[k][0]] for k in range(3)]
        rec = Recording(
            times=t,
            x=cols[0],
            y=cols[1],
            z=cols[2],
            sound=np.array(level, dtype=np.float64) if has_sound else None,
            source=str(self.path),
            origin=origin,
        )
        return rec, origin

    @property
    def dropped(self) -> int:
        """Samples dropped so far: malformed, out of order, far from the clock [1]."""
        return self.malformed + self.out_of_order + self.far

    def summary_warnings(self) -> list[str]:
        """Warnings about how the bag was read and what was skipped, after reading."""
        out = list(self.warnings)
        if self.malformed:
            out.append(f'{self.malformed} malformed messages skipped')
        if self.out_of_order:
            out.append(f'{self.out_of_order} out-of-order or duplicate samples dropped')
        if self.far:
            out.append(f"{self.far} samples stamped far from the bag's clock dropped (poison stamps)")
        return out


__all__ = ['BagSource', 'OpenBag', 'is_ros1_bag', 'open_bag']
