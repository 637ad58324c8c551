"""The MPC's burble feed-forward (controller.mpc_burble_feed_forward): what it predicts is what the plant flies
through the burble, it takes the burble's error off the landing, and it is refused where there is no burble.
The LQTI's and the ACLS baseline's (their setting burble_feed_forward): the trim they fly about holds speed
and path in a steady gust, it takes most of the burble's error off, and without a burble it changes nothing."""
from __future__ import annotations

import copy
import dataclasses

import numpy as np
import pytest

from acls_control.configuration import mpc_config
from acls_control.mpc import MpcController, mpc_input
from acls_control.prediction_grid import NodeGrid, prediction_system
from acls_control.runner import fly
from acls_sim.plant import Plant
from acls_sim.scenario import ScenarioError, scenario_from_dict, shipped_scenario
from acls_sim.uav import UavModel

CARRIER = shipped_scenario("ss5_carrier").to_dict()
BURBLE = {**CARRIER, "air": {"wind_over_deck": 15.43, "burble": True}}            # 30 kt, the burble alone
FED_FORWARD = {**BURBLE, "controller": {**CARRIER.get("controller", {}), "mpc_burble_feed_forward": True}}


@pytest.mark.parametrize("tau", [0.2, 0.037])
def test_a_grid_with_the_gust_columns_responds_to_the_inputs_exactly_as_one_without(tau):
    model, heave = UavModel(), shipped_scenario("paper").carrier_model().heave
    plain = NodeGrid(prediction_system(model, heave), 10).response(tau)
    gusty = NodeGrid(prediction_system(model, heave, gusts=True), 10).response(tau)
    assert plain.gust_integral is None and gusty.gust_integral is not None
    for field in ("free", "exogenous", "forced_integral"):
        np.testing.assert_allclose(getattr(gusty, field), getattr(plain, field), rtol=1e-12, atol=1e-12)
    # and a held gust moves the integral of x_U (so range and altitude) from the first node on
    assert np.all(np.abs(gusty.gust_integral[1:]).max(axis=(1, 2)) > 0.0)


def _predicted_and_flown(plant: Plant, scenario):
    """The altitudes at the MPC's nodes under the trim inputs held, as its prediction has them with and without the
    feed-forward, and as the plant then flies them through the burble. At trim in still air the prediction is the
    plant's flight to rounding (the linear model is the plant's; the kinematics are at their linearisation point):
    what is left is the burble, and how the prediction holds it over each interval."""
    carrier = scenario.carrier_model()
    fed = MpcController(plant.model, carrier.heave, mpc_config(scenario))
    blind = MpcController(plant.model, carrier.heave, dataclasses.replace(mpc_config(scenario), burble=None))
    state = mpc_input(plant.uav, plant.deck, carrier, plant.applied, plant.step * plant.time_step)
    qp = fed.predictor.build(state)
    assert not qp.touchdown_in_horizon, "a fixed grid of 0.2 s intervals, the plant's steps a whole number"
    trim = np.tile(plant.model.trim.inputs, fed.predictor.M)
    predicted = fed.predictor.prediction(qp, trim).altitude
    unaware = blind.predictor.prediction(blind.predictor.build(state), trim).altitude
    flown = copy.deepcopy(plant)
    altitudes = [flown.uav.altitude]
    for _ in range(fed.predictor.M):
        for _ in range(round(fed.config.prediction_step / plant.time_step)):
            flown.advance(plant.model.trim.inputs)
        altitudes.append(flown.uav.altitude)
    return predicted, unaware, np.array(altitudes)


