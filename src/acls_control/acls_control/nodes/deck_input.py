"""The deck a controller node reads, by the scenario's deck mode: the truth (oracle) or the prediction.

In predicted mode guidance and MPC never subscribe to the true deck state (it stays on its topic for
recording and scoring); they read the deck predictor's answer to the step instead.
"""
from __future__ import annotations

from acls_control.deck_knowledge import DeckEstimate
from acls_graph.node.runtime import StepJoin, guarded_subscription
from acls_graph.topics import DECK_PREDICTION, DECK_STATE
from acls_sim.validation import deck_prediction_problem, deck_state_problem

from .convert import estimate_from_msg


def subscribe_deck(node, scenario, join: StepJoin) -> None:
    """Subscribe the step join's "deck" input: DeckState (oracle) or DeckPrediction (predicted)."""
    if scenario.controller.deck == "oracle":
        guarded_subscription(node, DECK_STATE, deck_state_problem, lambda m: join.add("deck", m.step, m))
    else:
        guarded_subscription(node, DECK_PREDICTION, deck_prediction_problem, lambda m: join.add("deck", m.step, m))


def oracle_estimate(msg) -> DeckEstimate:
    """The true deck (a DeckState message) as an estimate: exact, converged, mean height 0."""
    return DeckEstimate(msg.x, msg.ship_speed, None, 0.0, True, "")


def prediction_estimate(msg) -> DeckEstimate:
    return estimate_from_msg(msg)
