"""Particle swarm optimisation, generic over any batched objective with constraints.

An objective is a function ``evaluate(X) -> (f, sigma)`` with X of shape (n, d), f of shape (n,)
and sigma of shape (n, m), a particle being feasible where every sigma <= 0 (m may be 0).

Two algorithms:

* :func:`paper_pso` is the paper's search (spec §6, eqs. (7)-(9), (12)-(14)) exactly: the
  constriction form with inertia, fresh r1, r2 per particle and per dimension, the per-dimension
  velocity clamp, unbounded positions, a global or ring (local-best) topology, and the penalty
  F = α·h(n)·Σ p_k·max(σ_k, 0), h(n) = n·√n. The paper is silent on two things, decided here:
  - initialisation: positions uniform in the search box, velocities uniform in [-V_max, V_max];
  - personal bests under a penalty that grows with n: each stored best keeps its f and σ, and
    every iteration the bests are compared with the current particles under the *current*
    h(n), so the comparison is always between like quantities.
* :func:`default_pso` is the product's search, built to find the better basin reliably:
  independent runs, each a short feasibility-first swarm (Deb's rules: feasible beats
  infeasible, less violation beats more, then lower f; positions kept in the box) followed by
  a CMA-ES polish, until the best stops improving or the budget is spent.

Both take a ``numpy.random.Generator``, return their full history and stop for a stated reason.
"""

from __future__ import annotations

import dataclasses
import enum
from typing import Callable

import numpy as np

__all__ = ["Status", "IterLog", "PSOResult", "PaperSettings", "DefaultSettings", "paper_pso",
           "default_pso", "better", "paper_h", "paper_penalty"]

Objective = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]


class Status(enum.Enum):
    """Why a search stopped."""

    ITERATIONS = "reached the iteration limit"
    EVALUATIONS = "reached the evaluation budget"
    STAGNATION = "the best point stopped improving"

    @property
    def message(self) -> str:
        return self.value


@dataclasses.dataclass(frozen=True)
class IterLog:
    """The state of the search after one iteration.

    Attributes:
      iteration: 1-based iteration number n.
      evaluations: objective evaluations so far.
      best_f: objective f of the best point (without penalty).
      best_x: (d,) the best point.
      best_feasible: whether the best point satisfies every constraint.
      best_violation: Σ max(σ_k, 0) of the best point, in the objective's units.
      best_penalty: the paper's penalty F of the best point at this iteration (0 for default).
      spread: mean over dimensions of the swarm's standard deviation, as a fraction of the
        search box's width.
      phase: which stage produced the entry ("swarm" or "polish"; during a polish, spread is
        that of its sample population).
    """

    iteration: int
    evaluations: int
    best_f: float
    best_x: np.ndarray
    best_feasible: bool
    best_violation: float
    best_penalty: float
    spread: float
    phase: str = "swarm"

    def as_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["best_x"] = self.best_x.tolist()
        return d


@dataclasses.dataclass(frozen=True)
class PSOResult:
    """Outcome of a search.

    Attributes:
      x: (d,) the best point found.  f: its objective.  sigma: (m,) its constraint values.
      feasible: whether every sigma <= 0.
      evaluations: objective evaluations used.  iterations: iterations run.
      status: why the search stopped.  history: one IterLog per iteration.
      algorithm: "paper" or "default".
    """

    x: np.ndarray
    f: float
    sigma: np.ndarray
    feasible: bool
    evaluations: int
    iterations: int
    status: Status
    history: tuple[IterLog, ...]
    algorithm: str


def _violation(sigma: np.ndarray, scale: np.ndarray | None = None) -> np.ndarray:
    s = sigma if scale is None else sigma / scale
    return np.sum(np.maximum(s, 0.0), axis=-1)


def better(f_a, v_a, f_b, v_b) -> np.ndarray:
    """Deb's feasibility-first rule: True where (f_a, v_a) beats (f_b, v_b): less violation
    wins, and equal violation (both feasible, in particular) compares f.

    Args:
      f_a, f_b: (n,) objective values.  v_a, v_b: (n,) total violations (0 when feasible).
    """
    return (v_a < v_b) | ((v_a == v_b) & (f_a < f_b))


def _best_of(f, v) -> int:
    """Index of the best point by Deb's rule (ties: the first)."""
    return int(np.lexsort((f, v))[0])


def _spread(x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> float:
    width = np.where(hi > lo, hi - lo, 1.0)
    return float(np.mean(np.std(x, axis=0) / width))


def _check_box(lo, hi):
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    if lo.ndim != 1 or lo.shape != hi.shape:
        raise ValueError(f"bounds: lo and hi must be 1-D of one length, got {lo.shape} and {hi.shape}")
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(lo <= hi)):
        raise ValueError("bounds: need finite lo <= hi")
    return lo, hi


