"""The campaign spec: a base scenario, the values set, the cells, the dispersions, the controllers, the scoring.

    name: sea_states
    base: paper                  # a shipped scenario, or a scenario file relative to this spec
    seed: 20261214               # root seed of every draw
    cases: 100                   # cases per cell
    set: {wave_off.window_enabled: true}                     # every case
    cells: {sea.sea_state: [SS3, SS4], sea.heading_deg: [180, 135]}   # every combination is a cell
    dispersions:
      uav.altitude: {dist: normal, mean: 80.0, std: 5.0, low: 65.0, high: 95.0}   # bounds: truncated
      carrier.ship_speed: {dist: uniform, low: 10.0, high: 20.0}
      sea.heading_deg: {dist: choice, values: [170, 180, 190], weights: [1, 2, 1]}
      sea.seed: {dist: seed}                                 # an integer seed in [0, 2**31 - 1]
    controllers:                 # each flies every case: the comparison is paired
      lqti: {controller.kind: lqti}
      lqti+mpc: {controller.kind: lqti+mpc}
    scoring: {ramp_clearance_min: 3.05}   # the deck's fields this campaign replaces (scoring.SCORING_SETTINGS)

Every field is addressed by its dotted path in the scenario's dict form (`Scenario.to_dict`)
and every case's scenario is validated by `scenario_from_dict`, so any field the scenario
knows (the sea and deck-measurement sections included, once it has them) can be set, made a
cell or dispersed without a change here. Before anything runs, each value a case can take
at the edges (a cell's values, a dispersion's mean, bounds or choices, a controller's
overrides) is put through the scenario's validation, so a bad spec is refused with the
campaign field and the scenario's own message. A path may appear in only one of set, cells,
dispersions, controllers and scoring, except that a controller may replace a `set` value for
itself (an arm flown without the set's faults, say), and that a controller's `params.<kind>.<setting>`
sets one of its kinds' settings, not a scenario field (`kind_params`). A list entry is addressed by its index,
`faults[0].start`: `set: {faults: [...]}` gives the entries, and cells and dispersions may then
vary any of their fields (a fault's `duration` instead of its `end`). `scoring:` names deck
fields (and the hook offset) that replace the case scenario's own, its ship's by default: each
is written into the case's `deck:` section (`uav.hook_offset`), so the flight is judged on the
deck it is scored on.

Cases are numbered so that case k is draw k // n_cells of cell k % n_cells: a case keeps its
number, and its draws, whatever the number of cases per cell.
"""
from __future__ import annotations

import copy
import itertools
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from acls_graph.spec import Collector, Setting, SpecError, check_section, load_yaml, shown
from acls_sim.scenario import ScenarioError, load_scenario, scenario_from_dict, setting_at, shipped_scenario

from .kind_params import check_kind_params, scenario_overrides
from .scoring import SCORING_SETTINGS, scoring_path

DISTRIBUTIONS = ("normal", "uniform", "choice", "seed")
SEED_MAX = 2**31 - 1            # the scenario's seeds are int32
TOP_SETTINGS = (
    Setting("name", str, doc="campaign name"),
    Setting("description", str, "", doc="free text"),
    Setting("base", str, doc="shipped scenario name, or scenario file (relative to the spec)"),
    Setting("seed", int, minimum=0, maximum=2**63 - 1, doc="root seed: case k draws from SeedSequence(seed, (k,))"),
    Setting("cases", int, minimum=1, maximum=10_000_000, doc="cases per cell"),
)
STRUCTURED = ("set", "cells", "dispersions", "controllers", "scoring")
DISTRIBUTION_SETTINGS = {
    "normal": (Setting("mean", float, doc="mean (before truncation)"),
               Setting("std", float, minimum=0.0, doc="standard deviation (before truncation)"),
               Setting("low", float, None, doc="lower bound (truncated normal)"),
               Setting("high", float, None, doc="upper bound (truncated normal)")),
    "uniform": (Setting("low", float, doc="lower bound"), Setting("high", float, doc="upper bound (above low)")),
    "choice": (),                # values (and weights) are lists, checked below
    "seed": (),
}


