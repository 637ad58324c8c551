"""Model predictive landing controller: predict the UAV and the heaving deck, meet the deck (paper eqs. 27-31).

Prediction state xi = [V_e, alpha, theta, q, r, h, z_C, w] (UAV perturbation,
horizontal range to the touchdown point, UAV altitude, deck heave state) with
absolute inputs u = [throttle, elevator]. The UAV and heave models are linear;
the point-mass kinematics are linearised about the current flight condition,
so over one step of length tau the prediction is the exact (matrix-exponential,
zero-order-hold) discretisation of the affine system

    d xi/dt = A_c xi + B_c u + c.

With the input held over each of the M = N - 1 prediction intervals, every
output at the nodes is its free response plus a lower block-Toeplitz map of
the stacked inputs U (condensed form). The
glide-slope deviation is linear in xi:

    d = R sin(gamma_R - gamma) = sin(gamma_R) r - cos(gamma_R) (h - z_C).

The paper's cost J = p_d d_N + sum d_s + sum(delta_t_s + delta_e_s) is read
as the well-posed quadratic

    J = p_d e_N^2 + sum_{j<N} q_d d_j^2 + sum_j du_j' R_du du_j,

with e_N the deviation at the end of the horizon, or, once the predicted
touchdown lies inside the horizon and the horizon shrinks to end there, the
vertical error h - z_C at the touchdown instant; du_j are the input increments
(the first from the command applied last step). Input limits are box
constraints on U. OSQP is set up once; each step updates only P's values and q.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import osqp
from scipy import sparse
from scipy.linalg import expm

from acls_sim.deck import HeaveModel
from acls_sim.uav import UavModel

OSQP_SOLVED = 1


@dataclass(frozen=True)
class MpcConfig:
    """MPC options (Table 1 of the paper where it gives them); SI units, radians."""

    horizon: float = 2.0                 # s, Te
    prediction_step: float = 0.2         # s, Ts_p; N = Te / Ts_p + 1 nodes
    terminal_weight: float = 10.0        # p_d on the terminal error (m^-2)
    deviation_weight: float = 1.0        # q_d on the stage glide-slope deviations (m^-2)
    throttle_increment_weight: float = 1.0    # per (fraction)^2
    elevator_increment_weight: float = 10.0   # per rad^2
    throttle_min: float = 0.7            # throttle floor of the final phase (bolter margin)
    shrinking_horizon: bool = True       # end the horizon at the predicted touchdown once it is inside Te
    glide_slope: float = math.radians(3.0)
    eps_abs: float = 1e-6
    eps_rel: float = 1e-6
    max_iter: int = 4000
    polishing: bool = False

    @property
    def intervals(self) -> int:
        return int(round(self.horizon / self.prediction_step))


@dataclass(frozen=True)
class MpcInput:
    """What the MPC sees of the world at one step (all from the UAV and deck states)."""

    perturbation: np.ndarray   # UAV x_U
    uav_x: float               # m
    altitude: float            # m
    deck_x: float              # m
    heave_state: np.ndarray    # deck [z_C, w]
    ship_speed: float          # m/s toward -x
    heave_input: float         # u_s
    last_command: np.ndarray   # absolute [throttle, elevator] applied over the previous step


@dataclass(frozen=True)
class Prediction:
    """Predicted trajectory at the prediction nodes; index 0 is the current state."""

    time: np.ndarray
    altitude: np.ndarray
    horizontal_range: np.ndarray
    deck_heave: np.ndarray
    deviation: np.ndarray
    throttle: np.ndarray       # input held from node j to j+1 (length M)
    elevator: np.ndarray


@dataclass(frozen=True)
class MpcResult:
    """One solve. `command` is None unless the solver status is solved: an unsolved plan is never flown."""

    command: np.ndarray | None
    status: int
    status_text: str
    iterations: int
    solve_time: float          # s, as reported by the solver
    step_time: float           # s, prediction build + solve
    cost: float
    horizon: float             # s
    touchdown_in_horizon: bool
    prediction: Prediction | None


@dataclass(frozen=True)
class LandingQp:
    """The condensed QP of one step: minimise 0.5 U'PU + q'U + constant, lower <= U <= upper.

    Also in least-squares form, J = |M U - b|^2, for solvers that take that.
    """

    P: np.ndarray
    q: np.ndarray
    constant: float
    lower: np.ndarray
    upper: np.ndarray
    lsq_matrix: np.ndarray
    lsq_vector: np.ndarray
    free: np.ndarray           # (M+1, 8) free response at the nodes
    Phi: np.ndarray            # one prediction interval: xi+ = Phi xi + Gamma u + offset
    Gamma: np.ndarray
    offset: np.ndarray
    node_times: np.ndarray
    touchdown_in_horizon: bool

    def cost(self, U: np.ndarray) -> float:
        residual = self.lsq_matrix @ U - self.lsq_vector
        return float(residual @ residual)


class LandingPredictor:
    """Builds the condensed landing QP from the current state (the 'prediction build' of a step)."""

    def __init__(self, model: UavModel, heave: HeaveModel, config: MpcConfig):
        self.model = model
        self.heave = heave
        self.config = config
        self.M = config.intervals
        n, m = 8, 2
        A_c = np.zeros((n, n))
        A_c[:4, :4] = model.A
        A_c[6:8, 6:8] = heave.A
        B_c = np.zeros((n, m))
        B_c[:4, :] = model.B
        # [[A_c, B_c, c], [0, 0, 0]]: the kinematic rows and c change each step, the rest is fixed.
        self._augmented = np.zeros((n + m + 1, n + m + 1))
        self._augmented[:n, :n] = A_c
        self._augmented[:n, n:n + m] = B_c
        self._augmented[:4, n + m] = -model.B @ model.trim.inputs
        self._trim_inputs = model.trim.inputs
        self._gamma_trim = model.trim.flight_path_angle
        M = self.M
        index = np.arange(M)[:, None] - np.arange(M)[None, :]     # j-1-i for output j = 1..M, input i
        self._toeplitz = np.where(index >= 0, index, M)            # row M of the Markov arrays is zero
        weights = np.full(M, config.deviation_weight)
        weights[-1] = config.terminal_weight
        self._output_sqrt_weights = np.sqrt(weights)
        self._last = np.zeros(2 * M)
        gr = config.glide_slope
        self._deviation_row = np.array([0, 0, 0, 0, math.sin(gr), -math.cos(gr), math.cos(gr), 0.0])
        self._vertical_row = np.array([0, 0, 0, 0, 0, 1.0, -1.0, 0.0])
        # [stage; terminal] output rows: far from touchdown both are the deviation, once the touchdown is
        # inside the horizon the terminal one is the vertical error.
        self._output_rows = (np.vstack([self._deviation_row, self._deviation_row]),
                             np.vstack([self._deviation_row, self._vertical_row]))
        lower = np.array([config.throttle_min, model.limits.elevator_min])
        upper = model.limits.upper
        self.lower = np.tile(lower, self.M)
        self.upper = np.tile(upper, self.M)
        # Increment operator: du_0 = u_0 - u_last, du_j = u_j - u_{j-1}.
        D = np.eye(2 * self.M) - np.eye(2 * self.M, k=-2)
        w = np.sqrt(np.tile([config.throttle_increment_weight, config.elevator_increment_weight], self.M))
        self._increment_matrix = w[:, None] * D
        self._increment_weights = w

    def touchdown_time(self, x: MpcInput) -> float:
        """Predicted time until the range closes, from range, closing rate and its rate (second order)."""
        p = x.perturbation
        speed = self.model.trim.speed + p[0]
        gamma = self._gamma_trim + p[2] - p[1]
        r = x.uav_x - x.deck_x
        closing = speed * math.cos(gamma) - x.ship_speed
        if closing <= 0.0:
            return math.inf
        # Airspeed rate under the last command: the first row of the linear model.
        accel = (self.model.A[0] @ p + self.model.B[0] @ (x.last_command - self._trim_inputs)) * math.cos(gamma)
        disc = closing * closing + 2.0 * accel * r
        if disc <= 0.0 or abs(accel) < 1e-9:
            return r / closing
        return 2.0 * r / (closing + math.sqrt(disc))

    def build(self, x: MpcInput) -> LandingQp:
        config, M, n = self.config, self.M, 8
        t_td = self.touchdown_time(x)
        touchdown_in_horizon = config.shrinking_horizon and t_td <= config.horizon
        tau = max(t_td, 1e-6) / M if touchdown_in_horizon else config.prediction_step

        # Linearise the kinematics about the current speed and path angle.
        p = x.perturbation
        speed = self.model.trim.speed + p[0]
        gamma = self._gamma_trim + p[2] - p[1]
        cg, sg = math.cos(gamma), math.sin(gamma)
        aug = self._augmented
        aug[4, 0], aug[4, 1], aug[4, 2] = -cg, -speed * sg, speed * sg      # r' = -V cos(gamma) + V_s
        aug[5, 0], aug[5, 1], aug[5, 2] = sg, -speed * cg, speed * cg       # h' = V sin(gamma)
        aug[4, n + 2] = -speed * cg + x.ship_speed - (aug[4, :3] @ p[:3])
        aug[5, n + 2] = speed * sg - (aug[5, :3] @ p[:3])
        aug[6:8, n + 2] = self.heave.B * x.heave_input
        E = expm(aug * tau)
        Phi, Gamma, offset = E[:n, :n], E[:n, n:n + 2], E[:n, n + 2]

        xi0 = np.concatenate([p, [x.uav_x - x.deck_x, x.altitude], x.heave_state])
        free = np.empty((M + 1, n))
        free[0] = xi0
        # Markov parameters of the stage and terminal outputs (rows of `outputs`): row Phi^m Gamma.
        markov = np.zeros((2, M + 1, 2))
        outputs = self._output_rows[1] if touchdown_in_horizon else self._output_rows[0]
        for j in range(1, M + 1):
            free[j] = Phi @ free[j - 1] + offset
            markov[:, j - 1] = outputs @ Gamma
            outputs = outputs @ Phi
        stage_markov, terminal_markov = markov[0], markov[1]
        # Output j (j = 1..M) responds to input i < j through Markov parameter j-1-i (lower block Toeplitz).
        rows = stage_markov[self._toeplitz].reshape(M, 2 * M)
        rows[-1] = terminal_markov[self._toeplitz[-1]].reshape(2 * M)
        vec = -(free[1:] @ self._deviation_row)
        vec[-1] = -(free[M] @ (self._vertical_row if touchdown_in_horizon else self._deviation_row))
        self._last[:2] = x.last_command
        lsq_matrix = np.vstack([self._output_sqrt_weights[:, None] * rows, self._increment_matrix])
        lsq_vector = np.concatenate([self._output_sqrt_weights * vec, self._increment_weights * self._last])
        P = 2.0 * lsq_matrix.T @ lsq_matrix
        q = -2.0 * lsq_matrix.T @ lsq_vector
        return LandingQp(
            P=P, q=q, constant=float(lsq_vector @ lsq_vector), lower=self.lower, upper=self.upper,
            lsq_matrix=lsq_matrix, lsq_vector=lsq_vector, free=free, Phi=Phi, Gamma=Gamma, offset=offset,
            node_times=tau * np.arange(M + 1), touchdown_in_horizon=touchdown_in_horizon,
        )

    def prediction(self, qp: LandingQp, U: np.ndarray) -> Prediction:
        states = np.empty_like(qp.free)
        states[0] = qp.free[0]
        for j in range(self.M):
            states[j + 1] = qp.Phi @ states[j] + qp.Gamma @ U[2 * j:2 * j + 2] + qp.offset
        return Prediction(
            time=qp.node_times,
            altitude=states[:, 5],
            horizontal_range=states[:, 4],
            deck_heave=states[:, 6],
            deviation=states @ self._deviation_row,
            throttle=U[0::2].copy(),
            elevator=U[1::2].copy(),
        )


class MpcController:
    """The landing MPC: OSQP set up once on the QP's sparsity, then only updated and solved each step."""

    def __init__(self, model: UavModel, heave: HeaveModel, config: MpcConfig = MpcConfig()):
        self.config = config
        self.predictor = LandingPredictor(model, heave, config)
        nu = 2 * self.predictor.M
        self._triu = np.triu_indices(nu)
        # CSC order of a dense upper triangle: column by column, rows 0..j.
        order = np.lexsort((self._triu[0], self._triu[1]))
        self._rows, self._cols = self._triu[0][order], self._triu[1][order]
        indptr = np.concatenate([[0], np.cumsum(np.arange(1, nu + 1))])
        P0 = sparse.csc_matrix((np.ones(len(self._rows)), self._rows, indptr), shape=(nu, nu))
        self._solver = osqp.OSQP()
        self._solver.setup(
            P0, np.zeros(nu), sparse.identity(nu, format="csc"), self.predictor.lower, self.predictor.upper,
            eps_abs=config.eps_abs, eps_rel=config.eps_rel, max_iter=config.max_iter,
            polishing=config.polishing, warm_starting=True, verbose=False,
        )

    def solve(self, x: MpcInput) -> MpcResult:
        start = time.perf_counter()
        qp = self.predictor.build(x)
        self._solver.update(Px=qp.P[self._rows, self._cols], q=qp.q)
        result = self._solver.solve(raise_error=False)
        step_time = time.perf_counter() - start
        info = result.info
        solved = info.status_val == OSQP_SOLVED
        U = result.x if solved else None
        # OSQP meets the box only to its tolerance; the flown command is held exactly inside it.
        command = np.clip(U[:2], self.predictor.lower[:2], self.predictor.upper[:2]) if solved else None
        return MpcResult(
            command=command,
            status=int(info.status_val),
            status_text=str(info.status),
            iterations=int(info.iter),
            solve_time=float(info.solve_time),
            step_time=step_time,
            cost=qp.cost(U) if solved else math.nan,
            horizon=float(qp.node_times[-1]),
            touchdown_in_horizon=qp.touchdown_in_horizon,
            prediction=self.predictor.prediction(qp, U) if solved else None,
        )


def mpc_input(uav, deck, carrier, last_command: np.ndarray) -> MpcInput:
    """What the MPC sees from the plant's UAV and deck states (acls_sim UavState, DeckState, Carrier)."""
    return MpcInput(
        perturbation=uav.perturbation, uav_x=uav.x, altitude=uav.altitude, deck_x=deck.x,
        heave_state=deck.heave_state, ship_speed=carrier.ship_speed, heave_input=carrier.heave_input,
        last_command=last_command,
    )
