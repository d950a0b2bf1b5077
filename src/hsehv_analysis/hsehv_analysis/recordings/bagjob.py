"""Bag analysis in a child process with a time budget: the work behind the analyser's ~/analyse_bag.

The analyser node must keep taking its live stream while a bag of millions of messages is read, so
the bag is analysed by ``python -m hsehv_analysis.recordings.bagjob`` in its own process (its own interpreter,
no shared lock with the node), which the node kills when the budget is spent or the node stops.
The request goes to the child's stdin and the results come back on its stdout, pickled.

Only regular files and bag folders whose entries are regular files or folders are opened: a FIFO,
device or socket would block a reader forever, so it is refused before anything is opened, with a
message that names the path and never its content.
"""

from __future__ import annotations

import os
import pickle
import re
import stat
import subprocess
import sys
import time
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
                segmenter=request.segmenter, limits=request.limit_preset or None,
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
    except Exception as err:  # noqa: BLE001 - the reply must always come
        return BagReply(False, safe_message(err))


class BagJob:
    """One bag analysis in a child process."""

    def __init__(self, request: BagRequest) -> None:
        """Start the child and hand it the request."""
        self.request = request
        self.proc = subprocess.Popen(
            [sys.executable, '-m', 'hsehv_analysis.recordings.bagjob'],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            env=dict(os.environ),
        )
        self._input: bytes | None = pickle.dumps(request)

    def wait(self, budget_s: float, *, stop: object | None = None) -> BagReply:
        """Wait for the reply for at most budget_s [s]; kill the child then (BagTimeout).

        ``stop``: an object with ``is_set()`` (threading.Event): set, the child is killed at once.
        """
        deadline = time.monotonic() + budget_s
        while True:
            left = deadline - time.monotonic()
            try:
                out, _ = self.proc.communicate(self._input, timeout=max(0.01, min(0.2, left)))
                break
            except subprocess.TimeoutExpired:
                self._input = None  # communicate() continues with the same input
                if stop is not None and stop.is_set():  # type: ignore[attr-defined]
                    self.kill()
                    return BagReply(False, 'the analyser is shutting down: bag analysis stopped')
                if time.monotonic() >= deadline:
                    self.kill()
                    msg = f'bag analysis took longer than {budget_s:g} s: stopped'
                    raise BagTimeout(msg) from None
        if self.proc.returncode != 0 or not out:
            return BagReply(False, f'bag analysis failed (worker exit code {self.proc.returncode})')
        try:
            reply = pickle.loads(out)  # noqa: S301 - our own child's output
        except Exception as err:  # noqa: BLE001
            return BagReply(False, f'bag analysis reply unreadable ({type(err).__name__})')
        return reply if isinstance(reply, BagReply) else BagReply(False, 'bag analysis reply unreadable')

    def kill(self) -> None:
        """Stop the child now."""
        if self.proc.poll() is None:
            self.proc.kill()
        try:
            self.proc.communicate(timeout=5.0)
        except (subprocess.TimeoutExpired, ValueError, OSError):
            pass


def main() -> None:
    """Child side: a pickled BagRequest on stdin, the pickled BagReply on stdout."""
    request = pickle.loads(sys.stdin.buffer.read())  # noqa: S301 - from our own parent
    reply = analyse_bag(request)
    sys.stdout.buffer.write(pickle.dumps(reply))
    sys.stdout.buffer.flush()


if __name__ == '__main__':
    # run the copy imported under its own name, so that the reply pickles as
    # hsehv_analysis.recordings.bagjob.BagReply
    from hsehv_analysis.recordings.bagjob import main as _main  # noqa: PLW0406

    _main()
