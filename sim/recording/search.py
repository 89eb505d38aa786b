"""The search's and the candidates' part of a run's recording (:mod:`workcycle.sim.recording.run`).

Each is logged twice: as scalars on its own timeline, for a user's own plots and queries, and as
static charts (:mod:`workcycle.sim.recording.chart`) that the default blueprint shows, populated on
any timeline (the viewer plots a time series against the active timeline only, and a run's
recording opens on ``time``).

**Timelines.** ``iteration``: the search's iteration number n (a sequence), from
``IterLog.iteration``. ``candidate``: the candidate's ``index`` (a sequence).

**Entities.** These paths are stable; tests and users rely on them.

Search convergence (on ``iteration``, Scalars):

* ``search/best_f``: f of the best point (without penalty).
* ``search/best_penalty``: the paper's penalty F of the best point (0 for the default search).
* ``search/best_violation``: Σ max(σ_k, 0) of the best point.
* ``search/spread``: the swarm's spread, as a fraction of the search box.
* ``search/best_feasible``: 1 if the best point is feasible, else 0.
* ``search/evaluations``: objective evaluations so far.
* ``search/best_x/{v1..vn}`` [rad/s], ``search/best_x/{t1..tn}`` [s]: the best point
  (and ``search/best_x/{ta1..tan,tz1..tzn}`` [s] when the profile's shape is free), named by
  :func:`workcycle.optimizer.base.names.x_names`.
* ``search/phase``: TextLog, one entry at each iteration where the phase changes.

Search charts (static, against the iteration), each a chart tree of :mod:`workcycle.sim.recording.chart`:

* ``search/chart/f_gap``: f - f_best of the best point [N²·m²·s], log scale, one trace per phase
  (swarm, polish), and the iterations whose best is infeasible as red markers at |f - f_best|;
  f_best is the cheapest feasible best f (the cheapest best when none is feasible).
* ``search/chart/violation``: the best point's violation and penalty, log scale (a note when both
  are 0 throughout).
* ``search/chart/spread``: the swarm's spread [fraction of the box], log scale.
* ``search/chart/velocities``: the best v_i [rad/s]; ``search/chart/times``: the best t_i [s] (and
  t_a,i, t_z,i with a free shape).
* ``search/summary``: static TextDocument (markdown) of the search
  (:func:`workcycle.sim.recording.text.search_markdown`).

Candidates:

* ``candidates/table``: static TextDocument (markdown), one row per candidate: x (v and t of n
  entries each, and t_a and t_z when the shape is free), f, t_k, the analytic and the simulated
  verdict and the reasons (:func:`workcycle.sim.recording.text.candidates_markdown`).
* ``candidates/chart/f``: f of each candidate minus that of the replayed cycle [N²·m²·s];
  ``candidates/chart/cycle_time``: t_k minus that of the replayed cycle [ms]; markers green for a
  candidate that passed the replay, red for one that failed.
* ``candidates/f``, ``candidates/cycle_time`` [s], ``candidates/feasible``,
  ``candidates/passed``: Scalars on the ``candidate`` timeline (verdicts as 1 or 0).
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from workcycle.optimizer.base.names import entry_unit, is_cycle, is_profile, x_names
from workcycle.optimizer.search.swarm import IterLog
from workcycle.sim.recording.chart import Trace, chart_view, log_chart
from workcycle.sim.recording.helpers import log_series
from workcycle.sim.recording.palette import BLUE, GREEN, GREY, ORANGE, PURPLE, RED, joint_color, lighter
from workcycle.sim.recording.text import candidates_markdown, search_markdown

__all__ = ["check_candidates", "log_candidates", "log_search", "search_tabs"]

# Line width of the search's scalars [ui points], and the per-candidate scalars' marker size.
_WIDTH, _MARKER_SIZE = 1.5, 4.0
# Charts: the candidates' markers, the infeasible iterations' markers [ui points].
_CANDIDATE_MARKER, _INFEASIBLE_MARKER = 6.0, 1.5
# Share of the span added around the candidates' markers, so that none sits on the frame.
_CANDIDATE_PAD = 0.15
# Colours of the phases in the f - f_best chart.
_PHASE_COLORS = {"swarm": BLUE, "polish": PURPLE}


def search_tabs() -> list:
    """The two tabs of the run's layout for the search and the candidates (static charts only)."""
    search = rrb.Grid(
        chart_view("search/chart/f_gap", "f − f_best of the best point (log)"),
        chart_view("search/chart/violation", "Violation and penalty of the best point (log)"),
        chart_view("search/chart/spread", "Swarm spread (log)"),
        chart_view("search/chart/velocities", "Best x: velocities v_i [rad/s]"),
        chart_view("search/chart/times", "Best x: times [s]"),
        rrb.TextDocumentView(origin="search/summary", name="Search"),
        grid_columns=2, name="Search convergence")
    candidates = rrb.Vertical(
        rrb.TextDocumentView(origin="candidates/table", name="Candidates: verdicts"),
        rrb.Horizontal(chart_view("candidates/chart/f", "f of each candidate − f of the replayed ★"),
                       chart_view("candidates/chart/cycle_time", "t_k of each candidate − t_k of the replayed ★")),
        row_shares=[1, 1], name="Candidates")
    return [search, candidates]


