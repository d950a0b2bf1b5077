"""Publishing that outlasts a writer's refusal.

A reliable writer whose history is full of messages its subscribers have not acknowledged blocks in
``publish()`` for its max blocking time and then refuses the message (Fast DDS: ``RCLError``
"cannot publish data"). Raised out of a callback, that ends the node, and the message is lost.
:func:`publish_waiting` tries again until the writer takes it, saying so once per wait; it gives up
only when the node's context shuts down (a stop).
"""

from __future__ import annotations

import time
from typing import Any

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

from hsehv_core.text import one_line

RETRY_S = 0.01
"""Pause between two tries [s] (each try itself may block for the writer's max blocking time)."""


def publish_waiting(publisher: Any, msg: Any, *, node: Any) -> bool:
    """Publish ``msg``, trying again while the writer refuses it; False only if ``node``'s context
    shut down before it was taken (the message is then not sent).

    Args:
        publisher: An rclpy publisher.
        msg: The message.
        node: Its node: its context ends the wait, its logger says once that it waits and when it
            ended. Neither is touched while the writer takes the message (the per-sample path).

    """
    try:
        publisher.publish(msg)
        return True
    except _rclpy.RCLError as exc:
        first = exc
    start = time.monotonic()
    topic = getattr(publisher, 'topic_name', '?')
    logger, context = node.get_logger(), node.context
    logger.warning(f'{topic}: publish refused ({one_line(first)}): a subscriber is behind; waiting for it')
    while context.ok():
        time.sleep(RETRY_S)
        try:
            publisher.publish(msg)
        except _rclpy.RCLError:
            continue
        logger.info(f'{topic}: published again after {time.monotonic() - start:.2f} s of waiting')
        return True
    return False


__all__ = ['RETRY_S', 'publish_waiting']
