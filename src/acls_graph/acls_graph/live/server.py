"""The live view's server: the graph's messages on Foxglove's WebSocket protocol, through the foxglove-sdk.

`LiveServer` advertises one channel per served topic (`channels.raw_channel`) and one per
series (`series.SERIES`), in a foxglove Context of its own (so that several servers in one
process, one a landing, never see each other's channels). Whoever reads the graph hands it
CDR bytes per topic (`forward`) and calls `refresh` now and then; `wanted()` says which
topics a viewer needs at the moment, so that the graph is read only for those.

What the SDK does, measured with foxglove-sdk 0.30.3 on this machine:

- `Channel.log` never waits for a viewer: the server has its own threads and a bounded queue per
  viewer (`backlog` messages; the oldest data message is dropped when it is full). With a viewer
  that subscribed to everything and never read, 200 000 logs took 1.7 us each on average, the
  slowest 1.5 ms, and the process's memory stayed at 29 MiB.
- Without a subscribed viewer a log costs about 0.4 us.
- `WebSocketServer.stop()` waits for every viewer's connection to close, which a stalled viewer
  never does: `close` therefore stops the server on a daemon thread and waits for it only a
  bounded time (the process can exit; the stalled connection dies with it).
- The SDK server accepts only the `foxglove.sdk.v1` subprotocol (the Foxglove app's), with no option
  for others: it therefore listens on a loopback port of its own behind `bridge.SubprotocolBridge`,
  which takes the public address and lets viewers offering `foxglove.websocket.v1` (Foxglove's
  ws-protocol client library, Lichtblick) in too.

The one-shot topics (scenario, parameters, result) are latched in ROS but not in the
protocol: the server keeps the ones it has seen and sends them again when a viewer subscribes
to their channel (to every subscriber of it: a repeated scenario is harmless). With the `time`
capability the server tells viewers the newest sim time it forwarded, so that their timeline is
sim time.
"""
from __future__ import annotations

import collections
import threading
from collections.abc import Iterable, Sequence

import foxglove
from foxglove.websocket import Capability, ServerListener

from acls_graph.topics import Topic

from .bridge import SDK_SUBPROTOCOL, SubprotocolBridge
from .channels import LiveChannel, always_read, channel_names, log_time, raw_channel, served_topics
from .series import Series, SeriesDecoder, series_of

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8765
DEFAULT_BACKLOG = 16384       # messages queued per viewer (about 1 s of every topic at a 30x lock-step flight)
STOP_WAIT = 1.0               # s, longest wait for the server to stop (a stalled viewer never lets it)
SUBPROTOCOL = SDK_SUBPROTOCOL  # the SDK's own; SUBPROTOCOLS are those viewers may offer


class _Listener(ServerListener):
    """Notes new subscriptions (called on the server's thread; a deque append is thread-safe)."""

    def __init__(self):
        self.subscribed: collections.deque[str] = collections.deque()

    def on_subscribe(self, client, channel) -> None:
        self.subscribed.append(channel.topic)


def _sdk_channel(channel: LiveChannel, context: foxglove.Context) -> foxglove.Channel:
    schema = foxglove.Schema(name=channel.schema_name, encoding=channel.schema_encoding, data=channel.schema)
    return foxglove.Channel(channel.name, schema=schema, message_encoding=channel.message_encoding,
                            context=context)