# Distributions whose draws are floats: refused for an integer field (a draw of 3.7 for a seed would make
# every case an error row).
FLOAT_DRAWS = ("normal", "uniform")


class CampaignError(ValueError):
    """A campaign spec that cannot be run; the message names the source and the field. `errors`: each bad
    field's SpecError (empty for an error of the whole file)."""

    def __init__(self, message: str, errors: tuple[SpecError, ...] = ()):
        super().__init__(message)
        self.errors = tuple(errors)


@dataclass(frozen=True)
class Dispersion:
    path: str
    dist: str
    mean: float | None = None
    std: float | None = None
    low: float | None = None
    high: float | None = None
    values: tuple = ()
    weights: tuple | None = None

    def edges(self) -> list[tuple[str, Any]]:
        """(what, value) pairs a draw can reach at its edges, checked before anything runs."""
        if self.dist == "normal":
            return [(f"{name} {value!r}", value) for name, value in
                    (("mean", self.mean), ("low", self.low), ("high", self.high)) if value is not None]
        if self.dist == "uniform":
            return [(f"low {self.low!r}", self.low), (f"high {self.high!r}", self.high)]
        if self.dist == "choice":
            return [(f"value {v!r}", v) for v in self.values]
        return [("seed 0", 0), (f"seed {SEED_MAX}", SEED_MAX)]

    def to_dict(self) -> dict[str, Any]:
        fields = {"normal": ("mean", "std", "low", "high"), "uniform": ("low", "high"),
                  "choice": ("values", "weights"), "seed": ()}[self.dist]
        out: dict[str, Any] = {"dist": self.dist}
        for name in fields:
            value = getattr(self, name)
            if value is not None:
                out[name] = list(value) if isinstance(value, tuple) else value
        return out


@dataclass(frozen=True)
class Cell:
    index: int
    label: str
    values: tuple[tuple[str, Any], ...]      # (path, value)


@dataclass(frozen=True)
class CampaignSpec:
    name: str
    description: str
    base_ref: str
    base: Mapping[str, Any]                  # the base scenario's dict form (validated)
    seed: int
    cases: int
    fixed: tuple[tuple[str, Any], ...]       # `set`
    grid: tuple[tuple[str, tuple], ...]      # `cells`: (path, values)
    dispersions: tuple[Dispersion, ...]
    controllers: tuple[tuple[str, tuple[tuple[str, Any], ...]], ...]
    scoring: tuple[tuple[str, Any], ...]     # the deck fields named in `scoring:`, (name, value)

    @property
    def cells(self) -> list[Cell]:
        if not self.grid:
            return [Cell(0, "all", ())]
        paths = [path for path, _ in self.grid]
        short = [p.rsplit(".", 1)[-1] for p in paths]
        names = short if len(set(short)) == len(short) else paths
        return [Cell(i, ", ".join(f"{n}={v}" for n, v in zip(names, combo, strict=True)),
                     tuple(zip(paths, combo, strict=True)))
                for i, combo in enumerate(itertools.product(*(values for _, values in self.grid)))]

    @property
    def n_cells(self) -> int:
        return math.prod(len(values) for _, values in self.grid)

    @property
    def controller_names(self) -> list[str]:
        return [name for name, _ in self.controllers]

    @property
    def total_cases(self) -> int:
        return self.cases * self.n_cells

    def cell_of(self, case_id: int) -> int:
        return case_id % self.n_cells

    def draw_of(self, case_id: int) -> int:
        return case_id // self.n_cells

    def with_cases(self, cases: int) -> CampaignSpec:
        if not 1 <= cases <= 10_000_000:
            raise CampaignError(f"--cases: got {cases}; allowed: an integer in [1, 1e+07]")
        return replace(self, cases=cases)

    def to_dict(self) -> dict[str, Any]:
        """The spec in its file form, with the base scenario it resolved to (`base_scenario`)."""
        return {"name": self.name, "description": self.description, "base": self.base_ref, "seed": self.seed,
                "cases": self.cases, "set": dict(self.fixed),
                "cells": {path: list(values) for path, values in self.grid},
                "dispersions": {d.path: d.to_dict() for d in self.dispersions},
                "controllers": {name: dict(overrides) for name, overrides in self.controllers},
                "scoring": dict(self.scoring), "base_scenario": copy.deepcopy(dict(self.base))}