def _ring_best(score_better: Callable[[np.ndarray, np.ndarray], np.ndarray], n: int) -> np.ndarray:
    """Index of the best of (i-1, i, i+1) for every particle i on a ring."""
    idx = np.arange(n)
    best = idx.copy()
    for nb in ((idx - 1) % n, (idx + 1) % n):
        take = score_better(nb, best)
        best = np.where(take, nb, best)
    return best


# -- the paper's PSO --------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class PaperSettings:
    """Parameters of the paper's search (spec §6); the defaults are the paper's.

    Attributes:
      particles, iterations: swarm size and number of iterations (the first one evaluates the
        initial swarm).  max_evaluations: optional budget.
      chi, inertia, c1, c2: χ, w, c1, c2 of eq. (7).
      step: (d,) V_max of eq. (8); None means a tenth of the box width.
      topology: "global" (g is the best of the swarm) or "ring" (g is the best of a particle
        and its two neighbours).
      alpha: α of eq. (13).  penalty_weights: (m,) p_k, ones by default.
    """

    particles: int = 500
    iterations: int = 75
    max_evaluations: int | None = None
    chi: float = 0.8
    inertia: float = 0.6
    c1: float = 2.1
    c2: float = 2.0
    step: tuple[float, ...] | None = None
    topology: str = "global"
    alpha: float = 100.0
    penalty_weights: tuple[float, ...] | None = None


def paper_h(n) -> np.ndarray:
    """The paper's penalty schedule h(n) = n·√n, eq. (14); n is the iteration number (>= 1)."""
    n = np.asarray(n, dtype=float)
    return n * np.sqrt(n)


def paper_penalty(sigma, n, alpha: float = 100.0, weights=None) -> np.ndarray:
    """The paper's penalty F = α·h(n)·Σ_k p_k·max(σ_k, 0), eq. (13).

    Args:
      sigma: (..., m) constraint values, feasible where <= 0 (their own units).
      n: iteration number (>= 1).
      alpha: α, the overall penalty factor.
      weights: (m,) p_k, 1 by default.
    Returns:
      (...,) penalty values.
    """
    sigma = np.asarray(sigma, dtype=float)
    p = np.ones(sigma.shape[-1]) if weights is None else np.asarray(weights, dtype=float)
    return alpha * paper_h(n) * np.sum(p * np.maximum(sigma, 0.0), axis=-1)


def paper_pso(evaluate: Objective, lo, hi, rng: np.random.Generator,
              settings: PaperSettings = PaperSettings(), init: np.ndarray | None = None,
              callback: Callable[[IterLog], None] | None = None) -> PSOResult:
    """The paper's particle swarm, eqs. (7)-(9) with the penalty (13), (14).

    Args:
      evaluate: batched objective (n, d) -> ((n,) f, (n, m) sigma).
      lo, hi: (d,) the box the initial swarm is drawn from.
      rng: the only source of randomness.
      settings: PaperSettings.
      init: optional (particles, d) initial positions.
      callback: called with every IterLog as it is made (for progress display).
    """
    lo, hi = _check_box(lo, hi)
    s = settings
    if s.topology not in ("global", "ring"):
        raise ValueError(f"topology: expected 'global' or 'ring', got {s.topology!r}")
    n_p, d = s.particles, lo.size
    if s.max_evaluations is not None and s.max_evaluations < n_p:
        raise ValueError(f"max_evaluations: the paper's search evaluates its whole swarm of {n_p} "
                         f"first, got a budget of {s.max_evaluations}")
    vmax = (hi - lo) / 10.0 if s.step is None else np.asarray(s.step, dtype=float)
    x = rng.uniform(lo, hi, (n_p, d)) if init is None else np.array(init, dtype=float)
    vel = rng.uniform(-vmax, vmax, (n_p, d))
    f, sigma = evaluate(x)
    p_w = np.ones(sigma.shape[1]) if s.penalty_weights is None else np.asarray(s.penalty_weights)
    evals = n_p
    pb_x, pb_f, pb_s = x.copy(), f.copy(), sigma.copy()
    history: list[IterLog] = []
    status = Status.ITERATIONS
    n = 1
    while True:
        pb_fit = pb_f + paper_penalty(pb_s, n, s.alpha, p_w)
        if n > 1:
            fit = f + paper_penalty(sigma, n, s.alpha, p_w)
            take = fit < pb_fit
            pb_x[take], pb_f[take], pb_s[take], pb_fit[take] = x[take], f[take], sigma[take], fit[take]
        g = int(np.argmin(pb_fit))
        viol = float(_violation(pb_s[g]))
        history.append(IterLog(n, evals, float(pb_f[g]), pb_x[g].copy(), viol == 0.0, viol,
                               float(pb_fit[g] - pb_f[g]), _spread(x, lo, hi)))
        if callback is not None:
            callback(history[-1])
        if n >= s.iterations:
            break
        if s.max_evaluations is not None and evals + n_p > s.max_evaluations:
            status = Status.EVALUATIONS
            break
        n += 1
        if s.topology == "global":
            guide = pb_x[g][None, :]
        else:
            guide = pb_x[_ring_best(lambda a, b: pb_fit[a] < pb_fit[b], n_p)]
        r1 = rng.random((n_p, d))
        r2 = rng.random((n_p, d))
        vel = s.chi * (s.inertia * vel + s.c1 * r1 * (pb_x - x) + s.c2 * r2 * (guide - x))
        vel = np.clip(vel, -vmax, vmax)
        x = x + vel
        f, sigma = evaluate(x)
        evals += n_p
    g = int(np.argmin(pb_f + paper_penalty(pb_s, n, s.alpha, p_w)))
    return PSOResult(pb_x[g].copy(), float(pb_f[g]), pb_s[g].copy(), bool(np.all(pb_s[g] <= 0)),
                     evals, n, status, tuple(history), "paper")


