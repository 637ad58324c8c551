"""python -m acls_sim.replay RUN [--rate R] [--topics T ...] [--start S] [--end E] [--min-subscribers N]

The replay node's command line (see acls_sim.nodes.replay_node): republish a recorded run onto
its topics. RUN is the run's directory or its .mcap file. Exit code 0 when everything was
published, 2 for what is not one of our runs or a bad option, 130 when interrupted.
"""
import sys

from acls_sim.nodes.replay_node import main

if __name__ == "__main__":
    sys.exit(main())
