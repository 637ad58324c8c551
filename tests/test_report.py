"""The report of a run that never touched down: its machine-readable table is strict JSON (null, never NaN), and
runs of the same controller are told apart. No graph is flown for those: the aborted recording is written here
with the recorder's own writer from the sim's and supervisor's own message converters.

The deck review (slow): an SS5 landing on the predicted deck is flown once through the graph (one process) and
its report's deck figures and prediction errors are checked against the MCAP read independently; a paper landing's
report has none of them."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from acls_graph.node.runtime import stamp, step_duration_ns
from acls_graph.recording import RunWriter, read_run
from acls_graph.topics import DECK_PREDICTION, DECK_STATE, SCENARIO, TOUCHDOWN, UAV_STATE
from acls_report import build_report, main
from acls_report.deck import DECK_ROWS, prediction_errors
from acls_sim.outcome import RunResult, run_result
from acls_sim.plant import Plant
from acls_sim.scenario import shipped_scenario
from harness import DomainLease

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


def test_report_overlays_an_aborted_and_a_second_copy_with_labels_told_apart(aborted, tmp_path):
    path, _ = aborted
    copy = tmp_path / "again" / "run.mcap"
    copy.parent.mkdir()
    copy.write_bytes(path.read_bytes())
    report = build_report([path, copy], tmp_path / "both")
    labels = [row["label"] for row in report.rows]
    assert len(set(labels)) == 2 and all(label.startswith("LQTI+MPC (") for label in labels)
    assert all(r["vertical_error"] is None for r in strict_json((tmp_path / "both" / "touchdown.json").read_text()))


def test_an_aborted_run_reads_back_with_its_result_and_no_final_phase(aborted):
    from acls_report import load_run

    data = load_run(aborted[0])
    assert data.result is not None and data.switch_time is None          # the approach never reached the final phase
    assert np.all(np.diff(data.uav["t"]) > 0) and len(data.uav["t"]) == ABORTED_AT + 2


def test_the_report_of_a_run_directory_goes_inside_it(aborted, capsys):
    run_dir = aborted[0].parent
    assert main([str(run_dir)]) == 0
    assert f"report: {run_dir.resolve() / 'report' / 'index.html'}" in capsys.readouterr().out
    (row,) = strict_json((run_dir / "report" / "touchdown.json").read_text())
    assert row["file"] == str(aborted[0]) and row["outcome"] == "aborted"


# --------------------------------------------------------------------------------------------- the deck (slow)

DECK_FIGURES = ("deck_prediction_1.png", "deck_prediction_error.png")


def land(tmp_path_factory, scenario: str, **options):
    from acls_bringup.launcher import run_landing

    with DomainLease() as domain_id:
        run = run_landing(scenario, single_process=True, runs_dir=tmp_path_factory.mktemp(scenario), timeout=120,
                          domain_id=domain_id, **options)
    assert run.result["outcome"] == "touchdown" and run.mcap.is_file()
    return run


@pytest.fixture(scope="module")
def sea(tmp_path_factory):
    """An SS5 frigate landing on the predicted deck, flown through the graph and recorded, and its report."""
    run = land(tmp_path_factory, "ss5_frigate")
    return run, build_report([run.mcap], tmp_path_factory.mktemp("sea-report"))


def images(index: Path) -> list[str]:
    return [line.split('src="', 1)[1].split('"', 1)[0] for line in index.read_text().splitlines() if "<img " in line]


def seconds(stamp_msg) -> float:
    return stamp_msg.sec + stamp_msg.nanosec * 1e-9


def recorded_deck(mcap: Path):
    """(truth times, truth heights, converged prediction messages) read straight from the file, by header stamps."""
    run = read_run(mcap)
    states = [m for _, m in run.messages[DECK_STATE.name]]
    truth_t = np.array([seconds(m.header.stamp) for m in states])
    truth_h = np.array([m.heave for m in states])
    return truth_t, truth_h, [m for _, m in run.messages[DECK_PREDICTION.name] if m.converged]


@pytest.mark.slow
def test_a_sea_landing_report_draws_the_deck_figures(sea):
    from matplotlib.image import imread

    _, report = sea
    assert set(DECK_FIGURES) <= set(report.figures) and set(DECK_FIGURES) <= set(images(report.index))
    for name in DECK_FIGURES:
        path = report.index.parent / name
        assert path.stat().st_size > 30_000, name
        pixels = imread(path)[..., :3]
        assert pixels.shape[0] > 400 and pixels.shape[1] > 800, name
        assert pixels.std() > 0.05, f"{name} is nearly one colour"
        assert np.mean(pixels.min(axis=2) < 0.9) > 0.03, f"{name} is nearly blank"
    page = report.index.read_text()
    for key, _, _ in DECK_ROWS:
        assert f'data-key="{key}">-<' not in page and f'data-key="{key}">' in page, key


@pytest.mark.slow
def test_a_sea_landing_report_draws_the_ramp_crossing_the_mpc_planned(sea):
    """The frigate's stern crossing: found where the recorded range falls to the ship's ramp distance, drawn with
    the MPC's planned clearances (its ramp guard was posed on the steps before the crossing)."""
    from acls_report.ramp import crossing_time, deck_geometry

    run, report = sea
    assert "ramp_1.png" in report.figures and "ramp_1.png" in images(report.index)
    assert (report.index.parent / "ramp_1.png").stat().st_size > 30_000
    (data,) = report.runs
    geometry = deck_geometry(data)
    assert geometry.ramp_distance == pytest.approx(17.5)          # the frigate's own stern
    crossing = crossing_time(data, geometry.ramp_distance)
    assert data.switch_time < crossing < data.result.time
    planned = data.diag["ramp_active"] > 0.5
    assert planned.sum() > 20 and np.all(data.diag["t"][planned] <= crossing + 0.02)
    assert np.all(data.diag["ramp_planned"][planned] >= geometry.ramp_clearance_min)
    assert data.result.ramp_clearance >= geometry.ramp_clearance_min


