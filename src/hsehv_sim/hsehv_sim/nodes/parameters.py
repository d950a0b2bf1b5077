"""Declaring node parameters with descriptors, defaults read from the package's config YAML."""

from __future__ import annotations

from pathlib import Path

import yaml
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node


def package_defaults(package: str, filename: str, node_name: str) -> dict:
    """The ``ros__parameters`` of ``node_name`` in ``share/<package>/config/<filename>``."""
    from ament_index_python.packages import get_package_share_directory

    path = Path(get_package_share_directory(package)) / 'config' / filename
    data = yaml.safe_load(path.read_text()) or {}
    return dict(data.get(node_name, {}).get('ros__parameters', {}))


def declare(node: Node, name: str, default, description: str, *, unit: str = '',
            low: float | None = None, high: float | None = None, read_only: bool = False):
    """Declare one parameter with a descriptor (unit in the description, optional range)."""
    desc = ParameterDescriptor(description=f'{description} [{unit}]' if unit else description,
                               read_only=read_only)
    if low is not None and high is not None:
        if isinstance(default, bool):
            pass
        elif isinstance(default, int):
            desc.integer_range = [IntegerRange(from_value=int(low), to_value=int(high), step=0)]
        elif isinstance(default, float):
            desc.floating_point_range = [FloatingPointRange(from_value=float(low), to_value=float(high), step=0.0)]
    return node.declare_parameter(name, default, desc)


def rejected(reason: str) -> SetParametersResult:
    """A parameter-change result that refuses the change with ``reason``."""
    return SetParametersResult(successful=False, reason=reason)


def accepted() -> SetParametersResult:
    """A parameter-change result that accepts the change."""
    return SetParametersResult(successful=True)
