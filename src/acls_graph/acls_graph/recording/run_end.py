"""When a recorded run is complete: the end step from the result, and every lock-step topic at it or gone.

The run's result (acls_msgs/TouchdownResult) names its last decided step k. The run
then ends with the states after step k (clock, UAV and deck state, the air, deck measurement)
and, unless it was aborted, the supervisor's final status answering them; the
controllers' answers end at step k. A topic that ends early (a node silenced, lost, or
never asked, like an MPC that never reached its final phase) is complete once its
publishers have left the graph: nodes leave only after their readers acknowledged what
they sent, and the recorder takes what its subscription still holds before it counts
the topic as left. Nodes that outlive the run (each its own service, as under docker
compose) never leave: there the run is complete once nothing has come in on any end
topic for QUIET seconds after the result (wall time: the recording's end, never the
landing's). Plain data in, a yes or no out: the recorder node asks, the rule lives here.
"""
from __future__ import annotations

from collections.abc import Iterable

from acls_graph import controllers
from acls_graph import topics as graph
from acls_graph.loader import LoadError, parse_yaml

from .writer import EndOfRunFilter

DEFAULT_TIME_STEP = 0.02
QUIET = 5.0         # s of wall time without an end topic's message after the result: nothing more is coming
# every topic with a message per step: the run is completely recorded once each is at the end (or gone)
END_TOPICS = tuple(t.name for t in controllers.run_topics() if t.role in (graph.Role.CLOCK, graph.Role.LOCK_STEP))
# published with each state (the end step's state included), not in answer to one
STATE_TOPICS = frozenset((graph.CLOCK.name, graph.UAV_STATE.name, graph.DECK_STATE.name, graph.AIR.name,
                          graph.DECK_MEASUREMENT.name))


def scenario_time_step(scenario_yaml: str | None) -> float:
    """The scenario's simulation.time_step from its YAML text (the default when absent or unreadable)."""
    if not scenario_yaml:
        return DEFAULT_TIME_STEP
    try:
        data = parse_yaml(scenario_yaml, "the recorded scenario")
        value = float((data.get("simulation") or {}).get("time_step", DEFAULT_TIME_STEP))
    except (AttributeError, TypeError, ValueError, OverflowError):      # LoadError is a ValueError
        return DEFAULT_TIME_STEP
    return value if value > 0 else DEFAULT_TIME_STEP


class RunEnd:
    """The newest log time seen per end topic, and whether the run's end is all in."""

    def __init__(self, topics: Iterable[str] = END_TOPICS):
        self.topics = tuple(topics)
        self.latest_ns: dict[str, int] = {}
        self.end_ns: dict[str, int] | None = None     # per topic, the log time that ends it (once expected)

    def saw(self, topic: str, log_time: int) -> None:
        if topic in self.topics:
            self.latest_ns[topic] = max(log_time, self.latest_ns.get(topic, log_time))

    def expect(self, end_step: int, time_step: float, aborted: bool) -> None:
        """The run's end: its last decided step `end_step`. The states come one step later, and so does the
        supervisor's final status unless the run was aborted (the sim aborts when the supervisor is silent)."""
        step_ns = round(time_step * 1e9)
        end_ns = round(end_step * time_step * 1e9) - step_ns // 2     # half a step: stamp rounding
        after = STATE_TOPICS if aborted else STATE_TOPICS | {graph.SUPERVISOR_STATUS.name}
        self.end_ns = {topic: end_ns + (step_ns if topic in after else 0) for topic in self.topics}

    def complete(self, left: set[str], quiet: bool = False) -> bool:
        """Whether every end topic has reached the expected end, or has `left` (publishers gone, subscription
        drained); or, with nodes that stay up, the end topics have been `quiet` for QUIET s."""
        if self.end_ns is None:
            return False
        return quiet or all(topic in left or self.latest_ns.get(topic, -1) >= self.end_ns[topic]
                            for topic in self.topics)


def parameters_node(text: str) -> str | None:
    """The node a /acls/parameters message's YAML names ("unknown" without a name); None if not a mapping."""
    try:
        return str(parse_yaml(text, "parameters").get("node", "unknown"))
    except (LoadError, AttributeError):
        return None


# the controllers' answers to the states: dropped after the run's last step
ANSWER_TOPICS = tuple(t.name for t in controllers.answer_topics())


def end_filter(end_step: int, scenario_yaml: str | None) -> EndOfRunFilter:
    """The RunWriter filter dropping the controllers' answers to states after the run's last decided step."""
    return EndOfRunFilter(end_step, scenario_time_step(scenario_yaml), ANSWER_TOPICS)


def run_record(scenario_yaml: str | None, result, domain_id: int | None = None,
               run_id: str = "") -> tuple[dict[str, str], EndOfRunFilter | None]:
    """The file's `run` metadata record and, once the result (a TouchdownResult) is in, the end filter; the
    record names the graph recorded (its DDS domain and run id: acls_graph.node.domain)."""
    run = {"recorder": "acls", "profile": "ros2", "format": "1",
           **({} if domain_id is None else {"domain_id": str(domain_id)}), "run_id": run_id,
           "topics": ",".join(sorted(t.name for t in controllers.run_topics())),
           "time_step": repr(scenario_time_step(scenario_yaml)),
           "scenario_received": str(scenario_yaml is not None).lower(),
           "result_received": str(result is not None).lower()}
    if result is None:
        return run, None
    keep = end_filter(int(result.step), scenario_yaml)
    run.update(outcome=result.outcome_name, end_step=str(int(result.step)), end_stamp_ns=str(keep.end_ns))
    return run, keep