# -- the default search -----------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class DefaultSettings:
    """Parameters of the default search: independent runs, each a short feasibility-first swarm
    followed by a CMA-ES polish, until the budget is spent or the best stops improving.

    Attributes:
      particles: swarm size of each run.
      max_evaluations: total budget over all runs.
      iterations: limit on the total number of iterations (swarm and polish generations).
      run_evaluations: budget of one run.
      swarm_fraction: share of a run's budget spent by its swarm; the rest polishes.
      patience: stop after this many consecutive runs that do not improve the best by more
        than ``tolerance`` (relative).
      tolerance: relative improvement of f that counts.
      chi, inertia, c1, c2: velocity update, as in the paper.
      step_fraction: V_max as a fraction of the box width per dimension.
      polish_sigma: initial CMA-ES step, as a fraction of the box width.
      violation_scale: (m,) units the constraint values are divided by before they are summed.
    """

    particles: int = 20
    max_evaluations: int = 37_500
    iterations: int = 1_000_000
    run_evaluations: int = 4_000
    swarm_fraction: float = 0.5
    patience: int = 5
    tolerance: float = 1e-4
    chi: float = 0.8
    inertia: float = 0.6
    c1: float = 2.1
    c2: float = 2.0
    step_fraction: float = 0.2
    polish_sigma: float = 0.02
    violation_scale: tuple[float, ...] | None = None


class _IterationLimit(Exception):
    """Raised by _Counter.log when the iteration limit is reached, to end the search there."""


class _Counter:
    """Counts evaluations and keeps the history of a default search."""

    def __init__(self, evaluate, scale, callback=None, max_iterations: int | None = None):
        self.evaluate, self.scale = evaluate, scale
        self.callback = callback
        self.max_iterations = max_iterations
        self.evals = 0
        self.iteration = 0
        self.history: list[IterLog] = []
        self.best = None  # (x, f, sigma, violation)

    def __call__(self, x):
        f, sg = self.evaluate(x)
        self.evals += len(x)
        v = _violation(sg, self.scale)
        i = _best_of(f, v)
        if self.best is None or better(f[i:i + 1], v[i:i + 1], np.array([self.best[1]]),
                                       np.array([self.best[3]]))[0]:
            self.best = (x[i].copy(), float(f[i]), sg[i].copy(), float(v[i]))
        return f, sg, v

    def log(self, phase: str, spread: float) -> None:
        self.iteration += 1
        x, f, sg, _ = self.best
        viol = float(_violation(sg))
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
    f, sg, vio = run(x)
    spent = n_p
    pb_x, pb_f, pb_v = x.copy(), f.copy(), vio.copy()
    run.log("swarm", _spread(x, lo, hi))
    while spent + n_p <= budget:
        g = _best_of(pb_f, pb_v)
        r1 = rng.random((n_p, d))
        r2 = rng.random((n_p, d))
        vel = s.chi * (s.inertia * vel + s.c1 * r1 * (pb_x - x) + s.c2 * r2 * (pb_x[g] - x))
        vel = np.clip(vel, -vmax, vmax)
        x = np.clip(x + vel, lo, hi)
        f, sg, vio = run(x)
        spent += n_p
        take = better(f, vio, pb_f, pb_v)
        pb_x[take], pb_f[take], pb_v[take] = x[take], f[take], vio[take]
        run.log("swarm", _spread(x, lo, hi))
    g = _best_of(pb_f, pb_v)
    return pb_x[g].copy()


