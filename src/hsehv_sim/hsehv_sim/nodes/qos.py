"""QoS profiles of the hsehv data streams.

Excitation blocks, car state and car acceleration are reliable, keep-last 10000: a recorder or
analyser must not lose samples when the simulation runs faster than real time, and 10000 messages
absorb ten seconds of a 1 kHz Imu stream (100 s of 10-sample excitation blocks) should a subscriber
fall behind for a while. Subscribers asking for best effort (e.g. sensor-data tools) still match.
"""

from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

STREAM_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10000, reliability=ReliabilityPolicy.RELIABLE)
