"""Model predictive landing controller: predict the UAV and the deck, meet the deck (paper eqs. 27-31).

The UAV perturbation x_U = [V_e, alpha, theta, q] follows its linear model
under absolute inputs u = [throttle, elevator] held over each of the
M = N - 1 prediction intervals of length tau. The range r to the touchdown
point and the altitude h follow the point-mass kinematics linearised about the
current flight condition, [r', h'] = K x_U + c, so they are linear in the
integral y of x_U. The prediction state s = [x_U, y, z_C, w] (with the deck's
heave state) is then the linear system

    s' = A s + B u + E [u_s, 1],

whose exact (matrix-exponential, zero-order-hold) response at the nodes (`prediction_grid`)
depends on tau alone: it is computed once for the fixed grid and once per step
only while the horizon shrinks to the predicted touchdown. A step itself
applies K and c to the stacked responses (condensed form: every output at
the nodes is its free response plus a lower block-Toeplitz map of the
stacked inputs U).

With `burble` known (the steady burble feed-forward), the plant's gust input
B_g [u_g, alpha_g] of the burble along the free response's range is added to
the prediction (it does not depend on U, so the QP stays the same size).

The deck height z_deck at the node times comes from the heave model (the
paper's assumption, the "oracle" mode) unless the input carries a
`DeckForecast`, which is then read at the nodes' sim times, down to the
predicted touchdown instant when the horizon ends there. The glide-slope
deviation is linear in r, h and z_deck:

    d = R sin(gamma_R - gamma) = sin(gamma_R) r - cos(gamma_R) (h - z_deck).

The paper's cost J = p_d d_N + sum d_s + sum(delta_t_s + delta_e_s) is read
as the well-posed quadratic

    J = p_d e_N^2 + sum_{j<N} q_d d_j^2 + sum_j du_j' R_du du_j,

with e_N the deviation at the end of the horizon, or, once the predicted
touchdown lies inside the horizon and the horizon shrinks to end there, the
vertical error h - z_deck at the touchdown instant; du_j are the input
increments (the first from the command applied last step). Input limits are
box constraints on U. OSQP is set up once; each step updates only P's values
and q.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from acls_graph.record import record
from acls_sim.deck import Carrier, DeckState, HeaveModel
from acls_sim.uav import UavModel, UavState, absolute_speed, flight_path_angle

from .burble_knowledge import BurbleKnowledge
from .deck_forecast import DeckForecast
from .prediction_grid import DECK, INTEGRAL, node_grids
from .qp_solver import BoxQp, QpAnswer

if TYPE_CHECKING:
    from .ramp_constraint import RampPlan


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
    mean_wind: float = 0.0               # m/s along +x, the measured mean wind (a headwind closes the range slower)
    burble: BurbleKnowledge | None = None     # the steady burble fed forward along the plan; None: not known
    eps_abs: float = 1e-6
    eps_rel: float = 1e-6
    max_iter: int = 4000
    polishing: bool = False
    # OSQP's Ruiz equilibration passes, which it runs again on every update of P (each step): 2, not its
    # default 10, also takes fewer iterations (the shipped campaign's touchdowns: within 0.010 mm).
    scaling_iterations: int = 2

    @property
    def intervals(self) -> int:
        return int(round(self.horizon / self.prediction_step))


@record
class MpcInput:
    """What the MPC sees of the world at one step (all from the UAV and deck states).

    With `deck_forecast` the deck in the prediction is the forecast read at the
    nodes' sim times `time + t_j`; without it, the heave model propagates
    `heave_state`. Which forecast to trust (converged or not) is the caller's choice.
    """

    perturbation: np.ndarray   # UAV x_U
    uav_x: float               # m
    altitude: float            # m
    deck_x: float              # m
    heave_state: np.ndarray    # deck [z_C, w]
    ship_speed: float          # m/s toward -x
    heave_input: float         # u_s
    last_command: np.ndarray   # absolute [throttle, elevator] applied over the previous step
    time: float = 0.0          # s, sim time of this step (where the forecast is read from)
    deck_forecast: DeckForecast | None = None


@dataclass(frozen=True)
class Prediction:
    """Predicted trajectory at the prediction nodes; index 0 is the current state."""

    time: np.ndarray           # s from this step
    altitude: np.ndarray
    horizontal_range: np.ndarray
    deck_heave: np.ndarray     # deck height the plan aims at (heave model or forecast)
    deviation: np.ndarray
    throttle: np.ndarray       # input held from node j to j+1 (length M)
    elevator: np.ndarray


@record
class MpcResult:
    """One solve. `command` is None unless the solver status is solved: an unsolved plan is never flown."""

    command: np.ndarray | None
    status: int
    status_text: str
    iterations: int
    solve_time: float          # s, as reported by the solver
    step_time: float           # s, prediction build + solve
    build_time: float          # s, prediction build alone
    cost: float                # nan unsolved, or when the diagnostics were not asked for
    horizon: float             # s
    touchdown_in_horizon: bool
    prediction: Prediction | None
    ramp: RampPlan | None = None   # the ramp guard's step (acls_control.ramp_constraint); None: no guard flown


@record
class LandingQp:
    """The condensed QP of one step: minimise 0.5 U'PU + q'U + constant, lower <= U <= upper.

    Also in least-squares form, J = |M U - b|^2 with M = [output_matrix; increment_matrix] and
    b = [output_vector; increment_vector], for solvers that take that (`lsq_matrix`, `lsq_vector`); of the
    increments' target only the first input's, u_last weighted, is not zero (`increment_first`).
    Range and altitude at the nodes are range_altitude + kinematics @ (forced_integral @ U).
    """

    P: np.ndarray
    q: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    output_matrix: np.ndarray           # (M, 2M) weighted outputs at nodes 1..M
    output_vector: np.ndarray
    increment_matrix: np.ndarray        # (2M, 2M) weighted input increments (the same every step)
    increment_first: np.ndarray        # (2,)
    node_times: np.ndarray     # s from this step
    range_altitude: np.ndarray          # (M+1, 2) free response
    kinematics: np.ndarray              # (2, 4) K of [r', h'] = K x_U + c
    forced_integral: np.ndarray         # (M+1, 4, 2M) the grid's integral rows forced by U
    deck_height: np.ndarray             # (M+1,) heave model or forecast
    touchdown_in_horizon: bool

    @property
    def constant(self) -> float:
        return float(self.output_vector @ self.output_vector + self.increment_first @ self.increment_first)

    @property
    def increment_vector(self) -> np.ndarray:
        vector = np.zeros(len(self.increment_matrix))
        vector[:2] = self.increment_first
        return vector

    @property
    def lsq_matrix(self) -> np.ndarray:
        return np.vstack([self.output_matrix, self.increment_matrix])

    @property
    def lsq_vector(self) -> np.ndarray:
        return np.concatenate([self.output_vector, self.increment_vector])

    def cost(self, U: np.ndarray) -> float:
        outputs = self.output_matrix @ U - self.output_vector
        increments = self.increment_matrix @ U
        increments[:2] -= self.increment_first
        return float(outputs @ outputs + increments @ increments)


class LandingPredictor:
    """Builds the condensed landing QP from the current state (the 'prediction build' of a step)."""

    def __init__(self, model: UavModel, heave: HeaveModel, config: MpcConfig):
        self.model = model
        self.heave = heave
        self.config = config
        self.M = M = config.intervals
        self._trim_inputs = model.trim.inputs
        self._grid, self._fixed_grid = node_grids(model, heave, M, config.prediction_step,
                                                  gusts=config.burble is not None)
        weights = np.full(M, config.deviation_weight)
        weights[-1] = config.terminal_weight
        sqrt_weights = np.sqrt(weights)
        gr = config.glide_slope
        # d = sin(gR) r - cos(gR) h + cos(gR) z_deck: (coefficients on [r, h], coefficient on z_deck).
        self._deviation = (np.array([math.sin(gr), -math.cos(gr)]), math.cos(gr))
        # Outputs at nodes 1..M: the deviation, but at the last node, once the touchdown is inside the
        # horizon, the vertical error h - z_deck; each already times its weight's square root.
        on_range_altitude, on_deck = np.tile(self._deviation[0], (M, 1)), np.full(M, self._deviation[1])
        self._outputs = {
            in_horizon: (sqrt_weights[:, None] * on_range_altitude, sqrt_weights * on_deck)
            for in_horizon, (on_range_altitude, on_deck) in (
                (False, (on_range_altitude, on_deck)),
                (True, (np.vstack([on_range_altitude[:-1], [0.0, 1.0]]), np.append(on_deck[:-1], -1.0))))}
        lower = np.array([config.throttle_min, model.limits.elevator_min])
        upper = model.limits.upper
        self.lower = np.tile(lower, M)
        self.upper = np.tile(upper, M)
        # Increment operator: du_0 = u_0 - u_last, du_j = u_j - u_{j-1}.
        D = np.eye(2 * M) - np.eye(2 * M, k=-2)
        w = np.sqrt(np.tile([config.throttle_increment_weight, config.elevator_increment_weight], M))
        self._increment_matrix = w[:, None] * D
        self._increment_matrix.setflags(write=False)
        self._increment_weights = w
        # Only du_0 depends on the step (through u_last): the increments' part of P is the same every step.
        self._increment_P = 2.0 * self._increment_matrix.T @ self._increment_matrix
        self._increment_rows_first = self._increment_matrix[:2].T      # (2M, 2): where u_last enters q
        self._zeros = np.zeros(4)
        self._speed_row_state, self._speed_row_input = model.A[0], model.B[0]

    def touchdown_time(self, x: MpcInput) -> float:
        """Predicted time until the range closes, from range, closing rate and its rate (second order)."""
        speed, gamma = absolute_speed(self.model, x.perturbation), flight_path_angle(self.model, x.perturbation)
        r = x.uav_x - x.deck_x
        closing = speed * math.cos(gamma) - x.ship_speed - self.config.mean_wind
        if closing <= 0.0:
            return math.inf
        # Airspeed rate under the last command: the first row of the linear model.
        accel = float(self._speed_row_state @ x.perturbation
                      + self._speed_row_input @ (x.last_command - self._trim_inputs)) * math.cos(gamma)
        disc = closing * closing + 2.0 * accel * r
        if disc <= 0.0 or abs(accel) < 1e-9:
            return r / closing
        return 2.0 * r / (closing + math.sqrt(disc))

    def kinematics(self, x: MpcInput) -> tuple[np.ndarray, np.ndarray]:
        """[r', h'] = K x_U + c: r' = -V cos(gamma) + V_ship + W, h' = V sin(gamma), linearised about x_U now
        (W the measured mean wind: the UAV moves with the air it flies through)."""
        speed, gamma = absolute_speed(self.model, x.perturbation), flight_path_angle(self.model, x.perturbation)
        cg, sg = math.cos(gamma), math.sin(gamma)
        K = np.array([[-cg, -speed * sg, speed * sg, 0.0],
                      [sg, -speed * cg, speed * cg, 0.0]])
        c = np.array([-speed * cg + x.ship_speed + self.config.mean_wind, speed * sg]) - K @ x.perturbation
        return K, c

    def build(self, x: MpcInput) -> LandingQp:
        """The QP of this step, on the fixed grid or, once the touchdown is inside the horizon, on M equal
        intervals ending at it; the deck from the input's forecast if it has one, else from the heave model."""
        config, M = self.config, self.M
        t_td = self.touchdown_time(x)
        touchdown_in_horizon = config.shrinking_horizon and t_td <= config.horizon
        nodes = self._grid.response(max(t_td, 1e-6) / M) if touchdown_in_horizon else self._fixed_grid

        s0 = np.concatenate((x.perturbation, self._zeros, x.heave_state))
        free = nodes.free @ s0 + nodes.exogenous @ (x.heave_input, 1.0)
        K, c = self.kinematics(x)
        range_altitude = ((x.uav_x - x.deck_x, x.altitude) + free[:, INTEGRAL] @ K.T + nodes.times[:, None] * c)
        if config.burble is not None:
            # The burble met over each interval, read at its midpoint on the free response's range (so the QP
            # stays linear in U), held over the interval as the plant would feel it.
            r = range_altitude[:, 0]
            gust = config.burble.gust(0.5 * (r[:-1] + r[1:]), self.model.trim.speed)
            assert nodes.gust_integral is not None, "a burble-knowing predictor's grid has the gust columns"
            range_altitude = range_altitude + (nodes.gust_integral @ gust.ravel()) @ K.T
        if x.deck_forecast is None:
            deck = free[:, DECK]
        else:
            deck = x.deck_forecast.height_at(x.time + nodes.times)

        on_range_altitude, on_deck = self._outputs[touchdown_in_horizon]      # weighted
        # Output j on the integral rows (on_range_altitude K), then on the stacked inputs through the grid.
        output_matrix = np.matmul((on_range_altitude @ K)[:, None, :], nodes.forced_integral[1:])[:, 0, :]
        output_vector = -((on_range_altitude * range_altitude[1:]).sum(axis=1) + on_deck * deck[1:])
        # The increments' target is zero except for du_0's, u_last.
        increment_first = self._increment_weights[:2] * x.last_command
        P = 2.0 * output_matrix.T @ output_matrix + self._increment_P
        q = -2.0 * (output_matrix.T @ output_vector + self._increment_rows_first @ increment_first)
        return LandingQp(
            P=P, q=q,
            lower=self.lower, upper=self.upper, output_matrix=output_matrix, output_vector=output_vector,
            increment_matrix=self._increment_matrix, increment_first=increment_first, node_times=nodes.times,
            range_altitude=range_altitude, kinematics=K, forced_integral=nodes.forced_integral, deck_height=deck,
            touchdown_in_horizon=touchdown_in_horizon,
        )

    def prediction(self, qp: LandingQp, U: np.ndarray) -> Prediction:
        range_altitude = qp.range_altitude + (qp.forced_integral @ U) @ qp.kinematics.T
        on_range_altitude, on_deck = self._deviation
        return Prediction(
            time=qp.node_times,
            altitude=range_altitude[:, 1],
            horizontal_range=range_altitude[:, 0],
            deck_heave=qp.deck_height,
            deviation=range_altitude @ on_range_altitude + on_deck * qp.deck_height,
            throttle=U[0::2].copy(),
            elevator=U[1::2].copy(),
        )


