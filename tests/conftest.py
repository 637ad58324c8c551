"""Shared fixtures: the paper scenario and its two controllers' flights (flown once per session)."""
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
