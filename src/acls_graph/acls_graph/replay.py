"""python -m acls_graph.replay RUN [--rate R] [--topics T ...] [--start S] [--end E] [--min-subscribers N]

The replay node's command line (`ros2 run acls_graph replay` is the same): republish a recorded run onto
its topics. RUN is the run's directory or its .mcap file. Exit code 0 when everything was
published, 1 when it gave up waiting for --min-subscribers (after --wait-timeout s, default 30),
2 for what is not one of our runs or a bad option, 130 when interrupted. The options are read into the
node's parameters ROS-free (`acls_graph.recording.replay.replay_settings`); the node is
`acls_graph.recording.replay_node`.
"""
import sys

from acls_graph.recording.replay_node import main

if __name__ == "__main__":
    sys.exit(main())
