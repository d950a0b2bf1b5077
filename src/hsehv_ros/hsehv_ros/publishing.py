"""Publishing that outlasts a writer's refusal.

A reliable writer whose history is full of messages its subscribers have not acknowledged blocks in
``publish()`` for its max blocking time and then refuses the message (Fast DDS: ``RCLError``
"cannot publish data"). Raised out of a callback, that ends the node, and the message is lost.
:func:`publish_waiting` tries again until the writer takes it, saying so once per wait; it gives up
only when the node's context shuts down (a stop). A timer that must not block (rail_profile) uses
:func:`try_publish` and keeps the message for its next tick. The one place in hsehv that names
rclpy's ``RCLError``.
"""

from __future__ import annotations

import time
from typing import Any

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

from hsehv_core.text import one_line

RETRY_S = 0.01
"""Pause between two tries [s] (each try itself may block for the writer's max blocking time)."""


def try_publish(publisher: Any, msg: Any) -> Exception | None:
    """Publish ``msg`` once: None when the writer took it, else its refusal (the ``RCLError``)."""
    try:
        publisher.publish(msg)
    except _rclpy.RCLError as exc:
        return exc
    return None


def refused(publisher: Any, exc: Exception) -> str:
    """The one line that says a publish was refused and the publisher waits."""
    topic = getattr(publisher, 'topic_name', '?')
    return f'{topic}: publish refused ({one_line(exc)}): a subscriber is behind; waiting for it'


def publish_waiting(publisher: Any, msg: Any, *, node: Any) -> bool:
    """Publish ``msg``, trying again while the writer refuses it; False only if ``node``'s context
    shut down before it was taken (the message is then not sent).

    Args:
        publisher: An rclpy publisher.
        msg: The message.
        node: Its node: its context ends the wait, its logger says once that it waits and when it
            ended. Neither is touched while the writer takes the message (the per-sample path).

    """
    first = try_publish(publisher, msg)
    if first is None:
        return True
    start = time.monotonic()
    logger, context = node.get_logger(), node.context
    logger.warning(refused(publisher, first))
    while context.ok():
        time.sleep(RETRY_S)
        if try_publish(publisher, msg) is None:
            logger.info(
                f'{getattr(publisher, "topic_name", "?")}: published again after '
                f'{time.monotonic() - start:.2f} s of waiting'
            )
            return True
    return False


__all__ = ['RETRY_S', 'publish_waiting', 'refused', 'try_publish']
