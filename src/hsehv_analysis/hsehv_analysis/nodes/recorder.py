"""Recorder node: raw subscriptions into a rosbag2 bag (MCAP or sqlite3) that keeps what it received.

Parameters (defaults in ``config/recorder.yaml``, all read at start-up): ``topics``, ``output``,
``storage``, ``reliability``, ``flush_period``, ``drain_quiet``, ``drain_timeout``.

- Every ``flush_period`` the bag is put on disk (:class:`hsehv_analysis.recordings.bagwriter.BagWriter`): a
  SIGKILL or a power cut loses at most that much; the bag it leaves is read directly by the analyser
  and repaired by ``python -m hsehv_analysis.repair BAG``.
- On SIGINT or SIGTERM the node keeps taking what DDS has already delivered until no message came
  for ``drain_quiet`` (at most ``drain_timeout``), then closes the bag and logs the counts; a second
  signal closes at once. Exit code 0 either way.
- A full disk: one error line, the bag closed with what fitted, exit code 1.
- An output path that exists or cannot be created, or an invalid parameter: one line, exit code 2,
  nothing created.

Every 50 ms while it grows, the node publishes the count of received messages on ``~/count``
(std_msgs/UInt64).
"""

from __future__ import annotations

import importlib
import signal
import sys
import time
from pathlib import Path
from typing import Any

from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions, install_signal_handlers
from std_msgs.msg import UInt64

from hsehv_analysis.errors import RecordingError
from hsehv_analysis.recordings.bagwriter import STORAGES, BagWriter, DiskFullError
from hsehv_analysis.recordings.typestore import UnknownTypeError, register_installed, typestore
from hsehv_ros.entry import run, trace
from hsehv_ros.parameters import ParameterError, Parameters, Spec
from hsehv_ros.qos import RELIABILITY, stream_qos

NAME = 'recorder'
COUNT_PERIOD = 0.05
"""Period of the ``~/count`` messages and of the stop checks [s]."""
TAKE_BATCH = 2000
"""Most messages taken from one subscription per executor callback."""

SPECS = [
    Spec(
        name='topics',
        description='topics to record (any message type, written raw)',
        kind='str_list',
        read_only=True,
        topic=True,
    ),
    Spec(
        name='output',
        description='bag folder to create; empty: recording_<local time> in the working directory',
        read_only=True,
    ),
    Spec(name='storage', description='bag storage', choices=tuple(STORAGES), read_only=True),
    Spec(
        name='reliability',
        description='QoS reliability of the subscriptions (keep-last 10000)',
        choices=RELIABILITY,
        read_only=True,
    ),
    Spec(
        name='flush_period',
        description='longest time between two flushes of the bag to disk',
        unit='s',
        low=0.01,
        high=1.0,
        read_only=True,
    ),
    Spec(
        name='drain_quiet',
        description='after SIGINT/SIGTERM: close once no message came for this long',
        unit='s',
        low=0.01,
        high=10.0,
        read_only=True,
    ),
    Spec(
        name='drain_timeout',
        description='after SIGINT/SIGTERM: close after this long at the latest',
        unit='s',
        low=0.1,
        high=600.0,
        read_only=True,
    ),
]


def _import_type(name: str) -> Any:
    pkg, _, cls = name.split('/')
    return getattr(importlib.import_module(f'{pkg}.msg'), cls)


