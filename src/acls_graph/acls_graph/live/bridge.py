"""A subprotocol bridge in front of the foxglove-sdk server, so that every Foxglove-protocol viewer connects.

The pinned foxglove-sdk (0.30.3) answers the WebSocket handshake only for the `foxglove.sdk.v1`
subprotocol and has no option to accept others (its `start_server` takes none); Foxglove's own
protocol client library (`@foxglove/ws-protocol`) and the Lichtblick viewer offer only
`foxglove.websocket.v1` and get HTTP 400. The two names carry the same messages (the ws-protocol
spec v1: JSON `serverInfo`/`advertise`/`subscribe`, binary opcode 1 message data and 2 time), so
the bridge changes the name only:

- it listens on the public address and, for each viewer, opens a connection to the SDK server
  (on a loopback port of its own);
- in the viewer's handshake request, an offer of `foxglove.websocket.v1` without `foxglove.sdk.v1`
  becomes an offer of `foxglove.sdk.v1`, and the server's answer names `foxglove.websocket.v1` back;
  any other request passes unchanged (the SDK answers it, a 400 included);
- after the handshake it copies bytes both ways unchanged, with blocking sends: a viewer that never
  reads stops the copy, the SDK's socket fills and the SDK's own per-viewer queue drops data as it
  would without the bridge (the graph is never held up).

`close` shuts every connection, which also lets the SDK server's `stop` finish.
"""
from __future__ import annotations

import re
import socket
import threading

SDK_SUBPROTOCOL = "foxglove.sdk.v1"
WEBSOCKET_SUBPROTOCOL = "foxglove.websocket.v1"
SUBPROTOCOLS = (SDK_SUBPROTOCOL, WEBSOCKET_SUBPROTOCOL)
HANDSHAKE_LIMIT = 65536       # bytes, longest handshake header read (browsers send a few hundred)
HANDSHAKE_TIMEOUT = 10.0      # s, for a viewer's or the server's handshake header to arrive
CHUNK = 65536

_PROTOCOL_HEADER = re.compile(rb"^sec-websocket-protocol:(.*)$", re.IGNORECASE | re.MULTILINE)


def offered(request: bytes) -> list[str]:
    """The subprotocols a handshake request offers, in order (every Sec-WebSocket-Protocol header)."""
    return [p.strip() for m in _PROTOCOL_HEADER.finditer(request)
            for p in m.group(1).decode("latin-1").split(",") if p.strip()]


def _set_protocol(head: bytes, protocol: str) -> bytes:
    """The header block with its Sec-WebSocket-Protocol header(s) replaced by one naming `protocol`."""
    lines = [line for line in head.split(b"\r\n") if not _PROTOCOL_HEADER.match(line)]
    return b"\r\n".join(lines[:1] + [b"Sec-WebSocket-Protocol: " + protocol.encode()] + lines[1:])


def translate_request(request: bytes) -> tuple[bytes, bool]:
    """The request header block as the SDK must see it, and whether the answer must be renamed back."""
    names = offered(request)
    if SDK_SUBPROTOCOL in names or WEBSOCKET_SUBPROTOCOL not in names:
        return request, False
    return _set_protocol(request, SDK_SUBPROTOCOL), True


def translate_response(response: bytes) -> bytes:
    """The SDK's answer header block naming `foxglove.websocket.v1` if it accepted `foxglove.sdk.v1`."""
    if offered(response) != [SDK_SUBPROTOCOL]:
        return response
    return _set_protocol(response, WEBSOCKET_SUBPROTOCOL)


def _read_head(sock: socket.socket) -> tuple[bytes, bytes]:
    """The header block up to its blank line (excluded), and whatever came after it."""
    data = b""
    while b"\r\n\r\n" not in data:
        if len(data) > HANDSHAKE_LIMIT:
            raise ConnectionError(f"handshake header longer than {HANDSHAKE_LIMIT} bytes")
        chunk = sock.recv(CHUNK)
        if not chunk:
            raise ConnectionError("connection closed during the handshake")
        data += chunk
    head, rest = data.split(b"\r\n\r\n", 1)
    return head, rest


class SubprotocolBridge:
    """Listens on (host, port) and bridges each viewer to the WebSocket server at `target` (see the module)."""

    def __init__(self, target: tuple[str, int], *, host: str, port: int):
        self.target = target
        self._listener = socket.create_server((host, port), reuse_port=False)
        self.port: int = self._listener.getsockname()[1]
        self._lock = threading.Lock()
        self._open: set[socket.socket] = set()
        self.closed = False
        threading.Thread(target=self._accept, name="live-view-bridge", daemon=True).start()

    def _accept(self) -> None:
        while True:
            try:
                viewer, _ = self._listener.accept()
            except OSError:          # the listener was closed
                return
            threading.Thread(target=self._bridge, args=(viewer,), name="live-view-bridge-conn", daemon=True).start()

    def _track(self, *socks: socket.socket) -> bool:
        with self._lock:
            if self.closed:
                return False
            self._open.update(socks)
            return True

    def _bridge(self, viewer: socket.socket) -> None:
        server = None
        try:
            viewer.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            if not self._track(viewer):
                self._drop(viewer)
                return
            viewer.settimeout(HANDSHAKE_TIMEOUT)
            request, rest = _read_head(viewer)
            request, rename = translate_request(request)
            server = socket.create_connection(self.target, timeout=HANDSHAKE_TIMEOUT)
            server.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            if not self._track(server):
                self._drop(viewer, server)
                return
            server.sendall(request + b"\r\n\r\n" + rest)
            response, rest = _read_head(server)
            viewer.sendall((translate_response(response) if rename else response) + b"\r\n\r\n" + rest)
            viewer.settimeout(None)
            server.settimeout(None)
            threading.Thread(target=self._copy, args=(server, viewer), name="live-view-bridge-down",
                             daemon=True).start()
            self._copy(viewer, server)
        except OSError:
            self._drop(viewer, server)

    def _copy(self, source: socket.socket, sink: socket.socket) -> None:
        try:
            while chunk := source.recv(CHUNK):
                sink.sendall(chunk)
        except OSError:
            pass
        self._drop(source, sink)

    def _drop(self, *socks: socket.socket | None) -> None:
        for sock in socks:
            if sock is None:
                continue
            with self._lock:
                self._open.discard(sock)
            try:
                sock.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
            sock.close()

    def close(self) -> None:
        """Stop listening and end every bridged connection. Idempotent."""
        with self._lock:
            if self.closed:
                return
            self.closed = True
            socks = list(self._open)
        try:
            self._listener.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass
        self._listener.close()
        self._drop(*socks)
