"""The live view without ROS: the graph's topics and plottable series on Foxglove's WebSocket protocol.

- `channels`: one `cdr` channel per run topic with its `ros2msg` schema, and how the live view reads each
  topic (`reader_qos`, `always_read`) and times its messages (`log_time`)
- `series`: the MPC's predicted trajectory and the deck prediction as JSON channels of points
- `server`: `LiveServer`, the channels on a foxglove-sdk WebSocket server that never waits for a viewer
- `bridge`: `SubprotocolBridge`, in front of that server, so that viewers offering `foxglove.websocket.v1`
  connect as well as those offering `foxglove.sdk.v1`

The node that reads the graph for it is `acls_graph.live.live_view_node`.
"""
from .bridge import SUBPROTOCOLS, SubprotocolBridge
from .channels import LiveChannel, always_read, log_time, raw_channel, reader_qos, served_topics
from .series import DECK_FORECAST, MPC_PREDICTION, SERIES, Series, SeriesDecoder, deck_forecast, mpc_prediction
from .server import DEFAULT_BACKLOG, DEFAULT_HOST, DEFAULT_PORT, SUBPROTOCOL, LiveServer

__all__ = ["DECK_FORECAST", "DEFAULT_BACKLOG", "DEFAULT_HOST", "DEFAULT_PORT", "MPC_PREDICTION", "SERIES",
           "SUBPROTOCOL", "SUBPROTOCOLS", "LiveChannel", "LiveServer", "Series", "SeriesDecoder", "SubprotocolBridge",
           "always_read", "deck_forecast", "log_time", "mpc_prediction", "raw_channel", "reader_qos", "served_topics"]