class Recorder(Node):
    """Record chosen topics into a bag; on a stop signal, take what DDS already delivered, then close."""

    def __init__(self) -> None:
        """Check the parameters and the output path, create the bag, start discovery."""
        super().__init__(NAME)
        # Our own SIGINT/SIGTERM handling: rclpy's would shut the context down at once, and the
        # messages DDS has delivered but the node has not yet taken would be lost with it.
        self.signals = 0
        install_signal_handlers(SignalHandlerOptions.NO)
        signal.signal(signal.SIGINT, self._on_signal)
        signal.signal(signal.SIGTERM, self._on_signal)
        self.params = Parameters(self, SPECS, package='hsehv_analysis', config_file='recorder.yaml')
        p = self.params
        self.topics = [str(t) for t in p['topics']]
        if not self.topics:
            raise ParameterError('parameter topics: give at least one topic')
        self.full_names = []
        for topic in self.topics:
            try:
                self.full_names.append(self.resolve_topic_name(topic))
            except Exception:  # rclpy raises its own exception types for invalid names
                raise ParameterError(f'parameter topics: {topic!r} is not a valid topic name') from None
        self.qos = stream_qos(p['reliability'])
        out = p['output'] or time.strftime('recording_%Y%m%d_%H%M%S')
        self.writer = BagWriter(Path(out), storage=p['storage'])
        self.path = self.writer.path
        self.store = typestore()
        self.conns: dict[str, Any] = {}
        self.refused: set[str] = set()
        self.subs = []
        self.closed = False
        self.count = 0
        self.count_at_signal: int | None = None
        self.stop_started = 0.0
        self.last_message = time.monotonic()
        self.reported = -1
        self.pub = self.create_publisher(UInt64, '~/count', 10)
        self.create_timer(0.2, self.discover)
        self.create_timer(p['flush_period'], self.flush)
        self.create_timer(COUNT_PERIOD, self.tick)
        self.get_logger().info(f'recording {self.topics} into {self.path} ({p["storage"]})')

    def _on_signal(self, signum: int, frame: object) -> None:
        trace('signal')
        self.signals += 1

    def discover(self) -> None:
        """Subscribe to the topics as soon as their types are known on the graph."""
        if self.closed or self.signals:
            return
        known = dict(self.get_topic_names_and_types())
        for full in self.full_names:
            if full in self.conns or full in self.refused or full not in known:
                continue
            types = known[full]
            typename = types[0]
            try:
                register_installed(self.store, typename)
                msg_class = _import_type(typename)
            except (UnknownTypeError, ImportError, AttributeError, ValueError) as exc:
                self.refused.add(full)
                self.get_logger().error(f'{full} [{typename}] not recorded: {exc}')
                continue
            if len(types) > 1:
                self.get_logger().warning(
                    f'{full} has several types ({", ".join(types)}): recording {typename}'
                )
            conn = self._guarded(
                lambda f=full, t=typename: self.writer.add_connection(f, t, store=self.store)
            )
            self.conns[full] = conn
            box: list[Any] = []
            sub = self.create_subscription(
                msg_class, full, lambda raw, c=conn, b=box: self.on_message(c, raw, b[0]), self.qos, raw=True
            )
            box.append(sub)
            self.subs.append(sub)
            self.get_logger().info(f'subscribed {full} [{typename}]')

    def on_message(self, conn: Any, raw: bytes, sub: Any) -> None:
        """Write the message, then what else the subscription holds (up to TAKE_BATCH).

        Taking the queued messages here, rather than one per executor cycle, is what lets one Python
        process keep up with a 10 kHz stream: the executor's per-message overhead is paid once a batch.
        """
        if self.closed:
            return
        write = self.writer.write
        n = 0
        try:
            write(conn, time.time_ns(), raw)
            n = 1
            handle = sub.handle
            with handle:
                while n < TAKE_BATCH:
                    taken = handle.take_message(sub.msg_type, True)
                    if taken is None:
                        break
                    write(conn, time.time_ns(), taken[0])
                    n += 1
        except DiskFullError as exc:
            self.count += n
            self._disk_full(exc)
        self.count += n
        self.last_message = time.monotonic()

    def flush(self) -> None:
        """Put what was received on disk."""
        if not self.closed:
            self._guarded(self.writer.flush)

    def _guarded(self, action: Any) -> Any:
        try:
            return action()
        except DiskFullError as exc:
            self._disk_full(exc)

    def _disk_full(self, exc: DiskFullError) -> None:
        self.closed = True
        self.get_logger().error(str(exc))
        raise SystemExit(1) from None

    def tick(self) -> None:
        """Publish the count; after a stop signal, close once DDS has nothing more to deliver."""
        if self.count != self.reported:
            self.reported = self.count
            self.pub.publish(UInt64(data=self.count))
        if not self.signals or self.closed:
            return
        now = time.monotonic()
        if self.count_at_signal is None:
            self.count_at_signal = self.count
            self.stop_started = now
            self.last_message = max(self.last_message, now - self.params['drain_quiet'] / 2)
        quiet = now - self.last_message >= self.params['drain_quiet']
        late = now - self.stop_started >= self.params['drain_timeout']
        if quiet or late or self.signals > 1:
            if late and not quiet:
                self.get_logger().warning(
                    f'messages still arriving {self.params["drain_timeout"]:g} s after the stop signal: '
                    'closing'
                )
            trace('drained')
            self.close()
            raise ExternalShutdownException

    def close(self) -> None:
        """Close the bag once (flush, index, metadata.yaml) and say how many messages it holds."""
        if self.closed:
            return
        self.closed = True
        for sub in self.subs:
            self.destroy_subscription(sub)
        self.subs = []
        try:
            n = self.writer.close()
        except DiskFullError as exc:
            self.get_logger().error(str(exc))
            raise SystemExit(1) from None
        after = (
            ''
            if self.count_at_signal is None
            else f', {self.count - self.count_at_signal} of them taken after the stop signal'
        )
        print(f'recorder: closed {self.path} with {n} messages (received {self.count}{after})', flush=True)


def main(args: list[str] | None = None) -> None:
    """Run until SIGINT or SIGTERM, then drain and close the bag."""
    sys.exit(run(Recorder, name=NAME, args=args, startup_errors=(RecordingError,)))


if __name__ == '__main__':
    main()
