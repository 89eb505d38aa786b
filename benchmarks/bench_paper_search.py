"""The wall time of a full paper-scale search, 500 particles x 75 iterations (issue 3's target:
at most 1.5 s, not counting a one-time compile). Run: python benchmarks/bench_paper_search.py

It reports the first evaluations of this process separately (the compile, or the load of the
compile cache that an earlier process left), then the wall time of the search for a few seeds,
for the paper's algorithm and for the default one.
"""

import time

import numpy as np

from workcycle.optimizer.config.paper import PAPER_X
from workcycle.optimizer.scenario.loader import load
from workcycle.optimizer.search.optimize import optimize


def main(seeds: int = 5) -> None:
    sc = load()
    x_star = PAPER_X
    for n in (1, 500):  # one particle, and a swarm of the paper's size
        t0 = time.perf_counter()
        sc.problem.evaluate(np.tile(x_star, (n, 1)))
        print(f"first evaluation of {n} particle(s) in this process (compile, or load of the "
              f"compile cache): {time.perf_counter() - t0:.2f} s")
    for algorithm in ("paper", "default"):
        walls, evals = [], []
        for seed in range(seeds):
            t0 = time.perf_counter()
            r = optimize(sc.problem, np.random.default_rng(seed), algorithm, search=sc.search)
            walls.append(time.perf_counter() - t0)
            evals.append(r.evaluations)
        print(f"{algorithm}: wall time median {np.median(walls):.2f} s, max {np.max(walls):.2f} s "
              f"over {seeds} seeds; evaluations median {int(np.median(evals))}")


if __name__ == "__main__":
    main()
