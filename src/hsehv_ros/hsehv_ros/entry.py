"""Running a node as a console script, the ros2/examples way, with one-line start-up errors.

``main()`` of every hsehv node is ``sys.exit(run(MyNode, name='my_node', args=args))``:

- ``with rclpy.init(args=args)`` and ``except (KeyboardInterrupt, ExternalShutdownException)`` as
  in ros2/examples (``publisher_member_function.py``), so Ctrl-C and SIGTERM end with exit code 0;
- a start-up error (an invalid parameter, a path refused, an error type the node names) is one line
  ``<name>: <reason>`` on stderr and exit code 2, not a traceback;
- the node's ``close()`` (if it has one) runs once after spinning, with further SIGINT/SIGTERM
  ignored so that a second Ctrl-C cannot cut a bag or a report in half; ``close()`` must be bounded;
- after ``run()`` SIGINT and SIGTERM stay ignored (the process is ending), so that a second signal
  during the interpreter's teardown cannot end it with -SIGINT instead of the exit code;
- a take interrupted by the signal counts as the clean stop it is: a KeyboardInterrupt raised while
  pybind11 converts the arguments of ``take_message`` reaches us as "RuntimeError: Unable to convert
  call argument '0'", and a take on an entity whose context the signal shut down fails likewise.
"""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Callable

import rclpy
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from hsehv_core.text import one_line

from .parameters import ParameterError
from .paths import PathRefused

STARTUP_ERRORS: tuple[type[BaseException], ...] = (
    ParameterError,
    PathRefused,
    InvalidParameterTypeException,
    InvalidParameterValueException,
)


_signalled = threading.Event()


def _on_sigint(signum: int, frame: object) -> None:
    _signalled.set()
    raise KeyboardInterrupt


def _on_sigterm(signum: int, frame: object) -> None:
    _signalled.set()  # rclpy's own handler, which chains to this one, shuts the context down


def run(
    factory: Callable[[], Node],
    *,
    name: str,
    args: list[str] | None = None,
    executor_factory: Callable[[], Executor] | None = None,
    startup_errors: tuple[type[BaseException], ...] = (),
) -> int:
    """Create the node with ``factory``, spin it until Ctrl-C or SIGTERM; return the exit code.

    ``startup_errors``: further exception types that mean bad configuration (exit 2, one line).
    """
    node: Node | None = None
    _signalled.clear()
    # Installed before rclpy.init, so that rclpy's handlers chain to them: the flag tells a signal
    # from a genuine error when spinning ends in a RuntimeError.
    signal.signal(signal.SIGINT, _on_sigint)
    signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        with rclpy.init(args=args):
            try:
                node = factory()
            except STARTUP_ERRORS + startup_errors as exc:
                print(f'{name}: {one_line(exc)}', file=sys.stderr)
                return 2
            executor = executor_factory() if executor_factory is not None else SingleThreadedExecutor()
            executor.add_node(node)
            try:
                executor.spin()
            except (KeyboardInterrupt, ExternalShutdownException):
                pass
            except RuntimeError:
                if rclpy.ok() and not _signalled.is_set():
                    raise
                # a signal arrived while a message was being taken: a clean stop
            finally:
                _close(node, executor)
    except KeyboardInterrupt:  # a signal between init and spin, or during rclpy's own shutdown
        pass
    except ExternalShutdownException:
        pass
    finally:
        # The process ends now. CPython puts SIG_DFL back for Python-level handlers while it
        # finalises, so a second Ctrl-C during the teardown of DDS would kill the process with
        # -SIGINT; ignored signals stay ignored.
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)
    return 0


def _close(node: Node, executor: Executor) -> None:
    previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    for sig in previous:
        signal.signal(sig, signal.SIG_IGN)
    try:
        close = getattr(node, 'close', None)
        if callable(close):
            close()
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
    finally:
        for sig, handler in previous.items():
            if handler is not None:
                signal.signal(sig, handler)
