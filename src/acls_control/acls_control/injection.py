"""The scenario's injected faults applied where the controllers' outputs are made, for the runner and the nodes.

The guidance node and each controller's node call these on what their core
computed, and the runner calls the same ones at the same points in the same
order, so both fly the same faulted outputs (`acls_sim.faults.FaultSchedule`).
"""
from __future__ import annotations

import dataclasses

import numpy as np

from acls_graph.causes import INJECTED_SOLVER_FAIL
from acls_graph.controllers import kind
from acls_sim.faults import FaultSchedule

from .controllers import Answer
from .guidance import Guidance

GUIDANCE_NUMBERS = tuple(f.name for f in dataclasses.fields(Guidance))


def faulted_guidance(faults: FaultSchedule, step: int, guidance: Guidance) -> Guidance | None:
    """The guidance sent at `step` (None: silent)."""
    if not faults.faults:
        return guidance
    values = faults.apply("guidance", step, np.array([getattr(guidance, n) for n in GUIDANCE_NUMBERS]))
    return None if values is None else Guidance(*map(float, values))


def faulted_command(faults: FaultSchedule, target: str, step: int, command: np.ndarray) -> np.ndarray | None:
    """A controller's command sent at `step` (None: silent)."""
    return faults.apply(target, step, command)


def faulted_answer(faults: FaultSchedule, target: str, step: int, answer: Answer) -> Answer | None:
    """Controller `target`'s answer at `step`, None when silent.

    A kind that always answers a command has it faulted. A kind with a status topic (the MPC's diagnostics) is
    silent as a whole (no status, no command); an injected solver failure is reported without a command with its
    own status text; otherwise its command is faulted (a silent command: no answer at all, as the status says a
    command follows).
    """
    if not faults.faults:
        return answer
    if kind(target).status_topic is None:
        command = None if answer.command is None else faulted_command(faults, target, step, answer.command)
        return None if command is None else dataclasses.replace(answer, command=command)
    if faults.silent(target, step):
        return None
    if faults.solver_fails(target, step):
        detail = answer.detail
        if dataclasses.is_dataclass(detail) and not isinstance(detail, type):   # an instance (MpcResult)
            detail = dataclasses.replace(detail, command=None, status_text=INJECTED_SOLVER_FAIL)
        return Answer(None, INJECTED_SOLVER_FAIL, detail)
    if answer.command is None:
        return answer
    command = faulted_command(faults, target, step, answer.command)
    return None if command is None else dataclasses.replace(answer, command=command)
