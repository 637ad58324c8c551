"""Campaigns flown through the node graph (`campaign run --graph`): the rows equal the runner campaign's on the
same cases, floats bit for bit (the graph lands like the runner, and the recording is scored by the runner's
own scoring), with a graph per landing on a leased domain of its own, two at once on two workers; the bags
kept as --keep-bags says, each with its scenario and its launch log."""
from __future__ import annotations

from pathlib import Path

import pytest

from acls_control.campaign.__main__ import main
from acls_control.campaign.store import ResultStore, differences, table_differences
from acls_graph.recording import read_run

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


def test_a_graph_campaign_of_single_process_graphs_on_two_workers_gives_the_runners_rows(runner_rows, tmp_path):
    out = tmp_path / "graph"
    rows = campaign(out, *CELLS, "--workers", "2", "--graph", "--single-process")
    assert table_differences(runner_rows, rows) == []
    landings = rows.to_pylist()
    assert sorted(r["outcome"] for r in landings) == ["touchdown"] * 3 + ["wave_off"]
    for row in landings:
        if row["outcome"] == "wave_off":          # a failure: its recording kept, with the case's scenario
            run_dir = Path(row["run_dir"])
            assert read_run(run_dir / "run.mcap").complete
            assert (run_dir.parent / "scenario.yaml").is_file() and (run_dir.parent / "launch.log").is_file()
        else:
            assert row["run_dir"] is None
    assert sorted(p.name for p in (out / "graph").iterdir()) == [Path(r["run_dir"]).parent.name
                                                                 for r in landings if r["run_dir"]]


def test_a_graph_campaign_of_one_process_per_node_gives_the_runners_row_and_keeps_every_bag(runner_rows, tmp_path):
    out = tmp_path / "graph"
    rows = campaign(out, "--cell", "kind=frozen, max_mpc_failures=10", "--controller", "lqti+mpc",
                    "--workers", "1", "--graph", "--keep-bags", "all")
    (row,) = rows.to_pylist()
    (stored,) = [r for r in runner_rows.to_pylist() if (r["case_id"], r["controller"]) == (row["case_id"],
                                                                                            row["controller"])]
    assert differences(stored, row) == []
    assert row["outcome"] == "touchdown" and read_run(Path(row["run_dir"]) / "run.mcap").complete
    assert (Path(row["run_dir"]) / "logs" / "sim_node.log").is_file()      # one process per node: their logs


def test_graph_only_options_are_refused_without_graph(tmp_path, capsys):
    assert main(["run", OUTAGE, "--out", str(tmp_path / "c"), "--single-process"]) == 2
    assert "--single-process and --keep-bags: allowed only with --graph" in capsys.readouterr().err
    assert not (tmp_path / "c").exists()
