"""Campaigns flown through the node graph (`campaign run --graph`): the rows equal the runner campaign's on the
same cases, floats bit for bit (the graph lands like the runner, and the recording is scored by the runner's
own scoring), with a graph per landing on a leased domain of its own, two at once on two workers; the bags
kept as --keep-bags says, each with its scenario and its launch log."""
from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from acls_graph.recording import read_run
from acls_tools.campaign.__main__ import main
from acls_tools.campaign.store import ResultStore, differences, table_differences
from harness import alive, clock_reaches, dask_cluster, wait_until

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parent.parent
OUTAGE = str(ROOT / "campaigns" / "mpc_outage.yaml")
# one case in each: the MPC silent for 10 steps waves off (a failure, its bag kept); a frozen command lands
CELLS = ("--cell", "kind=silent, max_mpc_failures=10", "--cell", "kind=frozen, max_mpc_failures=10")


def campaign(out: Path, *args: str) -> list[dict]:
    assert main(["run", OUTAGE, "--out", str(out), "--cases", "1", "--no-progress", *args]) == 0
    return ResultStore(out).read()


@pytest.fixture(scope="module")
def runner_rows(tmp_path_factory):
    return campaign(tmp_path_factory.mktemp("runner") / "c", *CELLS, "--workers", "1")


@pytest.mark.slow
def test_a_graph_campaign_of_twenty_cases_on_two_workers_gives_the_runners_rows(tmp_path):
    """20 cases (10 a cell) with the outage: 20 single-process graphs on two workers, rows equal to the runner
    campaign's; each failure's bag kept with its scenario and launch log, nothing else."""
    twenty = ("--cases", "10", "--controller", "lqti+mpc")
    runner = campaign(tmp_path / "runner", *CELLS, *twenty, "--workers", "2")
    out = tmp_path / "graph"
    rows = campaign(out, *CELLS, *twenty, "--workers", "2", "--graph", "--single-process")
    assert table_differences(runner, rows) == []
    landings = rows.to_pylist()
    assert len(landings) == 20 and len({r["case_id"] for r in landings}) == 20
    outcomes = [r["outcome"] for r in landings]
    assert "touchdown" in outcomes and "wave_off" in outcomes and set(outcomes) <= {"touchdown", "wave_off"}
    for row in landings:
        if row["outcome"] == "wave_off":          # a failure: its recording kept, with the case's scenario
            run_dir = Path(row["run_dir"])
            assert read_run(run_dir / "run.mcap").complete
            assert (run_dir.parent / "scenario.yaml").is_file() and (run_dir.parent / "launch.log").is_file()
        else:
            assert row["run_dir"] is None
    assert sorted(p.name for p in (out / "graph").iterdir()) == sorted(Path(r["run_dir"]).parent.name
                                                                       for r in landings if r["run_dir"])


def test_an_arm_with_its_own_kind_settings_flies_them_through_the_graph_as_through_the_runner(tmp_path):
    """`params.mpc.<setting>` in an arm reaches the MPC node of each case's graph: the rows equal the runner
    campaign's, and differ from the arm without it."""
    import yaml

    spec = yaml.safe_load(Path(OUTAGE).read_text())
    spec["controllers"] = {"clean": {"controller.kind": "lqti+mpc", "faults": []},
                           "clean-stiff": {"controller.kind": "lqti+mpc", "faults": [],
                                           "params.mpc.elevator_increment_weight": 5000.0}}
    path = tmp_path / "arms.yaml"
    path.write_text(yaml.safe_dump(spec))
    cell = ("--cell", "kind=frozen, max_mpc_failures=10", "--cases", "1", "--no-progress")
    assert main(["run", str(path), "--out", str(tmp_path / "runner"), *cell, "--workers", "1"]) == 0
    assert main(["run", str(path), "--out", str(tmp_path / "graph"), *cell, "--workers", "1", "--graph",
                 "--single-process"]) == 0
    runner, graph = (ResultStore(tmp_path / name).read() for name in ("runner", "graph"))
    assert table_differences(runner, graph) == []
    clean, stiff = runner.to_pylist()
    assert (clean["controller"], stiff["controller"]) == ("clean", "clean-stiff")
    assert clean["vertical_error"] != stiff["vertical_error"]


@pytest.mark.slow
def test_a_graph_campaign_on_a_real_dask_cluster_gives_the_runners_rows(runner_rows, tmp_path):
    """The same cases on two Dask workers started with the `dask` CLI, each flying single-process graphs on
    leased domains of its own: the runner campaign's rows, both workers used."""
    with dask_cluster(tmp_path, 2, worker_env=dict(os.environ, OPENBLAS_NUM_THREADS="1")) as address:
        rows = campaign(tmp_path / "dask", *CELLS, "--scheduler", address, "--batch-size", "1", "--graph",
                        "--single-process")
    assert table_differences(runner_rows, rows) == []
    assert len(set(rows.column("worker").to_pylist())) == 2


