"""lqti_node: the LQ tracker with integral flying the glide slope; one command per step.

Inputs that are not finite or out of range are rejected (counted in `rejected`, logged) and not answered.
The scenario's injected faults on the command are applied here (`acls_control.injection`).
"""
from __future__ import annotations

from rclpy.node import Node

from acls_control.injection import faulted_command
from acls_control.lqti import LqtiConfig, LqtiController
from acls_graph.node.parameters import announce_parameters, declare_settings
from acls_graph.node.qos import publisher
from acls_graph.node.runtime import StepJoin, guarded_subscription, run_node, subscribe_once
from acls_graph.spec import Setting
from acls_graph.topics import GUIDANCE, LQTI_COMMAND, SCENARIO, UAV_STATE
from acls_sim.faults import FaultSchedule
from acls_sim.nodes.convert import scenario_from_msg, uav_from_msg
from acls_sim.uav import UavModel
from acls_sim.validation import guidance_problem, uav_state_problem

from .convert import command_msg

_Q, _R = LqtiConfig().q, LqtiConfig().r
Q_NAMES = ("q_speed", "q_alpha", "q_theta", "q_pitch_rate", "q_deviation", "q_speed_integral",
           "q_deviation_integral")
SETTINGS = (
    *(Setting(name, float, default, 0.0, 1e6, doc="LQR state weight")
      for name, default in zip(Q_NAMES, _Q, strict=True)),
    Setting("r_throttle", float, _R[0], 1e-6, 1e6, doc="LQR input weight, per throttle fraction^2"),
    Setting("r_elevator", float, _R[1], 1e-6, 1e6, doc="LQR input weight, per rad^2"),
    Setting("anti_windup_time", float, LqtiConfig().anti_windup_time, 0.01, 100.0, unit="s",
            doc="back-calculation time constant"),
)


def lqti_config_from(params: dict) -> LqtiConfig:
    return LqtiConfig(q=tuple(params[n] for n in Q_NAMES), r=(params["r_throttle"], params["r_elevator"]),
                      anti_windup_time=params["anti_windup_time"])


class LqtiNode(Node):
    def __init__(self, **kwargs):
        super().__init__("lqti_node", **kwargs)
        params = declare_settings(self, SETTINGS)
        self.config = lqti_config_from(params)
        self._parameters_pub = announce_parameters(self, params)
        self.lqti = None
        self.join = StepJoin(("uav", "guidance"), self._on_step)
        self.join.ready = False
        self.pub = publisher(self, LQTI_COMMAND)
        guarded_subscription(self, UAV_STATE, uav_state_problem, lambda m: self.join.add("uav", m.step, m))
        guarded_subscription(self, GUIDANCE, guidance_problem, lambda m: self.join.add("guidance", m.step, m))
        subscribe_once(self, SCENARIO, lambda m: self._configure(scenario_from_msg(m)))

    def _configure(self, scenario) -> None:
        self.lqti = LqtiController(UavModel(), self.config, scenario.simulation.time_step)
        self.faults = FaultSchedule(scenario.faults, scenario.simulation.time_step)
        self.join.ready = True
        self.join.flush()

    def _on_step(self, step: int, msgs: dict) -> None:
        uav, guidance = msgs["uav"], msgs["guidance"]
        command = faulted_command(self.faults, "lqti", step,
                                  self.lqti.command(uav_from_msg(uav).perturbation, guidance.deviation))
        if command is not None:     # None: silent by an injected fault
            self.pub.publish(command_msg(uav.header, step, command, "lqti"))


def main(args=None) -> int:
    return run_node(LqtiNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
