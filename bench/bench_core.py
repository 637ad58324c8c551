"""Benchmark of the ROS-free core: MPC step time with OSQP against scipy's trust-region-reflective solver, and
the runner's real-time factor.

    scripts/run.sh python bench/bench_core.py [--repeats 5]

Both solvers fly the paper landing on the same QP (built by the same
LandingPredictor each step): OSQP as the product does, and scipy's
`lsq_linear(method="trf")` (trust-region reflective, the algorithm the paper
used in MATLAB) on the least-squares form of that QP. OSQP flies it a second
time landing on a deck forecast (the deck's true future) instead of the heave
model. Per control step it times the prediction build, the solve (with its
update) and both together; it prints median, p99 and max, the ratio and each
landing's touchdown error, side by side from one run.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np
from scipy.optimize import lsq_linear

from acls_control.configuration import mpc_config
from acls_control.mpc import MpcController, MpcInput, MpcResult
from acls_control.runner import fly, true_deck_forecaster
from acls_sim.scenario import shipped_scenario
from acls_sim.uav import UavModel


class TrfMpcController(MpcController):
    """The same landing QP solved by scipy's trust-region-reflective bounded least squares."""

    def solve(self, x: MpcInput, diagnostics: bool = True) -> MpcResult:
        start = time.perf_counter()
        qp = self.predictor.build(x)
        solve_start = time.perf_counter()
        sol = lsq_linear(qp.lsq_matrix, qp.lsq_vector, bounds=(qp.lower, qp.upper), method="trf",
                         tol=1e-10, lsmr_tol="auto")
        end = time.perf_counter()
        solved = sol.status > 0
        U = sol.x
        return MpcResult(
            command=np.clip(U[:2], qp.lower[:2], qp.upper[:2]) if solved else None, status=1 if solved else -1,
            status_text=sol.message, iterations=int(sol.nit), solve_time=end - solve_start,
            step_time=end - start, build_time=solve_start - start, cost=qp.cost(U), horizon=float(qp.node_times[-1]),
            touchdown_in_horizon=qp.touchdown_in_horizon,
            prediction=self.predictor.prediction(qp, U) if diagnostics else None,
        )


def stats_us(values: np.ndarray) -> str:
    v = np.asarray(values) * 1e6
    return f"median {np.median(v):8.1f} us   p99 {np.percentile(v, 99):8.1f} us   max {v.max():8.1f} us"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="landings per solver (default 5)")
    args = parser.parse_args(argv)
    if os.environ.get("OPENBLAS_NUM_THREADS") != "1":
        print("note: OPENBLAS_NUM_THREADS is not 1; BLAS threads add jitter to small solves", file=sys.stderr)
    scenario = shipped_scenario("paper")
    model = UavModel()
    heave = scenario.carrier_model().heave
    runs = {"OSQP": (MpcController, None), "scipy TRF": (TrfMpcController, None),
            "OSQP, forecast": (MpcController, true_deck_forecaster(scenario))}
    rows = {}
    for name, (cls, forecaster) in runs.items():
        results, errors = [], []
        for _ in range(args.repeats):
            flight = fly(scenario, model=model, mpc=cls(model, heave, mpc_config(scenario)), keep_mpc_results=True,
                         deck_forecaster=forecaster)
            results += flight.mpc_results
            errors.append(flight.touchdown.vertical_error)
        rows[name] = {"build+solve": np.array([r.step_time for r in results]),
                      "build": np.array([r.build_time for r in results]),
                      "solve": np.array([r.step_time - r.build_time for r in results]),
                      "solver": np.array([r.solve_time for r in results]),
                      "iterations": np.array([r.iterations for r in results]), "errors": errors}

    print(f"MPC per control step on the paper landing ({len(rows['OSQP']['build']) // args.repeats} steps, "
          f"{args.repeats} landings per solver; solve includes OSQP's update)")
    for name, row in rows.items():
        print(f"  {name:<15} build+solve {stats_us(row['build+solve'])}")
        print(f"  {'':<15} build       {stats_us(row['build'])}")
        print(f"  {'':<15} solve       {stats_us(row['solve'])}   as the solver reports it median "
              f"{np.median(row['solver']) * 1e6:6.1f} us")
        print(f"  {'':<15} iterations median {np.median(row['iterations']):.0f} max {row['iterations'].max()}   "
              f"touchdown vertical error {row['errors'][0] * 1e3:+.3f} mm")
    o, t = rows["OSQP"], rows["scipy TRF"]
    print(f"  ratio TRF/OSQP  build+solve median {np.median(t['build+solve']) / np.median(o['build+solve']):5.1f}x   "
          f"p99 {np.percentile(t['build+solve'], 99) / np.percentile(o['build+solve'], 99):5.1f}x   "
          f"solve only median {np.median(t['solve']) / np.median(o['solve']):5.1f}x")
    print(f"  touchdown error difference |OSQP - TRF| {abs(o['errors'][0] - t['errors'][0]) * 1e3:.4f} mm")

    print("Runner real-time factor (paper landing, sim seconds per wall second, median of "
          f"{args.repeats}; the forecast run includes its forecaster, called every step)")
    for label, kind, forecaster in (("lqti", "lqti", None), ("lqti+mpc", "lqti+mpc", None),
                                    ("lqti+mpc, forecast", "lqti+mpc", runs["OSQP, forecast"][1])):
        walls, sim = [], 0.0
        for _ in range(args.repeats):
            start = time.perf_counter()
            flight = fly(scenario.with_controller(kind), model=model, deck_forecaster=forecaster)
            walls.append(time.perf_counter() - start)
            sim = flight.touchdown.time
        wall = float(np.median(walls))
        print(f"  {label:<18} {sim:6.2f} s of flight in {wall * 1e3:7.1f} ms wall   "
              f"real-time factor {sim / wall:7.0f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
