"""What both particle swarms share: the objective's contract, the result and history types,
Deb's feasibility-first rule, and the one velocity update.

An objective is a function ``evaluate(X) -> (f, sigma)`` with X of shape (n, d), f of shape (n,)
and sigma of shape (n, m), a particle being feasible where every sigma <= 0 (m may be 0).

The two searches built on it:

* :func:`workcycle.optimizer.search.paper_swarm.paper_pso`, the paper's search (spec §6) exactly;
* :func:`workcycle.optimizer.search.restart_search.default_pso`, the product's search: independent
  runs of a feasibility-first swarm, each followed by a CMA-ES polish
  (:mod:`workcycle.optimizer.search.cma_polish`).

Both take a ``numpy.random.Generator``, return their full history and stop for a stated reason.
"""

from __future__ import annotations

import dataclasses
import enum
from collections.abc import Callable

import numpy as np

from workcycle.optimizer.base.errors import InputError

__all__ = [
    "IterLog",
    "Objective",
    "PSOResult",
    "Status",
    "best_of",
    "better",
    "check_box",
    "spread",
    "velocity_step",
    "violation",
]

#: A batched objective: (n, d) positions -> ((n,) f, (n, m) sigma), feasible where sigma <= 0.
Objective = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]


class Status(enum.Enum):
    """Why a search stopped."""

    ITERATIONS = "reached the iteration limit"
    EVALUATIONS = "reached the evaluation budget"
    STAGNATION = "the best point stopped improving"
    CONFIRMED = "an independent run found the best point's basin again"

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
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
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


def violation(sigma: np.ndarray, scale: np.ndarray | None = None) -> np.ndarray:
    """(...,) total violation Σ_k max(σ_k / scale_k, 0) of (..., m) constraint values."""
    s = sigma if scale is None else sigma / scale
    return np.sum(np.maximum(s, 0.0), axis=-1)


def better(f_a, v_a, f_b, v_b) -> np.ndarray:
    """Deb's feasibility-first rule: True where (f_a, v_a) beats (f_b, v_b): less violation
    wins, and equal violation (both feasible, in particular) compares f.

    Args:
      f_a, f_b: (n,) objective values.  v_a, v_b: (n,) total violations (0 when feasible).
    """
    return (v_a < v_b) | ((v_a == v_b) & (f_a < f_b))


def best_of(f, v) -> int:
    """Index of the best of (n,) points by Deb's rule, f their objective and v their total
    violation (ties: the first)."""
    return int(np.lexsort((f, v))[0])


def spread(x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> float:
    """Mean over dimensions of the (n, d) population's standard deviation, as a fraction of
    the box's width per dimension (a flat dimension counts its deviation as is)."""
    width = np.where(hi > lo, hi - lo, 1.0)
    return float(np.mean(np.std(x, axis=0) / width))


def check_box(lo, hi) -> tuple[np.ndarray, np.ndarray]:
    """The search box as two (d,) float arrays; InputError "bounds" unless finite lo <= hi."""
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    if lo.ndim != 1 or lo.shape != hi.shape:
        raise InputError("bounds", f"lo and hi must be 1-D of one length, got {lo.shape} and {hi.shape}")
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(lo <= hi)):
        raise InputError("bounds", "need finite lo <= hi")
    return lo, hi


def velocity_step(vel: np.ndarray, x: np.ndarray, p_best: np.ndarray, guide: np.ndarray,
                  rng: np.random.Generator, chi: float, inertia: float, c1: float, c2: float,
                  vmax: np.ndarray) -> np.ndarray:
    """The next velocities of a swarm, eqs. (7), (8): the constriction form with inertia,

        v ← clip(χ·(w·v + c1·r1·(p − x) + c2·r2·(g − x)), −V_max, V_max),

    with r1, r2 uniform in [0, 1), drawn fresh per particle and per dimension (r1 first).

    Args:
      vel, x, p_best: (n, d) velocities, positions and personal bests.
      guide: (n, d) or (d,) each particle's guide g (the global or a neighbourhood best).
      rng: the source of r1, r2.
      chi, inertia, c1, c2: χ, w, c1, c2.
      vmax: (d,) V_max.
    Returns:
      (n, d) the new velocities.
    """
    r1 = rng.random(x.shape)
    r2 = rng.random(x.shape)
    vel = chi * (inertia * vel + c1 * r1 * (p_best - x) + c2 * r2 * (guide - x))
    return np.clip(vel, -vmax, vmax)
