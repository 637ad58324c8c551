"""Why an answer is missing from a step: the one wording of each cause, shared by the nodes and the runner.

A cause follows the sender's name in the supervisor's status, the run's result,
the recording and the report ("mpc lost (liveliness lapsed at step 1083)",
"mpc not solved (OSQP status maximum iterations reached)", "mpc silent (injected)"), so the runner and the
node graph give the same reason for the same event, and different events never
share a reason. ROS-free: the runner uses it too.
"""
from __future__ import annotations

LAPSED = "liveliness lapsed"     # the sender's DDS liveliness lease ran out (killed, hung, or paused too long)
LEFT = "left the graph"          # its publisher went away (the process ended, or was unmatched by discovery)


def lost(step: int, how: str = LAPSED) -> str:
    """A sender gone from the graph, seen while step `step` was waited for; its answers count as missing from it."""
    return f"lost ({how} at step {step})"


INJECTED_SOLVER_FAIL = "injected solver_fail"      # the MPC's status text on an injected solver failure


def not_solved(status: str) -> str:
    """A final step whose kind gave no command, with its status in the kind's own words
    (`ControllerKind.worded_status`: the MPC's "OSQP status ..."), or an injected failure."""
    return f"not solved ({status})"


def injected(kind: str) -> str:
    """A sender that sends nothing this step by the scenario's injected fault (acls_sim.faults)."""
    return f"{kind} (injected)"


def rejected(problem: str) -> str:
    """An answer that came but failed the receiver's check (not finite, out of range)."""
    return f"rejected ({problem})"


def without(sender: str, cause: str) -> str:
    """A sender that cannot answer because one of its inputs (another sender) is missing for that cause."""
    return f"without its input ({missing(sender, cause)})"


def late(wall_limit: float) -> str:
    """Real-time mode only: an answer that was not in when the step was decided."""
    return f"late (not in within {wall_limit:g} s wall or before the next state, real-time mode)"


def missing(sender: str, cause: str | None) -> str:
    """'<sender> <cause>', or '<sender> missing' where no cause is known."""
    return f"{sender} {cause or 'missing'}"
