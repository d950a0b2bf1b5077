"""Batch decoding of serialised acceleration messages with numpy (the bag fast path).

Messages of one type and one frame_id length have fixed byte offsets, in CDR (ROS 2) as in the ROS 1
serialisation. :func:`layout` finds them once per (type, frame_id length) by serialising a template
message holding sentinel values and looking the sentinels up; :func:`decode_batch` then slices whole
batches of equal-sized messages with numpy. Anything else (other sizes, big-endian CDR) goes through
the typestore's deserialiser; a message that cannot be decoded is reported in the malformed mask.
"""

from __future__ import annotations

import struct
import weakref
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import numpy.typing as npt
from rosbags.typesys.store import Typestore

from hsehv_analysis.errors import UnsupportedFormatError
from hsehv_analysis.recordings.typestore import ACCEL, CARSTATE, IMU, make_message, typestore

FloatArray = npt.NDArray[np.float64]
Encoding = Literal['cdr', 'ros1']

_SENT_SEC = 0x5A5A5A51
_SENT_NSEC = 0x3A5A5A52
_SENT = (1.0000000000001e-300, 2.0000000000003e-300, 3.0000000000007e-300)
_FRAME_AT = 12
"""Byte offset of the frame_id length in both encodings: CDR 4 (encapsulation) + sec + nanosec,
ROS 1 seq + sec + nsec. CDR counts the terminating NUL, ROS 1 does not."""


@dataclass(frozen=True)
class Layout:
    """Fixed layout of one message type with one frame_id length: size and byte offsets."""

    size: int
    sec: int
    nsec: int
    xyz: tuple[int | None, int | None, int | None]


_LAYOUTS: weakref.WeakKeyDictionary[Typestore, dict[tuple[str, int, str], Layout]] = (
    weakref.WeakKeyDictionary()
)


def _serialize(store: Typestore, msg: Any, msgtype: str, encoding: Encoding) -> bytes:
    if encoding == 'ros1':
        return bytes(store.serialize_ros1(msg, msgtype))
    return bytes(store.serialize_cdr(msg, msgtype))


def layout(
    msgtype: str, frame_len: int, *, store: Typestore | None = None, encoding: Encoding = 'cdr'
) -> Layout:
    """The byte offsets of stamp and x, y, z of ``msgtype`` with a frame_id of ``frame_len`` bytes."""
    store = store if store is not None else typestore()
    cache = _LAYOUTS.setdefault(store, {})
    key = (msgtype, frame_len, encoding)
    if key not in cache:
        stamp = _SENT_SEC * 1_000_000_000 + _SENT_NSEC
        template = make_message(msgtype, stamp, *_SENT, frame_id='f' * frame_len, store=store)
        raw = _serialize(store, template, msgtype, encoding)

        def find(pattern: bytes) -> int | None:
            i = raw.find(pattern)
            return i if i >= 0 else None

        sec = find(struct.pack('<i', _SENT_SEC))
        nsec = find(struct.pack('<I', _SENT_NSEC))
        if sec is None or nsec is None:
            msg = f'{msgtype}: no header stamp found in its serialisation'
            raise UnsupportedFormatError(msg)
        xyz = (
            find(struct.pack('<d', _SENT[0])),
            find(struct.pack('<d', _SENT[1])),
            find(struct.pack('<d', _SENT[2])),
        )
        cache[key] = Layout(len(raw), sec, nsec, xyz)
    return cache[key]


def extract(msgtype: str, msg: Any) -> tuple[int, float, float, float]:
    """(stamp [ns], x, y, z [m/s^2]) of a deserialised Imu or AccelStamped."""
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


