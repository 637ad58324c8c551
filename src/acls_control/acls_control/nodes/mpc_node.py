"""mpc_node: the landing MPC in the final phase; diagnostics every step it runs, a command only when solved.

Inputs that are not finite or out of range are rejected (counted in `rejected`, logged) and not answered.
The scenario's injected faults on the MPC are applied here (`acls_control.injection`): an injected
solver_fail is reported in the diagnostics (solved false, status text 'injected solver_fail').
The MPC keeps a node of its own (its registry entry names it): its diagnostics are output no other kind has.
On a ship with controller.ramp_guard on it keeps the hook above the ramp (`acls_control.ramp_constraint`):
on a predicted deck its ramp channel is fed every step's deck measurement, as the runner's is.
"""
from __future__ import annotations

import functools

from rclpy.node import Node

from acls_control.configuration import ramp_config, supervisor_config
from acls_control.controllers import MPC_SETTINGS, ControlView, make_core
from acls_control.deck_knowledge import feed, oracle_forecast, predictor_config
from acls_control.injection import faulted_answer
from acls_control.ramp_knowledge import RampListener
from acls_control.supervisor import in_final_phase
from acls_graph.node.parameters import announce_parameters, declare_settings
from acls_graph.node.qos import publisher
from acls_graph.node.runtime import StepJoin, guarded_subscription, note_until_first_step, run_node, subscribe_once
from acls_graph.topics import DECK_MEASUREMENT, GUIDANCE, MPC_COMMAND, MPC_DIAGNOSTICS, SCENARIO, UAV_STATE
from acls_sim.faults import FaultSchedule
from acls_sim.nodes.convert import applied_from_msg, deck_from_msg, samples_from_msg, scenario_from_msg, uav_from_msg
from acls_sim.sea_deck import SeaTrack
from acls_sim.uav import UavModel
from acls_sim.validation import deck_measurement_problem, guidance_problem, uav_state_problem

from .convert import command_msg, diagnostics_msg, guidance_from_msg
from .deck_input import prediction_estimate, subscribe_deck

SETTINGS = MPC_SETTINGS


class MpcNode(Node):
    def __init__(self, **kwargs):
        super().__init__("mpc_node", **kwargs)
        self.params = declare_settings(self, SETTINGS)
        self._parameters_pub = announce_parameters(self, self.params)
        self.mpc = self.ramp = None
        self.join = StepJoin(("uav", "deck", "guidance"), self._on_step)
        self.join.ready = False
        note_until_first_step(self, self.join)
        self.command_pub = publisher(self, MPC_COMMAND)
        self.diagnostics_pub = publisher(self, MPC_DIAGNOSTICS)
        for name, topic, check in (("uav", UAV_STATE, uav_state_problem), ("guidance", GUIDANCE, guidance_problem)):
            guarded_subscription(self, topic, check, lambda m, n=name: self.join.add(n, m.step, m))
        subscribe_once(self, SCENARIO, lambda m: self._configure(scenario_from_msg(m)))

    def _configure(self, scenario) -> None:
        self.supervisor_config = supervisor_config(scenario)
        self.mpc = make_core("mpc", scenario, UavModel(), self.params)
        self.time_step, self.oracle = scenario.simulation.time_step, scenario.controller.deck == "oracle"
        sea = scenario.sea_deck()
        self.sea = None if sea is None else SeaTrack(sea, self.time_step)
        self.forecast_config = predictor_config(scenario)
        self.faults = FaultSchedule(scenario.faults, self.time_step)
        subscribe_deck(self, scenario, self.join)
        self.ramp = None if ramp_config(scenario) is None else RampListener(scenario, self.sea)
        if self.ramp is not None and self.ramp.predictor is not None:
            # every step's samples to the ramp channel, in step order, even a step the MPC never answers (a
            # silent guidance's); each answer waits for its step's samples
            self.join.names = (*self.join.names, "measurement")
            measurements = StepJoin(("measurement",), lambda _, msgs: feed(self.ramp,
                                                                            samples_from_msg(msgs["measurement"])))

            def on_measurement(msg) -> None:
                measurements.add("measurement", msg.step, msg)
                self.join.add("measurement", msg.step, msg)

            guarded_subscription(self, DECK_MEASUREMENT, deck_measurement_problem, on_measurement)
        self.join.ready = True
        self.join.flush()

    def _on_step(self, step: int, msgs: dict) -> None:
        uav, deck, guidance = msgs["uav"], msgs["deck"], msgs["guidance"]
        if not in_final_phase(guidance.time_to_go, self.supervisor_config):
            return
        view = ControlView(step, step * self.time_step, uav_from_msg(uav), applied_from_msg(uav),
                           guidance_from_msg(guidance))
        if self.oracle:       # the paper's heave model, or the sea's true future
            view.deck = deck_from_msg(deck)
            view.forecast = None if self.sea is None else oracle_forecast(self.sea, step, self.forecast_config)
        else:
            view.estimate = prediction_estimate(deck)
        if self.ramp is not None:
            view.ramp = functools.partial(self.ramp.forecast, step)
        answer = faulted_answer(self.faults, "mpc", step, self.mpc.answer(view))
        if answer is None:          # silent by an injected fault: no diagnostics, no command
            return
        if answer.command is not None:
            self.command_pub.publish(command_msg(uav.header, step, answer.command, "mpc"))
        self.diagnostics_pub.publish(diagnostics_msg(uav.header, step, answer.detail))


def main(args=None) -> int:
    return run_node(MpcNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
