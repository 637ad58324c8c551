"""guidance_node: the glide-slope deviation, range, line of sight and time to go from the UAV state and the deck.

The deck is the true deck state (oracle) or the deck predictor's answer (predicted); the glide slope is
anchored at the deck's height now (heaving) or its slowly varying mean (stabilised), as the scenario says.

States that are not finite or out of range are rejected (counted in `rejected`, logged) and not answered.
The scenario's injected faults on the guidance are applied here (`acls_control.injection`).
"""
from __future__ import annotations

from rclpy.node import Node

from acls_control.configuration import measured_mean_wind
from acls_control.guidance import glide_slope_guidance
from acls_control.injection import faulted_guidance
from acls_graph.node.parameters import announce_parameters, declare_settings
from acls_graph.node.qos import publisher
from acls_graph.node.runtime import StepJoin, guarded_subscription, note_until_first_step, run_node, subscribe_once
from acls_graph.topics import GUIDANCE, SCENARIO, UAV_STATE
from acls_sim.faults import FaultSchedule
from acls_sim.nodes.convert import scenario_from_msg
from acls_sim.validation import uav_state_problem

from .convert import guidance_msg
from .deck_input import oracle_estimate, prediction_estimate, subscribe_deck

SETTINGS = ()


class GuidanceNode(Node):
    def __init__(self, **kwargs):
        super().__init__("guidance_node", **kwargs)
        self._parameters_pub = announce_parameters(self, declare_settings(self, SETTINGS))
        self.glide_slope = None
        self.join = StepJoin(("uav", "deck"), self._on_step)
        self.join.ready = False
        note_until_first_step(self, self.join)
        self.pub = publisher(self, GUIDANCE)
        guarded_subscription(self, UAV_STATE, uav_state_problem, lambda m: self.join.add("uav", m.step, m))
        subscribe_once(self, SCENARIO, lambda m: self._configure(scenario_from_msg(m)))

    def _configure(self, scenario) -> None:
        c = scenario.controller
        self.glide_slope, self.reference, self.oracle = c.glide_slope, c.glide_slope_reference, c.deck == "oracle"
        self.wind = measured_mean_wind(scenario)
        self.faults = FaultSchedule(scenario.faults, scenario.simulation.time_step)
        subscribe_deck(self, scenario, self.join)
        self.join.ready = True
        self.join.flush()

    def _on_step(self, step: int, msgs: dict) -> None:
        uav, deck = msgs["uav"], msgs["deck"]
        if self.oracle:
            estimate = oracle_estimate(deck)
            height = estimate.glide_slope_height(self.reference, deck.heave)
        else:
            estimate = prediction_estimate(deck)
            height = estimate.glide_slope_height(self.reference)
        g = faulted_guidance(self.faults, step, glide_slope_guidance(uav.x, uav.altitude, uav.speed, estimate.x,
                                                                     height, estimate.ship_speed, self.glide_slope,
                                                                     self.wind))
        if g is not None:       # None: silent by an injected fault
            self.pub.publish(guidance_msg(uav.header, step, g))


def main(args=None) -> int:
    return run_node(GuidanceNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
