"""A campaign's directory: the result parts (Parquet, one per batch, written atomically) and campaign.json.

    DIR/campaign.json              the spec (with its base scenario), root seed, package versions,
                                   commit, machine, and one entry per `run` (engine, workers, cases)
    DIR/results/part-<first case>.parquet   one batch's rows; a file is complete or absent

A part is written as `part-<first>.parquet.tmp`, flushed to disk, then renamed: a driver
killed at any instant leaves only whole parts (and maybe a .tmp, removed on resume). A
resume reads the `case_id` column of every part and skips those cases. Rows come back
sorted by (case_id, controller_index), whatever the batches were.
"""
from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from acls_graph.loader import LoadError, load_json

from .cases import MEASURED_NAMES, row_columns
from .spec import CampaignError, CampaignSpec, spec_from_dict

REPAIR_HINT = ("restore it from a copy, or move {dir} aside and run the campaign again (the cases are "
               "seeded: it flies the same landings)")

ARROW_TYPES = {"float64": pa.float64(), "int64": pa.int64(), "bool": pa.bool_(), "string": pa.string()}
PACKAGES = ("numpy", "scipy", "osqp", "pyarrow", "distributed", "dask", "tqdm", "matplotlib", "pyyaml")


def schema(spec: CampaignSpec) -> pa.Schema:
    """The rows' Arrow schema; each field carries its column's unit and doc as metadata, so that a part read
    without acls still says that `max_abs_elevator` is in rad (docs/reference.md lists them all)."""
    return pa.schema([pa.field(c.name, ARROW_TYPES[c.kind], metadata={"unit": c.unit, "doc": c.doc})
                      for c in row_columns(spec)])


def rows_table(spec: CampaignSpec, rows: Sequence[dict[str, Any]]) -> pa.Table:
    s = schema(spec)
    return pa.Table.from_arrays([pa.array([row.get(f.name) for row in rows], type=f.type) for f in s], schema=s)


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_atomic(path: Path, write) -> None:
    """write(tmp_path) then rename over `path`: the file is complete or absent."""
    tmp = path.with_name(path.name + ".tmp")
    write(tmp)
    with open(tmp, "rb+") as f:
        os.fsync(f.fileno())
    os.replace(tmp, path)
    _fsync_dir(path.parent)


class ResultStore:
    def __init__(self, directory: str | Path):
        self.dir = Path(directory)
        self.results = self.dir / "results"
        self.meta_path = self.dir / "campaign.json"

    # ------------------------------------------------------------------ parts
    def parts(self) -> list[Path]:
        return sorted(self.results.glob("part-*.parquet"))

    def write_part(self, spec: CampaignSpec, rows: Sequence[dict[str, Any]]) -> Path:
        """One batch's rows as one part, named by its first case."""
        self.results.mkdir(parents=True, exist_ok=True)
        first = min(row["case_id"] for row in rows)
        path = self.results / f"part-{first:09d}.parquet"
        table = rows_table(spec, rows)
        write_atomic(path, lambda tmp: pq.write_table(table, tmp, compression="zstd"))
        return path

    def clean(self) -> list[Path]:
        """Remove the temporary parts a killed driver left; returns them."""
        stale = sorted(self.results.glob("*.tmp")) if self.results.is_dir() else []
        for path in stale:
            path.unlink()
        return stale

    def read_part(self, path: Path, columns: Sequence[str] | None = None) -> pa.Table:
        """One part's rows; CampaignError naming the part and what to do when it cannot be read."""
        try:
            return pq.read_table(path, columns=None if columns is None else list(columns))
        except (pa.ArrowException, OSError, KeyError, ValueError) as error:
            detail = " ".join(str(error).split())[:200]
            raise CampaignError(f"{path}: damaged result part ({detail}); set it aside with `python -m "
                                f"acls_tools.campaign check {self.dir} --repair` (its cases are flown again by "
                                "the next run)") from None

    def done_cases(self) -> set[int]:
        done: set[int] = set()
        for path in self.parts():
            done.update(self.read_part(path, ["case_id"]).column("case_id").to_pylist())
        return done

    def failed_rows(self, limit: int = 3) -> tuple[int, list[str]]:
        """(how many stored landings are `error` or `crashed` rows, the first `limit` of them in words)."""
        count, first = 0, []
        for path in self.parts():
            rows = self.read_part(path, ["case_id", "controller", "outcome", "reason"]).to_pylist()
            for row in rows:
                if row["outcome"] in ("error", "crashed"):
                    count += 1
                    if len(first) < limit:
                        first.append(f"case {row['case_id']} ({row['controller']}) {row['outcome']}: {row['reason']}")
        return count, first

    def check(self, repair: bool = False) -> tuple[list[str], list[Path]]:
        """(the damaged files in words, the parts set aside): campaign.json and every part read whole. With
        `repair`, damaged parts are moved to DIR/damaged/ (kept, not deleted): their cases are flown again by the
        next run. A damaged campaign.json is named, never changed."""
        problems: list[str] = []
        try:
            spec = self.spec()
        except CampaignError as error:
            return [str(error)], []
        expected = set(schema(spec).names)
        aside: list[Path] = []
        for path in self.parts():
            try:
                table = self.read_part(path)
                missing = expected - set(table.column_names)
                if missing:
                    raise CampaignError(f"{path}: damaged result part (no columns {', '.join(sorted(missing))})")
            except CampaignError as error:
                problems.append(str(error).split("; set it aside")[0])
                if repair:
                    target = self.dir / "damaged" / path.name
                    target.parent.mkdir(exist_ok=True)
                    os.replace(path, target)
                    aside.append(target)
        return problems, aside

    def read(self) -> pa.Table:
        """Every row, sorted by (case_id, controller_index); ValueError if a landing appears twice."""
        parts = self.parts()
        if not parts:
            raise FileNotFoundError(f"{self.results}: no result parts")
        table = pa.concat_tables([self.read_part(p) for p in parts])
        table = table.sort_by([("case_id", "ascending"), ("controller_index", "ascending")])
        keys = np.stack([table.column("case_id").to_numpy(), table.column("controller_index").to_numpy()])
        if keys.shape[1] > 1 and np.any(np.all(keys[:, 1:] == keys[:, :-1], axis=0)):
            raise ValueError(f"{self.results}: a landing is stored twice")
        return table

    # ------------------------------------------------------------------ campaign.json
    def exists(self) -> bool:
        return self.meta_path.is_file()

    def read_meta(self) -> dict:
        """campaign.json's mapping; CampaignError naming the file and what to do when it is damaged."""
        if not self.meta_path.exists():
            raise CampaignError(f"{self.dir}: holds no campaign (no campaign.json)")
        try:
            meta = load_json(self.meta_path, "campaign.json")
        except LoadError as error:
            raise CampaignError(f"{error}; {REPAIR_HINT.format(dir=self.dir)}") from None
        if not isinstance(meta, dict) or not isinstance(meta.get("spec"), dict) \
                or not isinstance(meta["spec"].get("base_scenario"), dict):
            raise CampaignError(f"{self.meta_path}: damaged campaign.json (no spec with its base_scenario); "
                                + REPAIR_HINT.format(dir=self.dir))
        return meta

    def write_meta(self, meta: dict) -> None:
        self.dir.mkdir(parents=True, exist_ok=True)
        text = json.dumps(meta, indent=2) + "\n"
        write_atomic(self.meta_path, lambda tmp: tmp.write_text(text))

    def spec(self) -> CampaignSpec:
        """The campaign's spec as stored (its base scenario included: nothing is resolved again)."""
        meta = self.read_meta()
        return spec_from_dict(meta["spec"], source=str(self.meta_path), base_scenario=meta["spec"]["base_scenario"])


