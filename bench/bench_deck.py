"""Benchmark of the deck-motion predictor: forecast error against holding the last value, its cost, and landings.

    scripts/run.sh python bench/bench_deck.py [--seeds 3] [--duration 900] [--landings 50] [--workers 2]

Frigate (175 m hull), head seas, 15 kn, touchdown point 70 m aft, the deck
measured at 20 Hz with 5 cm / 5 cm/s noise and 50 ms latency (the shipped
ss5_frigate scenario, its sea state changed for SS4 and SS6). For each sea
state and seed the predictor first has the scenario's prior history of
measurement (`deck_measurement.prior_history`, 120 s), then flies `duration` s of 50 Hz control steps: each step
hands it the measurements that arrived and asks for the forecast (timed: the
per-step cost). Once a second the forecast at 1-6 s ahead is compared with the
true deck, and so is holding the newest measurement. Printed: RMS error over the
deck's standard deviation, pooled over the seeds.

Landings: the shipped ss5_frigate scenario (lqti+mpc, heave-stabilised glide slope) flown by the ROS-free
runner for `landings` sea and measurement seeds, once on the predicted deck and once with the oracle (the
sea's true future), side by side: |vertical error| p50 / p95 / max, sink rate relative to the deck, inputs
at their limits, wave-offs with their reasons; then the runner's time per landing against the paper landing's
and the MPC's cost per step with the time-varying deck.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace

import numpy as np
import yaml

from acls_control.deck_predictor import DeckPredictor
from acls_control.runner import fly
from acls_control.supervisor import Mode
from acls_sim.scenario import scenario_from_dict, scenarios_dir, shipped_scenario
from acls_sim.uav import UavModel

HORIZONS = np.arange(1.0, 7.0)
SEA_STATES = ("SS4", "SS5", "SS6")


def scenario_for(sea_state: str, seed: int):
    data = yaml.safe_load((scenarios_dir() / "ss5_frigate.yaml").read_text())
    data["sea"].update(sea_state=sea_state, seed=seed)
    data["deck_measurement"]["seed"] = 100 + seed
    return scenario_from_dict(data, source=f"ss5_frigate with {sea_state}, seed {seed}")


def run(sea_state: str, seed: int, duration: float, dt: float):
    scenario = scenario_for(sea_state, seed)
    deck = scenario.sea_deck()
    measurement = scenario.deck_measurement_model(deck)
    predictor = DeckPredictor()
    for s in measurement.arrivals(-scenario.deck_measurement.prior_history, 0.0):
        predictor.add(s.time, s.height, s.rate, s.pitch)
    errors, held, cost, fresh, newest = [], [], [], [], None
    steps_per_second = round(1.0 / dt)
    for k in range(1, round(duration / dt) + 1):
        t = k * dt
        arrived = measurement.arrivals(t - dt, t)
        start = time.perf_counter()
        for s in arrived:
            predictor.add(s.time, s.height, s.rate, s.pitch)
        forecast = predictor.forecast(t)
        cost.append(time.perf_counter() - start)
        fresh.append(bool(arrived))
        newest = arrived[-1] if arrived else newest
        if k % steps_per_second == 0:
            if not forecast.converged:
                raise RuntimeError(f"{sea_state} seed {seed}: {predictor.status(t).reason}")
            truth = deck.height(t + HORIZONS)
            errors.append(forecast.height_at(t + HORIZONS) - truth)
            held.append(newest.height - truth)
    deck_std = float(deck.height(np.arange(0.0, duration, 0.25)).std())
    return np.array(errors) / deck_std, np.array(held) / deck_std, (np.array(cost), np.array(fresh)), deck_std


def landing(args: tuple[int, str]) -> dict:
    """One SS5 frigate landing on seed `seed` with the deck mode; what the table needs of it."""
    seed, deck = args
    base = scenario_for("SS5", seed)
    scenario = replace(base, controller=replace(base.controller, deck=deck))
    start = time.perf_counter()
    flight = fly(scenario)
    wall = time.perf_counter() - start
    limits, series = UavModel().limits, flight.series
    final = series["mode"] == Mode.FINAL
    elevator, throttle = series["elevator"], series["throttle"]
    at_limit = (np.isclose(elevator, limits.elevator_min) | np.isclose(elevator, limits.elevator_max)
                | np.isclose(throttle, limits.throttle_max))
    beyond = bool((throttle > limits.throttle_max + 1e-12).any() or (throttle < limits.throttle_min).any()
                  or (elevator > limits.elevator_max + 1e-12).any() or (elevator < limits.elevator_min - 1e-12).any())
    r = flight.result
    return {"seed": seed, "deck": deck, "outcome": r.outcome, "reason": r.reason, "vertical_error": r.vertical_error,
            "sink_rate": r.sink_rate_relative, "at_limit_final": int((at_limit & final).sum()), "beyond": beyond,
            "wall": wall, "mpc_step": series["mpc_step_time"][np.isfinite(series["mpc_step_time"])]}


def landing_table(count: int, workers: int) -> None:
    jobs = [(seed, deck) for seed in range(1, count + 1) for deck in ("predicted", "oracle")]
    with ProcessPoolExecutor(workers) as pool:
        rows = list(pool.map(landing, jobs))
    print(f"\nLandings, SS5 frigate head seas (ss5_frigate: lqti+mpc, heave-stabilised glide slope), {count} seeds")
    print(f"  {'deck':<10} {'landed':>6} {'|vertical error| p50':>21} {'p95':>8} {'max':>8}   "
          f"{'sink rate rel. deck max':>23}   final-phase steps at an input limit   beyond a limit")
    for deck in ("predicted", "oracle"):
        mine = [r for r in rows if r["deck"] == deck]
        landed = [r for r in mine if r["outcome"] == "touchdown"]
        errors = np.abs([r["vertical_error"] for r in landed])
        sinks = [r["sink_rate"] for r in landed]
        p50, p95, top = (np.percentile(errors, q) for q in (50, 95, 100)) if len(errors) else (np.nan,) * 3
        print(f"  {deck:<10} {len(landed):>3}/{len(mine):<3} {p50:>19.3f} m {p95:>6.3f} m {top:>6.3f} m   "
              f"{max(sinks) if sinks else np.nan:>21.2f} m/s   {sum(r['at_limit_final'] for r in mine):>35d}   "
              f"{sum(r['beyond'] for r in mine):>14d}")
        for reason, n in Counter(r["reason"] for r in mine if r["outcome"] != "touchdown").items():
            print(f"      {n} x {reason}")
    paper = shipped_scenario("paper")
    fly(paper)
    paper_walls = []
    for _ in range(5):
        start = time.perf_counter()
        fly(paper)
        paper_walls.append(time.perf_counter() - start)
    walls = {deck: np.median([r["wall"] for r in rows if r["deck"] == deck]) for deck in ("predicted", "oracle")}
    print(f"Runner time per landing (median; {workers} workers busy): predicted {walls['predicted'] * 1e3:.0f} ms, "
          f"oracle {walls['oracle'] * 1e3:.0f} ms; the paper landing {np.median(paper_walls) * 1e3:.0f} ms "
          f"(ratio predicted / paper {walls['predicted'] / np.median(paper_walls):.2f})")
    for deck in ("predicted", "oracle"):
        steps = np.concatenate([r["mpc_step"] for r in rows if r["deck"] == deck]) * 1e6
        print(f"MPC per control step, {deck} deck: median {np.median(steps):.1f} us, "
              f"p99 {np.percentile(steps, 99):.1f} us ({len(steps)} steps)")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3, help="sea realisations per sea state (default 3)")
    parser.add_argument("--duration", type=float, default=900.0, help="s of control steps per realisation")
    parser.add_argument("--landings", type=int, default=50, help="SS5 landing seeds, each on both decks (0: none)")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="processes flying the landings")
    args = parser.parse_args(argv)
    if os.environ.get("OPENBLAS_NUM_THREADS") != "1":
        print("note: OPENBLAS_NUM_THREADS is not 1; BLAS threads add jitter to small solves", file=sys.stderr)
    dt = 0.02
    head = "".join(f"{h:>7.0f} s" for h in HORIZONS)
    print(f"Deck prediction, frigate 70 m aft, head seas 15 kn, 5 cm noise, 50 ms latency; {args.seeds} seeds x "
          f"{args.duration:g} s after {scenario_for('SS5', 1).deck_measurement.prior_history:g} s of history")
    print(f"RMS error / deck std at{head}")
    costs = []
    for sea_state in SEA_STATES:
        errors, held, stds = [], [], []
        for seed in range(1, args.seeds + 1):
            e, h, c, s = run(sea_state, seed, args.duration, dt)
            errors.append(e)
            held.append(h)
            costs.append(c)
            stds.append(s)
        for label, values in (("AR-RLS", errors), ("hold last", held)):
            rms = np.sqrt(np.mean(np.square(np.concatenate(values)), axis=0))
            print(f"  {sea_state} {label:<10}     " + "".join(f"{r:9.2f}" for r in rms)
                  + (f"   (deck std {np.mean(stds):.2f} m)" if label == "AR-RLS" else ""))
    cost = np.concatenate([c for c, _ in costs]) * 1e6
    fresh = np.concatenate([f for _, f in costs])
    print(f"Predictor per 50 Hz control step (add the arrived measurements + forecast), {len(cost)} steps:")
    for label, chosen in (("all steps", slice(None)), ("with a new measurement", fresh), ("without", ~fresh)):
        c = cost[chosen]
        print(f"  {label:<24} median {np.median(c):7.1f} us   p99 {np.percentile(c, 99):7.1f} us   "
              f"max {c.max():8.1f} us")
    if args.landings:
        landing_table(args.landings, args.workers)
    return 0


if __name__ == "__main__":
    sys.exit(main())
