"""The node graph: it lands the paper scenario, and a sea-state scenario on the predicted deck, exactly as the
ROS-free runner does, in one process and across processes, and its MCAP recording holds every topic with the
touchdown that was printed."""
from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from acls_bringup.launcher import LaunchError, run_landing
from acls_graph import controllers
from acls_graph.topics import (
    AIR,
    DECK_MEASUREMENT,
    DECK_PREDICTION,
    DECK_STATE,
    MPC_DIAGNOSTICS,
    PARAMETERS,
    RUN_TOPICS,
    SUPERVISOR_STATUS,
    TOUCHDOWN,
    UAV_STATE,
)
from harness import DomainLease, launched

pytestmark = pytest.mark.ros


@pytest.fixture(scope="module")
def graph_runs(tmp_path_factory):
    runs = {}
    for kind in ("lqti", "lqti+mpc"):
        with DomainLease() as domain_id:
            runs[kind] = run_landing("paper", kind, single_process=True, runs_dir=tmp_path_factory.mktemp("runs"),
                                     timeout=120, domain_id=domain_id)
    return runs


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["lqti", "lqti+mpc"])
def test_graph_in_one_process_lands_exactly_as_the_runner(graph_runs, paper_flights, kind):
    graph = graph_runs[kind].result
    core = paper_flights[kind]
    assert graph["outcome"] == "touchdown"
    # Bit-identical: the nodes call the same cores on the same float64 values, and the result the supervisor
    # node publishes reads back as the runner's.
    assert graph == core.result.to_dict()


@pytest.mark.slow
def test_paper_landing_through_the_graph_meets_the_deck(graph_runs):
    assert abs(graph_runs["lqti+mpc"].result["vertical_error"]) < 0.01
    assert abs(graph_runs["lqti"].result["vertical_error"]) > 1.0


@pytest.mark.slow
def test_each_run_gets_a_directory_of_its_own(graph_runs):
    dirs = {run.run_dir for run in graph_runs.values()}
    assert len(dirs) == 2 and all(d.is_dir() for d in dirs)
    assert all(run.mcap.is_file() for run in graph_runs.values())


@pytest.mark.slow
def test_launcher_one_process_per_node_records_a_run_rosbags_reads(tmp_path, paper_flights):
    from rosbags.highlevel import AnyReader

    with launched(tmp_path / "runs", timeout=120.0) as run:
        assert run.communicate() == 0, run.report()
        printed, stdout = run.printed, run.stdout
    assert printed["result"] == paper_flights["lqti+mpc"].result.to_dict()
    assert "one process per node" in stdout
    summary = next(line for line in stdout.splitlines() if line.startswith("touchdown"))
    assert f"vertical error {printed['result']['vertical_error']:+.4f} m" in summary
    mcap = printed["mcap"]
    assert Path(mcap).is_file() and f"recording: {mcap}" in stdout

    with AnyReader([Path(mcap)]) as reader:
        topics = {c.topic: c for c in reader.connections}
        # the topic table's and every registered kind's answers (empty channels for the kinds not flown)
        assert set(topics) == {t.name for t in controllers.run_topics()}
        for topic in RUN_TOPICS:
            assert topics[topic.name].msgtype == topic.type_name
            assert topics[topic.name].ext.offered_qos_profiles
        counts = {name: 0 for name in topics}
        results = []
        for connection, _, raw in reader.messages():
            counts[connection.topic] += 1
            if connection.topic == TOUCHDOWN.name:
                results.append(reader.deserialize(raw, connection.msgtype))
            elif connection.topic == MPC_DIAGNOSTICS.name and counts[connection.topic] == 1:
                diagnostics = reader.deserialize(raw, connection.msgtype)
                assert diagnostics.solved and len(diagnostics.predicted_altitude) == 11
    # the paper's heave is not measured (no deck measurement or prediction) and its air is still (no air);
    # every other topic carried messages
    idle = {t.name for t in controllers.run_topics()} - {t.name for t in RUN_TOPICS}
    assert idle and {name for name, n in counts.items() if n == 0} == {DECK_MEASUREMENT.name, DECK_PREDICTION.name,
                                                                        AIR.name, *idle}, counts
    assert counts[UAV_STATE.name] == printed["result"]["step"] + 2          # steps 0..touchdown step + 1
    assert len(results) == 1
    result = results[0]
    assert result.outcome_name == "touchdown"
    assert result.vertical_error == printed["result"]["vertical_error"]
    assert result.time == printed["result"]["time"]
    assert abs(result.vertical_error) < 0.01


