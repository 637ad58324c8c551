"""The ramp in the landing MPC: the hook kept above the ramp at the predicted crossing, and the touchdown
within the ship's sink-rate limit, as soft constraints.

When the UAV's predicted range passes the ramp's distance d inside the horizon (between
nodes j and j+1, at fraction f, found on the plan that holds the last command: over 2 s the
range hardly depends on the inputs), the hook's height there is linear in the inputs U:

    h_hook(t_c) = (1 - f) h_j(U) + f h_{j+1}(U) - hook_offset.

The constraint asks h_hook(t_c) - z_ramp(t_c) >= c_min + k sigma_ramp(t_c), with z_ramp and
sigma_ramp read from the ramp's forecast (acls_control.ramp_knowledge) at the crossing instant.
It is soft with an exact (L1) penalty: a slack s >= 0 is added to its left side and rho s to
the cost. For rho above the constraint's multiplier the optimum is the hard constraint's
whenever that is feasible (s = 0), and otherwise the QP still solves with the least
violation the inputs' limits allow, so a demand beyond reach never leaves the step
unsolved; the step says so (`RampPlan.slack`). The plain QP is solved first: a plan that
already passes high enough is the constrained optimum as well, and only a plan that would
pass low is solved again with the constraint. A quadratic weight on s (1 m^-2) beside the
linear one keeps OSQP's ADMM converging (the penalty stays exact while rho exceeds the
multiplier: the quadratic term's slope is 0 at s = 0): with 1e-6 it stopped at 4000
iterations on the QP test's step; over the 872 guarded steps of nine SS6 carrier landings
(the shipped campaign's cases 751-783), a weight of 1 m^-2 left 9 steps unsolved (median
525 iterations), 100 m^-2 none (median 225, max 3400). The guarded problem is set up once
(its sparsity fixed) and updated each step the crossing lies inside the horizon; on any other
step the plain MPC's own QP is solved.

The touchdown's sink rate is bounded the same way, once the horizon ends at the predicted
touchdown: the plan's sink relative to the deck over its last interval tau,

    ((z_M - z_{M-1}) - (h_M - h_{M-1})) / tau <= the ship's sink_rate_limit,

linear in U like the ramp's row, soft with a slack of its own. It is posed only for a plan
that would land harder than that (in a QP with both rows, set up the first time one does),
so a landing within the limit flies exactly as without it.

`RampGuardedMpc` is the landing MPC with the constraint (`MpcController` builds the QP the
same way; only the solve differs); its `RampPlan` is the diagnostics' predicted clearance
and slack.
"""
from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import osqp
from scipy import sparse

from .deck_forecast import DeckForecast
from .mpc import LandingQp, MpcConfig, MpcController, MpcInput, MpcResult
from .qp_solver import OSQP_SOLVED

# the ramp's forecast computed when asked: a step reads it only when the crossing lies inside its horizon
RampSource = Callable[[], DeckForecast | None]


@dataclass(frozen=True)
class RampConstraintConfig:
    ramp_distance: float                 # m, ramp aft of the touchdown point (the ship's deck)
    clearance_min: float = 3.05          # m, the ship's minimum hook-to-ramp clearance
    k_sigma: float = 2.0                 # margin in standard deviations of the ramp's forecast height
    hook_offset: float = 0.0             # m, hook below the UAV's reference point
    sink_rate_limit: float = math.inf    # m/s, the ship's hard-landing limit on the relative sink rate
    penalty: float = 1e3                 # rho, cost per m of slack (above any multiplier the cost gives)
    slack_weight: float = 100.0          # m^-2, the slack's quadratic weight (ADMM's convergence)


@dataclass(slots=True)   # made every control step: not frozen (a frozen __init__ costs 3x)
class RampPlan:
    """The constraint at one step: NaN fields when the crossing is not inside the horizon."""

    active: bool                 # the crossing is inside the horizon and the constraint was posed
    crossing_time: float         # s from this step
    demanded: float              # m, clearance asked: c_min + k sigma
    predicted_clearance: float   # m, hook above the forecast ramp at the crossing, in the plan flown
    slack: float                 # m, how far the plan falls short of the demand (0: met)
    sink_rate_planned: float = math.nan   # m/s, the plan's relative sink over its last interval (touchdown bound)
    sink_slack: float = math.nan          # m/s, by how much it exceeds the ship's limit (0: within it)


