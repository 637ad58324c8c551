"""The campaign report: printed tables, PNG figures and one offline HTML page, read from DIR's results.

    python -m acls_tools.campaign report DIR [--out DIR/report]

Writes `index.html` (inline CSS and script only, no network: it reads offline), the PNGs
of `figures`, `summary.json` with every number of the tables and `verdicts.md`, the verdict table in
Markdown (`markdown`) for a README or a review. The field's verdicts
(acls_sim.verdict) are counted per cell and controller with their Wilson intervals; the
failure list (every landing whose verdict is not a trap or a clean landing on a spot) is
sortable by any column, filterable by text and verdict, and each row carries its rerun
command with a copy button. Each cell's deck is the one its rows were scored on.
"""
from __future__ import annotations

import html
import json
import math
import shlex
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from acls_sim.verdict import VERDICTS

from . import figures
from .markdown import verdict_table
from .statistics import PERCENTILE_METRICS, RATES, Group, failure_mask, geometry_of, summarise
from .store import ResultStore

FAILURE_COLUMNS = (("case_id", "case", "{:d}"), ("cell", "cell", "{}"), ("controller", "controller", "{}"),
                   ("failure", "failure", "{}"), ("outcome", "outcome", "{}"), ("reason", "reason", "{}"),
                   ("vertical_error", "vertical error m", "{:+.3f}"), ("sink_rate_relative", "sink rate m/s", "{:.2f}"),
                   ("touchdown_x_on_deck", "x on deck m", "{:+.1f}"), ("hook_to_ramp", "hook to ramp m", "{:.2f}"),
                   ("ramp_clearance_min", "minimum m", "{:.2f}"), ("ramp_distance", "ramp aft m", "{:.1f}"))
MAX_HTML_FAILURES = 5000
DISPLAY = {"max_abs_elevator": ("deg", math.degrees(1.0)), "mpc_step_time_p99": ("ms", 1e3)}   # SI -> the edge


def columns_of(table) -> dict[str, np.ndarray]:
    return {name: table.column(name).to_numpy(zero_copy_only=False) for name in table.column_names}


def rerun_command(directory: Path, case_id: int, controller: str) -> str:
    return (f"python -m acls_tools.campaign rerun {shlex.quote(str(directory))} --case {case_id} "
            f"--controller {shlex.quote(controller)}")


def _fmt(value, fmt: str) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "inf" if value == math.inf else ("-inf" if value == -math.inf else "-")
    try:
        return fmt.format(value)
    except (ValueError, TypeError):
        return str(value)


def _rate_text(rate) -> str:
    if not rate.total:
        return "-"
    return f"{rate.count}/{rate.total} {100 * rate.value:.1f}% [{100 * rate.low:.1f}, {100 * rate.high:.1f}]"


def _prob_text(p: float) -> str:
    if not math.isfinite(p):
        return "-"
    return "< 1e-99" if p < 1e-99 else f"{p:.2e}"


def _shown(name: str, unit: str, values: dict[str, float]) -> tuple[str, list[float]]:
    """A percentile row in the unit shown (degrees, milliseconds) instead of SI."""
    unit, scale = DISPLAY.get(name, (unit, 1.0))
    return unit, [v * scale for v in values.values()]