def set_path(data: dict, path: str, value: Any) -> None:
    """data[a][b]... = value for path 'a.b...', making the mappings on the way; a key 'faults[2]' is entry 2 of
    the list `faults` (which must have it: `set: {faults: [...]}` gives the entries their paths address)."""
    keys = path.split(".")
    for key in keys[:-1]:
        indexed = re.fullmatch(r"(\w+)\[(\d+)\]", key)
        if indexed is not None:
            entries, index = data.get(indexed[1]) or [], int(indexed[2])
            if not isinstance(entries, list) or index >= len(entries) or not isinstance(entries[index], dict):
                raise SpecError(path, f"no entry {key} (the case's scenario has {len(entries)} "
                                      f"{indexed[1]}); give the entries in set: {{{indexed[1]}: [...]}}")
            data = entries[index]
            continue
        data = data.setdefault(key, {})
        if not isinstance(data, dict):
            raise SpecError(path, f"{key} is not a section")
    data[keys[-1]] = copy.deepcopy(value)


def _mapping(value: Any, field: str) -> Mapping:
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise SpecError(field, f"expected a mapping, got {type(value).__name__}")
    return value


def _path(key: Any, field: str) -> str:
    if not isinstance(key, str) or not key or any(not part for part in key.split(".")):
        raise SpecError(f"{field}.{key}", "expected a dotted scenario path such as uav.altitude")
    return key


def _scalar_list(values: Any, field: str) -> tuple:
    if not isinstance(values, list) or not values:
        raise SpecError(field, f"got {values!r}; allowed: a non-empty list")
    for v in values:
        if isinstance(v, float) and not math.isfinite(v):
            raise SpecError(field, f"got {v!r}; allowed: finite values")
    kinds = {type(v).__name__ if not isinstance(v, (int, float)) or isinstance(v, bool) else "number"
             for v in values}
    if len(kinds) > 1:
        raise SpecError(field, f"mixed kinds {sorted(kinds)}; allowed: values of one kind")
    return tuple(values)


def _dispersion(path: str, raw: Any) -> Dispersion:
    field = f"dispersions.{path}"
    raw = dict(_mapping(raw, field))
    dist = Setting("dist", str, choices=DISTRIBUTIONS).check(raw.pop("dist", None), f"{field}.")
    target = setting_at(path)
    if dist in FLOAT_DRAWS and target is not None and target.kind is not float:
        words = {int: "an integer", bool: "a true/false", str: "a text"}[target.kind]
        raise SpecError(f"{field}.dist", f"got {dist!r}, whose draws are numbers with a fraction; {path} is "
                                         f"{words} field: allowed: 'choice' of its values"
                                         + (" or 'seed' (an integer draw)" if target.kind is int else ""))
    if dist == "choice":
        unknown = set(raw) - {"values", "weights"}
        if unknown:
            raise SpecError(f"{field}.{sorted(unknown)[0]}", "unknown key; allowed keys: dist, values, weights")
        values = _scalar_list(raw.get("values"), f"{field}.values")
        weights = raw.get("weights")
        if weights is not None:
            weight = Setting("weights", float, minimum=0.0)
            if not isinstance(weights, list) or len(weights) != len(values):
                raise SpecError(f"{field}.weights", f"got {weights!r}; allowed: one weight per value")
            weights = tuple(weight.check(w, f"{field}.") for w in weights)
            if sum(weights) <= 0.0:
                raise SpecError(f"{field}.weights", "allowed: weights with a positive sum")
        return Dispersion(path, dist, values=values, weights=weights)
    params = check_section(DISTRIBUTION_SETTINGS[dist], raw, prefix=f"{field}.")
    low, high = params.get("low"), params.get("high")
    if low is not None and high is not None and not low < high:
        raise SpecError(f"{field}.high", f"got {high!r}; allowed: above low ({low!r})")
    mean = params.get("mean")
    if dist == "normal" and ((low is not None and mean < low) or (high is not None and mean > high)):
        raise SpecError(f"{field}.mean", f"got {params['mean']!r}; allowed: inside [low, high]")
    return Dispersion(path, dist, **params)


