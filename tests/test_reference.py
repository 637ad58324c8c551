"""docs/reference.md and docs/parameters.md are what scripts/make_reference.py makes of the declarations, and
prose agrees with them.

The pages are generated from the `Setting` tables and the result columns; these tests fail when a
declaration changed and a page was not regenerated, when a declaration lacks what the page needs,
and when a document quotes a default (`section.field` (value unit)) that is not the declared one.
They need no ROS, but for the parameters page's (marked `ros`: it imports the nodes).
"""
from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import pyarrow as pa
import pytest

from acls_sim.scenario import SECTIONS, setting_at
from acls_tools.campaign.cases import row_columns
from acls_tools.campaign.scoring import SCORING_SETTINGS
from acls_tools.campaign.spec import load_spec
from acls_tools.campaign.store import rows_table, schema

ROOT = Path(__file__).resolve().parent.parent
SPECS = sorted((ROOT / "campaigns").glob("*.yaml"))


def _generator():
    spec = importlib.util.spec_from_file_location("make_reference", ROOT / "scripts" / "make_reference.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_checked_in_page_is_the_generated_one():
    generator = _generator()
    assert generator.PAGE.read_text() == generator.page(), "run: scripts/run.sh python scripts/make_reference.py"


@pytest.mark.ros
def test_checked_in_parameters_page_is_the_generated_one():
    generator = _generator()            # the parameters page imports the node modules, hence rclpy
    assert generator.PARAMETERS_PAGE.read_text() == generator.parameters_page(), \
        "run: scripts/run.sh python scripts/make_reference.py"


def test_page_has_every_scenario_field_and_column():
    text = _generator().page()
    for section, settings in SECTIONS.items():
        assert f"### `{section}`" in text
        for setting in settings:
            assert f"| `{setting.name}` | {setting.kind.__name__} |" in text, f"{section}.{setting.name}"
    for spec_path in SPECS:
        for column in row_columns(load_spec(spec_path)):
            if "." not in column.name:           # the case's parameters are described once, not per spec
                assert f"| `{column.name}` | {column.kind} |" in text, column.name


@pytest.mark.parametrize("spec_path", SPECS, ids=lambda p: p.stem)
def test_every_column_is_documented_and_says_its_unit_in_the_parquet_schema(spec_path):
    spec = load_spec(spec_path)
    for column in row_columns(spec):
        assert column.doc, f"{column.name}: no doc"
    fields = {f.name: f for f in schema(spec)}
    assert fields["max_abs_elevator"].metadata[b"unit"] == b"rad"
    assert fields["mpc_step_time_p99"].metadata[b"unit"] == b"s"
    assert fields["touchdown_time"].metadata[b"unit"] == b"s"
    # a cell or dispersed path: the scenario field's unit (a list entry's too: faults[0].start in s)
    units = {name: fields[name].metadata[b"unit"].decode() for name in fields if "." in name}
    assert units == {path: setting_at(path).unit for path in units}
    assert units.get("uav.altitude", "m") == "m" and units.get("faults[0].start", "s") == "s"
    # the metadata survives a table built from rows (what a part is written from)
    assert rows_table(spec, [])["max_abs_elevator"].type == pa.float64()
    assert rows_table(spec, []).schema.field("max_abs_elevator").metadata[b"unit"] == b"rad"


def _declared() -> dict[str, object]:
    settings = {f"{section}.{s.name}": s for section, table in SECTIONS.items() for s in table}
    settings.update({f"scoring.{s.name}": s for s in SCORING_SETTINGS})
    return settings


# `section.field` (value[ unit]...): how the documents quote a default
QUOTE = re.compile(r"`(?P<path>[a-z_]+\.[a-z_]+)` \((?P<value>true|false|[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?)"
                   r"(?: (?P<unit>[^\s),;]+))?")
DOCUMENTS = [ROOT / "README.md", ROOT / "CONTRIBUTING.md", ROOT / "campaigns" / "README.md",
             *sorted(p for p in (ROOT / "docs").glob("*.md") if p.name != "reference.md")]


def test_defaults_quoted_in_documents_are_the_declared_ones():
    declared = _declared()
    quoted = 0
    for document in DOCUMENTS:
        for match in QUOTE.finditer(document.read_text()):
            setting = declared.get(match["path"])
            if setting is None:          # a node parameter or another dotted name: not a declared field
                continue
            where = f"{document.relative_to(ROOT)}: {match.group(0)}"
            value = match["value"]
            if setting.kind is bool:
                assert value == str(setting.default).lower(), f"{where}: declared {setting.default!r}"
            else:
                assert float(value) == float(setting.default), f"{where}: declared {setting.default!r}"
            if match["unit"] and setting.unit:
                assert match["unit"] == setting.unit, f"{where}: declared unit {setting.unit!r}"
            quoted += 1
    assert quoted >= 5, "the documents quote defaults in the form `section.field` (value unit)"


def _anchor(heading: str) -> str:
    """GitHub's anchor of a Markdown heading: lower case, punctuation but - and _ dropped, spaces to -."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def test_links_between_documents_resolve():
    documents = [ROOT / "README.md", ROOT / "CONTRIBUTING.md", ROOT / "campaigns" / "README.md",
                 *sorted((ROOT / "docs").glob("*.md"))]
    broken = []
    for document in documents:
        for target in re.findall(r"\]\(([^)\s]+)\)", document.read_text()):
            if "://" in target:
                continue
            path, _, anchor = target.partition("#")
            linked = (document.parent / path).resolve() if path else document
            if not linked.exists():
                broken.append(f"{document.relative_to(ROOT)}: {target} (no such file)")
            elif anchor and linked.suffix == ".md":
                anchors = {_anchor(h) for h in re.findall(r"^#+ (.*)$", linked.read_text(), re.M)}
                if anchor not in anchors:
                    broken.append(f"{document.relative_to(ROOT)}: {target} (no such heading)")
    assert not broken, broken
