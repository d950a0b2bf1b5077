"""Lockstep topics: one request, one answer, taken directly from the subscription, no executor between.

The active guide loop (simulator <-> guide_controller) exchanges one ``guide/sensors`` and one
``guide/force`` message per sample. An rclpy executor costs a wait-set rebuild and a task per
message, which caps a publish/wait loop at a few hundred round trips per second on a loaded machine;
:class:`DirectSubscription` waits on its own wait set and takes the message itself, so a round trip
costs two publishes, two takes and the DDS latency.

:data:`LOCKSTEP_QOS`: reliable, keep-last 100, volatile, on both topics (issue 18).
"""

from __future__ import annotations

import time
from typing import Any

from rclpy.callback_groups import CallbackGroup
from rclpy.guard_condition import GuardCondition
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

LOCKSTEP_DEPTH = 100
"""History depth of the lockstep topics [messages]."""

LOCKSTEP_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=LOCKSTEP_DEPTH,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
"""QoS of ``guide/sensors`` and ``guide/force``: reliable, keep-last 100, volatile."""

SENSORS_TOPIC = 'guide/sensors'
FORCE_TOPIC = 'guide/force'


class Unserved(CallbackGroup):
    """A callback group no executor runs: its subscription is taken by its owner alone."""

    def can_execute(self, entity: object) -> bool:
        return False

    def beginning_execution(self, entity: object) -> bool:
        return False

    def ending_execution(self, entity: object) -> None:
        pass


class DirectSubscription:
    """A subscription its owner waits on and takes from directly (any thread; one thread at a time).

    :meth:`take` returns the next message or None at once; :meth:`wait` blocks until a message may
    be there, ``timeout`` passes, or :meth:`wake` is called (from another thread, to stop a waiter).
    """

    def __init__(self, node: Node, msg_type: type, topic: str, qos: QoSProfile) -> None:
        """Create the subscription on ``node`` (so the graph shows it) with a wait set of its own."""
        self.msg_type = msg_type
        self.sub = node.create_subscription(
            msg_type, topic, lambda _msg: None, qos, callback_group=Unserved()
        )
        self.context = node.context
        self._wake = GuardCondition(None, None, context=node.context)
        self._wait_set = _rclpy.WaitSet(1, 1, 0, 0, 0, 0, node.context.handle)

    @property
    def topic_name(self) -> str:
        """The resolved topic name."""
        return self.sub.topic_name

    def publisher_count(self) -> int:
        """Publishers matched with this subscription."""
        return self.sub.get_publisher_count()

    def take(self) -> Any | None:
        """The next message received, or None."""
        with self.sub.handle:
            got = self.sub.handle.take_message(self.msg_type, False)
        return None if got is None else got[0]

    def wait(self, timeout: float) -> None:
        """Block until a message may be there, ``timeout`` seconds passed, or :meth:`wake`."""
        ws = self._wait_set
        ws.clear_entities()
        with self.sub.handle:
            ws.add_subscription(self.sub.handle)
        ws.add_guard_condition(self._wake.handle)
        ws.wait(max(0, int(timeout * 1e9)))

    def take_within(self, timeout: float) -> Any | None:
        """The next message, waiting at most ``timeout`` seconds for it; None if none came."""
        msg = self.take()
        if msg is not None:
            return msg
        end = time.monotonic() + timeout
        while True:
            left = end - time.monotonic()
            if left <= 0.0:
                return self.take()
            self.wait(left)
            msg = self.take()
            if msg is not None:
                return msg

    def wake(self) -> None:
        """End a :meth:`wait` of another thread now."""
        try:
            self._wake.trigger()
        except Exception:  # the context is already shut down: nothing to wake
            pass