@dataclass(slots=True)
class RampRow:
    """The constraint's row a U + s >= lower, and what it was made from."""

    row: np.ndarray
    lower: float
    offset: float                # hook above the ramp = row @ U + offset
    crossing_time: float
    demanded: float


def ramp_row(qp: LandingQp, x: MpcInput, ramp: DeckForecast | RampSource,
             config: RampConstraintConfig) -> RampRow | None:
    """The constraint's row for this step's QP, or None when the ramp crossing is not inside the horizon (or no
    forecast is given; `ramp` may be a source, asked only once the crossing is known to be inside)."""
    hold = np.tile(x.last_command, len(qp.lower) // 2)
    d = config.ramp_distance
    # The range only closes over the horizon: still beyond the ramp at the last node, it crosses nowhere inside
    # (one row of the product below instead of every node's, on most steps of a landing).
    if qp.range_altitude[-1, 0] + qp.kinematics[0] @ (qp.forced_integral[-1] @ hold) > d:
        return None
    integral = qp.forced_integral @ hold                     # (M+1, 4)
    r = qp.range_altitude[:, 0] + integral @ qp.kinematics[0]
    beyond = np.flatnonzero((r[:-1] > d) & (r[1:] <= d))
    if beyond.size == 0:
        return None
    forecast = ramp() if callable(ramp) else ramp
    if forecast is None:
        return None
    j = int(beyond[0])
    f = (r[j] - d) / (r[j] - r[j + 1])
    t_c = float(qp.node_times[j] + f * (qp.node_times[j + 1] - qp.node_times[j]))
    # altitude at node i = range_altitude[i, 1] + K[1] @ forced_integral[i] @ U
    row = ((1.0 - f) * qp.kinematics[1] @ qp.forced_integral[j] + f * qp.kinematics[1] @ qp.forced_integral[j + 1])
    z_ramp = float(forecast.height_at(x.time + t_c))
    demanded = config.clearance_min + config.k_sigma * float(forecast.std_at(x.time + t_c))
    offset = float((1.0 - f) * qp.range_altitude[j, 1] + f * qp.range_altitude[j + 1, 1]) - config.hook_offset - z_ramp
    return RampRow(row, demanded - offset, offset, t_c, demanded)


@dataclass(slots=True)
class SinkRow:
    """The touchdown bound's row a U + s >= lower: the plan's relative sink over its last interval of tau,
    (dz - dh_free - row @ U) / tau, at most the limit."""

    row: np.ndarray
    lower: float
    offset: float                # dz - dh_free: the sink over the interval is (offset - row @ U) / tau
    tau: float

    def sink_rate(self, U: np.ndarray) -> float:
        return (self.offset - float(self.row @ U)) / self.tau


def sink_row(qp: LandingQp, limit: float) -> SinkRow | None:
    """The touchdown bound's row once the horizon ends at the predicted touchdown, else None."""
    if not qp.touchdown_in_horizon or not math.isfinite(limit):
        return None
    tau = float(qp.node_times[-1] - qp.node_times[-2])
    row = qp.kinematics[1] @ (qp.forced_integral[-1] - qp.forced_integral[-2])
    offset = float(qp.deck_height[-1] - qp.deck_height[-2] - (qp.range_altitude[-1, 1] - qp.range_altitude[-2, 1]))
    return SinkRow(row, offset - limit * tau, offset, tau)


class RampGuardedMpc(MpcController):
    """The landing MPC with the ramp constraint; `solve` takes the ramp's forecast beside the input."""

    def __init__(self, model, heave, config: MpcConfig, ramp: RampConstraintConfig):
        super().__init__(model, heave, config)
        self.ramp = ramp
        nu = 2 * self.predictor.M
        self._nu = nu
        upper = sparse.triu(np.ones((nu, nu)), format="csc")
        P0 = sparse.block_diag([upper, sparse.csc_matrix([[1.0]])], format="csc")
        # rows: the input box, the slack's sign, the ramp (dense over U, then the slack)
        A0 = sparse.vstack([sparse.hstack([sparse.identity(nu), sparse.csc_matrix((nu, 1))]),
                            sparse.csc_matrix(([1.0], ([0], [nu])), shape=(1, nu + 1)),
                            sparse.csc_matrix(np.ones((1, nu + 1)))], format="csc")
        self._A_pattern = A0
        self._lower = np.concatenate([self.predictor.lower, [0.0, -np.inf]])
        self._upper = np.concatenate([self.predictor.upper, [np.inf, np.inf]])
        self._guarded = osqp.OSQP()
        self._guarded.setup(P0, np.zeros(nu + 1), A0, self._lower, self._upper, eps_abs=config.eps_abs,
                            eps_rel=config.eps_rel, max_iter=config.max_iter, polishing=config.polishing,
                            scaling=config.scaling_iterations, warm_starting=True, verbose=False)
        # CSC values of A: per column the box (1), then the slack sign row for the last column, then the ramp row
        self._A_values = A0.data.copy()
        self._ramp_entries = np.array([A0.indptr[col + 1] - 1 for col in range(nu + 1)])
        # the touchdown's sink bound, set up the first time a plan would land harder than the ship allows
        self._bounded: osqp.OSQP | None = None

    def solve_with_ramp(self, x: MpcInput, ramp: DeckForecast | RampSource | None,
                        diagnostics: bool = True) -> tuple[MpcResult, RampPlan]:
        """One step's plan with the ramp kept below the hook; without a forecast, or with the crossing outside
        the horizon, the plain MPC's (`diagnostics` as `MpcController.solve`'s; the result's `ramp` is the plan)."""
        start = time.perf_counter()
        qp = self.predictor.build(x)
        constraint = None if ramp is None else ramp_row(qp, x, ramp, self.ramp)
        sink = sink_row(qp, self.ramp.sink_rate_limit)
        if constraint is None and sink is None:
            result = self.solve_built(qp, start, diagnostics)
            plan = RampPlan(False, math.nan, math.nan, math.nan, math.nan)
            result.ramp = plan
            return result, plan
        built = time.perf_counter()
        # The plain optimum, when it already passes the ramp as high as asked (and touches down within the sink
        # limit), is the guarded problem's optimum too (the slacks 0): the guarded QP, whose dense row costs OSQP
        # about 7x the iterations, is solved only for a plan that would pass low (or land hard).
        plain = self._qp.solve(qp.P, qp.q)
        if plain.x is not None:
            clearance = math.nan if constraint is None else float(constraint.row @ plain.x + constraint.offset)
            ramp_met = constraint is None or clearance >= constraint.demanded
            if sink is None or sink.sink_rate(plain.x) <= self.ramp.sink_rate_limit:
                if ramp_met:
                    result = self.result_of(qp, plain, start, built, diagnostics)
                    plan = (RampPlan(False, math.nan, math.nan, math.nan, math.nan) if constraint is None else
                            RampPlan(True, constraint.crossing_time, constraint.demanded, clearance, 0.0))
                    if sink is not None:
                        plan.sink_rate_planned, plan.sink_slack = sink.sink_rate(plain.x), 0.0
                    result.ramp = plan
                    return result, plan
            elif ramp_met:          # only the touchdown would be too hard: straight to the QP with both rows
                return self._bounded_solve(qp, constraint, sink, start, built, diagnostics)
        if constraint is None:
            assert sink is not None, "only the sink bound is left to be met"
            return self._bounded_solve(qp, None, sink, start, built, diagnostics)
        nu = self._nu
        values = self._A_values
        values[self._ramp_entries[:nu]] = constraint.row
        lower = self._lower.copy()
        lower[-1] = constraint.lower
        # P's CSC values: the inputs' upper triangle column by column (as the plain MPC's), then the slack's
        P_x = np.append(self._qp.upper_values(qp.P), 2.0 * self.ramp.slack_weight)
        # the public update and solve (one solve a step only while the ramp is in the horizon: their copies
        # cost little here, and qp_solver stays the one user of OSQP's private solver)
        self._guarded.update(q=np.append(qp.q, self.ramp.penalty), l=lower, Px=P_x, Ax=values)
        answer = self._guarded.solve()
        solved = answer.info.status_val == OSQP_SOLVED
        U = answer.x[:nu] if solved else None
        if sink is not None and (U is None or sink.sink_rate(U) > self.ramp.sink_rate_limit):
            return self._bounded_solve(qp, constraint, sink, start, built, diagnostics)
        return self._soft_result(qp, answer, constraint, sink, start, built, diagnostics)

    def _soft_result(self, qp: LandingQp, answer, constraint: RampRow | None, sink: SinkRow | None, start: float,
                     built: float, diagnostics: bool) -> tuple[MpcResult, RampPlan]:
        """The step's result and plan from a guarded or bounded QP's answer."""
        nu = self._nu
        step_time = time.perf_counter() - start
        info = answer.info
        solved = info.status_val == OSQP_SOLVED
        U = answer.x[:nu] if solved else None
        command = None if U is None else np.minimum(np.maximum(U[:2], self._command_lower), self._command_upper)
        if constraint is None:
            plan = RampPlan(False, math.nan, math.nan, math.nan, math.nan)
        else:
            clearance = math.nan if U is None else float(constraint.row @ U + constraint.offset)
            slack = max(0.0, constraint.demanded - clearance) if solved else math.nan
            plan = RampPlan(True, constraint.crossing_time, constraint.demanded, clearance, slack)
        if sink is not None and U is not None:
            plan.sink_rate_planned = sink.sink_rate(U)
            plan.sink_slack = max(0.0, plan.sink_rate_planned - self.ramp.sink_rate_limit)
        result = MpcResult(command=command, status=int(info.status_val), status_text=str(info.status),
                           iterations=int(info.iter), solve_time=float(info.solve_time), step_time=step_time,
                           build_time=built - start, cost=math.nan if U is None or not diagnostics else qp.cost(U),
                           horizon=float(qp.node_times[-1]), touchdown_in_horizon=qp.touchdown_in_horizon,
                           prediction=None if U is None or not diagnostics else self.predictor.prediction(qp, U),
                           ramp=plan)
        return result, plan

    def _bounded_solve(self, qp: LandingQp, constraint: RampRow | None, sink: SinkRow, start: float, built: float,
                       diagnostics: bool) -> tuple[MpcResult, RampPlan]:
        """The QP with the touchdown's sink bound (and the ramp's row, when posed) as soft rows of their own."""
        nu = self._nu
        if self._bounded is None:
            # variables [U, s_ramp, s_sink]; rows: the box, the slacks' signs, the ramp, the sink (dense over U)
            P0 = sparse.block_diag([sparse.triu(np.ones((nu, nu))), sparse.identity(2)], format="csc")
            A0 = sparse.vstack([sparse.hstack([sparse.identity(nu), sparse.csc_matrix((nu, 2))]),
                                sparse.hstack([sparse.csc_matrix((2, nu)), sparse.identity(2)]),
                                sparse.hstack([sparse.csc_matrix(np.ones((2, nu))), sparse.identity(2)])],
                               format="csc")
            self._bounded = osqp.OSQP()
            c = self.config
            self._bounded.setup(P0, np.zeros(nu + 2), A0, np.concatenate([self.predictor.lower, np.zeros(4)]),
                                np.concatenate([self.predictor.upper, np.full(4, np.inf)]), eps_abs=c.eps_abs,
                                eps_rel=c.eps_rel, max_iter=c.max_iter, polishing=c.polishing,
                                scaling=c.scaling_iterations, warm_starting=True, verbose=False)
            # per input column the box, then the ramp's and the sink's entries
            self._bounded_A = A0.data.copy()
            self._bounded_rows = A0.indptr[:nu] + 1
        values = self._bounded_A
        values[self._bounded_rows] = 0.0 if constraint is None else constraint.row
        values[self._bounded_rows + 1] = sink.row
        lower = np.concatenate([self.predictor.lower, [0.0, 0.0, -np.inf if constraint is None else constraint.lower,
                                                       sink.lower]])
        w = 2.0 * self.ramp.slack_weight
        self._bounded.update(q=np.concatenate([qp.q, [self.ramp.penalty, self.ramp.penalty]]), l=lower,
                             Px=np.concatenate([self._qp.upper_values(qp.P), [w, w]]), Ax=values)
        return self._soft_result(qp, self._bounded.solve(), constraint, sink, start, built, diagnostics)
