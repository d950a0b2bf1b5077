"""Bag analysis in a child process with a time budget: the work behind the analyser's ~/analyse_bag.

The analyser node must keep taking its live stream while a bag of millions of messages is read, so
the bag is analysed by ``python -m hsehv_analysis.recordings.bagjob`` in its own process (its own interpreter,
no shared lock with the node): one warm worker (:class:`BagWorker`) that serves one request after
another, which the node kills when a budget is spent or the node stops, and starts again.
Requests go to the child's stdin and the results come back on its stdout, pickled.

Only regular files and bag folders whose entries are regular files or folders are opened: a FIFO,
device or socket would block a reader forever, so it is refused before anything is opened, with a
message that names the path and never its content.
"""

from __future__ import annotations

import os
import pickle
import re
import select
import stat
import struct
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from hsehv_analysis.errors import AnalysisError
from hsehv_analysis.iso.analysis import AnalysisOptions, RunResult
from hsehv_analysis.iso.boundaries import BoundaryOptions
from hsehv_analysis.iso.runs import SegmenterOptions
from hsehv_analysis.recordings.files import FileOptions, analyse_path
from hsehv_analysis.recordings.sources import SourceOptions
from hsehv_core.text import one_line


class BagRefused(AnalysisError):
    """A bag path may not be opened (not a regular file or bag folder); the message says why."""


class BagTimeout(AnalysisError):
    """The analysis of a bag took longer than its budget and was stopped."""


@dataclass
class BagRequest:
    """What to analyse and how."""

    path: str
    topic: str = ''
    sound_topic: str = ''
    boundary_mode: str = 'velocity_plateau'
    plateau_fraction: float = 0.95
    limit_preset: str = ''
    segmenter: SegmenterOptions = field(default_factory=SegmenterOptions)


@dataclass
class BagReply:
    """What the analysis gave."""

    success: bool
    message: str
    runs: list[RunResult] = field(default_factory=list)


def check_bag_entries(path: str | os.PathLike[str]) -> Path:
    """The path if it is a regular file, or a folder of regular files and folders; else BagRefused.

    Uses lstat-free ``stat`` of each entry (symbolic links are followed, as a reader would), and
    opens nothing.
    """
    p = Path(path)
    try:
        mode = p.stat().st_mode
    except OSError as err:
        msg = f'{path}: cannot be accessed ({err.strerror})'
        raise BagRefused(msg) from None
    if stat.S_ISREG(mode):
        return p
    if not stat.S_ISDIR(mode):
        msg = f'{path}: not a regular file or bag folder (FIFO, device or socket)'
        raise BagRefused(msg)
    for entry in p.iterdir():
        try:
            emode = entry.stat().st_mode
        except OSError as err:
            msg = f'{path}: entry {entry.name} cannot be accessed ({err.strerror})'
            raise BagRefused(msg) from None
        if not (stat.S_ISREG(emode) or stat.S_ISDIR(emode)):
            msg = f'{path}: entry {entry.name} is not a regular file (FIFO, device or socket)'
            raise BagRefused(msg)
    return p


_DETAIL = re.compile(r'\((\w+(?:Error|Exception|Warning))\b[^()]*\)')


def safe_message(err: BaseException) -> str:
    """The error's message on one line, with the details of third-party exceptions removed.

    Readers quote the first line of what rosbags or a YAML parser said, which may quote the file;
    a reply to a DDS peer keeps only the exception's type name.
    """
    text = one_line(err) if isinstance(err, AnalysisError) else type(err).__name__
    return _DETAIL.sub(r'(\1)', text)


def analyse_bag(request: BagRequest) -> BagReply:
    """Analyse a bag in this process as the CLI does (``files.analyse_path``); never raise."""
    try:
        check_bag_entries(request.path)
        opts = FileOptions(
            analysis=AnalysisOptions(
                boundaries=BoundaryOptions(mode=request.boundary_mode, fraction=request.plateau_fraction),
                segmenter=request.segmenter,
                limits=request.limit_preset or None,
            ),
            source=SourceOptions(topic=request.topic or None, sound_topic=request.sound_topic or None),
        )
        result = analyse_path(Path(request.path), options=opts)
        runs = result.runs
        if not runs:
            return BagReply(False, 'no run found')
        incomplete = sum(not r.complete for r in runs)
        topics = sorted({r.topic for r in runs if r.topic})
        text = f'{len(runs)} runs' + (f', {incomplete} incomplete' if incomplete else '')
        if len(topics) > 1:
            text += f' on {", ".join(topics)}'
        return BagReply(True, text, runs)
    except Exception as err:  # the reply must always come
        return BagReply(False, safe_message(err))


_HEADER = struct.Struct('<Q')
"""Frame header of a pickled request or reply on the worker's pipes: the pickle's length [byte]."""
_ACK = b'\x06'
"""What the child writes as soon as it has read a request."""