def text_tables(groups: list[Group], failures: list[dict], directory: Path, shown: int = 20) -> str:
    width = max([len(f"{g.cell} / {g.controller}") for g in groups] + [10])
    lines = ["outcome rates per cell / controller: count/N rate [95 % Wilson interval]"]
    for g in groups:
        lines.append(f"  {g.cell + ' / ' + g.controller:<{width}}  N {g.landings}")
        lines.append("    " + "   ".join(f"{r.replace('_', ' ')} {_rate_text(g.rates[r])}" for r in RATES[:4]))
        lines.append("    " + "   ".join(f"{r.replace('_', ' ')} {_rate_text(g.rates[r])}" for r in RATES[4:]))
        for kind, rate in g.wave_off_reasons.items():
            lines.append(f"    wave-off: {kind}: {_rate_text(rate)}")
    lines.append("verdicts per cell / controller: count/N rate [95 % Wilson interval]")
    for g in groups:
        lines.append(f"  {g.cell + ' / ' + g.controller:<{width}}  "
                     + "   ".join(f"{v.replace('_', ' ')} {_rate_text(g.verdicts[v])}" for v in VERDICTS
                                  if g.verdicts[v].count))
    lines.append("Durand-Teper probabilities from fitted Gaussians (touchdowns):")
    lines.append(f"  {'':<{width}}  {'ramp strike':>11} {'h < h_min':>10} {'hard':>10} {'bolter':>10}   n")
    for g in groups:
        f = g.fitted
        lines.append(f"  {g.cell + ' / ' + g.controller:<{width}}  {_prob_text(f['ramp_strike'].probability):>11} "
                     f"{_prob_text(f['ramp_clearance_below_min'].probability):>10} "
                     f"{_prob_text(f['hard_landing'].probability):>10} {_prob_text(f['bolter'].probability):>10}"
                     f"   {f['hard_landing'].n}")
    for name, label, unit, _, _ in PERCENTILE_METRICS:
        levels = list(next(iter(groups)).percentiles[name]) if groups else []
        lines.append(f"{label} ({_shown(name, unit, {})[0]}) over touchdowns: " + " ".join(f"{lv:>9}" for lv in levels))
        for g in groups:
            lines.append(f"  {g.cell + ' / ' + g.controller:<{width}}  "
                         + " ".join(f"{_fmt(v, '{:9.4g}'):>9}" for v in _shown(name, unit, g.percentiles[name])[1]))
    lines.append(f"failures (verdict not a trap or a clean spot landing): {len(failures)}")
    for row in failures[:shown]:
        lines.append(f"  case {row['case_id']} {row['controller']} [{row['cell']}] {row['failure']}: "
                     f"{row['reason']}\n    {rerun_command(directory, row['case_id'], row['controller'])}")
    if len(failures) > shown:
        lines.append(f"  ... {len(failures) - shown} more in the HTML report")
    return "\n".join(lines)


_CSS = """
body { font-family: sans-serif; margin: 1.5em auto; max-width: 1100px; color: #222; }
table { border-collapse: collapse; margin: 1em 0; font-size: 0.9em; }
th, td { border: 1px solid #bbb; padding: 0.2em 0.5em; text-align: right; }
th:first-child, td:first-child, td.text { text-align: left; }
thead th { background: #eee; }
#failures thead th { cursor: pointer; user-select: none; }
#failures thead th[aria-sort=ascending]::after { content: " \\25B2"; }
#failures thead th[aria-sort=descending]::after { content: " \\25BC"; }
.note { color: #555; font-size: 0.9em; }
figure { margin: 1.5em 0; } figure img { max-width: 100%; border: 1px solid #ddd; }
code.cmd { font-size: 0.85em; } button.copy { font-size: 0.8em; margin-left: 0.4em; }
pre { background: #f6f6f6; padding: 0.5em; overflow-x: auto; font-size: 0.85em; }
"""

# Sorting (numbers as numbers), filtering (text and outcome) and copying, without any network access.
_SCRIPT = """
(function () {
  var table = document.getElementById('failures');
  if (!table) return;
  var body = table.tBodies[0], rows = Array.prototype.slice.call(body.rows);
  var text = document.getElementById('filter-text'), outcome = document.getElementById('filter-outcome');
  var count = document.getElementById('filter-count');
  function key(row, i) { var c = row.cells[i]; var v = c.getAttribute('data-value');
    if (v === null) return c.textContent.toLowerCase(); var n = parseFloat(v); return isNaN(n) ? v : n; }
  Array.prototype.forEach.call(table.tHead.rows[0].cells, function (th, i) {
    th.addEventListener('click', function () {
      var asc = th.getAttribute('aria-sort') !== 'ascending';
      Array.prototype.forEach.call(table.tHead.rows[0].cells, function (o) { o.removeAttribute('aria-sort'); });
      th.setAttribute('aria-sort', asc ? 'ascending' : 'descending');
      rows.sort(function (a, b) { var x = key(a, i), y = key(b, i);
        if (typeof x !== typeof y) { x = String(x); y = String(y); }
        return (x < y ? -1 : x > y ? 1 : 0) * (asc ? 1 : -1); });
      rows.forEach(function (r) { body.appendChild(r); });
    });
  });
  function apply() { var t = text.value.toLowerCase(), o = outcome.value, shown = 0;
    rows.forEach(function (r) { var ok = (!t || r.textContent.toLowerCase().indexOf(t) >= 0)
        && (!o || r.getAttribute('data-outcome') === o);
      r.style.display = ok ? '' : 'none'; if (ok) shown++; });
    count.textContent = shown + ' of ' + rows.length + ' shown'; }
  text.addEventListener('input', apply); outcome.addEventListener('change', apply); apply();
  table.addEventListener('click', function (ev) {
    var b = ev.target; if (!b.classList || !b.classList.contains('copy')) return;
    var cmd = b.parentNode.querySelector('code').textContent;
    function done() { b.textContent = 'copied'; setTimeout(function () { b.textContent = 'copy'; }, 1500); }
    if (navigator.clipboard && window.isSecureContext) { navigator.clipboard.writeText(cmd).then(done, fallback); }
    else { fallback(); }
    function fallback() { var area = document.createElement('textarea'); area.value = cmd;
      document.body.appendChild(area); area.select(); try { document.execCommand('copy'); done(); } catch (e) {}
      document.body.removeChild(area); }
  });
})();
"""


