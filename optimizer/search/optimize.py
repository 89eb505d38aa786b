"""The work-cycle search: a Problem and scenario search settings in, a PSOResult out.

The paper's search runs on x itself; the default search runs on z = (v, u, [shape]) with the
start times as fractions u of their slack (:func:`slack_map`), so that the search box holds the
velocity, start-time and cycle-time constraints.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.config.schema import defaults
from workcycle.optimizer.config.settings import SearchSettings
from workcycle.optimizer.motion.profile import velocity_for_duration
from workcycle.optimizer.problem.cycle import CycleProblem
from workcycle.optimizer.problem.objective import Problem
from workcycle.optimizer.problem.spline_problem import SplineProblem
from workcycle.optimizer.search.paper_swarm import PaperSettings, paper_pso
from workcycle.optimizer.search.restart_search import (
    FREE_SHAPE_PARTICLES,
    FREE_SHAPE_RUN_EVALUATIONS,
    DefaultSettings,
    default_pso,
)
from workcycle.optimizer.search.spline_search import spline_search
from workcycle.optimizer.search.swarm import PSOResult

__all__ = [
    "ALGORITHMS",
    "optimize",
    "search_box",
    "slack_map",
    "slack_unmap",
    "synchronised_seeds",
    "violation_scale",
]

ALGORITHMS = ("default", "paper")

#: The scenario fields that the swarms' settings come from, by the settings' names: an
#: InputError about one of these settings names the scenario field.
_SCENARIO_FIELDS = {"max_evaluations": "search.max_evaluations"}



def violation_scale(problem: Problem) -> np.ndarray:
    """(m,) units that make the constraint values comparable: v_max for velocities, the cycle
    cap for times, M_max for torques, and for a free shape the bounds of t_a, t_z and the jerk
    limit (1 rad/s³ where there is none)."""
    cap = np.full(problem.n, problem.cycle_cap)
    out = [problem.v_max, problem.v_max, cap, cap, problem.torque_limit, cap]
    if problem.shape_free:
        jerk = np.where(np.isinf(problem.max_jerk), 1.0, problem.max_jerk)
        out += [problem.t_accel_max, problem.t_accel_max, problem.t_const_max, problem.t_const_max, jerk]
    return np.concatenate(out)


def search_box(problem: Problem) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of the default search's coordinates z = (v, u, [t_a, t_z]), u in [0, 1]."""
    lo, hi = problem.bounds()
    lo, hi = lo.copy(), hi.copy()
    n = problem.n
    lo[n:2 * n], hi[n:2 * n] = 0.0, 1.0
    return lo, hi


def _slack(problem: Problem, p: np.ndarray) -> np.ndarray:
    """(p, n) latest start of each joint for the velocities (and shape) of p [s], >= 0."""
    n = problem.n
    zero_t = p.copy()
    zero_t[:, n:2 * n] = 0.0
    return np.maximum(problem.timing(zero_t).t_max, 0.0)


def slack_map(problem: Problem):
    """The map z = (v, u, [t_a, t_z]) -> x with t_i = u_i·max(t_max,i, 0), for (n, d) arrays.

    t_max,i = t^(k) − duration_i (eq. 11), so every z in the search box keeps the velocity,
    start-time and cycle-time constraints: the swarm only has to deal with the torque limits,
    t_d > 0 and (free shape) the jerk.
    """

    def to_x(z):
        z = np.asarray(z, dtype=float)
        x = z.copy()
        n = problem.n
        x[:, n:2 * n] = z[:, n:2 * n] * _slack(problem, z)
        return x

    return to_x


def slack_unmap(problem: Problem):
    """The inverse of slack_map, for (n, d) decision vectors x: u_i = t_i / slack_i, clipped
    into [0, 1] (a start time beyond the slack of this problem's cap maps to its latest)."""

    def to_z(x):
        x = np.asarray(x, dtype=float)
        slack = _slack(problem, x)
        z = x.copy()
        n = problem.n
        with np.errstate(divide="ignore", invalid="ignore"):
            z[:, n:2 * n] = np.where(slack > 0, np.clip(x[:, n:2 * n] / slack, 0.0, 1.0), 0.0)
        return z

    return to_z


def synchronised_seeds(problem: Problem, n: int) -> np.ndarray:
    """(n, d) points z of synchronised motions: every joint starts at 0 and ends at T, for n
    cycle times T spread between the shortest the velocity limits allow and the cap, with the
    problem's nominal shape (clipped into its bounds when the shape is free)."""
    lo, hi = search_box(problem)
    nj = problem.n
    ta, tz = problem.t_accel, problem.t_const
    if problem.shape_free:
        ta = np.clip(ta, lo[2 * nj:3 * nj], hi[2 * nj:3 * nj])
        tz = np.clip(tz, lo[3 * nj:4 * nj], hi[3 * nj:4 * nj])
    t_min = float(np.max(problem.fastest_motion()))
    ts = np.linspace(t_min, problem.cycle_cap, n + 2)[1:-1]
    z = np.zeros((n, problem.dim))
    for j, m in enumerate(problem.models):
        z[:, j] = velocity_for_duration(int(m), abs(problem.path[j]), ts, ta[j], tz[j])
    z[:, :nj] = np.clip(z[:, :nj], lo[:nj], hi[:nj])
    if problem.shape_free:
        z[:, 2 * nj:3 * nj], z[:, 3 * nj:4 * nj] = ta, tz
    return z


