"""The controller cores behind the registry of kinds (`acls_graph.controllers`): the protocol every core keeps,
the view of a step it reads, and the built-in kinds' factories and settings.

A kind's factory makes its core once per run, `factory(scenario, model, params)` (params: the values of the
kind's settings, from its params file or their defaults), and the core is asked once for each step it flies:
`answer(view)` with the step's `ControlView` gives an `Answer`, a command (absolute [throttle, elevator]) or
None with a status text saying why not. The runner and the controller node build the same view from the same
values, so a core flies the same in both. ROS-free.
"""
from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from acls_graph.controllers import ControllerKind, kind
from acls_graph.spec import Setting, check_section
from acls_sim.deck import DeckState
from acls_sim.scenario import Scenario
from acls_sim.uav import UavModel, UavState

from .acls_baseline import AclsController, acls_config
from .burble_knowledge import BurbleKnowledge
from .configuration import known_burble, mpc_config, ramp_config
from .deck_forecast import DeckForecast
from .deck_knowledge import DeckEstimate, mpc_input_from_estimate
from .guidance import Guidance
from .lqti import LqtiConfig, LqtiController
from .mpc import MpcConfig, MpcController, mpc_input
from .ramp_constraint import RampGuardedMpc


@dataclass(slots=True)   # made every control step: not frozen (a frozen __init__ costs 3x)
class ControlView:
    """What a core reads at one step."""

    step: int
    time: float                          # s, sim time
    uav: UavState
    applied: np.ndarray                  # the command flown at the step before (absolute)
    guidance: Guidance
    # kinds that read the deck only: the true deck state on an oracle deck (with the sea's true future as
    # `forecast`; None on the paper's heave model), the deck prediction (`estimate`) on a predicted one
    deck: DeckState | None = None
    forecast: DeckForecast | None = None
    estimate: DeckEstimate | None = None
    # kinds that read the ramp, on a ship with controller.ramp_guard on: the ramp's forecast (true or predicted),
    # computed when asked (`ramp_constraint.RampSource`: the MPC asks only while the crossing is in its horizon)
    ramp: Callable[[], DeckForecast | None] | None = None


@dataclass(slots=True)   # made every control step: not frozen (a frozen __init__ costs 3x)
class Answer:
    command: np.ndarray | None           # None: no command this step, `status_text` says why
    status_text: str = ""
    detail: Any = None                   # kind-specific output (the MPC's MpcResult)


class ControllerCore(Protocol):
    def answer(self, view: ControlView) -> Answer: ...


NO_COMMAND = np.array((np.nan, np.nan))


def as_sent(k: ControllerKind, answer: Answer) -> Answer:
    """The answer as the kind's node sends it: a kind without a status topic cannot say that it has no
    command, so it sends one that is not finite, which its receivers reject (naming the step's problem)."""
    if answer.command is None and k.status_topic is None:
        return Answer(NO_COMMAND.copy(), answer.status_text, answer.detail)
    return answer


def make_core(kind_or_name: ControllerKind | str, scenario: Scenario, model: UavModel,
              params: Mapping[str, Any] | None = None) -> ControllerCore:
    """The kind's core for the run, with `params` checked against its settings as its node checks its parameters
    (missing ones: the defaults; an unknown, out-of-range or mistyped one: a SpecError naming `kind.setting` and
    what is allowed), so the runner refuses what the graph refuses."""
    k = kind(kind_or_name) if isinstance(kind_or_name, str) else kind_or_name
    return k.load_core()(scenario, model, check_section(k.load_settings(), params, prefix=f"{k.name}."))


# ------------------------------------------------------------------ lqti

_Q, _R = LqtiConfig().q, LqtiConfig().r
Q_NAMES = ("q_speed", "q_alpha", "q_theta", "q_pitch_rate", "q_deviation", "q_speed_integral",
           "q_deviation_integral")
LQTI_SETTINGS = (
    *(Setting(name, float, default, 0.0, 1e6, doc="LQR state weight")
      for name, default in zip(Q_NAMES, _Q, strict=True)),
    Setting("r_throttle", float, _R[0], 1e-6, 1e6, doc="LQR input weight, per throttle fraction^2"),
    Setting("r_elevator", float, _R[1], 1e-6, 1e6, doc="LQR input weight, per rad^2"),
    Setting("anti_windup_time", float, LqtiConfig().anti_windup_time, 0.01, 100.0, unit="s",
            doc="back-calculation time constant"),
    Setting("burble_feed_forward", bool, False,
            doc="fly the law about the trim that holds speed and path in the steady burble at the UAV's range "
                "(MIL-F-8785C 3.7.4.2, from the measured wind over deck; nothing without air.burble on); never "
                "the gusts"),
)


def lqti_config_from(params: Mapping[str, Any]) -> LqtiConfig:
    return LqtiConfig(q=tuple(params[n] for n in Q_NAMES), r=(params["r_throttle"], params["r_elevator"]),
                      anti_windup_time=params["anti_windup_time"])


