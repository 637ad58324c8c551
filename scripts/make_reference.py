"""Write docs/reference.md (every scenario field, campaign field and result column) and docs/parameters.md.

    scripts/run.sh python scripts/make_reference.py            # rewrites both pages
    scripts/run.sh python scripts/make_reference.py --check    # exit 1 if either is not current

Nothing on the page is typed here: each table row is one `acls_graph.spec.Setting` of a scenario
section (`acls_sim.scenario.SECTIONS`, the `faults:` entries) or of the campaign spec (its top level,
its distributions, its scoring), or one declared result column (`acls_tools.campaign.cases`
and `scoring`), with its type, default, unit, allowed range or choices and doc as declared. The
prose around the tables says only what the declarations cannot: how the sections fit together.
docs/parameters.md is every node's ROS parameters, from each node's settings (its module's `SETTINGS` and a
controller node's kind's; the
launcher's node table, `acls_bringup.launcher.graph.NODES`, and the replay node), beside the value
its shipped params file sets. It imports the nodes, hence rclpy; reference.md needs no ROS.
tests/test_reference.py checks that the shipped pages are this script's output, so they are
current whenever the suite passes.
"""
from __future__ import annotations

import argparse
import sys
from collections.abc import Iterable
from pathlib import Path

from acls_graph import controllers
from acls_graph.spec import Setting
from acls_sim.air_spec import AIR_SETTINGS
from acls_sim.faults import FAULT_SETTINGS
from acls_sim.scenario import SEA_MOVES_THE_DECK, SECTIONS
from acls_tools.campaign.cases import IDENTITY, MEASURED, MEASURED_NAMES
from acls_tools.campaign.scoring import METRICS, SCORING_SETTINGS, Column
from acls_tools.campaign.spec import DISTRIBUTION_SETTINGS, TOP_SETTINGS

ROOT = Path(__file__).resolve().parent.parent
PAGE = ROOT / "docs" / "reference.md"
PARAMETERS_PAGE = ROOT / "docs" / "parameters.md"
GENERATOR = "scripts/make_reference.py"

# What a section's declarations cannot say about themselves: where its defaults come from when a field has none.
SECTION_NOTES = {
    "carrier": "With `sea.kind: spectrum` the sea moves the deck: " + ", ".join(f"`{n}`" for n in SEA_MOVES_THE_DECK)
               + " then default to 0 and must stay 0.",
    "sea": "With `kind: paper_heave` (the default) no other field may be given. With `kind: spectrum`, a field "
           "marked *preset* takes its value from `sea_state` (`significant_height`, `peak_period`) or `ship` "
           "(`ship_length`, `lever_arm`) unless stated (`custom` states them), and `gamma` from the DNV rule; "
           "the checks between fields (Hs inside the sea state's band, Tp no steeper than waves can be, the "
           "lever arm on the ship) name the range the other field implies.",
    "deck_measurement": "Used only on a sea (`sea.kind: spectrum`).",
}
PRESET = {"sea": "*preset*"}        # a section whose fields without a default are filled in before the check


# the reference documents acls itself, whatever outside controller packages this environment has installed
BUILT_IN = {k.name for k in controllers.BUILT_IN}
BUILT_IN_TARGETS = {t: k for t, k in controllers.fault_targets().items()
                    if t in BUILT_IN or t not in controllers.kinds()}


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def _value(value) -> str:
    if value is None:
        return "none"
    if isinstance(value, bool):
        return "`true`" if value else "`false`"
    if isinstance(value, str):
        return f"`{value}`" if value else "`\"\"`"
    if isinstance(value, float):
        return f"`{value:g}`"
    return f"`{value}`"


def _allowed(setting: Setting) -> str:
    if setting.choices is not None:
        return ", ".join(f"`{c}`" for c in setting.choices)
    if setting.kind is bool:
        return "`true`, `false`"
    if setting.kind is str:
        return "text"
    if setting.minimum is None and setting.maximum is None:
        return "any"
    def bound(x: float) -> str:
        return f"{int(x)}" if setting.kind is int else f"{x:g}"

    lo = "-inf" if setting.minimum is None else bound(setting.minimum)
    hi = "inf" if setting.maximum is None else bound(setting.maximum)
    return f"[{lo}, {hi}]"


def settings_table(settings: Iterable[Setting], missing: str = "required") -> list[str]:
    lines = ["| field | type | default | unit | allowed | meaning |", "|---|---|---|---|---|---|"]
    for s in settings:
        default = missing if s.required else _value(s.default)
        lines.append(f"| `{s.name}` | {s.kind.__name__} | {default} | {_cell(s.unit)} | {_cell(_allowed(s))} "
                     f"| {_cell(s.doc)} |")
    return lines


