"""Bad input through the real entry points (subprocesses): each ends in one clear line naming the field or the
file, with its documented exit status, never a traceback, a hang, a wrong answer or lost data (issue 21).

One table per class: files the loader refuses, rules across fields, `validate`, what every main must refuse
before it starts, and nothing lost. The alias bomb, the FIFO and /dev/zero run under a memory limit and a
timeout: refusing them must be quick and small.
"""
from __future__ import annotations

import fcntl
import math
import os
import resource
import shutil
import socket
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest
import yaml

from acls_sim.scenario import scenarios_dir, shipped_scenario

SRC = Path(__file__).resolve().parent.parent / "src"
MEMORY_LIMIT = 1536 * 2**20       # bytes of address space a refusing process may map (numpy, scipy loaded)
TIMEOUT = 120.0                   # s; a refusal takes a few seconds on a loaded 2-core machine
ALIAS_BOMB = "a: &a [x,x,x,x,x,x,x,x,x]\n" + "".join(
    f"{c}: &{c} [{', '.join(['*' + p] * 9)}]\n" for p, c in zip("abcdefgh", "bcdefghi", strict=True)) + \
    "uav: {x: 1000.0, altitude: *i}\n"


def _limit_memory():
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))


def run(*args: str, limit: bool = False, env: dict | None = None) -> subprocess.CompletedProcess:
    """The entry point `python -m args...`, bounded in time (and with `limit` in memory: Dask's and Arrow's
    thread pools do not start under the limit, so only what refuses files runs under it)."""
    return subprocess.run([sys.executable, "-m", *args], capture_output=True, text=True, timeout=TIMEOUT,
                          preexec_fn=_limit_memory if limit else None, env=env, stdin=subprocess.DEVNULL)


def assert_clear(proc: subprocess.CompletedProcess, status: int, *named: str) -> None:
    text = proc.stdout + proc.stderr
    assert "Traceback" not in text, text
    assert proc.returncode == status, f"exit {proc.returncode}, expected {status}\n{text}"
    for word in named:
        assert word in text, f"{word!r} not named in\n{text}"


def paper_with(**sections) -> dict:
    data = shipped_scenario("paper").to_dict()
    for section, values in sections.items():
        data[section] = {**data[section], **values}
    return data


def write(path: Path, content: str | bytes | dict) -> Path:
    if isinstance(content, dict):
        content = yaml.safe_dump(content, sort_keys=False)
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    return path


# ------------------------------------------------------------------------------------------------ 1: the loader

LOADER_CASES = {
    "not UTF-8": (b"name: caf\xe9\n", "not UTF-8"),
    "alias bomb": (ALIAS_BOMB, "alias"),
    "number too large for a float": ("uav: {x: 1000.0, altitude: 1" + "0" * 400 + "}\n", "uav.altitude"),
    "unsafe tag": ("uav: !!python/object/apply:os.system [echo]\n", "not valid YAML"),
    "not a mapping": ("- 1\n- 2\n", "<root>"),
    "long value shortened": ("name: '" + "x" * 100000 + "'\nuav: 5\n", "uav"),
}


@pytest.mark.parametrize("case", LOADER_CASES)
def test_the_loader_refuses_a_bad_file_through_validate_and_the_launcher(tmp_path, case):
    content, named = LOADER_CASES[case]
    path = write(tmp_path / "bad.yaml", content)
    proc = run("acls_tools.validate", str(path), limit=True)
    assert_clear(proc, 1, str(path), named)
    assert len(proc.stdout) < 4000, "the message quotes the value whole"


@pytest.mark.parametrize("special", ["fifo", "/dev/zero", "directory"])
def test_the_loader_refuses_what_is_no_regular_file_at_once(tmp_path, special):
    if special == "fifo":
        path = tmp_path / "scenario.yaml"
        os.mkfifo(path)
    elif special == "directory":
        path = tmp_path / "scenario.yaml"
        path.mkdir()
    else:
        path = Path(special)
    assert_clear(run("acls_tools.validate", str(path), limit=True), 1, str(path), "regular file")
    spec = write(tmp_path / "spec.yaml", {"name": "c", "base": str(path), "seed": 1, "cases": 1,
                                          "controllers": {"lqti": {"controller.kind": "lqti"}}})
    assert_clear(run("acls_tools.campaign", "run", str(spec), "--out", str(tmp_path / "out")), 2, "base",
                 "regular file")
    assert not (tmp_path / "out").exists()


