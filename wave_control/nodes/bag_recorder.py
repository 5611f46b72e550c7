"""``bag_recorder``: record the contract topics to a rosbag2 (mcap or sqlite3) with rosbags.

Raw (serialised) subscriptions, so nothing is deserialised on the way to disk. The writer
flushes every ``flush_period_s`` (see :mod:`wave_control.io.recording`): a SIGKILL loses at
most that much, and ``python -m wave_control recover BAG`` makes such a bag readable.
SIGINT/SIGTERM close the bag cleanly; further signals during the close are ignored. Per-topic
message counts and stamp gaps go into the bag's custom metadata (``wave_control.messages``,
``wave_control.gaps``). A bag can be split by size or duration into ``<output>_NNN`` bags.
"""

from __future__ import annotations

import importlib
import json
import re
import signal
import struct
import sys
from typing import Any

import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from wave_control.core.errors import WaveControlError
from wave_control.core.params import ParamSpec
from wave_control.io.recording import RecordingError, SafeBagWriter
from wave_control.nodes._diagnostics import ERROR, OK, Diagnostics
from wave_control.nodes._params import declare
from wave_control.nodes._runner import make_executor

CONTRACT_TOPICS = {
    'motor/joint_states': 'sensor_msgs/msg/JointState',
    'motor/effort_command': 'std_msgs/msg/Float64MultiArray',
    'encoders/joint_states': 'sensor_msgs/msg/JointState',
    'observer/joint_states': 'sensor_msgs/msg/JointState',
    'estimator/joint_states': 'sensor_msgs/msg/JointState',
    'estimator/modal_torques': 'std_msgs/msg/Float64MultiArray',
    'controller/reference': 'std_msgs/msg/Float64MultiArray',
    'controller/state': 'sensor_msgs/msg/JointState',
    '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
}
_STAMPED = {'sensor_msgs/msg/JointState', 'diagnostic_msgs/msg/DiagnosticArray'}

RECORDER_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec(name='output', default='', description='bag folder to create (required)'),
    ParamSpec(name='storage', default='mcap', choices=('mcap', 'sqlite3'),
              description='rosbag2 storage plugin'),
    ParamSpec(name='compression', default='none', choices=('none', 'zstd'),
              description='zstd compression (mcap: chunks; sqlite3: per message)'),
    ParamSpec(name='topics', default='', description='comma-separated topics; empty = every '
              'contract topic'),
    ParamSpec(name='topic_regex', default='', description='also record topics matching this'),
    ParamSpec(name='split_size_mb', default=0.0, unit='MiB', low=0.0, high=1.0e6,
              description='start a new bag after this much data (0 = never)'),
    ParamSpec(name='split_duration_s', default=0.0, unit='s', low=0.0, high=1.0e7,
              description='start a new bag after this long (0 = never)'),
    ParamSpec(name='flush_period_s', default=0.1, unit='s', low=0.001, high=60.0,
              description='data older than this is on disk (what a SIGKILL can lose)'),
    ParamSpec(name='rate_hz', default=1000.0, unit='Hz', low=1.0, high=20000.0,
              description='expected sample rate: a stamp step over 1.5 periods is a gap'),
    ParamSpec(name='queue_depth', default=1000, low=1, high=1000000,
              description='subscription history depth (reliable)'),
)


def message_class(msgtype: str) -> type:
    """The rclpy message class of ``pkg/msg/Type``."""
    package, _, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{package}.msg'), name)


def header_stamp_ns(raw: bytes) -> int:
    """``header.stamp`` of a CDR message whose first field is a std_msgs/Header."""
    sec, nanosec = struct.unpack_from('<iI', raw, 4)
    return sec * 1_000_000_000 + nanosec