class LqtiCore:
    """The LQ tracker with integral on the glide-slope deviation; with `burble`, its steady gust at the UAV's
    range fed forward (`LqtiController.command`'s gust)."""

    def __init__(self, controller: LqtiController, burble: BurbleKnowledge | None = None):
        self.controller = controller
        self.burble = burble

    def answer(self, view: ControlView) -> Answer:
        gust = (None if self.burble is None else
                self.burble.at(view.guidance.horizontal_range, self.controller.model.trim.speed))
        return Answer(self.controller.command(view.uav.perturbation, view.guidance.deviation, gust))


def lqti_core(scenario: Scenario, model: UavModel, params: Mapping[str, Any]) -> LqtiCore:
    burble = known_burble(scenario) if params["burble_feed_forward"] else None
    return LqtiCore(LqtiController(model, lqti_config_from(params), scenario.simulation.time_step), burble)


# ------------------------------------------------------------------ mpc

_D = MpcConfig()
MPC_SETTINGS = (
    Setting("deviation_weight", float, _D.deviation_weight, 0.0, 1e6, doc="q_d on stage deviations, 1/m^2"),
    Setting("throttle_increment_weight", float, _D.throttle_increment_weight, 0.0, 1e6),
    Setting("elevator_increment_weight", float, _D.elevator_increment_weight, 0.0, 1e6, doc="per rad^2"),
    Setting("eps_abs", float, _D.eps_abs, 1e-10, 1e-1, doc="OSQP absolute tolerance"),
    Setting("eps_rel", float, _D.eps_rel, 1e-10, 1e-1, doc="OSQP relative tolerance"),
    Setting("max_iter", int, _D.max_iter, 1, 1_000_000, doc="OSQP iteration limit"),
)


class MpcCore:
    """The landing MPC on the deck it is given; its answer's detail is the solve's `MpcResult`. A ramp-guarded
    MPC (`RampGuardedMpc`, a ship with controller.ramp_guard on) also keeps the hook above the ramp's forecast
    (the view's `ramp`) and says how in the result's `ramp`."""

    def __init__(self, mpc: MpcController, scenario: Scenario, diagnostics: bool = True):
        self.mpc, self.carrier, self.diagnostics = mpc, scenario.carrier_model(), diagnostics

    def answer(self, view: ControlView) -> Answer:
        if view.estimate is not None:       # the predicted deck
            inputs = mpc_input_from_estimate(view.uav, view.estimate, view.applied, view.time)
        else:                               # the paper's heave model, or the sea's true future
            assert view.deck is not None, "a view without a deck estimate carries the true deck (oracle mode)"
            inputs = mpc_input(view.uav, view.deck, self.carrier, view.applied, view.time, view.forecast)
        if isinstance(self.mpc, RampGuardedMpc):
            result = self.mpc.solve_with_ramp(inputs, view.ramp, diagnostics=self.diagnostics)[0]
        else:
            result = self.mpc.solve(inputs, diagnostics=self.diagnostics)
        return Answer(result.command, result.status_text, result)


def mpc_core(scenario: Scenario, model: UavModel, params: Mapping[str, Any]) -> MpcCore:
    heave, config, ramp = scenario.carrier_model().heave, mpc_config(scenario, **params), ramp_config(scenario)
    mpc = MpcController(model, heave, config) if ramp is None else RampGuardedMpc(model, heave, config, ramp)
    return MpcCore(mpc, scenario)


# ------------------------------------------------------------------ acls (the field's baseline)

class AclsCore:
    """The ACLS baseline (`acls_baseline.AclsController`) on the deck's motion at the touchdown point now: the
    true deck's on an oracle deck, the deck predictor's estimate of it now (never its forecast) on a predicted
    one. Its status says what it flies (approach, deck motion compensation, frozen)."""

    def __init__(self, controller: AclsController, scenario: Scenario, burble: BurbleKnowledge | None = None):
        self.controller, self.carrier, self.burble = controller, scenario.carrier_model(), burble

    def answer(self, view: ControlView) -> Answer:
        if view.estimate is not None:
            forecast = view.estimate.forecast
            assert forecast is not None, "a predicted deck's estimate carries the predictor's forecast"
            heave, rate = float(forecast.height[0]), float(forecast.rate[0])
        else:
            assert view.deck is not None, "a view without a deck estimate carries the true deck (oracle mode)"
            heave, rate = view.deck.heave, self.carrier.heave_rate(view.deck)
        gust = (None if self.burble is None else
                self.burble.at(view.guidance.horizontal_range, self.controller.model.trim.speed))
        command = self.controller.command(view.time, view.uav, view.guidance, heave, rate, gust)
        return Answer(command, self.controller.status)


def acls_core(scenario: Scenario, model: UavModel, params: Mapping[str, Any]) -> AclsCore:
    burble = known_burble(scenario) if params["burble_feed_forward"] else None
    return AclsCore(AclsController(model, acls_config(params), scenario.simulation.time_step), scenario, burble)
