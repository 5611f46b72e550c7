# Copyright 2026 wave_control maintainers
# SPDX-License-Identifier: Apache-2.0
"""
``wave-control live``: the graph's topics (or a bag) over the Foxglove WebSocket protocol.

Live: a separate process with its own node subscribes to a contract topic only while a
Foxglove client is subscribed to its channel (the server's ``on_subscribe`` /
``on_unsubscribe``), **best-effort** (a reliable publisher never waits for it, so the control
path is not throttled), as raw CDR. With a rate (``rate_hz`` > 0, default 100) a subscription
keeps only the newest sample (KEEP_LAST 1; ``/diagnostics`` a queue of ``QUEUE_DEPTH``) and is
read (``take``) at twice the rate, so Python sees a few hundred messages a second a topic
instead of every 1 kHz sample; what is read is decimated by the message's own stamp and
logged, still CDR with the ``ros2msg`` schema, to a ``foxglove-sdk`` WebSocket server
(``foxglove.sdk.v1``), which Foxglove opens as ``ws://HOST:PORT``. ``rate_hz`` 0: every
message, through an executor callback.

Replay (``--bag BAG``): the bag's messages on the same channels at ``speed`` × their recorded
pace (``--paused`` waits for Play in Foxglove's player, which can also change the speed and
seek). The replay starts when the first client subscribes (``--no-wait``: at once); at the
end the server stays up (Foxglove can seek back) until SIGINT.

Log times are the messages' stamps (the samples' clock; an unstamped message gets the latest
stamp seen), so Foxglove's plots line up with the bag's ``header.stamp``.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
import struct
import threading
import time
from typing import Any

from wave_control.io.bag import TYPESTORE
from wave_control.io.topics import (
    CONTROLLER_STATE,
    DIAGNOSTICS,
    EFFORT_COMMAND,
    ENCODER_STATES,
    ESTIMATOR_STATES,
    MODAL_TORQUES,
    MOTOR_STATES,
    OBSERVER_STATES,
    REFERENCE,
)

QUEUE_DEPTH = 5
BACKLOG = 20_000  # messages queued per client before the oldest are dropped (a slow client)
TOPICS: dict[str, str] = {
    MOTOR_STATES: 'sensor_msgs/msg/JointState',
    EFFORT_COMMAND: 'std_msgs/msg/Float64MultiArray',
    ENCODER_STATES: 'sensor_msgs/msg/JointState',
    OBSERVER_STATES: 'sensor_msgs/msg/JointState',
    ESTIMATOR_STATES: 'sensor_msgs/msg/JointState',
    MODAL_TORQUES: 'std_msgs/msg/Float64MultiArray',
    REFERENCE: 'std_msgs/msg/Float64MultiArray',
    CONTROLLER_STATE: 'sensor_msgs/msg/JointState',
    DIAGNOSTICS: 'diagnostic_msgs/msg/DiagnosticArray',
}
STAMPED = {'sensor_msgs/msg/JointState', 'diagnostic_msgs/msg/DiagnosticArray'}


@dataclass(frozen=True, kw_only=True)
class LiveOptions:
    """What ``live`` is told: where to serve, how much, and for a bag how fast."""

    host: str = '127.0.0.1'
    port: int = 8765
    rate_hz: float = 100.0
    namespace: str = '/'
    bag: str | None = None
    speed: float = 1.0
    paused: bool = False
    wait_for_client: bool = True
    duration_s: float | None = None
    topics: tuple[str, ...] = ()  # live: only these (names of TOPICS); empty = all


def header_stamp_ns(cdr: bytes) -> int:
    """``header.stamp`` [ns] of a CDR message whose first field is a std_msgs/Header."""
    sec, nanosec = struct.unpack_from('<iI' if cdr[1] == 1 else '>iI', cdr, 4)
    return sec * 1_000_000_000 + nanosec


class Decimator:
    """
    At most ``rate_hz`` messages a second per topic, by the messages' own time [ns].

    A message is kept when a period has passed since the last one kept on its topic, or when
    its time goes backwards (a restarted clock: a new lockstep run, a seek).
    """

    def __init__(self, rate_hz: float) -> None:
        self.period_ns = round(1e9 / rate_hz) if rate_hz > 0 else 0
        self._last: dict[str, int] = {}

    def keep(self, topic: str, time_ns: int) -> bool:
        """Whether to forward the message of ``topic`` at ``time_ns``."""
        last = self._last.get(topic)
        if last is not None and last <= time_ns < last + self.period_ns:
            return False
        self._last[topic] = time_ns
        return True

    def reset(self) -> None:
        """Forget the last kept times (after a seek)."""
        self._last.clear()


class Server:
    """A foxglove-sdk WebSocket server with one CDR channel per topic."""

    def __init__(self, options: LiveOptions, *, playback: tuple[int, int] | None = None,
                 listener: Any = None) -> None:
        import foxglove
        from foxglove.websocket import Capability

        self._foxglove = foxglove
        self.channels: dict[str, Any] = {}
        capabilities = [Capability.Time]
        self.server = foxglove.start_server(
            name='wave_control', host=options.host, port=options.port,
            capabilities=capabilities, server_listener=listener,
            supported_encodings=['cdr'], playback_time_range=playback,
            message_backlog_size=BACKLOG)
        self.clock_ns = 0

    @property
    def port(self) -> int:
        """Return the port the server listens on."""
        return self.server.port

    def channel(self, topic: str, msgtype: str) -> Any:
        """Return the channel of ``topic`` (created on first use)."""
        channel = self.channels.get(topic)
        if channel is None:
            text = TYPESTORE.generate_msgdef(msgtype, ros_version=2)[0]
            schema = self._foxglove.Schema(name=msgtype, encoding='ros2msg',
                                           data=text.encode('utf-8'))
            channel = self._foxglove.Channel(topic, schema=schema, message_encoding='cdr')
            self.channels[topic] = channel
        return channel

    def log(self, topic: str, msgtype: str, cdr: bytes, time_ns: int) -> None:
        """Send one CDR message, logged at ``time_ns``."""
        self.channel(topic, msgtype).log(cdr, log_time=max(0, time_ns))

    def stop(self) -> None:
        """Stop serving."""
        self.server.stop()


def _absolute(topic: str, namespace: str) -> str:
    from wave_control.io.topics import absolute

    return absolute(topic, namespace)


class Demand:
    """
    Which topics some Foxglove client is subscribed to (a ``foxglove.websocket.ServerListener``).

    The server calls it from its own thread; ``serve_graph`` reads :meth:`topics` in its loop
    and subscribes to the graph only for those.
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._clients: dict[str, set[int]] = {}

    def on_subscribe(self, client: Any, channel: Any) -> None:
        with self._lock:
            self._clients.setdefault(channel.topic, set()).add(client.id)

    def on_unsubscribe(self, client: Any, channel: Any) -> None:
        with self._lock:
            clients = self._clients.get(channel.topic)
            if clients is not None:
                clients.discard(client.id)
                if not clients:
                    del self._clients[channel.topic]

    def topics(self) -> set[str]:
        """Return the topics at least one client is subscribed to."""
        with self._lock:
            return set(self._clients)


