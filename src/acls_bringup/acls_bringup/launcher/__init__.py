"""The launcher: start the whole node graph, fly a scenario to touchdown, stop every node, report.

    python -m acls_bringup.launcher [--scenario NAME|FILE] [--controller KIND] [--single-process] ...
    launch(LaunchOptions(scenario="paper", single_process=True)) -> LandingRun

Each node runs in its own process by default (its installed executable, so `ros2 run`
would start the same thing), or all in one process with one executor (single_process).
Every run gets a directory of its own under runs_dir; none is overwritten.

Modules, one job each: `graph` (the nodes as data, params files, overrides), `options`
(LaunchOptions, LandingRun), `processes` (one process per node: start, watch, stop),
`single_process` (all nodes on one executor), `run` (plan and fly one landing), `cli`
(the command).
"""
from .cli import main
from .graph import (
    DECK_PREDICTOR,
    GUIDANCE,
    LQTI,
    MPC,
    NODES,
    RECORDER,
    SIM,
    SUPERVISOR,
    LaunchError,
    NodeSpec,
    graph_nodes,
    node_overrides,
)
from .options import LandingRun, LaunchOptions
from .processes import executable, ros_args
from .run import launch, run_landing

__all__ = ["DECK_PREDICTOR", "GUIDANCE", "NODES", "LQTI", "MPC", "RECORDER", "SIM", "SUPERVISOR", "LandingRun",
           "LaunchError", "LaunchOptions",
           "NodeSpec", "executable", "graph_nodes", "launch", "main", "node_overrides", "ros_args", "run_landing"]
