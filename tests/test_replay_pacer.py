"""The replay's pacing without ROS: `acls_graph.recording.ReplayPacer` on a plan built by hand, with stand-ins
for the replay node's publishers and wall clock (the node itself, in real graphs: tests/test_review.py); and the
replay node's `topics` parameter read as topic names."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from acls_graph import topics
from acls_graph.recording import Endpoints, RawMessage, ReplayPacer, ReplayPlan, ReplayTopic, topic_names

CLOCK, SCENARIO, PARAMETERS = topics.CLOCK.name, topics.SCENARIO.name, topics.PARAMETERS.name
UAV, DECK = topics.UAV_STATE.name, topics.DECK_STATE.name
PACED = (SCENARIO, CLOCK, UAV, DECK, PARAMETERS)
MS = 1_000_000


class Graph:
    """The replay node's publishers as the pacer sees them (subscribers, acknowledgements), and its clock."""

    def __init__(self, subscribers=1):
        self.now = 50.0
        self.subscribers = dict.fromkeys(PACED, subscribers)
        self.acks = True
        self.sent: list[tuple[str, int]] = []
        self.warnings: list[str] = []
        self.infos: list[str] = []
        self.endpoints = Endpoints(subscribers=self.subscribers.get, acked=lambda topic, wait: self.acks,
                                   publish=lambda m: self.sent.append((m.topic, m.log_time)),
                                   warn=self.warnings.append, info=self.infos.append)

    def wall(self) -> float:
        return self.now

    def ticks(self, pacer, n) -> list[list[tuple[str, int]]]:
        """What each of n ticks published."""
        out = []
        for _ in range(n):
            before = len(self.sent)
            pacer.tick()
            out.append(self.sent[before:])
        return out

    def finish(self, pacer, most=100) -> None:
        for _ in range(most):
            if pacer.tick():
                return
        raise AssertionError(f"the replay not over after {most} ticks")


def paced_plan(depth=100) -> ReplayPlan:
    """The scenario at 0; a clock tick, a UAV and a deck state every 20 ms (0..80 ms); parameters at 40 ms."""
    table = {SCENARIO: topics.SCENARIO, CLOCK: topics.CLOCK, UAV: topics.UAV_STATE, DECK: topics.DECK_STATE,
             PARAMETERS: topics.PARAMETERS}
    replayed = {name: ReplayTopic(name, t.type_name, dataclasses.replace(t.qos, depth=depth), t.stamped)
                for name, t in table.items()}
    queue = [(0, RawMessage(SCENARIO, 0, b""))]
    for k in range(5):
        names = (CLOCK, PARAMETERS, UAV, DECK) if k == 2 else (CLOCK, UAV, DECK)
        queue += [(k * 20 * MS, RawMessage(name, k * 20 * MS, b"")) for name in names]
    queue.sort(key=lambda item: (item[0], item[1].topic != CLOCK))        # plan_replay's order
    return ReplayPlan(Path("run.mcap"), True, "", tuple(table), replayed, queue)


def test_pacer_at_rate_0_publishes_a_message_a_topic_a_tick_and_starts_a_batch_at_the_clock_and_stampless():
    graph = Graph()
    pacer = ReplayPacer(paced_plan(), 0.0, graph.endpoints, graph.wall)
    assert pacer.period == 0.0
    assert graph.ticks(pacer, 5) == [
        [(SCENARIO, 0), (CLOCK, 0), (UAV, 0), (DECK, 0)],       # the leading scenario before the start
        [(CLOCK, 20 * MS), (UAV, 20 * MS), (DECK, 20 * MS)],
        [(CLOCK, 40 * MS)],
        [(PARAMETERS, 40 * MS), (UAV, 40 * MS), (DECK, 40 * MS)],
        [(CLOCK, 60 * MS), (UAV, 60 * MS), (DECK, 60 * MS)]]
    graph.finish(pacer)
    assert pacer.published == len(graph.sent) == 17 and graph.warnings == []


