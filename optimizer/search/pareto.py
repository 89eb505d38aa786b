"""The cost-time trade-off of `workcycle pareto`: the sweep of the cycle-time cap and the front.

The front is found by sweeping the cycle-time cap t^(k) (eq. 11) and optimising each cap with the
default search (:func:`workcycle.optimizer.search.optimize.optimize`). The decision vector x is opaque here: it has
whatever length ``Problem.dim`` gives (2n, or 4n with a free profile shape).

**Sweep range.** The caps are ``points`` values spread evenly over [t_lo, t_hi]:

* t_lo = (1 + :data:`LOW_MARGIN`)·t_fast, where t_fast = max_i ``Problem.fastest_motion()`` is the
  shortest cycle the velocity limits allow (the slowest joint at its velocity limit from t = 0,
  with the shortest profile shape allowed). Exactly at t_fast only that one motion of the slowest
  joint is admissible; a little above it the search has room to work.
* t_hi = (1 + :data:`HIGH_MARGIN`)·t*, at most the scenario's own cap, where t* is the cycle time
  of the optimum under the scenario's cap (one more search, the *anchor*, with the scenario's full
  budget). When the scenario's cap does not bind, that optimum is the unconstrained one: every cap
  >= t* admits it, so the front cannot extend beyond t*. The caps a little above t* check that
  nothing cheaper appears once the cap stops binding.

The caps are searched from the longest down. Feasible sets shrink with the cap, so once
:data:`STOP_AFTER_INFEASIBLE` consecutive caps give no feasible cycle, the shorter caps are
skipped (and reported as skipped).

**The front.** A cycle found under a shorter cap is admissible under every longer one, and a cycle
found under any cap is admissible under every cap >= its own t_k. So every feasible cycle found by
any search (the anchor included) is a candidate for every cap, and the best cycle admissible under
a cap is the cheapest candidate that is feasible when evaluated under that cap. The front is the set
of candidates that no other candidate beats in both t_k and f: exactly the non-dominated set (a
cycle is dropped only when another is at least as short and as cheap, and strictly one of them;
of exact copies one is kept). Along the front, t_k increases and f strictly decreases, and its
last point is the cheapest cycle any search found. Two searches that end on nearly the same
cap-bound motion give two neighbouring points close together, whose slope is then mostly the
searches' noise. :mod:`workcycle.sim.jobs.pareto` replays every point on it in MuJoCo
and writes the run folder.

Units: caps and cycle times [s]; f [N²·m²·s]; df/dt_k [N²·m²]; torques [N·m].
"""

from __future__ import annotations

import dataclasses
import time
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # annotations only: the front's constants load without the kernels
    from workcycle.optimizer.problem.objective import Problem
    from workcycle.optimizer.scenario.loader import Scenario

__all__ = ["POINTS", "LOW_MARGIN", "HIGH_MARGIN", "POINT_EVALUATIONS", "STOP_AFTER_INFEASIBLE",
           "Found", "SweepCap", "shortest_cycle", "sweep_range",
           "pareto_front", "at_cap", "sweep", "slopes"]

#: Default number of caps swept (--points).
POINTS = 12
#: The lowest cap is this fraction above the shortest cycle the velocity limits allow.
LOW_MARGIN = 0.02
#: The highest cap is this fraction above the cycle time of the optimum under the scenario's cap.
HIGH_MARGIN = 0.05
#: Evaluation budget of the search at each swept cap (the anchor gets the scenario's budget).
#: Measured on assets/free_shape.toml, seeds 1-4, against the best front pooled over 16 sweeps:
#: 12 caps at 8 000 evaluations are on average 2.3 % (worst seed 2.9 %) above it and take 8.3 s;
#: 8 caps at the full 37 500 are 1.4 % (2.2 %) above it and take 22 s, and cover less of the
#: short end. More caps help the front more than more evaluations per cap.
POINT_EVALUATIONS = 8_000
#: After this many consecutive caps (from the longest down) without a feasible cycle, the shorter
#: caps are skipped.
STOP_AFTER_INFEASIBLE = 2
#: Each cap's search starts from this many of the cheapest cycles found for the longer caps
#: (besides its own seeds): a cycle found for one cap is a good start for its neighbour.
WARM_STARTS = 5

