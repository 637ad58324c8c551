"""live_view: serve the running graph to Foxglove over its WebSocket protocol (foxglove-sdk), without slowing it.

    ros2 run acls_graph live_view --ros-args -p port:=8765
    python -m acls_bringup.launcher --live [PORT]          (the launcher starts it with the graph)

Foxglove app -> Open connection -> Foxglove WebSocket -> ws://localhost:8765. Every run topic
is a channel of CDR bytes with its ros2msg schema; /acls/mpc/diagnostics/prediction and
/acls/deck/prediction/forecast are the forecasts as JSON points (`acls_graph.live`). A replay
(`acls_graph.replay`) on the same ROS domain feeds it just the same.

The node reads the graph through a second node, `live_view_readers`, that no executor spins:
a steady-clock timer (`refresh_period`) takes what its subscriptions hold, raw CDR bytes, and
hands them to the server in one batch per topic, so that the flight pays no executor dispatch
per message. Topics other than the one-shot ones are subscribed to only while a viewer wants
them (`LiveServer.wanted`), best effort (`acls_graph.live.reader_qos`): with nobody watching
the live view costs the flight nothing. A lock-step flight at 30x real time is over in a second:
`hold` (the launcher's `--live-hold S`) holds its start until a viewer has subscribed. The node
publishes nothing (no /acls/parameters), so a recording of the run is the same with or without it.
"""
from __future__ import annotations

import os
import time

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from acls_graph.live import DEFAULT_BACKLOG, DEFAULT_HOST, DEFAULT_PORT, LiveServer, reader_qos
from acls_graph.node.parameters import ParameterError, declare_settings
from acls_graph.node.qos import message_class, profile
from acls_graph.node.runtime import run_node, take_all_raw
from acls_graph.spec import Setting
from acls_graph.topics import UAV_STATE

SETTINGS = (
    Setting("port", int, DEFAULT_PORT, 0, 65535, doc="TCP port of the WebSocket server (0: any free port)"),
    Setting("host", str, DEFAULT_HOST, doc="address to listen on (0.0.0.0: every interface, e.g. in Docker)"),
    Setting("refresh_period", float, 0.02, 0.001, 1.0, unit="s",
            doc="wall time between two passes that forward what arrived"),
    Setting("backlog", int, DEFAULT_BACKLOG, 16, 1_000_000,
            doc="messages queued per viewer; a slow viewer loses the oldest, the graph never waits"),
    Setting("hold", float, 0.0, 0.0, 3600.0, unit="s",
            doc="hold the lock-step start until a viewer subscribes, at most this long (0: never hold; the "
                "sim must count this node among its UAV-state subscribers: the launcher's --live-hold)"),
)


class LiveViewNode(Node):
    """The graph's run topics on a Foxglove WebSocket server (see the module docstring)."""

    def __init__(self, **kwargs):
        super().__init__("live_view", **kwargs)
        self.settings = declare_settings(self, SETTINGS)
        s = self.settings
        try:
            self.server = LiveServer(host=s["host"], port=s["port"], backlog=s["backlog"])
        except RuntimeError as error:      # the SDK's FoxgloveError, e.g. the port is taken
            raise ParameterError(f"live_view: parameter port: cannot serve on {s['host']}:{s['port']}: {error}; "
                                 f"allowed: a free port (0: any)") from None
        self._readers = rclpy.create_node("live_view_readers", context=self.context,
                                          start_parameter_services=False, enable_rosout=False)
        self._readings: dict = {}
        # hold: no UAV-state reader (which the sim waits for) until a viewer subscribes or the hold ends; then
        # one until the flight has started (its first state taken), whether or not a viewer wants it
        self._hold_until = time.monotonic() + s["hold"] if s["hold"] > 0 else None
        self._starting = False
        self._timer = self.create_timer(s["refresh_period"], self.refresh,
                                        clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f"live view on {self.server.url} ({len(self.server.channels)} channels): "
                               f"Foxglove -> Open connection -> Foxglove WebSocket -> {self.server.url}")

    def _subscribe(self, name: str):
        topic = self.server.topics[name]
        return self._readers.create_subscription(message_class(topic.type_name), name, lambda _: None,
                                                 profile(reader_qos(topic)), raw=True)


    def refresh(self) -> None:
        """Follow what the viewers want, forward what arrived since the last pass, tell them the sim time."""
        wanted = self.server.wanted()
        if self._hold_until is not None and (self.server.watched_any() or time.monotonic() >= self._hold_until):
            self._hold_until, self._starting = None, True
        if self._starting:
            wanted.add(UAV_STATE.name)
        for name in sorted(wanted - self._readings.keys()):
            self._readings[name] = self._subscribe(name)
        for name in sorted(self._readings.keys() - wanted):
            self._readers.destroy_subscription(self._readings.pop(name))
        for name, subscription in self._readings.items():
            # a subscription of a node that no executor spins keeps its messages in its reader until taken here
            taken = take_all_raw(subscription)
            self.server.forward(name, taken)
            if name == UAV_STATE.name and taken:
                self._starting = False
        self.server.refresh()

    def destroy_node(self):
        # also for a node whose construction failed (rclpy destroys the nodes of a context at shutdown)
        server, readers = getattr(self, "server", None), getattr(self, "_readers", None)
        try:
            if server is not None and not server.closed:
                self.refresh()          # what arrived since the last pass
                if not server.close():
                    self.get_logger().warning("a viewer did not close its connection; it is dropped with the "
                                              "process")
        finally:
            if readers is not None:
                readers.destroy_node()
            super().destroy_node()

NICENESS = 10       # a process of its own yields the two cores to the flight's processes: with a viewer of every
                    # channel, 7 paired flights of one process per node ran at 0.90-1.07 of the speed without the
                    # live view, 0.57-1.19 at niceness 0


def main(args=None) -> int:
    os.nice(NICENESS)
    return run_node(LiveViewNode, args)


if __name__ == "__main__":
    import sys
    sys.exit(main())
