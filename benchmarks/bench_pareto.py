"""Quality and wall time of the cost-time front against the sweep's settings (issue 6).

Run: python benchmarks/bench_pareto.py [SCENARIO] [--seeds N] [--configs 12x8000,8x37500,...]

For each configuration "POINTSxEVALUATIONS" (caps swept x evaluations per cap) and each seed, it
runs :func:`workcycle.optimizer.search.pareto.sweep` (the search part of `workcycle pareto`, without the MuJoCo
replays) and prints the front. The quality of a front is measured as a step function
F(c) = min { f : t_k <= c } over the front, on a grid of c across all fronts found: its mean
relative excess over the same function of every front pooled (the best known front), and the
share of the grid where it has no point at all (its shortest cycle is longer than the best known).
Default: assets/free_shape.toml, 4 seeds, the configurations compared when the defaults were set.
"""

import argparse
import time

import numpy as np

from workcycle.optimizer.scenario.loader import DEFAULT_SCENARIO, load
from workcycle.optimizer.search import pareto

#: Points of the grid of caps the fronts are compared on.
GRID = 300


def _step(front, c):
    return min((f for t, f in front if t <= c), default=np.nan)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("scenario", nargs="?", default=str(DEFAULT_SCENARIO.parent / "free_shape.toml"))
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--configs", default="8x37500,8x15000,12x8000,12x15000")
    a = ap.parse_args()
    sc = load(a.scenario)
    configs = [tuple(int(v) for v in c.split("x")) for c in a.configs.split(",")]
    runs = {}
    for points, budget in configs:
        for seed in range(1, a.seeds + 1):
            t0 = time.perf_counter()
            _, _, front = pareto.sweep(sc, seed, points, point_evaluations=budget)
            wall = time.perf_counter() - t0
            runs[points, budget, seed] = ([(fd.cycle_time, fd.f) for fd in front], wall)
            print(f"{points} caps x {budget} evaluations, seed {seed}: {wall:5.1f} s  front (t_k [s], f): "
                  + ", ".join(f"({t:.3f}, {f:.1f})" for t, f in runs[points, budget, seed][0]), flush=True)
    pooled = [p for front, _ in runs.values() for p in front]
    grid = np.linspace(min(t for t, _ in pooled), max(t for t, _ in pooled), GRID)
    best = np.array([_step(pooled, c) for c in grid])
    print(f"\nscenario {sc.name}: fronts against the best known (pooled over {len(runs)} sweeps)")
    for points, budget in configs:
        excess, uncovered, walls, sizes = [], [], [], []
        for seed in range(1, a.seeds + 1):
            front, wall = runs[points, budget, seed]
            e = np.array([_step(front, c) for c in grid]) / best - 1.0
            excess.append(np.nanmean(e))
            uncovered.append(np.mean(np.isnan(e)))
            walls.append(wall)
            sizes.append(len(front))
        print(f"  {points:2d} caps x {budget:5d} evaluations: mean excess {100 * np.mean(excess):.2f} % "
              f"(worst seed {100 * np.max(excess):.2f} %), no point on {100 * np.mean(uncovered):.1f} % "
              f"of the grid, {np.mean(sizes):.1f} front points, {np.mean(walls):.1f} s per sweep")


if __name__ == "__main__":
    main()
