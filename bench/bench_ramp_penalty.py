"""The ramp guard's wave-offs against its penalty: is "low at the ramp" the soft constraint's price or its reach?

    python bench/bench_ramp_penalty.py --spec campaigns/airwake.yaml --cases 510 --case 33,711 \\
        --controller lqti+mpc-burble-ff [--penalty 1e3,1e4,1e5]

Flies each named case of the campaign (`--cases`: the cases per cell the campaign was run with, which numbers
them) with the ramp constraint's exact penalty rho (`RampConstraintConfig.penalty`, cost per m of slack) at
each value given, and prints its outcome, the lowest hook clearance a guarded step planned, the steps the
constraint was posed and their OSQP iterations (median / max). A clearance that stays put as rho grows tenfold
is the inputs' reach, not the penalty's trade: no weight on the slack would lift that plan.
"""
from __future__ import annotations

import os

for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_name] = "1"

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


def main(argv: list[str] | None = None) -> int:
    from acls_control.configuration import mpc_config, ramp_config
    from acls_control.ramp_constraint import RampGuardedMpc
    from acls_control.runner import fly
    from acls_sim.uav import UavModel
    from acls_tools.campaign.sampling import case_scenario
    from acls_tools.campaign.spec import CampaignError, load_spec

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spec", type=Path, default=ROOT / "campaigns" / "airwake.yaml")
    parser.add_argument("--cases", type=int, help="cases per cell the campaign was run with (default: the spec's)")
    parser.add_argument("--case", required=True, help="comma-separated case ids")
    parser.add_argument("--controller", default="lqti+mpc", help="the spec's controller arm (default lqti+mpc)")
    parser.add_argument("--penalty", default="1e3,1e4,1e5", help="comma-separated values of rho (default 1e3,1e4,1e5)")
    args = parser.parse_args(argv)
    try:
        spec = load_spec(args.spec)
        if args.cases:
            spec = spec.with_cases(args.cases)
        cases = [int(k) for k in args.case.split(",")]
        scenarios = {k: case_scenario(spec, k, args.controller) for k in cases}
    except (CampaignError, ValueError) as error:
        print(f"bench_ramp_penalty: {error}", file=sys.stderr)
        return 2
    if any(ramp_config(s) is None for s in scenarios.values()):
        print(f"bench_ramp_penalty: {args.controller} flies no ramp guard (a ship, controller.ramp_guard on)",
              file=sys.stderr)
        return 2
    print(f"{spec.name}, {args.controller}: the ramp constraint's penalty rho")
    print(f"{'case':>5} {'rho':>8}  {'outcome':<9} {'lowest planned clearance m':>27} {'guarded steps':>14} "
          f"{'iterations med / max':>21}  reason")
    for k, scenario in scenarios.items():
        model = UavModel()
        for penalty in (float(p) for p in args.penalty.split(",")):
            ramp = dataclasses.replace(ramp_config(scenario), penalty=penalty)
            mpc = RampGuardedMpc(model, scenario.carrier_model().heave, mpc_config(scenario), ramp)
            flight = fly(scenario, model, mpc=mpc, keep_mpc_results=True)
            guarded = [r for r in flight.mpc_results if r.ramp is not None and r.ramp.active]
            lowest = min((r.ramp.predicted_clearance for r in guarded), default=float("nan"))
            iterations = [r.iterations for r in guarded] or [0]
            print(f"{k:>5} {penalty:>8.0e}  {flight.outcome:<9} {lowest:>27.4f} {len(guarded):>14} "
                  f"{int(np.median(iterations)):>10} / {max(iterations):<8}  {flight.reason[:80]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
