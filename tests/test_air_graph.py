"""The node graph flies the air behind the carrier exactly as the ROS-free runner does: the sim's plant meets the
same gusts (the air section rides in the scenario message), guidance and MPC the same measured mean wind."""
from __future__ import annotations

from pathlib import Path

import pytest

from acls_control.launcher import run_landing
from acls_control.runner import fly
from acls_sim.scenario import resolve_scenario
from harness import DomainLease

pytestmark = pytest.mark.ros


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