def test_yaml_1_2_numbers_and_an_oversized_file(tmp_path):
    small = write(tmp_path / "step.yaml", paper_with(simulation={"time_step": 0.001}))
    small.write_text(small.read_text().replace("time_step: 0.001", "time_step: 1e-3"))
    assert_clear(run("acls_tools.validate", str(small)), 0, "ok")
    big = write(tmp_path / "big.yaml", "#" * (5 * 2**20))
    assert_clear(run("acls_tools.validate", str(big)), 1, "at most")


@pytest.mark.ros
def test_params_file_and_metadata_yaml_go_through_the_loader(tmp_path):
    config = tmp_path / "config"
    shutil.copytree(SRC / "acls_bringup" / "config", config)
    write(config / "sim.yaml", b"sim_node:\n  ros__parameters: {x: \xff}\n")
    proc = run("acls_bringup.launcher", "--config-dir", str(config), "--runs-dir", str(tmp_path / "runs"))
    assert_clear(proc, 1, "sim.yaml", "not UTF-8")
    assert not (tmp_path / "runs").exists() or not any((tmp_path / "runs").iterdir())
    bag = tmp_path / "bag"
    bag.mkdir()
    write(bag / "metadata.yaml", ALIAS_BOMB)
    assert_clear(run("acls_graph.recover", str(bag), limit=True), 2, "metadata.yaml", "alias")


# ------------------------------------------------------------------------------------------------ 2: rules

RULE_CASES = {
    "horizon of one prediction step": (paper_with(controller={"mpc_horizon": 0.2}), "controller.mpc_horizon"),
    "horizon not a whole number of steps": (paper_with(controller={"mpc_horizon": 2.1}), "not a whole number"),
    "window start after its end": (paper_with(wave_off={"window_start_time_to_go": 1.0}),
                                   "wave_off.window_start_time_to_go"),
    "final phase outside the window": (paper_with(wave_off={"window_enabled": True, "window_start_time_to_go": 5.0}),
                                       "controller.final_phase_time_to_go"),
    "start 3000 m up": (paper_with(uav={"altitude": 3000.0}), "capture region"),
    "start 100 m out": (paper_with(uav={"x": 100.0, "altitude": 49.5}), "range 100.0 m"),
    "start below the glide path": (paper_with(uav={"x": 3000.0, "altitude": 40.0}), "height above the glide path"),
}


@pytest.mark.parametrize("case", RULE_CASES)
def test_rules_across_fields_refuse_what_no_range_can(tmp_path, case):
    data, named = RULE_CASES[case]
    path = write(tmp_path / "rule.yaml", data)
    assert_clear(run("acls_tools.validate", str(path)), 1, named)


def test_the_capture_regions_corners_land():
    """The region's corners at 1000 and 8000 m fly to a touchdown (LQTI, the approach) within 3 m of the deck."""
    from acls_control.runner import fly
    from acls_sim.scenario import scenario_from_dict

    for reach, above in ((1000.0, -20.0), (1000.0, 100.0), (8000.0, -50.0), (8000.0, 100.0)):
        altitude = 5.0 + reach * math.tan(math.radians(3.0)) + above
        data = paper_with(uav={"x": reach, "altitude": altitude}, simulation={"max_time": 400.0},
                          controller={"kind": "lqti"})
        result = fly(scenario_from_dict(data)).result
        assert result.outcome == "touchdown" and abs(result.vertical_error) < 3.0, (reach, above, result)


def test_a_uav_far_above_the_deck_at_the_touchdown_point_is_no_landing():
    """Flown past the rules (a scenario built in code), a start 3000 m up used to be called a touchdown."""
    from acls_control.runner import fly

    paper = shipped_scenario("paper")
    high = replace(paper, uav=replace(paper.uav, altitude=3000.0))
    result = fly(high).result
    assert result.outcome != "touchdown" and result.reason.startswith("no landing"), result
    assert result.vertical_error > 1000.0


