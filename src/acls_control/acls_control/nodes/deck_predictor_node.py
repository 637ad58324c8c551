"""deck_predictor_node: the deck predicted from its measurement alone, every step, for guidance, MPC and supervisor.

Each step's DeckMeasurement carries the samples that arrived during the step (the first one the measured
history before the approach); they go to the predictor core in order, and the step is answered with the
forecast on the MPC's grid, the slowly varying mean height and whether the prediction has converged. A
sample that is not finite is refused and counted by the core (`rejected_samples`), never used.
"""
from __future__ import annotations

from rclpy.node import Node

from acls_control.deck_knowledge import feed, predicted_estimate, predictor_config
from acls_control.deck_predictor import DeckPredictor
from acls_graph.node.parameters import announce_parameters, declare_settings
from acls_graph.node.qos import publisher
from acls_graph.node.runtime import StepJoin, guarded_subscription, note_until_first_step, run_node, subscribe_once
from acls_graph.topics import DECK_MEASUREMENT, DECK_PREDICTION, SCENARIO
from acls_sim.nodes.convert import samples_from_msg, scenario_from_msg
from acls_sim.validation import deck_measurement_problem

from .convert import prediction_msg

SETTINGS = ()


class DeckPredictorNode(Node):
    def __init__(self, **kwargs):
        super().__init__("deck_predictor_node", **kwargs)
        self._parameters_pub = announce_parameters(self, declare_settings(self, SETTINGS))
        self.predictor: DeckPredictor | None = None
        self.join = StepJoin(("measurement",), self._on_step)
        self.join.ready = False
        note_until_first_step(self, self.join)
        self.pub = publisher(self, DECK_PREDICTION)
        guarded_subscription(self, DECK_MEASUREMENT, deck_measurement_problem,
                             lambda m: self.join.add("measurement", m.step, m))
        subscribe_once(self, SCENARIO, lambda m: self._configure(scenario_from_msg(m)))

    def _configure(self, scenario) -> None:
        self.predictor = DeckPredictor(predictor_config(scenario))
        self.time_step = scenario.simulation.time_step
        self.join.ready = True
        self.join.flush()

    def _on_step(self, step: int, msgs: dict) -> None:
        msg = msgs["measurement"]
        feed(self.predictor, samples_from_msg(msg))
        estimate = predicted_estimate(self.predictor, step * self.time_step, msg.x, msg.ship_speed)
        self.pub.publish(prediction_msg(msg.header, step, estimate, self.predictor.rejected))


def main(args=None) -> int:
    return run_node(DeckPredictorNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
