"""The warm bag worker (hsehv_analysis.recordings.bagjob.BagWorker): one process for many requests,
isolated still.

A call pays for its bag, not for an interpreter: two requests are served by the same child; a child
killed between requests is replaced and the next request answered; a request over its budget kills
the child (BagTimeout) and a fresh one is ready; a child that dies holding a request is one line.
"""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest

from hsehv_analysis.recordings.bagjob import BagReply, BagRequest, BagTimeout, BagWorker
from hsehv_analysis.recordings.bagwriter import write_bag
from hsehv_analysis.recordings.synthetic import trip


@pytest.fixture
def bag(tmp_path: Path) -> Path:
    write_bag(tmp_path / 'bag', trip(fs=256.0).recording)
    return tmp_path / 'bag'


@pytest.fixture
def worker():
    started: list[tuple[int, int]] = []
    w = BagWorker(on_start=lambda pid, n: started.append((pid, n)))
    w.started = started  # type: ignore[attr-defined]
    yield w
    w.close()


def gone(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    return Path(f'/proc/{pid}/stat').read_text().split()[2] == 'Z'


@pytest.mark.slow
def test_two_requests_one_child(worker: BagWorker, bag: Path) -> None:
    a = worker.run(BagRequest(str(bag)), 300)
    pid = worker.pid
    b = worker.run(BagRequest(str(bag)), 300)
    assert a.success and b.success, (a.message, b.message)
    assert len(a.runs) == len(b.runs) == 1
    assert a.runs[0].vibration['y'].pp.max_pkpk == b.runs[0].vibration['y'].pp.max_pkpk
    assert worker.pid == pid and worker.starts == 1 and len(worker.started) == 1  # type: ignore[attr-defined]


@pytest.mark.slow
def test_child_killed_between_requests_is_replaced(worker: BagWorker, bag: Path) -> None:
    assert worker.run(BagRequest(str(bag)), 300).success
    pid = worker.pid
    assert pid is not None
    os.kill(pid, signal.SIGKILL)
    reply = worker.run(BagRequest(str(bag)), 300)
    assert reply.success, reply.message
    assert worker.starts == 2 and worker.pid not in (None, pid)


@pytest.mark.slow
def test_over_budget_the_child_is_killed_and_another_is_ready(
    worker: BagWorker, bag: Path, tmp_path: Path
) -> None:
    worker.start()
    pid = worker.pid
    assert pid is not None
    long_bag = tmp_path / 'long'
    rec = trip(fs=512.0, cruise=600.0).recording  # ten minutes: far more than 0.05 s (in bulk about 0.5 s)
    write_bag(long_bag, rec)
    with pytest.raises(BagTimeout, match='longer than 0.05 s'):
        worker.run(BagRequest(str(long_bag)), 0.05)
    assert gone(pid)
    assert worker.starts == 2 and worker.pid not in (None, pid)
    assert worker.run(BagRequest(str(bag)), 300).success


class _Crash:
    """Unpickled in the child, it ends the child at once (as a crash in a reader would)."""

    def __reduce__(self):
        return (os._exit, (3,))


@pytest.mark.slow
def test_child_that_dies_holding_a_request_is_one_line(worker: BagWorker, bag: Path) -> None:
    request = BagRequest(str(bag))
    request.segmenter = _Crash()  # type: ignore[assignment]
    reply = worker.run(request, 300)
    assert isinstance(reply, BagReply) and not reply.success
    assert reply.message == 'bag analysis failed (worker exit code 3)'
    assert worker.run(BagRequest(str(bag)), 300).success
    assert worker.starts == 2


@pytest.mark.slow
def test_refused_path_is_answered_in_the_child_too(worker: BagWorker, tmp_path: Path) -> None:
    fifo = tmp_path / 'x.mcap'
    os.mkfifo(fifo)
    reply = worker.run(BagRequest(str(fifo)), 60)
    assert not reply.success and 'FIFO' in reply.message