@pytest.mark.slow
def test_deck_prediction_errors_equal_those_read_straight_from_the_mcap(sea):
    run, report = sea
    (row,) = strict_json((report.index.parent / "touchdown.json").read_text())
    truth_t, truth_h, predictions = recorded_deck(run.mcap)
    assert row["deck_predictions"] == len(predictions) > 1000
    for lead in (2.0, 4.0):
        errors = []
        for m in predictions:
            (j,) = np.flatnonzero(np.abs(np.asarray(m.time) - m.time[0] - lead) < 1e-9)
            if m.time[j] <= truth_t[-1]:               # the truth is recorded up to the run's last step
                errors.append(m.height[j] - np.interp(m.time[j], truth_t, truth_h))
        assert row[f"deck_rms_error_{lead:g}s"] == pytest.approx(np.sqrt(np.mean(np.square(errors))), rel=1e-9)
    touchdown = row["time"]
    last = [m for m in predictions if m.time[0] <= touchdown][-1]
    assert row["deck_touchdown_true"] == pytest.approx(np.interp(touchdown, truth_t, truth_h), abs=1e-12)
    assert row["deck_touchdown_error"] == pytest.approx(
        np.interp(touchdown, last.time, last.height) - np.interp(touchdown, truth_t, truth_h), abs=1e-12)


@pytest.mark.slow
def test_deck_prediction_error_grows_with_the_lead_and_stays_inside_the_deck_spread(sea):
    """What a working predictor scored against the right truth shows: near the measurement's noise at lead 0 with
    no bias, growing with the lead, below the deck's own spread at 4 s, and the predicted std within a factor two
    of the RMS error."""
    _, report = sea
    errors = prediction_errors(report.runs[0])
    noise = shipped_scenario("ss5_frigate").deck_measurement.height_noise
    rms0, rms2, rms4 = (errors.at(errors.rms, lead) for lead in (0.0, 2.0, 4.0))
    assert rms0 < noise and abs(errors.at(errors.bias, 0.0)) < 0.2 * noise
    assert rms0 < rms2 < rms4 < 0.5 * errors.deck_std
    for lead in (2.0, 4.0):
        assert 0.5 < errors.at(errors.mean_std, lead) / errors.at(errors.rms, lead) < 2.0
    assert np.all(errors.count[errors.lead <= 4.0] > 800)


@pytest.fixture(scope="module")
def paper_landing(tmp_path_factory):
    """The paper landing flown through the graph with the launcher's report (module scope: the executor wants the
    real stderr, which capsys would replace)."""
    return land(tmp_path_factory, "paper", report=True)


@pytest.mark.slow
def test_a_paper_landing_report_has_no_deck_figures_or_rows(paper_landing, capsys):
    run = paper_landing
    assert run.report is not None
    page = run.report.read_text()
    assert not [name for name in images(run.report) if name.startswith(("deck", "ramp"))]
    assert not list(run.report.parent.glob("deck*")) and not list(run.report.parent.glob("ramp*"))
    (row,) = strict_json((run.report.parent / "touchdown.json").read_text())
    assert not [key for key in row if key.startswith("deck_")]
    assert "deck prediction" not in page and 'data-key="deck_' not in page
    assert main([str(run.mcap), "--out", str(run.report.parent / "again")]) == 0
    assert "deck prediction" not in capsys.readouterr().out
