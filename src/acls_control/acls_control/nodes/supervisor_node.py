"""supervisor_node: picks the command on time to go, forwards it to the sim, publishes its status and the result.

For step k it waits for the UAV and deck states and the answers to them (the
guidance, the approach kind's command, the deck prediction when the deck is
predicted, the final kind's answer in the final phase: for the MPC its
diagnostics and command). It listens to every registered kind's topics
(`acls_graph.controllers`). Which answers a step waits
for, which count as missing and why (lost, rejected, silent by injection, late
in real time), and when the step is decided is `acls_control.step_answers` (see
there); the decision and the run's end are `acls_control.supervisor.RunSupervisor`,
the runner's too. This node declares the settings, converts the messages,
watches each sender's liveliness (`acls_graph.node.qos.LivelinessWatch`: no
assertion for `liveliness_lease` wall seconds, or it left the graph, is a loss),
logs, and publishes the commands, the status and, once the run has ended, the
result; after that it answers nothing.
"""
from __future__ import annotations

from acls_msgs.msg import SupervisorStatus
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.task import Future

from acls_control.configuration import supervisor_config
from acls_control.step_answers import Back, Decided, Ended, Lost, Rejected, StepAnswers, sender_of, status_name
from acls_control.supervisor import RunSupervisor
from acls_graph import controllers
from acls_graph.causes import missing
from acls_graph.node.domain import node_frame
from acls_graph.node.parameters import (
    LIVELINESS_LEASE,
    LOCK_STEP,
    announce_parameters,
    declare_settings,
    liveliness_lease,
)
from acls_graph.node.qos import LivelinessWatch, publisher
from acls_graph.node.runtime import guarded_subscription, run_node, stamp_of_time, subscribe_once
from acls_graph.spec import Setting
from acls_graph.topics import (
    COMMAND,
    DECK_PREDICTION,
    DECK_STATE,
    GUIDANCE,
    SCENARIO,
    SUPERVISOR_STATUS,
    TOUCHDOWN,
    UAV_STATE,
)
from acls_sim.faults import FaultSchedule
from acls_sim.nodes.convert import result_msg, scenario_from_msg
from acls_sim.validation import (
    command_problem,
    deck_prediction_problem,
    deck_state_problem,
    guidance_problem,
    uav_state_problem,
)

from .convert import (
    STATUS_ANSWERS,
    command_from_msg,
    command_msg,
    deck_answer,
    guidance_from_msg,
    prediction_answer,
    status_msg,
    uav_answer,
)

SETTINGS = (
    LOCK_STEP,
    LIVELINESS_LEASE,
    Setting("real_time_answer_timeout", float, 0.1, 0.001, 60.0, unit="s",
            doc="real time only: wall time after a step's states within which its answers must come (one not in "
                "by then, or when the next step's states are, is missing); lock-step waits for live nodes instead"),
)


def inputs() -> tuple:
    """Input name, topic, check, its value for the core, whether its sender is judged on it: the states, the
    guidance and every registered kind's answers (a rejected state is not handed on: the step waits for states)."""
    table = [("uav", UAV_STATE, uav_state_problem, uav_answer, False),
             ("deck", DECK_STATE, deck_state_problem, deck_answer, False),
             ("guidance", GUIDANCE, guidance_problem, guidance_from_msg, True)]
    for kind in controllers.kinds().values():
        table.append((kind.name, kind.command_topic, command_problem, command_from_msg, kind.status_topic is None))
        if kind.status_topic is not None:
            table.append((status_name(kind), kind.status_topic, lambda m: None,
                          STATUS_ANSWERS[kind.status_topic.type_name], True))
    return tuple(table)


