"""The node graph flies the air behind the carrier exactly as the ROS-free runner does: the sim's plant meets the
same gusts (the air section rides in the scenario message), guidance and MPC the same measured mean wind."""
from __future__ import annotations

import pytest
import yaml

from acls_control.launcher import run_landing
from acls_control.runner import fly
from acls_sim.scenario import scenario_from_dict, shipped_scenario
from harness import DomainLease

pytestmark = pytest.mark.ros


@pytest.mark.slow
def test_the_ss5_carrier_in_a_30_kt_airwake_lands_through_the_graph_exactly_as_the_runner(tmp_path):
    section = {"free_air": True, "burble": True, "periodic": True, "random_wake": True, "dryden": "light",
               "seed": 3}
    data = {**shipped_scenario("ss5_carrier").to_dict(), "name": "ss5_carrier_airwake_test", "air": section}
    path = tmp_path / "ss5_carrier_airwake_test.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    with DomainLease() as domain_id:
        run = run_landing(str(path), single_process=True, runs_dir=tmp_path / "runs", timeout=120,
                          domain_id=domain_id)
    assert run.result == fly(scenario_from_dict(data)).result.to_dict()
    assert run.result["outcome"] == "touchdown"
