"""Seeds -> drawn parameters -> the case's scenario.

Case k's seed sequence is `SeedSequence(root, spawn_key=(k,))` (the same as
`SeedSequence(root).spawn(n)[k]`): a case draws the same values whoever flies it, in
whatever batch, on whatever worker, after whatever resume. Each dispersed field draws
from its own child of that sequence, number crc32(path) (spawn_key (k, crc32(path))), so a
field's draws do not depend on which other fields are dispersed or in what order they are
listed. A case's scenario is the base scenario's dict form with, in this order, the spec's
`set` values, the cell's values, the draws and the controller's overrides written in by
dotted path, then validated by `scenario_from_dict`: a drawn value the scenario refuses
makes that case an error row naming the field, not a crash of the campaign.

NumPy promises the same stream only for the same build (and the truncated normal comes
from scipy): campaign.json keeps both versions.
"""
from __future__ import annotations

import copy
import re
import zlib
from pathlib import Path
from typing import Any

import numpy as np
from scipy.stats import truncnorm

from acls_sim.scenario import Scenario, scenario_from_dict

from .kind_params import scenario_overrides
from .scoring import scoring_path
from .spec import SEED_MAX, CampaignSpec, Dispersion, set_path


def case_seed(root: int, case_id: int) -> np.random.SeedSequence:
    return np.random.SeedSequence(root, spawn_key=(case_id,))


def field_generator(root: int, case_id: int, path: str) -> np.random.Generator:
    """The generator a dispersed field draws case `case_id`'s value from."""
    child = case_seed(root, case_id).spawn_key + (zlib.crc32(path.encode()),)
    return np.random.default_rng(np.random.SeedSequence(root, spawn_key=child))


def draw(dispersion: Dispersion, rng: np.random.Generator) -> Any:
    """One value of the dispersion, as a plain Python value (float, int, or the choice's own value)."""
    d = dispersion
    if d.dist == "normal":
        if d.std == 0.0:
            return float(d.mean)
        if d.low is None and d.high is None:
            return float(rng.normal(d.mean, d.std))
        a = -np.inf if d.low is None else (d.low - d.mean) / d.std
        b = np.inf if d.high is None else (d.high - d.mean) / d.std
        return float(truncnorm.rvs(a, b, loc=d.mean, scale=d.std, random_state=rng))
    if d.dist == "uniform":
        return float(rng.uniform(d.low, d.high))
    if d.dist == "choice":
        p = None if d.weights is None else np.asarray(d.weights) / sum(d.weights)
        return d.values[int(rng.choice(len(d.values), p=p))]
    return int(rng.integers(0, SEED_MAX, endpoint=True))


def case_parameters(spec: CampaignSpec, case_id: int) -> dict[str, Any]:
    """The case's cell values and drawn values by dotted path (cells first, then dispersions, in spec order)."""
    if not 0 <= case_id < spec.total_cases:
        raise ValueError(f"case {case_id}: no such case; allowed: 0 to {spec.total_cases - 1}")
    params = dict(spec.cells[spec.cell_of(case_id)].values)
    for d in spec.dispersions:
        params[d.path] = draw(d, field_generator(spec.seed, case_id, d.path))
    return params


def case_dict(spec: CampaignSpec, case_id: int, controller: str, params: dict[str, Any] | None = None) -> dict:
    """The case's scenario in its dict form (unvalidated)."""
    overrides = scenario_overrides(dict(spec.controllers)[controller])     # its kinds' params are not the scenario's
    params = case_parameters(spec, case_id) if params is None else params
    data = copy.deepcopy(dict(spec.base))
    scoring = tuple((scoring_path(name), value) for name, value in spec.scoring)
    for values in (spec.fixed, params.items(), overrides, scoring):
        for path, value in values:
            set_path(data, path, value)
    data["name"] = file_safe(f"{spec.name}-case{case_id}-{controller}")
    return data


def case_scenario(spec: CampaignSpec, case_id: int, controller: str, params: dict[str, Any] | None = None) -> Scenario:
    """The case's validated scenario; ScenarioError names the case and the field a drawn value broke."""
    return scenario_from_dict(case_dict(spec, case_id, controller, params), source=f"case {case_id} ({controller})")


def file_safe(text: str) -> str:
    """`text` with each character a scenario or file name should not hold replaced by '-'."""
    return re.sub(r"[^A-Za-z0-9_.+-]", "-", text)


def write_scenario(scenario: Scenario, path: Path, header: str = "") -> Path:
    """The scenario written as a scenario file (its validated file form), for the node graph to fly."""
    import yaml

    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(header + yaml.safe_dump(scenario.to_dict(), sort_keys=False))
    return path
