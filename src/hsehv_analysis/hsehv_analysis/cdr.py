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
from collections.abc import Sequence
from typing import Any, Literal

import numpy as np
import numpy.typing as npt
from rosbags.typesys.store import Typestore

from .errors import UnsupportedFormatError
from .typestore import ACCEL, CARSTATE, IMU, make_message, typestore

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


def _gather(buf: npt.NDArray[np.uint8], pos: npt.NDArray[np.int64], width: int, dtype: str) -> npt.NDArray:
    """The ``dtype`` value of ``width`` bytes at each position of ``pos`` in ``buf``."""
    return buf[pos[:, None] + np.arange(width)].view(dtype)[:, 0]


def _frame_lens(
    buf: npt.NDArray[np.uint8], starts: npt.NDArray[np.int64], sizes: npt.NDArray[np.int64], encoding: Encoding
) -> npt.NDArray[np.int64]:
    """The frame_id length of every message, or -1 where it is not a little-endian fixed-layout candidate."""
    out = np.full(starts.size, -1, dtype=np.int64)
    cand = np.flatnonzero(sizes >= _FRAME_AT + 4)
    if encoding == 'cdr':
        cand = cand[buf[starts[cand] + 1] == 1]  # little-endian CDR only
    n = _gather(buf, starts[cand] + _FRAME_AT, 4, '<u4').astype(np.int64)
    if encoding == 'cdr':
        n -= 1
    ok = (n >= 0) & (n < 4096)
    out[cand[ok]] = n[ok]
    return out


def decode_at(
    msgtype: str,
    buf: npt.NDArray[np.uint8],
    starts: npt.NDArray[np.int64],
    sizes: npt.NDArray[np.int64],
    *,
    store: Typestore | None = None,
    encoding: Encoding = 'cdr',
) -> tuple[npt.NDArray[np.int64], FloatArray, npt.NDArray[np.bool_]]:
    """Decode the Imu or AccelStamped messages at ``buf[starts[i]:starts[i] + sizes[i]]``.

    Messages of one size and frame_id length that match their :func:`layout` are read at fixed
    offsets, all at once; any other goes through the typestore's deserialiser (a failure marks it
    malformed). Returns stamps [ns], an (n, 3) array of x, y, z [m/s^2] and the malformed mask.
    """
    store = store if store is not None else typestore()
    m = starts.size
    out_t = np.zeros(m, dtype=np.int64)
    out = np.zeros((m, 3))
    bad = np.zeros(m, dtype=bool)
    if m == 0:
        return out_t, out, bad
    flen = _frame_lens(buf, starts, sizes, encoding)
    slow: list[int] = list(np.flatnonzero(flen < 0))
    keys = sizes * 4096 + flen
    fixed = np.flatnonzero(flen >= 0)
    for key in np.unique(keys[fixed]):
        sel = fixed[keys[fixed] == key]
        size, fl = int(key) // 4096, int(key) % 4096
        lay = layout(msgtype, fl, store=store, encoding=encoding)
        if lay.size != size:
            slow.extend(sel)
            continue
        at = starts[sel]
        sec = _gather(buf, at + lay.sec, 4, '<i4').astype(np.int64)
        nsec = _gather(buf, at + lay.nsec, 4, '<u4').astype(np.int64)
        out_t[sel] = sec * 1_000_000_000 + nsec
        for k, off in enumerate(lay.xyz):
            out[sel, k] = 0.0 if off is None else _gather(buf, at + off, 8, '<f8')
    if slow:
        deserialize = store.deserialize_ros1 if encoding == 'ros1' else store.deserialize_cdr
        for i in sorted(int(j) for j in slow):
            raw = buf[starts[i] : starts[i] + sizes[i]].tobytes()
            try:
                ns, x, y, z = extract(msgtype, deserialize(raw, msgtype))
            except Exception:  # noqa: BLE001 - any decoding failure is a malformed message
                bad[i] = True
                continue
            out_t[i] = ns
            out[i] = (x, y, z)
    return out_t, out, bad


def joined(raws: Sequence[bytes]) -> tuple[npt.NDArray[np.uint8], npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """Messages as one buffer, their start offsets and sizes (the arguments of :func:`decode_at`)."""
    sizes = np.fromiter(map(len, raws), dtype=np.int64, count=len(raws))
    starts = np.cumsum(sizes) - sizes
    return np.frombuffer(b''.join(raws), dtype=np.uint8), starts, sizes


def decode_batch(
    msgtype: str,
    raws: Sequence[bytes],
    *,
    store: Typestore | None = None,
    encoding: Encoding = 'cdr',
) -> tuple[npt.NDArray[np.int64], FloatArray, npt.NDArray[np.bool_]]:
    """Decode serialised Imu or AccelStamped messages (:func:`decode_at` of the joined messages).

    Returns stamps [ns], an (n, 3) array of x, y, z [m/s^2] and the mask of malformed messages.
    """
    buf, starts, sizes = joined(raws)
    return decode_at(msgtype, buf, starts, sizes, store=store, encoding=encoding)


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
        except Exception:  # noqa: BLE001 - malformed message
            bad += 1
            continue
        stamps.append(ns0 + np.round(np.arange(y.size) * float(msg.dt) * 1e9).astype(np.int64))
        rows.append(np.column_stack([np.zeros(y.size), y, z]))
    if not rows:
        return np.zeros(0, dtype=np.int64), np.zeros((0, 3)), bad
    return np.concatenate(stamps), np.vstack(rows), bad


__all__ = ['Layout', 'decode_batch', 'decode_carstate', 'extract', 'layout']
