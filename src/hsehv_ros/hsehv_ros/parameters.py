"""Node parameters: one spec table per node, defaults from the package's ``config/*.yaml``.

The YAML file in ``share/<package>/config/`` is the one home of every default: a node declares the
parameters of its spec table with the values found there, so editing the file (and rebuilding, or a
symlink install) changes what ``ros2 run`` starts with, and ``--params-file``/``-p`` override it as
usual. Every value is checked at start-up and at every change: type, range, choices. A
floating-point parameter takes an integer too (``time_scale:=2``, ``ros2 param set /simulator k
300000``); it is stored as a float. ``-p`` names the node does not declare are warned about, with the
list of names it knows.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node
from rclpy.parameter import Parameter

from hsehv_core.text import one_line

from .paths import share_file

KINDS = ('bool', 'int', 'float', 'str', 'str_list', 'float_list', 'int_list')

_TYPES = {
    'bool': Parameter.Type.BOOL,
    'int': Parameter.Type.INTEGER,
    'float': Parameter.Type.DOUBLE,
    'str': Parameter.Type.STRING,
    'str_list': Parameter.Type.STRING_ARRAY,
    'float_list': Parameter.Type.DOUBLE_ARRAY,
    'int_list': Parameter.Type.INTEGER_ARRAY,
}


class ParameterError(ValueError):
    """A parameter value is invalid; the message is one line naming the parameter and the reason."""


@dataclass(frozen=True, kw_only=True)
class Spec:
    """One node parameter; its default comes from the package's YAML file."""

    name: str
    description: str
    unit: str = ''
    low: float | None = None
    high: float | None = None
    choices: tuple[str, ...] = ()
    read_only: bool = False
    kind: str | None = None
    """One of :data:`KINDS`; ``None``: from the YAML default."""
    topic: bool = False
    """The value (each item of a list) is a topic name, checked by rclpy's rules; '' is allowed."""

    def __post_init__(self) -> None:
        if self.kind is not None and self.kind not in KINDS:
            msg = f'{self.name}: kind must be one of {", ".join(KINDS)}, got {self.kind!r}'
            raise ValueError(msg)


def _flatten(data: Mapping[str, Any], prefix: str = '') -> dict[str, Any]:
    flat: dict[str, Any] = {}
    for key, value in data.items():
        name = f'{prefix}{key}'
        if isinstance(value, Mapping):
            flat.update(_flatten(value, f'{name}.'))
        else:
            flat[name] = value
    return flat


def load_defaults(package: str, config_file: str, node_name: str) -> dict[str, Any]:
    """The ``ros__parameters`` of ``node_name`` in ``share/<package>/config/<config_file>``, flattened.

    An absolute ``config_file`` is read as it is (tests, or a car file of the user's).
    """
    path = (
        Path(config_file) if Path(config_file).is_absolute() else share_file(package, f'config/{config_file}')
    )
    data = yaml.safe_load(path.read_text()) or {}
    return _flatten(dict(data.get(node_name, {}).get('ros__parameters', {})))


def _infer(value: Any) -> str:
    if isinstance(value, bool):
        return 'bool'
    if isinstance(value, int):
        return 'int'
    if isinstance(value, float):
        return 'float'
    if isinstance(value, str):
        return 'str'
    if isinstance(value, list) and value:
        inner = _infer(value[0])
        if inner in ('str', 'float', 'int'):
            return f'{inner}_list'
    msg = f'cannot tell the type of default {value!r}; give the spec a kind'
    raise ValueError(msg)


def check(spec: Spec, kind: str, value: Any) -> Any:
    """``value`` normalised to ``kind`` (int -> float for floats), or :class:`ParameterError`."""

    def refuse(reason: str) -> ParameterError:
        return ParameterError(f'parameter {spec.name}: {reason}')

    if kind == 'float':
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise refuse(f'expected a number, got {type(value).__name__}')
        value = float(value)
        if not math.isfinite(value):
            raise refuse(f'must be finite, got {value}')
    elif kind == 'int':
        if isinstance(value, bool) or not isinstance(value, int):
            raise refuse(f'expected an integer, got {type(value).__name__}')
    elif kind == 'bool':
        if not isinstance(value, bool):
            raise refuse(f'expected true or false, got {type(value).__name__}')
    elif kind == 'str':
        if not isinstance(value, str):
            raise refuse(f'expected a string, got {type(value).__name__}')
    else:
        inner = kind.removesuffix('_list')
        if isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple)):
            raise refuse(f'expected a list, got {type(value).__name__}')
        value = [check(Spec(name=spec.name, description=''), inner, v) for v in value]
    if spec.topic:
        for name in value if isinstance(value, list) else [value]:
            if name:
                check_topic_name(name, f'parameter {spec.name}')
    if spec.choices:
        items = value if isinstance(value, list) else [value]
        bad = [v for v in items if v not in spec.choices]
        if bad:
            raise refuse(f'must be one of {", ".join(map(str, spec.choices))}, got {bad[0]!r}')
    if kind in ('float', 'int') and (spec.low is not None or spec.high is not None):
        low = -math.inf if spec.low is None else spec.low
        high = math.inf if spec.high is None else spec.high
        if not low <= value <= high:
            unit = f' {spec.unit}' if spec.unit and spec.unit != '1' else ''
            raise refuse(f'{value} is outside [{low:g}, {high:g}]{unit}')
    return value