def columns_table(columns: Iterable[Column]) -> list[str]:
    lines = ["| column | type | unit | meaning |", "|---|---|---|---|"]
    for c in columns:
        measured = " *Measured on the machine: never compared by `rerun`.*" if c.name in MEASURED_NAMES else ""
        lines.append(f"| `{c.name}` | {c.kind} | {_cell(c.unit)} | {_cell(c.doc)}{measured} |")
    return lines


def page() -> str:
    out = [
        "# Reference: scenario fields, campaign fields, campaign result columns",
        "",
        f"Generated by `scripts/run.sh python {GENERATOR}` from the declarations themselves (each row one",
        "`acls_graph.spec.Setting` or one result column, as the code declares it); do not edit it by hand:",
        "`tests/test_reference.py` fails when this page is not the script's output. A field without a",
        "default is *required*. A bad value is refused before anything starts, naming the field and what is",
        "allowed. Units are SI; angles are in degrees in files (fields ending in `_deg`) and radians inside.",
        "",
        "## Scenario files",
        "",
        "A scenario file (the shipped ones: `src/acls_sim/scenarios/*.yaml`) has a `name` (default: the",
        "file's stem), the sections below (each may be left out, then every field takes its default) and an",
        "optional `faults:` list. `scripts/fly.sh --scenario NAME|FILE` flies one. With `base: NAME|FILE`",
        "(a shipped scenario, or a file relative to this one) the file is its base's sections with its own",
        "fields on top: a mapping merged key by key, anything else (a value, the `faults:` list) replaced;",
        "the base's name is not inherited (`ss5_carrier_airwake.yaml` is `ss5_carrier` and an `air:`).",
        "",
    ]
    for section, settings in SECTIONS.items():
        out += [f"### `{section}`", ""]
        if section in SECTION_NOTES:
            out += [SECTION_NOTES[section], ""]
        out += settings_table(settings, PRESET.get(section, "required")) + [""]
    out += [
        "### `air` (optional)",
        "",
        "Without an `air:` section the UAV flies in still air, as the paper does. With it, the wind over deck",
        "and each component of the MIL-F-8785C carrier landing disturbance (3.7.4) and of Dryden turbulence",
        "(3.7.3), each switched on alone. The wake's components (burble, periodic, random wake) are a",
        "carrier's and are refused on another ship; the periodic one needs the sea's pitch. Shipped:",
        "`ss5_carrier_airwake`, `paper_airwake`.",
        "",
    ]
    out += settings_table(AIR_SETTINGS) + [""]
    out += [
        "### `faults` (a list of entries)",
        "",
        "Each entry injects one fault from sim time `start` to `end` (inclusive); what each kind does is in",
        "[faults.md](faults.md#injected-faults). The kinds each target accepts (the built-in controller kinds; an",
        "outside kind declares its own):",
        "",
        "| target | kinds |",
        "|---|---|",
    ]
    out += [f"| `{target}` | " + ", ".join(f"`{k}`" for k in kinds) + " |"
            for target, kinds in BUILT_IN_TARGETS.items()]
    out += [""] + settings_table(FAULT_SETTINGS) + [""]
    out += [
        "## Campaign specs",
        "",
        "A campaign spec (the shipped ones: `campaigns/*.yaml`; the format with an example:",
        "[campaigns/README.md](../campaigns/README.md)). `set`, `cells`, `dispersions` and `controllers` address",
        "scenario fields by dotted path (`uav.altitude`, `sea.sea_state`): the values they take are checked",
        "against the scenario tables above. A path has one source among them, except that a controller may",
        "replace a `set` value for itself. A list entry is addressed by its index: with",
        "`set: {faults: [{target: mpc, kind: silent, start: 22.0, duration: 0.5}]}`, cells and dispersions may",
        "vary `faults[0].kind`, `faults[0].start`, `faults[0].duration` (`campaigns/mpc_outage.yaml`).",
        "A controller's `params.<kind>.<setting>` sets one of its kinds' settings instead (the node parameters",
        "of [parameters.md](parameters.md): `params.acls.dmc_enabled: false`), checked against that setting.",
        "",
        "### Top level",
        "",
    ]
    out += settings_table(TOP_SETTINGS) + [""]
    out += [
        "### `dispersions`",
        "",
        "Each dispersed path is `{dist: KIND, ...}`. `choice` takes `values` (a non-empty list of one kind)",
        "and optional `weights` (one non-negative weight per value, positive sum); `seed` draws an integer in",
        "[0, 2**31 - 1] and takes nothing else. The other kinds' fields:",
        "",
    ]
    for dist, settings in DISTRIBUTION_SETTINGS.items():
        if settings:
            out += [f"`dist: {dist}`", ""] + settings_table(settings) + [""]
    out += ["### `scoring`", "", "The deck's geometry and limits each landing is scored on.", ""]
    out += settings_table(SCORING_SETTINGS) + [""]
    out += [
        "## Campaign result columns",
        "",
        "`DIR/results/part-*.parquet`, one row per landing (case and controller). Each column's unit and",
        "meaning are also in the Parquet schema, as field metadata `unit` and `doc`",
        "(`pyarrow.parquet.read_schema(PART).field(NAME).metadata`). Types are Arrow's; a metric a landing",
        "does not have is NaN (floats) or null.",
        "",
        "### Which landing, how it ended",
        "",
    ]
    out += columns_table(IDENTITY) + ["", "### Scoring", ""] + columns_table(METRICS) + [""]
    out += [
        "### The case's parameters",
        "",
        "One column per cell path and per dispersed path of the spec, named by the path (`uav.altitude`):",
        "its type from the values it can take, its unit and meaning the scenario field's above.",
        "",
        "### Measured on the machine",
        "",
    ]
    out += columns_table(MEASURED) + [""]
    return "\n".join(out)