def test_pacer_at_rate_0_holds_a_topic_at_half_its_history_until_acknowledged_or_ack_timeout():
    graph = Graph()
    pacer = ReplayPacer(paced_plan(depth=4), 0.0, graph.endpoints, graph.wall, ack_timeout=5.0)
    graph.acks = False
    graph.ticks(pacer, 10)
    assert [t for t, _ in graph.sent].count(CLOCK) == 2 and [t for t, _ in graph.sent].count(UAV) == 2
    assert len(graph.sent) == 7
    graph.now += 5.01                           # no acknowledgement within ack_timeout: going on, with a warning
    assert graph.ticks(pacer, 1) == [[(CLOCK, 40 * MS)]]
    assert graph.warnings == [f"{CLOCK}: 2 messages not acknowledged within 5 s; going on"]
    graph.acks = True
    graph.finish(pacer)
    assert pacer.published == 17


def test_pacer_at_a_rate_publishes_each_message_when_its_sim_time_is_due_on_the_wall_clock():
    graph = Graph()
    pacer = ReplayPacer(paced_plan(), 0.5, graph.endpoints, graph.wall)
    assert pacer.period == 0.002 and pacer.span == pytest.approx(0.08)
    pacer.tick()                                # the start: what was logged at 0
    assert len(graph.sent) == 4
    graph.now += 0.039                          # 19.5 ms of sim time at half speed: 20 ms is not due yet
    pacer.tick()
    assert len(graph.sent) == 4
    graph.now += 0.002
    pacer.tick()
    assert graph.sent[4:] == [(CLOCK, 20 * MS), (UAV, 20 * MS), (DECK, 20 * MS)]
    graph.now += 10.0
    assert pacer.tick() and pacer.published == 17 and pacer.duration == pytest.approx(10.041)


def test_pacer_waits_for_subscribers_but_sends_the_scenario_once_its_own_topic_has_them():
    graph = Graph(subscribers=0)
    pacer = ReplayPacer(paced_plan(), 0.0, graph.endpoints, graph.wall, min_subscribers=1, wait_timeout=30.0)
    pacer.tick()
    assert graph.sent == []
    graph.subscribers[SCENARIO] = 1             # the nodes it configures may subscribe the rest only after it
    pacer.tick()
    assert graph.sent == [(SCENARIO, 0)] and pacer.started_at is None
    # it says what it waits for, with the counts, at once and then every WAIT_REPORT s
    assert len(graph.infos) == 1 and "waiting for 1 subscriber(s) on each of" in graph.infos[0]
    assert f"{UAV} 0" in graph.infos[0]
    graph.now += 5.0
    pacer.tick()
    assert len(graph.infos) == 2 and "(5 s of at most 30 s)" in graph.infos[1]
    graph.now += 25.01                          # nobody else comes within wait_timeout: it gives up
    assert pacer.tick() and pacer.started_at is None and graph.sent == [(SCENARIO, 0)]
    assert pacer.gave_up.startswith("gave up after 30 s waiting for 1 subscriber(s) on every replayed topic")
    assert f"{UAV} 0" in pacer.gave_up and graph.warnings == []


def test_pacer_reports_the_start_once_the_subscribers_it_waited_for_are_there():
    graph = Graph(subscribers=0)
    pacer = ReplayPacer(paced_plan(), 0.0, graph.endpoints, graph.wall, min_subscribers=1, wait_timeout=30.0)
    pacer.tick()
    graph.subscribers.update(dict.fromkeys(PACED, 1))
    pacer.tick()
    assert pacer.started_at == graph.now and graph.infos[-1] == "every replayed topic has 1 subscriber(s): starting"
    graph.finish(pacer)
    assert graph.sent.count((SCENARIO, 0)) == 1 and pacer.published == 17


def test_topic_names_of_the_topics_parameter():
    assert topic_names([]) == topic_names("") == topic_names(None) == ()
    assert topic_names("acls/uav_state, /clock /acls/uav_state") == ("/acls/uav_state", "/clock")
    with pytest.raises(ValueError, match="allowed: a string array of topic names"):
        topic_names([1.0])
