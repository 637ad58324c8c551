# live_view parameters (ROS 2 params file): the graph served to Foxglove over its WebSocket protocol.
live_view:
  ros__parameters:
    use_sim_time: true
    port: 8765                  # TCP port (0: any free port); the launcher's --live PORT sets it
    host: 127.0.0.1             # address to listen on (0.0.0.0: every interface, e.g. in Docker)
    refresh_period: 0.02        # s, wall time between two passes that forward what arrived
    backlog: 16384              # messages queued per viewer; a slow viewer loses the oldest, the graph never waits
    hold: 0.0                   # s, hold the lock-step start until a viewer subscribes, at most this long (--live-hold)
