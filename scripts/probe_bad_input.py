"""Feed bad inputs to every entry point and tally how each ends (issue 21): clear / traceback / wrong answer /
hang / lost data.

    scripts/run.sh python scripts/probe_bad_input.py [--timeout S] [--only WORD] [-v]

Entry points: the launcher, the campaign tool (run, report, rerun, check), validate, recover, the report
and replay. Each input is refused before anything flies, so no landing is flown; the probe itself flies one
small campaign (two LQTI cases) to have a campaign directory to damage. Verdicts:

- clear: the documented exit status, no traceback, and the message names the field or file expected;
- traceback: "Traceback" in the output;
- wrong answer: another exit status (0 for a bad input above all), or the field or file not named;
- hang: no end within --timeout (the process is killed);
- lost data: a file the input must leave alone was changed or removed.

Prints one line per input that is not clear (every line with -v) and the tally; exit status 0 when every
input is clear, 1 otherwise.
"""
from __future__ import annotations

import argparse
import hashlib
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "src/acls_sim/scenarios/paper.yaml"
CONFIG = ROOT / "src/acls_bringup/config"
ALIAS_BOMB = "a: &a [x,x,x,x,x,x,x,x,x]\n" + "".join(
    f"{c}: &{c} [{', '.join(['*' + p] * 9)}]\n" for p, c in zip("abcdefgh", "bcdefghi", strict=True))


@dataclass
class Case:
    name: str
    argv: list[str]                 # after `python -m`
    status: int                     # the documented exit status
    named: tuple[str, ...]          # what the message must name
    keep: tuple[Path, ...] = ()     # files the input must leave as they were
    env: dict = field(default_factory=dict)


def paper(**sections) -> dict:
    data = yaml.safe_load(PAPER.read_text())
    for section, values in sections.items():
        data[section] = {**data.get(section, {}), **values}
    return data


def write(path: Path, content) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    if isinstance(content, dict | list):
        content = yaml.safe_dump(content, sort_keys=False)
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    return path


def digest(path: Path) -> str | None:
    if path.is_dir():
        return "dir:" + ",".join(sorted(f"{p.relative_to(path)}={digest(p)}" for p in path.rglob("*") if p.is_file()))
    return hashlib.sha256(path.read_bytes()).hexdigest() if path.is_file() else None


def campaign_dir(tmp: Path) -> tuple[Path, Path]:
    """A spec and a small campaign flown from it (two LQTI cases)."""
    spec = write(tmp / "small.yaml", {"name": "small", "base": "paper", "seed": 3, "cases": 2,
                                      "controllers": {"lqti": {"controller.kind": "lqti"}}})
    out = tmp / "campaign"
    subprocess.run([sys.executable, "-m", "acls_tools.campaign", "run", str(spec), "--out", str(out),
                    "--workers", "1", "--no-progress"], check=True, capture_output=True, timeout=600)
    return spec, out


def damaged_copy(out: Path, to: Path, damage) -> Path:
    shutil.copytree(out, to)
    damage(to)
    return to