@dataclasses.dataclass(frozen=True)
class Found:
    """The result of one search.

    Attributes:
      cap: the cycle-time cap searched [s].
      x: (d,) the best decision vector found (d = Problem.dim).
      f: its cost [N²·m²·s].  cycle_time: its t_k [s].
      peak_torque: (n,) its peak |M_i| over the cycle, continuous-time [N·m].
      feasible: every constraint holds under the cap.  violation: Σ max(σ_k, 0) (0 if feasible).
      evaluations: objective evaluations used.  elapsed: wall time of the search [s].
      anchor: True for the search under the scenario's own cap.
    """

    cap: float
    x: np.ndarray
    f: float
    cycle_time: float
    peak_torque: np.ndarray
    feasible: bool
    violation: float
    evaluations: int
    elapsed: float
    anchor: bool = False


@dataclasses.dataclass(frozen=True)
class SweepCap:
    """One cap of the sweep.

    Attributes:
      cap: t^(k) [s].
      found: the search's result, or None when the cap was skipped.
      best: index into the front of the cheapest front point admissible under this cap, or None.
      best_f: its f [N²·m²·s], or None.
    """

    cap: float
    found: Found | None
    best: int | None
    best_f: float | None

    def row(self) -> dict:
        fd = self.found
        return {
            "cap": self.cap, "searched": fd is not None,
            "search": None if fd is None else {
                "x": fd.x, "f": fd.f, "cycle_time": fd.cycle_time, "peak_torque": fd.peak_torque,
                "feasible": fd.feasible, "violation": fd.violation, "evaluations": fd.evaluations,
                "elapsed_s": fd.elapsed, "anchor": fd.anchor},
            "best_front_point": self.best, "best_f": self.best_f,
        }






# -- the sweep --------------------------------------------------------------------------------
def shortest_cycle(problem: Problem) -> float:
    """The shortest cycle the velocity limits allow [s]: the slowest joint's fastest motion."""
    return float(np.max(problem.fastest_motion()))


def sweep_range(problem: Problem, optimum_cycle_time: float | None) -> tuple[float, float]:
    """(t_lo, t_hi) [s], the lowest and highest cap swept (see the module docstring).

    Args:
      problem: the scenario's problem; its cycle_cap bounds t_hi.
      optimum_cycle_time: t_k of the optimum under the scenario's cap [s], None if that search
        found no feasible cycle (t_hi is then the scenario's cap).
    """
    t_fast = shortest_cycle(problem)
    cap = float(problem.cycle_cap)
    hi = cap if optimum_cycle_time is None else min((1.0 + HIGH_MARGIN) * optimum_cycle_time, cap)
    # keep t_lo below t_hi even when the cap leaves almost no room above t_fast
    lo = min((1.0 + LOW_MARGIN) * t_fast, t_fast + 0.5 * (hi - t_fast))
    return lo, hi


def pareto_front(cycle_time, f) -> np.ndarray:
    """Indices of the non-dominated cycles, in increasing t_k.

    A cycle is dominated when another is no longer and no costlier, and strictly shorter or
    cheaper; of cycles equal in both, the first is kept.

    Args:
      cycle_time: (n,) t_k of feasible cycles [s].  f: (n,) their costs [N²·m²·s].
    Returns:
      (m,) indices; along them t_k increases and f strictly decreases.
    """
    t = np.asarray(cycle_time, dtype=float)
    f = np.asarray(f, dtype=float)
    keep: list[int] = []
    for i in np.lexsort((f, t)):  # by t_k, ties by f: a cycle is kept if cheaper than every shorter one
        if not keep or f[i] < f[keep[-1]]:
            keep.append(int(i))
    return np.array(keep, dtype=int)


def at_cap(problem: Problem, cap: float) -> Problem:
    return dataclasses.replace(problem, cycle_cap=float(cap))


def _search(problem: Problem, cap: float, rng, search, max_evaluations, anchor=False,
            init=None) -> Found:
    from workcycle.optimizer.search.optimize import optimize

    pr = at_cap(problem, cap)
    t0 = time.perf_counter()
    res = optimize(pr, rng, "default", max_evaluations=max_evaluations, search=search, init=init)
    elapsed = time.perf_counter() - t0
    ev = pr.evaluate(res.x, refine="all")
    return Found(cap=float(cap), x=np.array(res.x, dtype=float), f=float(ev.f[0]),
                 cycle_time=float(ev.cycle_time[0]), peak_torque=ev.peak_torque[0].copy(),
                 feasible=bool(ev.feasible[0]), violation=float(ev.violation[0]),
                 evaluations=int(res.evaluations), elapsed=elapsed, anchor=anchor)