class _Feed:
    """One graph topic that a client watches: its subscription and how to forward it."""

    def __init__(self, node: Any, topic: str, msgtype: str, server: Server,
                 decimator: Decimator, counts: dict[str, int], polled: bool) -> None:
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

        self.topic, self.msgtype, self.server = topic, msgtype, server
        self.decimator, self.counts = decimator, counts
        self.stamped = msgtype in STAMPED
        # polled: KEEP_LAST 1, the newest sample taken at the poll rate (DDS overwrites the
        # rest without Python seeing them); /diagnostics (a few a second, from several nodes)
        # keeps a queue and is drained
        depth = QUEUE_DEPTH if topic.endswith(DIAGNOSTICS) or not polled else 1
        qos = QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.BEST_EFFORT)
        self.depth = depth
        self.subscription = node.create_subscription(_message_class(msgtype), topic,
                                                     self.forward, qos, raw=True)

    def forward(self, cdr: bytes) -> None:
        """Log one CDR message if the decimation keeps it."""
        server = self.server
        if self.stamped:
            stamp = header_stamp_ns(cdr)
            if not self.topic.endswith(DIAGNOSTICS):
                server.clock_ns = max(server.clock_ns, stamp)
            kept = self.decimator.keep(self.topic, stamp)
        else:
            stamp = server.clock_ns
            kept = self.decimator.keep(self.topic, time.monotonic_ns())
        if kept:
            server.log(self.topic, self.msgtype, cdr, stamp)
            self.counts[self.topic] = self.counts.get(self.topic, 0) + 1

    def poll(self) -> None:
        """Take what DDS holds for this topic (the newest sample, or the queue) and forward it."""
        handle = self.subscription.handle
        for _ in range(self.depth):
            with handle:
                taken = handle.take_message(self.subscription.msg_type, True)
            if taken is None:
                return
            self.forward(taken[0])


