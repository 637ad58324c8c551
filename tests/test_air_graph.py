"""The node graph flies the air behind the carrier exactly as the ROS-free runner does: the sim's plant meets the
same gusts (the air section rides in the scenario message), guidance and MPC the same measured mean wind; the
sim publishes the air at the UAV with each state (/acls/air), recorded."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from acls_bringup.launcher import run_landing
from acls_control.runner import fly
from acls_graph import topics
from acls_graph.recording import read_run
from acls_report import build_report
from acls_sim.air import COMPONENTS
from acls_sim.plant import Plant
from acls_sim.scenario import resolve_scenario
from harness import DomainLease

pytestmark = pytest.mark.ros


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["lqti", "acls"])
def test_a_kind_feeding_the_burble_forward_lands_through_the_graph_exactly_as_the_runner(tmp_path, kind):
    """The LQTI's and the baseline's node make their burble knowledge from the scenario they are sent and their
    own parameter, as the runner's cores do from the scenario and params."""
    scenario = resolve_scenario("ss5_carrier_airwake").with_controller(kind)
    fed = {kind: {"burble_feed_forward": True}}
    with DomainLease() as domain_id:
        run = run_landing("ss5_carrier_airwake", kind, single_process=True, runs_dir=tmp_path, timeout=120,
                          domain_id=domain_id, kind_params=fed)
    assert run.result == fly(scenario, params=fed).result.to_dict()
    assert run.result != fly(scenario).result.to_dict()


@pytest.mark.slow
@pytest.mark.parametrize("feed_forward", [False, True], ids=["shipped", "burble fed forward"])
def test_the_shipped_ss5_carrier_airwake_lands_through_the_graph_exactly_as_the_runner(tmp_path, feed_forward):
    """ss5_carrier_airwake: 30 kt over deck, every 3.7.4 component on; and with the MPC feeding the burble forward
    (the MPC node makes its knowledge from the scenario it is sent, as the runner does)."""
    reference = "ss5_carrier_airwake"
    if feed_forward:
        reference = str(tmp_path / "fed_forward.yaml")
        Path(reference).write_text("base: ss5_carrier_airwake\ncontroller:\n  mpc_burble_feed_forward: true\n")
    scenario = resolve_scenario(reference)
    assert scenario.air is not None and scenario.air.periodic and scenario.air.random_wake
    assert scenario.controller.mpc_burble_feed_forward is feed_forward
    with DomainLease() as domain_id:
        run = run_landing(reference, single_process=True, runs_dir=tmp_path / "runs", timeout=120,
                          domain_id=domain_id)
    assert run.result == fly(scenario).result.to_dict()
    assert run.result["outcome"] == "touchdown"
    # the air the sim published with each state is the ROS-free plant's, flown with the recorded inputs
    recording = read_run(run.mcap)
    states = [m for _, m in recording.messages[topics.UAV_STATE.name]]
    airs = [m for _, m in recording.messages[topics.AIR.name]]
    assert [a.step for a in airs] == [s.step for s in states] == list(range(len(states)))
    plant = Plant(scenario)
    for state, air in zip(states, airs, strict=True):
        if state.step > 0:
            plant.advance(np.array([state.throttle, state.elevator]))
        gust = plant.gust
        assert (air.u, air.w, air.range) == (gust.u, gust.w, gust.range), state.step
        assert tuple(getattr(air, f"u_{c}") for c in COMPONENTS) == gust.u_parts
        assert tuple(getattr(air, f"w_{c}") for c in COMPONENTS) == gust.w_parts
        assert (air.wind_over_deck, air.mean_wind) == (scenario.air.wind_over_deck, plant.disturbance.mean_wind)
    assert any(a.u_burble != 0.0 for a in airs) and any(a.w_random_wake != 0.0 for a in airs)
    report = build_report([run.mcap], tmp_path / "report")          # the run report draws it against range
    assert "air_1.png" in report.figures and (tmp_path / "report" / "air_1.png").stat().st_size > 10_000
    assert "The air at the UAV" in report.index.read_text()
