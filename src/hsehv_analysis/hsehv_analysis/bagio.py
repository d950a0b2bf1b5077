"""rosbag2 (MCAP and sqlite3) reading and writing with rosbags.

Acceleration topics: ``sensor_msgs/msg/Imu`` (linear_acceleration), ``geometry_msgs/msg/AccelStamped``
(accel.linear) and ``hsehv_msgs/msg/CarState`` (x = 0, y = floor_acceleration, z = car_acceleration).
Sound: ``std_msgs/msg/Float64`` in dB(A), held from one message to the next.

Reading is streamed: ``BagSource.chunks`` yields recordings of at most ``chunk`` samples. Messages of
one type and one frame_id length have fixed CDR offsets; those are decoded in batches with numpy
(offsets found once by serialising a template with sentinel values), anything else goes through
``Typestore.deserialize_cdr``. A message that cannot be decoded is counted and skipped.
"""

from __future__ import annotations

import os
import struct
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from .errors import RecordingError, TopicNotFoundError, UnsupportedFormatError
from .recording import Recording

FloatArray = npt.NDArray[np.float64]

IMU = 'sensor_msgs/msg/Imu'
ACCEL = 'geometry_msgs/msg/AccelStamped'
CARSTATE = 'hsehv_msgs/msg/CarState'
FLOAT64 = 'std_msgs/msg/Float64'
ACCEL_TYPES = (IMU, ACCEL, CARSTATE)
STORE = Stores.ROS2_JAZZY
_SENT_SEC = 0x5A5A5A51
_SENT_NSEC = 0x3A5A5A52
_SENT = (1.0000000000001e-300, 2.0000000000003e-300, 3.0000000000007e-300)

_TYPESTORE: Typestore | None = None


def _msg_dirs() -> list[Path]:
    dirs = []
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if prefix:
            dirs.append(Path(prefix) / 'share' / 'hsehv_msgs' / 'msg')
    here = Path(__file__).resolve()
    dirs.append(here.parents[2] / 'hsehv_msgs' / 'msg')
    if len(here.parents) > 5:
        dirs.append(here.parents[5] / 'hsehv_msgs' / 'share' / 'hsehv_msgs' / 'msg')
    return dirs


def typestore() -> Typestore:
    """Return the Jazzy typestore with the hsehv_msgs messages registered (when found)."""
    global _TYPESTORE  # noqa: PLW0603
    if _TYPESTORE is None:
        store = get_typestore(STORE)
        for d in _msg_dirs():
            if (d / 'CarState.msg').is_file():
                types: dict[str, Any] = {}
                for f in sorted(d.glob('*.msg')):
                    types.update(get_types_from_msg(f.read_text(), f'hsehv_msgs/msg/{f.stem}'))
                store.register(types)
                break
        _TYPESTORE = store
    return _TYPESTORE