def serve_graph(options: LiveOptions, *, ready: Any = None) -> int:
    """
    Serve the graph's topics until SIGINT (or ``duration_s``).

    A topic is subscribed to only while a client is subscribed to its channel. With a rate
    (``rate_hz`` > 0), each subscription keeps only its newest sample and is read at twice
    the rate (then decimated by the stamps), so Python handles a few hundred messages a second
    a topic whatever the graph's rate; ``rate_hz`` 0 takes every message (a callback each).
    """
    import rclpy

    demand = Demand()
    server = Server(options, listener=demand)
    decimator = Decimator(options.rate_hz)
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('live', context=context, start_parameter_services=False)
    polled = options.rate_hz > 0
    executor = None
    if not polled:
        from wave_control.nodes._runner import make_executor

        executor = make_executor(context)
        executor.add_node(node)
    counts: dict[str, int] = {}
    chosen = {name: TOPICS[name] for name in options.topics} if options.topics else TOPICS
    types: dict[str, str] = {}
    for name, msgtype in chosen.items():
        topic = _absolute(name, options.namespace)
        server.channel(topic, msgtype)  # advertised before any message arrives
        types[topic] = msgtype
    feeds: dict[str, _Feed] = {}
    print(f'live: serving {len(chosen)} topics on ws://{options.host}:{server.port} '
          f'(foxglove.sdk.v1), at most {options.rate_hz:g} Hz a topic', flush=True)
    if ready is not None:
        ready(server)
    tick_s = 0.5 / options.rate_hz if polled else 0.05
    deadline = (time.monotonic() + options.duration_s) if options.duration_s else None
    next_tick = time.monotonic()
    try:
        while rclpy.ok(context=context) and (deadline is None or time.monotonic() < deadline):
            wanted = demand.topics() & set(types)
            for topic in set(feeds) - wanted:
                node.destroy_subscription(feeds.pop(topic).subscription)
            for topic in wanted - set(feeds):
                feeds[topic] = _Feed(node, topic, types[topic], server, decimator, counts,
                                     polled)
            if executor is not None:
                executor.spin_once(timeout_sec=tick_s)
                continue
            for feed in list(feeds.values()):
                feed.poll()
            next_tick = max(next_tick + tick_s, time.monotonic())
            time.sleep(max(0.0, next_tick - time.monotonic()))
    except KeyboardInterrupt:
        pass
    finally:
        server.stop()
        if executor is not None:
            executor.shutdown()
        node.destroy_node()
        if context.ok():
            rclpy.shutdown(context=context)
    print('live: forwarded ' + ', '.join(f'{t} {n}' for t, n in sorted(counts.items())),
          flush=True)
    return 0


def _message_class(msgtype: str) -> Any:
    """Return the rclpy class of ``pkg/msg/Name``."""
    import importlib

    package, kind, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{package}.{kind}'), name)


class _Playback:
    """Play/pause/speed/seek requests of Foxglove's player, read by the replay loop."""

    def __init__(self, options: LiveOptions) -> None:
        self.lock = threading.Lock()
        self.playing = not options.paused
        self.speed = options.speed
        self.seek_ns: int | None = None
        self.subscribed = threading.Event()
        self.now_ns = 0
        if not options.wait_for_client:
            self.subscribed.set()

    # foxglove.websocket.ServerListener
    def on_subscribe(self, client: Any, channel: Any) -> None:
        self.subscribed.set()

    def on_unsubscribe(self, client: Any, channel: Any) -> None:
        return None

    def on_playback_control_request(self, request: Any) -> Any:
        from foxglove.websocket import PlaybackCommand, PlaybackState, PlaybackStatus

        with self.lock:
            self.playing = request.playback_command == PlaybackCommand.Play
            self.speed = max(request.playback_speed, 1e-3)
            self.seek_ns = request.seek_time
            status = PlaybackStatus.Playing if self.playing else PlaybackStatus.Paused
        return PlaybackState(status=status, current_time=self.now_ns, playback_speed=self.speed,
                             did_seek=request.seek_time is not None,
                             request_id=request.request_id)


def _bag_messages(bag: Path, start_ns: int | None = None,
                  ) -> Iterator[tuple[str, str, int, bytes]]:
    from rosbags.rosbag2 import Reader

    with Reader(bag) as reader:
        connections = [c for c in reader.connections if c.msgtype in set(TOPICS.values())]
        for connection, log_time, raw in reader.messages(connections=connections,
                                                         start=start_ns):
            yield connection.topic, connection.msgtype, log_time, bytes(raw)


def _bag_span(bag: Path) -> tuple[int, int, dict[str, str]]:
    """(first, last log time [ns], {topic: type}) of the bag's topics that are served."""
    from rosbags.rosbag2 import Reader

    with Reader(bag) as reader:
        served = {c.topic: c.msgtype for c in reader.connections
                  if c.msgtype in set(TOPICS.values())}
        return reader.start_time, reader.end_time, served


