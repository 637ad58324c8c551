"""Benchmark of the deck-motion predictor: forecast error against holding the last value, and its cost.

    scripts/run.sh python bench/bench_deck.py [--seeds 3] [--duration 900]

Frigate (175 m hull), head seas, 15 kn, touchdown point 70 m aft, the deck
measured at 20 Hz with 5 cm / 5 cm/s noise and 50 ms latency (the shipped
ss5_frigate scenario, its sea state changed for SS4 and SS6). For each sea
state and seed the predictor first has the scenario's prior history of
measurement (300 s), then flies `duration` s of 50 Hz control steps: each step
hands it the measurements that arrived and asks for the forecast (timed: the
per-step cost). Once a second the forecast at 1-6 s ahead is compared with the
true deck, and so is holding the newest measurement. Printed: RMS error over the
deck's standard deviation, pooled over the seeds.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np
import yaml

from acls_control.deck_predictor import DeckPredictor
from acls_sim.scenario import scenario_from_dict, scenarios_dir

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


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3, help="sea realisations per sea state (default 3)")
    parser.add_argument("--duration", type=float, default=900.0, help="s of control steps per realisation")
    args = parser.parse_args(argv)
    if os.environ.get("OPENBLAS_NUM_THREADS") != "1":
        print("note: OPENBLAS_NUM_THREADS is not 1; BLAS threads add jitter to small solves", file=sys.stderr)
    dt = 0.02
    head = "".join(f"{h:>7.0f} s" for h in HORIZONS)
    print(f"Deck prediction, frigate 70 m aft, head seas 15 kn, 5 cm noise, 50 ms latency; {args.seeds} seeds x "
          f"{args.duration:g} s after 300 s of history")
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
    return 0


if __name__ == "__main__":
    sys.exit(main())
