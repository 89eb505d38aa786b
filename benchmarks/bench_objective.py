"""One evaluation of a 500-particle swarm of the paper's scenario (issue: at most 20 ms).

Run: python benchmarks/bench_objective.py
The swarm is drawn around the paper's x*, so every particle integrates its whole cycle (about
t_k / dt samples; the benchmark prints the number) and the torque peaks of joints 2 and 3 are
refined (the worst case of the fast mode).
"""

import time

import numba
import numpy as np

from workcycle.optimizer.config.paper import PAPER_X
from workcycle.optimizer.scenario.loader import load


def main(repeats: int = 50) -> None:
    pr = load().problem
    rng = np.random.default_rng(0)
    x_star = PAPER_X
    xs = np.abs(x_star * (1 + 0.01 * rng.standard_normal((500, 6))))
    t0 = time.perf_counter()
    pr.evaluate(xs[:2])
    first = time.perf_counter() - t0
    samples = int(np.sum(np.ceil(pr.evaluate(xs).cycle_time / pr.dt)))
    for mode in ("near-limit", "all"):
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            pr.evaluate(xs, refine=mode)
            times.append(time.perf_counter() - t0)
        print(f"evaluate(500 particles, refine={mode!r}): median {np.median(times) * 1e3:.2f} ms, "
              f"min {np.min(times) * 1e3:.2f} ms over {repeats} runs")
    print(f"samples per particle: {samples / 500:.0f}; threads: {numba.get_num_threads()}; "
          f"first call (compile or cache load): {first:.2f} s")


if __name__ == "__main__":
    main()
