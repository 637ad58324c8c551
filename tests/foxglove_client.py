"""A viewer of the live view for tests and benchmarks: Foxglove's WebSocket protocol spoken with `websockets`.

The protocol (foxglove/ws-protocol, spec v1): the server sends a JSON `serverInfo` and `advertise`
(channels with id, topic, encoding, schemaName, schemaEncoding, schema); the client sends
`{"op": "subscribe", "subscriptions": [{"id", "channelId"}]}`; data comes as binary frames, opcode 1
(message data: uint32 subscription id, uint64 log time ns, payload) and opcode 2 (time: uint64 ns),
little-endian. Nothing here is shared with the server side. A viewer offers both subprotocol names the
protocol has had (`foxglove.sdk.v1`, the Foxglove app's, and `foxglove.websocket.v1`, ws-protocol's and
Lichtblick's) unless told to offer others, and keeps the one the server chose (`subprotocol`).

- `Viewer`: connects (retrying while the server starts), subscribes, collects `Received` messages.
- `StalledViewer`: a raw socket that completes the handshake, subscribes to every channel and never
  reads again, so the server's queue for it and the TCP buffers fill up.
- `python tests/foxglove_client.py URL --seconds S [--topics T ...]`: a viewer subscribed to every channel
  (or those named), reading everything for S seconds, then printing how many messages it got (the benchmark's viewer).
"""
from __future__ import annotations

import argparse
import base64
import json
import os
import socket
import struct
import sys
import time
from dataclasses import dataclass
from urllib.parse import urlparse

SUBPROTOCOLS = ("foxglove.sdk.v1", "foxglove.websocket.v1")
MESSAGE_DATA = 0x01
TIME = 0x02


@dataclass(frozen=True)
class Received:
    topic: str
    log_time: int        # ns
    payload: bytes


def _connect(url: str, timeout: float, subprotocols):
    from websockets.sync.client import connect

    deadline = time.monotonic() + timeout
    while True:
        try:
            # max_queue None: the connection's thread takes every frame off the socket whatever the test does
            return connect(url, subprotocols=list(subprotocols), max_size=None, max_queue=None, open_timeout=timeout,
                           legacy=True)
        except OSError:
            if time.monotonic() >= deadline:
                raise
            time.sleep(0.01)


class Viewer:
    """A Foxglove WebSocket client: the advertised channels, subscriptions, the messages received."""

    def __init__(self, url: str, timeout: float = 20.0, subprotocols=SUBPROTOCOLS):
        self.ws = _connect(url, timeout, subprotocols)
        self.subprotocol: str | None = self.ws.subprotocol
        self.server_info: dict = {}
        self.channels: dict[str, dict] = {}        # topic -> advertised channel
        self.received: list[Received] = []
        self.times: list[int] = []                 # the server's time messages (ns)
        self.withdrawn: set[int] = set()           # channel ids the server unadvertised
        self._subscriptions: dict[int, str] = {}   # subscription id -> topic
        deadline = time.monotonic() + timeout
        while not (self.server_info and self.channels):
            self._handle(self.ws.recv(timeout=max(0.01, deadline - time.monotonic())))

    def _handle(self, frame) -> None:
        if isinstance(frame, str):
            message = json.loads(frame)
            if message["op"] == "serverInfo":
                self.server_info = message
            elif message["op"] == "advertise":
                self.channels.update({c["topic"]: c for c in message["channels"]})
            elif message["op"] == "unadvertise":      # kept in channels (their schemas decode what came)
                self.withdrawn |= set(message["channelIds"])
            return
        if frame[0] == MESSAGE_DATA:
            subscription, log_time = struct.unpack_from("<IQ", frame, 1)
            self.received.append(Received(self._subscriptions[subscription], log_time, bytes(frame[13:])))
        elif frame[0] == TIME:
            self.times.append(struct.unpack_from("<Q", frame, 1)[0])

    def subscribe(self, *topics: str) -> None:
        """Subscribe to these channels (all when none is named)."""
        subscriptions = []
        for topic in topics or tuple(self.channels):
            sid = len(self._subscriptions) + 1
            self._subscriptions[sid] = topic
            subscriptions.append({"id": sid, "channelId": self.channels[topic]["id"]})
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subscriptions}))

    def read(self, seconds: float, until=None) -> None:
        """Receive for `seconds` of wall time, or until `until(self)` holds, or the server closes."""
        from websockets.exceptions import ConnectionClosed

        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline and not (until is not None and until(self)):
            try:
                self._handle(self.ws.recv(timeout=max(0.001, min(0.2, deadline - time.monotonic()))))
            except TimeoutError:
                continue
            except ConnectionClosed:
                return

    def poll(self) -> None:
        """Take what has arrived, without waiting."""
        from websockets.exceptions import ConnectionClosed

        while True:
            try:
                self._handle(self.ws.recv(timeout=0))
            except (TimeoutError, ConnectionClosed):
                return

    def of(self, topic: str) -> list[Received]:
        return [m for m in self.received if m.topic == topic]

    def close(self) -> None:
        self.ws.close()