def check_topic_name(name: str, what: str) -> str:
    """``name`` if rclpy accepts it as a topic name (relative, private ``~/`` or absolute, with
    substitutions), else :class:`ParameterError` naming ``what`` and rclpy's reason, one line."""
    from rclpy.expand_topic_name import expand_topic_name
    from rclpy.validate_full_topic_name import validate_full_topic_name
    from rclpy.validate_topic_name import validate_topic_name

    try:
        validate_topic_name(name)
        validate_full_topic_name(expand_topic_name(name, 'node', '/'))
    except Exception as exc:  # rclpy raises its own types (InvalidTopicNameException, ValueError)
        lines = str(exc).splitlines()
        reason = lines[0].removeprefix('Invalid topic name: ').rstrip(':') if lines else type(exc).__name__
        reason = reason.split(', at /')[0]  # rcl's source location
        msg = f'{what}: {name!r} is not a valid topic name ({reason})'
        raise ParameterError(msg) from None
    return name


def _descriptor(spec: Spec, kind: str) -> ParameterDescriptor:
    text = spec.description
    if spec.unit:
        text = f'{text} [{spec.unit}]'
    if spec.choices:
        text = f'{text}; one of: {", ".join(spec.choices)}'
    desc = ParameterDescriptor(description=text, read_only=spec.read_only)
    if kind == 'float':
        desc.dynamic_typing = True  # so that an integer is accepted; check() keeps it a number
        if spec.low is not None and spec.high is not None:
            desc.floating_point_range = [
                FloatingPointRange(from_value=float(spec.low), to_value=float(spec.high))
            ]
    elif kind == 'int' and spec.low is not None and spec.high is not None:
        desc.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high), step=1)]
    return desc


class Parameters:
    """The declared parameters of one node: current values, checked on every change.

    ``on_change(values)`` (optional) sees the whole proposed set after a change passed the spec
    checks and returns a reason to refuse it, or ``None``; :attr:`values` is updated on success.
    """

    def __init__(
        self,
        node: Node,
        specs: Sequence[Spec],
        *,
        package: str,
        config_file: str,
        node_name: str | None = None,
        on_change: Callable[[dict[str, Any]], str | None] | None = None,
    ) -> None:
        self._node = node
        self._specs = {s.name: s for s in specs}
        self._on_change = on_change
        # the executable's section (optimiser.yaml: ``optimiser``), not the node's name at run time:
        # a node renamed at start (``-r __node:=left_car``) keeps its package defaults
        defaults = load_defaults(package, config_file, node_name or Path(config_file).stem)
        missing = [s.name for s in specs if s.name not in defaults]
        if missing:
            msg = f'no default for {", ".join(missing)} in config/{config_file} of {package}'
            raise ParameterError(msg)
        self._kinds = {s.name: s.kind or _infer(defaults[s.name]) for s in specs}
        self.values: dict[str, Any] = {}
        for spec in specs:
            kind = self._kinds[spec.name]
            default = defaults[spec.name]
            if kind == 'float' and isinstance(default, int) and not isinstance(default, bool):
                default = float(default)
            try:
                if isinstance(default, list) and not default:
                    param = node.declare_parameter(spec.name, _TYPES[kind], _descriptor(spec, kind))
                    value = param.value if param.type_ != Parameter.Type.NOT_SET else []
                else:
                    value = node.declare_parameter(spec.name, default, _descriptor(spec, kind)).value
            except (InvalidParameterTypeException, InvalidParameterValueException) as exc:
                override = self._overrides().get(spec.name)
                if override is not None:
                    check(spec, kind, override.value)  # our own one-line reason
                raise ParameterError(f'parameter {spec.name}: {one_line(exc)}') from None
            if value is None:
                value = []
            self.values[spec.name] = check(spec, kind, list(value) if isinstance(value, (tuple,)) else value)
        if self._on_change is not None:
            reason = self._on_change(dict(self.values))
            if reason:
                raise ParameterError(reason)
        self._warn_unknown()
        node.add_pre_set_parameters_callback(self._pre_set)
        node.add_on_set_parameters_callback(self._on_set)

    def __getitem__(self, name: str) -> Any:
        return self.values[name]

    def known(self) -> list[str]:
        """Names of the declared parameters, sorted."""
        return sorted(self._specs)

    def _overrides(self) -> dict[str, Parameter]:
        # rclpy keeps the -p / --params-file values for this node in _parameter_overrides and offers
        # no public accessor.
        return dict(getattr(self._node, '_parameter_overrides', {}) or {})

    def _warn_unknown(self) -> None:
        # names given that nobody declared are misspellings or stale settings
        overrides = self._overrides()
        unknown = sorted(n for n in overrides if not self._node.has_parameter(n))
        if unknown:
            self._node.get_logger().warning(
                f'unknown parameter{"s" if len(unknown) > 1 else ""} {", ".join(unknown)} ignored; '
                f'known: {", ".join(self.known())}'
            )

    def _pre_set(self, params: list[Parameter]) -> list[Parameter]:
        out = []
        for p in params:
            if self._kinds.get(p.name) == 'float' and p.type_ == Parameter.Type.INTEGER:
                p = Parameter(p.name, Parameter.Type.DOUBLE, float(p.value))
            out.append(p)
        return out

    def _on_set(self, params: Iterable[Parameter]) -> SetParametersResult:
        proposed = dict(self.values)
        try:
            for p in params:
                spec = self._specs.get(p.name)
                if spec is None:
                    continue
                proposed[p.name] = check(spec, self._kinds[p.name], p.value if p.value is not None else [])
        except ParameterError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        if self._on_change is not None:
            reason = self._on_change(dict(proposed))
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        self.values = proposed
        return SetParametersResult(successful=True)
