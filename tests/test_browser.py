"""The pages in a real browser (headless Chromium, tests/browser.py): the run report of a fresh landing and the
report of a small campaign load offline, every image with its pixels, no request outside their folder, no console
error, a screenshot beside each; the run page's touchdown table shows touchdown.json; the campaign page sorts,
filters and copies a case's rerun command with its inline script alone."""
from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from browser import Page, check_page, chromium_available, inside

from harness import launched

pytestmark = pytest.mark.skipif(not chromium_available(), reason="no Chromium (scripts/setup.sh --test installs "
                                                                  "Debian's chromium)")
PNG = b"\x89PNG\r\n\x1a\n"
NUMBER = re.compile(r"^[+-]?\d+(\.\d+)?$")


def assert_loads_offline(check) -> None:
    assert check.images and not check.broken_images, check.images
    assert not check.outside, check.outside
    assert not check.console_errors, check.console_errors
    assert check.requests[0] == check.page.as_uri()
    shot = check.screenshot.read_bytes()
    assert check.screenshot.parent == check.page.parent and shot.startswith(PNG) and len(shot) > 10_000


@pytest.mark.ros
@pytest.mark.slow
def test_the_run_report_of_a_fresh_landing_in_a_browser(tmp_path):
    from acls_report.table import TABLE_ROWS, cell

    with launched(tmp_path, "--single-process") as run:
        assert run.communicate() == 0, run.report()
    index = Path(run.printed["report"])
    check = check_page(index)
    assert_loads_offline(check)
    rows = json.loads((index.parent / "touchdown.json").read_text())
    assert rows[0]["outcome"] == "touchdown"
    for key, _, fmt in TABLE_ROWS:
        shown = check.touchdown[key]
        assert shown == [cell(row.get(key), fmt) for row in rows], key
        for text, row in zip(shown, rows, strict=True):          # the numbers are the file's, to the digits shown
            if isinstance(row.get(key), float) and NUMBER.match(text):
                decimals = len(text.split(".")[1]) if "." in text else 0
                assert abs(float(text) - row[key]) <= 0.5 * 10 ** -decimals, (key, text, row[key])


@pytest.fixture(scope="module")
def campaign_report(tmp_path_factory):
    """A small campaign through the runner (LQTI and LQTI+MPC, the vertical window off and on) and its report."""
    campaign = pytest.importorskip("acls_tools.campaign", reason="the campaign package is not merged yet")
    del campaign
    from acls_tools.campaign.report import build_report
    from acls_tools.campaign.run import run_campaign
    from acls_tools.campaign.spec import spec_from_dict

    spec = spec_from_dict({
        "name": "browser", "base": "paper", "seed": 20261215, "cases": 4,
        "cells": {"wave_off.window_enabled": [False, True]},
        "dispersions": {"carrier.heave": {"dist": "uniform", "low": -3.0, "high": 3.0}},
        "controllers": {"lqti": {"controller.kind": "lqti"}, "mpc": {"controller.kind": "lqti+mpc"}}})
    out = tmp_path_factory.mktemp("campaign") / "c"
    run_campaign(spec, out, workers=1)
    report = build_report(out)
    assert len({row["failure"] for row in report.failures}) >= 2, report.failures
    return out, report


@pytest.mark.slow
def test_the_campaign_report_in_a_browser(campaign_report):
    _, report = campaign_report
    check = check_page(report.index)
    assert_loads_offline(check)
    page = report.index.read_text()
    assert "<script" in page and not re.search(r"<script[^>]*\bsrc=", page), "inline script only"


ROWS = """Array.from(document.querySelectorAll('#failures tbody tr')).map(r => ({
    shown: r.style.display !== 'none', outcome: r.dataset.outcome,
    cells: Array.from(r.cells).map(c => [c.textContent, c.getAttribute('data-value')])}))"""


def column(page: Page, heading: str) -> int:
    headings = page.evaluate("Array.from(document.querySelectorAll('#failures thead th')).map(th => th.textContent)")
    return headings.index(heading)


@pytest.mark.slow
def test_the_campaign_failure_list_sorts_filters_and_copies_offline(campaign_report):
    from acls_tools.campaign.report import rerun_command

    directory, report = campaign_report
    with Page(report.index.resolve().as_uri()) as page:
        rows = page.evaluate(ROWS)
        assert len(rows) == len(report.failures) and all(r["shown"] for r in rows)

        error = column(page, "vertical error m")
        for order in ("ascending", "descending"):      # a click sorts by the number, a second click reverses
            page.evaluate(f"document.querySelectorAll('#failures thead th')[{error}].click()")
            values = [float(r["cells"][error][1]) for r in page.evaluate(ROWS) if r["cells"][error][1] is not None]
            assert len(values) >= 2 and values == sorted(values, reverse=order == "descending"), values
        case = column(page, "case")
        page.evaluate(f"document.querySelectorAll('#failures thead th')[{case}].click()")
        cases = [int(r["cells"][case][0]) for r in page.evaluate(ROWS)]
        assert cases == sorted(cases)                  # numerically (10 after 9), not as text

        outcome = report.failures[0]["failure"]
        page.evaluate(f"""(() => {{ const s = document.getElementById('filter-outcome');
            s.value = {json.dumps(outcome)}; s.dispatchEvent(new Event('change')); }})()""")
        shown = [r for r in page.evaluate(ROWS) if r["shown"]]
        assert shown and {r["outcome"] for r in shown} == {outcome}
        assert len(shown) == sum(f["failure"] == outcome for f in report.failures)
        page.evaluate("""(() => { const s = document.getElementById('filter-outcome'); s.value = '';
            s.dispatchEvent(new Event('change')); const t = document.getElementById('filter-text');
            t.value = 'mpc'; t.dispatchEvent(new Event('input')); })()""")
        shown = [r for r in page.evaluate(ROWS) if r["shown"]]
        assert shown and all(any("mpc" in text.lower() for text, _ in r["cells"]) for r in shown)
        assert len(shown) < len(rows)

        # The copy button hands the row's rerun command to the clipboard (recorded here whichever way the page
        # writes it: the asynchronous clipboard or the copy command), and says so.
        controller = column(page, "controller")
        copied = page.evaluate("""(() => {
            window.copied = [];
            if (navigator.clipboard) navigator.clipboard.writeText = t => { window.copied.push(t);
                return Promise.resolve(); };
            document.addEventListener('copy', () => window.copied.push(document.getSelection().toString()));
            const row = Array.from(document.querySelectorAll('#failures tbody tr'))
                .find(r => r.style.display !== 'none');
            row.querySelector('button.copy').click();
            return new Promise(done => setTimeout(() => done({copied: window.copied,
                button: row.querySelector('button.copy').textContent,
                case: row.cells[CASE].textContent, controller: row.cells[CONTROLLER].textContent}), 100));
        })()""".replace("CASE", str(case)).replace("CONTROLLER", str(controller)))
        assert copied["button"] == "copied"
        assert copied["copied"] == [rerun_command(directory, int(copied["case"]), copied["controller"])]
        folder = report.index.resolve().parent
        assert all(inside(url, folder) for url in page.requests) and not page.console_errors