class SupervisorNode(Node):
    def __init__(self, **kwargs):
        super().__init__("supervisor_node", **kwargs)
        params = declare_settings(self, SETTINGS)
        self.lock_step = params["lock_step"]
        self.answer_timeout = params["real_time_answer_timeout"]
        self.lease = liveliness_lease(self, params["liveliness_lease"])
        self._parameters_pub = announce_parameters(self, params)
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.answers = StepAnswers(self.lock_step, self.answer_timeout, self._now)
        self.result = None                   # the TouchdownResult message once the run has ended
        self.finished = Future()    # done with the result: lets an executor spin until the run ends
        self.command_pub = publisher(self, COMMAND)
        self.status_pub = publisher(self, SUPERVISOR_STATUS)
        self.result_pub = publisher(self, TOUCHDOWN)
        for name, topic, check, answer, judged in inputs():
            self._subscribe(name, topic, check, answer, judged)
        if self.lock_step:
            self.create_timer(1.0, self._log_stall, clock=self._wall)
        else:
            self.create_timer(min(0.05, self.answer_timeout / 2), lambda: self._emit(self.answers.give_up_late()),
                              clock=self._wall)
        subscribe_once(self, SCENARIO, lambda m: self._configure(scenario_from_msg(m)))

    def _subscribe(self, name: str, topic, check, answer, judged: bool) -> None:
        """A rejected answer is handed on as such (the step does not wait for it); a sender's liveliness is
        judged on one of its topics."""
        sender = sender_of(name)
        watch = (LivelinessWatch(self.lease, lambda how: self._emit(self.answers.lose(sender, how)),
                                 lambda: self._emit(self.answers.back(sender)))
                 if judged else None)
        on_rejected = (None if name in ("uav", "deck")
                       else lambda m, problem: self._emit(self.answers.add(name, m.step, Rejected(problem))))
        guarded_subscription(self, topic, check, lambda m: self._emit(self.answers.add(name, m.step, answer(m))),
                             on_rejected=on_rejected, liveliness=watch)

    def _configure(self, scenario) -> None:
        run = RunSupervisor(supervisor_config(scenario), scenario.simulation.time_step, scenario.simulation.max_time)
        predicted = scenario.controller.deck == "predicted"
        if predicted:          # the final phase waits for a converged deck prediction
            self._subscribe("prediction", DECK_PREDICTION, deck_prediction_problem, prediction_answer, True)
        self._emit(self.answers.configure(run, predicted, FaultSchedule(scenario.faults, run.time_step)))

    def _now(self) -> float:
        return self._wall.now().nanoseconds * 1e-9

    def _log_stall(self) -> None:
        stall = self.answers.stall()
        if stall is not None:
            self.get_logger().info(
                f"step {stall.step}: waiting {stall.waited:.0f} s for {', '.join(stall.awaited) or 'the states'} "
                f"(lock-step waits for live nodes; one is lost only when its liveliness lapses, lease "
                + ("unlimited" if self.lease is None else f"{self.lease:g} s") + ")")

    def _emit(self, events) -> None:
        for event in events:
            if isinstance(event, Decided):
                self.command_pub.publish(command_msg(event.tag, event.step, event.decision.command,
                                                     event.decision.controller))
                self.status_pub.publish(status_msg(event.tag, event.step, event.decision, event.time_to_go))
            elif isinstance(event, Ended):
                self._declare(event)
            elif isinstance(event, Lost):
                self.get_logger().warning(f"{missing(event.sender, event.cause)}: its answers count as missing "
                                          f"from step {event.step}")
            elif isinstance(event, Back):
                self.get_logger().warning(f"{event.sender} back (liveliness regained while step {event.waited} was "
                                          f"waited for): expected again from step {event.until}")

    def _declare(self, ended: Ended) -> None:
        """Publish the final status (answering the state of the step) and the run's result; nothing after it.

        The result is stamped at the touchdown instant, or else at the state that ended the run.
        """
        state_header, step, result = ended.tag, ended.step, ended.result
        status = SupervisorStatus(header=state_header, step=step, mode=int(ended.mode), mode_name=result.outcome,
                                  reason=result.reason, transition_step=step, fallback_count=ended.fallback_count,
                                  active_controller="none", time_to_go=float("nan"))
        stamp = state_header.stamp if ended.touchdown_time is None else stamp_of_time(ended.touchdown_time)
        self.result = result_msg(type(state_header)(stamp=stamp, frame_id=node_frame(self)), result)
        self.status_pub.publish(status)
        self.result_pub.publish(self.result)
        self.finished.set_result(self.result)
        self.get_logger().info(f"{result.outcome}: {result.reason}")


def main(args=None) -> int:
    return run_node(SupervisorNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
