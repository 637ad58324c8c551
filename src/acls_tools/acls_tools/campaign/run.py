"""Running a campaign into its directory: which cases, resume, campaign.json, the engine and the progress bar.

A directory holds one campaign: the first run writes campaign.json (the spec with its
base scenario, the root seed, the selected cells, package versions, commit, machine);
a later run on the same directory resumes it (the cases already written are skipped) if
its spec and cell selection are the same, the number of cases per cell aside (more cases
extend it, fewer stop early), and is refused otherwise. A run holds a lock (flock) on
DIR/campaign.lock while it runs, so a second run on the same directory is refused at once.
A run that fails before it writes a batch leaves the directory as it found it (a new one
removed, an old one's campaign.json as it was).
"""
from __future__ import annotations

import contextlib
import datetime as _dt
import fcntl
import functools
import os
import shutil
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

from acls_graph.preflight import directory_problem

from .cases import fly_batch
from .engine import DaskPool, ProcessPool, Tally, fly_cases
from .graph_cases import GraphFlying, fly_batch_graph
from .spec import CampaignError, CampaignSpec
from .store import ResultStore, provenance, write_atomic

FORMAT = 1
LOCK_FILE = "campaign.lock"


@contextlib.contextmanager
def locked(out: Path):
    """DIR/campaign.lock held (flock, released when the process ends, however it ends) for the block;
    CampaignError at once when another run holds it."""
    fd = os.open(out / LOCK_FILE, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "?"
            raise CampaignError(f"--out: {out} is in use by another campaign run (pid {holder}); wait for it to "
                                "end, or give another --out") from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield
    finally:
        os.close(fd)


@dataclass
class CampaignRun:
    out: Path
    spec: CampaignSpec
    cases: int               # cases selected
    skipped: int             # already written before this run
    tally: Tally             # what this run wrote
    wall_time: float         # s, engine start-up included
    engine: dict

    @property
    def landings_per_second(self) -> float:
        return self.tally.landings / self.wall_time if self.wall_time > 0 else float("nan")


def _matches(label: str, selector: str) -> bool:
    """A cell's label against a selector: the exact label, or some of its `name=value` items."""
    items = {part.strip() for part in label.split(",")}
    return selector == label or {part.strip() for part in selector.split(",")} <= items


def select(spec: CampaignSpec, cells: Sequence[str] | None = None,
           controllers: Sequence[str] | None = None) -> tuple[CampaignSpec, list[int] | None]:
    """The spec with only the named controllers, and the indices of the cells selected (None: every cell). A
    cell selector is a label ('sea_state=SS5, heading_deg=180.0') or some of its items ('sea_state=SS5').
    Case numbers and draws stay those of the whole campaign."""
    if controllers:
        known = dict(spec.controllers)
        for name in controllers:
            if name not in known:
                raise CampaignError(f"--controller: got {name!r}; allowed: one of {', '.join(known)}")
        spec = replace(spec, controllers=tuple((n, o) for n, o in spec.controllers if n in controllers))
    if not cells:
        return spec, None
    chosen = set()
    for selector in cells:
        found = {cell.index for cell in spec.cells if _matches(cell.label, selector)}
        if not found:
            raise CampaignError(f"--cell: got {selector!r}; allowed: a cell's label or some of its items, cells: "
                                + "; ".join(repr(cell.label) for cell in spec.cells))
        chosen |= found
    return spec, sorted(chosen)


def case_ids(spec: CampaignSpec, cell_indices: Sequence[int] | None = None) -> list[int]:
    chosen = None if cell_indices is None else set(cell_indices)
    return [k for k in range(spec.total_cases) if chosen is None or spec.cell_of(k) in chosen]


def _identity(meta_spec: dict) -> dict:
    return {k: v for k, v in meta_spec.items() if k != "cases"}


def prepare(spec: CampaignSpec, out: Path, cell_indices: Sequence[int] | None, spec_file: str | None,
            require_existing: bool = False) -> tuple[ResultStore, dict]:
    """The store, with campaign.json written or checked against this run (CampaignError when it differs)."""
    store = ResultStore(out)
    now = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
    wanted = spec.to_dict()
    if store.exists():
        meta = store.read_meta()
        if meta.get("format") != FORMAT:
            raise CampaignError(f"{out}: campaign.json of format {meta.get('format')!r}; this version writes {FORMAT}")
        if _identity(meta["spec"]) != _identity(wanted):
            fields = sorted(k for k in set(meta["spec"]) | set(wanted)
                            if k != "cases" and meta["spec"].get(k) != wanted.get(k))
            raise CampaignError(f"{out}: holds campaign {meta['spec'].get('name')!r} with another spec "
                                f"(differs in: {', '.join(fields)}); give a new --out")
        if meta.get("cells") != (None if cell_indices is None else list(cell_indices)):
            raise CampaignError(f"{out}: was run with cells {meta.get('cells')}; give the same --cell or a new --out")
        meta["spec"] = wanted
        store.clean()
    else:
        if require_existing:
            raise CampaignError(f"--resume: {out} holds no campaign (no campaign.json)")
        if out.exists() and any(p.name != LOCK_FILE for p in out.iterdir()):
            raise CampaignError(f"--out: {out} exists and is not a campaign directory (no campaign.json)")
        meta = {"format": FORMAT, "spec": wanted, "spec_file": spec_file, "root_seed": spec.seed,
                "cells": None if cell_indices is None else list(cell_indices), "created": now, **provenance(),
                "runs": []}
    meta["runs"].append({"started": now})
    store.write_meta(meta)
    return store, meta


def run_campaign(spec: CampaignSpec, out: str | Path, workers: int | None = None, scheduler: str | None = None,
                 batch_size: int | None = None, cells: Sequence[str] | None = None,
                 controllers: Sequence[str] | None = None, progress: bool = False, spec_file: str | None = None,
                 require_existing: bool = False, target_batch_seconds: float = 3.0,
                 graph: GraphFlying | None = None) -> CampaignRun:
    """Fly the campaign's remaining cases into `out` (see the module docstring); CampaignError on bad input.

    The embedded pool's workers import the calling script again, as multiprocessing does: a script that
    calls this needs the `if __name__ == "__main__":` guard. With `graph`, each landing flies through the node
    graph (`graph_cases`), its run directory under `graph.runs_dir`."""
    out = Path(out)
    spec, cell_indices = select(spec, cells, controllers)
    problem = directory_problem(out, "--out")
    if problem is not None:
        raise CampaignError(problem)
    created = not out.exists()
    if require_existing and created:
        raise CampaignError(f"--resume: {out} holds no campaign (no campaign.json)")
    out.mkdir(parents=True, exist_ok=True)
    before = (out / "campaign.json").read_bytes() if (out / "campaign.json").is_file() else None
    tally = Tally()
    held = []
    try:
        with locked(out):
            held.append(True)
            return _run(spec, out, cell_indices, workers, scheduler, batch_size, progress, spec_file,
                        require_existing, target_batch_seconds, tally, graph)
    except BaseException:
        if held and tally.landings == 0:        # nothing flown: leave no trace of this run
            if created:
                shutil.rmtree(out, ignore_errors=True)
            elif before is not None:
                write_atomic(out / "campaign.json", lambda tmp: tmp.write_bytes(before))
            else:
                (out / LOCK_FILE).unlink(missing_ok=True)
        raise


def _run(spec, out, cell_indices, workers, scheduler, batch_size, progress, spec_file, require_existing,
         target_batch_seconds, tally: Tally, graph: GraphFlying | None) -> CampaignRun:
    store, meta = prepare(spec, out, cell_indices, spec_file, require_existing)
    wanted = case_ids(spec, cell_indices)
    done = store.done_cases()
    todo = [k for k in wanted if k not in done]
    landings = len(spec.controllers)
    start = time.perf_counter()
    if not todo:                 # nothing left: no engine to start
        meta["runs"][-1].update(engine="none", workers=0, cases=0, skipped=len(wanted))
        store.write_meta(meta)
        return CampaignRun(out, spec, len(wanted), len(wanted), Tally(), 0.0, {"engine": "none", "workers": 0})
    flyer = fly_batch if graph is None else functools.partial(fly_batch_graph, graph)
    pool = DaskPool(scheduler, flyer=flyer) if scheduler else ProcessPool(workers, flyer=flyer)
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=len(wanted), initial=len(wanted) - len(todo), unit="case", smoothing=0.05,
                   dynamic_ncols=True, file=sys.stderr, desc=f"{spec.name} ({landings} landings a case)")

    def on_rows(rows) -> None:
        tally.add(rows)
        if bar is not None:
            bar.update(len({row["case_id"] for row in rows}))
            bar.set_postfix(tally.postfix(), refresh=False)

    try:
        meta["runs"][-1].update(pool.describe(), cases=len(todo), skipped=len(wanted) - len(todo),
                                graph=None if graph is None else graph.to_dict())
        store.write_meta(meta)
        fly_cases(spec, todo, pool, store, batch_size, target_batch_seconds, on_rows=on_rows)
    finally:
        if bar is not None:
            bar.close()
    pool.close()
    wall = time.perf_counter() - start
    meta["runs"][-1].update(finished=_dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
                            wall_time=round(wall, 3))
    store.write_meta(meta)
    return CampaignRun(out, spec, len(wanted), len(wanted) - len(todo), tally, wall, pool.describe())