def _base_scenario(ref: str, base_dir: Path) -> dict:
    try:
        if ref.endswith((".yaml", ".yml")) or "/" in ref:
            path = Path(ref) if Path(ref).is_absolute() else base_dir / ref
            return load_scenario(path).to_dict()
        return shipped_scenario(ref).to_dict()
    except ScenarioError as error:
        raise SpecError("base", str(error)) from None


def _check_scenarios(spec: CampaignSpec) -> None:
    """Every edge value through the scenario's validation: each alone on base + set (so that the field to blame
    is the one named), then a typical case of every cell with every controller (for what only fails together)."""
    found = Collector()
    scoring = {scoring_path(name): value for name, value in spec.scoring}

    def probe(what: str, *layers: Mapping[str, Any], scored: bool = True) -> bool:
        data = copy.deepcopy(dict(spec.base))
        try:
            # in the order a case is made (sampling.case_dict): a controller's override of a `set` value wins
            for layer in (dict(spec.fixed), *layers, scoring if scored else {}):
                for path, value in layer.items():
                    set_path(data, path, value)
            scenario_from_dict(data, source="scenario")
        except (ScenarioError, SpecError) as error:
            found.errors.append(SpecError(what, f"the scenario refuses it: "
                                                f"{str(error).removeprefix('scenario: ')}"))
            return False
        return True

    if not probe("set", {}, scored=False):
        found.raise_any()           # every other probe would say the same
    if not probe("scoring", {}):       # name the scoring key whose scenario field was refused
        error = found.errors.pop()
        field = str(error).split("the scenario refuses it: ", 1)[1].split(":", 1)[0]
        name = field.rsplit(".", 1)[-1]
        found.errors.append(SpecError(f"scoring.{name}", str(error).removeprefix("scoring: "))
                            if name in dict(spec.scoring) else error)
        found.raise_any()
    for path, values in spec.grid:
        for value in values:
            probe(f"cells.{path} = {value!r}", {path: value})
    for d in spec.dispersions:
        for what, value in d.edges():
            probe(f"dispersions.{d.path} ({what})", {d.path: value})
    typical = {d.path: d.edges()[0][1] for d in spec.dispersions}
    for name, overrides in spec.controllers:
        probe(f"controllers.{name}", dict(scenario_overrides(overrides)))
        flown = dict(overrides).get("controller.kind", dict(spec.fixed).get("controller.kind",
                                                                            spec.base["controller"]["kind"]))
        found.errors.extend(check_kind_params(name, overrides, flown))
    found.raise_any()               # a typical case fails for the reasons above: they are the ones to fix
    for name, overrides in spec.controllers:
        for cell in spec.cells:
            if not probe(f"controllers.{name} in cell {cell.label} with the dispersions' first edges",
                         {**typical, **dict(cell.values)}, dict(scenario_overrides(overrides))):
                break               # one cell says it; the others would repeat it
    found.raise_any()


def spec_from_dict(data: Any, source: str = "campaign", base_dir: Path = Path("."),
                   base_scenario: Mapping | None = None) -> CampaignSpec:
    """A validated CampaignSpec; CampaignError names the source and the field (every bad field found in one
    pass: its `errors`). `base_scenario` (a scenario's dict form, as campaign.json keeps it) is used instead of
    resolving `base` again."""
    try:
        return _spec(data, base_dir, base_scenario)
    except SpecError as error:
        raise CampaignError(f"{source}: {error}", error.errors) from None


