"""The default search: independent runs of a feasibility-first swarm, each followed by a CMA-ES
polish (:mod:`workcycle.optimizer.search.cma_polish`), until a later run confirms the best basin,
the best stops improving or the budget is spent.

The swarm follows Deb's rules (feasible beats infeasible, less violation beats more, then
lower f) and keeps its positions in the box. The landscape of a work cycle has several nearby
basins (which joint's peak meets its limit, and when), and one short run does not always land
in the best of them; independent runs make missing it unlikely. A later run whose own best
lands within ``basin_tolerance`` of the best f so far has found that basin again (a run's polish
ends near its basin's bottom, not on it): the basin is confirmed and the search ends. Runs that
neither improve the best nor confirm it end it after ``patience`` of them.
``benchmarks/bench_search.py`` measures how often a seed reaches the target.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.config.schema import default
from workcycle.optimizer.search.cma_polish import cma_polish
from workcycle.optimizer.search.swarm import (
    IterLog,
    Objective,
    PSOResult,
    Status,
    best_of,
    better,
    check_box,
    spread,
    velocity_step,
    violation,
)

__all__ = ["DefaultSettings", "default_pso"]


#: Swarm size and run budget of the default search when the shape is free (x of 12): twice the
#: dimensions need bigger swarms and runs (benchmarks/bench_search.py --free measures them).
FREE_SHAPE_PARTICLES = 30
FREE_SHAPE_RUN_EVALUATIONS = 8_000

@dataclasses.dataclass(frozen=True)
class DefaultSettings:
    """Parameters of the default search: independent runs, each a short feasibility-first swarm
    followed by a CMA-ES polish, until a run confirms the best basin, the best stops improving
    or the budget is spent.

    Attributes:
      particles: swarm size of each run.
      max_evaluations: total budget over all runs (the scenario's search.max_evaluations).
      iterations: limit on the total number of iterations (swarm and polish generations).
      run_evaluations: budget of one run.
      swarm_fraction: share of a run's budget spent by its swarm; the rest polishes.
      patience: stop after this many consecutive runs that do not improve the best by more
        than ``tolerance`` (relative).
      tolerance: relative improvement of f that counts.
      basin_tolerance: a run whose own feasible best is within this (relative) of the feasible
        best before it, above or below, found the same basin.
      confirmations: stop once this many runs in a row have found the best's basin again (0:
        never; then only patience and the budget stop the search).
      chi, inertia, c1, c2: velocity update, the paper's (the scenario's [search] defaults).
      step_fraction: V_max as a fraction of the box width per dimension.
      polish_sigma: initial CMA-ES step, as a fraction of the box width.
      violation_scale: (m,) units the constraint values are divided by before they are summed.
    """

    particles: int = 20
    max_evaluations: int = default("search", "max_evaluations")
    iterations: int = 1_000_000
    run_evaluations: int = 4_000
    swarm_fraction: float = 0.5
    patience: int = 5
    tolerance: float = 1e-4
    basin_tolerance: float = 1e-3
    confirmations: int = 1
    chi: float = default("search", "chi")
    inertia: float = default("search", "inertia")
    c1: float = default("search", "c1")
    c2: float = default("search", "c2")
    step_fraction: float = 0.2
    polish_sigma: float = 0.02
    violation_scale: tuple[float, ...] | None = None


class _IterationLimit(Exception):
    """Raised by _Counter.log when the iteration limit is reached, to end the search there."""


class _Counter:
    """Counts evaluations and keeps the history and the best point of a default search."""

    def __init__(self, evaluate, scale, callback=None, max_iterations: int | None = None):
        self.evaluate, self.scale = evaluate, scale
        self.callback = callback
        self.max_iterations = max_iterations
        self.evals = 0
        self.iteration = 0
        self.history: list[IterLog] = []
        self.best = None  # (x, f, sigma, violation)
        self.run_best = None  # (f, violation) of the current run's best

    def __call__(self, x):
        """((n,) f, (n, m) sigma, (n,) scaled violation) of (n, d) points x."""
        f, sg = self.evaluate(x)
        self.evals += len(x)
        v = violation(sg, self.scale)
        i = best_of(f, v)
        if self.best is None or better(f[i:i + 1], v[i:i + 1], np.array([self.best[1]]),
                                       np.array([self.best[3]]))[0]:
            self.best = (x[i].copy(), float(f[i]), sg[i].copy(), float(v[i]))
        if self.run_best is None or better(f[i:i + 1], v[i:i + 1], np.array([self.run_best[0]]),
                                           np.array([self.run_best[1]]))[0]:
            self.run_best = (float(f[i]), float(v[i]))
        return f, sg, v

    def ranked(self, x):
        """((n,) f, (n,) scaled violation) of (n, d) points x: what a polish ranks by."""
        f, _, v = self(x)
        return f, v

    def log(self, phase: str, spread: float) -> None:
        self.iteration += 1
        x, f, sg, _ = self.best
        viol = float(violation(sg))
        self.history.append(IterLog(self.iteration, self.evals, f, x.copy(), viol == 0.0, viol,
                                    0.0, spread, phase))
        if self.callback is not None:
            self.callback(self.history[-1])
        if self.max_iterations is not None and self.iteration >= self.max_iterations:
            raise _IterationLimit


def _swarm_run(run: _Counter, lo, hi, rng, s: DefaultSettings, budget: int, init) -> np.ndarray:
    """One feasibility-first swarm: positions stay in the box, bests by Deb's rule."""
    n_p, d = s.particles, lo.size
    vmax = np.maximum((hi - lo) * s.step_fraction, 1e-300)
    x = rng.uniform(lo, hi, (n_p, d))
    if init is not None:
        k = min(len(init), n_p)
        x[:k] = np.clip(init[:k], lo, hi)
    vel = rng.uniform(-vmax, vmax, (n_p, d))
    f, _, vio = run(x)
    spent = n_p
    pb_x, pb_f, pb_v = x.copy(), f.copy(), vio.copy()
    run.log("swarm", spread(x, lo, hi))
    while spent + n_p <= budget:
        g = best_of(pb_f, pb_v)
        vel = velocity_step(vel, x, pb_x, pb_x[g], rng, s.chi, s.inertia, s.c1, s.c2, vmax)
        x = np.clip(x + vel, lo, hi)
        f, _, vio = run(x)
        spent += n_p
        take = better(f, vio, pb_f, pb_v)
        pb_x[take], pb_f[take], pb_v[take] = x[take], f[take], vio[take]
        run.log("swarm", spread(x, lo, hi))
    g = best_of(pb_f, pb_v)
    return pb_x[g].copy()


