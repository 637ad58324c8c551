"""launch_landing: start the whole node graph, fly a scenario to touchdown, stop every node, report.

    launch_landing [--scenario paper|FILE] [--controller KIND] [--single-process]
                   [--real-time [--real-time-factor F]] [--runs-dir DIR] [--no-record] [--no-report]
                   [--timeout S] [--config-dir DIR] [--live [PORT] [--live-hold S]] [--domain-id N]
                   [--liveliness-lease S] [--debug] [--json]

Prints the touchdown summary, the graph's speed, the recording's and the
report's paths, and with --json the run as one JSON line last (null, never
NaN, for a value the run does not have). Its exit status (EXIT_STATUS, in
--help) says how the run ended. A launcher killed outright (SIGKILL) takes its
nodes with it within a second (their parent-death signal). `kill -USR1 PID`
prints every thread's stack.
"""
from __future__ import annotations

import argparse
import faulthandler
import json
import signal
import sys
from pathlib import Path

from acls_graph import controllers
from acls_graph.live import DEFAULT_PORT as LIVE_PORT
from acls_graph.node import signals
from acls_graph.spec import SpecError
from acls_sim.outcome import TOUCHDOWN_HEIGHT_BOUND, RunResult
from acls_sim.scenario import ScenarioError
from acls_sim.verdict import Verdict

from .graph import LaunchError
from .options import BY_NAME, LandingRun, LaunchOptions
from .run import launch

# the exit status follows the field's verdict (acls_sim.verdict): 0 only for a landing the field accepts
VERDICT_STATUS = {"trap": 0, "landed": 0, "wave_off": 3, "no_landing": 3, "bolter": 4, "ramp_strike": 5,
                  "hard_landing": 6, "low_clearance": 7}
EXIT_STATUS = f"""exit status (the last line gives the verdict, the ramp clearance and the vertical error):
  0    a landing the field accepts: a trap (a wire caught) or, on a ship without wires, a clean landing
  1    the graph could not fly the run (a node would not start, no result in time, an unwritable file)
  2    bad input: a scenario, params file or option (the field named; nothing started)
  3    no landing: a wave-off (its reason given), the touchdown point reached more than
       {TOUCHDOWN_HEIGHT_BOUND:g} m above or below the deck (a wave-off whose reason starts "no landing"),
       or an aborted run
  4    bolter: down on the deck beyond the last wire
  5    ramp strike: the hook below the ramp, or on the deck plane aft of it
  6    hard landing: sink rate relative to the deck above the ship's limit
  7    clearance below the minimum: the hook passed the ramp lower than the ship's minimum
  128+N  stopped by signal N: 130 SIGINT (also when started with SIGINT ignored, as a shell's background
       job is), 143 SIGTERM, 129 SIGHUP; every node stopped and the recording finished first"""

_DEFAULTS = LaunchOptions()


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="launch_landing", description=__doc__.splitlines()[0], epilog=EXIT_STATUS,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenario", default=_DEFAULTS.scenario,
                   help=f"shipped scenario name or scenario file (default {_DEFAULTS.scenario})")
    p.add_argument("--controller", default=_DEFAULTS.controller, choices=BY_NAME["controller"].choices,
                   help="controller to fly: " + ", ".join(controllers.names()) + " (default: the scenario's)")
    p.add_argument("--single-process", action="store_true", help=BY_NAME["single_process"].doc)
    p.add_argument("--real-time", action="store_true", help="step on a wall timer instead of lock-step")
    p.add_argument("--real-time-factor", type=float, default=_DEFAULTS.real_time_factor,
                   help=f"speed of --real-time (default {_DEFAULTS.real_time_factor:g})")
    p.add_argument("--runs-dir", type=Path, default=_DEFAULTS.runs_dir,
                   help=f"where run directories go (default {_DEFAULTS.runs_dir}/)")
    p.add_argument("--no-record", action="store_true", help="do not record the run to MCAP")
    p.add_argument("--no-report", action="store_true", help="do not write the run's report (report/ beside its "
                                                            "MCAP)")
    p.add_argument("--timeout", type=float, default=_DEFAULTS.timeout,
                   help=f"wall seconds to wait for the result (default {_DEFAULTS.timeout:g})")
    p.add_argument("--config-dir", type=Path, help="directory of params files (sim.yaml, lqti.yaml, ...) to use "
                                                   "instead of the shipped ones")
    p.add_argument("--domain-id", type=int, metavar="N",
                   help="DDS domain to fly on (default: ROS_DOMAIN_ID if set, else a free one leased for the run; "
                        "another graph already on a chosen domain is refused before step 0)")
    p.add_argument("--liveliness-lease", type=float, metavar="S",
                   help="wall seconds a node may go without asserting its liveliness before it is lost "
                        "(default: the params files', 5 s; a pause shorter than that changes nothing)")
    p.add_argument("--debug", action="store_true", help=BY_NAME["debug"].doc)
    p.add_argument("--live", type=int, nargs="?", const=LIVE_PORT, metavar="PORT",
                   help=f"serve the run to Foxglove while it flies: Open connection -> ws://localhost:PORT "
                        f"(PORT default {LIVE_PORT})")
    p.add_argument("--live-hold", type=float, default=_DEFAULTS.live_hold, metavar="S",
                   help="with --live, hold the lock-step start until a viewer subscribes, at most S seconds")
    p.add_argument("--json", action="store_true", help="print the run as one JSON line as well (last)")
    return p