def check_candidates(candidates, n: int, names: tuple[str, ...] | None = None) -> list[dict]:
    """The candidates as dicts with ``x`` as an array, checked for an arm of n joints.

    names: x's entries (the spline's, whose x has n·K + 1); None: an x of 2n or 4n.

    Raises:
      ValueError: a candidate lacks a key, or its x has neither 2n nor 4n entries (nor len(names)).
    """
    out = []
    for k, c in enumerate(candidates):
        missing = [key for key in ("index", "x", "f", "cycle_time", "feasible", "passed", "reasons") if key not in c]
        if missing:
            raise ValueError(f"candidates[{k}]: missing key {missing[0]!r}")
        x = np.asarray(c["x"], dtype=float)
        if names is not None and not is_profile(names):
            if x.shape != (len(names),):
                raise ValueError(f"candidates[{k}].x: expected {len(names)} numbers, got shape {x.shape}")
        elif x.shape not in ((2 * n,), (4 * n,)):
            raise ValueError(f"candidates[{k}].x: expected {2 * n} or {4 * n} numbers, got shape {x.shape}")
        out.append({**c, "x": x})
    return out


def _log_search_series(rec, history: list[IterLog], n: int, shape_free: bool, names=None) -> None:
    it = rr.TimeColumn("iteration", sequence=np.array([h.iteration for h in history], dtype=np.int64))
    cols = {
        "best_f": ("best f", [h.best_f for h in history], BLUE),
        "best_penalty": ("penalty F of the best", [h.best_penalty for h in history], RED),
        "best_violation": ("violation of the best", [h.best_violation for h in history], ORANGE),
        "spread": ("swarm spread [box fraction]", [h.spread for h in history], GREEN),
        "best_feasible": ("best is feasible (1/0)", [float(h.best_feasible) for h in history], PURPLE),
        "evaluations": ("evaluations", [float(h.evaluations) for h in history], GREY),
    }
    for key, (name, values, color) in cols.items():
        log_series(rec, f"search/{key}", [it], values, name, color, width=_WIDTH)
    bx = np.array([np.asarray(h.best_x, dtype=float) for h in history])
    for m, key in enumerate(names or x_names(n, shape_free)):
        unit = entry_unit(key)
        log_series(rec, f"search/best_x/{key}", [it], bx[:, m], f"{key} [{unit}]", joint_color(m % n), width=_WIDTH)
    phases = [h.phase for h in history]
    change = [k for k in range(len(history)) if k == 0 or phases[k] != phases[k - 1]]
    rec.send_columns("search/phase",
                     indexes=[rr.TimeColumn("iteration", sequence=[history[k].iteration for k in change])],
                     columns=rr.TextLog.columns(text=[f"phase: {phases[k]}" for k in change],
                                                level=["INFO"] * len(change)))