def _params_file(config: str) -> Path:
    from acls_bringup.launcher.graph import PARAMS_DIR, PARAMS_PACKAGE
    return ROOT / "src" / PARAMS_PACKAGE / PARAMS_DIR / config


def _params_file_values(config: str, node: str) -> dict:
    import yaml

    data = yaml.safe_load(_params_file(config).read_text()) or {}
    return dict((data.get(node) or {}).get("ros__parameters") or {})


def parameters_page() -> str:
    """The nodes' parameters: imports every node module (rclpy)."""
    from acls_bringup.launcher.graph import NODES
    from acls_graph.recording.replay_node import REPLAY_SETTINGS

    # a node's settings: its module's and, for a controller node, its kind's (NodeSpec.settings)
    nodes = [(spec.name, spec.package, spec.executable, tuple(spec.settings().values()), spec.config)
             for spec in NODES]
    nodes.append(("replay", "acls_graph", "replay", REPLAY_SETTINGS, None))
    out = [
        "# Reference: node parameters",
        "",
        f"Generated by `scripts/run.sh python {GENERATOR}` from each node's settings (its module's",
        "`SETTINGS`, and a controller node's kind's); do not edit it",
        "by hand (`tests/test_reference.py` fails when this page is not the script's output). *default* is the",
        "declaration's (what a node started without a params file gets); *params file* is the value the",
        "shipped params file sets, which the launcher and `ros2 run ... --params-file` use (your own: launcher",
        "`--config-dir DIR`). A bad or unknown parameter stops the node, and the launcher before it starts",
        "anything, naming the parameter and what is allowed. Every node also takes `use_sim_time`. The",
        "launcher sets some of them from its own options on top of the params file",
        "(`acls_bringup.launcher.graph.node_overrides`: the scenario, the controller, lock-step, the lease, ...).",
        "Scenario fields (the flight itself) are in [reference.md](reference.md).",
        "",
    ]
    for name, package, executable, settings, config in nodes:
        shipped = _params_file_values(config, name) if config else {}
        where = f"`{_params_file(config).relative_to(ROOT)}`" if config else "no params file"
        out += [f"## `{name}`", "", f"Executable `{executable}` of `{package}`; {where}.", ""]
        if not settings:
            out += ["No parameters of its own.", ""]
            continue
        out += ["| parameter | type | default | params file | unit | allowed | meaning |",
                "|---|---|---|---|---|---|---|"]
        for s in settings:
            default = "required" if s.required else _value(s.default)
            value = _value(shipped[s.name]) if s.name in shipped else ""
            out.append(f"| `{s.name}` | {s.kind.__name__} | {default} | {value} | {_cell(s.unit)} "
                       f"| {_cell(_allowed(s))} | {_cell(s.doc)} |")
        if name == "replay":        # a string array, which a Setting cannot declare (the node declares it itself)
            from acls_graph.recording.replay_node import TOPICS_PARAMETER
            out.append(f"| `{TOPICS_PARAMETER}` | string array | `[]` |  |  | recorded topic names | "
                       "topics replayed; empty: all |")
        out.append("")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="exit 1 if the page is not current; write nothing")
    args = parser.parse_args(argv)
    stale = 0
    for path, text in ((PAGE, page()), (PARAMETERS_PAGE, parameters_page())):
        if args.check:
            current = path.is_file() and path.read_text() == text
            stale += not current
            print(f"{path}: {'current' if current else 'NOT current: run ' + GENERATOR}")
        else:
            path.write_text(text)
            print(f"wrote {path}")
    return 1 if stale else 0


if __name__ == "__main__":
    sys.exit(main())
