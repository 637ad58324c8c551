"""Campaign engine and store: identical rows on 1 and 2 workers and on a real Dask cluster, a SIGKILLed driver
resumed, poison cases recorded, a case rerun alone bit for bit, and the report."""
from __future__ import annotations

import json
import math
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from acls_tools.campaign.cases import CRASH_SWITCH
from acls_tools.campaign.run import run_campaign
from acls_tools.campaign.sampling import case_parameters, case_scenario
from acls_tools.campaign.spec import CampaignError, spec_from_dict
from acls_tools.campaign.store import ResultStore, table_differences
from harness import dask_cluster

ROOT = Path(__file__).resolve().parent.parent
# every Python package of the workspace, from its sources (an ament_python package has a setup.py)
PYTHONPATH = os.pathsep.join(str(p.parent) for p in sorted((ROOT / "src").glob("*/setup.py")))
STIFFNESS_MIN = 1e-4      # the scenario's lower bound on carrier.heave_stiffness
SPEC = {
    "name": "tiny", "base": "paper", "seed": 20261214, "cases": 7,
    "cells": {"controller.glide_slope_deg": [3.0, 3.5]},
    "dispersions": {
        "uav.altitude": {"dist": "normal", "mean": 80.0, "std": 4.0, "low": 70.0, "high": 90.0},
        "carrier.heave": {"dist": "uniform", "low": -3.0, "high": 3.0},
        # the poison that raises: an unbounded normal whose draws below the scenario's minimum are refused
        "carrier.heave_stiffness": {"dist": "normal", "mean": 0.36, "std": 0.4},
    },
    "controllers": {"lqti": {"controller.kind": "lqti"}},
}


def child_env(**extra) -> dict:
    env = dict(os.environ, PYTHONPATH=PYTHONPATH, OPENBLAS_NUM_THREADS="1", **extra)
    env.pop(CRASH_SWITCH, None)
    env.update(extra)
    return env


@pytest.fixture(scope="module")
def spec():
    return spec_from_dict(SPEC)


@pytest.fixture(scope="module")
def serial(spec, tmp_path_factory):
    """The campaign flown on one worker: the reference every other way of flying it must reproduce."""
    out = tmp_path_factory.mktemp("serial") / "c"
    run = run_campaign(spec, out, workers=1, batch_size=3)
    return out, ResultStore(out).read(), run


def test_one_and_two_workers_give_the_same_rows_and_errors_are_rows(spec, serial, tmp_path):
    out, table, run = serial
    assert table.num_rows == spec.total_cases and run.tally.landings == spec.total_cases
    two = run_campaign(spec, tmp_path / "two", workers=2, batch_size=2)
    other = ResultStore(two.out).read()
    assert table_differences(other, table) == []
    assert len(set(other.column("worker").to_pylist())) == 2
    # Exactly the cases whose drawn stiffness the scenario refuses are error rows, naming the field.
    rows = table.to_pylist()
    refused = [r["case_id"] for r in rows if not r["carrier.heave_stiffness"] >= STIFFNESS_MIN]
    errors = [r for r in rows if r["outcome"] == "error"]
    assert refused and [r["case_id"] for r in errors] == refused
    assert all("carrier.heave_stiffness" in r["reason"] and r["reason_kind"] == "ScenarioError" for r in errors)
    assert all(r["outcome"] == "touchdown" for r in rows if r["case_id"] not in refused)
    # The drawn parameters stored are those the case draws alone.
    for r in rows[:4]:
        assert r["uav.altitude"] == case_parameters(spec, r["case_id"])["uav.altitude"]


def test_a_real_dask_cluster_gives_the_same_rows_from_two_worker_processes(spec, serial, tmp_path):
    poison = spec.total_cases + 1                # beyond the first campaign; reached by the second
    # A task is bad at the first worker it kills (the default retries it on 3 more), to keep the test short.
    with dask_cluster(tmp_path, 2, scheduler_env=child_env(DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES="0"),
                      worker_env=child_env(**{CRASH_SWITCH: str(poison)})) as address:
        run = run_campaign(spec, tmp_path / "dask", scheduler=address, batch_size=2)
        table = ResultStore(run.out).read()
        assert table_differences(table, serial[1]) == []
        workers = set(table.column("worker").to_pylist())
        assert len(workers) == 2 and f"{socket.gethostname()}:{os.getpid()}" not in workers
        assert run.engine["engine"] == "dask" and run.engine["workers"] == 2
        # A case that kills its Dask worker (KilledWorker) is isolated and recorded; the rest is the same.
        more = run_campaign(spec.with_cases(spec.cases + 1), tmp_path / "dask-crash", scheduler=address,
                            batch_size=2)
        rows = ResultStore(more.out).read()
        outcomes = dict(zip(rows.column("case_id").to_pylist(), rows.column("outcome").to_pylist(), strict=True))
        assert sorted(outcomes) == list(range(spec.total_cases + 2)) and outcomes[poison] == "crashed"
        assert table_differences(rows.slice(0, spec.total_cases), serial[1]) == []


