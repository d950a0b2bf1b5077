"""True-model evaluation that a cancel request stops at once.

The workflow evaluates the true model (the simulator) chunk by chunk and checks ``cancel()``
before each chunk. A chunk is one design of a whole-trip ISO objective, or
:data:`CHUNK_DESIGN_STEPS` design-steps of the batch objectives.

* :class:`InProcess` runs the chunks in the calling thread: a cancel waits for the chunk in progress
  (one trip simulation, which can take a second or more for a long trip).
* :class:`WorkerProcess` runs them in a worker process and waits for each chunk while polling
  ``cancel()`` every :data:`POLL` seconds; a cancel kills the worker at once and the next chunk
  starts a new one. The ROS node uses it, so that a cancel takes effect within 0.5 s whatever the
  length of one simulation. The worker lives in its own session with SIGINT and SIGTERM ignored (a
  Ctrl-C must stop the node, which then ends the worker) and ends by itself when the node is gone.
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import threading
from collections.abc import Callable

import numpy as np

from hsehv_opt.errors import CancelledError, OptimiserError
from hsehv_opt.objectives import TrueModel

CHUNK_DESIGN_STEPS = 4_000_000
"""Design-steps (designs x time samples) of one batch true-model call between cancel checks."""
POLL = 0.02
"""How often a worker-process evaluation checks for a cancel request [s]."""


def chunk_size(model: TrueModel, samples: int) -> int:
    """Designs per chunk: the model's own ``chunk_designs`` if it has one (a model that simulates
    designs together, e.g. :class:`hsehv_opt.ride_opt.RideModel`), 1 for the whole-trip ISO
    objectives, else about CHUNK_DESIGN_STEPS / samples."""
    own = getattr(model, 'chunk_designs', None)
    if own:
        return max(1, int(own))
    if model.objective.startswith('iso_'):
        return 1
    return max(1, CHUNK_DESIGN_STEPS // max(1, samples))


class InProcess:
    """Chunks evaluated in the calling thread."""

    def evaluate(self, model: TrueModel, x: np.ndarray, load) -> np.ndarray:
        return model.d1(x, load)

    def close(self) -> None:
        return None


WORKER_CODE = (
    'import signal, sys\n'
    'signal.signal(signal.SIGINT, signal.SIG_IGN)\n'
    'signal.signal(signal.SIGTERM, signal.SIG_IGN)\n'
    'from hsehv_opt.evaluation import serve\n'
    'serve(int(sys.argv[1]))\n'
    'import os\n'
    'os._exit(0)\n'
)
"""The worker's program: signals ignored before anything is imported, then :func:`serve`; when the
node is gone, the worker ends at once (``os._exit``: no interpreter teardown of scipy and numpy,
which takes seconds on a busy machine)."""


def serve(fd: int) -> None:
    """Loop of the worker process on socket ``fd``: (model, x, load) in, ('ok', d1) or ('error',
    exception) out; returns when the node's end is closed."""
    from multiprocessing.connection import Connection

    conn = Connection(fd)
    while True:
        try:
            model, x, load = conn.recv()
        except (EOFError, OSError):  # the node is gone
            return
        try:
            conn.send(('ok', np.asarray(model.d1(x, load), float)))
        except Exception as exc:  # handed to the caller, which raises it
            try:
                conn.send(('error', exc))
            except Exception:  # an exception that does not pickle
                conn.send(('error', OptimiserError(f'{type(exc).__name__}: {exc}')))


class WorkerProcess:
    """Chunks evaluated in a worker process that a cancel kills.

    The worker runs in its own session, so a Ctrl-C to the node's process group (a terminal, ros2
    launch) never reaches it, not even while it starts; the node ends it in :meth:`close`, and it
    ends by itself when the node's end of the socket closes.
    """

    def __init__(self) -> None:
        self._proc: subprocess.Popen | None = None
        self._conn = None
        self._lock = threading.Lock()

    def start(self) -> None:
        """Start the worker if none runs (also ahead of the first request, to have it warm)."""
        from multiprocessing.connection import Connection

        with self._lock:
            if self._proc is not None and self._proc.poll() is None:
                return
            ours, theirs = socket.socketpair()
            env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
            try:
                proc = subprocess.Popen(
                    [sys.executable, '-c', WORKER_CODE, str(theirs.fileno())],
                    pass_fds=[theirs.fileno()],
                    env=env,
                    stdin=subprocess.DEVNULL,
                    start_new_session=True,
                )
            finally:
                theirs.close()
            self._proc, self._conn = proc, Connection(ours.detach())

    def evaluate(self, model: TrueModel, x: np.ndarray, load, cancelled: Callable[[], bool]) -> np.ndarray:
        self.start()
        conn, proc = self._conn, self._proc
        try:
            conn.send((model, x, load))
            while not conn.poll(POLL):
                if cancelled():
                    self.close()
                    raise CancelledError('cancelled')
                if proc.poll() is not None:
                    raise EOFError
            status, value = conn.recv()
        except (EOFError, OSError):
            self.close()
            raise OptimiserError(
                f'the true-model worker process ended (exit code {proc.poll()}), e.g. out of memory'
            ) from None
        if status == 'error':
            raise value
        return value

    def close(self) -> None:
        """Kill the worker (a running evaluation is abandoned)."""
        with self._lock:
            proc, conn = self._proc, self._conn
            self._proc = self._conn = None
        if proc is not None and proc.poll() is None:
            proc.kill()
        if proc is not None:
            try:
                proc.wait(2.0)
            except subprocess.TimeoutExpired:
                pass
        if conn is not None:
            conn.close()


class ChunkedModel:
    """A :class:`TrueModel` evaluated in chunks, ``check_cancel()`` before each (and after the last).

    Counts the evaluations itself (the worker's copy of the model counts in another process).
    """

    def __init__(
        self,
        model: TrueModel,
        check_cancel: Callable[[], None],
        samples: int,
        *,
        evaluator: InProcess | WorkerProcess | None = None,
    ) -> None:
        self.model = model
        self.check_cancel = check_cancel
        self.chunk = chunk_size(model, samples)
        self.evaluator = evaluator or InProcess()
        self.evaluations = 0

    @property
    def space(self):
        return self.model.space

    @property
    def objective(self) -> str:
        return self.model.objective

    @property
    def note(self) -> str:
        return self.model.note

    def _cancelled(self) -> bool:
        try:
            self.check_cancel()
        except CancelledError:
            return True
        return False

    def d1(self, x: np.ndarray, load: float | np.ndarray = 0.0) -> np.ndarray:
        """True d1 [m/s^2] of designs (n, 3) at ``load`` [kg] (a scalar or one per design)."""
        x = np.atleast_2d(np.asarray(x, float))
        per_design = np.ndim(load) > 0
        out = []
        for i in range(0, len(x), self.chunk):
            self.check_cancel()
            part = slice(i, i + self.chunk)
            chunk_load = np.asarray(load, float)[part] if per_design else load
            if isinstance(self.evaluator, WorkerProcess):
                try:
                    out.append(self.evaluator.evaluate(self.model, x[part], chunk_load, self._cancelled))
                except CancelledError:
                    self.check_cancel()  # raises with the caller's message
                    raise
            else:
                out.append(self.evaluator.evaluate(self.model, x[part], chunk_load))
            self.evaluations += len(x[part])
        self.check_cancel()
        return np.concatenate(out) if out else np.empty(0)
