"""Running a node as a console script: clear start-up errors, clean shutdown."""

from __future__ import annotations

import sys
from typing import Callable

import rclpy
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from ..errors import SimulatorError


def run(factory: Callable[[], Node], name: str, args=None) -> int:
    """Create the node with ``factory`` and spin it until Ctrl-C or SIGTERM; return the exit code.

    A bad parameter at start-up is reported in one line (exit code 2), not as a traceback.
    """
    rclpy.init(args=args)
    try:
        node = factory()
    except (InvalidParameterTypeException, InvalidParameterValueException, SimulatorError, ValueError) as exc:
        print(f'{name}: invalid parameter: {exc}'.replace('\n', ' '), file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0
