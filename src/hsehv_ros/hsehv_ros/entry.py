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
- a Ctrl-C while the node is being built only marks the stop (a KeyboardInterrupt inside the
  constructor would leave a half-built node, a worker process or an open bag, that nothing
  closes); once built, the node is closed at once without spinning;
- a take interrupted by the signal counts as the clean stop it is: a KeyboardInterrupt raised while
  pybind11 converts the arguments of ``take_message`` reaches us as "RuntimeError: Unable to convert
  call argument '0'", and a take on an entity whose context the signal shut down fails likewise;
- the process ends in ``run()``, in a fixed order and at once: close, executor, node, context shut
  down, then the context (and with it the DDS participant, which tells its peers that it left)
  destroyed while the interpreter is whole, stdout and stderr flushed, and ``os._exit`` with the exit
  code. The interpreter's own teardown is skipped on purpose: it joins every worker thread of a
  ``MultiThreadedExecutor`` (concurrent.futures' exit hook), so a callback still running kept a
  stopped optimiser alive for many seconds, and it frees rclpy and DDS objects in no set order while
  DDS threads and daemon threads still run, the kind of teardown that ended a node with SIGSEGV
  (issue 16). ``close()`` is where a node finishes its work (a bag, a child process); nothing may
  rely on atexit hooks.

With ``HSEHV_STOP_TRACE=1`` in the environment, each step of the stop writes one line
``stop-trace <step> <time.monotonic()>`` to stderr (:func:`trace`; the clock is the machine's, so a
test that sent the signal can tell where the time of a stop went).
"""

from __future__ import annotations

import ctypes
import faulthandler
import os
import signal
import sys
import threading
import time
from collections.abc import Callable
from typing import NoReturn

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

TEARDOWN_LIMIT = 1.0
"""Longest wait for the DDS teardown (executor, node, context) once the node's own ``close()`` is
done [s]. Fast DDS 3.2 can deadlock while a participant is destroyed and a peer leaves at the same
moment (seen 1 in 30 lockstep graph stops: the main thread in ``DomainParticipant::set_listener``
under ``rmw_destroy_node``, a discovery thread in ``on_reader_discovery`` waiting for its lock; the
class of eProsima/Fast-DDS#6193). Nothing the node owns is left then: the process says so in one
line and ends with its exit code. When the blocked call holds the interpreter's lock (rclpy's
``destroy_node`` does not release it; seen 1 in 30 graph stops), no Python thread can run: a POSIX
timer, whose thread needs no interpreter, says so and ends the process :data:`FALLBACK_AFTER` later
(:class:`_ExitTimer`)."""

FALLBACK_AFTER = 0.25
"""Seconds after :data:`TEARDOWN_LIMIT` at which a teardown blocked with the interpreter's lock held
is ended from outside the interpreter (exit code 0, one line on stderr)."""
_TRACE = os.environ.get('HSEHV_STOP_TRACE', '') == '1'


def trace(step: str) -> None:
    """One ``stop-trace <step> <monotonic time [s]>`` line on stderr if ``HSEHV_STOP_TRACE=1``."""
    if _TRACE:
        try:
            os.write(2, f'stop-trace {step} {time.monotonic():.6f}\n'.encode())
        except OSError:
            pass


_building = False
"""True while the node is being built: a Ctrl-C then only marks the stop, which comes once the node
exists (a KeyboardInterrupt inside its constructor would leave a half-built node, its bag or
worker process, that nothing closes)."""


def _on_sigint(signum: int, frame: object) -> None:
    trace('signal')
    _signalled.set()
    if not _building:
        raise KeyboardInterrupt


def _on_sigterm(signum: int, frame: object) -> None:
    trace('signal')
    _signalled.set()
    # rclpy's own handler shuts the context down too, but from a thread of its own and without
    # waking an executor made meanwhile: a SIGTERM while the executor was being made left it
    # waiting for ever (1 stop in 30 under load). Raised here, it stops the node as Ctrl-C does.
    if not _building:
        raise KeyboardInterrupt


def _quiet_after_signal(unraisable: object) -> None:
    """After a stop signal, an rclpy object half made when the context went down complains in its
    ``__del__`` ("Exception ignored in ... Executor.__del__"): expected then, and not shown."""
    if not _signalled.is_set():
        sys.__unraisablehook__(unraisable)


def run(
    factory: Callable[[], Node],
    *,
    name: str,
    args: list[str] | None = None,
    executor_factory: Callable[[], Executor] | None = None,
    startup_errors: tuple[type[BaseException], ...] = (),
) -> NoReturn:
    """Create the node with ``factory``, spin it until Ctrl-C or SIGTERM, then end the process with
    the exit code (0, or 2 after a start-up error).

    ``startup_errors``: further exception types that mean bad configuration (exit 2, one line).
    """
    _end(
        _run(factory, name=name, args=args, executor_factory=executor_factory, startup_errors=startup_errors)
    )


def _end(code: int) -> NoReturn:
    """End the process now with ``code``, after flushing stdout and stderr (see the module doc)."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError, AttributeError):
            pass
    trace('exit')
    os._exit(code)


def _run(
    factory: Callable[[], Node],
    *,
    name: str,
    args: list[str] | None,
    executor_factory: Callable[[], Executor] | None,
    startup_errors: tuple[type[BaseException], ...],
) -> int:
    global _building
    node: Node | None = None
    context = None
    _signalled.clear()
    # Installed before rclpy.init, so that rclpy's handlers chain to them: the flag tells a signal
    # from a genuine error when spinning ends in a RuntimeError.
    signal.signal(signal.SIGINT, _on_sigint)
    signal.signal(signal.SIGTERM, _on_sigterm)
    sys.unraisablehook = _quiet_after_signal
    try:
        with rclpy.init(args=args) as init:
            context = getattr(init, 'context', None)
            _building = True
            try:
                node = factory()
            except STARTUP_ERRORS + startup_errors as exc:
                print(f'{name}: {one_line(exc)}', file=sys.stderr)
                return 2
            except Exception:
                if _signalled.is_set():  # a SIGTERM shut the context down under the constructor
                    return 0
                raise
            finally:
                _building = False
            executor: Executor | None = None
            stopped = False  # a stop, not an error: only then is the DDS teardown bounded
            try:
                if _signalled.is_set():  # stopped while it was being built: closed at once
                    raise KeyboardInterrupt
                # a SIGTERM right after the node was built shuts the context down under us: the
                # executor then cannot be made (RCLError), which is the clean stop it is
                executor = executor_factory() if executor_factory is not None else SingleThreadedExecutor()
                executor.add_node(node)
                executor.spin()
                stopped = True
            except (KeyboardInterrupt, ExternalShutdownException):
                stopped = True
            except RuntimeError:
                if rclpy.ok() and not _signalled.is_set():
                    raise
                stopped = True  # a signal arrived while a message was being taken: a clean stop
            finally:
                trace('spun')
                _close(node, executor, bounded=stopped)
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
        trace('shut down')
        if context is not None:
            try:
                context.destroy()  # the DDS participant goes now, its peers told, not at exit
            except Exception:  # the process ends anyway
                pass
            trace('context destroyed')
    return 0


def _close(node: Node, executor: Executor | None, *, bounded: bool) -> None:
    previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    for sig in previous:
        signal.signal(sig, signal.SIG_IGN)
    try:
        close = getattr(node, 'close', None)
        if callable(close):
            close()
            trace('closed')
        timer = _bound_teardown(node.get_name(), TEARDOWN_LIMIT) if bounded else None
        try:
            if executor is not None:
                executor.shutdown(timeout_sec=1.0)
                trace('executor shut down')
            node.destroy_node()
            trace('node destroyed')
        except BaseException:
            if timer is not None:  # an error's own exit code, not the watchdog's 0
                for t in timer:
                    t.cancel()
            raise
    finally:
        for sig, handler in previous.items():
            if handler is not None:
                signal.signal(sig, handler)


_armed: list[_ExitTimer] = []
"""The armed :class:`_ExitTimer` objects, alive until the process ends (the teardown goes on after
:func:`_close` returns: the context is destroyed in :func:`_run`)."""


class _ExitTimer:
    """Two POSIX timers (``timer_create``, ``SIGEV_THREAD``) whose threads, started by the C library
    and needing no interpreter lock, call ``perror(message)`` and then ``_exit(0)``: the one way to end
    a process whose main thread is stuck in C code that holds the interpreter's lock. ``perror``
    appends ``": "`` and the text of the thread's ``errno`` (0 in a new thread: ``Success``).
    Without the C library's timers (not glibc), faulthandler ends the process instead, exit code 1.
    """

    CLOCK_MONOTONIC = 1
    SIGEV_THREAD = 2

    class _SigEvent(ctypes.Structure):  # struct sigevent, SIGEV_THREAD member (64 bytes on Linux)
        _fields_ = (
            ('value', ctypes.c_void_p),
            ('signo', ctypes.c_int),
            ('notify', ctypes.c_int),
            ('function', ctypes.c_void_p),
            ('attributes', ctypes.c_void_p),
            ('_pad', ctypes.c_int * 8),
        )

    def __init__(self, after_s: float, message: str) -> None:
        self.ids: list[ctypes.c_void_p] = []
        self.message = ctypes.create_string_buffer(message.encode(errors='replace'))  # lives with self
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            calls = ((after_s, libc.perror, ctypes.addressof(self.message)), (after_s + 0.05, libc._exit, 0))
            for delay, function, arg in calls:
                event = self._SigEvent(
                    value=arg, notify=self.SIGEV_THREAD, function=ctypes.cast(function, ctypes.c_void_p).value
                )
                timer = ctypes.c_void_p()
                if libc.timer_create(self.CLOCK_MONOTONIC, ctypes.byref(event), ctypes.byref(timer)):
                    raise OSError(ctypes.get_errno(), 'timer_create')
                self.ids.append(timer)
                when = (ctypes.c_long * 4)(0, 0, int(delay), int(delay % 1.0 * 1e9))  # struct itimerspec
                if libc.timer_settime(timer, 0, when, None):
                    raise OSError(ctypes.get_errno(), 'timer_settime')
        except (OSError, AttributeError):
            self.cancel()
            faulthandler.dump_traceback_later(after_s, exit=True)

    def cancel(self) -> None:
        """Disarm the timers (or faulthandler's fallback)."""
        if self.ids:
            libc = ctypes.CDLL(None)
            for timer in self.ids:
                libc.timer_delete(timer)
            self.ids = []
        faulthandler.cancel_dump_traceback_later()


def _bound_teardown(name: str, limit: float) -> tuple[threading.Timer, _ExitTimer]:
    """End the process with exit code 0 if the DDS teardown has not ended it ``limit`` s from now
    (see :data:`TEARDOWN_LIMIT`); :data:`FALLBACK_AFTER` later from outside the interpreter."""

    def expire() -> None:
        print(
            f'{name}: DDS teardown not finished {limit:g} s after the node closed; ending the '
            'process (nothing of the node is lost)',
            file=sys.stderr,
        )
        _end(0)

    timer = threading.Timer(limit, expire)
    timer.daemon = True
    timer.start()
    fallback = _ExitTimer(
        limit + FALLBACK_AFTER,
        f'{name}: DDS teardown blocked with the interpreter lock held {limit + FALLBACK_AFTER:g} s after '
        'the node closed; ending the process, nothing of the node is lost; exit status',
    )
    _armed.append(fallback)  # its message buffer is read by the C library: kept until the process ends
    return timer, fallback
