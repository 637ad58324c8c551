"""Plottable series for the live view: the MPC's predicted trajectory and the deck prediction, as JSON channels.

The MPC diagnostics and the deck prediction carry their forecasts as arrays on a time grid
relative to (MPC) or absolute in (deck) sim time. A viewer's plot of "the latest forecast
against time" wants one list of points with an absolute time each, so each series turns one
decoded message into `{"step", ..., "points": [{"time": s, ...}, ...]}` (Foxglove: a Plot panel
with x axis "current custom" `CHANNEL.points[:].time`, series `CHANNEL.points[:].FIELD`).

A series is made from the newest message of its topic at each refresh of the live view (not
from every message: a live plot shows the latest forecast, and decoding every one would cost
the flight), decoded with rosbags from the same ros2msg definition the raw channel is
advertised with. Values that are not finite become null (JSON has no NaN).
"""
from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from acls_graph import topics as graph
from acls_graph.recording.reader import deserialize
from acls_graph.recording.schema import full_type_name, schema_text

from .channels import JSON_ENCODING, JSON_SCHEMA_ENCODING, LiveChannel

DECK_BAND_SIGMAS = 2.0        # the deck forecast's band: height +/- this many standard deviations (about 95 %)


def _number(value) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None


def _at(values: Sequence, index: int) -> float | None:
    return _number(values[index]) if index < len(values) else None


def _stamp(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def mpc_prediction(msg) -> dict:
    """One MpcDiagnostics message as points in absolute sim time (the planned inputs are held from each point
    to the next, so the last point has none)."""
    t0 = _stamp(msg)
    ahead = [float(v) for v in msg.prediction_time]
    points = []
    for i, dt in enumerate(ahead):
        altitude, deck = _at(msg.predicted_altitude, i), _at(msg.predicted_deck_heave, i)
        points.append({
            "time": _number(t0 + dt), "time_ahead": _number(dt), "altitude": altitude, "deck_heave": deck,
            "height_above_deck": None if altitude is None or deck is None else altitude - deck,
            "deviation": _at(msg.predicted_deviation, i), "horizontal_range": _at(msg.predicted_horizontal_range, i),
            "throttle": _at(msg.planned_throttle, i), "elevator": _at(msg.planned_elevator, i)})
    return {"time": t0, "step": int(msg.step), "solved": bool(msg.solved),
            "touchdown_in_horizon": bool(msg.touchdown_in_horizon), "horizon": _number(msg.horizon), "points": points}


def deck_forecast(msg) -> dict:
    """One DeckPrediction message as points, with a band of DECK_BAND_SIGMAS standard deviations."""
    points = []
    for i, t in enumerate(msg.time):
        height, std = _at(msg.height, i), _at(msg.height_std, i)
        band = None if height is None or std is None else DECK_BAND_SIGMAS * std
        points.append({"time": _number(t), "height": height, "vertical_rate": _at(msg.vertical_rate, i),
                       "height_std": std, "upper": None if band is None else height + band,
                       "lower": None if band is None else height - band})
    return {"time": _stamp(msg), "step": int(msg.step), "converged": bool(msg.converged), "status": str(msg.status),
            "mean_height": _number(msg.mean_height), "points": points}


def _schema(title: str, point_fields: Iterable[str], fields: dict[str, str]) -> dict:
    number = {"type": ["number", "null"]}
    return {"title": title, "type": "object",
            "properties": {**{name: {"type": kind} for name, kind in fields.items()},
                           "points": {"type": "array", "items": {"type": "object", "properties": {
                               name: number for name in point_fields}}}}}


@dataclass(frozen=True)
class Series:
    """A JSON channel made from the newest message of one graph topic."""

    name: str
    source: graph.Topic
    schema: dict                              # JSON schema of the channel's messages
    extract: Callable[[Any], dict]            # decoded message -> the channel's message

    def channel(self) -> LiveChannel:
        return LiveChannel(self.name, self.source, JSON_ENCODING, self.schema["title"], JSON_SCHEMA_ENCODING,
                           json.dumps(self.schema).encode())

    def message(self, decoded) -> bytes:
        return json.dumps(self.extract(decoded), allow_nan=False).encode()


MPC_PREDICTION = Series(
    graph.MPC_DIAGNOSTICS.name + "/prediction", graph.MPC_DIAGNOSTICS,
    _schema("acls.live.MpcPrediction", ("time", "time_ahead", "altitude", "deck_heave", "height_above_deck",
                                        "deviation", "horizontal_range", "throttle", "elevator"),
            {"time": "number", "step": "integer", "solved": "boolean", "touchdown_in_horizon": "boolean",
             "horizon": "number"}),
    mpc_prediction)
DECK_FORECAST = Series(
    graph.DECK_PREDICTION.name + "/forecast", graph.DECK_PREDICTION,
    _schema("acls.live.DeckForecast", ("time", "height", "vertical_rate", "height_std", "upper", "lower"),
            {"time": "number", "step": "integer", "converged": "boolean", "status": "string",
             "mean_height": "number"}),
    deck_forecast)
SERIES = (MPC_PREDICTION, DECK_FORECAST)


def series_of(topics: Iterable[graph.Topic], series: Iterable[Series] = SERIES) -> tuple[Series, ...]:
    """The series whose source topic is served (a series of a topic not in the run is left out)."""
    served = {t.name for t in topics}
    return tuple(s for s in series if s.source.name in served)


class SeriesDecoder:
    """Decodes CDR bytes of the given types with rosbags, from their ros2msg definitions (what a viewer gets)."""

    def __init__(self, type_names: Iterable[str]):
        self.store = get_typestore(Stores.EMPTY)
        types: dict = {}
        for name in sorted({full_type_name(t) for t in type_names}):
            types.update(get_types_from_msg(schema_text(name), name))
        self.store.register(types)

    def decode(self, data: bytes, type_name: str):
        return deserialize(self.store, data, full_type_name(type_name))
