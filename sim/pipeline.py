"""`workcycle run`: from a scenario to a verified cycle, written to a run folder.

The run optimises, replays every candidate optimum in MuJoCo, picks the best candidate that
passes validation and writes ``<out>/<UTC timestamp>-<scenario>-s<seed>/`` with
``scenario.toml`` (the fully resolved scenario), ``result.json`` and ``recording.rrd``
(and PNG figures with ``--plots``). The folder is assembled under a temporary name in the same
parent and renamed when complete, so it exists whole or not at all, and an earlier run is never
overwritten.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import os
import platform
import re
import secrets
import shutil
import time
from pathlib import Path

import numpy as np

from workcycle.optimizer.objective import Problem
from workcycle.optimizer.paper import PAPER_RESULT, PAPER_X
from workcycle.optimizer.scenario import Scenario, load, to_toml

__all__ = ["Candidate", "RunResult", "candidates_from_history", "run",
           "is_paper_problem", "versions", "run_stem", "prepare_out", "staging_folder"]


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
    return bool(same and problem.torque_reserve == ref.torque_reserve)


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


def versions() -> dict:
    from importlib import metadata

    out = {"python": platform.python_version()}
    for pkg in ("numpy", "mujoco", "rerun-sdk", "numba", "workcycle"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = None
    return out


def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", name).strip("-") or "scenario"


def run_stem(name: str, seed: int, kind: str = "") -> str:
    """A run folder's name, ``<UTC timestamp>-<name>[-<kind>]-s<seed>``."""
    tag = f"-{kind}" if kind else ""
    return f"{_dt.datetime.now(_dt.timezone.utc):%Y%m%dT%H%M%SZ}-{_slug(name)}{tag}-s{seed}"


def prepare_out(out) -> Path:
    """Create the parent folder of run folders if needed, and check that it can be written.

    Raises:
      ValueError: "--out: ..." when it cannot be created or written.
    """
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ValueError(f"--out: cannot create {str(out)!r}: {e.strerror}") from None
    if not os.access(out, os.W_OK):
        raise ValueError(f"--out: {str(out)!r} is not writable")
    return out


#: Staging folders of this process not yet published; a termination signal removes them.
STAGING: set[Path] = set()


def staging_folder(parent: Path, stem: str) -> Path:
    """Create the temporary folder a run is assembled in, hidden in parent; :func:`_publish`
    renames it when complete (remove it on failure).

    Raises:
      ValueError: "--out: ..." when the folder cannot be created there.
    """
    tmp = parent / f".tmp-{stem}-{secrets.token_hex(4)}"
    try:
        tmp.mkdir()
    except OSError as e:
        raise ValueError(f"--out: cannot write a run folder in {str(parent)!r}: {e.strerror}") from None
    STAGING.add(tmp)
    return tmp


def remove_staging() -> None:
    """Remove every staging folder of this process (on a termination signal)."""
    for tmp in list(STAGING):
        shutil.rmtree(tmp, ignore_errors=True)
        STAGING.discard(tmp)


def _publish(tmp: Path, parent: Path, stem: str) -> Path:
    """Rename the finished temporary folder to a name no earlier run holds."""
    for i in range(1000):
        final = parent / (stem if i == 0 else f"{stem}-{i}")
        if final.exists():
            continue
        try:
            os.rename(tmp, final)  # fails if another run took the name meanwhile
        except OSError:
            if final.exists():
                continue
            raise
        STAGING.discard(tmp)
        return final
    raise RuntimeError(f"no free run folder name for {stem}")  # pragma: no cover


def _replay_candidates(sc: Scenario, xs) -> list[Candidate]:
    from workcycle.sim.checks import validate

    if not xs:
        return []
    ev = sc.problem.evaluate(np.array(xs), refine="all")
    out = []
    for i, x in enumerate(xs):
        try:
            rep = validate(sc, x)
        except ValueError as e:  # a cycle the replay cannot run (e.g. one that never ends)
            out.append(Candidate(i, np.array(x), float(ev.f[i]), float(ev.cycle_time[i]),
                                 bool(ev.feasible[i]), False, (f"not replayable: {e}",), None))
            continue
        out.append(Candidate(i, np.array(x), float(ev.f[i]), float(ev.cycle_time[i]),
                             bool(ev.feasible[i]), bool(rep.passed), tuple(rep.reasons), rep))
    return out


def run(sc: Scenario, seed: int, out: Path, algorithm: str | None = None,
        plots: bool = False, progress: bool = False) -> RunResult:
    """Optimise, validate, record and write the run folder; see the module docstring."""
    t_start = time.perf_counter()
    algorithm = algorithm or sc.search.algorithm
    stem = run_stem(sc.name, seed)
    # fail on an unusable output folder before spending the search
    out = prepare_out(out)
    tmp = staging_folder(out, stem)
    try:
        folder, chosen, cands, doc = _run_in(tmp, out, stem, sc, seed, algorithm, plots, progress,
                                             t_start)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    doc["folder"] = str(folder)
    return RunResult(folder, chosen, tuple(cands), doc)