def scenario_cases(tmp: Path) -> list[tuple[str, Path, str]]:
    """(name, file, what the message must name) for bad scenario files."""
    fifo = tmp / "fifo.yaml"
    os.mkfifo(fifo)
    (tmp / "dir.yaml").mkdir()
    items = [
        ("not UTF-8", write(tmp / "latin1.yaml", b"name: caf\xe9\n"), "not UTF-8"),
        ("alias bomb", write(tmp / "bomb.yaml", ALIAS_BOMB + "uav: {x: 1000.0, altitude: *i}\n"), "alias"),
        ("FIFO", fifo, "regular file"),
        ("/dev/zero", Path("/dev/zero"), "regular file"),
        ("directory", tmp / "dir.yaml", "directory"),
        ("missing", tmp / "missing.yaml", "missing.yaml"),
        ("oversized", write(tmp / "big.yaml", "#" * (5 * 2**20)), "at most"),
        ("number too large", write(tmp / "huge.yaml", paper_text(tmp, "altitude: 80.0", "altitude: 1" + "0" * 400)),
         "uav.altitude"),
        ("infinite", write(tmp / "inf.yaml", paper_text(tmp, "altitude: 80.0", "altitude: .inf")), "uav.altitude"),
        ("unsafe tag", write(tmp / "tag.yaml", "uav: !!python/object/apply:os.system [echo]\n"), "YAML"),
        ("not a mapping", write(tmp / "list.yaml", "- 1\n"), "<root>"),
        ("unknown section", write(tmp / "section.yaml", {**paper(), "bogus": {}}), "bogus"),
        ("unknown key", write(tmp / "key.yaml", paper(uav={"speed": 1.0})), "uav.speed"),
        ("string for a number", write(tmp / "str.yaml", paper(uav={"altitude": "high"})), "uav.altitude"),
        ("bool for a number", write(tmp / "bool.yaml", paper(uav={"altitude": True})), "uav.altitude"),
        ("float seed", write(tmp / "seed.yaml", paper(simulation={"seed": 1.5})), "simulation.seed"),
        ("out of range", write(tmp / "range.yaml", paper(carrier={"ship_speed": -3.0})), "carrier.ship_speed"),
        ("missing field", write(tmp / "nofield.yaml", {"uav": {"x": 1000.0}}), "uav.altitude"),
        ("long value", write(tmp / "long.yaml", {**paper(), "name": "x" * 100000, "uav": 5}), "uav"),
        ("horizon of one step", write(tmp / "h1.yaml", paper(controller={"mpc_horizon": 0.2})),
         "controller.mpc_horizon"),
        ("horizon not whole", write(tmp / "h2.yaml", paper(controller={"mpc_horizon": 2.1})), "whole number"),
        ("window reversed", write(tmp / "w1.yaml", paper(wave_off={"window_start_time_to_go": 1.0})),
         "window_start_time_to_go"),
        ("final phase outside the window", write(tmp / "w2.yaml", paper(wave_off={
            "window_enabled": True, "window_start_time_to_go": 5.0})), "final_phase_time_to_go"),
        ("start 3000 m up", write(tmp / "up.yaml", paper(uav={"altitude": 3000.0})), "capture region"),
        ("start 100 m out", write(tmp / "near.yaml", paper(uav={"x": 100.0, "altitude": 49.5})), "capture region"),
        ("start below the path", write(tmp / "low.yaml", paper(uav={"x": 3000.0, "altitude": 40.0})),
         "capture region"),
        ("predicted deck without a sea", write(tmp / "deck.yaml", paper(controller={"deck": "predicted"})),
         "controller.deck"),
        ("fault of another target", write(tmp / "fault.yaml", {**paper(), "faults": [
            {"target": "deck_measurement", "kind": "nan", "start": 1.0, "end": 2.0}]}), "faults[0].target"),
    ]
    return items


def paper_text(tmp: Path, old: str, new: str) -> str:
    return PAPER.read_text().replace(old, new)


