"""Write docker/foxglove/acls_layout.json, the Foxglove layout of a landing, from the topic table and the limits.

    scripts/run.sh python docker/foxglove/make_layout.py            # rewrites acls_layout.json beside it

Every message path names a topic of the table (`acls_graph.topics`) or a series of the live view
(`acls_graph.live`), and the limit lines are the UAV's input limits (`acls_sim.uav.InputLimits`) and the
MPC's final-phase throttle floor (`acls_control.mpc.MpcConfig`), so that nothing here is typed twice;
tests/test_live_view.py checks that the shipped file is this script's output and that every path exists.

Panels: UAV altitude and deck height; glide-slope deviation; throttle and elevator commands (the flown
one and each controller's) with their limits; the supervisor's mode; the MPC's latest predicted
trajectory and the latest deck forecast (live view series, against sim time); the air at the UAV (the gust
u_g, w_g and the burble's part, empty in still air); the touchdown result.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

from acls_control.mpc import MpcConfig
from acls_graph import topics as graph
from acls_graph.live import DECK_FORECAST, MPC_PREDICTION
from acls_graph.live.series import DECK_BAND_SIGMAS
from acls_sim.uav import InputLimits

LAYOUT = Path(__file__).resolve().parent / "acls_layout.json"


def _path(value: str, label: str, **extra) -> dict:
    return {"value": value, "enabled": True, "timestampMethod": "receiveTime", "label": label, **extra}


def _limit(value: float, label: str) -> dict:
    # a plot path that is a number is drawn as a horizontal reference line
    return {"value": repr(float(value)), "enabled": True, "timestampMethod": "receiveTime", "label": label,
            "lineSize": 1}


def _plot(title: str, paths: list[dict], **extra) -> dict:
    return {"title": title, "foxglovePanelTitle": title, "paths": paths, "showXAxisLabels": True,
            "showYAxisLabels": True, "showLegend": True, "legendDisplay": "floating",
            "showPlotValuesInLegend": True, "isSynced": True, "xAxisVal": "timestamp", "sidebarDimension": 240,
            **extra}


def _forecast(title: str, channel: str, fields: dict[str, str]) -> dict:
    """The latest message's points against their own (absolute sim) time."""
    return _plot(title, [_path(f"{channel}.points[:].{field}", label) for field, label in fields.items()],
                 xAxisVal="currentCustom", xAxisPath={"value": f"{channel}.points[:].time", "enabled": True},
                 isSynced=False)


def _split(ids: list[str], direction: str):
    """A mosaic of equal parts (Foxglove's layout tree: nested two-way splits)."""
    if len(ids) == 1:
        return ids[0]
    return {"first": ids[0], "second": _split(ids[1:], direction), "direction": direction,
            "splitPercentage": round(100.0 / len(ids), 1)}


def layout() -> dict:
    limits = InputLimits()
    floor = MpcConfig().throttle_min
    commands = (("flown", graph.COMMAND), ("LQTI", graph.LQTI_COMMAND), ("MPC", graph.MPC_COMMAND))
    panels = {
        "Plot!acls_heights": _plot("UAV altitude and deck height (m)", [
            _path(f"{graph.UAV_STATE.name}.altitude", "UAV altitude"),
            _path(f"{graph.DECK_STATE.name}.heave", "deck height")]),
        "Plot!acls_deviation": _plot("Glide-slope deviation (m, + below)", [
            _path(f"{graph.GUIDANCE.name}.deviation", "deviation d")]),
        "Plot!acls_throttle": _plot("Throttle command (fraction) and limits", [
            *(_path(f"{t.name}.throttle", label) for label, t in commands),
            _limit(limits.throttle_min, "throttle min"), _limit(limits.throttle_max, "throttle max"),
            _limit(floor, "MPC throttle floor (final phase)")]),
        "Plot!acls_elevator": _plot("Elevator command (rad) and limits", [
            *(_path(f"{t.name}.elevator", label) for label, t in commands),
            _limit(limits.elevator_min, "elevator min"), _limit(limits.elevator_max, "elevator max")]),
        "StateTransitions!acls_mode": {"foxglovePanelTitle": "Supervisor mode", "isSynced": True, "paths": [
            {"value": f"{graph.SUPERVISOR_STATUS.name}.mode_name", "timestampMethod": "receiveTime",
             "label": "mode"},
            {"value": f"{graph.SUPERVISOR_STATUS.name}.active_controller", "timestampMethod": "receiveTime",
             "label": "controller flown"}]},
        "Plot!acls_mpc_prediction": _forecast("MPC prediction, latest (m, against sim time s; live view)",
                                              MPC_PREDICTION.name,
                                              {"altitude": "predicted UAV altitude", "deck_heave": "predicted deck"}),
        "Plot!acls_deck_forecast": _forecast(f"Deck forecast, latest (m, +/- {DECK_BAND_SIGMAS:g} sigma; live view)",
                                             DECK_FORECAST.name,
                                             {"height": "deck height", "upper": "upper", "lower": "lower"}),
        "Plot!acls_air": _plot("The air at the UAV (m/s; u + tailwind, w + down; empty in still air)", [
            _path(f"{graph.AIR.name}.u", "u_g (along the path)"), _path(f"{graph.AIR.name}.w", "w_g (vertical)"),
            _path(f"{graph.AIR.name}.u_burble", "burble u"), _path(f"{graph.AIR.name}.w_burble", "burble w")]),
        "RawMessages!acls_touchdown": {"topicPath": graph.TOUCHDOWN.name, "diffTopicPath": "", "diffMethod": "custom",
                                       "diffEnabled": False, "showFullMessageForDiff": False, "expansion": "all",
                                       "foxglovePanelTitle": "Touchdown result"},
    }
    left = ["Plot!acls_heights", "Plot!acls_deviation", "Plot!acls_throttle", "Plot!acls_elevator"]
    right = ["StateTransitions!acls_mode", "Plot!acls_mpc_prediction", "Plot!acls_deck_forecast", "Plot!acls_air",
             "RawMessages!acls_touchdown"]
    return {"configById": panels, "globalVariables": {}, "userNodes": {}, "linkedGlobalVariables": [],
            "playbackConfig": {"speed": 1, "messageOrder": "receiveTime"},
            "layout": {"first": _split(left, "column"), "second": _split(right, "column"), "direction": "row",
                       "splitPercentage": 60}}


def layout_text() -> str:
    return json.dumps(layout(), indent=2) + "\n"


def main() -> int:
    LAYOUT.write_text(layout_text())
    print(f"wrote {LAYOUT}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
