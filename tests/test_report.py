"""The report of a run that never touched down: its machine-readable table is strict JSON (null, never NaN), and
runs of the same controller are told apart. No graph is flown: the aborted recording is written here with the
recorder's own writer from the sim's and supervisor's own message converters."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from acls_control.report import RunData, build_report, main
from acls_control.report.load import label_runs
from acls_control.report.table import touchdown_json
from acls_graph.node.runtime import stamp, step_duration_ns
from acls_graph.recording import RunWriter
from acls_graph.topics import DECK_STATE, SCENARIO, TOUCHDOWN, UAV_STATE
from acls_sim.outcome import RunResult, run_result
from acls_sim.plant import Plant

pytestmark = pytest.mark.ros          # message classes and CDR serialisation (no graph, no DDS)

ABORTED_AT = 40                        # the last step the supervisor answered before it went silent


def strict_json(text: str):
    """json.loads as jq and JSON.parse read it: NaN and Infinity are not JSON."""
    def refuse(constant):
        raise ValueError(f"not JSON: {constant}")

    return json.loads(text, parse_constant=refuse)


def record_aborted_run(path: Path, paper) -> RunResult:
    """A run file of the paper approach flown at trim until the sim aborted it (no touchdown, no final phase)."""
    from rclpy.serialization import serialize_message

    from acls_sim.nodes.convert import deck_state_msg, result_msg, scenario_msg, uav_state_msg

    plant = Plant(paper)
    step_ns = step_duration_ns(plant.time_step)
    result = run_result("aborted", "no command from the supervisor for 5 s after step 40", paper.controller.kind,
                        None, None, plant.time_step, ABORTED_AT)
    writer = RunWriter(path, (SCENARIO, UAV_STATE, DECK_STATE, TOUCHDOWN))
    writer.add(SCENARIO.name, serialize_message(scenario_msg(paper)))
    for step in range(ABORTED_AT + 2):
        writer.add(UAV_STATE.name, serialize_message(
            uav_state_msg(step, stamp(step, step_ns), plant.model, plant.uav, plant.applied)))
        writer.add(DECK_STATE.name, serialize_message(
            deck_state_msg(step, stamp(step, step_ns), plant.carrier, plant.deck)))
        plant.advance(plant.model.trim.inputs)
    header = uav_state_msg(ABORTED_AT + 1, stamp(ABORTED_AT + 1, step_ns), plant.model, plant.uav,
                           plant.applied).header
    message = result_msg(header, result)
    assert math.isnan(message.vertical_error)          # the message itself carries NaN for "none"
    writer.add(TOUCHDOWN.name, serialize_message(message))
    writer.finish()
    return result


@pytest.fixture(scope="module")
def aborted(tmp_path_factory, paper):
    path = tmp_path_factory.mktemp("aborted") / "run.mcap"
    return path, record_aborted_run(path, paper)


def test_touchdown_json_of_an_aborted_run_is_strict_json_with_nulls(aborted, tmp_path, capsys):
    path, result = aborted
    assert main([str(path), "--out", str(tmp_path / "report")]) == 0
    out = capsys.readouterr().out
    text = (tmp_path / "report" / "touchdown.json").read_text()
    (row,) = strict_json(text)
    assert row["outcome"] == "aborted" and row["reason"] == result.reason
    assert row["step"] == ABORTED_AT and row["time"] == pytest.approx(ABORTED_AT * 0.02)
    for key in ("x", "vertical_error", "horizontal_error", "sink_rate_relative", "mode_switch_time",
                "mode_switch_step", "solve_time_median_ms"):
        assert row[key] is None, key
    assert {k: row[k] for k in result.to_dict()} == result.to_dict()     # the recorded result, as it was built
    assert row["mpc_steps"] == 0 and row["complete"] is True
    # the printed table and the page show the missing values as missing, not as a number or NaN
    vertical = next(line for line in out.splitlines() if line.startswith("vertical error"))
    assert vertical.split()[-1] == "-"
    page = (tmp_path / "report" / "index.html").read_text()
    assert 'data-key="vertical_error">-<' in page and "nan" not in page.lower()


def test_a_nan_never_reaches_touchdown_json():
    with pytest.raises(ValueError):
        touchdown_json([{"vertical_error": float("nan")}])


def test_report_overlays_an_aborted_and_a_second_copy_with_labels_told_apart(aborted, tmp_path):
    path, _ = aborted
    copy = tmp_path / "again" / "run.mcap"
    copy.parent.mkdir()
    copy.write_bytes(path.read_bytes())
    report = build_report([path, copy], tmp_path / "both")
    labels = [row["label"] for row in report.rows]
    assert len(set(labels)) == 2 and all(label.startswith("LQTI+MPC (") for label in labels)
    assert all(r["vertical_error"] is None for r in strict_json((tmp_path / "both" / "touchdown.json").read_text()))


def test_runs_of_one_controller_in_one_folder_are_numbered():
    runs = [RunData(path=Path("/r/a/run.mcap"), controller="lqti"), RunData(path=Path("/r/a/run.mcap"),
                                                                             controller="lqti"),
            RunData(path=Path("/r/b/run.mcap"), controller="lqti+mpc", complete=False)]
    label_runs(runs)
    assert [r.label for r in runs] == ["LQTI only #1", "LQTI only #2", "LQTI+MPC [INCOMPLETE]"]


def test_an_aborted_run_reads_back_with_its_result_and_no_final_phase(aborted):
    from acls_control.report import load_run

    data = load_run(aborted[0])
    assert data.result is not None and data.switch_time is None          # the approach never reached the final phase
    assert np.all(np.diff(data.uav["t"]) > 0) and len(data.uav["t"]) == ABORTED_AT + 2


def test_the_report_of_a_run_directory_goes_inside_it(aborted, capsys):
    run_dir = aborted[0].parent
    assert main([str(run_dir)]) == 0
    assert f"report: {run_dir.resolve() / 'report' / 'index.html'}" in capsys.readouterr().out
    (row,) = strict_json((run_dir / "report" / "touchdown.json").read_text())
    assert row["file"] == str(aborted[0]) and row["outcome"] == "aborted"