def _html_rates(groups: list[Group]) -> str:
    e = html.escape
    head = "".join(f"<th>{e(r.replace('_', ' '))}</th>" for r in RATES)
    body = "".join(f"<tr><td class=text>{e(g.cell)}</td><td class=text>{e(g.controller)}</td><td>{g.landings}</td>"
                   + "".join(f"<td>{e(_rate_text(g.rates[r]))}</td>" for r in RATES) + "</tr>" for g in groups)
    reasons = "".join(f"<tr><td class=text>{e(g.cell)}</td><td class=text>{e(g.controller)}</td>"
                      f"<td class=text>{e(kind)}</td><td>{e(_rate_text(rate))}</td></tr>"
                      for g in groups for kind, rate in g.wave_off_reasons.items())
    out = (f'<table id="rates"><thead><tr><th>cell</th><th>controller</th><th>N</th>{head}</tr></thead>'
           f"<tbody>{body}</tbody></table>")
    if reasons:
        out += ('<table id="wave-off-reasons"><thead><tr><th>cell</th><th>controller</th><th>wave-off reason</th>'
                f"<th>rate</th></tr></thead><tbody>{reasons}</tbody></table>")
    return out


def _html_verdicts(groups: list[Group]) -> str:
    e = html.escape
    head = "".join(f"<th>{e(v.replace('_', ' '))}</th>" for v in VERDICTS)
    body = "".join(f"<tr><td class=text>{e(g.cell)}</td><td class=text>{e(g.controller)}</td><td>{g.landings}</td>"
                   + "".join(f"<td>{e(_rate_text(g.verdicts[v]))}</td>" for v in VERDICTS) + "</tr>" for g in groups)
    return (f'<table id="verdicts"><thead><tr><th>cell</th><th>controller</th><th>N</th>{head}</tr></thead>'
            f"<tbody>{body}</tbody></table>")


def _html_decks(columns, cells: list[tuple[int, str]]) -> str:
    e = html.escape
    rows = []
    for cell, label in cells:
        mask = columns["cell_index"] == cell
        g = geometry_of(columns, mask)
        ramps = np.asarray(columns["ramp_distance"][mask], float) if "ramp_distance" in columns else np.array([])
        ramps = ramps[np.isfinite(ramps)]
        ramp = (f"{ramps.min():.1f}-{ramps.max():.1f}" if ramps.size and ramps.max() > ramps.min()
                else f"{g.ramp_distance:.1f}")
        wires = (f"{g.wire_count} wires {g.wire_spacing:g} m apart, target wire {g.target_wire} at "
                 f"{g.target_wire_distance:+g} m" if g.has_wires else "a landing spot, no wires")
        rows.append(f"<tr><td class=text>{e(label)}</td><td>{e(ramp)}</td><td class=text>{e(wires)}</td>"
                    f"<td>{g.ramp_clearance_min:g}</td><td>{g.sink_rate_limit:g}</td><td>{g.hook_offset:g}</td></tr>")
    return ('<table id="decks"><thead><tr><th>cell</th><th>ramp aft of the aim point m</th><th>wires</th>'
            "<th>minimum ramp clearance m</th><th>hard landing above m/s</th><th>hook below reference m</th>"
            "</tr></thead><tbody>" + "".join(rows) + "</tbody></table>")


