"""publish_waiting: a refused message is sent once the writer takes it, never dropped, never twice."""

from __future__ import annotations

import pytest

rclpy = pytest.importorskip('rclpy')
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy  # noqa: E402

from hsehv_ros.publishing import publish_waiting  # noqa: E402


class Writer:
    topic_name = '/car/imu'

    def __init__(self, refusals: int) -> None:
        self.refusals, self.sent = refusals, []

    def publish(self, msg) -> None:
        if self.refusals:
            self.refusals -= 1
            raise _rclpy.RCLError('Failed to publish: cannot publish data')
        self.sent.append(msg)


class Log:
    def __init__(self) -> None:
        self.lines: list[tuple[str, str]] = []

    def warning(self, text: str) -> None:
        self.lines.append(('warning', text))

    def info(self, text: str) -> None:
        self.lines.append(('info', text))


class Context:
    def __init__(self, ok_for: int = 10**9) -> None:
        self.left = ok_for

    def ok(self) -> bool:
        self.left -= 1
        return self.left >= 0


class Node:
    """What publish_waiting reads of a node, counting how often (never while the writer takes)."""

    def __init__(self, log: Log, context: Context) -> None:
        self.log, self._context, self.reads = log, context, 0

    def get_logger(self) -> Log:
        self.reads += 1
        return self.log

    @property
    def context(self) -> Context:
        self.reads += 1
        return self._context


def test_taken_at_once_says_nothing() -> None:
    w, log = Writer(0), Log()
    node = Node(log, Context())
    assert publish_waiting(w, 'm', node=node)
    assert w.sent == ['m'] and log.lines == [] and node.reads == 0  # nothing more on the hot path


def test_refused_then_taken_once_and_the_wait_said_once() -> None:
    w, log = Writer(5), Log()
    assert publish_waiting(w, 'm', node=Node(log, Context()))
    assert w.sent == ['m']
    assert [kind for kind, _ in log.lines] == ['warning', 'info']
    assert '/car/imu' in log.lines[0][1] and 'cannot publish data' in log.lines[0][1]


def test_a_stop_ends_the_wait_without_sending() -> None:
    w, log = Writer(10**6), Log()
    assert not publish_waiting(w, 'm', node=Node(log, Context(ok_for=3)))
    assert w.sent == [] and len(log.lines) == 1


def test_other_errors_are_not_swallowed() -> None:
    class Broken(Writer):
        def publish(self, msg) -> None:
            raise TypeError('not a message')

    with pytest.raises(TypeError):
        publish_waiting(Broken(0), 'm', node=Node(Log(), Context()))