def cases(tmp: Path) -> list[Case]:
    out: list[Case] = []
    launcher = ["acls_bringup.launcher", "--single-process", "--no-record", "--timeout", "60"]
    for name, path, named in scenario_cases(tmp):
        status = 2
        out.append(Case(f"validate: {name}", ["acls_tools.validate", str(path)], 1, (named,)))
        out.append(Case(f"launcher: {name}", [*launcher, "--runs-dir", str(tmp / "runs"), "--scenario", str(path)],
                        status, (named,)))
    # params files
    config = tmp / "config"
    shutil.copytree(CONFIG, config)
    write(config / "sim.yaml", b"sim_node:\n  ros__parameters: {x: \xff}\n")
    out.append(Case("launcher: params file not UTF-8", [*launcher, "--config-dir", str(config), "--runs-dir",
                                                         str(tmp / "runs")], 1, ("sim.yaml", "not UTF-8")))
    bomb_config = tmp / "config_bomb"
    shutil.copytree(CONFIG, bomb_config)
    write(bomb_config / "sim.yaml", ALIAS_BOMB)
    out.append(Case("launcher: params file alias bomb", [*launcher, "--config-dir", str(bomb_config),
                                                          "--runs-dir", str(tmp / "runs")], 1, ("sim.yaml", "alias")))
    # outputs and ports
    a_file = write(tmp / "a_file", "keep me")
    for mode in ([], ["--single-process"]):
        label = "one process" if mode else "one process per node"
        out.append(Case(f"launcher ({label}): --runs-dir a file", ["acls_bringup.launcher", *mode, "--runs-dir",
                                                                   str(a_file)], 2, ("runs_dir", str(a_file)),
                        keep=(a_file,)))
        out.append(Case(f"launcher ({label}): --runs-dir under a file", ["acls_bringup.launcher", *mode,
                                                                         "--runs-dir", str(a_file / "x")], 2,
                        ("a file",), keep=(a_file,)))
        out.append(Case(f"launcher ({label}): busy --live port", ["acls_bringup.launcher", *mode, "--runs-dir",
                                                                  str(tmp / "runs"), "--live", "{busy}"], 2,
                        ("in use",)))
    out.append(Case("launcher: bad option value", [*launcher, "--real-time-factor", "1000", "--real-time"], 2,
                    ("real_time_factor",)))
    out.append(Case("launcher: unknown controller", [*launcher, "--controller", "pid"], 2, ("controller",)))
    # campaign specs
    spec, campaign = campaign_dir(tmp)
    base_spec = {"name": "c", "base": "paper", "seed": 1, "cases": 2,
                 "controllers": {"lqti": {"controller.kind": "lqti"}}}
    specs = [
        ("not UTF-8", write(tmp / "spec_latin1.yaml", b"name: caf\xe9\n"), "not UTF-8"),
        ("alias bomb", write(tmp / "spec_bomb.yaml", ALIAS_BOMB), "alias"),
        ("float draws on an integer field", write(tmp / "spec_int.yaml", {**base_spec, "dispersions": {
            "sea.seed": {"dist": "uniform", "low": 1, "high": 9}}}), "dispersions.sea.seed.dist"),
        ("unknown distribution", write(tmp / "spec_dist.yaml", {**base_spec, "dispersions": {
            "uav.altitude": {"dist": "gauss"}}}), "dispersions.uav.altitude.dist"),
        ("cell outside the capture region", write(tmp / "spec_cell.yaml", {**base_spec, "cells": {
            "uav.altitude": [80.0, 3000.0]}}), "cells.uav.altitude"),
        ("base a FIFO", write(tmp / "spec_fifo.yaml", {**base_spec, "base": str(tmp / "fifo.yaml")}), "regular file"),
        ("no controllers", write(tmp / "spec_noctl.yaml", {k: v for k, v in base_spec.items() if k != "controllers"}),
         "controllers"),
        ("cases 0", write(tmp / "spec_cases.yaml", {**base_spec, "cases": 0}), "cases"),
    ]
    for name, path, named in specs:
        out.append(Case(f"validate campaign: {name}", ["acls_tools.validate", str(path)], 1, (named,)))
        out.append(Case(f"campaign run: {name}", ["acls_tools.campaign", "run", str(path), "--out",
                                                  str(tmp / f"never-{path.stem}")], 2, (named,)))
    out.append(Case("campaign run: --out a file", ["acls_tools.campaign", "run", str(spec), "--out", str(a_file)],
                    2, ("--out", "a file"), keep=(a_file,)))
    out.append(Case("campaign run: --out of another campaign", ["acls_tools.campaign", "run",
                                                                str(tmp / "spec_cell.yaml"), "--out", str(campaign)],
                    2, ("cells",), keep=(campaign / "campaign.json",)))
    out.append(Case("campaign run: --workers 0", ["acls_tools.campaign", "run", str(spec), "--out",
                                                  str(tmp / "w0"), "--workers", "0"], 2, ("--workers",)))
    # damaged campaign directories
    def cut_part(d: Path) -> None:
        part = sorted((d / "results").glob("part-*.parquet"))[0]
        part.write_bytes(part.read_bytes()[:40])

    cut = damaged_copy(campaign, tmp / "cut", cut_part)
    part = sorted((cut / "results").glob("part-*.parquet"))[0]
    for command in (["run", str(spec), "--out", str(cut), "--no-progress"], ["report", str(cut)],
                    ["rerun", str(cut), "--case", "0"]):
        out.append(Case(f"campaign {command[0]}: a part cut short", ["acls_tools.campaign", *command], 2,
                        (part.name,), keep=(cut / "campaign.json",)))
    out.append(Case("campaign check: a part cut short", ["acls_tools.campaign", "check", str(cut)], 1,
                    (part.name, "--repair"), keep=(part,)))
    for label, text in (("not JSON", "{not json"), ("no spec", '{"format": 1}'), ("a list", "[]")):
        broken = damaged_copy(campaign, tmp / f"json-{label.replace(' ', '_')}",
                              lambda d, t=text: (d / "campaign.json").write_text(t))
        for command in (["run", str(spec), "--out", str(broken)], ["report", str(broken)],
                        ["rerun", str(broken), "--case", "0"], ["check", str(broken)]):
            out.append(Case(f"campaign {command[0]}: campaign.json {label}", ["acls_tools.campaign", *command],
                            1 if command[0] == "check" else 2, ("campaign.json",), keep=(broken / "campaign.json",)))
    report = write(tmp / "myreport" / "index.html", "mine").parent
    out.append(Case("campaign report: --out exists", ["acls_tools.campaign", "report", str(campaign), "--out",
                                                      str(report)], 2, ("--force",), keep=(report,)))
    out.append(Case("campaign report: not a campaign", ["acls_tools.campaign", "report", str(tmp)], 2,
                    ("campaign.json",)))
    out.append(Case("campaign rerun: no such case", ["acls_tools.campaign", "rerun", str(campaign), "--case",
                                                     "99"], 2, ("--case",)))
    # recordings
    good = write(tmp / "good" / "run.mcap", b"GOOD RECORDING")
    broken_mcap = write(tmp / "broken.mcap", b"\x89MCAP0\r\n")
    out.append(Case("recover: -o an existing file", ["acls_graph.recover", str(broken_mcap), "-o", str(good)], 2,
                    ("--force",), keep=(good,)))
    out.append(Case("recover: not a recording", ["acls_graph.recover", str(a_file)], 2, (str(a_file),),
                    keep=(a_file,)))
    bag = tmp / "bag"
    write(bag / "metadata.yaml", ALIAS_BOMB)
    bag_latin = tmp / "bag_latin"
    write(bag_latin / "metadata.yaml", b"rosbag2_bagfile_information: caf\xe9\n")
    for label, directory in (("metadata.yaml alias bomb", bag), ("metadata.yaml not UTF-8", bag_latin)):
        out.append(Case(f"recover: {label}", ["acls_graph.recover", str(directory)], 2, ("metadata.yaml",)))
        out.append(Case(f"report: {label}", ["acls_report", str(directory)], 2, ("metadata.yaml",)))
        out.append(Case(f"replay: {label}", ["acls_graph.replay", str(directory)], 2, ("metadata.yaml",)))
    out.append(Case("report: not a recording", ["acls_report", str(a_file)], 2, (str(a_file),)))
    out.append(Case("replay: FIFO", ["acls_graph.replay", str(tmp / "fifo.yaml")], 2, ("fifo.yaml",)))
    return out


