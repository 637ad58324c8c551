"""From a scenario's controller options to the controller cores' configurations (one mapping for runner and nodes)."""
from __future__ import annotations

from acls_sim.scenario import Scenario

from .lqti import LqtiConfig
from .mpc import MpcConfig
from .supervisor import SupervisorConfig


def mpc_config(scenario: Scenario, **overrides) -> MpcConfig:
    c = scenario.controller
    return MpcConfig(
        horizon=c.mpc_horizon, prediction_step=c.mpc_prediction_step, terminal_weight=c.mpc_terminal_weight,
        throttle_min=c.mpc_throttle_min, shrinking_horizon=c.mpc_shrinking_horizon, glide_slope=c.glide_slope,
        **overrides,
    )


def supervisor_config(scenario: Scenario) -> SupervisorConfig:
    c = scenario.controller
    return SupervisorConfig(controller=c.kind, final_phase_time_to_go=c.final_phase_time_to_go)


def lqti_config(scenario: Scenario, **overrides) -> LqtiConfig:
    return LqtiConfig(**overrides)