def _html_fitted(groups: list[Group]) -> str:
    e = html.escape
    names = (("ramp_strike", "ramp strike"), ("ramp_clearance_below_min", "clearance below minimum"),
             ("hard_landing", "hard landing"), ("bolter", "bolter"))
    head = "".join(f"<th>{label}</th><th>fit mean, sigma</th>" for _, label in names)
    body = "".join(f"<tr><td class=text>{e(g.cell)}</td><td class=text>{e(g.controller)}</td>"
                   + "".join(f"<td>{_prob_text(g.fitted[k].probability)}</td>"
                             f"<td>{_fmt(g.fitted[k].mean, '{:.3g}')}, {_fmt(g.fitted[k].sigma, '{:.3g}')} "
                             f"(n {g.fitted[k].n})</td>" for k, _ in names) + "</tr>" for g in groups)
    return (f'<table id="durand-teper"><thead><tr><th>cell</th><th>controller</th>{head}</tr></thead>'
            f"<tbody>{body}</tbody></table>")


def _html_percentiles(groups: list[Group]) -> str:
    e = html.escape
    out = []
    for name, label, unit, _, _ in PERCENTILE_METRICS:
        levels = list(groups[0].percentiles[name]) if groups else []
        head = "".join(f"<th>{lv}</th>" for lv in levels)
        body = "".join(f"<tr><td class=text>{e(g.cell)}</td><td class=text>{e(g.controller)}</td>"
                       + "".join(f"<td>{_fmt(v, '{:.4g}')}</td>" for v in _shown(name, unit, g.percentiles[name])[1])
                       + "</tr>" for g in groups)
        out.append(f"<h3>{e(label)} ({e(_shown(name, unit, {})[0])})</h3><table class=percentiles "
                   f"data-metric={e(name)}><thead><tr>"
                   f"<th>cell</th><th>controller</th>{head}</tr></thead><tbody>{body}</tbody></table>")
    return "\n".join(out)


def _html_failures(failures: list[dict], directory: Path) -> str:
    e = html.escape
    outcomes = sorted({row["failure"] for row in failures})
    options = "".join(f'<option value="{e(o)}">{e(o)}</option>' for o in outcomes)
    head = "".join(f"<th>{e(label)}</th>" for _, label, _ in FAILURE_COLUMNS) + "<th>rerun</th>"
    body = []
    for row in failures[:MAX_HTML_FAILURES]:
        cells = []
        for key, _, fmt in FAILURE_COLUMNS:
            value = row[key]
            number = isinstance(value, (int, float)) and not isinstance(value, bool)
            attr = f' data-value="{value!r}"' if number and math.isfinite(value) else ""
            cls = "" if number else " class=text"
            cells.append(f"<td{cls}{attr}>{e(_fmt(value, fmt))}</td>")
        command = rerun_command(directory, row["case_id"], row["controller"])
        cells.append(f'<td class=text><code class="cmd">{e(command)}</code><button class="copy" type="button">'
                     f"copy</button></td>")
        body.append(f'<tr data-outcome="{e(row["failure"])}">' + "".join(cells) + "</tr>")
    more = (f'<p class="note">showing the first {MAX_HTML_FAILURES} of {len(failures)}</p>'
            if len(failures) > MAX_HTML_FAILURES else "")
    return (f'<p><label>filter <input id="filter-text" type="search" placeholder="text in any column"></label> '
            f'<label>failure <select id="filter-outcome"><option value="">any</option>{options}</select></label> '
            f'<span id="filter-count" class="note"></span></p>{more}'
            f'<table id="failures"><thead><tr>{head}</tr></thead><tbody>\n' + "\n".join(body) + "\n</tbody></table>")


@dataclass
class CampaignReport:
    index: Path
    groups: list[Group]
    failures: list[dict]
    text: str


