"""Message types for bags: the rosbags typestore, built from message definitions, and message builders.

Reading uses the definitions a bag carries (MCAP schemas, the sqlite3 ``message_definitions`` table,
ROS 1 connection headers), registered the way rosbags' ``AnyReader`` does (:func:`bag_typestore`), so
a bag written with an older CarState still decodes with its own layout. Types a bag does not define
come from the Jazzy store, and hsehv's own from the installed ``share/hsehv_msgs/msg`` files found on
``AMENT_PREFIX_PATH`` (or the source tree next to this package) (:func:`typestore`,
:func:`register_installed`). :func:`default_message` builds any registered message with every field
at its zero value; :func:`make_message` and :func:`carstate_block` build the acceleration messages
hsehv writes.
"""

from __future__ import annotations

import os
from collections import OrderedDict
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from rosbags.interfaces import Connection, MessageDefinitionFormat, Nodetype
from rosbags.typesys import Stores, TypesysError, get_types_from_idl, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from hsehv_analysis.errors import UnsupportedFormatError

FloatArray = npt.NDArray[np.float64]

IMU = 'sensor_msgs/msg/Imu'
ACCEL = 'geometry_msgs/msg/AccelStamped'
CARSTATE = 'hsehv_msgs/msg/CarState'
FLOAT64 = 'std_msgs/msg/Float64'
ACCEL_TYPES = (IMU, ACCEL, CARSTATE)
"""Message types that carry acceleration samples."""
STORE = Stores.ROS2_JAZZY
"""The rosbags store of the ROS 2 types hsehv writes and reads by default."""

_DTYPES = {'byte': np.uint8, 'char': np.uint8, 'octet': np.uint8, 'bool': np.bool_}
_TYPESTORE: Typestore | None = None


class UnknownTypeError(UnsupportedFormatError):
    """No definition of a message type was found (neither in the bag, the store nor the install)."""


def _msg_dirs(package: str) -> list[Path]:
    """``share/<package>/msg`` of every prefix on AMENT_PREFIX_PATH (as ament_index looks them up)."""
    dirs = []
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if prefix:
            d = Path(prefix) / 'share' / package / 'msg'
            if d.is_dir():
                dirs.append(d)
    return dirs


def _source_msg_dir(package: str) -> Path | None:
    """``src/<package>/msg`` when this module runs from the source tree (tests, ``python -m``)."""
    d = Path(__file__).resolve().parents[3] / package / 'msg'
    return d if d.is_dir() else None


def installed_definition(msgtype: str) -> str | None:
    """The ``.msg`` text of ``pkg/msg/Name`` from the installed packages (or the source tree), or None."""
    pkg, kind, name = msgtype.split('/')
    if kind != 'msg':
        return None
    dirs = _msg_dirs(pkg)
    src = _source_msg_dir(pkg)
    if src is not None:
        dirs.append(src)
    for d in dirs:
        f = d / f'{name}.msg'
        if f.is_file():
            return f.read_text()
    return None


def _referenced(store: Typestore, typs: dict[str, Any]) -> set[str]:
    """Names of the message types that the field definitions in ``typs`` use."""
    out: set[str] = set()
    for _, fields in typs.values():
        for _, (node, desc) in fields:
            while node in (Nodetype.ARRAY, Nodetype.SEQUENCE):
                node, desc = desc[0]
            if node == Nodetype.NAME:
                out.add(desc)
    return out


def register_installed(store: Typestore, msgtype: str) -> None:
    """Register ``msgtype`` and the types it uses from installed ``.msg`` files, unless known.

    Raises UnknownTypeError when a definition is found nowhere.
    """
    pending = [msgtype]
    typs: dict[str, Any] = {}
    while pending:
        name = pending.pop()
        if name in store.fielddefs or name in typs:
            continue
        text = installed_definition(name)
        if text is None:
            msg = (
                f'no message definition of {name} found (not in the {STORE.name} store, '
                f'not under AMENT_PREFIX_PATH share/*/msg)'
            )
            raise UnknownTypeError(msg)
        new = get_types_from_msg(text, name)
        typs.update(new)
        pending.extend(_referenced(store, new) - set(typs))
    if typs:
        store.register(typs)