def sweep(sc: Scenario, seed: int, points: int = POINTS, point_evaluations: int = POINT_EVALUATIONS,
          log=None) -> tuple[Found, list[SweepCap], list[Found]]:
    """Search the anchor and every cap of the sweep, and build the front (not yet validated).

    Args:
      sc: the scenario.  seed: numpy.random.default_rng(seed) is spawned into one generator for
        the anchor and one per cap. Each cap's search also starts from the cheapest cycles of
        the longer caps, so its result depends on theirs.
      points: number of caps, >= 2.
      point_evaluations: budget of each cap's search (at most the scenario's).
      log: called with a line of text after each search, or None.
    Returns:
      (anchor, sweep caps in increasing order, front cycles in increasing t_k).
    """
    if points < 2:
        raise ValueError(f"--points: must be >= 2, got {points}")
    pr = sc.problem
    rngs = np.random.default_rng(seed).spawn(points + 1)
    anchor = _search(pr, pr.cycle_cap, rngs[0], sc.search, None, anchor=True)
    if log:
        log(_found_line("anchor", anchor))
    lo, hi = sweep_range(pr, anchor.cycle_time if anchor.feasible else None)
    caps = np.linspace(lo, hi, points)
    budget = min(point_evaluations, sc.search.max_evaluations)
    found: list[Found | None] = [None] * points
    misses = 0
    for k in range(points - 1, -1, -1):  # longest cap first
        if misses >= STOP_AFTER_INFEASIBLE:
            break
        if caps[k] == pr.cycle_cap:  # the anchor already searched this cap
            found[k] = anchor
        else:
            # warm start from the cheapest cycles found for the longer caps
            done = sorted((fd for fd in [anchor] + found if fd is not None and fd.feasible),
                          key=lambda fd: fd.f)[:WARM_STARTS]
            found[k] = _search(pr, caps[k], rngs[k + 1], sc.search, budget,
                               init=np.array([fd.x for fd in done]) if done else None)
            if log:
                log(_found_line(f"cap {k + 1}/{points}", found[k]))
        misses = 0 if found[k].feasible else misses + 1

    pool = [anchor] + [fd for fd in found if fd is not None and fd is not anchor]
    pool = [fd for fd in pool if fd.feasible]
    keep = pareto_front([fd.cycle_time for fd in pool], [fd.f for fd in pool])
    front = [pool[i] for i in keep]
    rows = []
    if front:
        xs = np.array([fd.x for fd in front])
        fs = np.array([fd.f for fd in front])
    for k, cap in enumerate(caps):
        best = None
        if front:
            # admissible: feasible when evaluated under this cap (not assumed from t_k <= cap)
            ok = at_cap(pr, cap).evaluate(xs, refine="all").feasible
            if ok.any():
                best = int(np.flatnonzero(ok)[np.argmin(fs[ok])])
        rows.append(SweepCap(float(cap), found[k], best, None if best is None else float(fs[best])))
    return anchor, rows, front


def _found_line(label: str, fd: Found) -> str:
    what = (f"f {fd.f:.2f} at t_k {fd.cycle_time:.4f} s" if fd.feasible
            else f"no feasible cycle (violation {fd.violation:.3g})")
    return f"{label}: cap {fd.cap:.4f} s: {what} ({fd.evaluations} evaluations, {fd.elapsed:.2f} s)"




def slopes(front) -> list[dict]:
    """df/dt_k between neighbouring front points.

    Args:
      front: FrontPoint (or Found) objects in increasing t_k.
    Returns:
      One dict per pair: ``between`` [i, i + 1] (front indices), ``cycle_time`` [t_i, t_i+1] [s],
      ``df`` [N²·m²·s], ``dt`` [s] and ``df_dt`` [N²·m²] (negative: a longer cycle is cheaper).
    """
    out = []
    for i, (a, b) in enumerate(zip(front[:-1], front[1:], strict=True)):
        dt = b.cycle_time - a.cycle_time
        out.append({"between": [i, i + 1], "cycle_time": [a.cycle_time, b.cycle_time],
                    "df": b.f - a.f, "dt": dt, "df_dt": (b.f - a.f) / dt})
    return out
