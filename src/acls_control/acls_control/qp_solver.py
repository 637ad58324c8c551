"""OSQP for the MPC's QP, a box-constrained QP of fixed size set up once and solved again every step.

Only P and q change between solves. `osqp.OSQP.update` also keeps a copy of the data for derivatives, and
`osqp.OSQP.solve` copies all of the solver's information into a new namespace on every call. For a solve
every control step, those copies took about a tenth of an MPC step's time. `BoxQp.solve` therefore makes
the same two calls on the compiled solver that `osqp.OSQP` wraps, its `_solver` attribute. That attribute
is private, so osqp is pinned in constraints.txt, and tests/test_mpc.py checks that `BoxQp.solve` gives
what the public `update` and `solve` give. This module is the only place that touches it.
"""
from __future__ import annotations

from typing import Any

import numpy as np
import osqp
from scipy import sparse

from acls_graph.record import record

OSQP_SOLVED = 1


def status_words(status_text: str) -> str:
    """An unsolved step's status as its cause words it ("not solved (OSQP status maximum iterations reached)")."""
    return f"OSQP status {status_text}"


@record
class QpAnswer:
    """One solve: the solver's status, its work, and its solution (None unless solved)."""

    status: int               # OSQP's status value (OSQP_SOLVED = 1)
    status_text: str
    iterations: int
    solve_time: float         # s, as the solver reports it
    x: np.ndarray | None

    @property
    def solved(self) -> bool:
        return self.status == OSQP_SOLVED


class BoxQp:
    """min 0.5 x'Px + q'x subject to lower <= x <= upper, with a dense P and q that change between solves."""

    def __init__(self, lower: np.ndarray, upper: np.ndarray, **settings: Any) -> None:
        n = len(lower)
        rows, cols = np.triu_indices(n)
        # OSQP stores P's upper triangle in CSC order, column by column, rows 0..j: as flat indices into P.
        order = np.lexsort((rows, cols))
        self._upper = np.ravel_multi_index((rows[order], cols[order]), (n, n))
        indptr = np.concatenate([[0], np.cumsum(np.arange(1, n + 1))])
        self.pattern = sparse.csc_matrix((np.ones(len(order)), rows[order], indptr), shape=(n, n))
        self.osqp = osqp.OSQP()
        self.osqp.setup(self.pattern, np.zeros(n), sparse.identity(n, format="csc"), lower, upper, **settings)
        self._native = self.osqp._solver

    def upper_values(self, P: np.ndarray) -> np.ndarray:
        """P's upper triangle in OSQP's order (what `update(Px=...)` takes)."""
        return P.take(self._upper)

    def solve(self, P: np.ndarray, q: np.ndarray) -> QpAnswer:
        """Solve with this P and q, warm started from the last solution if the settings ask for it."""
        native = self._native
        native.update_data_vec(q=q, l=None, u=None)
        native.update_data_mat(P_x=self.upper_values(P), P_i=None, A_x=None, A_i=None)
        native.solve()
        info = native.info
        solved = info.status_val == OSQP_SOLVED
        return QpAnswer(status=int(info.status_val), status_text=str(info.status), iterations=int(info.iter),
                        solve_time=float(info.solve_time), x=native.solution.x if solved else None)