def test_a_case_that_kills_its_worker_is_recorded_as_crashed_and_the_campaign_goes_on(serial, tmp_path):
    table = serial[1]
    ok = [r["case_id"] for r in table.to_pylist() if r["outcome"] == "touchdown"]
    poison = ok[len(ok) // 2]
    out = tmp_path / "crash"
    driver = _cli("run", str(_spec_file(tmp_path)), "--out", str(out), "--workers", "2", "--batch-size", "2",
                  "--no-progress", env={CRASH_SWITCH: str(poison)})
    stdout, stderr = driver.communicate(timeout=120)
    assert driver.returncode == 3, stderr           # every case written, some as error or crashed rows
    assert "crashed 1" in stdout and "error or crashed rows" in stderr
    stored = ResultStore(out).read()
    rows = stored.to_pylist()
    assert [r["case_id"] for r in rows] == list(range(len(rows))) and len(rows) == table.num_rows
    crashed = [r for r in rows if r["outcome"] == "crashed"]
    assert [r["case_id"] for r in crashed] == [poison] and "died" in crashed[0]["reason"]
    keep = [i for i, r in enumerate(rows) if r["case_id"] != poison]
    assert table_differences(stored.take(keep), table.take(keep)) == []


def _spec_file(folder: Path) -> Path:
    path = folder / "tiny.yaml"
    path.write_text(json.dumps(SPEC))                  # JSON is YAML
    return path


def _cli(*args, env: dict | None = None) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "acls_tools.campaign", *args], env=child_env(**(env or {})),
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def test_a_sigkilled_driver_resumes_to_the_same_table(serial, tmp_path):
    spec_file = _spec_file(tmp_path)
    out = tmp_path / "killed"
    driver = _cli("run", str(spec_file), "--out", str(out), "--workers", "2", "--batch-size", "1", "--no-progress")
    results = out / "results"
    deadline = time.monotonic() + 60
    while len(list(results.glob("part-*.parquet"))) < 3 and driver.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    driver.send_signal(signal.SIGKILL)
    driver.wait()
    written = list(results.glob("part-*.parquet"))
    assert 3 <= len(written) < serial[1].num_rows, "the driver should have been killed part way"
    workers = {int(w.rsplit(":", 1)[1]) for p in written for w in pq.read_table(p).column("worker").to_pylist() if w}
    deadline = time.monotonic() + 10
    while any(_alive(pid) for pid in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(_alive(pid) for pid in workers), "the pool's workers outlived their driver"
    resumed = _cli("run", str(spec_file), "--out", str(out), "--workers", "2", "--no-progress")
    stdout, stderr = resumed.communicate(timeout=120)
    # done; the spec's draws include cases the scenario refuses (error rows): exit 3, as the serial run's
    expected = 3 if any(r["outcome"] == "error" for r in serial[1].to_pylist()) else 0
    assert resumed.returncode == expected, stderr
    assert "cases already there" in stdout
    table = ResultStore(out).read()                    # raises if a landing were stored twice
    assert table_differences(table, serial[1]) == []
    assert not list(results.glob("*.tmp"))
    meta = json.loads((out / "campaign.json").read_text())
    assert len(meta["runs"]) == 2 and meta["root_seed"] == SPEC["seed"] and meta["versions"]["numpy"]


def test_a_directory_holds_one_campaign(spec, serial):
    other = spec_from_dict({**SPEC, "seed": 1})
    with pytest.raises(CampaignError, match="differs in: seed"):
        run_campaign(other, serial[0], workers=1)


def test_rerun_reproduces_the_stored_row_bit_for_bit(spec, serial, tmp_path, capsys):
    from acls_sim.scenario import load_scenario
    from acls_tools.campaign.__main__ import main
    from acls_tools.campaign.rerun import case_scenario_file, rerun_case

    out = tmp_path / "copy"
    shutil.copytree(serial[0], out)
    rows = serial[1].to_pylist()
    touchdown = next(r["case_id"] for r in rows if r["outcome"] == "touchdown")
    error = next(r["case_id"] for r in rows if r["outcome"] == "error")
    for case in (touchdown, error):
        assert main(["rerun", str(out), "--case", str(case)]) == 0
        assert "matches the stored row" in capsys.readouterr().out
    # A stored value changed by one bit is caught, and named.
    part = next(p for p in ResultStore(out).parts() if touchdown in pq.read_table(p).column("case_id").to_pylist())
    table = pq.read_table(part)
    column = table.column("vertical_error").to_pylist()
    index = table.column("case_id").to_pylist().index(touchdown)
    column[index] = math.nextafter(column[index], math.inf)
    pq.write_table(table.set_column(table.schema.get_field_index("vertical_error"), "vertical_error",
                                    [column]), part)
    assert not rerun_case(out, touchdown)[0].matches
    assert main(["rerun", str(out), "--case", str(touchdown)]) == 1
    assert "vertical_error" in capsys.readouterr().out
    # The node graph would fly the very same scenario (what --graph hands run_landing).
    path = case_scenario_file(out, touchdown, "lqti")
    assert load_scenario(path) == case_scenario(spec, touchdown, "lqti")
    assert main(["rerun", str(out), "--case", str(spec.total_cases)]) == 2


def test_the_report_lists_every_failure_with_its_rerun_command(serial, tmp_path, capsys):
    from acls_tools.campaign.__main__ import main

    out = tmp_path / "report-copy"
    shutil.copytree(serial[0], out)
    assert main(["report", str(out)]) == 0
    text = capsys.readouterr().out
    assert "outcome rates" in text and "Durand-Teper" in text
    page = (out / "report" / "index.html").read_text()
    errors = [r["case_id"] for r in serial[1].to_pylist() if r["outcome"] == "error"]
    for case in errors:
        assert f"rerun {out} --case {case} --controller lqti" in page
    assert page.count('<tr data-outcome="error">') == len(errors)
    assert "http://" not in page and "https://" not in page and "<script src" not in page
    for name in ("cdf.png", "deck.png", "rates.png"):
        assert (out / "report" / name).stat().st_size > 10_000
    summary = json.loads((out / "report" / "summary.json").read_text())
    assert {g["cell"] for g in summary["groups"]} == {"glide_slope_deg=3.0", "glide_slope_deg=3.5"}
    # The Markdown verdict table: one row per group, its rates those of summary.json's verdicts.
    table = (out / "report" / "verdicts.md").read_text().splitlines()
    assert len(table) == 2 + len(summary["groups"])
    for line, g in zip(table[2:], summary["groups"], strict=True):
        cells = [c.strip() for c in line.strip("|").split("|")]
        assert cells[:2] == [g["cell"], g["controller"]]
        landed = g["verdicts"]["trap"]["count"] + g["verdicts"]["landed"]["count"]
        assert float(cells[2]) == pytest.approx(100.0 * landed / g["landings"], abs=0.05)


def test_a_fault_dispersion_campaign_reruns_its_case_with_the_drawn_fault(tmp_path, capsys):
    """The shipped MPC-outage spec, one cell: the stored row carries the drawn fault, and `rerun --case K` flies
    that fault again to the same row."""
    from acls_tools.campaign.__main__ import main

    out = tmp_path / "outage"
    cell = "kind=silent, max_mpc_failures=60"
    assert main(["run", str(ROOT / "campaigns" / "mpc_outage.yaml"), "--out", str(out), "--cases", "1",
                 "--cell", cell, "--workers", "1", "--no-progress"]) == 0
    (faulted, clean) = sorted(ResultStore(out).read().to_pylist(), key=lambda r: r["controller_index"])
    assert faulted["cell"] == cell and 21.6 <= faulted["faults[0].start"] <= 26.3
    assert faulted["outcome"] == clean["outcome"] == "touchdown"
    # the outage flown by the LQTI: the same case lands, differently
    assert faulted["vertical_error"] != clean["vertical_error"]
    capsys.readouterr()
    assert main(["rerun", str(out), "--case", str(faulted["case_id"])]) == 0
    assert capsys.readouterr().out.count("matches the stored row") == 2