def _same_basin(run_best, best, tolerance: float) -> bool:
    """Whether a run's own best (f, violation) is feasible and within ``tolerance`` (relative)
    of a feasible best (x, f, sigma, violation) in f, above or below."""
    return (run_best is not None and run_best[1] == 0.0 and best[3] == 0.0
            and abs(run_best[0] - best[1]) <= tolerance * abs(best[1]))


def default_pso(evaluate: Objective, lo, hi, rng: np.random.Generator,
                settings: DefaultSettings = DefaultSettings(),
                init: np.ndarray | None = None,
                callback: Callable[[IterLog], None] | None = None) -> PSOResult:
    """Independent runs of a feasibility-first swarm plus a CMA-ES polish; the best wins.

    Args:
      evaluate: batched objective (n, d) -> ((n,) f, (n, m) sigma).
      lo, hi: (d,) the search box; positions never leave it.
      rng: the only source of randomness.
      settings: DefaultSettings.
      init: optional (k, d) points seeded into the first swarm of every run.
      callback: called with every IterLog as it is made (for progress display).
    Returns:
      The best point; its history holds one entry per swarm iteration and polish generation.
    Raises:
      InputError: a bad box ("bounds"), or a budget below two swarms ("max_evaluations").
    """
    lo, hi = check_box(lo, hi)
    s = settings
    if s.max_evaluations < 2 * s.particles:
        raise InputError("max_evaluations", f"the default search needs at least two swarms' worth "
                         f"({2 * s.particles} for {s.particles} particles), got {s.max_evaluations}")
    scale = None if s.violation_scale is None else np.asarray(s.violation_scale, dtype=float)
    run = _Counter(evaluate, scale, callback, s.iterations)
    stale = 0
    confirmed = 0
    status = Status.EVALUATIONS
    while True:
        left = s.max_evaluations - run.evals
        if left < 2 * s.particles:
            status = Status.EVALUATIONS
            break
        if run.iteration >= s.iterations:
            status = Status.ITERATIONS
            break
        before = run.best
        run.run_best = None
        budget = min(s.run_evaluations, left)
        try:
            start = _swarm_run(run, lo, hi, rng, s, int(budget * s.swarm_fraction), init)
            cma_polish(run.ranked, lambda sp: run.log("polish", sp), start, lo, hi, rng,
                       budget - int(budget * s.swarm_fraction), s.polish_sigma)
        except _IterationLimit:
            status = Status.ITERATIONS
            break
        if before is not None and _same_basin(run.run_best, before, s.basin_tolerance):
            confirmed += 1
            if confirmed >= s.confirmations > 0:
                status = Status.CONFIRMED
                break
        else:
            confirmed = 0
        if before is not None and not (
            run.best[3] < before[3] or before[1] - run.best[1] > s.tolerance * abs(before[1])
        ):
            stale += 1
            if stale >= s.patience:
                status = Status.STAGNATION
                break
        else:
            stale = 0
    x, f, sg, _ = run.best
    return PSOResult(x, f, sg, bool(np.all(sg <= 0)), run.evals, run.iteration, status,
                     tuple(run.history), "default")