def _frame_len(raw: bytes, encoding: Encoding) -> int | None:
    """The frame_id length of a raw message, or None if it is not a little-endian fixed-layout candidate."""
    if len(raw) < _FRAME_AT + 4:
        return None
    if encoding == 'cdr':
        if raw[1] != 1:  # big-endian or unknown CDR encapsulation
            return None
        n = int.from_bytes(raw[_FRAME_AT : _FRAME_AT + 4], 'little') - 1
    else:
        n = int.from_bytes(raw[_FRAME_AT : _FRAME_AT + 4], 'little')
    return n if 0 <= n < 4096 else None


def decode_batch(
    msgtype: str,
    raws: list[bytes],
    *,
    store: Typestore | None = None,
    encoding: Encoding = 'cdr',
) -> tuple[npt.NDArray[np.int64], FloatArray, npt.NDArray[np.bool_]]:
    """Decode serialised Imu or AccelStamped messages.

    Returns stamps [ns], an (n, 3) array of x, y, z [m/s^2] and the mask of malformed messages.
    """
    store = store if store is not None else typestore()
    out_t = np.zeros(len(raws), dtype=np.int64)
    out = np.zeros((len(raws), 3))
    bad = np.zeros(len(raws), dtype=bool)
    groups: dict[tuple[int, int], list[int]] = {}
    for i, raw in enumerate(raws):
        flen = _frame_len(raw, encoding)
        groups.setdefault((len(raw), flen) if flen is not None else (-1, -1), []).append(i)
    deserialize = store.deserialize_ros1 if encoding == 'ros1' else store.deserialize_cdr
    for (size, flen), idx in groups.items():
        lay = layout(msgtype, flen, store=store, encoding=encoding) if size >= 0 else None
        if lay is not None and lay.size == size:
            arr = np.frombuffer(b''.join(raws[i] for i in idx), dtype=np.uint8).reshape(len(idx), size)
            sec = np.ascontiguousarray(arr[:, lay.sec : lay.sec + 4]).view('<i4')[:, 0].astype(np.int64)
            nsec = np.ascontiguousarray(arr[:, lay.nsec : lay.nsec + 4]).view('<u4')[:, 0].astype(np.int64)
            sel = np.asarray(idx)
            out_t[sel] = sec * 1_000_000_000 + nsec
            for k, off in enumerate(lay.xyz):
                out[sel, k] = (
                    0.0 if off is None else np.ascontiguousarray(arr[:, off : off + 8]).view('<f8')[:, 0]
                )
            continue
        for i in idx:
            try:
                ns, x, y, z = extract(msgtype, deserialize(raws[i], msgtype))
            except Exception:  # any decoding failure is a malformed message
                bad[i] = True
                continue
            out_t[i] = ns
            out[i] = (x, y, z)
    return out_t, out, bad


def decode_carstate(
    raws: list[bytes],
    *,
    store: Typestore | None = None,
) -> tuple[npt.NDArray[np.int64], FloatArray, int]:
    """Decode CarState blocks into per-sample stamps [ns] and x (0), y, z; also the malformed count."""
    store = store if store is not None else typestore()
    stamps, rows, bad = [], [], 0
    for raw in raws:
        try:
            msg: Any = store.deserialize_cdr(raw, CARSTATE)
            st = msg.header.stamp
            ns0 = int(st.sec) * 1_000_000_000 + int(st.nanosec)
            y = np.asarray(msg.floor_acceleration, dtype=np.float64)
            z = np.asarray(msg.car_acceleration, dtype=np.float64)
            if y.size != z.size:
                raise ValueError('array lengths differ')
        except Exception:  # malformed message
            bad += 1
            continue
        stamps.append(ns0 + np.round(np.arange(y.size) * float(msg.dt) * 1e9).astype(np.int64))
        rows.append(np.column_stack([np.zeros(y.size), y, z]))
    if not rows:
        return np.zeros(0, dtype=np.int64), np.zeros((0, 3)), bad
    return np.concatenate(stamps), np.vstack(rows), bad


__all__ = ['Layout', 'decode_batch', 'decode_carstate', 'extract', 'layout']
