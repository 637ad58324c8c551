"""The run file's rules without ROS: the offered-QoS text rosbag2 keeps for each topic, read back and combined,
and `RunEnd`, the rule that says when a recorded run is complete (the recorder itself, in real graphs:
tests/test_recorder.py)."""
from __future__ import annotations

from acls_graph import topics
from acls_graph.recording import offered_qos_profiles, parse_offered_qos
from acls_graph.recording.run_end import END_TOPICS, RunEnd


def test_offered_qos_text_parses_back_and_combines_offers():
    for topic in topics.RUN_TOPICS:
        assert parse_offered_qos(offered_qos_profiles(topic.qos)) == topic.qos
    reliable, other = topics.Qos(5), topics.Qos(20, reliability="best_effort", durability="transient_local")
    # several publishers: what all their subscribers accept, the deepest history
    assert parse_offered_qos(offered_qos_profiles(reliable, other)) == topics.Qos(20, "best_effort", "volatile")
    # rosbag2 recording what the graph reports (format 8 numbers, history unknown, depth 0)
    graph_report = ("- history: 3\n  depth: 0\n  reliability: 1\n  durability: 1\n  deadline: {sec: 0, nsec: 0}\n"
                    "  lifespan: {sec: 0, nsec: 0}\n  liveliness: 1\n  liveliness_lease_duration: {sec: 0, nsec: 0}\n"
                    "  avoid_ros_namespace_conventions: false")
    assert parse_offered_qos(graph_report, topics.LOCK_STEP_QOS) == topics.LOCK_STEP_QOS
    assert parse_offered_qos(graph_report, topics.Qos(7)) == topics.Qos(7, durability="transient_local")
    for unreadable in ("", "[unclosed", "- {history: keep_last}", "just text"):
        assert parse_offered_qos(unreadable, topics.LATCHED_QOS) == topics.LATCHED_QOS, unreadable


def test_a_run_is_complete_when_every_lock_step_topic_is_at_its_end_or_gone():
    """RunEnd: the states one step past the result's step, the answers at it; a lagging topic holds the run
    open while its publisher is there, and not once it has left; a silent topic nobody publishes does not;
    nodes that stay up after the run (no publisher ever leaves) hold it until the end topics fall quiet."""
    dt, end_step = 0.02, 100
    ns = [round(k * dt * 1e9) for k in range(end_step + 2)]
    published = {t for t in END_TOPICS if t not in (topics.DECK_MEASUREMENT.name, topics.DECK_PREDICTION.name)}
    end = RunEnd()
    for topic in published:
        last = end_step + 1 if topic in (topics.CLOCK.name, topics.UAV_STATE.name, topics.DECK_STATE.name,
                                         topics.AIR.name, topics.SUPERVISOR_STATUS.name) else end_step
        for k in range(last + 1):
            if topic != topics.LQTI_COMMAND.name or k < 60:        # LQTI stops at 59
                end.saw(topic, ns[k])
    assert not end.complete(set())                                 # the end not known yet
    end.expect(end_step, dt, aborted=False)
    unpublished = set(END_TOPICS) - published                      # nobody publishes them: gone
    assert not end.complete(unpublished)                           # LQTI's re-sends still to come
    assert end.complete(unpublished | {topics.LQTI_COMMAND.name})  # LQTI has left
    assert end.complete(set(), quiet=True)                         # nothing has come for a while
    for k in range(60, end_step + 1):
        end.saw(topics.LQTI_COMMAND.name, ns[k])
    assert end.complete(unpublished)
    # without the supervisor's final status the run is complete only if it was aborted
    short = RunEnd()
    for topic, times in end.latest_ns.items():
        short.saw(topic, ns[end_step] if topic == topics.SUPERVISOR_STATUS.name else times)
    short.expect(end_step, dt, aborted=False)
    assert not short.complete(unpublished)
    short.expect(end_step, dt, aborted=True)
    assert short.complete(unpublished)
    # a topic with a publisher that never sent (the MPC never asked) holds the run until it leaves
    assert not end.complete(set())