def _cma_polish(run: _Counter, start, lo, hi, rng, budget: int, sigma0: float) -> None:
    """A (μ/μ_w, λ) CMA-ES from ``start``, ranking its samples by Deb's rule.

    It works in box-normalised coordinates; samples outside the box are clipped before they are
    evaluated, and the clipped steps are the ones it learns from. It stops when the budget is
    spent or the step falls below 1e-12 of the box.
    """
    d = lo.size
    width = np.where(hi > lo, hi - lo, 1.0)
    lam = 4 + int(3 * np.log(d))
    mu = lam // 2
    w = np.log(mu + 0.5) - np.log(np.arange(1, mu + 1))
    w /= w.sum()
    mueff = 1.0 / np.sum(w**2)
    cc = (4 + mueff / d) / (d + 4 + 2 * mueff / d)
    cs = (mueff + 2) / (d + mueff + 5)
    c1 = 2 / ((d + 1.3) ** 2 + mueff)
    cmu = min(1 - c1, 2 * (mueff - 2 + 1 / mueff) / ((d + 2) ** 2 + mueff))
    damps = 1 + 2 * max(0.0, np.sqrt((mueff - 1) / (d + 1)) - 1) + cs
    chin = np.sqrt(d) * (1 - 1 / (4 * d) + 1 / (21 * d * d))
    m = (start - lo) / width
    sigma = sigma0
    cov = np.eye(d)
    pc = np.zeros(d)
    ps = np.zeros(d)
    spent = 0
    gen = 0
    while spent + lam <= budget and sigma > 1e-12:
        gen += 1
        ev, basis = np.linalg.eigh(cov)
        dd = np.sqrt(np.maximum(ev, 1e-30))
        y = (rng.standard_normal((lam, d)) * dd) @ basis.T
        cand_n = np.clip(m + sigma * y, 0.0, 1.0)
        cf, _, cv = run(lo + cand_n * width)
        spent += lam
        order = np.lexsort((cf, cv))
        ysel = (cand_n[order[:mu]] - m) / sigma
        m_old = m
        m = m + sigma * (w @ ysel)
        yw = (m - m_old) / sigma
        invsqrt = basis @ np.diag(1 / dd) @ basis.T
        ps = (1 - cs) * ps + np.sqrt(cs * (2 - cs) * mueff) * (invsqrt @ yw)
        hsig = np.linalg.norm(ps) / np.sqrt(1 - (1 - cs) ** (2 * gen)) / chin < 1.4 + 2 / (d + 1)
        pc = (1 - cc) * pc + hsig * np.sqrt(cc * (2 - cc) * mueff) * yw
        cov = ((1 - c1 - cmu) * cov + c1 * (np.outer(pc, pc) + (not hsig) * cc * (2 - cc) * cov)
               + cmu * (ysel.T * w) @ ysel)
        cov = (cov + cov.T) / 2
        sigma *= np.exp((cs / damps) * (np.linalg.norm(ps) / chin - 1))
        run.log("polish", _spread(lo + cand_n * width, lo, hi))


def default_pso(evaluate: Objective, lo, hi, rng: np.random.Generator,
                settings: DefaultSettings = DefaultSettings(),
                init: np.ndarray | None = None,
                callback: Callable[[IterLog], None] | None = None) -> PSOResult:
    """Independent runs of a feasibility-first swarm plus a CMA-ES polish; the best wins.

    The landscape of a work cycle has several nearby basins (which joint's peak meets its
    limit, and when); one short run lands in the best of them about two times in three, so
    independent runs make missing it unlikely, and a run that no longer improves the best ends
    the search.

    Args:
      evaluate: batched objective (n, d) -> ((n,) f, (n, m) sigma).
      lo, hi: (d,) the search box; positions never leave it.
      rng: the only source of randomness.
      settings: DefaultSettings.
      init: optional (k, d) points seeded into the first swarm of every run.
      callback: called with every IterLog as it is made (for progress display).
    Returns:
      The best point; its history holds one entry per swarm iteration and polish generation.
    """
    lo, hi = _check_box(lo, hi)
    s = settings
    if s.max_evaluations < 2 * s.particles:
        raise ValueError(f"max_evaluations: the default search needs at least two swarms' worth "
                         f"({2 * s.particles} for {s.particles} particles), got {s.max_evaluations}")
    scale = None if s.violation_scale is None else np.asarray(s.violation_scale, dtype=float)
    run = _Counter(evaluate, scale, callback, s.iterations)
    stale = 0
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
        budget = min(s.run_evaluations, left)
        try:
            start = _swarm_run(run, lo, hi, rng, s, int(budget * s.swarm_fraction), init)
            _cma_polish(run, start, lo, hi, rng, budget - int(budget * s.swarm_fraction),
                        s.polish_sigma)
        except _IterationLimit:
            status = Status.ITERATIONS
            break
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
