"""Injected faults: the scenario's `faults:` section and the schedule that applies it, at exact sim steps.

A fault is `{target, kind, start, end}` (or `duration` instead of end; plus the
kind's own value): from sim time `start` to `end` (inclusive, s) the target's
output is replaced as the kind says. The targets are the nodes' outputs (the guidance's numbers, the
LQTI's and the MPC's commands) and the sim's deck measurement samples; the
owner of the output applies the fault to what it computed, the same way in the
runner and in the node graph (`FaultSchedule.apply`), and every consumer knows
the schedule from the scenario, so nobody waits for an output that is silent
by injection (`silent_senders`). Deterministic: noise is drawn from the fault's
seed and the step, frozen and delay read the schedule's own history of the
owner's outputs. ROS-free.
"""
from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from acls_graph.controllers import fault_inputs, fault_targets
from acls_graph.spec import Setting, SpecError, check_section

from .sea_deck import DeckSample

# The targets, the kinds each accepts and who needs whose output in the same step (a sender whose input is
# silent is silent too) are the registry's (`acls_graph.controllers.fault_targets`, `fault_inputs`). The deck
# measurement carries the ship's position every step: a step without its samples is a dropout, and samples
# arrive in varying numbers a step, so neither silence nor a delay in steps is defined for it.

FAULT_SETTINGS = (
    Setting("target", str, doc="whose output is faulted: guidance, a controller kind, deck_measurement"),
    Setting("kind", str, doc="what happens to it (the kinds the target accepts)"),
    Setting("start", float, minimum=0.0, maximum=1000.0, unit="s", doc="first sim time faulted"),
    Setting("end", float, None, 0.0, 1000.0, unit="s", doc="last sim time faulted (>= start); or give duration"),
    Setting("duration", float, None, 0.0, 1000.0, unit="s", doc="instead of end: end = start + duration"),
    Setting("value", float, 0.0, -1e6, 1e6, doc="bias: added to every number of the output (SI units)"),
    Setting("sigma", float, 0.0, 0.0, 1e6, doc="noise: std of the white noise added to every number"),
    Setting("steps", int, 1, 1, 10000, doc="delay: the output of this many steps before is sent"),
    Setting("seed", int, 0, 0, 2**31 - 1, doc="noise: seed of its draws"),
)


@dataclass(frozen=True)
class FaultSpec:
    target: str
    kind: str
    start: float               # s, sim time
    end: float                 # s, sim time, >= start
    value: float = 0.0         # bias
    sigma: float = 0.0         # noise std
    steps: int = 1             # delay
    seed: int = 0              # noise


def check_faults(entries: Any, prefix: str = "faults") -> tuple[FaultSpec, ...]:
    """The `faults:` section validated; SpecError names the entry ("faults[2].kind") and what is allowed."""
    if entries is None:
        return ()
    if not isinstance(entries, Sequence) or isinstance(entries, str | bytes):
        raise SpecError(prefix, f"expected a list of faults, got {type(entries).__name__}")
    faults = []
    for i, entry in enumerate(entries):
        name = f"{prefix}[{i}]"
        if not isinstance(entry, Mapping):
            raise SpecError(name, f"expected a mapping {{target, kind, start, end}}, got {type(entry).__name__}")
        values = check_section(FAULT_SETTINGS, entry, prefix=name + ".")
        duration = values.pop("duration")
        if (values["end"] is None) == (duration is None):
            raise (SpecError(f"{name}.end", "missing; allowed: end (s, >= start) or duration (s)")
                   if duration is None else
                   SpecError(f"{name}.duration", f"got {duration!r} and end {values['end']!r}; allowed: one of them"))
        if duration is not None:
            values["end"] = values["start"] + duration
        spec = FaultSpec(**values)
        targets = fault_targets()
        if spec.target not in targets:
            raise SpecError(f"{name}.target", f"got {spec.target!r}; allowed: one of "
                                              + ", ".join(repr(t) for t in targets))
        if spec.kind not in targets[spec.target]:
            raise SpecError(f"{name}.kind", f"got {spec.kind!r}; allowed for target {spec.target!r}: "
                                            + ", ".join(targets[spec.target]))
        if spec.end < spec.start:
            raise SpecError(f"{name}.end", f"got {spec.end!r}; allowed: >= start ({spec.start!r})")
        faults.append(spec)
    return tuple(faults)


