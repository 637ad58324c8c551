"""Shared fixtures: the paper scenario and its flights (flown once per session), and DDS domains for ROS tests.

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