class MpcController:
    """The landing MPC: OSQP set up once on the QP's sparsity, then only updated and solved each step."""

    def __init__(self, model: UavModel, heave: HeaveModel, config: MpcConfig = MpcConfig()):
        self.config = config
        self.predictor = LandingPredictor(model, heave, config)
        self._command_lower, self._command_upper = self.predictor.lower[:2], self.predictor.upper[:2]
        self.qp_settings = dict(eps_abs=config.eps_abs, eps_rel=config.eps_rel, max_iter=config.max_iter,
                                polishing=config.polishing, scaling=config.scaling_iterations, warm_starting=True,
                                verbose=False)
        self._qp = BoxQp(self.predictor.lower, self.predictor.upper, **self.qp_settings)

    def solve(self, x: MpcInput, diagnostics: bool = True) -> MpcResult:
        """One step's plan; `diagnostics=False` leaves out what only the diagnostics read, the plan's cost
        (nan) and predicted trajectory (None), for a caller that only flies the command."""
        start = time.perf_counter()
        return self.solve_built(self.predictor.build(x), start, diagnostics)

    def solve_built(self, qp: LandingQp, start: float, diagnostics: bool = True) -> MpcResult:
        """`solve` on a QP already built from the step's input (`start`: when the step began, perf_counter)."""
        built = time.perf_counter()
        return self.result_of(qp, self._qp.solve(qp.P, qp.q), start, built, diagnostics)

    def result_of(self, qp: LandingQp, answer: QpAnswer, start: float, built: float, diagnostics: bool) -> MpcResult:
        """The step's result from the plain QP's answer (`start`, `built`: perf_counter at the step's start and
        once the QP was built)."""
        step_time = time.perf_counter() - start
        U = answer.x
        if U is None:                   # unsolved: the plan is never flown
            command, cost, prediction = None, math.nan, None
        else:
            # OSQP meets the box only to its tolerance; the flown command is held exactly inside it.
            command = np.minimum(np.maximum(U[:2], self._command_lower), self._command_upper)
            cost = qp.cost(U) if diagnostics else math.nan
            prediction = self.predictor.prediction(qp, U) if diagnostics else None
        return MpcResult(
            command=command,
            status=answer.status,
            status_text=answer.status_text,
            iterations=answer.iterations,
            solve_time=answer.solve_time,
            step_time=step_time,
            build_time=built - start,
            cost=cost,
            horizon=float(qp.node_times[-1]),
            touchdown_in_horizon=qp.touchdown_in_horizon,
            prediction=prediction,
        )


def mpc_input(uav: UavState, deck: DeckState, carrier: Carrier, last_command: np.ndarray, time: float = 0.0,
              deck_forecast: DeckForecast | None = None) -> MpcInput:
    """What the MPC sees from the plant's UAV and deck states."""
    return MpcInput(
        perturbation=uav.perturbation, uav_x=uav.x, altitude=uav.altitude, deck_x=deck.x,
        heave_state=deck.heave_state, ship_speed=carrier.ship_speed, heave_input=carrier.heave_input,
        last_command=last_command, time=time, deck_forecast=deck_forecast,
    )