def verdict(case: Case, timeout: float) -> tuple[str, str]:
    before = {path: digest(path) for path in case.keep}
    argv = [arg.replace("{busy}", str(case.env.get("busy", 0))) for arg in case.argv]
    try:
        proc = subprocess.run([sys.executable, "-m", *argv], capture_output=True, text=True, timeout=timeout,
                              stdin=subprocess.DEVNULL, env={**os.environ, **{k: str(v) for k, v in case.env.items()
                                                                              if k != "busy"}})
    except subprocess.TimeoutExpired:
        return "hang", f"no end within {timeout:g} s"
    text = proc.stdout + proc.stderr
    last = (proc.stderr.strip() or proc.stdout.strip()).splitlines()[-1:] or [""]
    if any(digest(path) != h for path, h in before.items()):
        return "lost data", f"changed: {', '.join(str(p) for p, h in before.items() if digest(p) != h)}"
    if "Traceback" in text:
        return "traceback", last[0][:200]
    missing = [word for word in case.named if word not in text]
    if proc.returncode != case.status or missing:
        return "wrong answer", (f"exit {proc.returncode} (documented {case.status}); not named: {missing}: "
                                f"{last[0][:200]}")
    return "clear", last[0][:200]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--timeout", type=float, default=120.0, help="s an input may take before it is a hang")
    parser.add_argument("--only", help="only the inputs whose name contains this")
    parser.add_argument("-v", "--verbose", action="store_true", help="a line for every input")
    args = parser.parse_args()
    tally: Counter = Counter()
    with tempfile.TemporaryDirectory(prefix="acls-probe-") as name, socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        tmp = Path(name)
        todo = [c for c in cases(tmp) if args.only is None or args.only in c.name]
        start = time.perf_counter()
        for case in todo:
            case.env["busy"] = busy.getsockname()[1]
            what, detail = verdict(case, args.timeout)
            tally[what] += 1
            if args.verbose or what != "clear":
                print(f"{what:12s} {case.name}: {detail}", flush=True)
        seconds = time.perf_counter() - start
    total = sum(tally.values())
    print(f"{total} bad inputs to {len({c.argv[0] for c in todo})} entry points in {seconds:.0f} s: "
          + ", ".join(f"{k} {tally.get(k, 0)}" for k in ("clear", "traceback", "wrong answer", "hang", "lost data")))
    return 0 if tally.get("clear", 0) == total else 1


if __name__ == "__main__":
    sys.exit(main())
