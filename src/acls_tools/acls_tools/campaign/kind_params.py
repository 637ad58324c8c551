"""A campaign arm's controller settings: `params.<kind>.<setting>` among its overrides.

    controllers:
      acls: {controller.kind: acls}
      acls-dmc-off: {controller.kind: acls, params.acls.dmc_enabled: false}

A controller arm's overrides are scenario paths, except those under `params.`: they set one of
a controller kind's settings (what its node's params file sets in the graph, `params` to the
runner), so that a campaign can compare a kind with itself tuned otherwise on the same cases.
Each is checked when the spec is read: the kind must be one the arm flies, the setting one it
declares, the value inside its range; the error names the campaign field.
"""
from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from acls_graph import controllers
from acls_graph.spec import Collector, SpecError

PREFIX = "params."

Overrides = Iterable[tuple[str, Any]]


def is_kind_param(path: str) -> bool:
    return path.startswith(PREFIX)


def scenario_overrides(overrides: Overrides) -> tuple[tuple[str, Any], ...]:
    """The arm's overrides that are scenario paths."""
    return tuple((path, value) for path, value in overrides if not is_kind_param(path))


def kind_params(overrides: Overrides) -> dict[str, dict[str, Any]]:
    """kind -> {setting: value} of the arm's `params.` overrides (checked when the spec was read)."""
    params: dict[str, dict[str, Any]] = {}
    for path, value in overrides:
        if is_kind_param(path):
            kind, _, name = path.removeprefix(PREFIX).partition(".")
            params.setdefault(kind, {})[name] = value
    return params


def check_kind_params(arm: str, overrides: Overrides, flown: str) -> list[SpecError]:
    """What is wrong with the arm's `params.` overrides, each error naming its field; `flown` is the
    controller the arm flies (its `controller.kind`, else the base scenario's)."""
    found = Collector()
    try:
        kinds = controllers.phases(flown).kinds
    except SpecError:
        return []           # the scenario's validation names a bad controller.kind
    for path, value in overrides:
        if not is_kind_param(path):
            continue
        field = f"controllers.{arm}.{path}"
        kind, _, name = path.removeprefix(PREFIX).partition(".")
        with found.check():
            if kind not in kinds or not name or "." in name:
                raise SpecError(field, f"allowed: params.<kind>.<setting> for a kind the arm flies ({flown}: "
                                       + ", ".join(kinds) + ")")
            settings = {s.name: s for s in controllers.kind(kind).load_settings()}
            if name not in settings:
                raise SpecError(field, f"unknown setting of {kind}; allowed: " + ", ".join(sorted(settings)))
            settings[name].check(value, prefix=f"controllers.{arm}.{PREFIX}{kind}.")
    return found.errors

