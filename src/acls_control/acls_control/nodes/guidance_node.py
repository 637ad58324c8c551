"""guidance_node: the glide-slope deviation, range, line of sight and time to go from the UAV and deck states.

States that are not finite or out of range are rejected (counted in `rejected`, logged) and not answered.
"""
from __future__ import annotations

from acls_msgs.msg import DeckState, GlideSlopeGuidance, UavState
from rclpy.node import Node

from acls_control.guidance import glide_slope_guidance
from acls_sim.nodes.graph import DECK_STATE, GUIDANCE, UAV_STATE
from acls_sim.nodes.parameters import announce_parameters, declare_settings
from acls_sim.nodes.runtime import StepJoin, guarded, run_node, subscribe_scenario
from acls_sim.validation import deck_state_problem, uav_state_problem

from .convert import guidance_msg

SETTINGS = ()


class GuidanceNode(Node):
    def __init__(self, **kwargs):
        super().__init__("guidance_node", **kwargs)
        self._parameters_pub = announce_parameters(self, declare_settings(self, SETTINGS))
        self.glide_slope = None
        self.join = StepJoin(("uav", "deck"), self._on_step)
        self.join.ready = False
        self.pub = self.create_publisher(GlideSlopeGuidance, GUIDANCE.name, GUIDANCE.qos)
        self.create_subscription(UavState, UAV_STATE.name, guarded(self, uav_state_problem, lambda m: self.join.add(
            "uav", m.step, m), UAV_STATE.name), UAV_STATE.qos)
        self.create_subscription(DeckState, DECK_STATE.name, guarded(self, deck_state_problem, lambda m: self.join.add(
            "deck", m.step, m), DECK_STATE.name), DECK_STATE.qos)
        subscribe_scenario(self, self._configure)

    def _configure(self, scenario) -> None:
        self.glide_slope = scenario.controller.glide_slope
        self.join.ready = True
        self.join.flush()

    def _on_step(self, step: int, msgs: dict) -> None:
        uav, deck = msgs["uav"], msgs["deck"]
        g = glide_slope_guidance(uav.x, uav.altitude, uav.speed, deck.x, deck.heave, deck.ship_speed,
                                 self.glide_slope)
        self.pub.publish(guidance_msg(uav.header, step, g))


def main(args=None) -> int:
    return run_node(GuidanceNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