def _spec(data: Any, base_dir: Path, base_scenario: Mapping | None) -> CampaignSpec:
    if not isinstance(data, Mapping):
        raise SpecError("<root>", f"expected a mapping, got {type(data).__name__}")
    found = Collector()
    known = {s.name for s in TOP_SETTINGS} | set(STRUCTURED) | {"base_scenario"}
    for key in data:
        if key not in known:
            found.errors.append(SpecError(shown(key).strip("'"), "unknown key; allowed keys: "
                                          + ", ".join(sorted(known - {"base_scenario"}))))
    top: dict[str, Any] = {}
    base: dict | None = None
    with found.check():
        top = check_section(TOP_SETTINGS, {k: v for k, v in data.items() if k in {s.name for s in TOP_SETTINGS}})
    with found.check():
        if base_scenario is not None:
            base = dict(base_scenario)
        elif "base" in top:
            base = _base_scenario(top["base"], base_dir)
    fixed: tuple = ()
    grid: tuple = ()
    dispersions: list[Dispersion] = []
    controllers: list = []
    scoring = None
    with found.check():
        fixed = tuple((_path(k, "set"), v) for k, v in _mapping(data.get("set"), "set").items())
    with found.check():
        grid = tuple((_path(k, "cells"), _scalar_list(v, f"cells.{k}"))
                     for k, v in _mapping(data.get("cells"), "cells").items())
    with found.check():
        for k, v in _mapping(data.get("dispersions"), "dispersions").items():
            with found.check():
                dispersions.append(_dispersion(_path(k, "dispersions"), v))
    with found.check():
        raw_controllers = _mapping(data.get("controllers"), "controllers")
        if not raw_controllers:
            raise SpecError("controllers", "missing; allowed: a mapping of names to scenario overrides, "
                                           "e.g. {lqti: {controller.kind: lqti}}")
        for name, overrides in raw_controllers.items():
            if not isinstance(name, str) or not name.strip():
                raise SpecError(f"controllers.{shown(name)}", "allowed: a non-empty name")
            field = f"controllers.{name}"
            controllers.append((name, tuple((_path(k, field), v) for k, v in _mapping(overrides, field).items())))
    with found.check():
        given = _mapping(data.get("scoring"), "scoring")
        scoring = tuple((k, v) for k, v in check_section(SCORING_SETTINGS, given, prefix="scoring.").items()
                        if k in given)
    seen: dict[str, str] = {}
    groups = [("set", [p for p, _ in fixed]), ("cells", [p for p, _ in grid]),
              ("dispersions", [d.path for d in dispersions])]
    for group, paths in groups:
        for path in paths:
            if path in seen:
                found.errors.append(SpecError(f"{group}.{path}", f"already given in {seen[path]}; a field has "
                                                                 "one source"))
            seen[path] = group
    for name, _ in scoring or ():
        if scoring_path(name) in seen:
            found.errors.append(SpecError(f"scoring.{name}", f"{scoring_path(name)} already given in "
                                                             f"{seen[scoring_path(name)]}; a field has one source"))
    for name, overrides in controllers:
        for path, _ in overrides:
            if path in seen and seen[path] != "set":
                found.errors.append(SpecError(f"controllers.{name}.{path}", f"already given in {seen[path]}"))
    found.raise_any()
    assert base is not None and scoring is not None     # raise_any raised if either check failed
    spec = CampaignSpec(name=top["name"], description=top["description"], base_ref=top["base"], base=base,
                        seed=top["seed"], cases=top["cases"], fixed=fixed, grid=grid, dispersions=tuple(dispersions),
                        controllers=tuple(controllers), scoring=scoring)
    _check_scenarios(spec)
    return spec


def load_spec(path: str | Path) -> CampaignSpec:
    """Read and validate a campaign YAML file."""
    path = Path(path)
    data = load_yaml(path, CampaignError, "campaign file")
    return spec_from_dict(data, source=str(path), base_dir=path.resolve().parent)