def test_a_bad_scenario_is_refused_before_anything_starts(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\nuav: {x: 1000.0, altitude: 80.0}\n"
                   "carrier: {heave: 5.0, heave_rate: 2.0, ship_speed: 99.0}\n")
    runs = tmp_path / "runs"
    proc = subprocess.run([sys.executable, "-m", "acls_bringup.launcher", "--scenario", str(bad), "--runs-dir",
                           str(runs)], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert "carrier.ship_speed: got 99.0; allowed: a number in [0, 40] m/s" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not runs.exists()


@pytest.mark.slow
def test_sea_state_on_the_predicted_deck_lands_exactly_as_the_runner(tmp_path):
    """SS5, frigate, head seas: the sim measures the deck, deck_predictor_node predicts it, guidance and MPC
    read the prediction and never the true deck state; the landing is the runner's, bit for bit."""
    from acls_control.runner import fly
    from acls_graph.recording import read_run
    from acls_sim.scenario import shipped_scenario

    scenario = shipped_scenario("ss5_frigate")
    assert scenario.controller.deck == "predicted"
    with DomainLease() as domain_id:
        run = run_landing("ss5_frigate", single_process=True, runs_dir=tmp_path, timeout=120, domain_id=domain_id)
    assert run.result == fly(scenario).result.to_dict()
    assert run.result["outcome"] == "touchdown" and abs(run.result["vertical_error"]) < 0.2
    recording = read_run(run.mcap)
    predictions = [m for _, m in recording.messages[DECK_PREDICTION.name]]
    assert len(predictions) == len(recording.messages[UAV_STATE.name]) - 1 and all(p.converged for p in predictions)
    assert len(recording.messages[DECK_MEASUREMENT.name]) == len(recording.messages[DECK_STATE.name])


# ------------------------------------------------------------------------------------------------ controller kinds

def test_every_registered_kind_has_its_node_in_the_graph_with_its_settings(paper):
    """Each kind of the registry (the built-in ones and the example package's 'pd') gets its node in the launcher's
    graph, declaring its settings: its own node (the MPC's, for its diagnostics) or the generic controller node."""
    from acls_bringup.launcher.graph import config_parameters, controller_spec, graph_nodes
    from acls_graph import controllers

    for name, kind in controllers.kinds().items():
        flown = name if set(controllers.PHASES) <= set(kind.phases) else f"lqti+{name}"
        spec = controller_spec(name)
        assert spec in graph_nodes(paper.with_controller(flown), record=False) and spec.name == f"{name}_node"
        assert {s.name for s in kind.load_settings()} <= set(spec.settings())
    assert controller_spec("pd").hosted and controller_spec("pd_gated").hosted and not controller_spec("mpc").hosted
    assert config_parameters(controller_spec("pd_gated")) == {}     # it ships no params file: its defaults
    assert config_parameters(controller_spec("pd"))["kd"] == 0.03    # its own, in its package


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["pd", "pd+mpc"])
def test_an_outside_kind_flies_through_the_graph_exactly_as_the_runner(tmp_path, paper, controller):
    """The example package's 'pd', registered through the acls.controllers entry point and hosted by the generic
    controller node, alone and as the approach before the MPC: the graph's result is the runner's, bit for bit."""
    from acls_control.runner import fly

    with DomainLease() as domain_id:
        run = run_landing("paper", controller, single_process=True, runs_dir=tmp_path, timeout=120,
                          domain_id=domain_id)
    assert run.result == fly(paper.with_controller(controller)).result.to_dict()
    assert run.result["outcome"] == "touchdown" and run.result["controller"] == controller


