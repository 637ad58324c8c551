"""Each ship's own deck (ramp, wires, limits) and the field's verdict on a landing there (no ROS)."""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from acls_control.runner import fly
from acls_sim.deck_geometry import DeckGeometry, RampPass, RampWatch
from acls_sim.scenario import ScenarioError, scenario_from_dict, shipped_scenario
from acls_sim.ship import SHIPS
from acls_sim.verdict import judge
from acls_tools.campaign.cases import fly_case
from acls_tools.campaign.sampling import case_parameters, case_scenario
from acls_tools.campaign.scoring import score_flight
from acls_tools.campaign.spec import CampaignError, spec_from_dict
from acls_tools.campaign.statistics import durand_teper, failure_mask


def sea_scenario(ship: str, **sea) -> dict:
    data = shipped_scenario("ss5_carrier").to_dict()
    data["sea"] = {"kind": "spectrum", "sea_state": "SS5", "ship": ship, **sea}
    return data


def test_each_preset_has_its_ramp_at_its_stern_and_its_own_wires():
    carrier = scenario_from_dict(sea_scenario("carrier")).deck_geometry()
    preset = SHIPS["carrier"]
    assert carrier.ramp_distance == pytest.approx(preset.ship.length / 2 + preset.lever_arm) == 65.0
    assert carrier.wire_count == 4 and carrier.ramp_clearance_min == 3.05
    wires = carrier.wires               # the hook aims between wires 2 and 3: the aim point midway
    assert wires[1] < 0.0 < wires[2] and wires[1] + wires[2] == pytest.approx(0.0)
    assert np.diff(wires) == pytest.approx([12.2] * 3)
    frigate = scenario_from_dict(sea_scenario("frigate")).deck_geometry()
    assert frigate.ramp_distance == pytest.approx(17.5) and frigate.wire_count == 0 and frigate.wires.size == 0
    # a lever arm of its own moves the ramp with it; a deck section states what the ship's lacks
    moved = scenario_from_dict(sea_scenario("carrier", lever_arm=-80.0)).deck_geometry()
    assert moved.ramp_distance == pytest.approx(85.0)
    custom = scenario_from_dict({**sea_scenario("custom", ship_length=120.0, lever_arm=-40.0),
                                 "deck": {"wire_count": 2, "target_wire": 2, "ramp_clearance_min": 1.0}})
    g = custom.deck_geometry()
    assert (g.ramp_distance, g.wire_count, g.target_wire, g.ramp_clearance_min) == (20.0, 2, 2, 1.0)
    assert scenario_from_dict(custom.to_dict()) == custom
    # the paper's deck keeps the one carrier layout every figure was scored on, and its file form
    paper = shipped_scenario("paper")
    assert paper.deck_geometry() == DeckGeometry() and "deck" not in paper.to_dict()


@pytest.mark.parametrize("deck, message", [
    ({"target_wire": 5}, r"deck\.target_wire: got 5; allowed: an integer in \[1, 4\] \(wire_count 4\)"),
    ({"wire_count": 0, "target_wire": 1}, r"deck\.target_wire: got 1; allowed: 0 \(a deck without wires\)"),
    ({"ramp_distance": -1.0}, r"deck\.ramp_distance: got -1\.0; allowed: a number in \[0, 1000\] m"),
    ({"ramp": 60.0}, r"deck\.ramp: unknown key"),
])
def test_a_deck_the_fields_make_impossible_is_refused_by_name(deck, message):
    with pytest.raises(ScenarioError, match=message):
        scenario_from_dict({**sea_scenario("carrier"), "deck": deck})


def path_watch(geometry: DeckGeometry, ranges, hooks, pitch=0.0) -> RampWatch:
    """A watch fed a hook path (height above a level deck at the aim point) along the ranges."""
    watch = RampWatch(geometry)
    for r, h in zip(ranges, hooks, strict=True):
        watch.observe(r, h + geometry.hook_offset, 0.0, 0.0, pitch)
    return watch


def test_a_hook_meeting_the_deck_plane_aft_of_the_stern_is_a_ramp_strike_never_a_touchdown():
    g = scenario_from_dict(sea_scenario("frigate")).deck_geometry()
    ranges = np.linspace(60.0, 0.5, 120)
    low = path_watch(g, ranges, 0.05 * (ranges - 25.0))       # down on the plane 25 m aft: 7.5 m behind the stern
    ramp = low.close(-1.25, 2.0, 60.0)
    assert ramp.x_on_deck == pytest.approx(-25.0) and ramp.ramp_clearance < 0.0
    assert judge("touchdown", ramp, 2.0, g).name == "ramp_strike"
    assert judge("wave_off", ramp, 2.0, g).name == "ramp_strike"       # a low wave-off strikes it too
    # the same path 1 m higher clears the stern, is low there (below the spot's minimum) and lands
    high = path_watch(g, ranges, 0.05 * (ranges - 25.0) + 1.0).close(-0.25, 2.0, 60.0)
    assert high.ramp_clearance == pytest.approx(0.625) and -17.5 < high.x_on_deck < 0.0
    assert judge("touchdown", high, 2.0, g).name == "landed"
    assert judge("touchdown", high, 2.0, replace(g, ramp_clearance_min=1.0)).name == "low_clearance"