def optimize(problem: Problem, rng: np.random.Generator, algorithm: str = "default",
             particles: int | None = None, iterations: int | None = None,
             max_evaluations: int | None = None, search=None, callback=None,
             init=None) -> PSOResult:
    """Search the decision vector x = (v1..vn, t1..tn[, t_a1..n, t_z1..n]) of a cycle.

    Args:
      problem: the cycle.
      rng: the only source of randomness (numpy.random.default_rng(seed)).
      algorithm: "default" or "paper".
      particles, iterations, max_evaluations: override the settings.
      search: the scenario's SearchSettings; the schema's defaults when None.
      callback: called with every IterLog as it is made.
      init: optional (k, d) decision vectors to start from (e.g. a solution of a neighbouring
        problem): the default search seeds them, after its synchronised motions, into the first
        swarm of every run; the paper's search puts them in place of its first k particles.
    Returns:
      The PSOResult, with x and the history's best_x as decision vectors x.
    Raises:
      InputError: an unknown algorithm, or a budget too small for the swarm (field
        "search.max_evaluations").
    """
    if algorithm not in ALGORITHMS:
        raise InputError("algorithm", f"expected one of {', '.join(ALGORITHMS)}, got {algorithm!r}")
    given = {"particles": particles, "iterations": iterations, "max_evaluations": max_evaluations}
    over = {k: v for k, v in given.items() if v is not None}
    search = SearchSettings(**defaults("search")) if search is None else search
    try:
        if isinstance(problem, SplineProblem):  # its own search: the swarm, then the gradient polish
            if algorithm == "paper":
                raise InputError("algorithm", "the paper's search moves velocity profiles; a spline's is 'default'")
            return spline_search(problem, rng, over.pop("max_evaluations", search.max_evaluations),
                                 callback, init, over)
        if algorithm == "paper" and isinstance(problem, CycleProblem):
            raise InputError("algorithm", "the paper's search is for a single move; a cycle's is 'default'")
        if algorithm == "paper":
            return _paper_search(problem, rng, search, over, callback, init)
        return _default_search(problem, rng, search, over, callback, init)
    except InputError as e:
        if e.field in _SCENARIO_FIELDS:
            raise InputError(_SCENARIO_FIELDS[e.field], e.reason) from None
        raise


def _paper_search(problem: Problem, rng, search: SearchSettings, over: dict, callback,
                  init) -> PSOResult:
    """The paper's swarm on x, with the scenario's settings and the overrides ``over``."""
    lo, hi = problem.bounds()

    def evaluate(x):
        ev = problem.evaluate(x)
        return ev.f, ev.sigma

    n = problem.n
    step = ((search.step_velocity,) * n + (search.step_time,) * n
            + tuple((hi[2 * n:] - lo[2 * n:]) / 10.0))
    s = PaperSettings(particles=search.particles, iterations=search.iterations,
                      max_evaluations=search.max_evaluations, chi=search.chi,
                      inertia=search.inertia, c1=search.c1, c2=search.c2, step=step,
                      topology=search.topology, alpha=search.alpha)
    s = dataclasses.replace(s, **over)
    start = None
    if init is not None:
        start = rng.uniform(lo, hi, (s.particles, lo.size))
        k = min(len(init), s.particles)
        start[:k] = np.asarray(init, dtype=float)[:k]
    return paper_pso(evaluate, lo, hi, rng, s, init=start, callback=callback)


def _coordinates(problem):
    """The default search's coordinates z of a problem: the map z -> x and back, the search box,
    the constraints' units and the synchronised seeds. A cycle's are its moves', side by side
    (its last constraint, the cycle's time, in units of its cap)."""
    if not isinstance(problem, CycleProblem):
        return (slack_map(problem), slack_unmap(problem), *search_box(problem), violation_scale(problem),
                synchronised_seeds(problem, 10))
    parts = [_coordinates(p) for p in problem.moves]
    slices = problem.slices

    def joined(k):
        return lambda a: np.concatenate([c[k](a[:, s]) for c, s in zip(parts, slices, strict=True)], axis=1)

    return (joined(0), joined(1), np.concatenate([c[2] for c in parts]), np.concatenate([c[3] for c in parts]),
            np.concatenate([c[4] for c in parts] + [[problem.cycle_cap]]),
            np.concatenate([c[5] for c in parts], axis=1))


def _default_search(problem: Problem, rng, search: SearchSettings, over: dict, callback,
                    init) -> PSOResult:
    """The default search on z = (v, u, [shape]) (see slack_map), the result in x."""
    to_x, to_z, lo, hi, scale, seeds = _coordinates(problem)

    def evaluate_z(z):
        ev = problem.evaluate(to_x(z))
        return ev.f, ev.sigma

    s = DefaultSettings(max_evaluations=search.max_evaluations,
                        violation_scale=tuple(scale))
    if problem.shape_free:
        s = dataclasses.replace(s, particles=FREE_SHAPE_PARTICLES,
                                run_evaluations=FREE_SHAPE_RUN_EVALUATIONS)

    last = {}  # the best point mapped once, not at every entry that repeats it

    def in_x(h):
        key = h.best_x.tobytes()
        if key not in last:
            last.clear()
            last[key] = to_x(h.best_x[None, :])[0]
        return dataclasses.replace(h, best_x=last[key].copy())

    cb = None if callback is None else (lambda h: callback(in_x(h)))
    if init is not None:
        seeds = np.concatenate([seeds, to_z(np.atleast_2d(init))])
    r = default_pso(evaluate_z, lo, hi, rng, dataclasses.replace(s, **over), init=seeds,
                    callback=cb)
    xs = to_x(np.array([h.best_x for h in r.history]))
    hist = tuple(dataclasses.replace(h, best_x=xh) for h, xh in zip(r.history, xs, strict=True))
    return dataclasses.replace(r, x=to_x(r.x[None, :])[0], history=hist)