def make_message(msgtype: str, stamp_ns: int, x: float, y: float, z: float, frame_id: str = '') -> object:
    """Build an acceleration message of msgtype (x, y, z in m/s^2)."""
    ts = typestore()
    T = ts.types
    stamp = T['builtin_interfaces/msg/Time'](sec=int(stamp_ns // 1_000_000_000), nanosec=int(stamp_ns % 1_000_000_000))
    header = T['std_msgs/msg/Header'](stamp=stamp, frame_id=frame_id)
    vec = T['geometry_msgs/msg/Vector3']
    if msgtype == IMU:
        return T[IMU](
            header=header,
            orientation=T['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=0.0, w=1.0),
            orientation_covariance=np.zeros(9),
            angular_velocity=vec(x=0.0, y=0.0, z=0.0),
            angular_velocity_covariance=np.zeros(9),
            linear_acceleration=vec(x=x, y=y, z=z),
            linear_acceleration_covariance=np.zeros(9),
        )
    if msgtype == ACCEL:
        return T[ACCEL](header=header, accel=T['geometry_msgs/msg/Accel'](linear=vec(x=x, y=y, z=z), angular=vec(x=0.0, y=0.0, z=0.0)))
    if msgtype == CARSTATE:
        if CARSTATE not in T:
            msg = 'hsehv_msgs message definitions not found (build the workspace or use the source tree)'
            raise UnsupportedFormatError(msg)
        return carstate_block(stamp_ns, np.array([y]), np.array([z]), 0.0, frame_id)
    msg = f'unsupported acceleration type {msgtype}; expected one of {", ".join(ACCEL_TYPES)}'
    raise UnsupportedFormatError(msg)


def carstate_block(stamp_ns: int, y: FloatArray, z: FloatArray, dt: float, frame_id: str = '') -> object:
    """Build a hsehv_msgs/CarState block (floor acceleration y, car acceleration z, period dt)."""
    T = typestore().types
    stamp = T['builtin_interfaces/msg/Time'](sec=int(stamp_ns // 1_000_000_000), nanosec=int(stamp_ns % 1_000_000_000))
    header = T['std_msgs/msg/Header'](stamp=stamp, frame_id=frame_id)
    n = len(y)
    zero = np.zeros(n)
    return T[CARSTATE](
        header=header, trip=0, first_sequence=0, dt=float(dt), floor_point_offset=0.0,
        trip_time=np.arange(n) * dt, y=zero, theta=zero, y_dot=zero, theta_dot=zero,
        y_ddot=np.asarray(y, dtype=np.float64), theta_ddot=zero,
        floor_acceleration=np.asarray(y, dtype=np.float64), car_speed=zero,
        car_acceleration=np.asarray(z, dtype=np.float64), trip_end=False,
    )


def decode_carstate(raws: list[bytes]) -> tuple[npt.NDArray[np.int64], FloatArray, int]:
    """Decode CarState blocks into per-sample stamps [ns] and xyz; return also the malformed count."""
    ts = typestore()
    stamps, rows, bad = [], [], 0
    for raw in raws:
        try:
            msg: Any = ts.deserialize_cdr(raw, CARSTATE)
            st = msg.header.stamp
            ns0 = int(st.sec) * 1_000_000_000 + int(st.nanosec)
            y = np.asarray(msg.floor_acceleration, dtype=np.float64)
            z = np.asarray(msg.car_acceleration, dtype=np.float64)
            if y.size != z.size:
                raise ValueError('array lengths differ')
        except Exception:  # noqa: BLE001 - malformed message
            bad += 1
            continue
        stamps.append(ns0 + np.round(np.arange(y.size) * float(msg.dt) * 1e9).astype(np.int64))
        rows.append(np.column_stack([np.zeros(y.size), y, z]))
    if not rows:
        return np.zeros(0, dtype=np.int64), np.zeros((0, 3)), bad
    return np.concatenate(stamps), np.vstack(rows), bad


def extract(msgtype: str, msg: Any) -> tuple[int, float, float, float]:
    """Return (stamp_ns, x, y, z) of a deserialised acceleration message."""
    st = msg.header.stamp
    ns = int(st.sec) * 1_000_000_000 + int(st.nanosec)
    if msgtype == IMU:
        v = msg.linear_acceleration
        return ns, v.x, v.y, v.z
    if msgtype == ACCEL:
        v = msg.accel.linear
        return ns, v.x, v.y, v.z
    msg_ = f'{msgtype} is decoded by decode_carstate'
    raise UnsupportedFormatError(msg_)


@dataclass(frozen=True)
class Layout:
    """Fixed CDR layout of one message type with one frame_id length."""

    size: int
    sec: int
    nsec: int
    xyz: tuple[int | None, int | None, int | None]


_LAYOUTS: dict[tuple[str, int], Layout] = {}


def layout(msgtype: str, frame_len: int) -> Layout:
    """Return (and cache) the byte offsets of stamp and x, y, z for a frame_id length."""
    key = (msgtype, frame_len)
    if key not in _LAYOUTS:
        ts = typestore()
        stamp = _SENT_SEC * 1_000_000_000 + _SENT_NSEC
        raw = bytes(ts.serialize_cdr(make_message(msgtype, stamp, *_SENT, frame_id='f' * frame_len), msgtype))

        def find(pattern: bytes) -> int | None:
            i = raw.find(pattern)
            return i if i >= 0 else None

        sec = find(struct.pack('<i', _SENT_SEC))
        nsec = find(struct.pack('<I', _SENT_NSEC))
        xyz = tuple(find(struct.pack('<d', v)) for v in _SENT)
        assert sec is not None and nsec is not None
        _LAYOUTS[key] = Layout(len(raw), sec, nsec, xyz)  # type: ignore[arg-type]
    return _LAYOUTS[key]


def decode_batch(
    msgtype: str, raws: list[bytes],
) -> tuple[npt.NDArray[np.int64], FloatArray, npt.NDArray[np.bool_]]:
    """Decode raw CDR acceleration messages; return stamps [ns], (n, 3) xyz and the malformed mask."""
    ts = typestore()
    out_t = np.empty(len(raws), dtype=np.int64)
    out = np.empty((len(raws), 3))
    bad = np.zeros(len(raws), dtype=bool)
    groups: dict[tuple[int, int], list[int]] = {}
    for i, raw in enumerate(raws):
        if len(raw) >= 16 and raw[1] == 1:
            flen = int.from_bytes(raw[12:16], 'little')
            groups.setdefault((len(raw), flen), []).append(i)
        else:
            groups.setdefault((-1, -1), []).append(i)
    for (size, flen), idx in groups.items():
        lay = layout(msgtype, flen - 1) if size >= 0 and 0 < flen < 4096 else None
        if lay is not None and lay.size == size:
            arr = np.frombuffer(b''.join(raws[i] for i in idx), dtype=np.uint8).reshape(len(idx), size)
            sec = np.ascontiguousarray(arr[:, lay.sec:lay.sec + 4]).view('<i4')[:, 0].astype(np.int64)
            nsec = np.ascontiguousarray(arr[:, lay.nsec:lay.nsec + 4]).view('<u4')[:, 0].astype(np.int64)
            sel = np.asarray(idx)
            out_t[sel] = sec * 1_000_000_000 + nsec
            for k, off in enumerate(lay.xyz):
                out[sel, k] = 0.0 if off is None else np.ascontiguousarray(arr[:, off:off + 8]).view('<f8')[:, 0]
            continue
        for i in idx:
            try:
                ns, x, y, z = extract(msgtype, ts.deserialize_cdr(raws[i], msgtype))
            except Exception:  # noqa: BLE001 - any decoding failure is a malformed message
                bad[i] = True
                continue
            out_t[i] = ns
            out[i] = (x, y, z)
    return out_t, out, bad


def parse_axes(spec: str) -> list[tuple[int, float]]:
    """Parse an axis mapping such as "x,y,z" or "-y,x,z" into (source index, sign) for X, Y, Z."""
    parts = [p.strip() for p in spec.split(',')]
    names = {'x': 0, 'y': 1, 'z': 2}
    out = []
    for p in parts:
        sign = -1.0 if p.startswith('-') else 1.0
        name = p.lstrip('+-')
        if name not in names:
            break
        out.append((names[name], sign))
    if len(out) != 3 or len({i for i, _ in out}) != 3:
        msg = f'axis mapping must name x, y and z once each, like "x,y,z" or "-y,x,z"; got {spec!r}'
        raise RecordingError(msg)
    return out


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
    msgtype: str = ''
    warnings: list[str] = field(default_factory=list)

    def _open(self) -> Reader:
        if not self.path.exists():
            msg = f'{self.path}: no such file or directory'
            raise RecordingError(msg)
        try:
            reader = Reader(self.path)
            reader.open()
        except Exception as err:  # noqa: BLE001 - rosbags raises many kinds on corrupt input
            msg = f'{self.path}: not a readable rosbag2 bag ({type(err).__name__}: {str(err).splitlines()[0] if str(err) else "corrupt"})'
            raise RecordingError(msg) from None
        return reader

    def _select(self, reader: Reader) -> tuple[Any, Any | None]:
        conns = reader.connections
        if self.topic:
            match = [c for c in conns if c.topic in (self.topic, '/' + self.topic.lstrip('/'))]
            if not match:
                have = ', '.join(sorted({f'{c.topic} [{c.msgtype}]' for c in conns})) or 'none'
                msg = f'{self.path}: topic {self.topic!r} not found (topics: {have})'
                raise TopicNotFoundError(msg)
            if match[0].msgtype not in ACCEL_TYPES:
                msg = f'{self.path}: topic {self.topic!r} has type {match[0].msgtype}, not one of {", ".join(ACCEL_TYPES)}'
                raise TopicNotFoundError(msg)
        else:
            match = [c for c in conns if c.msgtype in ACCEL_TYPES]
            if not match:
                have = ', '.join(sorted({f'{c.topic} [{c.msgtype}]' for c in conns})) or 'none'
                msg = f'{self.path}: no acceleration topic ({", ".join(ACCEL_TYPES)}) in the bag (topics: {have})'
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
        if self.msgtype == CARSTATE:
            typestore()
            if CARSTATE not in typestore().types:
                msg = 'hsehv_msgs message definitions not found (build the workspace or use the source tree)'
                raise UnsupportedFormatError(msg)
        return match, snd

    def chunks(self) -> Iterator[Recording]:
        """Yield the acceleration samples as recordings of at most ``chunk`` samples."""
        axes = parse_axes(self.axes)
        reader = self._open()
        try:
            acc, snd = self._select(reader)
            if reader.message_count == 0 or sum(c.msgcount for c in acc) == 0:
                msg = f'{self.path}: the bag holds no messages on {acc[0].topic}'
                raise RecordingError(msg)
            acc_ids = {c.id for c in acc}
            ts = typestore()
            raws: list[bytes] = []
            logs: list[int] = []
            sounds: list[float] = []
            level = np.nan
            last_ns = None
            origin = None
            conns = list(acc) + (list(snd) if snd else [])
            try:
                for conn, log_ns, raw in reader.messages(connections=conns):
                    if conn.id in acc_ids:
                        raws.append(bytes(raw))
                        logs.append(log_ns)
                        sounds.append(level)
                        if len(raws) >= self.chunk:
                            rec, last_ns, origin = self._emit(raws, logs, sounds, axes, last_ns, origin, snd is not None)
                            raws, logs, sounds = [], [], []
                            if rec is not None:
                                yield rec
                    else:
                        try:
                            level = float(ts.deserialize_cdr(raw, FLOAT64).data)
                        except Exception:  # noqa: BLE001
                            self.malformed += 1
            except (RecordingError, GeneratorExit):
                raise
            except Exception as err:  # noqa: BLE001 - truncated or corrupt storage
                msg = f'{self.path}: bag is corrupt or truncated ({type(err).__name__}: {str(err).splitlines()[0] if str(err) else ""})'
                raise RecordingError(msg) from None
            if raws:
                rec, last_ns, origin = self._emit(raws, logs, sounds, axes, last_ns, origin, snd is not None)
                if rec is not None:
                    yield rec
            if origin is None:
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
        last_ns: int | None,
        origin: float | None,
        has_sound: bool,
    ) -> tuple[Recording | None, int | None, float | None]:
        if self.msgtype == CARSTATE:
            stamps, xyz, nbad = decode_carstate(raws)
            self.malformed += nbad
            log_ns = stamps.copy()
            level = sounds[-1] if sounds else np.nan
            sounds = [level] * stamps.size
            bad = np.zeros(stamps.size, dtype=bool)
        else:
            stamps, xyz, bad = decode_batch(self.msgtype, raws)
            log_ns = np.asarray(logs, dtype=np.int64)
        if bad.any():
            self.malformed += int(bad.sum())
            good = ~bad
            stamps, xyz, log_ns = stamps[good], xyz[good], log_ns[good]
            sounds = list(np.asarray(sounds)[good])
        if self.stamp == 'log':
            stamps = log_ns
        else:
            # Header stamps never filled in (all zero): use the log times. A single zero stamp among
            # others is a valid simulated time 0 (the hsehv simulator starts its clock there).
            if np.all(stamps == 0):
                stamps = log_ns
        if stamps.size == 0:
            return None, last_ns, origin
        # Out-of-order stamps: count and drop samples that go back in time.
        prev = np.concatenate([[last_ns if last_ns is not None else stamps[0] - 1], np.maximum.accumulate(stamps)[:-1]])
        ok = stamps > prev
        n_bad = int((~ok).sum())
        if n_bad:
            self.out_of_order += n_bad
            stamps, xyz = stamps[ok], xyz[ok]
            sounds = list(np.asarray(sounds)[ok])
        if stamps.size == 0:
            return None, last_ns, origin
        last_ns = int(stamps[-1])
        t = stamps.astype(np.float64) * 1e-9
        if origin is None:
            origin = float(t[0])
        cols = [axes[k][1] * xyz[:, axes[k][0]] for k in range(3)]
        rec = Recording(
            times=t, x=cols[0], y=cols[1], z=cols[2],
            sound=np.asarray(sounds, dtype=np.float64) if has_sound else None,
            source=str(self.path), origin=origin,
        )
        return rec, last_ns, origin

    def summary_warnings(self) -> list[str]:
        """Warnings about skipped messages, after reading."""
        out = []
        if self.malformed:
            out.append(f'{self.malformed} malformed messages skipped')
        if self.out_of_order:
            out.append(f'{self.out_of_order} out-of-order or duplicate samples dropped')
        return out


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
        plugins = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}
        if storage not in plugins:
            msg = f'storage must be mcap or sqlite3, got {storage!r}'
            raise UnsupportedFormatError(msg)
        self.msgtype = msgtype
        self.frame_id = frame_id
        ts = typestore()
        self.writer = Writer(Path(path), version=9, storage_plugin=plugins[storage])
        self.writer.open()
        self.conn = self.writer.add_connection(topic, msgtype, typestore=ts)
        self.sound_conn = self.writer.add_connection(sound_topic, FLOAT64, typestore=ts) if sound_topic else None
        if msgtype == CARSTATE:
            return
        self.layout = layout(msgtype, len(frame_id.encode()))
        self.template = np.frombuffer(
            bytes(ts.serialize_cdr(make_message(msgtype, 0, 0.0, 0.0, 0.0, frame_id), msgtype)), dtype=np.uint8,
        )

    def write(self, times: npt.ArrayLike, x: npt.ArrayLike, y: npt.ArrayLike, z: npt.ArrayLike, sound: npt.ArrayLike | None = None) -> None:
        """Append samples (times in seconds of the source clock)."""
        ns = np.round(np.asarray(times, dtype=np.float64) * 1e9).astype(np.int64)
        n = ns.size
        if self.msgtype == CARSTATE:
            ts = typestore()
            dt = float(np.median(np.diff(ns))) * 1e-9 if n > 1 else 0.0
            for start in range(0, n, 64):
                blk = slice(start, start + 64)
                msg = carstate_block(int(ns[start]), np.asarray(y)[blk], np.asarray(z)[blk], dt, self.frame_id)
                self.writer.write(self.conn, int(ns[start]), bytes(ts.serialize_cdr(msg, CARSTATE)))
            return
        arr = np.tile(self.template, (n, 1))
        lay = self.layout
        arr[:, lay.sec:lay.sec + 4] = (ns // 1_000_000_000).astype('<i4').view(np.uint8).reshape(n, 4)
        arr[:, lay.nsec:lay.nsec + 4] = (ns % 1_000_000_000).astype('<u4').view(np.uint8).reshape(n, 4)
        cols = [np.asarray(c, dtype='<f8') for c in (x, y, z)]
        for k, off in enumerate(lay.xyz):
            if off is not None:
                arr[:, off:off + 8] = np.ascontiguousarray(cols[k]).view(np.uint8).reshape(n, 8)
        ts = typestore()
        levels = None if sound is None or self.sound_conn is None else np.asarray(sound, dtype=np.float64)
        for i in range(n):
            t = int(ns[i])
            if levels is not None:
                self.writer.write(self.sound_conn, t, bytes(ts.serialize_cdr(ts.types[FLOAT64](data=float(levels[i])), FLOAT64)))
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
            w.write(rec.times[start:stop], rec.x[start:stop], rec.y[start:stop], rec.z[start:stop],
                    None if rec.sound is None else rec.sound[start:stop])
