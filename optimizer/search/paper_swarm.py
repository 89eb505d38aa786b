"""The paper's particle swarm (spec §6, eqs. (7)-(9), (12)-(14)), exactly.

The constriction form with inertia, fresh r1, r2 per particle and per dimension, the
per-dimension velocity clamp, unbounded positions, a global or ring (local-best) topology, and
the penalty F = α·h(n)·Σ p_k·max(σ_k, 0), h(n) = n·√n. The paper is silent on two things,
decided here:

- initialisation: positions uniform in the search box, velocities uniform in [-V_max, V_max];
- personal bests under a penalty that grows with n: each stored best keeps its f and σ, and
  every iteration the bests are compared with the current particles under the *current* h(n),
  so the comparison is always between like quantities.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.config.schema import default
from workcycle.optimizer.search.swarm import (
    IterLog,
    Objective,
    PSOResult,
    Status,
    check_box,
    spread,
    velocity_step,
    violation,
)

__all__ = ["PaperSettings", "paper_h", "paper_penalty", "paper_pso", "ring_best"]


@dataclasses.dataclass(frozen=True)
class PaperSettings:
    """Parameters of the paper's search (spec §6); the defaults are the paper's, those of the
    scenario's [search] section (:data:`workcycle.optimizer.config.schema.FIELDS`).

    Attributes:
      particles, iterations: swarm size and number of iterations (the first one evaluates the
        initial swarm).  max_evaluations: optional budget.
      chi, inertia, c1, c2: χ, w, c1, c2 of eq. (7).
      step: (d,) V_max of eq. (8); None means a tenth of the box width.
      topology: "global" (g is the best of the swarm) or "ring" (g is the best of a particle
        and its two neighbours).
      alpha: α of eq. (13).  penalty_weights: (m,) p_k, ones by default.
    """

    particles: int = default("search", "particles")
    iterations: int = default("search", "iterations")
    max_evaluations: int | None = None
    chi: float = default("search", "chi")
    inertia: float = default("search", "inertia")
    c1: float = default("search", "c1")
    c2: float = default("search", "c2")
    step: tuple[float, ...] | None = None
    topology: str = default("search", "topology")
    alpha: float = default("search", "alpha")
    penalty_weights: tuple[float, ...] | None = None


def paper_h(n) -> np.ndarray:
    """The paper's penalty schedule h(n) = n·√n, eq. (14); n is the iteration number (>= 1)."""
    n = np.asarray(n, dtype=float)
    return n * np.sqrt(n)


def paper_penalty(sigma, n, alpha: float = default("search", "alpha"), weights=None) -> np.ndarray:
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


def ring_best(score_better: Callable[[np.ndarray, np.ndarray], np.ndarray], n: int) -> np.ndarray:
    """(n,) index of the best of (i-1, i, i+1) for every particle i on a ring of n.

    score_better(a, b) is True where particle a beats particle b (index arrays).
    """
    idx = np.arange(n)
    best = idx.copy()
    for nb in ((idx - 1) % n, (idx + 1) % n):
        take = score_better(nb, best)
        best = np.where(take, nb, best)
    return best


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
    Raises:
      InputError: a bad box ("bounds"), topology, or a budget smaller than the swarm
        ("max_evaluations").
    """
    lo, hi = check_box(lo, hi)
    s = settings
    if s.topology not in ("global", "ring"):
        raise InputError("topology", f"expected 'global' or 'ring', got {s.topology!r}")
    n_p, d = s.particles, lo.size
    if s.max_evaluations is not None and s.max_evaluations < n_p:
        raise InputError("max_evaluations", f"the paper's search evaluates its whole swarm of {n_p} "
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
        viol = float(violation(pb_s[g]))
        history.append(IterLog(n, evals, float(pb_f[g]), pb_x[g].copy(), viol == 0.0, viol,
                               float(pb_fit[g] - pb_f[g]), spread(x, lo, hi)))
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
            guide = pb_x[ring_best(lambda a, b, fit=pb_fit: fit[a] < fit[b], n_p)]
        vel = velocity_step(vel, x, pb_x, guide, rng, s.chi, s.inertia, s.c1, s.c2, vmax)
        x = x + vel
        f, sigma = evaluate(x)
        evals += n_p
    g = int(np.argmin(pb_f + paper_penalty(pb_s, n, s.alpha, p_w)))
    return PSOResult(pb_x[g].copy(), float(pb_f[g]), pb_s[g].copy(), bool(np.all(pb_s[g] <= 0)),
                     evals, n, status, tuple(history), "paper")
