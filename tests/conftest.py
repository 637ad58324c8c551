"""Shared fixtures: the shipped scenarios and their flights (flown once per session), and DDS domains for ROS tests.

Markers (registered in pyproject.toml): `ros` (needs rclpy and the built workspace), `slow` (a launched graph
or many landings), `root` (network namespaces). `scripts/test.sh -m "not ros"` runs the core in seconds.
"""
from __future__ import annotations

import pytest

from acls_sim.scenario import shipped_scenario


@pytest.fixture(scope="session")
def paper():
    return shipped_scenario("paper")


@pytest.fixture(scope="session")
def paper_flights(paper):
    from acls_control.runner import fly
    return {kind: fly(paper.with_controller(kind), keep_mpc_results=True) for kind in ("lqti", "lqti+mpc")}


@pytest.fixture(scope="session")
def unsolved(paper):
    """The paper run (lqti+mpc) through the runner with an MPC that never solves (OSQP stopped after one
    iteration): the LQTI flies the final phase until the supervisor waves off."""
    from acls_control.configuration import mpc_config
    from acls_control.mpc import MpcController
    from acls_control.runner import fly
    from acls_sim.uav import UavModel

    model = UavModel()
    mpc = MpcController(model, paper.carrier_model().heave, mpc_config(paper, max_iter=1))
    return fly(paper, model=model, mpc=mpc)


@pytest.fixture(scope="session")
def window():
    """The shipped wave_off_window scenario and its runner flight (the LQTI approach leaves the vertical window)."""
    from acls_control.runner import fly

    scenario = shipped_scenario("wave_off_window")
    return scenario, fly(scenario)


@pytest.fixture
def domain_id():
    """A DDS domain id that no other test or test run on this machine holds while this test runs."""
    from harness import DomainLease

    with DomainLease() as leased:
        yield leased


@pytest.fixture
def ros(domain_id):
    """A private rclpy graph (context, executor) on the test's own domain."""
    from harness import ros_graph

    with ros_graph(domain_id) as graph:
        yield graph