def _where(mask, values) -> np.ndarray:
    return np.where(mask, values, np.nan)


def _log_search_charts(rec, history: list[IterLog], n: int, shape_free: bool, names=None) -> None:
    it = np.array([h.iteration for h in history], dtype=float)
    f = np.array([h.best_f for h in history], dtype=float)
    feas = np.array([bool(h.best_feasible) for h in history])
    phase = np.array([h.phase for h in history])
    f_best = float(np.min(f[feas])) if feas.any() else float(np.min(f))
    gap = f - f_best
    traces = [Trace(it, _where((phase == p) & feas, gap), f"{p}", _PHASE_COLORS.get(p, GREY))
              for p in dict.fromkeys(phase)]
    if not feas.all():
        traces.append(Trace(it, _where(~feas, np.abs(gap)), "best infeasible", RED, width=0.0,
                            marker=_INFEASIBLE_MARKER))
    reached = int(it[np.flatnonzero(feas & (f == f_best))[0]]) if feas.any() else None
    note = "" if np.any(gap > 0) else "f = f_best at every iteration"
    log_chart(rec, "search/chart/f_gap", traces, x_name="iteration",
              y_name=f"f − f_best [N²·m²·s], f_best = {f_best:.6g}" + (f" (iteration {reached})" if reached else ""),
              log_y=True, note=note)
    vio = np.array([h.best_violation for h in history], dtype=float)
    pen = np.array([h.best_penalty for h in history], dtype=float)
    traces = [Trace(it, v, name, c) for v, name, c in ((vio, "violation Σ max(σ, 0)", ORANGE),
                                                        (pen, "penalty F [N²·m²·s]", RED)) if np.any(v > 0)]
    log_chart(rec, "search/chart/violation", traces, x_name="iteration", y_name="violation, penalty", log_y=True,
              note="" if traces else "0 at every iteration: the best point was always feasible",
              x_range=None if traces else (float(it[0]), float(it[-1])))
    spread = np.array([h.spread for h in history], dtype=float)
    log_chart(rec, "search/chart/spread", [Trace(it, spread, "spread", GREEN)], x_name="iteration",
              y_name="swarm spread [fraction of the box]", log_y=True)
    bx = np.array([np.asarray(h.best_x, dtype=float) for h in history])
    if names is not None and is_cycle(names):  # a cycle's: m1.v1 … — every move's, coloured by joint
        joint = [int(re.search(r"(\d+)$", name).group(1)) - 1 for name in names]
        for key, group, y_name in (("velocities", "v", "best v_i of each move [rad/s]"),
                                   ("times", "t", "best t_i of each move [s]")):
            log_chart(rec, f"search/chart/{key}", [Trace(it, bx[:, m], name, joint_color(joint[m]))
                                                   for m, name in enumerate(names)
                                                   if re.fullmatch(group + r"\d+", name.split(".")[1])],
                      x_name="iteration", y_name=y_name)
        return
    if names is not None and not is_profile(names):  # the spline: its control points, then T
        joint = [int(name[1:].split("_")[0]) - 1 for name in names[:-1]]
        log_chart(rec, "search/chart/velocities", [Trace(it, bx[:, m], names[m], joint_color(joint[m]))
                                                   for m in range(len(names) - 1)],
                  x_name="iteration", y_name="best control points q_j,k [rad]")
        log_chart(rec, "search/chart/times", [Trace(it, bx[:, -1], "T", joint_color(0))], x_name="iteration",
                  y_name="best duration T [s]")
        return
    names = x_names(n, shape_free)
    log_chart(rec, "search/chart/velocities", [Trace(it, bx[:, m], names[m], joint_color(m)) for m in range(n)],
              x_name="iteration", y_name="best v_i [rad/s]")
    times = [Trace(it, bx[:, m], names[m], joint_color(m % n) if m < 2 * n else lighter(joint_color(m % n), 0.4),
                   width=_WIDTH if m < 2 * n else 1.0) for m in range(n, len(names))]
    log_chart(rec, "search/chart/times", times, x_name="iteration",
              y_name="best t_i" + (", t_a,i, t_z,i" if shape_free else "") + " [s]")


