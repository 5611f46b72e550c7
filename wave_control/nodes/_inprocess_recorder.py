# Copyright 2026 wave_control maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Recording inside ``composed`` (``composed --record``): the same bag, no second process.

A node named ``bag_recorder`` with the recorder's parameters (``NODE_SPECS['bag_recorder']``) that
subscribes nothing the process already has: every contract topic that a node of this process
publishes is *tapped* on the :class:`~wave_control.nodes._local_bus.LocalBus` — the tap
serialises the message (CDR, as DDS would carry it) and appends it to a queue, which is all
the control loop does for the recording; a writer thread drains the queue into the bag
(:class:`~wave_control.io.recording.SafeBagWriter`, flushed every ``flush_period_s``). The
loop never waits for the disk or for the writer. Topics no node of this process publishes
(``controller/reference``, from the experiment) come in over DDS as raw messages into the same
queue. Counts and stamp gaps go into the bag's metadata as ``bag_recorder`` writes them.

Receive times are the wall time of the publish. While the writer thread runs, the process's
GIL switch interval is shortened (:data:`SWITCH_INTERVAL_S`) so that the loop thread, woken
for its tick, gets the interpreter within that time even while the writer is busy; when the
process goes on SCHED_FIFO the writer thread takes the lowest real-time priority.
"""

from __future__ import annotations

from collections import deque
import json
import os
import struct
import sys
import threading
import time
from typing import Any

from rclpy.serialization import serialize_message

from wave_control.io.recording import RecordingError, SafeBagWriter
from wave_control.io.topics import DIAGNOSTICS
from wave_control.nodes import _qos as qos
from wave_control.nodes._diagnostics import Diagnostics, ERROR, OK
from wave_control.nodes._local_bus import BusNode, LocalBus
from wave_control.nodes._params import declare
from wave_control.nodes.bag_recorder import (
    _STAMPED,
    CONTRACT_TOPICS,
    header_stamp_ns,
    message_class,
)
from wave_control.nodes.specs import NODE_SPECS

JOINT_STATE = 'sensor_msgs/msg/JointState'
SWITCH_INTERVAL_S = 1e-4
"""GIL switch interval while recording in-process (Python's default is 5 ms)."""

WRITER_PERIOD_S = 0.02
WRITER_PRIORITY = 1
"""SCHED_FIFO priority of the writer thread when the process runs on SCHED_FIFO."""
"""The writer thread wakes this often to drain the queue."""


def joint_state_cdr_size(raw: bytes) -> int:
    """
    Return the exact CDR size of a serialised sensor_msgs/JointState.

    ``rclpy.serialization.serialize_message`` aligns an empty float64 sequence at the end of
    the message to 8 bytes; the DDS wire and rosbags do not, and rosbags refuses the longer
    message. The writer thread cuts the padding off.
    """
    pos = 8  # after the stamp (offsets from the end of the 4-byte encapsulation header)

    def u32(at: int) -> tuple[int, int]:
        at = (at + 3) & ~3
        return struct.unpack_from('<I', raw, 4 + at)[0], at + 4

    length, pos = u32(pos)  # frame_id
    pos += length
    count, pos = u32(pos)  # name
    for _ in range(count):
        length, pos = u32(pos)
        pos += length
    for _ in range(3):  # position, velocity, effort
        count, pos = u32(pos)
        if count:
            pos = ((pos + 7) & ~7) + 8 * count
    return 4 + pos


def _background() -> None:
    """
    Put the writer on the lowest real-time priority under ``realtime_priority``.

    Every thread of the process is then on SCHED_FIFO, this one too: below the control path,
    which preempts it, but above every normal process, so that it runs and gives the GIL back
    at once when the loop wants it (on the normal scheduler it could hold the GIL while
    preempted).
    """
    try:
        if os.sched_getscheduler(0) == os.SCHED_FIFO and \
                os.sched_getparam(0).sched_priority != WRITER_PRIORITY:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(WRITER_PRIORITY))
    except (AttributeError, OSError):  # not Linux, or not allowed: leave it
        pass