def typestore() -> Typestore:
    """The Jazzy typestore with every hsehv_msgs message registered (when the definitions are found)."""
    global _TYPESTORE
    if _TYPESTORE is None:
        store = get_typestore(STORE)
        dirs = _msg_dirs('hsehv_msgs')
        src = _source_msg_dir('hsehv_msgs')
        if src is not None:
            dirs.append(src)
        for d in dirs:
            if (d / 'CarState.msg').is_file():
                types: dict[str, Any] = {}
                for f in sorted(d.glob('*.msg')):
                    types.update(get_types_from_msg(f.read_text(), f'hsehv_msgs/msg/{f.stem}'))
                store.register(types)
                break
        _TYPESTORE = store
    return _TYPESTORE


def _definition_types(conn: Connection) -> dict[str, Any]:
    """The types defined by the message definition a bag stores with ``conn`` (AnyReader's idiom)."""
    fmt, data = conn.msgdef.format, conn.msgdef.data
    if fmt == MessageDefinitionFormat.MSG:
        return dict(get_types_from_msg(data, conn.msgtype))
    if fmt == MessageDefinitionFormat.IDL:
        sep = '=' * 80 + '\n'
        typs: dict[str, Any] = {}
        if data.startswith(f'{sep}IDL: '):
            for part in data.split(sep)[1:]:
                _, idl = part.split('\n', 1)
                typs.update(get_types_from_idl(idl))
        else:
            typs.update(get_types_from_idl(data))
        return typs
    return {}


def _with_dependencies(names: Iterable[str], defined: dict[str, Any], default: Typestore) -> dict[str, Any]:
    """``defined`` completed by the definitions of ``default`` for every type used but not defined."""
    out = dict(defined)
    pending = list(names) + list(_referenced(default, defined))
    while pending:
        name = pending.pop()
        if name in out or name not in default.fielddefs:
            continue
        out[name] = default.fielddefs[name]
        pending.extend(_referenced(default, {name: out[name]}))
    return out


def bag_typestore(connections: Iterable[Connection], *, default: Typestore | None = None) -> Typestore:
    """A typestore holding the definitions stored in a bag, completed from ``default``.

    Types the bag defines are taken from the bag; types it does not define (old sqlite3 bags store
    none) and the types those use come from ``default`` (:func:`typestore` when None). A definition
    that does not parse is skipped, so that one odd topic cannot make the others unreadable.
    The store is shared by every bag of the same definitions: do not register types into it.
    """
    connections = list(connections)
    key = None
    if default is None:  # bags of the same definitions share one store (and its compiled decoders)
        key = tuple((c.msgtype, str(c.msgdef.format), c.msgdef.data) for c in connections)
        if key in _BAG_STORES:
            _BAG_STORES.move_to_end(key)
            return _BAG_STORES[key]
    store = _bag_typestore(connections, default if default is not None else typestore())
    if key is not None:
        _BAG_STORES[key] = store
        while len(_BAG_STORES) > _BAG_STORES_KEPT:
            _BAG_STORES.popitem(last=False)
    return store


_BAG_STORES: OrderedDict[tuple[tuple[str, str, str], ...], Typestore] = OrderedDict()
_BAG_STORES_KEPT = 8
"""Bag typestores kept, by the bag's definitions (the last used): building one compiles its decoders."""


def _bag_typestore(connections: list[Connection], default: Typestore) -> Typestore:
    typs: dict[str, Any] = {}
    for conn in connections:
        try:
            typs.update(_definition_types(conn))
        except (TypesysError, ValueError, AssertionError, IndexError):
            continue
    basics = ('builtin_interfaces/msg/Time', 'std_msgs/msg/Header', FLOAT64)  # for the decoders' templates
    names = [c.msgtype for c in connections] + list(basics)
    store = get_typestore(Stores.EMPTY)
    try:
        store.register(_with_dependencies(names, typs, default))
    except TypesysError:
        store = get_typestore(Stores.EMPTY)
        store.register(_with_dependencies(names, {}, default))
    return store