class LiveServer:
    """The served topics and their series on one WebSocket server (see the module docstring)."""

    def __init__(self, topics: Iterable[Topic] | None = None, *, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT,
                 backlog: int = DEFAULT_BACKLOG, series: Iterable[Series] | None = None, name: str = "acls"):
        self.topics: dict[str, Topic] = {t.name: t for t in (served_topics() if topics is None else topics)}
        chosen = series_of(self.topics.values()) if series is None else series_of(self.topics.values(), series)
        self.series: dict[str, list[Series]] = {}
        for s in chosen:
            self.series.setdefault(s.source.name, []).append(s)
        self.channels: list[LiveChannel] = [raw_channel(t) for t in self.topics.values()] + [s.channel()
                                                                                           for s in chosen]
        channel_names(self.channels)
        self._decoder = SeriesDecoder(s.source.type_name for s in chosen)
        self._context = foxglove.Context()
        self._sdk = {c.name: _sdk_channel(c, self._context) for c in self.channels}
        self._latched: dict[str, dict[bytes, int]] = {t: {} for t, topic in self.topics.items() if always_read(topic)}
        self._listener = _Listener()
        self._time_ns = -1          # newest sim time forwarded
        self._told_ns = -1          # newest sim time told to viewers
        self._server = foxglove.start_server(
            name=name, host="127.0.0.1", port=0, capabilities=[Capability.Time], server_listener=self._listener,
            context=self._context, message_backlog_size=backlog)
        try:
            self._bridge = SubprotocolBridge(("127.0.0.1", self._server.port), host=host, port=port)
        except OSError as error:       # e.g. the port is taken: the same kind of error as the SDK's own
            self._server.stop()
            raise RuntimeError(f"cannot listen on {host}:{port}: {error}") from error
        self.host = host
        self.port = self._bridge.port
        self.closed = False

    @property
    def url(self) -> str:
        return f"ws://{self.host}:{self.port}"

    def watched(self, name: str) -> bool:
        """Whether a viewer is subscribed to the channel."""
        return self._sdk[name].has_sinks()

    def watched_any(self) -> bool:
        """Whether a viewer is subscribed to any channel."""
        return any(channel.has_sinks() for channel in self._sdk.values())

    def wanted(self) -> set[str]:
        """The topics to read now: the one-shot ones, and those whose channel or series a viewer subscribed to."""
        return {name for name, topic in self.topics.items()
                if always_read(topic) or self.watched(name)
                or any(self.watched(s.name) for s in self.series.get(name, ()))}

    def forward(self, topic: str, messages: Sequence[bytes]) -> None:
        """Messages received on a topic, oldest first: each on its channel, the newest into its series."""
        if not messages:
            return
        entry = self.topics[topic]
        channel = self._sdk[topic]
        latched = self._latched.get(topic)
        newest = -1
        for data in messages:
            data = bytes(data)
            t = log_time(entry, data)
            newest = max(newest, t)
            channel.log(data, log_time=t)
            if latched is not None:      # the newest distinct ones, as many as the topic's writers keep
                latched.pop(data, None)
                latched[data] = t
                while len(latched) > entry.qos.depth:
                    latched.pop(next(iter(latched)))
        if entry.stamped and latched is None:
            self._time_ns = max(self._time_ns, newest)
        watched = [s for s in self.series.get(topic, ()) if self.watched(s.name)]
        if watched:                     # the newest message (data, t from the loop above) feeds its series
            decoded = self._decoder.decode(data, entry.type_name)
            for s in watched:
                self._sdk[s.name].log(s.message(decoded), log_time=t)

    def refresh(self) -> None:
        """Send the latched messages to new subscribers of their channel, and tell viewers the sim time."""
        renew = set()
        while self._listener.subscribed:
            renew.add(self._listener.subscribed.popleft())
        for topic in sorted(renew & self._latched.keys()):
            for data, t in self._latched[topic].items():
                self._sdk[topic].log(data, log_time=t)
        if self._time_ns > self._told_ns:
            self._server.broadcast_time(self._time_ns)
            self._told_ns = self._time_ns

    def close(self, wait: float = STOP_WAIT) -> bool:
        """Stop serving: channels withdrawn, the server stopped; True if it stopped within `wait` s. Idempotent."""
        if self.closed:
            return True
        self.closed = True
        for channel in self._sdk.values():
            channel.close()
        self._bridge.close()          # ends every viewer's connection, which lets the SDK server stop
        stopper = threading.Thread(target=self._server.stop, name="live-view-stop", daemon=True)
        stopper.start()
        stopper.join(wait)
        return not stopper.is_alive()

    def __enter__(self) -> LiveServer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