class InProcessRecorderNode(BusNode):
    """Records the contract topics of this process to a bag from a writer thread."""

    def __init__(self, *, bus: LocalBus, **kwargs: Any) -> None:
        super().__init__('bag_recorder', bus=bus, **kwargs)
        self.values = declare(self, NODE_SPECS['bag_recorder'])
        if not self.values['output']:
            raise RecordingError("parameter 'output' is required: the bag folder to create")
        if self.values['split_size_mb'] or self.values['split_duration_s'] or \
                self.values['topic_regex']:
            raise RecordingError('the in-process recorder does not split bags or follow '
                                 'topic_regex: use the bag_recorder node')
        self.done = False
        self._writer = SafeBagWriter(self.values['output'], storage=self.values['storage'],
                                     compression=self.values['compression'],
                                     flush_period_s=self.values['flush_period_s'])
        self._queue: deque[tuple[str, bytes, int]] = deque()
        self._types: dict[str, str] = {}
        self._gaps: dict[str, int] = {}
        self._last_stamp: dict[str, int] = {}
        self._gap_ns = 1.5e9 / self.values['rate_hz']
        self._error = ''
        wanted = [t.strip() for t in self.values['topics'].split(',') if t.strip()]
        local = bus.published_topics()
        for topic in wanted or list(CONTRACT_TOPICS):
            msgtype = CONTRACT_TOPICS.get(topic) or CONTRACT_TOPICS.get(topic.lstrip('/'))
            if msgtype is None:
                raise RecordingError(f"parameter 'topics': type of '{topic}' unknown")
            resolved = self.resolve_topic_name(topic)
            self._types[resolved] = msgtype
            self._gaps[resolved] = 0
            self._writer.add_topic(resolved, msgtype)
            if resolved in local or resolved == DIAGNOSTICS:
                bus.add_tap(resolved, lambda msg, t=resolved: self._queue.append(
                    (t, serialize_message(msg), time.time_ns())))
            else:  # published elsewhere (the experiment's reference): over DDS, raw
                qos.subscription(
                    self, message_class(msgtype), topic,
                    lambda raw, t=resolved: self._queue.append((t, raw, time.time_ns())),
                    self.values['queue_depth'], raw=True)
        self._diagnostics = Diagnostics(self)
        self.create_timer(1.0, self._publish_diagnostics)
        self._stop = threading.Event()
        self._switch_interval = sys.getswitchinterval()
        sys.setswitchinterval(SWITCH_INTERVAL_S)
        self._thread = threading.Thread(target=self._run, name='bag_writer', daemon=True)
        self._thread.start()
        self.get_logger().info(f'recording {sorted(self._types)} to {self._writer.path} '
                               '(in-process, writer thread)')

    def _run(self) -> None:
        while not self._stop.wait(WRITER_PERIOD_S):
            _background()
            self._drain()

    def _drain(self) -> None:
        queue, writer = self._queue, self._writer
        try:
            while queue:
                topic, raw, now = queue.popleft()
                if self._types[topic] == JOINT_STATE:
                    raw = raw[:joint_state_cdr_size(raw)]
                if self._types[topic] in _STAMPED and topic != DIAGNOSTICS:
                    stamp = header_stamp_ns(raw)
                    last = self._last_stamp.get(topic)
                    if last is not None and stamp - last > self._gap_ns:
                        self._gaps[topic] += 1
                    self._last_stamp[topic] = stamp
                writer.write(topic, raw, now)
            writer.flush_if_due()
        except (OSError, RecordingError) as exc:
            if not self._error:
                self._error = f'writing {writer.path} failed: {exc}'

    def close(self) -> None:
        """Stop the writer thread, write what is queued, close the bag."""
        if self.done:
            return
        self.done = True
        self._stop.set()
        self._thread.join(timeout=30.0)
        self._drain()
        sys.setswitchinterval(self._switch_interval)
        try:
            self._writer.set_custom_data('wave_control.messages',
                                         json.dumps(self._writer.counts))
            self._writer.set_custom_data('wave_control.gaps', json.dumps(self._gaps))
            self._writer.set_custom_data('wave_control.writer', 'composed --record')
            self._writer.close()
        except (OSError, RecordingError) as exc:
            self.get_logger().error(f'closing {self._writer.path} failed: {exc}')
            return
        self.get_logger().info(f'closed {self._writer.path}: {self._writer.counts}')

    def _publish_diagnostics(self) -> None:
        values: dict[str, object] = {f'messages {k}': v for k, v in self._writer.counts.items()}
        values.update({f'gaps {k}': v for k, v in self._gaps.items()})
        values['bag'] = str(self._writer.path)
        values['queued'] = len(self._queue)
        if self._error:
            self.get_logger().error(self._error, throttle_duration_sec=1.0)
        level, text = (ERROR, self._error) if self._error else (OK, 'recording (in-process)')
        self._diagnostics.publish(level, text, values)