def test_graph_only_options_are_refused_without_graph(tmp_path, capsys):
    assert main(["run", OUTAGE, "--out", str(tmp_path / "c"), "--single-process"]) == 2
    assert "--single-process and --keep-bags: allowed only with --graph" in capsys.readouterr().err
    assert not (tmp_path / "c").exists()


def _descendant(root: int, name: str) -> int | None:
    """The pid of a process whose command line names `name` and which descends from `root` (the driver, its
    fork server, a pool worker, the node), if there is one now."""
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            if name not in (entry / "cmdline").read_bytes().decode(errors="replace"):
                continue
            pid = int(entry.name)
            while pid > 1:
                pid = int((Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[1])
                if pid == root:
                    return int(entry.name)
        except (OSError, ValueError, IndexError):
            continue
    return None


def _domain_of(pid: int) -> int:
    environ = Path(f"/proc/{pid}/environ").read_bytes().split(b"\0")
    (domain,) = [int(e.split(b"=", 1)[1]) for e in environ if e.startswith(b"ROS_DOMAIN_ID=")]
    return domain


@pytest.mark.slow
def test_a_node_that_dies_in_a_graph_campaign_is_a_crashed_row_with_what_it_wrote_kept(tmp_path):
    """The LQTI node SIGKILLed in flight (its graph past step 100, followed on the worker's leased domain): the
    landing is a `crashed` row naming the node, whatever the graph's guards made of the loss, its folder
    (scenario, launch log, the node logs) kept although --keep-bags none, the campaign exit status 3."""
    out = tmp_path / "c"
    driver = subprocess.Popen([sys.executable, "-m", "acls_tools.campaign", "run", OUTAGE, "--out", str(out),
                               "--cases", "1", "--cell", "kind=frozen, max_mpc_failures=10", "--controller",
                               "lqti+mpc", "--workers", "1", "--graph", "--keep-bags", "none", "--no-progress"],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        found: list[int] = []
        wait_until(lambda: found.append(_descendant(driver.pid, "lqti_node") or 0) or found[-1] > 0, 120.0,
                   "the campaign's lqti_node process")
        assert clock_reaches(_domain_of(found[-1]), 100) >= 100, "the campaign's graph never reached step 100"
        os.kill(found[-1], signal.SIGKILL)
        _, err = driver.communicate(timeout=180)
    finally:
        if driver.poll() is None:
            driver.kill()
    assert driver.returncode == 3, err
    (row,) = ResultStore(out).read().to_pylist()
    assert row["outcome"] == "crashed" and "lqti_node exited with code -9 during the run" in row["reason"], row
    assert math.isnan(row["touchdown_time"]), row    # no half-flown landing scored as if it were one
    kept = Path(row["run_dir"])
    assert (kept / "logs" / "lqti_node.log").is_file() or (kept / "launch.log").is_file(), sorted(kept.rglob("*"))


def _descendants(root: int) -> list[int]:
    """Every process descending from `root` now."""
    parents = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                parents[int(entry.name)] = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, ValueError, IndexError):
                continue
    found, frontier = [], [root]
    while frontier:
        children = [pid for pid, parent in parents.items() if parent in frontier]
        found += children
        frontier = children
    return found


@pytest.mark.slow
def test_a_graph_campaign_whose_driver_is_sigkilled_leaves_no_process_and_resumes_to_the_runners_rows(
        runner_rows, tmp_path):
    """The driver SIGKILLed while a worker's graph (one process per node) flies: the worker, its launcher and
    every node go with it; the same command then flies the campaign to the runner campaign's row, its bag
    kept as --keep-bags all says, with each node's log."""
    out = tmp_path / "c"
    command = [sys.executable, "-m", "acls_tools.campaign", "run", OUTAGE, "--out", str(out), "--cases", "1",
               "--cell", "kind=frozen, max_mpc_failures=10", "--controller", "lqti+mpc", "--workers", "1",
               "--graph", "--keep-bags", "all", "--no-progress"]
    driver = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        wait_until(lambda: _descendant(driver.pid, "sim_node") is not None, 120.0, "the campaign's sim_node")
        family = _descendants(driver.pid)
        driver.kill()
        driver.wait()
    finally:
        if driver.poll() is None:
            driver.kill()
    wait_until(lambda: not [p for p in family if alive(p)], 10.0,
               lambda: f"processes left by the killed driver: {[p for p in family if alive(p)]}")
    resumed = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    (row,) = ResultStore(out).read().to_pylist()
    (stored,) = [r for r in runner_rows.to_pylist() if (r["case_id"], r["controller"]) == (row["case_id"],
                                                                                            row["controller"])]
    assert differences(stored, row) == []
    assert row["outcome"] == "touchdown" and read_run(Path(row["run_dir"]) / "run.mcap").complete
    assert (Path(row["run_dir"]) / "logs" / "sim_node.log").is_file()      # one process per node: their logs
