"""controller_node: hosts any registered controller kind's core (`acls_graph.controllers`); one answer per step.

The kind is the parameter `kind` (or the launcher's constructor argument); the node is named `<kind>_node`,
declares the kind's settings as its parameters and answers each step it flies on the kind's command topic:
every step for the approach kind, the final phase only for a final kind. A kind with a status topic
(`acls_graph.topics.controller_status`) says each step whether its command follows (`ControllerStatus`), and
sends the command only then. It reads the UAV state and the
guidance and, for a kind that reads the deck, the true deck (oracle) or the deck prediction. Inputs that are
not finite or out of range are rejected (counted in `rejected`, logged) and not answered. The scenario's
injected faults on the kind's output are applied here (`acls_control.injection`), as the runner applies them.
"""
from __future__ import annotations

from rclpy.node import Node

from acls_control.configuration import supervisor_config
from acls_control.controllers import ControlView, as_sent, make_core
from acls_control.deck_knowledge import oracle_forecast, predictor_config
from acls_control.injection import faulted_answer
from acls_control.supervisor import in_final_phase
from acls_graph import controllers
from acls_graph.node.parameters import ParameterError, announce_parameters, declare_settings
from acls_graph.node.qos import publisher
from acls_graph.node.runtime import StepJoin, guarded_subscription, note_until_first_step, run_node, subscribe_once
from acls_graph.spec import Setting
from acls_graph.topics import GUIDANCE, SCENARIO, UAV_STATE
from acls_sim.faults import FaultSchedule
from acls_sim.nodes.convert import applied_from_msg, deck_from_msg, scenario_from_msg, uav_from_msg
from acls_sim.sea_deck import SeaTrack
from acls_sim.uav import UavModel
from acls_sim.validation import guidance_problem, uav_state_problem

from .convert import command_msg, controller_status_msg, guidance_from_msg
from .deck_input import prediction_estimate, subscribe_deck

KIND = Setting("kind", str, "", doc="the registered controller kind the node hosts (acls_graph.controllers)")
SETTINGS = (KIND,)       # and the hosted kind's own settings


class ControllerNode(Node):
    def __init__(self, kind: str | None = None, **kwargs):
        super().__init__(f"{kind}_node" if kind else "controller_node", **kwargs)
        # declared alone first: which settings follow depends on it
        name = self.declare_parameter(KIND.name, kind or KIND.default).value or kind
        if name not in controllers.kinds():
            raise ParameterError(f"{self.get_name()}: parameter kind: got {name!r}; allowed: one of "
                                 + ", ".join(controllers.kinds()))
        self.kind = controllers.kind(name)
        self.params = declare_settings(self, self.kind.load_settings())
        self._parameters_pub = announce_parameters(self, {"kind": name, **self.params})
        self.core = None
        self.join = StepJoin(("uav", "guidance", *(("deck",) if self.kind.reads_deck else ())), self._on_step)
        self.join.ready = False
        note_until_first_step(self, self.join)
        self.pub = publisher(self, self.kind.command_topic)
        self.status_pub = None if self.kind.status_topic is None else publisher(self, self.kind.status_topic)
        for input_name, topic, check in (("uav", UAV_STATE, uav_state_problem),
                                         ("guidance", GUIDANCE, guidance_problem)):
            guarded_subscription(self, topic, check, lambda m, n=input_name: self.join.add(n, m.step, m))
        subscribe_once(self, SCENARIO, lambda m: self._configure(scenario_from_msg(m)))

    def _configure(self, scenario) -> None:
        self.core = make_core(self.kind, scenario, UavModel(), self.params)
        self.time_step, self.oracle = scenario.simulation.time_step, scenario.controller.deck == "oracle"
        supervisor = supervisor_config(scenario)
        phases = supervisor.phases
        # a final kind answers the final phase only; the approach kind every step (it is the fallback)
        self.final_only = self.kind.name == phases.final and phases.has_final_kind
        self.supervisor_config = supervisor
        sea = scenario.sea_deck()
        self.sea = None if sea is None else SeaTrack(sea, self.time_step)
        self.forecast_config = predictor_config(scenario)
        self.faults = FaultSchedule(scenario.faults, self.time_step)
        if self.kind.reads_deck:
            subscribe_deck(self, scenario, self.join)
        self.join.ready = True
        self.join.flush()

    def _on_step(self, step: int, msgs: dict) -> None:
        uav, guidance = msgs["uav"], msgs["guidance"]
        if self.final_only and not in_final_phase(guidance.time_to_go, self.supervisor_config):
            return
        view = ControlView(step, step * self.time_step, uav_from_msg(uav), applied_from_msg(uav),
                           guidance_from_msg(guidance))
        if self.kind.reads_deck and self.oracle:       # the paper's heave model, or the sea's true future
            view.deck = deck_from_msg(msgs["deck"])
            view.forecast = None if self.sea is None else oracle_forecast(self.sea, step, self.forecast_config)
        elif self.kind.reads_deck:
            view.estimate = prediction_estimate(msgs["deck"])
        answer = faulted_answer(self.faults, self.kind.name, step, as_sent(self.kind, self.core.answer(view)))
        if answer is None:     # silent by an injected fault
            return
        if self.status_pub is not None:
            solved = answer.command is not None
            self.status_pub.publish(controller_status_msg(uav.header, step, solved, answer.status_text))
            if not solved:
                return
        self.pub.publish(command_msg(uav.header, step, answer.command, self.kind.name))


def main(args=None) -> int:
    return run_node(ControllerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
