"""The scenario's injected faults applied where the controllers' outputs are made, for the runner and the nodes.

The guidance node, the LQTI node and the MPC node call these on what their core
computed, and the runner calls the same ones at the same points in the same
order, so both fly the same faulted outputs (`acls_sim.faults.FaultSchedule`).
"""
from __future__ import annotations

import dataclasses

import numpy as np

from acls_graph.causes import INJECTED_SOLVER_FAIL
from acls_sim.faults import FaultSchedule

from .guidance import Guidance
from .mpc import MpcResult

GUIDANCE_NUMBERS = tuple(f.name for f in dataclasses.fields(Guidance))


def faulted_guidance(faults: FaultSchedule, step: int, guidance: Guidance) -> Guidance | None:
    """The guidance sent at `step` (None: silent)."""
    if not faults.faults:
        return guidance
    values = faults.apply("guidance", step, np.array([getattr(guidance, n) for n in GUIDANCE_NUMBERS]))
    return None if values is None else Guidance(*map(float, values))


def faulted_command(faults: FaultSchedule, target: str, step: int, command: np.ndarray) -> np.ndarray | None:
    """The LQTI's or the MPC's command sent at `step` (None: silent)."""
    return faults.apply(target, step, command)


def faulted_mpc(faults: FaultSchedule, step: int, result: MpcResult) -> MpcResult | None:
    """The MPC's answer at `step`: None when silent (no diagnostics, no command); an injected solver failure
    is reported unsolved with its own status text; otherwise its command faulted (a silent command: no
    answer at all, as the diagnostics say a command follows)."""
    if not faults.faults:
        return result
    if faults.silent("mpc", step):
        return None
    if faults.solver_fails(step):
        return dataclasses.replace(result, command=None, status_text=INJECTED_SOLVER_FAIL)
    if result.command is None:
        return result
    command = faulted_command(faults, "mpc", step, result.command)
    return None if command is None else dataclasses.replace(result, command=command)