def test_a_float_dispersion_on_an_integer_field_is_refused(tmp_path):
    spec = write(tmp_path / "spec.yaml", {"name": "c", "base": "paper", "seed": 1, "cases": 2,
                                          "dispersions": {"sea.seed": {"dist": "uniform", "low": 1, "high": 9},
                                                          "simulation.seed": {"dist": "normal", "mean": 3, "std": 1}},
                                          "controllers": {"lqti": {"controller.kind": "lqti"}}})
    proc = run("acls_tools.validate", str(spec))
    assert_clear(proc, 1, "dispersions.sea.seed.dist", "dispersions.simulation.seed.dist", "'seed'")
    assert_clear(run("acls_tools.campaign", "run", str(spec), "--out", str(tmp_path / "out")), 2,
                 "dispersions.sea.seed.dist")


# ------------------------------------------------------------------------------------------------ 3: validate

def test_validate_lists_every_error_of_a_file_and_passes_the_shipped_files(tmp_path):
    data = paper_with(uav={"altitude": "high"}, carrier={"ship_speed": -3.0, "bogus": 1},
                      simulation={"seed": 1.5})
    data["extra"] = {}
    path = write(tmp_path / "many.yaml", data)
    proc = run("acls_tools.validate", str(path))
    for field in ("uav.altitude", "carrier.ship_speed", "carrier.bogus", "simulation.seed", "extra"):
        assert f"{path}: {field}" in proc.stdout, proc.stdout
    assert_clear(proc, 1, "5 errors")
    shipped = sorted(scenarios_dir().glob("*.yaml"))
    campaigns = sorted((Path(__file__).resolve().parent.parent / "campaigns").glob("*.yaml"))
    proc = run("acls_tools.validate", *map(str, shipped + campaigns))
    assert_clear(proc, 0)
    assert proc.stdout.count(": ok (") == len(shipped) + len(campaigns), proc.stdout


# ------------------------------------------------------------------------------------------------ 4: mains

@pytest.mark.ros
@pytest.mark.parametrize("mode", [(), ("--single-process",)])
def test_the_launcher_refuses_unusable_outputs_and_a_busy_live_port_before_the_flight(tmp_path, mode):
    a_file = write(tmp_path / "a_file", "x")
    assert_clear(run("acls_bringup.launcher", *mode, "--runs-dir", str(a_file)), 2, "runs_dir", str(a_file))
    assert_clear(run("acls_bringup.launcher", *mode, "--runs-dir", str(a_file / "below")), 2, "a file")
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        proc = run("acls_bringup.launcher", *mode, "--runs-dir", str(tmp_path / "runs"), "--live", str(port))
    assert_clear(proc, 2, f"port {port}", "in use")
    assert not (tmp_path / "runs").exists() or not any((tmp_path / "runs").iterdir())


def test_the_ros_log_directory_falls_back_when_home_is_unusable(tmp_path):
    home = write(tmp_path / "home", "not a directory")
    env = {k: v for k, v in os.environ.items() if k not in ("ROS_LOG_DIR", "ROS_HOME")}
    env["HOME"] = str(home)
    proc = subprocess.run([sys.executable, "-c", "from acls_graph.preflight import ensure_ros_log_dir; "
                           "import os; ensure_ros_log_dir(); print(os.environ['ROS_LOG_DIR'])"],
                          capture_output=True, text=True, timeout=TIMEOUT, env=env)
    assert_clear(proc, 0, "ROS_LOG_DIR", str(home))
    assert Path(proc.stdout.strip()).is_dir()


@pytest.fixture(scope="module")
def small_campaign(tmp_path_factory):
    """A campaign of two cases flown into a directory, to damage copies of."""
    root = tmp_path_factory.mktemp("campaign")
    spec = write(root / "spec.yaml", {"name": "small", "base": "paper", "seed": 3, "cases": 2,
                                      "controllers": {"lqti": {"controller.kind": "lqti"}}})
    out = root / "out"
    proc = run("acls_tools.campaign", "run", str(spec), "--out", str(out), "--workers", "1", "--batch-size", "1",
               "--no-progress")
    assert_clear(proc, 0)
    return spec, out


def _copy(small_campaign, tmp_path) -> tuple[Path, Path]:
    spec, out = small_campaign
    shutil.copytree(out, tmp_path / "out")
    return spec, tmp_path / "out"