def value_differs(a: Any, b: Any) -> bool:
    """Bit for bit: floats compared by their bytes (NaN equals NaN, -0.0 differs from 0.0)."""
    if isinstance(a, float) and isinstance(b, float):
        return np.float64(a).tobytes() != np.float64(b).tobytes()
    return a != b or type(a) is not type(b)


def differences(stored: dict[str, Any], fresh: dict[str, Any], ignore: Iterable[str] = MEASURED_NAMES) -> list[str]:
    skip = set(ignore)
    return [f"{key}: stored {stored.get(key)!r}, now {fresh.get(key)!r}" for key in stored
            if key not in skip and value_differs(stored.get(key), fresh.get(key))]


def table_differences(a: pa.Table, b: pa.Table, ignore: Iterable[str] = MEASURED_NAMES, limit: int = 20) -> list[str]:
    """Row by row, field by field, floats bit for bit: empty when the two tables hold the same results."""
    if a.num_rows != b.num_rows:
        return [f"{a.num_rows} rows against {b.num_rows}"]
    if set(a.column_names) != set(b.column_names):
        return [f"columns differ: {sorted(set(a.column_names) ^ set(b.column_names))}"]
    out = []
    for row_a, row_b in zip(a.to_pylist(), b.to_pylist(), strict=True):
        out += [f"case {row_a['case_id']} {row_a['controller']}: {d}" for d in differences(row_a, row_b, ignore)]
        if len(out) >= limit:
            break
    return out[:limit]


def provenance() -> dict[str, Any]:
    """Package versions, the source commit and the machine (NumPy's streams are only promised per build)."""
    from importlib import metadata

    versions = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    source = Path(__file__).resolve().parent
    commit = None
    dirty = None
    try:
        commit = subprocess.run(["git", "-C", str(source), "rev-parse", "HEAD"], capture_output=True, text=True,
                                timeout=10, check=True).stdout.strip()
        status = subprocess.run(["git", "-C", str(source), "status", "--porcelain", "--untracked-files=no"],
                                capture_output=True, text=True, timeout=10, check=True).stdout
        dirty = bool(status.strip())
    except (OSError, subprocess.SubprocessError):
        pass
    machine = {"node": platform.node(), "platform": platform.platform(), "processor": platform.machine(),
               "cpus": os.cpu_count(), "python_executable": sys.executable}
    return {"versions": versions, "commit": commit, "commit_dirty": dirty, "machine": machine}
