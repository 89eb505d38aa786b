"""The searches on the paper's scenario over 20 seeds: quality, evaluations to the target and
wall time (issue 3). Run: python benchmarks/bench_search.py [--seeds N] [--algorithm A] [--free]
(--free: the same scenario with the profile's shape free, target f <= 3130).

Prints, per algorithm, every seed's f, t_k, feasibility and evaluations, then min/median/max
of f and t_k, how many seeds reach the quality target (feasible and f <= 4515), the number
of evaluations after which each seed's best first met the target, and why the searches stopped.
"""

import argparse
import time

import numpy as np

from workcycle.optimizer.scenario.loader import load, loads
from workcycle.optimizer.search.optimize import optimize

TARGET = 4515.0
#: Issue 23: with the profile's shape free, f <= 3130 on 10 of 10 seeds (issue 6 asked 3150 on 9).
TARGET_FREE = 3130.0


def study(algorithm: str, seeds: int, free: bool = False) -> None:
    global TARGET
    if free:
        sc = loads('name = "free"\n[motion]\nshape = "free"\n')
        TARGET = TARGET_FREE
    else:
        sc = load()
    pr = sc.problem
    rows = []
    for seed in range(seeds):
        t0 = time.perf_counter()
        r = optimize(pr, np.random.default_rng(seed), algorithm, search=sc.search)
        wall = time.perf_counter() - t0
        ev = pr.evaluate(r.x, refine="all")
        hit = next((h.evaluations for h in r.history if h.best_feasible and h.best_f <= TARGET), None)
        rows.append((ev.f[0], ev.cycle_time[0], bool(ev.feasible[0]), r.evaluations, hit, wall,
                     r.status.name.lower()))
        print(f"  {algorithm} seed {seed:2d}: f {ev.f[0]:9.2f}  t_k {ev.cycle_time[0]:.3f} s  "
              f"feasible {bool(ev.feasible[0])!s:5}  evaluations {r.evaluations:6d}  "
              f"target after {hit if hit else '-':>6}  {wall:.2f} s  {rows[-1][6]}", flush=True)
    f = np.array([r[0] for r in rows])
    tk = np.array([r[1] for r in rows])
    ok = np.array([r[2] and r[0] <= TARGET for r in rows])
    hits = np.array([r[4] for r in rows if r[4] is not None])
    wall = np.array([r[5] for r in rows])
    print(f"{algorithm}: f min/median/max {f.min():.1f} / {np.median(f):.1f} / {f.max():.1f}; "
          f"t_k min/median/max {tk.min():.3f} / {np.median(tk):.3f} / {tk.max():.3f} s")
    print(f"{algorithm}: {ok.sum()} of {seeds} seeds feasible with f <= {TARGET:g}")
    if hits.size:
        print(f"{algorithm}: evaluations to reach the target min/median/max "
              f"{hits.min()} / {int(np.median(hits))} / {hits.max()}; "
              f"within 10 000: {np.sum(hits <= 10_000)} of {seeds}")
    stops = [r[6] for r in rows]
    print(f"{algorithm}: stopped by " + ", ".join(f"{k} {stops.count(k)}" for k in sorted(set(stops)))
          + f"; evaluations median {int(np.median([r[3] for r in rows]))}")
    print(f"{algorithm}: wall time per search median {np.median(wall):.2f} s, max {wall.max():.2f} s")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--algorithm", choices=("default", "paper", "both"), default="both")
    ap.add_argument("--free", action="store_true", help="the paper's scenario with a free shape")
    a = ap.parse_args()
    for alg in (("default", "paper") if a.algorithm == "both" else (a.algorithm,)):
        study(alg, a.seeds, a.free)


if __name__ == "__main__":
    main()
