"""QoS profiles of the hsehv data streams.

Excitation blocks, car state and car acceleration are reliable, keep-last 10000: a recorder or
analyser must not lose samples when the simulation runs faster than real time, and 10000 messages
absorb ten seconds of a 1 kHz Imu stream (100 s of 10-sample blocks) should a subscriber fall behind
for a while. Beyond that the writer is not sure to wait: it may block in ``publish()`` for its max
blocking time ("cannot publish data"), or overwrite the oldest unacknowledged messages (measured: to
a stopped subscriber it overwrote and went on). The subscribers count what is lost from the
sequence numbers or stamps and say so. Best-effort subscribers (sensor tools) still match.

Results (one message per run: RideQuality, RideDiagnostics) are reliable, keep-last 10 and
transient-local: a tool that joins after a ride (a dashboard, ``ros2 topic echo`` started late) is
sent the last 10, and volatile subscribers match as before.
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

STREAM_DEPTH = 10000
"""History depth of every hsehv data stream, on publishers and subscribers [messages]."""

STREAM_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=STREAM_DEPTH, reliability=ReliabilityPolicy.RELIABLE
)

RESULT_DEPTH = 10
"""Results a late-joining subscriber is sent: the last runs' reports [messages]."""

RESULT_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=RESULT_DEPTH,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
"""QoS of the per-run result topics (ride_quality, ride_diagnostics)."""

RELIABILITY = ('reliable', 'best_effort')
"""Reliability names accepted by :func:`stream_qos` (and by the nodes' ``reliability`` parameter)."""


def stream_qos(reliability: str = 'reliable', *, depth: int = STREAM_DEPTH) -> QoSProfile:
    """The stream QoS with the given reliability (``reliable`` or ``best_effort``)."""
    if reliability not in RELIABILITY:
        msg = f'reliability must be one of {", ".join(RELIABILITY)}, got {reliability!r}'
        raise ValueError(msg)
    policy = ReliabilityPolicy.RELIABLE if reliability == 'reliable' else ReliabilityPolicy.BEST_EFFORT
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=policy)
