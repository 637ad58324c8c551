"""python -m acls_sim.replay RUN [--rate R] [--topics T ...] [--start S] [--end E] [--min-subscribers N]

The replay node's command line (the node: acls_sim.nodes.replay_node): republish a recorded run onto
its topics. RUN is the run's directory or its .mcap file. Exit code 0 when everything was
published, 1 when it gave up waiting for --min-subscribers (after --wait-timeout s, default 30),
2 for what is not one of our runs or a bad option, 130 when interrupted.

`replay_settings` reads the options (ROS arguments removed) into the node's parameter values, ROS-free;
only running the module starts ROS.
"""
import argparse
import sys


def replay_settings(argv: list[str]) -> dict[str, object]:
    """The node's parameters the options set (what they leave out the parameters' own values decide)."""
    parser = argparse.ArgumentParser(
        prog="replay", description="Republish a recorded acls run (bag directory or MCAP) onto its topics.",
        epilog="ROS arguments (--ros-args -p input:=... -p rate:=...) are accepted as well; "
               "options given here override them.")
    parser.add_argument("input", nargs="?", help="the run's directory or .mcap file")
    parser.add_argument("--rate", type=float, help="1 real speed (default), 0.5 half, 0 as fast as acknowledged")
    parser.add_argument("--topics", nargs="+", metavar="TOPIC", help="topics to replay (default: all)")
    parser.add_argument("--start", type=float, help="first sim time replayed, s")
    parser.add_argument("--end", type=float, help="last sim time replayed, s")
    parser.add_argument("--min-subscribers", type=int, help="wait for this many subscribers on every topic")
    parser.add_argument("--wait-timeout", type=float, metavar="S",
                        help="give up waiting for --min-subscribers after S seconds (default 30)")
    parser.add_argument("--no-clock", action="store_true", help="do not add /clock to --topics")
    parser.add_argument("--linger", type=float, help="s to keep publishing endpoints after the end (default 2)")
    args = parser.parse_args(argv)
    values = {"input": args.input, "rate": args.rate, "start_time": args.start, "end_time": args.end,
              "min_subscribers": args.min_subscribers, "wait_timeout": args.wait_timeout, "topics": args.topics,
              "linger": args.linger}
    if args.no_clock:
        values["clock"] = False
    return {name: value for name, value in values.items() if value is not None}


if __name__ == "__main__":
    from acls_sim.nodes.replay_node import main

    sys.exit(main())