def _default_value(store: Typestore, node: int, desc: Any) -> Any:
    if node == Nodetype.BASE:
        name = desc[0]
        if name == 'string' or name == 'wstring':
            return ''
        if name == 'bool':
            return False
        return 0.0 if name.startswith('float') else 0
    if node == Nodetype.NAME:
        return default_message(store, desc)
    (sub_node, sub_desc), length = desc
    if sub_node == Nodetype.BASE and sub_desc[0] not in ('string', 'wstring'):
        dtype = _DTYPES.get(sub_desc[0], np.dtype(sub_desc[0]))
        return np.zeros(length if node == Nodetype.ARRAY else 0, dtype=dtype)
    if node == Nodetype.ARRAY:
        return [_default_value(store, sub_node, sub_desc) for _ in range(length)]
    return []


def default_message(store: Typestore, msgtype: str, **fields: Any) -> Any:
    """A ``msgtype`` message of ``store`` with ``fields`` set and every other field at its zero value."""
    if msgtype not in store.fielddefs:
        msg = f'unknown message type {msgtype}'
        raise UnknownTypeError(msg)
    _, defs = store.fielddefs[msgtype]
    values = {}
    for name, (node, desc) in defs:
        values[name] = fields.pop(name) if name in fields else _default_value(store, node, desc)
    if fields:
        msg = f'{msgtype} has no field {", ".join(fields)}'
        raise TypeError(msg)
    return store.types[msgtype](**values)


def _header(store: Typestore, stamp_ns: int, frame_id: str) -> Any:
    stamp = default_message(
        store,
        'builtin_interfaces/msg/Time',
        sec=int(stamp_ns // 1_000_000_000),
        nanosec=int(stamp_ns % 1_000_000_000),
    )
    return default_message(store, 'std_msgs/msg/Header', stamp=stamp, frame_id=frame_id)


def make_message(
    msgtype: str,
    stamp_ns: int,
    x: float,
    y: float,
    z: float,
    frame_id: str = '',
    *,
    store: Typestore | None = None,
) -> Any:
    """An acceleration message of ``msgtype`` (x, y, z in m/s^2; stamp in ns).

    Imu: orientation marked unknown (``orientation_covariance[0] = -1``, the sensor_msgs convention),
    angular velocity zero. CarState: a one-sample block (see :func:`carstate_block`).
    """
    store = store if store is not None else typestore()
    if msgtype == CARSTATE:
        return carstate_block(stamp_ns, np.array([y]), np.array([z]), 0.0, frame_id, store=store)
    if msgtype not in (IMU, ACCEL):
        msg = f'unsupported acceleration type {msgtype}; expected one of {", ".join(ACCEL_TYPES)}'
        raise UnsupportedFormatError(msg)
    vec = default_message(store, 'geometry_msgs/msg/Vector3', x=float(x), y=float(y), z=float(z))
    header = _header(store, stamp_ns, frame_id)
    if msgtype == IMU:
        cov = np.zeros(9)
        cov[0] = -1.0
        return default_message(store, IMU, header=header, orientation_covariance=cov, linear_acceleration=vec)
    accel = default_message(store, 'geometry_msgs/msg/Accel', linear=vec)
    return default_message(store, ACCEL, header=header, accel=accel)


def carstate_block(
    stamp_ns: int,
    y: FloatArray,
    z: FloatArray,
    dt: float,
    frame_id: str = '',
    *,
    store: Typestore | None = None,
) -> Any:
    """A hsehv_msgs/CarState block: floor acceleration y, car acceleration z [m/s^2], period dt [s]."""
    store = store if store is not None else typestore()
    if CARSTATE not in store.fielddefs:
        msg = 'hsehv_msgs message definitions not found (build the workspace or use the source tree)'
        raise UnsupportedFormatError(msg)
    y = np.asarray(y, dtype=np.float64)
    n = y.size
    return default_message(
        store,
        CARSTATE,
        header=_header(store, stamp_ns, frame_id),
        dt=float(dt),
        trip_samples=n,
        trip_time=np.arange(n) * dt,
        y_ddot=y,
        floor_acceleration=y,
        car_acceleration=np.asarray(z, dtype=np.float64),
    )


__all__ = [
    'ACCEL',
    'ACCEL_TYPES',
    'CARSTATE',
    'FLOAT64',
    'IMU',
    'STORE',
    'UnknownTypeError',
    'bag_typestore',
    'carstate_block',
    'default_message',
    'installed_definition',
    'make_message',
    'register_installed',
    'typestore',
]