def _run_in(tmp: Path, out: Path, stem: str, sc: Scenario, seed: int, algorithm: str, plots: bool,
            progress: bool, t_start: float):
    """The body of :func:`run`, assembling the run in ``tmp`` and publishing it."""
    from workcycle.sim.cli import optimization_report, run_search

    res, t_search = run_search(sc, seed, algorithm, progress=progress)
    search_doc = optimization_report(sc, res, seed, t_search)
    xs = candidates_from_history(sc.problem, res.history)
    if not xs:
        # nothing feasible: replay the search's best anyway, so the failure can be inspected
        xs = [res.x]
    t0 = time.perf_counter()
    cands = _replay_candidates(sc, xs)
    passing = [c for c in cands if c.passed]
    chosen = min(passing, key=lambda c: c.f) if passing else None
    paper = None
    if is_paper_problem(sc.problem):
        from workcycle.sim.checks import validate

        px = PAPER_X
        pev = sc.problem.evaluate(px, refine="all")
        prep = validate(sc, px, keep_replay=False)
        paper = {**PAPER_RESULT, "f_here": float(pev.f[0]), "cycle_time_here": float(pev.cycle_time[0]),
                 "feasible_here": bool(pev.feasible[0]), "violations_here": pev.violations(0),
                 "validation": prep.to_dict()}
    t_validate = time.perf_counter() - t0

    replayed = [c for c in cands if c.report is not None]
    shown = chosen or (min(replayed, key=lambda c: c.f) if replayed else None)
    (tmp / "scenario.toml").write_text(to_toml(sc.resolved), encoding="utf-8")
    t0 = time.perf_counter()
    if shown is not None:
        from workcycle.sim.recording import write_recording

        write_recording(tmp / "recording.rrd", sc, shown.report.replay, res.history,
                        [c.row() for c in cands])
    t_record = time.perf_counter() - t0
    t_plots = 0.0
    if plots and shown is not None:
        from workcycle.sim.plots import write_plots

        t0 = time.perf_counter()
        write_plots(tmp, sc, shown.report.replay, res.history)
        t_plots = time.perf_counter() - t0
    doc = {
        "passed": chosen is not None,
        "scenario": sc.name,
        "seed": seed,
        "algorithm": res.algorithm,
        "x": chosen.x if chosen else None,
        "f": chosen.f if chosen else None,
        "cycle_time": chosen.cycle_time if chosen else None,
        "validation": shown.report.to_dict() if shown else None,
        "candidates": [c.row() for c in cands],
        "search": {k: v for k, v in search_doc.items() if k != "history"},
        "history": search_doc["history"],
        "paper": paper,
        "timings_s": {"search": t_search, "validation": t_validate, "recording": t_record,
                      "plots": t_plots, "total": time.perf_counter() - t_start},
        "versions": versions(),
        "reasons": [] if chosen else
        (["the search found no feasible cycle"] if not any(c.feasible for c in cands) else [])
        + [f"candidate {c.index}: {r}" for c in cands for r in c.reasons],
    }
    from workcycle.sim.cli import dumps

    (tmp / "result.json").write_text(dumps(doc) + "\n", encoding="utf-8")
    folder = _publish(tmp, out, stem)
    return folder, chosen, cands, doc


def format_summary(sc: Scenario, r: RunResult) -> str:
    d = r.document
    lines = [f"scenario {sc.name}, seed {d['seed']}, algorithm {d['algorithm']}: "
             f"{d['search']['evaluations']} evaluations, {len(r.candidates)} candidates replayed"]
    for c in r.candidates:
        verdict = "passed" if c.passed else "FAILED: " + "; ".join(c.reasons)
        lines.append(f"  candidate {c.index}: f {c.f:9.2f}  t_k {c.cycle_time:.3f} s  {verdict}")
    if r.chosen is not None:
        c = r.chosen
        from workcycle.sim.cli import X_FORMS

        lines.append("chosen x = " + ",".join(f"{a:.6g}" for a in c.x) + f"   ({X_FORMS[len(c.x)]} [rad/s, s])")
        lines.append(f"chosen f = {c.f:.2f}, t_k = {c.cycle_time:.3f} s")
    if d["paper"]:
        p = d["paper"]
        lines.append(f"paper (published): f = {p['f']:.2f}, t_k = {p['cycle_time']:.2f} s; its x* here: "
                     f"f = {p['f_here']:.2f}, t_k = {p['cycle_time_here']:.3f} s, "
                     f"validation {'passed' if p['validation']['passed'] else 'failed'}")
        if r.chosen is not None:
            lines.append(f"  -> {100 * (1 - r.chosen.f / p['f']):.1f} % cheaper and "
                         f"{p['cycle_time'] - r.chosen.cycle_time:.2f} s shorter than the paper")
    v = d["validation"]
    if v:
        lines.append("validation checks (value / threshold):")
        for ch in v["checks"]:
            thr = "" if ch["threshold"] is None else f" / {ch['threshold']:.4g}"
            val = "–" if ch["value"] is None else f"{ch['value']:.6g}"
            lines.append(f"  {'ok  ' if ch['passed'] else 'FAIL'} {ch['check']:<17} {val}{thr}"
                         f"  {ch['detail']}")
    t = d["timings_s"]
    lines.append(f"time: search {t['search']:.2f} s, validation {t['validation']:.2f} s, "
                 f"recording {t['recording']:.2f} s, total {t['total']:.2f} s")
    lines.append(f"run folder: {r.folder}")
    lines.append(f"recording:  {r.folder / 'recording.rrd'}   (open with: rerun {r.folder / 'recording.rrd'})")
    if r.chosen is not None:
        lines.append("verdict: passed")
    elif d["reasons"] and d["reasons"][0] == "the search found no feasible cycle":
        lines.append("verdict: FAILED: the search found no feasible cycle (its best is replayed above)")
    else:
        lines.append("verdict: FAILED: no candidate passed validation")
    return "\n".join(lines)
