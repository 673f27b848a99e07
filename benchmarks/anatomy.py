#!/usr/bin/env python
"""Where an event's time goes at large N: one prediction, and the event calendar, timed alone.

    python benchmarks/anatomy.py                 # N = 10⁴, 10⁵, 10⁶ (≈ 2 min)
    python benchmarks/anatomy.py --n 1e4 --quick # a smoke run

*Prediction.* Every particle of an equilibrated system (2D η = 0.3 and 3D η = 0.45, two
collisions per particle) is predicted once more, in two orders: in random order, as events
arrive in the loop, and in memory order (particle k after k − 1, which the Morton order of the
particles makes a walk through space). The difference is what the loop pays because the next
event lies anywhere in memory. Predicting changes nothing here: the kernel only writes the
particle's partner, into copies.

*Calendar.* The queue alone (``engine.queue``) under a synthetic stream shaped like the loop's
in 2D η = 0.3: per collision the root's particle and one random partner get new times, and one
more root (a crossing or a stale event) is popped and re-timed; the new times are the current
one plus an exponential of mean 1, as for particles that each have one event ahead. The random
numbers alone are timed and subtracted.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from numba import njit
from throughput import parse_int

import edmd
from edmd.engine.layout import T
from edmd.engine.predict import predict
from edmd.engine.queue import heap_build, heap_top, heap_update
from edmd.engine.state import Events, new_calendar


@njit(cache=True, error_model="numpy")
def predict_each(order, particles, grid, nb, events):
    """Predict the particles in ``order``, each at its own clock; the sum of the event times
    (so that nothing is optimised away)."""
    s = 0.0
    for i in order:
        s += predict(i, particles.P[i, T], particles, grid, nb, events, -1)
    return s


@njit(cache=True)
def calendar_stream(collisions, cal, seed, with_calendar):
    """The synthetic stream of the module docstring; ``with_calendar=False`` draws the same
    random numbers without touching the calendar."""
    np.random.seed(seed)
    n = cal.hpos.shape[0]
    t = 0.0
    for _ in range(collisions):
        if with_calendar:
            i, t = heap_top(cal)
        k1 = t + np.random.exponential(1.0)
        p = np.random.randint(n)
        k2 = t + np.random.exponential(1.0)
        if with_calendar:
            heap_update(i, k1, cal)
            heap_update(p, k2, cal)
            i, t = heap_top(cal)
        k3 = t + np.random.exponential(1.0)
        if with_calendar:
            heap_update(i, k3, cal)
    return t


def prediction_cost(n: int, dim: int, eta: float, predictions: int, seed: int = 1):
    """ns per prediction in random and in memory order."""
    sim = edmd.Simulation(edmd.State.random(n, dim, packing_fraction=eta, seed=seed))
    sim.run(collisions=2 * n)
    args = (
        sim._par,
        sim._grid,
        sim._nb,
        Events(sim._ev.partner.copy(), sim._ev.stamp.copy(), sim._ev.kick_at, sim._ev.cand.copy()),
    )
    m = min(n, predictions)
    out = {}
    for label, order in (
        ("random", np.random.default_rng(seed).integers(0, n, m)),
        ("memory", np.arange(m)),
    ):
        predict_each(order[:16], *args)
        t0 = time.perf_counter()
        predict_each(order, *args)
        out[label] = (time.perf_counter() - t0) / m * 1e9
    return out


def calendar_cost(n: int, collisions: int, seed: int = 1) -> float:
    """ns of calendar work per collision of the synthetic stream."""
    cal = new_calendar(n)
    heap_build(cal, np.random.default_rng(seed).exponential(1.0, n))
    calendar_stream(1000, cal, seed, True)
    t0 = time.perf_counter()
    calendar_stream(collisions, cal, seed + 1, True)
    full = time.perf_counter() - t0
    t0 = time.perf_counter()
    calendar_stream(collisions, cal, seed + 1, False)
    rng_only = time.perf_counter() - t0
    return (full - rng_only) / collisions * 1e9


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=parse_int, nargs="+", default=[10**4, 10**5, 10**6])
    p.add_argument(
        "--quick", action="store_true", help="few predictions and collisions (a smoke run)"
    )
    args = p.parse_args(argv)
    predictions = 2000 if args.quick else 300_000
    collisions = 2000 if args.quick else 400_000
    print("system          N  random order  memory order  (ns per prediction)")
    for dim, eta in ((2, 0.3), (3, 0.45)):
        for n in args.n:
            c = prediction_cost(n, dim, eta, predictions)
            print(f"{dim}D eta={eta:<4}  {n:8.0e}  {c['random']:12.0f}  {c['memory']:12.0f}")
    print("calendar        N  ns per collision (3 updates, 2 pops)")
    for n in args.n:
        print(f"{'':14}  {n:8.0e}  {calendar_cost(n, collisions):8.0f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