def build_report(directory: str | Path, out: str | Path | None = None) -> CampaignReport:
    directory = Path(directory)
    store = ResultStore(directory)
    meta = store.read_meta()
    spec = store.spec()
    columns = columns_of(store.read())
    out = Path(out) if out is not None else directory / "report"
    out.mkdir(parents=True, exist_ok=True)
    groups = summarise(columns)
    bad = np.flatnonzero(failure_mask(columns))
    failures = [{key: _plain(columns[key][i]) for key, _, _ in FAILURE_COLUMNS if key != "failure"} for i in bad]
    for i, row in zip(bad, failures, strict=True):
        verdict = columns["verdict"][i] if "verdict" in columns else None
        row["failure"] = verdict if verdict is not None else row["outcome"]      # error, crashed: no verdict
    cells = sorted({(int(c), str(n)) for c, n in zip(columns["cell_index"], columns["cell"], strict=True)})
    controllers = sorted({(int(k), str(n))
                          for k, n in zip(columns["controller_index"], columns["controller"], strict=True)})
    pictures = [
        (figures.fig_cdfs(columns, cells, controllers, out),
         "Empirical CDFs of |vertical error| and of the sink rate relative to the deck, per cell and controller."),
        (figures.fig_deck(columns, cells, controllers, out),
         "Touchdown dispersion on the deck: where the hook meets the deck against the sink rate; the ramp, "
         "the wires (target in bold) and the hard-landing limit drawn."),
        (figures.fig_rates(groups, controllers, out), "Outcome rates with their 95 % Wilson intervals."),
    ]
    text = text_tables(groups, failures, directory)
    e = html.escape
    parts = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
             f"<title>acls campaign {e(spec.name)}</title>", f"<style>{_CSS}</style></head><body>",
             f"<h1>Campaign {e(spec.name)}</h1>",
             f'<p class="note">{e(spec.description)}</p>',
             f"<p>{len(columns['case_id'])} landings: {len(cells)} cell(s) x {len(controllers)} controller(s); "
             f"root seed {spec.seed}; base scenario <code>{e(spec.base_ref)}</code>; commit "
             f"<code>{e(str(meta.get('commit')))}</code>{' (dirty)' if meta.get('commit_dirty') else ''}.</p>",
             "<h2>Deck per cell (as scored: each ship's own)</h2>", _html_decks(columns, cells),
             "<h2>Verdicts</h2>", _html_verdicts(groups),
             "<h2>Outcome rates</h2>", _html_rates(groups),
             "<h2>Durand-Teper probabilities (fitted Gaussians, touchdowns)</h2>", _html_fitted(groups),
             '<p class="note">A Gaussian fitted to the touchdowns turned into the probability of the event; it '
             "reaches below what the counts can show only as far as the dispersion is Gaussian (the spread of a "
             "sigma fitted to N points is about 1/sqrt(2N)).</p>",
             "<h2>Percentiles over the touchdowns</h2>", _html_percentiles(groups),
             f"<h2>Failure list ({len(failures)})</h2>",
             '<p class="note">Every landing whose verdict is not a trap (or a clean landing on a spot): bolter, ramp '
             "strike, hard landing, clearance below the minimum, wave-off, no landing; and every error or crash. "
             "Click a heading to sort; the command reruns the case alone.</p>",
             _html_failures(failures, directory), "<h2>Figures</h2>"]
    for name, caption in pictures:
        parts.append(f'<figure><img src="{e(name)}" alt="{e(caption)}"><figcaption>{e(caption)}</figcaption></figure>')
    parts.append("<h2>Campaign as run</h2><details><summary>spec, versions, machine (campaign.json)</summary>"
                 f"<pre>{e(json.dumps(meta, indent=2))}</pre></details>")
    parts.append(f"<script>{_SCRIPT}</script></body></html>")
    index = out / "index.html"
    index.write_text("\n".join(parts))
    summary = [{**{k: v for k, v in asdict(grp).items()
                   if k not in ("rates", "wave_off_reasons", "fitted", "verdicts")},
                "rates": {k: asdict(r) for k, r in grp.rates.items()},
                "verdicts": {k: asdict(r) for k, r in grp.verdicts.items()},
                "wave_off_reasons": {k: asdict(r) for k, r in grp.wave_off_reasons.items()},
                "fitted": {k: asdict(f) for k, f in grp.fitted.items()}} for grp in groups]
    (out / "summary.json").write_text(json.dumps(_clean({"groups": summary, "failures": failures}), indent=2,
                                                 allow_nan=False) + "\n")
    (out / "verdicts.md").write_text(verdict_table(groups))
    return CampaignReport(index, groups, failures, text)


def _plain(value):
    return value.item() if isinstance(value, np.generic) else value


def _clean(value):
    """JSON-safe: NaN -> null, infinities -> "inf" / "-inf"."""
    value = _plain(value)
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None if math.isnan(value) else ("inf" if value > 0 else "-inf")
    return value