def test_a_hosted_kind_with_a_status_topic_says_when_it_has_no_command_and_the_approach_kind_flies_it(
        tmp_path, paper):
    """'pd_gated' (the example package's final-phase kind that declines beyond its gate) in the generic node:
    each final step its status first, a command only when solved; the steps it declines are the LQTI's, with
    its own words as the cause, and the graph lands as the runner."""
    from acls_control.runner import fly
    from acls_graph.recording import read_run

    gated = {"pd_gated": {"gate": 7.2}}
    scenario = paper.with_controller("lqti+pd_gated")
    flight = fly(scenario, params=gated)
    with DomainLease() as domain_id:
        run = run_landing("paper", "lqti+pd_gated", single_process=True, runs_dir=tmp_path, timeout=120,
                          domain_id=domain_id, kind_params=gated)
    assert run.result == flight.result.to_dict() and run.result["outcome"] == "touchdown"
    kind = controllers.kind("pd_gated")
    messages = read_run(run.mcap).messages
    status = [m for _, m in messages[kind.status_topic.name]]
    commands = {m.step for _, m in messages[kind.command_topic.name]}
    final = flight.mode_switch_step
    assert [m.step for m in status] == list(range(final, run.result["step"] + 1))
    declined = [m.step for m in status if not m.solved]
    assert declined == list(range(final, final + len(declined))) and 0 < len(declined) < 10
    assert commands == {m.step for m in status if m.solved}
    assert status[0].status_text == "deviation +7.337 m beyond its 7.2 m gate"
    chosen = {m.step: (m.active_controller, m.reason) for _, m in messages[SUPERVISOR_STATUS.name]}
    assert chosen[final] == ("lqti", "lqti flies this step: pd_gated not solved (deviation +7.337 m beyond its "
                                     "7.2 m gate)")
    assert chosen[final + len(declined)][0] == "pd_gated"


def test_a_kinds_settings_given_to_the_launch_fly_as_the_runner_given_them_and_bad_ones_are_named(tmp_path, paper):
    """`kind_params` (a campaign arm's `params.<kind>.<setting>`) on top of the params file: the graph's landing
    is the runner's with the same params, and its recording keeps the node's parameters as flown."""
    from acls_control.runner import fly
    from acls_graph.recording import read_run

    soft = {"acls": {"glide_path_gain": 0.2, "dmc_enabled": False}}
    with DomainLease() as domain_id:
        run = run_landing("paper", "acls", single_process=True, runs_dir=tmp_path, timeout=120, domain_id=domain_id,
                          kind_params=soft)
    assert run.result == fly(paper.with_controller("acls"), params=soft).result.to_dict()
    assert run.result != fly(paper.with_controller("acls")).result.to_dict()
    recorded = [yaml.safe_load(m.data) for _, m in read_run(run.mcap).messages[PARAMETERS.name]]
    (acls_node,) = [r["parameters"] for r in recorded if r["node"] == "/acls_node"]
    assert (acls_node["glide_path_gain"], acls_node["dmc_enabled"], acls_node["path_gain"]) == (0.2, False, 4.0)
    for bad, named in [({"mpc": {"max_iter": 5}}, "kind_params: mpc does not fly acls"),
                       ({"acls": {"path_gain": 99.0}}, "acls.path_gain: got 99.0; allowed: a number in [0, 20]"),
                       ({"acls": {"gain": 1.0}}, "acls.gain: unknown setting")]:
        with pytest.raises(LaunchError, match=re.escape(named)):
            run_landing("paper", "acls", single_process=True, runs_dir=tmp_path / "bad", kind_params=bad)
    assert not (tmp_path / "bad").exists()


@pytest.mark.slow
def test_an_outside_kind_flies_in_a_process_of_its_own_exactly_as_the_runner(tmp_path, paper):
    """Across processes the generic executable `controller_node` is started for the kind (named pd_node)."""
    from acls_control.runner import fly

    with launched(tmp_path / "runs", "--controller", "pd", timeout=120.0) as run:
        assert run.communicate() == 0, run.report()
        printed = run.printed
    assert printed["result"] == fly(paper.with_controller("pd")).result.to_dict()


@pytest.mark.slow
@pytest.mark.parametrize("scenario_name", ["paper", "ss5_carrier"])
def test_the_acls_baseline_flies_through_the_graph_exactly_as_the_runner(tmp_path, scenario_name):
    """The field's baseline (kind 'acls', hosted by the generic controller node with its params file) on the
    paper's heaving deck and on SS5 from the carrier's predicted deck: the graph's result is the runner's."""
    from acls_control.runner import fly
    from acls_sim.scenario import shipped_scenario

    with DomainLease() as domain_id:
        run = run_landing(scenario_name, "acls", single_process=True, runs_dir=tmp_path, timeout=120,
                          domain_id=domain_id)
    assert run.result == fly(shipped_scenario(scenario_name).with_controller("acls")).result.to_dict()
    assert run.result["outcome"] == "touchdown" and run.result["controller"] == "acls"
    # the recording holds the kind's own answers, one a step to the result's (the registry's topics recorded)
    from acls_graph.recording import read_run

    commands = read_run(run.mcap).messages[controllers.kinds()["acls"].command_topic.name]
    assert [m.step for _, m in commands] == list(range(run.result["step"] + 1))
