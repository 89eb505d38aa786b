"""`workcycle pareto`: the cost-time trade-off, proved point by point in MuJoCo.

The front is found by sweeping the cycle-time cap t^(k) (eq. 11) and optimising each cap with the
default search (:func:`workcycle.optimizer.search.optimize`). The decision vector x is opaque here: it has
whatever length ``Problem.dim`` gives (6, or 12 with a free profile shape).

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
of candidates that no other candidate beats in both t_k and f: sorted by t_k, a candidate is kept
only if it is cheaper than every shorter one by more than :data:`F_RESOLUTION` (relative), and
shorter than every cheaper one by at least :data:`T_RESOLUTION`. Along the front, t_k increases
and f strictly decreases. Every point on it is replayed in MuJoCo
(:func:`workcycle.sim.checks.validate`, under its own cap) and its verdict reported.

**Run folder.** ``<out>/<UTC timestamp>-<scenario>-pareto-s<seed>/``, assembled under a temporary
name and renamed when complete (:mod:`workcycle.sim.pipeline`'s helpers), never overwriting:

* ``scenario.toml``: the fully resolved scenario.
* ``front.json``: the front (each point: cap, x, f, cycle_time, peak_torque, feasible, validation
  verdict, reasons and report), the sweep, the slopes df/dt_k, seed, budgets, timings, versions.
* ``recording.rrd``: the front in Rerun, with a default blueprint (see :func:`write_recording`).
* ``front.png`` (with ``plots=True``, needs matplotlib): f against t_k with the verdicts, and the
  slope df/dt_k between neighbouring points.

Units: caps and cycle times [s]; f [N²·m²·s]; df/dt_k [N²·m²]; torques [N·m].
"""

from __future__ import annotations

import dataclasses
import math
import shutil
import sys
import time
from pathlib import Path

import numpy as np

from workcycle.optimizer.objective import Problem
from workcycle.optimizer.scenario import Scenario, to_toml

__all__ = ["POINTS", "LOW_MARGIN", "HIGH_MARGIN", "POINT_EVALUATIONS", "STOP_AFTER_INFEASIBLE",
           "F_RESOLUTION", "T_RESOLUTION", "FILES", "Found", "SweepCap", "FrontPoint", "ParetoResult",
           "shortest_cycle", "sweep_range", "pareto_front", "sweep", "run", "format_summary",
           "write_recording", "write_plot", "add_command"]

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
#: A longer cycle joins the front only if it is cheaper than every shorter one by more than this
#: fraction of f: about the spread of f between seeds at one cap, so the front holds no pairs of
#: near-copies whose slope would be noise.
F_RESOLUTION = 1e-3
#: A shorter cycle joins the front only if it is shorter than every cheaper one by at least this
#: much [s]: two integration steps of the paper's 5 ms, far below the spacing of the caps. Closer
#: pairs come from two searches that ended on the same cap-bound motion, and their slope is noise.
T_RESOLUTION = 0.01

FILES = {"scenario": "scenario.toml", "front": "front.json", "recording": "recording.rrd",
         "plot": "front.png"}