class StalledViewer:
    """Handshake and a subscription to every advertised channel, then never a byte read again (or `drain`)."""

    def __init__(self, url: str, timeout: float = 20.0, receive_buffer: int = 4096, subprotocols=SUBPROTOCOLS):
        parsed = urlparse(url)
        deadline = time.monotonic() + timeout
        while True:
            try:
                self.sock = socket.create_connection((parsed.hostname, parsed.port), timeout=timeout)
                break
            except OSError:
                if time.monotonic() >= deadline:
                    raise
                time.sleep(0.05)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, receive_buffer)
        key = base64.b64encode(os.urandom(16)).decode()
        self.sock.sendall((f"GET / HTTP/1.1\r\nHost: {parsed.netloc}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                           f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n"
                           f"Sec-WebSocket-Protocol: {', '.join(subprotocols)}\r\n\r\n").encode())
        buffer = self._read_until(b"\r\n\r\n")
        if b" 101 " not in buffer.split(b"\r\n", 1)[0]:
            raise ConnectionError(f"{url} refused the handshake: {buffer[:200]!r}")
        self.subprotocol = next((line.split(b":", 1)[1].strip().decode() for line in buffer.split(b"\r\n")
                                 if line.lower().startswith(b"sec-websocket-protocol:")), None)
        self._buffer = buffer.split(b"\r\n\r\n", 1)[1]
        ids = []
        while not ids:
            message = json.loads(self._frame())
            if message["op"] == "advertise":
                ids = [c["id"] for c in message["channels"]]
        self._send_text(json.dumps({"op": "subscribe", "subscriptions": [{"id": i + 1, "channelId": c}
                                                                         for i, c in enumerate(ids)]}))
        self.channel_count = len(ids)

    def _read_until(self, marker: bytes) -> bytes:
        data = b""
        while marker not in data:
            chunk = self.sock.recv(65536)
            if not chunk:
                raise ConnectionError(f"the server closed the connection: {data[:200]!r}")
            data += chunk
        return data

    def _frame(self) -> bytes:
        """One unmasked server frame's payload (the handshake's text frames only)."""
        def need(n: int) -> bytes:
            while len(self._buffer) < n:
                chunk = self.sock.recv(65536)
                if not chunk:
                    raise ConnectionError("the server closed the connection")
                self._buffer += chunk
            head, self._buffer = self._buffer[:n], self._buffer[n:]
            return head

        length = need(2)[1] & 0x7F
        if length == 126:
            length = struct.unpack(">H", need(2))[0]
        elif length == 127:
            length = struct.unpack(">Q", need(8))[0]
        return need(length)

    def _send_text(self, text: str) -> None:
        payload = text.encode()
        mask = os.urandom(4)
        if len(payload) < 126:
            head = bytes([0x81, 0x80 | len(payload)])
        else:
            head = bytes([0x81, 0x80 | 126]) + struct.pack(">H", len(payload))
        self.sock.sendall(head + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(payload)))

    def drain(self, seconds: float) -> int:
        """Read and discard everything for `seconds` (a viewer that keeps up at no cost of its own); bytes read."""
        self.sock.settimeout(0.2)
        total, deadline = 0, time.monotonic() + seconds
        while time.monotonic() < deadline:
            try:
                chunk = self.sock.recv(1 << 20)
            except TimeoutError:
                continue
            if not chunk:
                break
            total += len(chunk)
        return total

    def close(self) -> None:
        self.sock.close()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="a viewer subscribed to every channel of a live view")
    parser.add_argument("url")
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--topics", nargs="*", default=(), help="channels to subscribe to (default: all)")
    parser.add_argument("--drain", action="store_true",
                        help="subscribe to every channel and read the bytes without decoding the frames")
    args = parser.parse_args(argv)
    import websockets.sync.client  # noqa: F401  (imported before saying so: the benchmark times what follows)
    print("ready", flush=True)
    if args.drain:
        raw = StalledViewer(args.url, timeout=args.seconds, receive_buffer=1 << 20)
        print("subscribed", flush=True)
        print(f"received {raw.drain(args.seconds)} bytes", flush=True)
        raw.close()
        return 0
    viewer = Viewer(args.url, timeout=args.seconds)
    viewer.subscribe(*args.topics)
    print("subscribed", flush=True)
    viewer.read(args.seconds)
    print(f"received {len(viewer.received)} messages", flush=True)
    viewer.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
