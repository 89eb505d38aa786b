"""The jobs of the analytic commands and of ``workcycle validate``, as functions of their inputs.

Each returns a plain report (a dict, or the checks' report objects) that the command line
prints as text (:mod:`workcycle.sim.outputs.text`) or JSON (:mod:`workcycle.sim.outputs.jsonio`). Bad input
raises :class:`~workcycle.optimizer.base.errors.InputError` naming the argument (``x``, ``result``,
``search.max_evaluations``); the command line alone knows the flags.
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from workcycle.optimizer.arm import backend as arms
from workcycle.optimizer.base import files
from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.base.names import x_names
from workcycle.optimizer.scenario import loader as _scenario
from workcycle.optimizer.scenario.cycle_fields import point_joints
from workcycle.optimizer.scenario.loader import Scenario
from workcycle.optimizer.search.optimize import optimize
from workcycle.sim.validate.task import check_task

__all__ = ["load_scenario", "parse_x", "read_result", "scenario_beside", "check_fingerprint",
           "task_points", "evaluation_report", "run_search", "optimization_report"]

def load_scenario(path: str | Path | None) -> Scenario:
    """Load a scenario (a path, a shipped name or None for the paper's), reading the arm and
    its torque limits from an MJCF when it names one."""
    from workcycle.sim.plant.robot import READER

    return _scenario.load(path, reader=READER)


def parse_x(text: str, names: tuple[str, ...] = x_names(3), field: str = "x") -> np.ndarray:
    """A decision vector of ``len(names)`` numbers from comma-separated text (``names``: the
    entries', :func:`workcycle.optimizer.base.names.x_names`).

    Raises:
      InputError: ``field``, on a wrong count or a value that is not a finite number.
    """
    parts = text.split(",")
    if len(parts) != len(names):
        raise InputError(field, f"expected {len(names)} comma-separated numbers {','.join(names)}, got {len(parts)}")
    try:
        x = np.array([float(p) for p in parts])
    except ValueError:
        raise InputError(field, f"not a number in {text!r}") from None
    if not np.all(np.isfinite(x)):
        raise InputError(field, f"values must be finite, got {text!r}")
    return x


def _finite_number(v) -> bool:
    try:
        return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
    except OverflowError:  # an integer beyond float range
        return False


def read_result(path: str | Path, dim: int = 6, field: str = "result") -> tuple[np.ndarray, str | None]:
    """x and the scenario fingerprint from a JSON file with a key "x" (``workcycle optimize
    --json``, a run's result.json), read through the one file guard
    (:func:`workcycle.optimizer.base.files.read_text`). A run's result.json whose x is null (no
    candidate passed) gives the cycle its verdict was given on, ``validation.x``.

    Returns:
      (dim,) x, and the file's "fingerprint" (:func:`workcycle.optimizer.scenario.loader.fingerprint`
      of the scenario it was made for), or None where the file has none.
    Raises:
      InputError: ``field``, when the file cannot be read or holds no usable x, or a
        fingerprint that is not a string.
    """
    p = Path(path)
    text = files.read_text(p, field, files.MAX_RESULT_BYTES)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as e:
        raise InputError(field, f"{str(p)!r} is not JSON: {e.msg} at line {e.lineno}") from None
    except (RecursionError, ValueError):  # nesting too deep, or an integer too long
        raise InputError(field, f"{str(p)!r} is not JSON this tool can read") from None
    if not isinstance(data, dict) or "x" not in data:
        raise InputError(field, f"{str(p)!r} has no key \"x\"")
    x = data["x"]
    if x is None and isinstance(data.get("validation"), dict) and "x" in data["validation"]:
        x = data["validation"]["x"]  # a run with no passing candidate: the cycle it replayed
    if isinstance(x, list) and len(x) != dim and all(_finite_number(v) for v in x):
        raise InputError(field, f"x in {str(p)!r} has {len(x)} numbers, this scenario's x has {dim}: the file "
                         "was made for another scenario (name it, e.g. the run folder's scenario.toml)")
    if not isinstance(x, list) or len(x) != dim or not all(_finite_number(v) for v in x):
        shown = str(x) if len(str(x)) <= 60 else (f"a list of {len(x)} entries" if isinstance(x, list)
                                                  else f"a {type(x).__name__}")  # never cut in a number
        raise InputError(field, f"x in {str(p)!r} must be a list of {dim} finite numbers, got {shown}")
    fp = data.get("fingerprint")
    if fp is not None and not isinstance(fp, str):
        raise InputError(field, f"fingerprint in {str(p)!r} must be a string, got {str(fp)[:80]}")
    return np.array(x, dtype=float), fp


def scenario_beside(result: str | Path) -> Path | None:
    """The scenario a result file was made with, where it sits in a run folder: the folder's
    ``scenario.toml`` (the fully resolved scenario, written by ``workcycle run``), or None."""
    beside = Path(result).parent / "scenario.toml"
    return beside if beside.is_file() else None


def check_fingerprint(sc: Scenario, found: str | None, field: str = "result") -> None:
    """Check that a result file's fingerprint (:func:`read_result`) is the scenario's own.

    A file without one (from before fingerprints, or made by hand) is accepted.

    Raises:
      InputError: ``field``, when the file was made for another scenario.
    """
    if found is None:
        return
    own = _scenario.fingerprint(sc)
    if found != own:
        raise InputError(field, f"was made for another scenario (fingerprint {found[:16]!r}, "
                         f"this scenario's is {own[:16]!r})")


def task_points(sc: Scenario) -> dict:
    """Points A and B as given and as solved: "start" and "end" -> {"joints": (n,) [rad]} and,
    for a Cartesian point, also "point" (3,) [m], "near" (n,) [rad] or "reach" and "elbow"
    (what chose the solution), "site" (3,) the end effector's position at the solved joints [m],
    "error" its distance from the point [m] and "moved" (n,) joints minus near [rad]."""
    out = {}
    solved = point_joints(sc.resolved)
    cycle = "cycle" in sc.resolved
    for i, (k, spec) in enumerate(sc.points.items()):
        q = solved[k]
        row = {"joints": q} | ({"label": f"cycle.stops[{i}] ({k})"} if cycle else {})
        if "point" in spec:
            site = arms.end_effector(q, sc.problem.arm)
            row.update({key: spec[key] for key in ("point", "near", "reach", "elbow") if key in spec})
            row.update(site=site, error=float(np.linalg.norm(site - np.array(spec["point"], dtype=float))))
            if "near" in spec and not isinstance(spec["near"], str):  # angles, not a keyframe's name
                row["moved"] = q - np.array(spec["near"], dtype=float)
        out[k] = row
    return out


def evaluation_report(sc: Scenario, x: np.ndarray) -> dict:
    """Everything `workcycle evaluate` reports about one decision vector x: (dim,)."""
    pr = sc.problem
    ev = pr.evaluate(x, refine="all")
    tm = pr.timing(x[None, :])
    return {
        "x": x,
        "f": float(ev.f[0]),
        "cycle_time": float(ev.cycle_time[0]),
        "P": ev.P[0],
        "peak_torque": ev.peak_torque[0],
        "peak_time": ev.peak_time[0],
        "sampled_peak_torque": ev.sampled_peak[0],
        "torque_limit": pr.torque_limit,
        "effective_torque_limit": pr.effective_torque_limit,
        "feasible": bool(ev.feasible[0]),
        "violations": ev.violations(0),
        "task": task_points(sc),
        "q_start": pr.q_start,
        "q_end": pr.q_end,
        "path": pr.path,
        "duration": tm.duration[0],
        "cruise_time": tm.cruise[0],
    } | ({"moves": rows} if (rows := pr.move_rows(x)) else {})


def run_search(sc: Scenario, seed: int, algorithm: str, particles=None, iterations=None,
               progress: bool = False):
    """Run the scenario's search; returns (PSOResult, wall seconds).

    With ``progress``, a bar on stderr follows the evaluations and is erased at the end (the
    search may stop before its budget). The task is checked first
    (:func:`workcycle.sim.validate.task.check_task`): a point outside a joint's range, or bodies
    that touch, is an InputError before any evaluation.
    """
    from tqdm import tqdm  # the bar: only a search draws one

    check_task(sc)
    budget = sc.search.max_evaluations
    if algorithm == "paper":
        budget = min(budget, (particles or sc.search.particles) * (iterations or sc.search.iterations))
    with tqdm(total=budget, disable=not progress, leave=False, file=sys.stderr, unit=" evaluations",
              dynamic_ncols=True) as bar:
        def callback(log) -> None:
            bar.update(min(log.evaluations, budget) - bar.n)
            bar.set_postfix_str(f"best f {log.best_f:.2f} ({'feasible' if log.best_feasible else 'infeasible'})",
                                refresh=False)

        t0 = time.perf_counter()
        res = optimize(sc.problem, np.random.default_rng(seed), algorithm, particles=particles,
                       iterations=iterations, search=sc.search, callback=callback)
    return res, time.perf_counter() - t0


def optimization_report(sc: Scenario, res, seed: int, elapsed: float) -> dict:
    """What `workcycle optimize` reports: the best point's evaluation and the search's record."""
    r = evaluation_report(sc, res.x)
    return {
        "x": res.x,
        "f": r["f"],
        "cycle_time": r["cycle_time"],
        "peak_torque": r["peak_torque"],
        "torque_limit": r["torque_limit"],
        "feasible": r["feasible"],
        "violations": r["violations"],
        "task": r["task"],
        **({"moves": r["moves"]} if "moves" in r else {}),
        "evaluations": res.evaluations,
        "iterations": res.iterations,
        "status": res.status.name.lower(),
        "stop_reason": res.status.message,
        "seed": seed,
        "algorithm": res.algorithm,
        "scenario": sc.name,
        "fingerprint": _scenario.fingerprint(sc),
        "elapsed_s": elapsed,
        "history": [h.as_dict() for h in res.history],
    }
