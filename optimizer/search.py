"""The work-cycle search: a Problem and scenario search settings in, a PSOResult out."""

from __future__ import annotations

import dataclasses

import numpy as np

from .objective import Problem
from .pso import DefaultSettings, PaperSettings, PSOResult, default_pso, paper_pso

__all__ = ["optimize", "violation_scale", "ALGORITHMS"]

ALGORITHMS = ("default", "paper")


def violation_scale(problem: Problem) -> np.ndarray:
    """(18,) units that make the constraint values comparable: v_max for velocities, the cycle
    cap for times and M_max for torques."""
    cap = np.full(3, problem.cycle_cap)
    return np.concatenate([problem.v_max, problem.v_max, cap, cap, problem.torque_limit, cap])


def optimize(problem: Problem, rng: np.random.Generator, algorithm: str = "default",
             particles: int | None = None, iterations: int | None = None,
             max_evaluations: int | None = None, search=None, callback=None) -> PSOResult:
    """Search the decision vector x = (v1, v2, v3, t1, t2, t3) of a work cycle.

    Args:
      problem: the cycle.
      rng: the only source of randomness (numpy.random.default_rng(seed)).
      algorithm: "default" or "paper".
      particles, iterations, max_evaluations: override the settings.
      search: optimizer.scenario.SearchSettings; the paper's values when None.
      callback: called with every IterLog as it is made.
    Returns:
      The PSOResult, with x and the history's best_x as decision vectors x.
    """
    if algorithm not in ALGORITHMS:
        raise ValueError(f"algorithm: expected one of {', '.join(ALGORITHMS)}, got {algorithm!r}")
    lo, hi = problem.bounds()

    def evaluate(x):
        ev = problem.evaluate(x)
        return ev.f, ev.sigma

    if algorithm == "paper":
        s = PaperSettings()
        if search is not None:
            s = PaperSettings(particles=search.particles, iterations=search.iterations,
                              max_evaluations=search.max_evaluations, chi=search.chi,
                              inertia=search.inertia, c1=search.c1, c2=search.c2,
                              step=(search.step_velocity,) * 3 + (search.step_time,) * 3,
                              topology=search.topology, alpha=search.alpha)
        else:
            s = dataclasses.replace(s, step=(0.1, 0.1, 0.1, 0.5, 0.5, 0.5))
        over = {k: v for k, v in dict(particles=particles, iterations=iterations,
                                      max_evaluations=max_evaluations).items() if v is not None}
        return paper_pso(evaluate, lo, hi, rng, dataclasses.replace(s, **over), callback=callback)
    # The default search works in (v, u) with t_i = u_i·max(t_max,i(v), 0), u in [0, 1]: every
    # point of that box keeps the velocity, start-time and cycle-time constraints, so the swarm
    # only has to deal with the torque limits and t_d > 0.
    to_x = slack_map(problem)

    def evaluate_u(z):
        ev = problem.evaluate(to_x(z))
        return ev.f, ev.sigma

    lo = np.concatenate([lo[:3], np.zeros(3)])
    hi = np.concatenate([hi[:3], np.ones(3)])
    evaluate = evaluate_u
    s = DefaultSettings(violation_scale=tuple(violation_scale(problem)))
    if search is not None and search.max_evaluations is not None:
        s = dataclasses.replace(s, max_evaluations=min(search.max_evaluations, s.max_evaluations))
    over = {k: v for k, v in dict(particles=particles, iterations=iterations,
                                  max_evaluations=max_evaluations).items() if v is not None}

    def in_x(h):
        return dataclasses.replace(h, best_x=to_x(h.best_x[None, :])[0])

    cb = None if callback is None else (lambda h: callback(in_x(h)))
    r = default_pso(evaluate, lo, hi, rng, dataclasses.replace(s, **over),
                    init=synchronised_seeds(problem, 10), callback=cb)
    xs = to_x(np.array([h.best_x for h in r.history]))
    hist = tuple(dataclasses.replace(h, best_x=xh) for h, xh in zip(r.history, xs))
    return dataclasses.replace(r, x=to_x(r.x[None, :])[0], history=hist)


def synchronised_seeds(problem: Problem, n: int) -> np.ndarray:
    """(n, 6) points (v, u) of synchronised motions: every joint starts at 0 and ends at T, for
    n cycle times T spread between the shortest the velocity limits allow and the cap."""
    t1 = 2.0 * problem.t_accel + problem.t_const
    s = np.abs(problem.path)
    t_min = float(np.max(np.where(s > 0, s / problem.v_max + t1, 0.0)))
    ts = np.linspace(t_min, problem.cycle_cap, n + 2)[1:-1]
    v = np.where(s > 0, s / np.maximum(ts[:, None] - t1, 1e-9), problem.v_max)
    lo, hi = problem.bounds()
    v = np.clip(v, lo[:3], hi[:3])
    return np.concatenate([v, np.zeros((n, 3))], axis=1)


def slack_map(problem: Problem):
    """The map (v, u) -> x with t_i = u_i·max(t_max,i(v), 0), for (n, 6) arrays."""
    from .profile import timing

    def to_x(z):
        z = np.asarray(z, dtype=float)
        tm = timing(np.concatenate([z[:, :3], np.zeros_like(z[:, 3:])], axis=1), problem.path,
                    problem.t_accel, problem.t_const, problem.cycle_cap)
        slack = np.maximum(tm.t_max, 0.0)
        return np.concatenate([z[:, :3], z[:, 3:] * slack], axis=1)

    return to_x
