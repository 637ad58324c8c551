"""The node graph flies the air behind the carrier exactly as the ROS-free runner does: the sim's plant meets the
same gusts (the air section rides in the scenario message), guidance and MPC the same measured mean wind."""
from __future__ import annotations

import pytest

from acls_control.launcher import run_landing
from acls_control.runner import fly
from acls_sim.scenario import shipped_scenario
from harness import DomainLease

pytestmark = pytest.mark.ros


@pytest.mark.slow
def test_the_shipped_ss5_carrier_airwake_lands_through_the_graph_exactly_as_the_runner(tmp_path):
    """ss5_carrier_airwake: 30 kt over deck, every 3.7.4 component on."""
    scenario = shipped_scenario("ss5_carrier_airwake")
    assert scenario.air is not None and scenario.air.periodic and scenario.air.random_wake
    with DomainLease() as domain_id:
        run = run_landing("ss5_carrier_airwake", single_process=True, runs_dir=tmp_path / "runs", timeout=120,
                          domain_id=domain_id)
    assert run.result == fly(scenario).result.to_dict()
    assert run.result["outcome"] == "touchdown"