def log_search(rec: rr.RecordingStream, history: Sequence[IterLog], n: int, shape_free: bool,
               names: tuple[str, ...] | None = None) -> None:
    """Log the search's convergence: its scalars on ``iteration``, its charts and its summary.

    Args:
      history: the IterLog entries, in order (nothing but the summary is logged when empty).
      n: the number of joints; shape_free: x has 4n entries (t_a and t_z too).
      names: x's entries (the problem's x_names); None: those of n and shape_free.
    """
    history = list(history)
    rec.log("search/summary", rr.TextDocument(search_markdown(history), media_type=rr.MediaType.MARKDOWN),
            static=True)
    if not history:
        return
    _log_search_series(rec, history, n, shape_free, names)
    _log_search_charts(rec, history, n, shape_free, names)


def log_candidates(rec: rr.RecordingStream, cands: list[dict], replay, n: int, shape_free: bool,
                   names: tuple[str, ...] | None = None) -> None:
    """Log the candidates: the table, the two charts and their scalars on ``candidate``.

    Args:
      cands: as :func:`check_candidates` returns them.
      replay: the replayed cycle's ``x`` (d,) [rad/s, s] (its row is starred), ``cycle_time`` [s];
        its f is the candidate's of the same x.
      n: the number of joints; shape_free: x has 4n entries; names: x's entries (or None).
    """
    shown_x = np.asarray(replay.x, dtype=float)
    table = candidates_markdown(cands, shown_x, n, shape_free, names)
    rec.log("candidates/table", rr.TextDocument(table, media_type=rr.MediaType.MARKDOWN), static=True)
    if not cands:
        return
    f = np.array([float(c["f"]) if c["f"] is not None else math.nan for c in cands])
    tk = np.array([float(c["cycle_time"]) for c in cands])
    index = np.array([int(c["index"]) for c in cands])
    passed = np.array([bool(c["passed"]) for c in cands])
    shown = [k for k, c in enumerate(cands) if np.array_equal(c["x"], shown_x)]
    ref = shown[0] if shown else 0
    ticks = [(float(i), f"#{i}" + (" ★" if k == ref and shown else "")) for k, i in enumerate(index)]
    for key, values, y_name in (("f", f - f[ref], "f − f of the replayed cycle [N²·m²·s]"),
                                ("cycle_time", (tk - tk[ref]) * 1e3, "t_k − t_k of the replayed cycle [ms]")):
        traces = [Trace(index, _where(passed == ok, values), name, color, width=0.0, marker=_CANDIDATE_MARKER)
                  for ok, name, color in ((True, "passed", GREEN), (False, "FAILED", RED)) if np.any(passed == ok)]
        log_chart(rec, f"candidates/chart/{key}", traces, x_name="candidate (★: replayed here)", y_name=y_name,
                  x_ticks=ticks, pad=_CANDIDATE_PAD)
    idx = rr.TimeColumn("candidate", sequence=index.astype(np.int64))
    log_series(rec, "candidates/f", [idx], f, "f", BLUE, marker_size=_MARKER_SIZE)
    log_series(rec, "candidates/cycle_time", [idx], tk, "t_k [s]", ORANGE, marker_size=_MARKER_SIZE)
    log_series(rec, "candidates/feasible", [idx], [float(bool(c["feasible"])) for c in cands], "feasible (1/0)",
               PURPLE, marker_size=_MARKER_SIZE)
    log_series(rec, "candidates/passed", [idx], passed.astype(float), "passed (1/0)", GREEN,
               marker_size=_MARKER_SIZE)