@pytest.mark.parametrize("burble_range", [-600.0, -400.0, -250.0])
def test_the_prediction_fed_the_burble_forward_is_the_altitude_the_plant_flies_through_it(burble_range):
    """X = -600 m (the burble's upwash), -400 m (upwash giving way to the deficit), -250 m (the deficit): the
    prediction fed the burble forward is at least ten times nearer the plant's flight over the 2 s horizon."""
    scenario = scenario_from_dict(FED_FORWARD)
    plant = Plant(scenario)
    lever_arm = scenario.air.settings(scenario.carrier.ship_speed, scenario.sea).lever_arm
    while plant.deck.x + lever_arm - plant.uav.x < burble_range:       # fly on at trim to X
        plant.advance(plant.model.trim.inputs)
    predicted, unaware, flown = _predicted_and_flown(plant, scenario)
    off_fed, off_unaware = np.abs(predicted - flown).max(), np.abs(unaware - flown).max()
    assert off_unaware > 0.05, (off_unaware, off_fed)                   # the burble moves the UAV visibly in 2 s
    assert off_fed < 0.1 * off_unaware, (off_fed, off_unaware)


def test_fed_forward_the_burble_no_longer_moves_the_touchdown():
    off, on = fly(scenario_from_dict(BURBLE)), fly(scenario_from_dict(FED_FORWARD))
    assert off.outcome == on.outcome == "touchdown"
    assert abs(off.result.vertical_error) > 0.1                          # the burble's error without it
    assert abs(on.result.vertical_error) < 0.25 * abs(off.result.vertical_error)


@pytest.mark.parametrize("air", [None, {"wind_over_deck": 15.43, "free_air": True}], ids=["still air", "no burble"])
def test_a_feed_forward_without_a_burble_is_refused_with_the_field_named(air):
    data = {key: value for key, value in FED_FORWARD.items() if key != "air"}
    if air is not None:
        data["air"] = air
    with pytest.raises(ScenarioError) as refused:
        scenario_from_dict(data)
    assert "controller.mpc_burble_feed_forward" in str(refused.value)
    assert "allowed: mpc_burble_feed_forward only with air.burble on" in str(refused.value)


@pytest.mark.parametrize("gust", [(2.0, 0.0), (0.0, 0.02), (-1.5, -0.01)], ids=["headwind deficit", "downwash",
                                                                             "both"])
def test_the_lqtis_gust_trim_flies_the_trims_speed_and_path_through_a_steady_gust(gust):
    """The shifted trim (delta alpha = delta theta, the inputs) is an equilibrium of the plant in that gust, at
    the trim's speed and flight path angle."""
    model = UavModel()
    d_alpha, *inputs = model.gust_trim @ np.array(gust)
    state = np.array([0.0, d_alpha, d_alpha, 0.0])
    rate = model.derivative(state, model.trim.inputs + np.array(inputs)) + model.gust_input @ np.array(gust)
    np.testing.assert_allclose(rate, 0.0, atol=1e-12)
    assert d_alpha != 0.0 and np.any(np.array(inputs) != 0.0)


@pytest.mark.parametrize(("kind", "error_off", "share"), [("lqti", 2.0, 0.3), ("acls", 0.3, 0.5)])
def test_the_lqti_and_acls_fed_the_burble_forward_take_most_of_its_error_off_the_touchdown(kind, error_off, share):
    scenario = scenario_from_dict({**BURBLE, "controller": {**CARRIER.get("controller", {}), "kind": kind}})
    off, on = fly(scenario), fly(scenario, params={kind: {"burble_feed_forward": True}})
    assert off.outcome == on.outcome == "touchdown"
    assert abs(off.result.vertical_error) > error_off                   # what the burble costs without it
    assert abs(on.result.vertical_error) < share * abs(off.result.vertical_error)


@pytest.mark.parametrize("kind", ["lqti", "acls"])
def test_the_lqti_and_acls_feed_forward_without_a_burble_changes_nothing(kind):
    scenario = scenario_from_dict({**CARRIER, "controller": {**CARRIER.get("controller", {}), "kind": kind}})
    assert (fly(scenario, params={kind: {"burble_feed_forward": True}}).result.to_dict()
            == fly(scenario).result.to_dict())