def replay_bag(options: LiveOptions, *, ready: Any = None) -> int:
    """Serve a bag's messages at ``speed`` × the recorded pace; returns when it ends."""
    bag = Path(options.bag or '')
    first, last, served = _bag_span(bag)
    playback = _Playback(options)
    server = Server(options, playback=(first, last), listener=playback)
    for topic, msgtype in served.items():
        server.channel(topic, msgtype)
    decimator = Decimator(options.rate_hz)
    print(f'live: replaying {bag} ({(last - first) * 1e-9:.1f} s) at {options.speed:g}x on '
          f'ws://{options.host}:{server.port} (foxglove.sdk.v1)', flush=True)
    if ready is not None:
        ready(server)
    sent = 0
    start: int | None = None
    try:
        while not playback.subscribed.wait(0.1):
            pass
        while True:
            count, start = _play(_bag_messages(bag, start), start or first, server, decimator,
                                 playback)
            sent += count
            if start is None:
                print(f'live: replay done, {sent} messages sent; serving until Ctrl-C',
                      flush=True)
                start = _wait_at_end(server, playback, last)
            decimator.reset()
    except KeyboardInterrupt:
        pass
    finally:
        server.stop()
    return 0


def _wait_at_end(server: Server, playback: _Playback, last_ns: int) -> int:
    """After the last message: report Ended, and wait for a seek (returned, ns)."""
    from foxglove.websocket import PlaybackState, PlaybackStatus

    server.server.broadcast_playback_state(PlaybackState(
        status=PlaybackStatus.Ended, current_time=last_ns, playback_speed=playback.speed,
        did_seek=False, request_id=None))
    while True:
        with playback.lock:
            seek, playback.seek_ns = playback.seek_ns, None
        if seek is not None:
            return seek
        time.sleep(0.05)


def _play(messages: Iterable[tuple[str, str, int, bytes]], origin_bag: int, server: Server,
          decimator: Decimator, playback: _Playback) -> tuple[int, int | None]:
    """Send ``messages`` on their recorded pace; returns (sent, the time to seek to or None)."""
    sent = 0
    origin_wall = time.monotonic_ns()
    for topic, msgtype, log_time, cdr in messages:
        while True:
            with playback.lock:
                playing, speed, seek = playback.playing, playback.speed, playback.seek_ns
                playback.seek_ns = None
            if seek is not None:
                return sent, seek
            if not playing:
                time.sleep(0.02)
                origin_bag, origin_wall = log_time, time.monotonic_ns()
                continue
            wait = (origin_wall + (log_time - origin_bag) / speed - time.monotonic_ns()) * 1e-9
            if wait <= 0:
                break
            time.sleep(min(wait, 0.05))
        playback.now_ns = log_time
        stamp = header_stamp_ns(cdr) if msgtype in STAMPED else log_time
        if decimator.keep(topic, stamp):
            server.log(topic, msgtype, cdr, stamp)
            sent += 1
        server.server.broadcast_time(log_time)
    return sent, None


def live(options: LiveOptions) -> int:
    """Serve the graph, or replay a bag (``options.bag``)."""
    return replay_bag(options) if options.bag else serve_graph(options)


def watch(port: int, stop: threading.Event, counts: dict[str, int],
          host: str = '127.0.0.1', topics: tuple[str, ...] = ()) -> None:
    """
    Run a Foxglove-like client (``foxglove.sdk.v1``) until ``stop`` is set.

    It subscribes to every channel (``topics``: to those, absolute names) and counts the
    messages per topic (``bench --with-live`` runs it in a thread).
    """
    import json

    from websockets.exceptions import ConnectionClosed
    from websockets.sync.client import connect

    channels: dict[int, str] = {}
    with connect(f'ws://{host}:{port}', subprotocols=['foxglove.sdk.v1'],
                 open_timeout=30) as socket:
        while not stop.is_set():
            try:
                frame = socket.recv(timeout=0.2)
            except TimeoutError:
                continue
            except ConnectionClosed:
                return
            if isinstance(frame, str):
                message = json.loads(frame)
                if message['op'] == 'advertise':
                    new = {c['id']: c['topic'] for c in message['channels']
                           if not topics or c['topic'] in topics}
                    socket.send(json.dumps({'op': 'subscribe', 'subscriptions': [
                        {'id': i, 'channelId': i} for i in new]}))
                    channels.update(new)
            elif frame[0] == 0x01:
                topic = channels.get(struct.unpack_from('<I', frame, 1)[0], '?')
                counts[topic] = counts.get(topic, 0) + 1