@dataclasses.dataclass(frozen=True)
class Found:
    """The result of one search.

    Attributes:
      cap: the cycle-time cap searched [s].
      x: (d,) the best decision vector found (d = Problem.dim).
      f: its cost [N²·m²·s].  cycle_time: its t_k [s].
      peak_torque: (3,) its peak |M_i| over the cycle, continuous-time [N·m].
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


@dataclasses.dataclass(frozen=True)
class FrontPoint:
    """A point of the front and its verdict in the MuJoCo replay.

    Attributes:
      index: position on the front (0 is the shortest cycle).
      cap: the cap whose search found it [s].
      x: (d,) decision vector.  f [N²·m²·s].  cycle_time: t_k [s].
      peak_torque: (3,) continuous-time peak |M_i| [N·m].  torque_limit: (3,) M_max [N·m].
      feasible: the analytic verdict under its cap.
      rms_torque: the weighted RMS torque sqrt(f / (t_k·Σw_i)) over the cycle [N·m].
      passed: the replay's verdict.  reasons: why it failed (empty when it passed).
      report: the ValidationReport (without the replay's arrays).
    """

    index: int
    cap: float
    x: np.ndarray
    f: float
    cycle_time: float
    peak_torque: np.ndarray
    torque_limit: np.ndarray
    feasible: bool
    rms_torque: float
    passed: bool
    reasons: tuple[str, ...]
    report: object

    def row(self) -> dict:
        return {"index": self.index, "cap": self.cap, "x": self.x, "f": self.f,
                "cycle_time": self.cycle_time, "peak_torque": self.peak_torque,
                "torque_limit": self.torque_limit, "feasible": self.feasible,
                "rms_torque": self.rms_torque, "passed": self.passed, "reasons": list(self.reasons)}


@dataclasses.dataclass(frozen=True)
class ParetoResult:
    """What `workcycle pareto` produced: the folder, the front, the sweep and front.json's
    document."""

    folder: Path
    front: tuple[FrontPoint, ...]
    sweep: tuple[SweepCap, ...]
    document: dict

    @property
    def passed(self) -> bool:
        """The front is not empty and every point on it passed validation."""
        return bool(self.front) and all(p.passed for p in self.front)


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


def pareto_front(cycle_time, f, resolution: float = F_RESOLUTION,
                 time_resolution: float = T_RESOLUTION) -> np.ndarray:
    """Indices of the non-dominated cycles, in increasing t_k.

    Args:
      cycle_time: (n,) t_k of feasible cycles [s].  f: (n,) their costs.
      resolution: a longer cycle is kept only if it is cheaper than every kept shorter one by
        more than this fraction of f.
      time_resolution: a cycle is kept only if it is shorter than every kept cheaper one by at
        least this much [s].
    Returns:
      (m,) indices; along them t_k increases and f strictly decreases.
    """
    t = np.asarray(cycle_time, dtype=float)
    f = np.asarray(f, dtype=float)
    keep: list[int] = []
    for i in np.lexsort((f, t)):  # by t_k, ties by f
        if not keep or f[i] < f[keep[-1]] - resolution * abs(f[keep[-1]]):
            keep.append(int(i))
    out: list[int] = []
    for i in reversed(keep):  # from the cheapest: drop cycles barely shorter than a cheaper one
        if not out or t[out[-1]] - t[i] >= time_resolution:
            out.append(i)
    return np.array(out[::-1], dtype=int)


def _at_cap(problem: Problem, cap: float) -> Problem:
    return dataclasses.replace(problem, cycle_cap=float(cap))


def _search(problem: Problem, cap: float, rng, search, max_evaluations, anchor=False,
            init=None) -> Found:
    from workcycle.optimizer.search import optimize

    pr = _at_cap(problem, cap)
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
            ok = _at_cap(pr, cap).evaluate(xs, refine="all").feasible
            if ok.any():
                best = int(np.flatnonzero(ok)[np.argmin(fs[ok])])
        rows.append(SweepCap(float(cap), found[k], best, None if best is None else float(fs[best])))
    return anchor, rows, front


def _found_line(label: str, fd: Found) -> str:
    what = (f"f {fd.f:.2f} at t_k {fd.cycle_time:.4f} s" if fd.feasible
            else f"no feasible cycle (violation {fd.violation:.3g})")
    return f"{label}: cap {fd.cap:.4f} s: {what} ({fd.evaluations} evaluations, {fd.elapsed:.2f} s)"


def _validate(sc: Scenario, front: list[Found]) -> list[FrontPoint]:
    from workcycle.sim.checks import validate

    out = []
    w = float(np.sum(sc.problem.weights))
    for i, fd in enumerate(front):
        at = dataclasses.replace(sc, problem=_at_cap(sc.problem, fd.cap))
        rep = validate(at, fd.x, keep_replay=False)
        out.append(FrontPoint(i, fd.cap, fd.x, fd.f, fd.cycle_time, fd.peak_torque,
                              np.array(sc.problem.torque_limit, dtype=float), fd.feasible,
                              math.sqrt(fd.f / (fd.cycle_time * w)), bool(rep.passed),
                              tuple(rep.reasons), rep))
    return out


def slopes(front) -> list[dict]:
    """df/dt_k between neighbouring front points.

    Args:
      front: FrontPoint (or Found) objects in increasing t_k.
    Returns:
      One dict per pair: ``between`` [i, i + 1] (front indices), ``cycle_time`` [t_i, t_i+1] [s],
      ``df`` [N²·m²·s], ``dt`` [s] and ``df_dt`` [N²·m²] (negative: a longer cycle is cheaper).
    """
    out = []
    for i, (a, b) in enumerate(zip(front[:-1], front[1:])):
        dt = b.cycle_time - a.cycle_time
        out.append({"between": [i, i + 1], "cycle_time": [a.cycle_time, b.cycle_time],
                    "df": b.f - a.f, "dt": dt, "df_dt": (b.f - a.f) / dt})
    return out


# -- the run ----------------------------------------------------------------------------------
def run(sc: Scenario, seed: int, out, points: int = POINTS, plots: bool = False,
        progress: bool = False) -> ParetoResult:
    """Sweep, validate every front point, write the run folder; see the module docstring.

    Raises:
      ValueError: "--points: ..." or "--out: ..." on bad input (nothing is written then), or
        "--plots: ..." when matplotlib is missing.
    """
    from workcycle.sim.pipeline import _publish, prepare_out, run_stem, staging_folder, versions

    t_start = time.perf_counter()
    if points < 2:
        raise ValueError(f"--points: must be >= 2, got {points}")
    if plots:
        from workcycle.sim.plots import _figure

        _figure(1, 1)  # fail before the search if matplotlib is missing
    stem = run_stem(sc.name, seed, "pareto")
    out = prepare_out(out)  # fail on an unusable output folder before spending the search

    tmp = staging_folder(out, stem)  # before the search: an unwritable --out fails at once
    try:
        def log(line):
            sys.stderr.write(line + "\n")
            sys.stderr.flush()

        anchor, rows, cycles = sweep(sc, seed, points, log=log if progress else None)
        t_search = time.perf_counter() - t_start
        t0 = time.perf_counter()
        front = _validate(sc, cycles)
        t_validate = time.perf_counter() - t0
        t_fast = shortest_cycle(sc.problem)
        caps = [r.cap for r in rows]
        (tmp / FILES["scenario"]).write_text(to_toml(sc.resolved), encoding="utf-8")
        t0 = time.perf_counter()
        write_recording(tmp / FILES["recording"], sc, front, rows, t_fast)
        t_record = time.perf_counter() - t0
        t_plots = 0.0
        if plots:
            t0 = time.perf_counter()
            write_plot(tmp / FILES["plot"], sc, front, rows, t_fast)
            t_plots = time.perf_counter() - t0
        passed = bool(front) and all(p.passed for p in front)
        doc = {
            "passed": passed,
            "scenario": sc.name,
            "seed": seed,
            "algorithm": "default",
            "points": points,
            "range": {"shortest_cycle": t_fast, "cap_lo": caps[0], "cap_hi": caps[-1],
                      "scenario_cap": float(sc.problem.cycle_cap),
                      "optimum_cycle_time": anchor.cycle_time if anchor.feasible else None,
                      "low_margin": LOW_MARGIN, "high_margin": HIGH_MARGIN},
            "budget": {"anchor_evaluations": anchor.evaluations,
                       "point_evaluations": min(POINT_EVALUATIONS, sc.search.max_evaluations),
                       "total_evaluations": anchor.evaluations + sum(
                           r.found.evaluations for r in rows if r.found is not None and not r.found.anchor)},
            "front": [dict(p.row(), validation=p.report.to_dict()) for p in front],
            "slopes": slopes(front),
            "sweep": [r.row() for r in rows],
            "anchor": SweepCap(anchor.cap, anchor, None, None).row()["search"],
            "f_resolution": F_RESOLUTION,
            "time_resolution_s": T_RESOLUTION,
            "timings_s": {"search": t_search, "validation": t_validate, "recording": t_record,
                          "plots": t_plots, "total": time.perf_counter() - t_start},
            "versions": versions(),
            "reasons": [f"front point {p.index}: {r}" for p in front for r in p.reasons]
            or ([] if front else ["no search found a feasible cycle"]),
        }
        from workcycle.sim.cli import dumps

        (tmp / FILES["front"]).write_text(dumps(doc) + "\n", encoding="utf-8")
        folder = _publish(tmp, out, stem)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    doc["folder"] = str(folder)
    return ParetoResult(folder, tuple(front), tuple(rows), doc)


def format_summary(sc: Scenario, r: ParetoResult) -> str:
    """The table printed by `workcycle pareto`."""
    d = r.document
    rg = d["range"]
    opt = rg["optimum_cycle_time"]
    lines = [
        f"scenario {sc.name}, seed {d['seed']}: {d['points']} caps t^(k) from {rg['cap_lo']:.4f} to "
        f"{rg['cap_hi']:.4f} s, default search, {d['budget']['point_evaluations']} evaluations per cap",
        f"  shortest cycle the velocity limits allow: {rg['shortest_cycle']:.4f} s; optimum under the "
        f"scenario's cap of {rg['scenario_cap']:g} s: "
        + (f"f {d['anchor']['f']:.2f} at t_k {opt:.4f} s" if opt is not None else "none feasible"),
        "sweep (longest cap searched first):",
        "   cap [s]   this cap's search                      best front point under the cap",
    ]
    for row in reversed(r.sweep):
        fd = row.found
        if fd is None:
            what = f"skipped (below {STOP_AFTER_INFEASIBLE} infeasible caps)"
        elif fd.feasible:
            what = f"f {fd.f:9.2f}  t_k {fd.cycle_time:.4f} s" + ("  (anchor)" if fd.anchor else "")
        else:
            what = f"no feasible cycle (violation {fd.violation:.3g})"
        best = "–" if row.best is None else f"#{row.best}  f {row.best_f:.2f}"
        lines.append(f"  {row.cap:8.4f}   {what:<38} {best}")
    sl = d["slopes"]
    lines.append(f"front: {len(r.front)} point(s), t_k increasing and f decreasing; each replayed in MuJoCo")
    lines.append("   #   cap [s]   t_k [s]  f [N²·m²·s]   peak |M1|, |M2|, |M3| [N·m]   RMS [N·m]"
                 "   df/dt_k [N²·m²]   validation")
    for p in r.front:
        slope = "" if p.index == 0 else f"{sl[p.index - 1]['df_dt']:.1f}"
        verdict = "passed" if p.passed else "FAILED: " + "; ".join(p.reasons)
        peaks = ", ".join(f"{a:6.2f}" for a in p.peak_torque)
        lines.append(f"  {p.index:2d}  {p.cap:8.4f}  {p.cycle_time:8.4f}  {p.f:11.2f}   {peaks:<27}"
                     f"   {p.rms_torque:9.2f}   {slope:>15}   {verdict}")
    lines.append("  (RMS: the weighted RMS torque sqrt(f / (t_k·Σw_i)) over the cycle)")
    lines.append("how much does a second of cycle time cost?")
    if sl:
        for s in sl:
            lines.append(f"  t_k {s['cycle_time'][0]:.3f} -> {s['cycle_time'][1]:.3f} s: df/dt_k = "
                         f"{s['df_dt']:.1f} N²·m², i.e. each second taken off the cycle here costs "
                         f"{-s['df_dt']:.1f} N²·m²·s of f")
        a, b = r.front[0], r.front[-1]
        lines.append(f"  over the whole front ({a.cycle_time:.3f} -> {b.cycle_time:.3f} s): "
                     f"{(b.f - a.f) / (b.cycle_time - a.cycle_time):.1f} N²·m² on average; the shortest "
                     f"cycle costs {100 * (a.f / b.f - 1):.1f} % more than the cheapest, and its weighted "
                     f"RMS torque is {a.rms_torque:.2f} N·m against {b.rms_torque:.2f} N·m")
    elif r.front:
        p = r.front[0]
        shorter = [row for row in r.sweep if row.cap < p.cycle_time and row.found is not None]
        if shorter and not any(row.found.feasible for row in shorter):
            lines.append(f"  nothing to trade: the cheapest cycle found (t_k {p.cycle_time:.4f} s) is also the "
                         f"shortest feasible one; no shorter cap ({shorter[0].cap:.3f} to "
                         f"{shorter[-1].cap:.3f} s) gave a feasible cycle")
        else:
            lines.append("  a front of one point has no slope")
    else:
        lines.append("  no feasible cycle was found, so there is no front")
    t = d["timings_s"]
    lines.append(f"time: search {t['search']:.2f} s ({d['budget']['total_evaluations']} evaluations), "
                 f"validation {t['validation']:.2f} s, recording {t['recording']:.2f} s, "
                 f"plots {t['plots']:.2f} s, total {t['total']:.2f} s")
    lines.append(f"run folder: {r.folder}")
    lines.append("verdict: " + ("passed (every front point validated in MuJoCo)" if r.passed else
                                "FAILED: " + "; ".join(d["reasons"])))
    return "\n".join(lines)


# -- the recording ----------------------------------------------------------------------------
def _scatter_frame(front, rows, t_fast):
    """Unit-box coordinates of the 2D scatter: x from the time range, y from the f range (y points
    down in Rerun's 2D views, so the cheapest point is lowest)."""
    caps = [r.cap for r in rows]
    t_lo, t_hi = min([t_fast] + caps), max(caps + [p.cycle_time for p in front])
    fs = [p.f for p in front] or [0.0]
    f_lo, f_hi = min(fs), max(fs)
    pad = 0.05 * (f_hi - f_lo) if f_hi > f_lo else max(abs(f_hi) * 0.05, 1.0)
    f_lo, f_hi = f_lo - pad, f_hi + pad
    width = 1.6  # [unit box]: wider than tall, like a plot

    def to_xy(t, f):
        return np.column_stack([(np.asarray(t) - t_lo) / (t_hi - t_lo) * width,
                                (f_hi - np.asarray(f)) / (f_hi - f_lo)])

    return to_xy, (t_lo, t_hi, f_lo, f_hi, width)


def _front_markdown(sc: Scenario, front, rows, t_fast) -> str:
    lines = [f"# {sc.name}: cost-time front", "",
             f"{len(front)} front point(s), {sum(p.passed for p in front)} passed the MuJoCo replay. "
             f"Shortest cycle the velocity limits allow: {t_fast:.4f} s.", "",
             "| # | cap [s] | t_k [s] | f [N²·m²·s] | peak \\|M\\| [N·m] | RMS [N·m] | df/dt_k [N²·m²] | validation |",
             "|---|---|---|---|---|---|---|---|"]
    sl = slopes(front)
    for p in front:
        slope = "–" if p.index == 0 else f"{sl[p.index - 1]['df_dt']:.1f}"
        verdict = "passed" if p.passed else "FAILED: " + "; ".join(p.reasons).replace("|", "\\|")
        lines.append(f"| {p.index} | {p.cap:.4f} | {p.cycle_time:.4f} | {p.f:.2f} | "
                     f"{', '.join(f'{a:.2f}' for a in p.peak_torque)} | {p.rms_torque:.2f} | {slope} | {verdict} |")
    lines += ["", "## Sweep", "", "| cap [s] | search | best front point |", "|---|---|---|"]
    for r in rows:
        fd = r.found
        what = ("skipped" if fd is None else f"f {fd.f:.2f}, t_k {fd.cycle_time:.4f} s" if fd.feasible
                else "no feasible cycle")
        lines.append(f"| {r.cap:.4f} | {what} | {'–' if r.best is None else f'#{r.best}'} |")
    lines += ["", "Timelines: `cycle_time` plots the front against t_k, `front_point` by its index, "
              "`cap` the sweep against the cap."]
    return "\n".join(lines) + "\n"


def write_recording(path, sc: Scenario, front, rows, t_fast: float, *,
                    recording_id: str | None = None) -> Path:
    """Write the front as a Rerun recording with a default blueprint.

    Timelines: ``front_point`` (sequence: the front index), ``cycle_time`` (duration: the front
    point's t_k, so a time-series view on it is f against t_k) and ``cap`` (duration: the swept
    cap). Entities ([units]):

    * ``front/f``: the front, f [N²·m²·s] (a line); ``front/passed/f`` and ``front/failed/f``: the
      points by verdict (markers). On ``front_point`` and ``cycle_time``.
    * ``front/cycle_time`` [s], ``front/cap`` [s], ``front/peak_torque/j{i}`` [N·m],
      ``front/torque_limit/j{i}`` [N·m], ``front/rms_torque`` (weighted RMS torque) [N·m],
      ``front/passed_flag`` (1/0), on the same two timelines;
      ``front/slope`` df/dt_k [N²·m²] at the longer point of each pair.
    * ``sweep/best_f``: f of the best front point admissible under each cap; ``sweep/search_f``
      and ``sweep/search_cycle_time`` [s]: each feasible search's own result. On ``cap``.
    * ``front/scatter``: static Points2D of the front in a unit box (x: t_k, y: f, cheapest
      lowest), labelled with t_k and f, joined by ``front/scatter/line``, framed by
      ``front/scatter/frame`` with the axis ranges as labels in ``front/scatter/axes``.
    * ``front/table``: static markdown table of the front and the sweep.

    Args:
      path: the .rrd file to write (its folder must exist).  sc: the scenario.
      front: FrontPoint objects in increasing t_k.  rows: SweepCap objects in increasing cap.
      t_fast: the shortest cycle the velocity limits allow [s].
      recording_id: the Rerun recording id; None lets Rerun draw one.
    Returns:
      The path written. On any error the partial file is removed.
    """
    import rerun as rr
    import rerun.blueprint as rrb

    from workcycle.sim.recording import rrd_file, time_nanos

    path = Path(path)
    if not path.parent.is_dir():
        raise FileNotFoundError(f"recording: no such folder {str(path.parent)!r}")

    def dur(name, t):
        return rr.TimeColumn(name, duration=time_nanos(t).astype("timedelta64[ns]"))

    def series(rec, entity, indexes, values, name, color, points=False):
        style = (rr.SeriesPoints(names=name, colors=[color], marker_sizes=[6.0]) if points
                 else rr.SeriesLines(names=name, colors=[color], widths=[1.5]))
        rec.log(entity, style, static=True)
        rec.send_columns(entity, indexes=indexes,
                         columns=rr.Scalars.columns(scalars=np.asarray(values, dtype=float)))

    def front_indexes(sel):
        return [rr.TimeColumn("front_point", sequence=[p.index for p in sel]),
                dur("cycle_time", [p.cycle_time for p in sel])]

    blue, green, red, grey = (31, 119, 180), (44, 160, 44), (214, 39, 40), (127, 127, 127)
    joints = ((31, 119, 180), (255, 127, 14), (44, 160, 44))
    with rrd_file(path, _blueprint(rrb), f"{sc.name}: cost-time front, {len(front)} point(s)",
                  recording_id) as rec:
        if front:
            idx = front_indexes(front)
            series(rec, "front/f", idx, [p.f for p in front], "front f [N²·m²·s]", blue)
            for key, color in (("passed", green), ("failed", red)):
                sel = [p for p in front if p.passed == (key == "passed")]
                if sel:
                    series(rec, f"front/{key}/f", front_indexes(sel), [p.f for p in sel],
                           f"f, validation {key}", color, points=True)
            series(rec, "front/cycle_time", idx, [p.cycle_time for p in front], "t_k [s]", blue, True)
            series(rec, "front/cap", idx, [p.cap for p in front], "cap t^(k) [s]", grey, True)
            series(rec, "front/rms_torque", idx, [p.rms_torque for p in front],
                   "weighted RMS torque [N·m]", (148, 103, 189), True)
            series(rec, "front/passed_flag", idx, [float(p.passed) for p in front], "passed (1/0)",
                   green, True)
            for i in range(3):
                series(rec, f"front/peak_torque/j{i + 1}", idx, [p.peak_torque[i] for p in front],
                       f"peak |M{i + 1}| [N·m]", joints[i], True)
                series(rec, f"front/torque_limit/j{i + 1}", idx, [p.torque_limit[i] for p in front],
                       f"M{i + 1},max [N·m]", _lighter(joints[i]))
            if len(front) > 1:
                sl = slopes(front)
                series(rec, "front/slope", front_indexes(front[1:]), [s["df_dt"] for s in sl],
                       "df/dt_k [N²·m²]", (148, 103, 189), True)
            to_xy, (t_lo, t_hi, f_lo, f_hi, width) = _scatter_frame(front, rows, t_fast)
            xy = to_xy([p.cycle_time for p in front], [p.f for p in front])
            rec.log("front/scatter", rr.Points2D(
                xy, radii=[0.015], colors=[green if p.passed else red for p in front],
                labels=[f"#{p.index}: t_k {p.cycle_time:.3f} s, f {p.f:.1f}" for p in front],
                show_labels=True), static=True)
            rec.log("front/scatter/line", rr.LineStrips2D([xy], colors=[blue], radii=[0.004]), static=True)
            rec.log("front/scatter/frame", rr.LineStrips2D(
                [[[0, 0], [width, 0], [width, 1], [0, 1], [0, 0]]], colors=[grey], radii=[0.002]), static=True)
            rec.log("front/scatter/axes", rr.Points2D(
                [[0, 1.06], [width, 1.06], [-0.02, 1], [-0.02, 0]], radii=[0.001], colors=[grey],
                labels=[f"t_k {t_lo:.3f} s", f"t_k {t_hi:.3f} s", f"f {f_lo:.1f}", f"f {f_hi:.1f}"],
                show_labels=True), static=True)
        best = [r for r in rows if r.best is not None]
        if best:
            series(rec, "sweep/best_f", [dur("cap", [r.cap for r in best])], [r.best_f for r in best],
                   "best front f under the cap [N²·m²·s]", blue)
        feas = [r for r in rows if r.found is not None and r.found.feasible]
        if feas:
            cap = [dur("cap", [r.cap for r in feas])]
            series(rec, "sweep/search_f", cap, [r.found.f for r in feas], "this cap's search: f", grey, True)
            series(rec, "sweep/search_cycle_time", cap, [r.found.cycle_time for r in feas],
                   "this cap's search: t_k [s]", grey, True)
        rec.log("front/table", rr.TextDocument(_front_markdown(sc, front, rows, t_fast),
                                               media_type=rr.MediaType.MARKDOWN), static=True)
    return path


def _lighter(c, k=0.55):
    return tuple(int(round(v + (255 - v) * k)) for v in c)


def _blueprint(rrb):
    def ts(origin, name, contents="$origin/**"):
        return rrb.TimeSeriesView(origin=origin, contents=contents, name=name)

    main = ts("front", "Front: cost f [N²·m²·s] against cycle time t_k (timeline cycle_time)",
              contents=["$origin/f", "$origin/passed/f", "$origin/failed/f"])
    scatter = rrb.Spatial2DView(origin="front/scatter", name="Front (2D): t_k → right, f ↑ (green passed)")
    details = rrb.Vertical(
        ts("front/peak_torque", "Peak |M_i| and weighted RMS torque [N·m] of each front point", contents=[
            "front/peak_torque/**", "front/torque_limit/**", "front/rms_torque"]),
        ts("front/slope", "df/dt_k [N²·m²] between neighbouring points", contents="$origin"),
        ts("front", "Cap and t_k [s], verdict (1/0)", contents=[
            "$origin/cap", "$origin/cycle_time", "$origin/passed_flag"]),
        name="Front points")
    sweep_view = ts("sweep", "Sweep (timeline cap): best front f and each search's result")
    right = rrb.Tabs(rrb.TextDocumentView(origin="front/table", name="Table"), details,
                     sweep_view, active_tab=0)
    left = rrb.Vertical(main, scatter, row_shares=[1, 1])
    return rrb.Blueprint(rrb.Horizontal(left, right, column_shares=[3, 2]),
                         rrb.TimePanel(timeline="cycle_time", state="collapsed"), collapse_panels=False)


# -- the figure -------------------------------------------------------------------------------
def write_plot(path, sc: Scenario, front, rows, t_fast: float) -> Path:
    """Draw front.png: f against t_k with the validation verdicts (top) and df/dt_k between
    neighbouring points (bottom), with matplotlib's Agg backend.

    Args: as :func:`write_recording`.
    Raises:
      ValueError: matplotlib is missing (workcycle.sim.plots.MISSING_MATPLOTLIB).
    """
    from workcycle.sim.plots import _DPI, _figure

    path = Path(path)
    fig = _figure(8, 7)
    fig.subplots_adjust(left=0.12, right=0.97, top=0.92, bottom=0.08, hspace=0.3)
    top, bottom = fig.subplots(2, 1, sharex=True, height_ratios=[3, 1.3])
    others = [r.found for r in rows if r.found is not None and r.found.feasible]
    if others:
        top.scatter([fd.cycle_time for fd in others], [fd.f for fd in others], s=50,
                    facecolors="none", edgecolors="0.6", label="each cap's search result", zorder=2)
    if front:
        # the front as a step: the cheapest known cycle with t_k <= the value on the x axis
        t_end = max([r.cap for r in rows] + [front[-1].cycle_time])
        top.step([p.cycle_time for p in front] + [t_end], [p.f for p in front] + [front[-1].f],
                 where="post", color="#1f77b4", lw=1.2, zorder=3,
                 label="front: cheapest known cycle with t_k <= x")
        for passed, style in ((True, dict(marker="o", color="#2ca02c", label="front point: validation passed")),
                              (False, dict(marker="X", color="#d62728", label="front point: validation FAILED"))):
            sel = [p for p in front if p.passed == passed]
            if sel:
                top.scatter([p.cycle_time for p in sel], [p.f for p in sel], s=45, zorder=4,
                            marker=style["marker"], color=style["color"], label=style["label"])
        for p in front:
            top.annotate(f"{p.f:.0f}", (p.cycle_time, p.f), textcoords="offset points",
                         xytext=(6, 6), fontsize=8)
    top.axvline(t_fast, color="0.3", ls="--", lw=0.9,
                label=f"shortest cycle the velocity limits allow ({t_fast:.3f} s)")
    misses = [r.cap for r in rows if r.found is not None and not r.found.feasible]
    if misses:
        # feasible sets shrink with the cap, so no cap below the longest miss has one either
        top.axvspan(t_fast, max(misses), color="#d62728", alpha=0.07,
                    label=f"no feasible cycle found under caps <= {max(misses):.3f} s")
    shown = [p.f for p in front] + [fd.f for fd in others]
    if shown:
        lo, hi = min(shown), max(shown)
        pad = max(0.08 * (hi - lo), 0.01 * abs(hi), 1e-9)
        top.set_ylim(lo - pad, hi + 3 * pad)  # room above for the legend
    top.ticklabel_format(axis="y", useOffset=False, style="plain")
    top.set_ylabel("cost f [N²·m²·s]")
    top.set_title(f"Cost-time front of scenario {sc.name!r}: {len(front)} point(s), "
                  f"{sum(p.passed for p in front)} validated in MuJoCo")
    top.grid(alpha=0.3)
    top.legend(fontsize=8, loc="best", framealpha=0.85)
    if len(front) > 1:
        sl = slopes(front)
        mid = [(s["cycle_time"][0] + s["cycle_time"][1]) / 2 for s in sl]
        bottom.bar(mid, [s["df_dt"] for s in sl], width=[0.8 * s["dt"] for s in sl], color="#9467bd")
    else:
        bottom.text(0.5, 0.5, "one point or none: no slope", transform=bottom.transAxes, ha="center",
                    va="center", color="0.4")
    bottom.axhline(0.0, color="0.3", lw=0.8)
    bottom.set_ylabel("df/dt_k [N²·m²]")
    bottom.set_xlabel("cycle time t_k [s]")
    bottom.grid(alpha=0.3)
    fig.savefig(path, dpi=_DPI)
    return path


# -- the command ------------------------------------------------------------------------------
def add_command(sub) -> None:
    """Register ``workcycle pareto`` on the sub-parsers of the ``workcycle`` parser."""
    from workcycle.sim.cli import SCENARIO_HELP, _seed, _whole_number

    p = sub.add_parser(
        "pareto", help="sweep the cycle-time cap, build the cost-time front, validate every point",
        description="Sweep the cycle-time cap from just above the shortest cycle the velocity limits "
                    "allow to a little above the optimum's cycle time, optimise each cap, keep the "
                    "cycles no other beats in both t_k and f, replay each in MuJoCo and write a run "
                    "folder. Exit 0 if every front point passes validation, 1 if not, 2 on bad input.")
    p.add_argument("scenario", nargs="?", help=SCENARIO_HELP)
    p.add_argument("--points", type=_whole_number(2, 200), default=POINTS,
                   help=f"number of caps swept, >= 2 (default {POINTS})")
    p.add_argument("--seed", type=_seed, help="seed of the searches (default: the scenario's)")
    p.add_argument("--out", default="runs", help="parent folder of the run folder (default: runs)")
    p.add_argument("--plots", action="store_true", help="also write front.png (needs workcycle[plots])")
    p.add_argument("--json", action="store_true", help="print front.json instead of the table")

    def cmd(args) -> int:
        from workcycle.sim.cli import run_folder_job

        sc, r = run_folder_job(args, lambda sc, seed, out: run(
            sc, seed, out, points=args.points, plots=args.plots,
            progress=not args.json and sys.stderr.isatty()))
        from workcycle.sim.cli import dumps

        print(dumps(r.document) if args.json else format_summary(sc, r))
        return 0 if r.passed else 1

    p.set_defaults(func=cmd)
