"""`workcycle pareto`: the cost-time front, proved point by point in MuJoCo, in a run folder.

The sweep and the front are :mod:`workcycle.optimizer.search.pareto`'s; this job replays every front point
(:func:`workcycle.sim.validate.checks.validate`, under its own cap) and writes
``<out>/<UTC timestamp>-<scenario>-pareto-s<seed>/`` (:class:`workcycle.sim.outputs.rundir.RunFolder`):

* ``scenario.toml``: the fully resolved scenario.
* ``front.json``: the front (each point: cap, x, f, cycle_time, peak_torque, feasible, validation
  verdict, reasons and report), the sweep, the slopes df/dt_k, seed, budgets, timings, versions.
* ``recording.rrd``: the front in Rerun, with a default blueprint
  (:mod:`workcycle.sim.recording.front`).
* ``front.png`` (with ``plots=True``, needs matplotlib): f against t_k with the verdicts, and the
  slope df/dt_k between neighbouring points (:func:`workcycle.sim.outputs.front_plot.write_front_plot`).

Units: caps and cycle times [s]; f [N²·m²·s]; df/dt_k [N²·m²]; torques [N·m].
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
from pathlib import Path

import numpy as np

from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.scenario.loader import Scenario, fingerprint
from workcycle.optimizer.search.pareto import (
    HIGH_MARGIN,
    LOW_MARGIN,
    POINT_EVALUATIONS,
    POINTS,
    Found,
    SweepCap,
    at_cap,
    shortest_cycle,
    slopes,
    sweep,
)
from workcycle.sim.jobs.warmup import warm_up
from workcycle.sim.outputs.bundle import write_scenario
from workcycle.sim.outputs.front_beside import write_front_plot_beside
from workcycle.sim.outputs.front_plot import write_front_plot
from workcycle.sim.outputs.jsonio import dumps
from workcycle.sim.outputs.plots import require_matplotlib
from workcycle.sim.outputs.rundir import RunFolder, run_stem, versions
from workcycle.sim.recording.front import write_front_recording
from workcycle.sim.validate.checks import validate
from workcycle.sim.validate.task import check_task

__all__ = ["FILES", "FrontPoint", "ParetoResult", "validate_front", "run"]

#: The files of a pareto run folder.
FILES = {"scenario": "scenario.toml", "front": "front.json", "recording": "recording.rrd",
         "plot": "front.png"}


@dataclasses.dataclass(frozen=True)
class FrontPoint:
    """A point of the front and its verdict in the MuJoCo replay.

    Attributes:
      index: position on the front (0 is the shortest cycle).
      cap: the cap whose search found it [s].
      x: (d,) decision vector.  f [N²·m²·s].  cycle_time: t_k [s].
      peak_torque: (n,) continuous-time peak |M_i| [N·m].  torque_limit: (n,) M_max [N·m].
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


def validate_front(sc: Scenario, front: list[Found]) -> list[FrontPoint]:
    """Replay every front point in MuJoCo under its own cap; returns them with their verdicts."""
    out = []
    w = float(np.sum(sc.problem.weights))
    for i, fd in enumerate(front):
        at = dataclasses.replace(sc, problem=at_cap(sc.problem, fd.cap))
        rep = validate(at, fd.x, keep_replay=False)
        out.append(FrontPoint(i, fd.cap, fd.x, fd.f, fd.cycle_time, fd.peak_torque,
                              np.array(sc.problem.torque_limit, dtype=float), fd.feasible,
                              math.sqrt(fd.f / (fd.cycle_time * w)), bool(rep.passed),
                              tuple(rep.reasons), rep))
    return out


def run(sc: Scenario, seed: int, out, points: int = POINTS, plots: bool = False,
        progress: bool = False, say=None, beside=None) -> ParetoResult:
    """Sweep, validate every front point, write the run folder; see the module docstring.

    ``say`` is called with a line when the kernel compiles first (:func:`warm_up`), or None.
    ``beside``: another run's front (:func:`workcycle.sim.outputs.front_beside.read_beside`) drawn
    on the same axes of front.png, and named in front.json; or None.

    Raises:
      InputError: "points" below 2, or "out" unusable (nothing is written then).
      MissingMatplotlib: ``plots`` without matplotlib, before the search.
    """
    t_start = time.perf_counter()
    if points < 2:
        raise InputError("points", f"must be >= 2, got {points}")
    if plots:
        require_matplotlib()  # fail before the search
    check_task(sc)  # an infeasible task too
    # the folder is made before the search: an unwritable out fails at once
    with RunFolder(out, run_stem(sc.name, seed, "pareto")) as rf:
        tmp = rf.path

        def log(line):
            sys.stderr.write(line + "\n")
            sys.stderr.flush()

        t_compile = warm_up(sc.problem, say)
        anchor, rows, cycles = sweep(sc, seed, points, log=log if progress else None)
        t_search = time.perf_counter() - t_start
        t0 = time.perf_counter()
        front = validate_front(sc, cycles)
        t_validate = time.perf_counter() - t0
        t_fast = shortest_cycle(sc.problem)
        caps = [r.cap for r in rows]
        mjcf_files = write_scenario(tmp, sc)
        t0 = time.perf_counter()
        write_front_recording(tmp / FILES["recording"], sc, front, rows, slopes(front), t_fast)
        t_record = time.perf_counter() - t0
        t_plots = 0.0
        if plots:
            t0 = time.perf_counter()
            if beside is None:
                write_front_plot(tmp / FILES["plot"], sc, front, rows, slopes(front), t_fast)
            else:
                write_front_plot_beside(tmp / FILES["plot"], sc, front, rows, slopes(front), t_fast, beside)
            t_plots = time.perf_counter() - t0
        passed = bool(front) and all(p.passed for p in front)
        doc = {
            "passed": passed,
            "scenario": sc.name,
            "fingerprint": fingerprint(sc),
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
            "timings_s": {"compile": t_compile, "search": t_search - t_compile, "validation": t_validate,
                          "recording": t_record, "plots": t_plots, "total": time.perf_counter() - t_start},
            "versions": versions(),
            "mjcf_files": mjcf_files,
            **({} if beside is None else {"beside": beside.to_dict()}),
            "reasons": [f"front point {p.index}: {r}" for p in front for r in p.reasons]
            or ([] if front else ["no search found a feasible cycle"]),
        }
        (tmp / FILES["front"]).write_text(dumps(doc) + "\n", encoding="utf-8")
        folder = rf.publish()
    doc["folder"] = str(folder)
    return ParetoResult(folder, tuple(front), tuple(rows), doc)
