"""The MPC's prediction grid: the exact response of the prediction state at the nodes of a grid of step tau.

The prediction state s = [x_U, y, z_C, w] (the UAV perturbation, its integral, the deck's heave state)
follows s' = A s + B u + E [u_s, 1] with inputs held over each interval; its zero-order-hold response
at the nodes depends on tau alone (one matrix exponential and its powers). With gusts, the plant's gust
input B_g [u_g, alpha_g] (held per interval too) is two more input columns: a known gust (the burble
feed-forward) enters the prediction as the inputs do, through the same Toeplitz map. The fixed grid of a model is
made once per process and shared; the shrinking horizon asks for a grid of its own step each step.
"""
from __future__ import annotations

import numpy as np
from scipy.linalg import expm

from acls_graph.record import record
from acls_sim.deck import HeaveModel
from acls_sim.uav import UavModel

STATES = 10           # s = [x_U (4), y = integral of x_U (4), z_C, w]
INTEGRAL = slice(4, 8)
DECK = 8


@record
class NodeResponse:
    """Exact response of the prediction state at nodes j = 0..M of a grid of step tau, inputs held per interval:

        s_j = free[j] s_0 + exogenous[j] [u_s, 1] + forced[j] U,

    of which only the integral rows of `forced` are kept (the deck does not respond to U, and range and
    altitude follow from the integral); with gusts, `gust_integral` is the same map of the stacked gusts
    G = [u_g, alpha_g] per interval (+ gust_integral[j] G).
    """

    times: np.ndarray             # (M+1,) s, t_j = j tau
    free: np.ndarray              # (M+1, 10, 10)
    exogenous: np.ndarray         # (M+1, 10, 2)
    forced_integral: np.ndarray   # (M+1, 4, 2M)
    gust_integral: np.ndarray | None = None   # (M+1, 4, 2M), a grid with gusts only


def prediction_system(model: UavModel, heave: HeaveModel, gusts: bool = False) -> np.ndarray:
    """[[A, B, E], [0, 0, 0]] of s' = A s + B u + E [u_s, 1], the matrix whose exponential is one interval;
    with gusts, B is [B, B_g] and u [u, u_g, alpha_g]."""
    n, m = STATES, 4 if gusts else 2
    system = np.zeros((n + m + 2, n + m + 2))
    system[:4, :4] = model.A
    system[INTEGRAL, :4] = np.eye(4)
    system[DECK:n, DECK:n] = heave.A
    system[:4, n:n + 2] = model.B
    if gusts:
        system[:4, n + 2:n + 4] = model.gust_input
    system[DECK:n, n + m] = heave.B
    system[:4, n + m + 1] = -model.B @ model.trim.inputs       # the model sees inputs relative to trim
    return system


class NodeGrid:
    """Stacks the exact one-interval map over M intervals of any length tau (held inputs, zero-order hold)."""

    def __init__(self, system: np.ndarray, intervals: int):
        self.system = system
        self.M = M = intervals
        self.inputs = m = len(system) - STATES - 2      # 2, or 4 with the gusts
        # Node j responds to input i through the Markov parameter of lag j-1-i; lag M is a zero block, for
        # inputs not yet applied at node j (lower block-Toeplitz). Kept as flat indices into the Markov
        # parameters of the integral rows, markov[lag, row, input], laid out [node, row, stacked input].
        lag = np.arange(M + 1)[:, None] - 1 - np.arange(M)[None, :]
        flat = np.arange((M + 1) * 4 * m).reshape(M + 1, 4, m)
        self._toeplitz = flat[np.where(lag >= 0, lag, M)].transpose(0, 2, 1, 3).reshape(M + 1, 4, M * m)
        self._toeplitz.setflags(write=False)

    def response(self, tau: float) -> NodeResponse:
        """The grid of step tau: one matrix exponential for one interval, its powers for the nodes."""
        n, m, M = STATES, self.inputs, self.M
        step = expm(self.system * tau)
        Phi, held = step[:n, :n], step[:n, n:]     # s+ = Phi s + held [u, u_s, 1] over one interval
        free = np.empty((M + 1, n, n))           # Phi^j, the free response at node j
        free[0] = np.eye(n)
        for j in range(M):
            free[j + 1] = Phi @ free[j]
        later = free[:M] @ held                     # k intervals after one interval's input: Phi^k held
        exogenous = np.zeros((M + 1, n, 2))
        np.cumsum(later[:, :, m:], axis=0, out=exogenous[1:])
        markov = np.zeros((M + 1, 4, m))
        markov[:M] = later[:, INTEGRAL, :m]
        per_interval = markov.take(self._toeplitz).reshape(M + 1, 4, M, m)     # [node, row, interval, (u, g)]
        gusts = per_interval[..., 2:].reshape(M + 1, 4, 2 * M) if m > 2 else None
        return NodeResponse(tau * np.arange(M + 1), free, exogenous, per_interval[..., :2].reshape(M + 1, 4, 2 * M),
                            gusts)


def node_grids(model: UavModel, heave: HeaveModel, intervals: int,
               prediction_step: float, gusts: bool = False) -> tuple[NodeGrid, NodeResponse]:
    """The node grid of a model and its fixed-step response, made once per process (a campaign's landings
    share them; they are only read)."""
    key = (model.cache_key(), heave, intervals, prediction_step, gusts)
    if key not in _GRIDS:
        grid = NodeGrid(prediction_system(model, heave, gusts), intervals)
        fixed = grid.response(prediction_step)
        for array in (grid.system, fixed.times, fixed.free, fixed.exogenous, fixed.forced_integral,
                      fixed.gust_integral):
            if array is not None:
                array.setflags(write=False)
        _GRIDS[key] = grid, fixed
    return _GRIDS[key]


_GRIDS: dict[tuple, tuple[NodeGrid, NodeResponse]] = {}
