"""The campaign's verdict table in Markdown: one row per cell and controller, ready for a README or a review.

`report` writes it as `DIR/report/verdicts.md` beside `summary.json`, built from the same Groups,
so a table quoted in a document is the output of one command anyone can re-run. Rates are in %
of the group's landings by the field's verdict (acls_sim.verdict; the Wilson intervals are in the
HTML report); vertical error and sink rate are percentiles over the touchdowns, the hook's ramp
clearance its low tail over them.
"""
from __future__ import annotations

import math

from acls_sim.verdict import SUCCESSES

from .statistics import Group

# (verdict names counted together, column heading)
RATE_COLUMNS = ((SUCCESSES, "trap / landed"), (("bolter",), "bolter"), (("wave_off",), "wave-off"),
                (("ramp_strike",), "ramp strike"), (("hard_landing",), "hard landing"),
                (("low_clearance",), "clearance below min"), (("no_landing",), "no landing"))
HEADINGS = ("cell", "controller", *(heading for _, heading in RATE_COLUMNS), "\\|vertical error\\| p50 / p95 m",
            "sink rate p95 m/s", "ramp clearance p5 / p1 m")


def _value(value: float | None, fmt: str) -> str:
    return "" if value is None or not math.isfinite(value) else fmt.format(value)


def _rate(group: Group, names: tuple[str, ...]) -> str:
    count = sum(group.verdicts[name].count for name in names)
    return f"{100.0 * count / group.landings:.1f}" if group.landings else ""


def verdict_table(groups: list[Group]) -> str:
    """The Markdown table of `groups` (a header, a rule and one row per group)."""
    rows = ["| " + " | ".join(HEADINGS) + " |", "|" + "---|" * len(HEADINGS)]
    for g in groups:
        dz, sink, ramp = (g.percentiles[name] for name in ("vertical_error", "sink_rate_relative", "hook_to_ramp"))
        cells = [g.cell, g.controller, *(_rate(g, names) for names, _ in RATE_COLUMNS),
                 f"{_value(dz.get('p50'), '{:.3f}')} / {_value(dz.get('p95'), '{:.3f}')}",
                 _value(sink.get("p95"), "{:.2f}"),
                 f"{_value(ramp.get('p5'), '{:.2f}')} / {_value(ramp.get('p1'), '{:.2f}')}"]
        rows.append("| " + " | ".join(cells) + " |")
    return "\n".join(rows) + "\n"