class BagWorker:
    """One warm child process that analyses bags one at a time, started again after a timeout or a crash.

    The child (``python -m hsehv_analysis.recordings.bagjob``) imports the analysis once and then serves
    requests from its stdin, each a pickled :class:`BagRequest` behind a length header, answering
    each with a pickled :class:`BagReply` on its stdout, so that a call pays for its bag and not for
    an interpreter. Isolation stays that of a process: a request over its budget kills the child
    (BagTimeout), a child that dies answers one line, and the next request starts a new child.

    ``on_start(pid, starts)`` is called whenever a child is started (``starts``: how many so far).
    """

    def __init__(self, *, on_start: Callable[[int, int], None] | None = None) -> None:
        """No child yet: :meth:`start` (or the first :meth:`run`) starts it."""
        self.on_start = on_start
        self.proc: subprocess.Popen[bytes] | None = None
        self.starts = 0
        """Children started so far [1]."""
        self.served_by: int | None = None
        """Process id of the child handed the last request."""
        self._lock = threading.Lock()
        self._closed = False

    @property
    def pid(self) -> int | None:
        """The running child's process id, or None."""
        proc = self.proc
        return proc.pid if proc is not None and proc.poll() is None else None

    def start(self) -> None:
        """Start the child unless one is running (a dead one is reaped first)."""
        with self._lock:
            if self._closed:
                return
            if self.proc is not None and self.proc.poll() is None:
                return
            self._reap()
            env = dict(os.environ)  # the child imports the very package this process runs
            here = str(Path(__file__).resolve().parents[1])
            env['PYTHONPATH'] = os.pathsep.join([here, *filter(None, [env.get('PYTHONPATH')])])
            self.proc = subprocess.Popen(
                [sys.executable, '-m', 'hsehv_analysis.recordings.bagjob'],
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                stderr=subprocess.DEVNULL,
                env=env,
            )
            self.starts += 1
            pid, starts = self.proc.pid, self.starts
        if self.on_start is not None:
            self.on_start(pid, starts)

    def run(self, request: BagRequest, budget_s: float, *, stop: object | None = None) -> BagReply:
        """Analyse in the child within budget_s [s]; kill it then (BagTimeout) and start another.

        ``stop``: an object with ``is_set()`` (threading.Event): set, the child is killed at once.
        The child acknowledges each request as soon as it has read it: a child that ended before
        that (killed between requests) never had the request, which then goes to a new child.
        """
        data = pickle.dumps(request)
        deadline = time.monotonic() + budget_s
        for attempt in (1, 2):
            self.start()
            proc = self.proc
            if proc is None:
                return BagReply(False, 'the analyser is shutting down: bag analysis stopped')
            try:
                assert proc.stdin is not None
                proc.stdin.write(_HEADER.pack(len(data)) + data)
                proc.stdin.flush()
                self.served_by = proc.pid
                ack = self._read(proc, 1, deadline, stop, budget_s)
            except (OSError, ValueError):
                ack = b''
            if ack == _ACK:
                break
            if isinstance(ack, BagReply):
                return ack
            if attempt == 2:
                return self._died(proc)
            self.kill()  # it ended before it had the request: another one takes it
        head = self._read(proc, _HEADER.size, deadline, stop, budget_s)
        if isinstance(head, BagReply):
            return head
        if len(head) < _HEADER.size:
            return self._died(proc)
        body = self._read(proc, _HEADER.unpack(head)[0], deadline, stop, budget_s)
        if isinstance(body, BagReply):
            return body
        try:
            reply = pickle.loads(body)  # our own child's output
        except Exception as err:  # a truncated reply: the child died writing it
            self.kill()
            self.start()
            return BagReply(False, f'bag analysis reply unreadable ({type(err).__name__})')
        return reply if isinstance(reply, BagReply) else BagReply(False, 'bag analysis reply unreadable')

    def _read(
        self, proc: subprocess.Popen[bytes], n: int, deadline: float, stop: object | None, budget_s: float
    ) -> bytes | BagReply:
        """n bytes of the child's stdout (fewer at its end); a BagReply if stopped; BagTimeout at deadline."""
        assert proc.stdout is not None
        fd = proc.stdout.fileno()
        got = bytearray()
        while len(got) < n:
            if stop is not None and stop.is_set():  # type: ignore[attr-defined]
                self.kill()
                return BagReply(False, 'the analyser is shutting down: bag analysis stopped')
            left = deadline - time.monotonic()
            if left <= 0:
                self.kill()
                self.start()  # warm again for the next request
                msg = f'bag analysis took longer than {budget_s:g} s: stopped'
                raise BagTimeout(msg)
            try:
                ready, _, _ = select.select([fd], [], [], min(0.2, left))
                chunk = os.read(fd, min(n - len(got), 1 << 20)) if ready else None
            except (OSError, ValueError):
                chunk = b''
            if chunk == b'':
                break  # the child's end
            if chunk:
                got += chunk
        return bytes(got)

    def _died(self, proc: subprocess.Popen[bytes]) -> BagReply:
        """The child ended while it held a request: one line, and a new child for the next one."""
        try:
            code = proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            code = proc.wait()
        self.start()
        return BagReply(False, f'bag analysis failed (worker exit code {code})')

    def _reap(self) -> None:
        proc, self.proc = self.proc, None
        if proc is None:
            return
        if proc.poll() is None:
            proc.kill()
        for pipe in (proc.stdin, proc.stdout):
            try:
                if pipe is not None:
                    pipe.close()
            except OSError:
                pass
        try:
            proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            pass

    def kill(self) -> None:
        """Stop the child now (the next :meth:`start` or :meth:`run` starts another)."""
        with self._lock:
            self._reap()

    def close(self) -> None:
        """Stop the child for good."""
        with self._lock:
            self._closed = True
            self._reap()


def serve() -> None:
    """Child side: framed pickled BagRequests on stdin, each answered by a framed pickled BagReply."""
    stdin, stdout = sys.stdin.buffer, sys.stdout.buffer
    while True:
        head = stdin.read(_HEADER.size)
        if len(head) < _HEADER.size:
            return  # the parent closed the pipe: done
        raw = stdin.read(_HEADER.unpack(head)[0])
        stdout.write(_ACK)
        stdout.flush()
        request = pickle.loads(raw)  # from our own parent
        data = pickle.dumps(analyse_bag(request))
        stdout.write(_HEADER.pack(len(data)) + data)
        stdout.flush()


if __name__ == '__main__':
    # run the copy imported under its own name, so that the reply pickles as
    # hsehv_analysis.recordings.bagjob.BagReply
    from hsehv_analysis.recordings.bagjob import serve as _serve

    _serve()