def test_a_hook_below_the_deck_plane_far_aft_that_rises_again_has_met_nothing():
    """Aft of the ship the deck plane runs on through the air: a hook that dips below it 400 m aft (the ship
    pitched bow down) and then clears the ramp is judged by the ramp and the deck, never struck far aft."""
    g = DeckGeometry(ramp_distance=65.0)
    ranges = np.linspace(500.0, 0.5, 1000)
    hooks = np.where(np.abs(ranges - 440.0) < 10.0, -0.5, 0.00525 * ranges + 0.05)    # ~3 deg path, one dip
    watch = path_watch(g, ranges, hooks)
    ramp = watch.close(0.05, 2.0, 20.0)
    assert ramp.ramp_clearance == pytest.approx(0.00525 * 65.0 + 0.05, abs=1e-6)
    assert 0.0 < ramp.x_on_deck < 10.0                     # down forward of the aim point, not 440 m aft
    assert judge("touchdown", ramp, 2.0, replace(g, ramp_clearance_min=0.3)).name != "ramp_strike"


def test_the_ramp_pitches_with_the_ship_by_its_distance_aft():
    g = DeckGeometry(ramp_distance=65.0)
    ranges = np.linspace(100.0, 30.0, 71)
    level = path_watch(g, ranges, np.full(ranges.size, 4.0)).result.ramp_clearance
    bow_up = path_watch(g, ranges, np.full(ranges.size, 4.0), pitch=math.radians(1.0)).result.ramp_clearance
    assert level == pytest.approx(4.0) and bow_up - level == pytest.approx(65.0 * math.radians(1.0))


def test_a_ship_without_wires_has_no_bolters_and_wires_make_them():
    spot = DeckGeometry(ramp_distance=17.5, wire_count=0, target_wire=0)
    far = RampPass(ramp_clearance=4.0, x_on_deck=60.0)
    assert judge("touchdown", far, 2.0, spot).name == "landed"
    assert judge("touchdown", far, 2.0, DeckGeometry()).name == "bolter"
    assert judge("touchdown", RampPass(4.0, 1.0), 2.0, DeckGeometry()) == judge(
        "touchdown", RampPass(4.0, 6.1), 2.0, DeckGeometry())
    assert judge("touchdown", RampPass(4.0, 1.0), 2.0, DeckGeometry()).wire == 3
    assert judge("touchdown", RampPass(4.0, 1.0), 8.0, DeckGeometry()).name == "hard_landing"
    assert judge("aborted", RampPass(math.nan, math.nan), None, DeckGeometry()).name == "no_landing"
    # the statistics: no bolter probability from a spot's touchdowns, and each row against its own limits
    columns = {"hook_to_ramp": np.array([1.0, 1.2, 0.9]), "sink_rate_relative": np.array([2.0, 2.1, 1.9]),
               "touchdown_x_on_deck": np.array([40.0, 50.0, 60.0]), "ramp_clearance_min": np.full(3, 0.5),
               "sink_rate_limit": np.full(3, 7.7), "last_wire": np.full(3, math.nan)}
    fitted = durand_teper(columns, np.ones(3, dtype=bool))
    assert fitted["bolter"].probability == 0.0 and fitted["ramp_clearance_below_min"].probability < 0.01
    verdicts = np.array(["trap", "landed", "low_clearance", "wave_off", None], dtype=object)
    assert failure_mask({"verdict": verdicts, "outcome": verdicts}).tolist() == [False, False, True, True, True]


def test_the_frigates_landing_is_judged_at_its_own_stern():
    """The LQTI+MPC meets the frigate's aim point, but its hook crossed the stern, 17.5 m aft, lower than the
    carrier layout's ramp (70 m aft) was ever reached: a row says which deck it was scored on."""
    flight = fly(shipped_scenario("ss5_frigate"))
    row = score_flight(flight)
    assert flight.outcome == "touchdown" and row["ramp_distance"] == pytest.approx(17.5)
    assert row["wire_count"] == 0 and not row["bolter"] and row["wire"] == 0
    assert 0.0 < row["hook_to_ramp"] < 17.5 * math.tan(math.radians(3.0)) + 0.5
    assert row["verdict"] == flight.result.verdict == ("landed" if row["ramp_margin"] >= 0 else "low_clearance")
    on_carrier_layout = score_flight(flight, DeckGeometry())       # the one layout it used to be scored on
    assert on_carrier_layout["hook_to_ramp"] > row["hook_to_ramp"] + 2.0


def test_a_dispersed_lever_arm_moves_the_ramp_row_by_row_and_scoring_overrides_only_what_it_names():
    spec = spec_from_dict({
        "name": "decks", "base": "ss5_carrier", "seed": 5, "cases": 3,
        "dispersions": {"sea.lever_arm": {"dist": "uniform", "low": -120.0, "high": -60.0}},
        "controllers": {"lqti": {"controller.kind": "lqti"}},
        "scoring": {"ramp_clearance_min": 2.5}})
    for k in range(3):
        lever = case_parameters(spec, k)["sea.lever_arm"]
        g = case_scenario(spec, k, "lqti").deck_geometry()
        assert g.ramp_distance == pytest.approx(165.0 + lever) and g.ramp_clearance_min == 2.5
        assert g.wire_count == 4 and g.sink_rate_limit == 7.7          # the rest stays the carrier's
    row = fly_case(spec, 0)[0]
    assert row["ramp_distance"] == pytest.approx(165.0 + case_parameters(spec, 0)["sea.lever_arm"])
    assert row["ramp_clearance_min"] == 2.5 and row["verdict"] is not None
    with pytest.raises(CampaignError, match=r"scoring\.ramp_distance: deck\.ramp_distance already given in set"):
        spec_from_dict({"name": "x", "base": "ss5_carrier", "seed": 1, "cases": 1,
                        "set": {"deck.ramp_distance": 60.0}, "controllers": {"lqti": {"controller.kind": "lqti"}},
                        "scoring": {"ramp_distance": 50.0}})
