"""The spline's search: the default swarm for the global structure, then the gradient polish.

The swarm (workcycle.optimizer.search.restart_search, Deb's feasibility-first rules) runs on x
itself, in the spline's box, seeded with straight-line motions from A to B at several durations.
Its best point is then polished by SLSQP with exact derivatives
(:mod:`workcycle.optimizer.search.spline_polish`), which brings it to a local optimum of the
spline's problem; the polished point is the last entry of the history ("polish"), and the search's
result when it is feasible and no costlier. An arm or a box of plants the polish cannot
differentiate (a general chain, an [uncertainty] box) keeps the swarm's result.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.motion import spline
from workcycle.optimizer.search.restart_search import DefaultSettings, default_pso
from workcycle.optimizer.search.spline_polish import polish
from workcycle.optimizer.search.swarm import IterLog, PSOResult, violation

__all__ = ["SPLINE_PARTICLES", "spline_search", "spline_seeds", "spline_violation_scale"]

#: Swarm size of the spline's search (x of n·K + 1 entries).
SPLINE_PARTICLES = 20
#: Durations of the straight-line seeds, as fractions of the way from T_min to the cap.
_SEED_FRACTIONS = (0.1, 0.25, 0.45, 0.7, 1.0)


def spline_violation_scale(problem) -> np.ndarray:
    """(m,) units of the spline's constraints: M_max, v_max, the joints' box widths, the jerk
    limit (1 rad/s³ where there is none) and the cap."""
    lo, hi = problem.joint_box
    jerk = np.where(np.isinf(problem.max_jerk), 1.0, problem.max_jerk)
    return np.concatenate([problem.torque_limit, problem.v_max, np.where(hi > lo, hi - lo, 1.0), jerk,
                           [problem.cycle_cap, problem.cycle_cap]])


def spline_seeds(problem) -> np.ndarray:
    """(k, d) straight-line motions from A to B (control points on the line) of several durations."""
    line = spline.straight_line(problem.q_start, problem.q_end, problem.knots)
    t_lo, cap = problem.t_min(), problem.cycle_cap
    return np.array([np.concatenate([line, [t_lo + a * (cap - t_lo)]]) for a in _SEED_FRACTIONS])


def spline_search(problem, rng: np.random.Generator, max_evaluations: int, callback=None, init=None,
                  over: dict | None = None) -> PSOResult:
    """Swarm, then polish, on the spline's x; returns the PSOResult (x in the spline's layout).

    Args:
      problem: a SplineProblem.  rng: the only source of randomness.
      max_evaluations: the swarm's budget (the scenario's search.max_evaluations).
      callback: called with every IterLog.  init: optional (k, d) points seeded into the swarm.
      over: overrides of the swarm's DefaultSettings (particles, iterations, max_evaluations).
    """
    lo, hi = problem.bounds()

    def evaluate(x):
        ev = problem.evaluate(x)
        return ev.f, ev.sigma

    scale = spline_violation_scale(problem)
    s = DefaultSettings(particles=SPLINE_PARTICLES, max_evaluations=max_evaluations,
                        run_evaluations=max_evaluations, swarm_fraction=1.0, violation_scale=tuple(scale))
    s = dataclasses.replace(s, **(over or {}))
    seeds = spline_seeds(problem)
    if init is not None:
        seeds = np.concatenate([seeds, np.clip(np.atleast_2d(init), lo, hi)])
    r = default_pso(evaluate, lo, hi, rng, s, init=seeds, callback=callback)
    try:
        x, spent = polish(problem, r.x)
    except InputError:  # an arm or box the polish cannot differentiate: the swarm's result stands
        return r
    ev = problem.evaluate(x)
    if not (ev.feasible[0] and (not r.feasible or ev.f[0] <= r.f)):
        return r
    viol = float(violation(ev.sigma)[0])
    entry = IterLog(r.iterations + 1, r.evaluations + spent, float(ev.f[0]), x.copy(), viol == 0.0, viol,
                    0.0, 0.0, "polish")
    if callback is not None:
        callback(entry)
    return dataclasses.replace(r, x=x, f=float(ev.f[0]), sigma=ev.sigma[0], feasible=True,
                               evaluations=r.evaluations + spent, iterations=r.iterations + 1,
                               history=(*r.history, entry))