def faults_to_dict(faults: Sequence[FaultSpec]) -> list[dict[str, Any]]:
    return [asdict(f) for f in faults]


def first_step(time: float, time_step: float) -> int:
    """The first step whose sim time is at or after `time` (to a millionth of a step: 22.0 s is step 1100)."""
    return math.ceil(time / time_step - 1e-6)


def last_step(time: float, time_step: float) -> int:
    """The last step whose sim time is at or before `time`."""
    return math.floor(time / time_step + 1e-6)


class FaultSchedule:
    """The scenario's faults over the steps; `apply` them where the output is made, once a step per target."""

    def __init__(self, faults: Sequence[FaultSpec], time_step: float):
        self.faults = tuple(faults)
        self.windows = tuple((first_step(f.start, time_step), last_step(f.end, time_step)) for f in self.faults)
        depth = 1 + max((f.steps for f in self.faults if f.kind == "delay"), default=0)
        self._history: dict[str, deque[np.ndarray]] = {t: deque(maxlen=depth) for t in fault_targets()}  # newest last
        self._inputs = fault_inputs()
        self._held: dict[int, np.ndarray] = {}                          # fault index -> the frozen value

    def active(self, target: str, step: int) -> tuple[int, ...]:
        """The indices of the faults on `target` active at `step`, in the section's order."""
        if not self.faults:
            return ()
        return tuple(i for i, (f, (a, b)) in enumerate(zip(self.faults, self.windows, strict=True))
                     if f.target == target and a <= step <= b)

    def kinds(self, target: str, step: int) -> tuple[str, ...]:
        if not self.faults:
            return ()
        return tuple(self.faults[i].kind for i in self.active(target, step))

    def silent(self, target: str, step: int) -> bool:
        """Whether `target` sends nothing at `step` by injection (its own fault, or an input's)."""
        return "silent" in self.kinds(target, step) or any(self.silent(s, step) for s in self._inputs.get(target, ()))

    def solver_fails(self, target: str, step: int) -> bool:
        return "solver_fail" in self.kinds(target, step)

    def apply(self, target: str, step: int, values: np.ndarray | None) -> np.ndarray | None:
        """The output `target` sends at `step` for the `values` it computed (None: it sends nothing).

        Call once per step the owner computes an output (also outside fault windows: frozen and delay read
        the history). Rows of a 2-D array are samples (the deck measurement's): a dropout sends none.
        """
        if values is None:
            return None
        if not self.faults:          # nothing injected in this run: no history, no copy
            return np.asarray(values, dtype=float)
        true = np.array(values, dtype=float)
        history = self._history[target]
        previous = history[-1] if history else None
        history.append(true)
        out = true.copy()
        for i in self.active(target, step):
            f = self.faults[i]
            if f.kind == "silent":
                return None
            if f.kind == "nan":
                out = np.full_like(out, np.nan)
            elif f.kind == "bias":
                out = out + f.value
            elif f.kind == "noise":
                rng = np.random.default_rng(np.random.SeedSequence(f.seed, spawn_key=(step,)))
                out = out + rng.normal(0.0, f.sigma, out.shape)
            elif f.kind == "frozen":
                if i not in self._held:      # the last value before the window (or the window's first)
                    held = previous if previous is not None and previous.size else true
                    if held.size:
                        self._held[i] = held[-1] if held.ndim == 2 else held
                if i in self._held and out.size:
                    out = np.broadcast_to(self._held[i], out.shape).copy()
            elif f.kind == "delay":
                out = history[max(0, len(history) - 1 - f.steps)].copy()
            elif f.kind == "dropout":
                out = out[:0]
            # solver_fail is the MPC's to apply (no command, its diagnostics say unsolved)
        return out



def faulted_samples(faults: FaultSchedule, step: int, samples: Sequence[DeckSample]) -> list[DeckSample]:
    """The deck measurement's samples sent at `step`: their height, rate and pitch faulted (dropout: none)."""
    if not faults.faults:
        return list(samples)
    values = np.array([[s.height, s.rate, s.pitch] for s in samples], dtype=float).reshape(-1, 3)
    out = faults.apply("deck_measurement", step, values)
    assert out is not None, "the deck measurement takes no silent fault (a dropout sends no rows)"
    return [s._replace(height=float(h), rate=float(r), pitch=float(p))
            for s, (h, r, p) in zip(samples, out, strict=False)]     # a dropout leaves no rows