def options_from(args: argparse.Namespace) -> LaunchOptions:
    return LaunchOptions(scenario=args.scenario, controller=args.controller, single_process=args.single_process,
                         lock_step=not args.real_time, real_time_factor=args.real_time_factor,
                         runs_dir=args.runs_dir, record=not args.no_record, report=not args.no_report,
                         live=args.live, live_hold=args.live_hold,
                         timeout=args.timeout, config_dir=args.config_dir, liveliness_lease=args.liveliness_lease,
                         debug=args.debug, domain_id=args.domain_id)


def summary(run: LandingRun) -> str:
    """The lines printed after a run: the result, the graph's speed, the recording and the report."""
    r = run.run_result
    if r.landed:
        line = (f"touchdown ({r.controller}): vertical error {r.vertical_error:+.4f} m, horizontal error "
                f"{r.horizontal_error:.4f} m, sink rate {r.sink_rate_relative:.3f} m/s relative to the deck, "
                f"t {r.time:.3f} s, x {r.x:.2f} m, final phase from t "
                + ("-" if r.mode_switch_time is None else f"{r.mode_switch_time:.2f}") + " s")
    else:
        line = f"{r.outcome} ({r.controller}) at t {r.time:.3f} s: {r.reason}"
    factor = "-" if run.real_time_factor is None else f"{run.real_time_factor:.1f}x"
    lines = [line, f"graph: {run.mode}, flight {run.wall_time:.2f} s wall, real-time factor {factor} "
                   f"(start-up {run.startup_time:.1f} s)"
                   + ("" if run.domain_id is None else f", DDS domain {run.domain_id}"
                      + (" (leased)" if run.domain_leased else "") + f", run {run.run_id}")]
    if run.foreign:
        lines.append("warning: another graph shared the domain; its messages were ignored: "
                     + ", ".join(f"{n} on {topic}" for topic, n in sorted(run.foreign.items())))
    if run.mcap is not None:
        lines.append(f"recording: {run.mcap}")
    if run.report is not None:
        lines.append(f"report: {run.report}")
    lines.append(verdict_line(r, run.scenario.deck_geometry()))
    return "\n".join(lines)


def verdict_line(r: RunResult, geometry) -> str:
    """The field's verdict with the ramp clearance beside the vertical error (the summary's last line)."""
    error = "-" if r.vertical_error is None else f"{r.vertical_error:+.4f} m"
    return (f"verdict: {Verdict(r.verdict, r.wire).describe(r.ramp_clearance, geometry, r.reason)}; "
            f"vertical error {error}")


def json_line(run: LandingRun) -> str:
    """The run as one line of strict JSON (ValueError rather than a NaN written)."""
    return json.dumps(run.to_dict(), allow_nan=False)


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(sys.argv[1:] if argv is None else argv)
    # SIGINT, SIGTERM and SIGHUP stop the run (SIGINT even when the launcher was started with it ignored: a
    # shell starts a background job so, and Python then keeps it ignored); inside the spins they are deferred.
    signals.install()
    # `kill -USR1 PID` prints where each thread of a launcher that seems stuck is (the tests ask before they
    # kill one that did not end by itself); to the process's own stderr, which a caller's capture may replace
    if sys.__stderr__ is not None:
        faulthandler.register(signal.SIGUSR1, file=sys.__stderr__, all_threads=True)
    try:
        options = options_from(args)
        if options.live is not None:
            print(f"live view: ws://localhost:{options.live} (Foxglove: Open connection -> Foxglove WebSocket)",
                  flush=True)
        run = launch(options)
    except KeyboardInterrupt as stop:
        # Every node has been sent SIGINT and waited for; the recorder finished its file on the way out.
        name, code = (stop.name, stop.exit_code) if isinstance(stop, signals.Stopped) else ("SIGINT", 130)
        print(f"interrupted ({name}): all nodes stopped, the recording is finished and readable", file=sys.stderr)
        return code
    except (ScenarioError, SpecError, LaunchError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 1 if isinstance(error, LaunchError) else 2
    except OSError as error:        # a file the run had to write (its directory was checked before the start)
        print(f"error: {error.filename or ''}: {error.strerror or error}", file=sys.stderr)
        return 1
    print(summary(run))
    if args.json:
        print(json_line(run))
    return VERDICT_STATUS[run.run_result.verdict]