class BagRecorderNode(Node):
    """Records topics to a bag; see the module text."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('bag_recorder', **kwargs)
        self.values = declare(self, RECORDER_PARAMS)
        if not self.values['output']:
            raise RecordingError("parameter 'output' is required: the bag folder to create")
        self.done = False
        self._part = 0
        self._writer = self._open_writer()
        self._counts: dict[str, int] = {}
        self._gaps: dict[str, int] = {}
        self._last_stamp: dict[str, int] = {}
        self._types: dict[str, str] = {}
        self._gap_ns = 1.5e9 / self.values['rate_hz']
        self._qos = QoSProfile(depth=self.values['queue_depth'],
                               reliability=ReliabilityPolicy.RELIABLE)
        self._error = ''
        wanted = [t.strip() for t in self.values['topics'].split(',') if t.strip()]
        for topic in wanted or list(CONTRACT_TOPICS):
            msgtype = CONTRACT_TOPICS.get(topic) or CONTRACT_TOPICS.get(topic.lstrip('/'))
            if msgtype is None:
                raise RecordingError(f"parameter 'topics': type of '{topic}' unknown; "
                                     'use topic_regex for other topics')
            self._subscribe(topic, msgtype)
        self._regex = re.compile(self.values['topic_regex']) if self.values['topic_regex'] \
            else None
        if self._regex is not None:
            self.create_timer(0.5, self._discover)
        self._diagnostics = Diagnostics(self)
        self.create_timer(1.0, self._publish_diagnostics)
        self.get_logger().info(f"recording {sorted(self._types)} to {self._writer.path}")

    def _bag_path(self) -> str:
        output = self.values['output']
        split = self.values['split_size_mb'] > 0 or self.values['split_duration_s'] > 0
        return f'{output}_{self._part:03d}' if split else output

    def _open_writer(self) -> SafeBagWriter:
        writer = SafeBagWriter(self._bag_path(), storage=self.values['storage'],
                               compression=self.values['compression'],
                               flush_period_s=self.values['flush_period_s'])
        self._opened_ns = self.get_clock().now().nanoseconds
        for topic, msgtype in getattr(self, '_types', {}).items():
            writer.add_topic(topic, msgtype)
        return writer

    def _subscribe(self, topic: str, msgtype: str) -> None:
        resolved = self.resolve_topic_name(topic)
        if resolved in self._types:
            return
        self._types[resolved] = msgtype
        self._counts[resolved] = 0
        self._gaps[resolved] = 0
        self._writer.add_topic(resolved, msgtype)
        self.create_subscription(message_class(msgtype), topic,
                                 lambda raw, t=resolved: self._on_message(t, raw), self._qos,
                                 raw=True)

    def _discover(self) -> None:
        for name, types in self.get_topic_names_and_types():
            if self._regex.search(name) and name not in self._types and types:
                self._subscribe(name, types[0])

    def _on_message(self, topic: str, raw: bytes) -> None:
        if self.done:
            return
        now = self.get_clock().now().nanoseconds
        self._counts[topic] += 1
        if self._types[topic] in _STAMPED and len(raw) >= 12 and topic != '/diagnostics':
            stamp = header_stamp_ns(raw)
            last = self._last_stamp.get(topic)
            if last is not None and stamp - last > self._gap_ns:
                self._gaps[topic] += 1
            self._last_stamp[topic] = stamp
        try:
            self._writer.write(topic, raw, now)
            self._maybe_split(now)
        except (OSError, RecordingError) as exc:
            self._error = f'writing {self._writer.path} failed: {exc}'
            self.get_logger().error(self._error, throttle_duration_sec=1.0)

    def _maybe_split(self, now_ns: int) -> None:
        size = self.values['split_size_mb'] * 2**20
        duration = self.values['split_duration_s'] * 1e9
        if (size and self._writer.bytes_written >= size) or (
                duration and now_ns - self._opened_ns >= duration):
            self._finish(self._writer)
            self._part += 1
            self._writer = self._open_writer()

    def _finish(self, writer: SafeBagWriter) -> None:
        writer.set_custom_data('wave_control.messages', json.dumps(writer.counts))
        writer.set_custom_data('wave_control.gaps', json.dumps(self._gaps))
        writer.close()

    def close(self) -> None:
        """Close the bag; signals during the close are ignored."""
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)
        self.done = True
        if not self._writer.closed:
            try:
                self._finish(self._writer)
            except (OSError, RecordingError) as exc:
                self.get_logger().error(
                    f'closing {self._writer.path} failed: {exc}; what was flushed before can '
                    f'be read back with `wave-control recover {self._writer.path}`')
                return
            self.get_logger().info(f'closed {self._writer.path}: {self._counts}')

    def _publish_diagnostics(self) -> None:
        values: dict[str, object] = {f'messages {k}': v for k, v in self._counts.items()}
        values.update({f'gaps {k}': v for k, v in self._gaps.items()})
        values['bag'] = str(self._writer.path)
        level, text = (ERROR, self._error) if self._error else (OK, 'recording')
        self._diagnostics.publish(level, text, values)


def main(args: list[str] | None = None) -> int:
    """Entry point of ``ros2 run wave_control bag_recorder``."""
    rclpy.init(args=args)
    node: BagRecorderNode | None = None
    stop = {'requested': False}

    def request_stop(_signum: int, _frame: object) -> None:
        stop['requested'] = True

    signal.signal(signal.SIGINT, request_stop)
    signal.signal(signal.SIGTERM, request_stop)
    if hasattr(signal, 'SIGXFSZ'):  # a file-size limit: a write error, not a dead recorder
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    code = 0
    try:
        node = BagRecorderNode()
        executor = make_executor()
        executor.add_node(node)
        while rclpy.ok() and not stop['requested']:
            executor.spin_once(timeout_sec=0.05)
    except WaveControlError as exc:
        print(f'[FATAL] {exc}', file=sys.stderr, flush=True)
        code = 2
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == '__main__':
    raise SystemExit(main())
