"""Benchmark of the ROS-free core: MPC step time with OSQP against scipy's trust-region-reflective solver, and
the runner's real-time factor.

    scripts/run.sh python bench/bench_core.py [--repeats 5]

Both solvers fly the paper landing on the same QP (built by the same
LandingPredictor each step): OSQP as the product does, and scipy's
`lsq_linear(method="trf")` (trust-region reflective, the algorithm the paper
used in MATLAB) on the least-squares form of that QP. Per control step it
times prediction build + solve; it prints median, p99 and max, the ratio and
each landing's touchdown error, side by side from one run.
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
from acls_control.runner import fly
from acls_sim.scenario import shipped_scenario
from acls_sim.uav import UavModel


class TrfMpcController(MpcController):
    """The same landing QP solved by scipy's trust-region-reflective bounded least squares."""

    def solve(self, x: MpcInput) -> MpcResult:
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
            step_time=end - start, cost=qp.cost(U), horizon=float(qp.node_times[-1]),
            touchdown_in_horizon=qp.touchdown_in_horizon, prediction=self.predictor.prediction(qp, U),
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
    rows = {}
    for name, cls in (("OSQP", MpcController), ("scipy TRF", TrfMpcController)):
        steps, solves, errors, iters = [], [], [], []
        for _ in range(args.repeats):
            flight = fly(scenario, model=model, mpc=cls(model, heave, mpc_config(scenario)), keep_mpc_results=True)
            steps += [r.step_time for r in flight.mpc_results]
            solves += [r.solve_time for r in flight.mpc_results]
            iters += [r.iterations for r in flight.mpc_results]
            errors.append(flight.touchdown.vertical_error)
        rows[name] = (np.array(steps), np.array(solves), errors, np.array(iters))

    print(f"MPC per control step on the paper landing ({len(rows['OSQP'][0])} steps per solver, "
          f"{args.repeats} landings each)")
    for name, (steps, solves, errors, iters) in rows.items():
        print(f"  {name:<10} build+solve {stats_us(steps)}")
        print(f"  {'':<10} solve only  {stats_us(solves)}   iterations median {np.median(iters):.0f} "
              f"max {iters.max()}   touchdown vertical error {errors[0] * 1e3:+.3f} mm")
    o, t = rows["OSQP"], rows["scipy TRF"]
    print(f"  ratio TRF/OSQP  build+solve median {np.median(t[0]) / np.median(o[0]):5.1f}x   "
          f"p99 {np.percentile(t[0], 99) / np.percentile(o[0], 99):5.1f}x   "
          f"solve only median {np.median(t[1]) / np.median(o[1]):5.1f}x")
    print(f"  touchdown error difference |OSQP - TRF| {abs(o[2][0] - t[2][0]) * 1e3:.4f} mm")

    print("Runner real-time factor (paper landing, sim seconds per wall second, median of "
          f"{args.repeats})")
    for kind in ("lqti", "lqti+mpc"):
        walls, sim = [], 0.0
        for _ in range(args.repeats):
            start = time.perf_counter()
            flight = fly(scenario.with_controller(kind), model=model)
            walls.append(time.perf_counter() - start)
            sim = flight.touchdown.time
        wall = float(np.median(walls))
        print(f"  {kind:<10} {sim:6.2f} s of flight in {wall * 1e3:7.1f} ms wall   real-time factor {sim / wall:7.0f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
