"""Graph checks the nodes share: a second publisher on a topic, said only once it is real."""

from __future__ import annotations

import time
from collections.abc import Callable

DDS_LEASE_S = 20.0
"""Fast DDS's default participant lease: a process killed without a goodbye (SIGKILL, a crash)
stays on every graph's books this long, its publishers with it [s]."""

SECOND_PUBLISHER_S = 25.0
"""More than one publisher on a topic is said once it has lasted this long, longer than
DDS_LEASE_S: a publisher restarted after a kill is one publisher, not two [s]."""


class PublisherWatch:
    """Says when a topic has more than one publisher, not when a dead one is still on the books.

    Feed it the graph's publisher count of each topic at every check (``update``); it returns the
    count to warn about when more than one publisher has been seen on every check for
    ``confirm_s``, once per count, and again after the topic was back to one publisher.
    """

    def __init__(
        self, *, confirm_s: float = SECOND_PUBLISHER_S, clock: Callable[[], float] = time.monotonic
    ) -> None:
        """Set the time a second publisher must last [s] and the clock [s]."""
        self.confirm_s = float(confirm_s)
        self.clock = clock
        self._since: dict[str, float] = {}
        self._said: dict[str, int] = {}

    def update(self, topic: str, count: int) -> int:
        """The publisher count of ``topic`` now; the count to warn about, or 0 (nothing to say)."""
        if count <= 1:
            self._since.pop(topic, None)
            self._said.pop(topic, None)
            return 0
        now = self.clock()
        since = self._since.setdefault(topic, now)
        if now - since < self.confirm_s or self._said.get(topic) == count:
            return 0
        self._said[topic] = count
        return count
