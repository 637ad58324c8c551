"""python -m acls_tools.validate FILE...: check scenarios and campaign specs without flying anything.

Each file is read by the one loader (`acls_graph.loader`) and checked as the
launcher and the campaign tool would check it: every field's range and every
rule across fields (`acls_sim.scenario_rules`; a campaign's base scenario, set
values, cells, dispersions and controllers through the scenario's own checks; a
scenario's own `base:` resolved as the launcher resolves it). Every error of a
file is listed, one line each, `FILE: FIELD: what is wrong; allowed: ...`. A file
is a campaign spec when its top level has a key only a spec has (`controllers`,
`cases`, `cells`, ...), else a scenario. Exit status 0 when every file is valid,
1 when any is not (2: no file given).
"""
from __future__ import annotations

import argparse
import sys
from collections.abc import Mapping
from pathlib import Path

from acls_graph.loader import LoadError, load_yaml
from acls_sim.scenario import ScenarioError, load_scenario

from .campaign.spec import CampaignError, spec_from_dict

CAMPAIGN_KEYS = ("controllers", "cases", "cells", "dispersions", "set", "scoring", "seed")   # a scenario has none


def check_file(path: Path) -> tuple[str, list[str]]:
    """(what the file is, its errors: each `FIELD: message`, or the whole file's one error)."""
    try:
        data = load_yaml(path, "scenario or campaign file")
    except LoadError as error:
        return "file", [str(error).removeprefix(f"{path}: ")]
    campaign = isinstance(data, Mapping) and any(key in data for key in CAMPAIGN_KEYS)
    try:
        if campaign:
            spec = spec_from_dict(data, source=str(path), base_dir=path.resolve().parent)
            return f"campaign {spec.name!r}, {spec.total_cases} cases x {len(spec.controllers)} controllers", []
        scenario = load_scenario(path)
        return f"scenario {scenario.name!r}", []
    except (ScenarioError, CampaignError) as error:
        what = "campaign" if campaign else "scenario"
        if error.errors:
            return what, [str(e) for e in error.errors]
        return what, [str(error).removeprefix(f"{path}: ")]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m acls_tools.validate", description=__doc__.splitlines()[0],
                                     epilog="exit status: 0 every file valid, 1 any file invalid, 2 usage")
    parser.add_argument("files", nargs="+", type=Path, metavar="FILE", help="scenario or campaign YAML file")
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    bad = 0
    for path in args.files:
        what, errors = check_file(path)
        if not errors:
            print(f"{path}: ok ({what})")
            continue
        bad += 1
        print(f"{path}: {len(errors)} error{'s' if len(errors) > 1 else ''} ({what})")
        for error in errors:
            print(f"{path}: {error}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
