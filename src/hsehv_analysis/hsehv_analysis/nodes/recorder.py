"""Recorder node: raw subscriptions into a rosbag2 bag written with rosbags.

Parameters: ``topics`` (string array), ``output`` (bag folder), ``storage`` (mcap or sqlite3).
On SIGINT or SIGTERM the bag is closed, so every message the node received is in it. Every 50 ms
while it grows, the node publishes the count of written messages on ``~/count`` (std_msgs/UInt64),
and it logs the final count when it closes.
"""

from __future__ import annotations

import importlib
import signal
import sys
import time
from pathlib import Path

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rosbags.rosbag2 import StoragePlugin, Writer
from std_msgs.msg import UInt64

from hsehv_analysis.bagio import typestore


def _import_type(name: str) -> type:
    pkg, _, cls = name.split('/')
    return getattr(importlib.import_module(f'{pkg}.msg'), cls)


class Recorder(Node):
    """Record chosen topics into a bag."""

    def __init__(self) -> None:
        """Declare parameters and open the bag."""
        super().__init__('recorder')
        self.declare_parameter('topics', ['car/imu'], ParameterDescriptor(description='topics to record'))
        self.declare_parameter('output', '', ParameterDescriptor(description='bag folder; empty: recording_<time>'))
        self.declare_parameter('storage', 'mcap', ParameterDescriptor(description='mcap or sqlite3'))
        self.declare_parameter('reliability', 'reliable', ParameterDescriptor(
            description='QoS of the subscriptions: reliable (keep-last 10000) or best_effort'))
        rel = str(self.get_parameter('reliability').value)
        self.qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10000,
                              reliability=ReliabilityPolicy.BEST_EFFORT if rel == 'best_effort'
                              else ReliabilityPolicy.RELIABLE)
        self.topics = [str(t) for t in self.get_parameter('topics').value]
        out = str(self.get_parameter('output').value) or time.strftime('recording_%Y%m%d_%H%M%S')
        storage = str(self.get_parameter('storage').value)
        plugin = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}[storage]
        self.writer = Writer(Path(out), version=9, storage_plugin=plugin)
        self.writer.open()
        self.path = out
        self.count = 0
        self.conns: dict[str, object] = {}
        self.subs = []
        self.closed = False
        self.add_on_set_parameters_callback(lambda params: SetParametersResult(
            successful=False, reason='recorder parameters are read at start-up: restart the node with '
                                     '--ros-args -p NAME:=VALUE (or a --params-file)'))
        self.pub = self.create_publisher(UInt64, '~/count', 10)
        self.timer = self.create_timer(0.2, self.discover)
        self.unreported = False
        self.count_timer = self.create_timer(0.05, self.report)
        self.get_logger().info(f'recording {self.topics} into {out} ({storage})')

    def discover(self) -> None:
        """Subscribe to the topics as soon as their types are known."""
        known = dict(self.get_topic_names_and_types())
        for topic in self.topics:
            full = self.resolve_topic_name(topic)
            if full in self.conns or full not in known:
                continue
            typename = known[full][0]
            conn = self.writer.add_connection(full, typename, typestore=typestore())
            self.conns[full] = conn
            sub = self.create_subscription(
                _import_type(typename), full, lambda raw, c=conn: self.on_message(c, raw), self.qos, raw=True,
            )
            self.subs.append(sub)
            self.get_logger().info(f'subscribed {full} [{typename}]')

    def on_message(self, conn: object, raw: bytes) -> None:
        """Write one raw message and acknowledge it."""
        if self.closed:
            return
        self.writer.write(conn, time.time_ns(), raw)  # type: ignore[arg-type]
        self.count += 1
        self.unreported = True

    def report(self) -> None:
        """Publish the count of written messages (every 50 ms while it changes: a message per
        written message would halve the rate the recorder keeps up with)."""
        if self.unreported:
            self.unreported = False
            self.pub.publish(UInt64(data=self.count))

    def close(self) -> None:
        """Close the bag (idempotent)."""
        if not self.closed:
            self.closed = True
            self.writer.close()
            print(f'recorder: closed {self.path} with {self.count} messages', flush=True)


def main(args: list[str] | None = None) -> None:
    """Run until SIGINT or SIGTERM, then close the bag."""
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = Recorder()
    stop = []

    def handler(signum: int, frame: object) -> None:
        stop.append(signum)

    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)
    from rclpy.executors import SingleThreadedExecutor

    executor = SingleThreadedExecutor()  # one executor for the whole run: rclpy.spin_once would
    executor.add_node(node)              # rebuild it for every message
    try:
        while not stop and rclpy.ok():
            executor.spin_once(timeout_sec=0.05)
    finally:
        executor.shutdown()
        node.close()
        node.destroy_node()
        rclpy.try_shutdown()
    sys.exit(0)


if __name__ == '__main__':
    main()
