"""A scenario file's `base:`: a shipped scenario or another file whose sections this file's fields go on top of.

    base: ss5_carrier            # a shipped scenario, or a scenario file relative to this one
    name: ss5_carrier_airwake
    air: {wind_over_deck: 15.43}

The file's data is its base's (itself resolved the same way, to a depth of MAX_DEPTH) with
this file's fields on top: a mapping is merged key by key, anything else (a number, a list
such as `faults:`) replaced whole. The base's `name` is not inherited: a file without one is
named after the file. Plain YAML data in and out; the scenario validates the result
(`acls_sim.scenario.load_scenario`), so a field is checked once, wherever it came from.
"""
from __future__ import annotations

import copy
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

MAX_DEPTH = 8


def merged(base: Mapping[str, Any], top: Mapping[str, Any]) -> dict[str, Any]:
    """`base` with `top` on top: mappings merged key by key, any other value replaced."""
    out = copy.deepcopy(dict(base))
    for key, value in top.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = merged(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def resolved(data: Any, path: Path, read: Callable[[Path], Any], shipped: Callable[[str], Path],
             fail: Callable[[str], Exception], chain: tuple[Path, ...] = ()) -> Any:
    """The file's data with its `base:` resolved (data without one as it is). `read` loads a file's YAML,
    `shipped` gives a shipped scenario's path by name (or raises), `fail` makes the error to raise."""
    if not isinstance(data, Mapping) or "base" not in data:
        return data
    reference = data["base"]
    if not isinstance(reference, str) or not reference.strip():
        raise fail(f"base: got {reference!r}; allowed: a shipped scenario's name or a scenario file")
    if reference.endswith((".yaml", ".yml")) or "/" in reference:
        base_path = Path(reference) if Path(reference).is_absolute() else path.parent / reference
    else:
        base_path = shipped(reference)
    chain = (*chain, path.resolve())
    if base_path.resolve() in chain:
        raise fail("base: a cycle: " + " -> ".join(p.name for p in (*chain, base_path.resolve())))
    if len(chain) > MAX_DEPTH:
        raise fail(f"base: more than {MAX_DEPTH} files deep")
    base = resolved(read(base_path), base_path, read, shipped, fail, chain)
    if not isinstance(base, Mapping):
        raise fail(f"base: {base_path} is not a mapping of sections")
    base = {k: v for k, v in base.items() if k != "name"}
    return merged(base, {k: v for k, v in data.items() if k != "base"})
