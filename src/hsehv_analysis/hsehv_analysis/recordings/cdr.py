"""Batch decoding of serialised acceleration messages with numpy (the bag fast path).

Messages of one type and one frame_id length have fixed byte offsets, in CDR (ROS 2) as in the ROS 1
serialisation. :func:`layout` finds them once per (type, frame_id length) by serialising a template
message holding sentinel values and looking the sentinels up; :func:`decode_batch` then slices whole
batches of equal-sized messages with numpy. Anything else (other sizes, big-endian CDR) goes through
the typestore's deserialiser; a message that cannot be decoded is reported in the malformed mask.
"""

from __future__ import annotations

import dataclasses
import struct
import weakref
from collections.abc import Sequence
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


class Fields:
    """Read fixed-width values at ``pos + offset`` for many positions in a buffer (new arrays).

    Positions one stride apart (messages of one size, one after another: the usual case) are read
    as strided views of the buffer. Positions in equal runs one stride apart, each run starting a
    whole number of "pages" after the first (the rows of full sqlite3 leaf pages of equal rows, one
    stride below the other) are read as a two-dimensional view (pages, rows), of which the runs'
    pages are taken. Any others (messages between others) are taken from views of the buffer as
    ``dtype`` elements, one view per byte shift: a value at byte p is element (p - q) / width of the
    view shifted by q = p mod width. The positions are grouped by their residue once, for every
    field read.
    """

    def __init__(self, buf: npt.NDArray[np.uint8], pos: npt.NDArray[np.int64]) -> None:
        """Positions ``pos`` [byte] in ``buf``."""
        self.buf, self.pos = buf, pos
        self.step = 0
        self._grid: tuple[int, int, int, npt.NDArray[np.int64]] | None = None
        self._groups: tuple[npt.NDArray[np.intp], list[int], npt.NDArray[np.int64]] | None = None
        if pos.size > 1:
            d = np.diff(pos)
            step = int(d[0])
            if step > 0 and np.all(d == step):
                self.step = step
            elif step != 0 and pos.size >= 64:
                self._grid = _grid(pos, d, step)

    def _from_grid(self, offset: int, width: int, dtype: str) -> npt.NDArray | None:
        """The values read through the (pages, rows) view, or None where it would leave the buffer."""
        assert self._grid is not None
        runs, step, page, rows = self._grid
        first = int(self.pos[0]) + offset
        lo = first + min(0, (runs - 1) * step)
        hi = first + int(rows[-1]) * page + max(0, (runs - 1) * step) + width
        if lo < 0 or hi > self.buf.size:
            return None
        span = int(rows[-1]) + 1
        view = np.ndarray((span, runs), dtype=dtype, buffer=self.buf, offset=first, strides=(page, step))
        return view[rows].reshape(-1)

    def _by_residue(self) -> tuple[npt.NDArray[np.intp], list[int], npt.NDArray[np.int64]]:
        """(the order grouping the positions by residue mod 8, the groups' bounds, the ordered positions)."""
        if self._groups is None:
            residue = (self.pos & 7).astype(np.uint8)
            order = np.argsort(residue, kind='stable')
            bounds = [0, *np.cumsum(np.bincount(residue, minlength=8)).tolist()]
            self._groups = (order, bounds, self.pos[order])
        return self._groups

    def get(self, offset: int, width: int, dtype: str) -> npt.NDArray:
        """The ``dtype`` value of ``width`` bytes at every position plus ``offset``."""
        pos, buf, n = self.pos, self.buf, self.pos.size
        start = int(pos[0]) + offset if n else 0
        if n and self.step >= width and start >= 0 and int(pos[-1]) + offset + width <= buf.size:
            return np.ndarray((n,), dtype=dtype, buffer=buf, offset=start, strides=(self.step,)).copy()
        if self._grid is not None and abs(self._grid[1]) >= width:
            found = self._from_grid(offset, width, dtype)
            if found is not None:
                return found
        kind = np.dtype(dtype)
        if kind.itemsize != width or width not in (1, 2, 4, 8) or n < 64:
            rows = np.lib.stride_tricks.sliding_window_view(buf, width)  # rows of width bytes, one per byte
            return rows[pos + offset].view(dtype)[:, 0]
        if width == 1:
            return buf[pos + offset].view(kind)
        order, bounds, grouped = self._by_residue()
        if n and (int(grouped.min()) + offset < 0 or int(grouped.max()) + offset + width > buf.size):
            raise IndexError(f'a field of {width} bytes at offset {offset} outside the buffer')
        found = np.empty(n, dtype=kind)
        for r in range(8):
            lo, hi = bounds[r], bounds[r + 1]
            if lo == hi:
                continue
            q = (r + offset) % width
            view = np.ndarray(((buf.size - q) // width,), dtype=kind, buffer=buf, offset=q)
            found[lo:hi] = view[(grouped[lo:hi] + (offset - q)) // width]
        out = np.empty(n, dtype=kind)
        out[order] = found
        return out


def _grid(
    pos: npt.NDArray[np.int64], d: npt.NDArray[np.int64], step: int
) -> tuple[int, int, int, npt.NDArray[np.int64]] | None:
    """(rows per run, stride in a run, page stride, each run's page counted from the first) when
    ``pos`` (differences ``d``) are equal runs of positions one ``step`` apart whose starts lie whole
    pages after the first, else None."""
    breaks = np.flatnonzero(d != step)
    runs = int(breaks[0]) + 1 if breaks.size else pos.size
    if breaks.size == 0 or pos.size % runs or runs < 2:
        return None
    if breaks.size != pos.size // runs - 1 or np.any(breaks != np.arange(runs - 1, pos.size - 1, runs)):
        return None
    starts = pos[::runs] - pos[0]
    gaps = np.diff(starts)
    page = int(np.gcd.reduce(gaps))
    if page <= 0 or np.any(gaps <= 0) or page < runs * abs(step):
        return None
    return runs, step, page, starts // page


def gather(buf: npt.NDArray[np.uint8], pos: npt.NDArray[np.int64], width: int, dtype: str) -> npt.NDArray:
    """The ``dtype`` value of ``width`` bytes at each position of ``pos`` in ``buf`` (a new array)."""
    return Fields(buf, pos).get(0, width, dtype)


def _frame_lens(
    buf: npt.NDArray[np.uint8],
    starts: npt.NDArray[np.int64],
    sizes: npt.NDArray[np.int64],
    encoding: Encoding,
    whole: Fields,
) -> npt.NDArray[np.int64]:
    """The frame_id length of every message, or -1 where it is not a little-endian fixed-layout candidate
    (``whole``: the fields at ``starts``)."""
    out = np.full(starts.size, -1, dtype=np.int64)
    cand = np.flatnonzero(sizes >= _FRAME_AT + 4)
    if cand.size == starts.size:  # the usual case: every message long enough
        fields = whole
        if encoding == 'cdr':
            cand = cand[fields.get(1, 1, 'u1') == 1]  # little-endian CDR only
            if cand.size < starts.size:
                fields = Fields(buf, starts[cand])
    else:
        if encoding == 'cdr':
            cand = cand[buf[starts[cand] + 1] == 1]
        fields = Fields(buf, starts[cand])
    n = fields.get(_FRAME_AT, 4, '<u4').astype(np.int64)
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
    whole = Fields(buf, starts)
    flen = _frame_lens(buf, starts, sizes, encoding, whole)
    slow: list[int] = list(np.flatnonzero(flen < 0))
    keys = sizes * 4096 + flen
    fixed = np.flatnonzero(flen >= 0)
    lo, hi = (int(keys[fixed].min()), int(keys[fixed].max())) if fixed.size else (0, -1)
    for key in [lo] if lo == hi else np.unique(keys[fixed]).tolist():
        sel = fixed[keys[fixed] == key]
        size, fl = int(key) // 4096, int(key) % 4096
        lay = layout(msgtype, fl, store=store, encoding=encoding)
        if lay.size != size:
            slow.extend(sel)
            continue
        every = sel.size == m
        at = whole if every else Fields(buf, starts[sel])
        sec = at.get(lay.sec, 4, '<i4').astype(np.int64)
        nsec = at.get(lay.nsec, 4, '<u4').astype(np.int64)
        if every:
            out_t = sec * 1_000_000_000 + nsec
        else:
            out_t[sel] = sec * 1_000_000_000 + nsec
        for k, off in enumerate(lay.xyz):
            if every:
                out[:, k] = 0.0 if off is None else at.get(off, 8, '<f8')
            else:
                out[sel, k] = 0.0 if off is None else at.get(off, 8, '<f8')
    if slow:
        deserialize = store.deserialize_ros1 if encoding == 'ros1' else store.deserialize_cdr
        for i in sorted(int(j) for j in slow):
            raw = buf[starts[i] : starts[i] + sizes[i]].tobytes()
            try:
                ns, x, y, z = extract(msgtype, deserialize(raw, msgtype))
            except Exception:  # any decoding failure is a malformed message
                bad[i] = True
                continue
            out_t[i] = ns
            out[i] = (x, y, z)
    return out_t, out, bad


def joined(
    raws: Sequence[bytes],
) -> tuple[npt.NDArray[np.uint8], npt.NDArray[np.int64], npt.NDArray[np.int64]]:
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


@dataclass(frozen=True)
class CarStateLayout:
    """Fixed layout of CarState blocks of one sample count and frame_id length: size and byte offsets."""

    size: int
    offsets: dict[str, int]
    lengths: tuple[int, ...]
    """Byte offsets of the length of every array (all hold the block's sample count)."""
    active_size: int = -1
    """Size of an active-guide block (CarState ``force``: 4 values per sample); -1: no such field."""


_CS_LAYOUTS: weakref.WeakKeyDictionary[Typestore, dict[tuple[int, int], CarStateLayout | None]] = (
    weakref.WeakKeyDictionary()
)
_CS_ARRAYS = (
    'trip_time',
    'y',
    'theta',
    'y_dot',
    'theta_dot',
    'y_ddot',
    'theta_ddot',
    'floor_acceleration',
    'car_speed',
    'car_acceleration',
)


def _carstate_layout(n: int, frame_len: int, store: Typestore) -> CarStateLayout | None:
    """Byte offsets of the CarState fields for blocks of n samples and one frame_id length, or None.

    None when ``store`` has no CarState or one of other fields (an older definition) than this layout
    knows: such blocks go through the typestore's deserialiser.
    """
    cache = _CS_LAYOUTS.setdefault(store, {})
    key = (n, frame_len)
    if key not in cache:
        cache[key] = _find_carstate_layout(n, frame_len, store)
    return cache[key]


def _find_carstate_layout(n: int, frame_len: int, store: Typestore) -> CarStateLayout | None:
    if CARSTATE not in store.types:
        return None
    T = store.types
    # distinct sentinels, so that every field is found once in the serialised bytes
    names = ('dt', 'floor_point_offset', *_CS_ARRAYS)
    sent = {name: 1.0e-300 * (k + 1) + 1.1e-310 for k, name in enumerate(names)}
    arrays = {name: np.full(max(n, 1), sent[name])[:n] for name in _CS_ARRAYS}
    # the active guide's fields (after every field read here, so they move no offset)
    names_in_store = {f[0] for f in store.fielddefs[CARSTATE][1]}
    extra = {'active': False, 'force': np.zeros(0), 'force_missing': 0} if 'force' in names_in_store else {}
    try:
        msg = T[CARSTATE](
            header=T['std_msgs/msg/Header'](
                stamp=T['builtin_interfaces/msg/Time'](sec=0x5A5A5A51, nanosec=0x3A5A5A52),
                frame_id='f' * frame_len,
            ),
            trip=0x4B4B4B41,
            trip_id=0x3C3C3C3C3C3C3C31,
            trip_samples=0x3C3C3C3C3C3C3C32,
            first_sequence=0x3C3C3C3C3C3C3C33,
            dt=sent['dt'],
            floor_point_offset=sent['floor_point_offset'],
            trip_end=True,
            **arrays,
            **extra,
        )
        raw = bytes(store.serialize_cdr(msg, CARSTATE))
        active_size = -1
        if extra:
            active = dataclasses.replace(msg, active=True, force=np.zeros(4 * n), force_missing=0)
            active_size = len(bytes(store.serialize_cdr(active, CARSTATE)))
    except Exception:  # a CarState of other fields: no fixed layout
        return None
    patterns = {
        'sec': struct.pack('<i', 0x5A5A5A51),
        'nsec': struct.pack('<I', 0x3A5A5A52),
        'trip_id': struct.pack('<Q', 0x3C3C3C3C3C3C3C31),
        'trip_samples': struct.pack('<Q', 0x3C3C3C3C3C3C3C32),
        'first_sequence': struct.pack('<Q', 0x3C3C3C3C3C3C3C33),
        'dt': struct.pack('<d', sent['dt']),
    }
    if n:
        patterns.update({name: struct.pack('<d', sent[name]) for name in _CS_ARRAYS})
    offsets = {}
    for name, pat in patterns.items():
        i = raw.find(pat)
        # a scalar must appear once; an array's first element is where the array starts
        if i < 0 or (name not in _CS_ARRAYS and raw.find(pat, i + 1) >= 0):
            return None
        offsets[name] = i
    lengths = []
    if n:  # each array's length precedes it, directly or before the padding to 8 bytes
        count = struct.pack('<I', n)
        for name in _CS_ARRAYS:
            o = offsets[name]
            at = o - 4 if raw[o - 4 : o] == count else o - 8 if raw[o - 8 : o - 4] == count else -1
            if at < 0:  # not found: the layout cannot be verified (the bag reader deserialises)
                lengths = []
                break
            lengths.append(at)
    return CarStateLayout(len(raw), offsets, tuple(lengths), active_size)


def _block_shape(raw: bytes) -> tuple[int, int]:
    """(samples, frame_id length) of a little-endian CDR CarState, or (-1, -1)."""
    if len(raw) < 16 or raw[1] != 1:
        return -1, -1
    flen = int.from_bytes(raw[12:16], 'little') - 1
    if not 0 <= flen < 4096:
        return -1, -1
    # after the frame_id: trip (u32), then u64 fields aligned to 8 (CDR offsets count from byte 4)
    pos = 16 + flen + 1
    pos = 4 + ((pos - 4 + 3) // 4) * 4 + 4
    pos = 4 + ((pos - 4 + 7) // 8) * 8 + 8 * 3 + 8 * 2
    if len(raw) < pos + 4:
        return -1, -1
    return int.from_bytes(raw[pos : pos + 4], 'little'), flen


@dataclass
class CarStateBatch:
    """Decoded CarState blocks, one row per block (stamps of the blocks' first samples)."""

    stamp: npt.NDArray[np.int64]
    """Header stamps [ns]."""
    dt: FloatArray
    """Sample periods [s]."""
    trip_id: npt.NDArray[np.uint64]
    trip_samples: npt.NDArray[np.uint64]
    first_sequence: npt.NDArray[np.uint64]
    y: list[FloatArray]
    """floor_acceleration of each block [m/s^2]."""
    z: list[FloatArray]
    """car_acceleration of each block [m/s^2]."""
    malformed: int


def _utf8(data: bytes) -> bool:
    try:
        data.decode()
    except UnicodeDecodeError:
        return False
    return True


def _carstate_fixed(
    raws: Sequence[bytes], store: Typestore, *, verify: bool
) -> tuple[dict[str, Any], list[int]]:
    """The blocks of ``raws`` that fit a fixed layout, decoded at once: their fields, and the others' indices.

    ``verify``: a block is taken only if every array's length is its sample count (else a block of
    unequal arrays whose sizes add up would be read at the wrong offsets); n = 0 blocks are left over.
    """
    m = len(raws)
    got: dict[str, Any] = {
        'stamp': np.zeros(m, dtype=np.int64),
        'dt': np.zeros(m),
        'trip_id': np.zeros(m, dtype=np.uint64),
        'trip_samples': np.zeros(m, dtype=np.uint64),
        'first_sequence': np.zeros(m, dtype=np.uint64),
        'y': [None] * m,
        'z': [None] * m,
    }
    rest: list[int] = []
    groups: dict[tuple[int, int, int], list[int]] = {}
    for i, raw in enumerate(raws):
        n, flen = _block_shape(raw)
        groups.setdefault((len(raw), flen, n), []).append(i)
    for (size, flen, n), idx in groups.items():
        lay = _carstate_layout(n, flen, store) if n >= 0 and flen >= 0 else None
        if lay is None or size not in (lay.size, lay.active_size) or (verify and not lay.lengths):
            rest.extend(idx)
            continue
        arr = np.frombuffer(b''.join(raws[i] for i in idx), dtype=np.uint8).reshape(len(idx), size)
        if verify:  # and the frame_id decodes, as the deserialiser would check
            frames = {bytes(f) for f in arr[:, 16 : 16 + flen]}
            if not all(_utf8(f) for f in frames):
                rest.extend(idx)
                continue
            counts = np.stack(
                [np.ascontiguousarray(arr[:, o : o + 4]).view('<u4')[:, 0] for o in lay.lengths]
            )
            fits = np.all(counts == n, axis=0)
            if not fits.all():
                rest.extend(i for i, f in zip(idx, fits) if not f)
                idx = [i for i, f in zip(idx, fits) if f]
                arr = arr[fits]
                if not idx:
                    continue
        sel = np.asarray(idx)
        o = lay.offsets

        def col(
            name: str, dtype: str, width: int, arr: npt.NDArray[np.uint8] = arr, o: dict = o
        ) -> npt.NDArray:
            return np.ascontiguousarray(arr[:, o[name] : o[name] + width]).view(dtype)[:, 0]

        sec, nsec = col('sec', '<i4', 4).astype(np.int64), col('nsec', '<u4', 4).astype(np.int64)
        got['stamp'][sel] = sec * 1_000_000_000 + nsec
        got['dt'][sel] = col('dt', '<f8', 8)
        got['trip_id'][sel] = col('trip_id', '<u8', 8)
        got['trip_samples'][sel] = col('trip_samples', '<u8', 8)
        got['first_sequence'][sel] = col('first_sequence', '<u8', 8)
        if n:
            fo, co = o['floor_acceleration'], o['car_acceleration']
            fa = np.ascontiguousarray(arr[:, fo : fo + 8 * n]).view('<f8')
            ca = np.ascontiguousarray(arr[:, co : co + 8 * n]).view('<f8')
        for r, i in enumerate(idx):
            got['y'][i] = fa[r].astype(np.float64) if n else np.zeros(0)
            got['z'][i] = ca[r].astype(np.float64) if n else np.zeros(0)
    return got, rest


def decode_carstate_blocks(raws: Sequence[bytes], *, store: Typestore | None = None) -> CarStateBatch:
    """Decode raw CDR CarState blocks: numpy at fixed offsets for blocks of one size, else rosbags.

    ``store``: the typestore of the blocks' definition (:func:`~hsehv_analysis.recordings.typestore.typestore`
    when None, as live).
    """
    ts = store if store is not None else typestore()
    m = len(raws)
    got, rest = _carstate_fixed(raws, ts, verify=False)
    stamp, dt, trip_id, trip_samples, first = (
        got['stamp'],
        got['dt'],
        got['trip_id'],
        got['trip_samples'],
        got['first_sequence'],
    )
    ys, zs = got['y'], got['z']
    bad = np.zeros(m, dtype=bool)
    for i in rest:
        try:
            msg: Any = ts.deserialize_cdr(raws[i], CARSTATE)
            yv = np.asarray(msg.floor_acceleration, dtype=np.float64)
            zv = np.asarray(msg.car_acceleration, dtype=np.float64)
            if yv.size != zv.size:
                raise ValueError('array lengths differ')
            stamp[i] = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
            dt[i] = float(msg.dt)
            trip_id[i] = int(msg.trip_id)
            trip_samples[i] = int(msg.trip_samples)
            first[i] = int(msg.first_sequence)
            ys[i], zs[i] = yv, zv
        except Exception:  # any decoding failure is a malformed message
            bad[i] = True
    keep = ~bad
    return CarStateBatch(
        stamp[keep],
        dt[keep],
        trip_id[keep],
        trip_samples[keep],
        first[keep],
        [ys[i] for i in range(m) if keep[i]],
        [zs[i] for i in range(m) if keep[i]],
        int(bad.sum()),
    )


def decode_carstate(
    raws: Sequence[bytes],
    *,
    store: Typestore | None = None,
) -> tuple[npt.NDArray[np.int64], FloatArray, int]:
    """Decode CarState blocks into per-sample stamps [ns] and x (0), y, z; also the malformed count.

    Blocks that fit a fixed layout (every array of the block's length) are read at fixed offsets
    (:func:`decode_carstate_blocks`' decoder); the others with the typestore's deserialiser, as the
    bag reader always did: a block that does not deserialise, or whose two arrays differ in length,
    is malformed. The header, dt and the two arrays are all a bag needs (an older CarState may lack
    the trip fields).
    """
    store = store if store is not None else typestore()
    got, rest = _carstate_fixed(raws, store, verify=True)
    ns0 = got['stamp']
    dts = got['dt'].tolist()
    ys, zs = got['y'], got['z']
    bad = np.zeros(len(raws), dtype=bool)
    for i in rest:
        try:
            msg: Any = store.deserialize_cdr(raws[i], CARSTATE)
            st = msg.header.stamp
            ns0[i] = int(st.sec) * 1_000_000_000 + int(st.nanosec)
            y = np.asarray(msg.floor_acceleration, dtype=np.float64)
            z = np.asarray(msg.car_acceleration, dtype=np.float64)
            if y.size != z.size:
                raise ValueError('array lengths differ')
            dts[i], ys[i], zs[i] = float(msg.dt), y, z
        except Exception:  # malformed message
            bad[i] = True
    stamps, rows = [], []
    for i in np.flatnonzero(~bad):
        y = ys[i]
        stamps.append(int(ns0[i]) + np.round(np.arange(y.size) * dts[i] * 1e9).astype(np.int64))
        rows.append(np.column_stack([np.zeros(y.size), y, zs[i]]))
    nbad = int(bad.sum())
    if not rows:
        return np.zeros(0, dtype=np.int64), np.zeros((0, 3)), nbad
    return np.concatenate(stamps), np.vstack(rows), nbad


__all__ = [
    'CarStateBatch',
    'CarStateLayout',
    'Layout',
    'decode_at',
    'decode_batch',
    'decode_carstate',
    'decode_carstate_blocks',
    'extract',
    'joined',
    'layout',
]