def test_a_damaged_part_is_named_and_check_repair_sets_it_aside(small_campaign, tmp_path):
    spec, out = _copy(small_campaign, tmp_path)
    part = sorted((out / "results").glob("part-*.parquet"))[0]
    part.write_bytes(part.read_bytes()[:40])
    for command in (("run", str(spec), "--out", str(out), "--no-progress"), ("report", str(out))):
        assert_clear(run("acls_tools.campaign", *command), 2, part.name, "check")
    assert_clear(run("acls_tools.campaign", "check", str(out)), 1, part.name, "--repair")
    assert_clear(run("acls_tools.campaign", "check", str(out), "--repair"), 0, "set aside")
    assert (out / "damaged" / part.name).is_file()
    proc = run("acls_tools.campaign", "run", str(spec), "--out", str(out), "--workers", "1", "--no-progress")
    assert_clear(proc, 0, "1 cases already there")


def test_a_damaged_campaign_json_is_named_with_what_to_do(small_campaign, tmp_path):
    spec, out = _copy(small_campaign, tmp_path)
    for damage in ("{not json", '{"format": 1}', "[]"):
        (out / "campaign.json").write_text(damage)
        for command in (("run", str(spec), "--out", str(out)), ("report", str(out)),
                        ("rerun", str(out), "--case", "0"), ("check", str(out))):
            proc = run("acls_tools.campaign", *command)
            assert_clear(proc, 1 if command[0] == "check" else 2, "campaign.json")
        assert (out / "campaign.json").read_text() == damage


def test_a_second_run_on_a_locked_directory_is_refused_and_a_failed_resume_leaves_no_trace(small_campaign,
                                                                                            tmp_path):
    spec, out = _copy(small_campaign, tmp_path)
    before = (out / "campaign.json").read_bytes()
    with open(out / "campaign.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        assert_clear(run("acls_tools.campaign", "run", str(spec), "--out", str(out), "--cases", "3"), 2,
                     "in use by another campaign run")
    # nothing listens there: the scheduler is given up after Dask's connect timeout (set short through its
    # environment variable, as a user would)
    proc = run("acls_tools.campaign", "run", str(spec), "--out", str(out), "--cases", "3", "--scheduler",
               "tcp://127.0.0.1:9", env=dict(os.environ, DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT="2s"))
    assert proc.returncode != 0 and "Traceback" not in proc.stderr, proc.stderr
    assert (out / "campaign.json").read_bytes() == before
    a_file = write(tmp_path / "a_file", "x")
    assert_clear(run("acls_tools.campaign", "run", str(spec), "--out", str(a_file)), 2, "--out", "a file")


def test_a_campaign_with_error_rows_exits_non_zero_with_the_first_reasons(tmp_path):
    """A case the scenario refuses (a draw outside the capture region) is an error row: exit 3, reasons shown."""
    spec = write(tmp_path / "spec.yaml", {"name": "errors", "base": "paper", "seed": 5, "cases": 2,
                                          "dispersions": {"uav.altitude": {"dist": "normal", "mean": 80.0,
                                                                           "std": 2000.0}},
                                          "controllers": {"lqti": {"controller.kind": "lqti"}}})
    proc = run("acls_tools.campaign", "run", str(spec), "--out", str(tmp_path / "out"), "--workers", "1",
               "--no-progress")
    assert_clear(proc, 3, "error or crashed rows", "case ")


# ------------------------------------------------------------------------------------------------ 5: nothing lost

def test_recover_and_report_never_overwrite_without_force(small_campaign, tmp_path):
    good = write(tmp_path / "good" / "run.mcap" if (tmp_path / "good").mkdir() is None else tmp_path, b"GOOD")
    broken = write(tmp_path / "broken.mcap", b"\x89MCAP0\r\n")
    assert_clear(run("acls_graph.recover", str(broken), "-o", str(good)), 2, str(good), "--force")
    assert good.read_bytes() == b"GOOD"
    _, out = _copy(small_campaign, tmp_path)
    report = tmp_path / "report"
    write(report / "index.html" if report.mkdir() is None else report, "mine")
    assert_clear(run("acls_tools.campaign", "report", str(out), "--out", str(report)), 2, "--force")
    assert (report / "index.html").read_text() == "mine"
