"""`workcycle run` with a stated uncertainty: the cheapest robust candidate that passes the
nominal plant and every replayed plant of the box, and what robustness costs.

The plants are those of :func:`workcycle.sim.analysis.robustness.box_plants` (every vertex of the box and
``uncertainty.plants`` seeded random ones), judged as perturbed plants. For comparison the report
gives the nominal optimum (the same search without the box) replayed on the same plants, and
the cheapest uniform ``torque_reserve`` whose nominal optimum passes them all, found by
bisection with shorter searches (:data:`RESERVE_PROBES` of them, each RESERVE_BUDGET of the
budget).
"""

from __future__ import annotations

import dataclasses

from workcycle.optimizer.arm.uncertainty import Uncertainty
from workcycle.optimizer.scenario.loader import Scenario
from workcycle.sim.analysis.robustness import RobustnessReport, robustness
from workcycle.sim.jobs.commands import run_search

__all__ = ["RESERVE_BUDGET", "RESERVE_HIGH", "RESERVE_PROBES", "choose_robust", "nominal_scenario",
           "robust_comparison"]

#: Bisection probes of the uniform reserve, its upper end (a fraction of each limit), and the
#: fraction of search.max_evaluations each probe's search gets: the reserve is then known to
#: RESERVE_HIGH / 2**RESERVE_PROBES (0.8 % of the limits).
RESERVE_PROBES = 5
RESERVE_HIGH = 0.25
RESERVE_BUDGET = 0.25


def nominal_scenario(sc: Scenario, reserve: float | None = None) -> Scenario:
    """The scenario without its box (and with another torque_reserve, where given)."""
    pr = dataclasses.replace(sc.problem, uncertainty=Uncertainty.none(sc.problem.n),
                             torque_reserve=sc.problem.torque_reserve if reserve is None else reserve)
    return dataclasses.replace(sc, problem=pr)


def choose_robust(sc: Scenario, candidates, seed: int) -> tuple[object | None, RobustnessReport | None]:
    """The cheapest candidate that passed the nominal replay and passes every plant of the box,
    and its robustness report (or, if none passes, the report of the cheapest tried)."""
    first = None
    for c in sorted((c for c in candidates if c.passed), key=lambda c: c.f):
        rb = robustness(sc, c.x, seed=seed)
        first = first or rb
        if rb.passed == rb.plants:
            return c, rb
    return None, first


def _summary(x, f: float, cycle_time: float, rb: RobustnessReport) -> dict:
    return {"x": x, "f": f, "cycle_time": cycle_time, "plants": rb.plants, "plants_passed": rb.passed,
            "vertices": rb.vertices, "vertices_passed": rb.vertices_passed, "first_failures": rb.first_failures}


def robust_comparison(sc: Scenario, seed: int, algorithm: str, robust: dict | None) -> dict:
    """The nominal optimum on the box's plants, the price of robustness, and the cheapest
    uniform reserve that passes the same plants (see the module docstring)."""
    nominal = nominal_scenario(sc)
    res, _ = run_search(nominal, seed, algorithm)
    ev = nominal.problem.evaluate(res.x, refine="all")
    rb = robustness(sc, res.x, seed=seed)
    out = {"nominal": _summary(res.x, float(ev.f[0]), float(ev.cycle_time[0]), rb)}
    if robust is not None:
        out["price"] = {"df": robust["f"] - out["nominal"]["f"],
                        "dcycle_time": robust["cycle_time"] - out["nominal"]["cycle_time"]}
    lo, hi, best = 0.0, RESERVE_HIGH, None
    budget = max(100, int(sc.search.max_evaluations * RESERVE_BUDGET))
    for _ in range(RESERVE_PROBES):
        mid = 0.5 * (lo + hi)
        probe = nominal_scenario(sc, mid)
        probe = dataclasses.replace(probe, search=dataclasses.replace(probe.search, max_evaluations=budget))
        r, _ = run_search(probe, seed, algorithm)
        e = probe.problem.evaluate(r.x, refine="all")
        prb = robustness(sc, r.x, seed=seed) if bool(e.feasible[0]) else None
        if prb is not None and prb.passed == prb.plants:
            hi, best = mid, _summary(r.x, float(e.f[0]), float(e.cycle_time[0]), prb)
        else:
            lo = mid
    out["reserve"] = {"torque_reserve": hi if best else None, "searched": [0.0, RESERVE_HIGH],
                      "probes": RESERVE_PROBES, "budget": budget, "optimum": best}
    return out
