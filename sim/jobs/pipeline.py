"""`workcycle run`: from a scenario to a verified cycle, written to a run folder.

The run optimises, replays the candidate optima in MuJoCo cheapest first until one passes
(every one with a box of plants), picks the cheapest candidate that passes validation and
writes ``<out>/<UTC timestamp>-<scenario>-s<seed>/`` with ``scenario.toml`` (the fully resolved
scenario), ``result.json`` and ``recording.rrd`` (and PNG figures with ``--plots``). The folder
is assembled under a temporary name in the same parent and renamed when complete, so it exists
whole or not at all, and an earlier run is never overwritten.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np

from workcycle.optimizer.config.paper import PAPER_RESULT, PAPER_X
from workcycle.optimizer.problem.objective import Problem
from workcycle.optimizer.scenario.loader import Scenario, fingerprint, load
from workcycle.sim.jobs.commands import optimization_report, run_search
from workcycle.sim.jobs.robust_run import choose_robust, robust_comparison
from workcycle.sim.jobs.warmup import warm_up
from workcycle.sim.outputs.bundle import write_scenario
from workcycle.sim.outputs.jsonio import dumps
from workcycle.sim.outputs.plots import require_matplotlib, write_plots
from workcycle.sim.outputs.rundir import RunFolder, run_stem, versions
from workcycle.sim.recording.run import write_recording
from workcycle.sim.validate.checks import validate
from workcycle.sim.validate.task import check_task

__all__ = ["Candidate", "RunResult", "candidates_from_history", "run", "is_paper_problem", "FILES"]


#: The files of a run folder (and PNG figures with plots, :data:`workcycle.sim.outputs.plots.FILES`).
FILES = {"scenario": "scenario.toml", "result": "result.json", "recording": "recording.rrd"}

#: Candidates closer than this in the box-normalised decision space count as one.
DISTINCT = 1e-3
#: How many distinct candidates are replayed at most.
TOP_K = 4


@dataclasses.dataclass(frozen=True)
class Candidate:
    """A candidate optimum and its verdict in the replay.

    Attributes:
      index: rank by f among the candidates (0 is the cheapest).
      x: (d,) decision vector, d = 6 or 12 [rad/s, s].  f: cost.  cycle_time: t_k [s].
      feasible: the analytic model's verdict.  passed: the replay's verdict.
      reasons: why the replay failed (empty when it passed).
      report: the ValidationReport.
    """

    index: int
    x: np.ndarray
    f: float
    cycle_time: float
    feasible: bool
    passed: bool
    reasons: tuple[str, ...]
    report: object

    def row(self) -> dict:
        return {"index": self.index, "x": self.x, "f": self.f, "cycle_time": self.cycle_time,
                "feasible": self.feasible, "passed": self.passed, "reasons": list(self.reasons)}


@dataclasses.dataclass(frozen=True)
class RunResult:
    """What `workcycle run` produced: the folder, the chosen candidate (None if none passed),
    every candidate, and the JSON document written as result.json."""

    folder: Path
    chosen: Candidate | None
    candidates: tuple[Candidate, ...]
    document: dict


def is_paper_problem(problem: Problem) -> bool:
    """Whether a problem is the paper's (the embedded default scenario's)."""
    ref = load().problem
    same = (problem.arm == ref.arm and problem.cycle_cap == ref.cycle_cap and problem.dt == ref.dt
            and problem.motion == ref.motion and problem.shape_free == ref.shape_free)
    for name in ("q_start", "q_end", "t_accel", "t_const", "v_max", "torque_limit", "weights"):
        same = same and np.array_equal(getattr(problem, name), getattr(ref, name))
    return bool(same and problem.torque_reserve == ref.torque_reserve and problem.uncertainty.empty)


def candidates_from_history(problem: Problem, history, k: int = TOP_K) -> list[np.ndarray]:
    """Distinct feasible bests the search passed through, cheapest first, at most k.

    Two bests closer than DISTINCT (in the box-normalised space) count as one, the cheaper.
    """
    lo, hi = problem.bounds()
    width = np.where(hi > lo, hi - lo, 1.0)
    seen: dict[bytes, tuple[float, np.ndarray]] = {}
    for h in history:
        if h.best_feasible:
            seen.setdefault(h.best_x.tobytes(), (h.best_f, h.best_x))
    chosen: list[np.ndarray] = []
    for _, x in sorted(seen.values(), key=lambda fx: fx[0]):
        if all(np.max(np.abs(x - c) / width) > DISTINCT for c in chosen):
            chosen.append(x)
        if len(chosen) == k:
            break
    return chosen


def _replay_candidates(sc: Scenario, xs, until_passed: bool) -> tuple[list[Candidate], list[dict]]:
    """Replay the candidates xs, cheapest first; with ``until_passed``, stop after the first that
    passes (the run chooses the cheapest passing one, so the rest cannot change the choice).

    Returns:
      The replayed candidates, and the rows (index, x, f, cycle_time, feasible) of those left.
    """
    if not xs:
        return [], []
    ev = sc.problem.evaluate(np.array(xs), refine="all")
    out = []
    for i, x in enumerate(xs):
        if until_passed and any(c.passed for c in out):
            return out, [{"index": j, "x": np.array(xs[j]), "f": float(ev.f[j]),
                          "cycle_time": float(ev.cycle_time[j]), "feasible": bool(ev.feasible[j])}
                         for j in range(i, len(xs))]
        try:
            rep = validate(sc, x)
        except ValueError as e:  # a cycle the replay cannot run (e.g. one that never ends)
            out.append(Candidate(i, np.array(x), float(ev.f[i]), float(ev.cycle_time[i]),
                                 bool(ev.feasible[i]), False, (f"not replayable: {e}",), None))
            continue
        out.append(Candidate(i, np.array(x), float(ev.f[i]), float(ev.cycle_time[i]),
                             bool(ev.feasible[i]), bool(rep.passed), tuple(rep.reasons), rep))
    return out, []


def run(sc: Scenario, seed: int, out: Path, algorithm: str | None = None,
        plots: bool = False, progress: bool = False, say=None) -> RunResult:
    """Optimise, validate, record and write the run folder; see the module docstring.

    ``say`` is called with a line when the kernel compiles first (:func:`warm_up`), or None.

    Raises:
      InputError: "out" unusable, or "plots" without matplotlib, before the search.
    """
    t_start = time.perf_counter()
    algorithm = algorithm or sc.search.algorithm
    if plots:
        require_matplotlib()
    check_task(sc)  # an infeasible task fails before the folder is made
    # the folder is made before the search: an unusable out fails at once
    with RunFolder(out, run_stem(sc.name, seed)) as rf:
        t_compile = warm_up(sc.problem, say)
        chosen, cands, doc = _run_in(rf.path, sc, seed, algorithm, plots, progress, t_start, t_compile)
        folder = rf.publish()
    doc["folder"] = str(folder)
    return RunResult(folder, chosen, tuple(cands), doc)


def _run_in(tmp: Path, sc: Scenario, seed: int, algorithm: str, plots: bool, progress: bool,
            t_start: float, t_compile: float):
    """The body of :func:`run`, assembling the run in the staging folder ``tmp``."""
    res, t_search = run_search(sc, seed, algorithm, progress=progress)
    search_doc = optimization_report(sc, res, seed, t_search)
    xs = candidates_from_history(sc.problem, res.history)
    if not xs:
        # nothing feasible: replay the search's best anyway, so the failure can be inspected
        xs = [res.x]
    t0 = time.perf_counter()
    # a box of plants chooses among every candidate (choose_robust); else the cheapest passing wins
    cands, left = _replay_candidates(sc, xs, until_passed=sc.problem.uncertainty.empty)
    passing = [c for c in cands if c.passed]
    chosen = min(passing, key=lambda c: c.f) if passing else None
    robust, rb = None, None
    if not sc.problem.uncertainty.empty:  # the cheapest that also passes every plant of the box
        chosen, rb = choose_robust(sc, cands, seed)
        robust = {"robustness": rb.to_dict() if rb else None,
                  **robust_comparison(sc, seed, algorithm, None if chosen is None else
                                      {"f": chosen.f, "cycle_time": chosen.cycle_time})}
    paper = None
    if is_paper_problem(sc.problem):
        pev = sc.problem.evaluate(PAPER_X, refine="all")
        prep = validate(sc, PAPER_X, keep_replay=False)
        paper = {**PAPER_RESULT, "f_here": float(pev.f[0]), "cycle_time_here": float(pev.cycle_time[0]),
                 "feasible_here": bool(pev.feasible[0]), "violations_here": pev.violations(0),
                 "validation": prep.to_dict()}
    t_validate = time.perf_counter() - t0

    replayed = [c for c in cands if c.report is not None]
    shown = chosen or (min(replayed, key=lambda c: c.f) if replayed else None)
    mjcf_files = write_scenario(tmp, sc)
    t0 = time.perf_counter()
    if shown is not None:
        write_recording(tmp / FILES["recording"], sc, shown.report.replay, res.history,
                        [c.row() for c in cands], robust=rb)
    t_record = time.perf_counter() - t0
    t_plots = 0.0
    if plots and shown is not None:
        t0 = time.perf_counter()
        write_plots(tmp, sc, shown.report.replay, res.history)
        t_plots = time.perf_counter() - t0
    doc = {
        "passed": chosen is not None,
        "scenario": sc.name,
        "fingerprint": fingerprint(sc),
        "seed": seed,
        "algorithm": res.algorithm,
        "x": chosen.x if chosen else None,
        "f": chosen.f if chosen else None,
        "cycle_time": chosen.cycle_time if chosen else None,
        "task": search_doc["task"],
        **({"moves": rows} if chosen and (rows := sc.problem.move_rows(chosen.x)) else {}),
        "validation": shown.report.to_dict() if shown else None,
        "candidates": [c.row() for c in cands],
        "not_replayed": left,
        "search": {k: v for k, v in search_doc.items() if k != "history"},
        "history": search_doc["history"],
        "paper": paper,
        "robust": robust,
        "timings_s": {"compile": t_compile, "search": t_search, "validation": t_validate, "recording": t_record,
                      "plots": t_plots, "total": time.perf_counter() - t_start},
        "versions": versions(),
        "mjcf_files": mjcf_files,
        "reasons": [] if chosen else
        (["the search found no feasible cycle"] if not any(c.feasible for c in cands) else [])
        + (["no candidate passed every plant of the box"] if robust is not None and any(c.passed for c in cands)
           else [])
        + [f"candidate {c.index}: {r}" for c in cands for r in c.reasons],
    }
    (tmp / FILES["result"]).write_text(dumps(doc) + "\n", encoding="utf-8")
    return chosen, cands, doc
