"""A Rerun recording of the cost-time front of `workcycle pareto`.

:func:`write_front_recording` writes an ``.rrd`` file with a default blueprint: the front as a
chart of f against t_k, a table of its points and the sweep, and charts of the front points'
peak torques, RMS torque and slopes and of the sweep. Every view is a static chart
(:mod:`workcycle.sim.recording.chart`) or a document, so each shows whole on opening, on any timeline.
The application id is :data:`workcycle.sim.recording.helpers.FRONT_APPLICATION_ID`
(``workcycle-pareto``), and the blueprint depends on no data. The building blocks and colours
are shared with the run's recording (:mod:`workcycle.sim.recording.helpers`, :mod:`workcycle.sim.recording.palette`).

**Timelines** (for a user's own plots; the default layout needs none).

* ``front_point``: the front index (a sequence, 0 is the shortest cycle).
* ``cycle_time``: the front point's t_k (a duration).
* ``cap``: the swept cap t^(k) (a duration).

**Entities.** These paths are stable; tests and users rely on them. ``j{i}`` is joint i = 1 .. n,
for an arm of n joints (3 for the paper's arm): n is the length of the front points' ``torque_limit``.

* ``front/f``: the front, f [N²·m²·s] (a line); ``front/passed/f`` and ``front/failed/f``: the
  points by verdict (markers). On ``front_point`` and ``cycle_time``.
* ``front/cycle_time`` [s], ``front/cap`` [s], ``front/peak_torque/j{i}`` [N·m],
  ``front/torque_limit/j{i}`` [N·m], ``front/rms_torque`` (weighted RMS torque) [N·m],
  ``front/passed_flag`` (1/0), on the same two timelines;
  ``front/slope`` df/dt_k [N²·m²] at the longer point of each pair.
* ``sweep/best_f``: f of the best front point admissible under each cap; ``sweep/search_f``
  and ``sweep/search_cycle_time`` [s]: each feasible search's own result. On ``cap``.
* Charts (static; each a chart tree of :mod:`workcycle.sim.recording.chart`):

  * ``front/chart``: f [N²·m²·s] against t_k [s]: the front points (green: passed the replay,
    red: failed, labelled with their index), the front as a step (the cheapest known cycle with
    t_k at most the abscissa), every cap's own search result, and the shortest cycle the velocity
    limits allow.
  * ``front/chart_peaks``: each point's peak |M_i| as a share of M_max,i [%] against t_k, 100 % marked.
  * ``front/chart_rms``: the weighted RMS torque [N·m] against t_k.
  * ``front/chart_slope``: df/dt_k [N²·m²] between neighbouring points, at the middle of each pair.
  * ``sweep/chart_f``: each cap's search result f and the best front f under the cap, against the cap [s].
  * ``sweep/chart_cycle_time``: each cap's search result t_k against the cap [s], with t_k = cap.

* ``front/table``: static markdown table of the front and the sweep, the failures' reasons below it.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from workcycle.optimizer.scenario.loader import Scenario
from workcycle.sim.recording.chart import Trace, chart_view, log_chart
from workcycle.sim.recording.helpers import FRONT_APPLICATION_ID, duration_column, log_series, panels, rrd_file
from workcycle.sim.recording.palette import BLUE, GREEN, GREY, PURPLE, RED, joint_color, lighter

__all__ = ["write_front_recording"]

# Series styles [ui points].
_LINE_WIDTH, _MARKER_SIZE = 1.5, 6.0
# Charts [ui points]: the front points' markers, the other searches' markers.
_FRONT_MARKER, _SEARCH_MARKER = 6.0, 4.0
# Share of the span added around the charts' markers, so that none sits on the frame.
_PAD = 0.08
# The front's step runs on past its last point by this share of the swept range (it holds for
# any longer cycle).
_STEP_RUN_ON = 0.04
_SEARCH_COLOR = (170, 170, 170)
# f values this close, relative to their size, are one f (as the chart's axis takes them).
_SAME_F = 1e-9


def _front_markdown(sc: Scenario, front, rows, slopes, t_fast) -> str:
    lines = [f"# {sc.name}: cost-time front", "",
             (f"{len(front)} front point(s), {sum(p.passed for p in front)} passed the MuJoCo replay. "
              f"Shortest cycle the velocity limits allow: {t_fast:.4f} s."), "",
             "| # | t_k [s] | f [N²·m²·s] | RMS [N·m] | df/dt_k [N²·m²] | cap [s] | replay |",
             "|---|---|---|---|---|---|---|"]
    for p in front:
        slope = "–" if p.index == 0 else f"{slopes[p.index - 1]['df_dt']:.1f}"
        lines.append(f"| {p.index} | {p.cycle_time:.4f} | {p.f:.2f} | {p.rms_torque:.2f} | {slope} | {p.cap:.4f} "
                     f"| {'passed' if p.passed else 'FAILED'} |")
    failed = [p for p in front if not p.passed]
    if failed:
        lines += ["", "Why the failed points failed:", ""]
        lines += [f"- #{p.index}: " + "; ".join(p.reasons) for p in failed]
    if front:
        lines += ["", "Peak |M_i| [N·m] of each point: "
                  + "; ".join(f"#{p.index}: " + ", ".join(f"{a:.2f}" for a in p.peak_torque) for p in front)]
    lines += ["", "## Sweep", "", "| cap [s] | search | best front point |", "|---|---|---|"]
    for r in rows:
        fd = r.found
        what = ("skipped" if fd is None else f"f {fd.f:.2f}, t_k {fd.cycle_time:.4f} s" if fd.feasible
                else "no feasible cycle")
        lines.append(f"| {r.cap:.4f} | {what} | {'–' if r.best is None else f'#{r.best}'} |")
    return "\n".join(lines) + "\n"


def _joint_count(front) -> int:
    """The number of joints n of the front's points (not empty): their torque_limit has n entries."""
    n = len(front[0].torque_limit)
    for p in front:
        if np.shape(p.peak_torque) != (n,) or np.shape(p.torque_limit) != (n,):
            raise ValueError(f"front[{p.index}]: peak_torque and torque_limit: expected shape ({n},), got "
                             f"{np.shape(p.peak_torque)} and {np.shape(p.torque_limit)}")
    return n


def _front_indexes(sel) -> list[rr.TimeColumn]:
    return [rr.TimeColumn("front_point", sequence=[p.index for p in sel]),
            duration_column("cycle_time", [p.cycle_time for p in sel])]


def _log_front(rec, front, slopes) -> None:
    idx = _front_indexes(front)
    log_series(rec, "front/f", idx, [p.f for p in front], "front f [N²·m²·s]", BLUE, width=_LINE_WIDTH)
    for key, color in (("passed", GREEN), ("failed", RED)):
        sel = [p for p in front if p.passed == (key == "passed")]
        if sel:
            log_series(rec, f"front/{key}/f", _front_indexes(sel), [p.f for p in sel],
                       f"f, validation {key}", color, marker_size=_MARKER_SIZE)
    log_series(rec, "front/cycle_time", idx, [p.cycle_time for p in front], "t_k [s]", BLUE,
               marker_size=_MARKER_SIZE)
    log_series(rec, "front/cap", idx, [p.cap for p in front], "cap t^(k) [s]", GREY, marker_size=_MARKER_SIZE)
    log_series(rec, "front/rms_torque", idx, [p.rms_torque for p in front],
               "weighted RMS torque [N·m]", PURPLE, marker_size=_MARKER_SIZE)
    log_series(rec, "front/passed_flag", idx, [float(p.passed) for p in front], "passed (1/0)",
               GREEN, marker_size=_MARKER_SIZE)
    for i in range(_joint_count(front)):
        log_series(rec, f"front/peak_torque/j{i + 1}", idx, [p.peak_torque[i] for p in front],
                   f"peak |M{i + 1}| [N·m]", joint_color(i), marker_size=_MARKER_SIZE)
        log_series(rec, f"front/torque_limit/j{i + 1}", idx, [p.torque_limit[i] for p in front],
                   f"M{i + 1},max [N·m]", lighter(joint_color(i)), width=_LINE_WIDTH)
    if len(front) > 1:
        log_series(rec, "front/slope", _front_indexes(front[1:]), [s["df_dt"] for s in slopes],
                   "df/dt_k [N²·m²]", PURPLE, marker_size=_MARKER_SIZE)


def _log_front_charts(rec, front, rows, slopes, t_fast) -> None:
    tk = np.array([p.cycle_time for p in front])
    f = np.array([p.f for p in front])
    passed = np.array([bool(p.passed) for p in front])
    others = [r.found for r in rows if r.found is not None and r.found.feasible]
    caps = [r.cap for r in rows]
    t_end = max(caps + [tk[-1]]) if front else max(caps + [t_fast])
    t_end += _STEP_RUN_ON * (t_end - t_fast)
    shown = np.concatenate([f, [o.f for o in others]]) if (front or others) else np.array([0.0, 1.0])
    lo, hi = float(np.min(shown)), float(np.max(shown))
    if hi - lo <= _SAME_F * max(abs(hi), 1.0):  # one f: the line spans the chart's ±10 % around it
        lo, hi = lo - 0.1 * abs(lo) - 1.0, hi + 0.1 * abs(hi) + 1.0
    # drawn downwards, so that its name sits at its foot, where the front is not
    traces = [Trace([t_fast, t_fast], [hi, lo], f"shortest cycle the velocity limits allow: {t_fast:.3f} s",
                    GREY, width=1.0)]
    if others:
        traces.append(Trace([o.cycle_time for o in others], [o.f for o in others], "each cap's search",
                            _SEARCH_COLOR, width=0.0, marker=_SEARCH_MARKER))
    if front:
        # the front as a step: the cheapest known cycle with t_k <= the abscissa
        sx = np.repeat(np.append(tk, t_end), 2)[1:-1]
        traces.append(Trace(sx, np.repeat(f, 2), "front: cheapest cycle with t_k ≤ x", BLUE))
        for ok, name, color in ((True, "passed the replay", GREEN), (False, "FAILED the replay", RED)):
            if np.any(passed == ok):
                traces.append(Trace(tk, np.where(passed == ok, f, np.nan), name, color, width=0.0,
                                    marker=_FRONT_MARKER, point_labels=[f"#{p.index}" for p in front]))
    log_chart(rec, "front/chart", traces, x_name="cycle time t_k [s]", y_name="cost f [N²·m²·s]", pad=_PAD,
              note="" if front else "no search found a feasible cycle")
    if not front:
        return
    n = _joint_count(front)
    share = np.array([np.asarray(p.peak_torque) / np.asarray(p.torque_limit) * 100 for p in front])
    peaks = [Trace([tk[0], tk[-1]] if len(tk) > 1 else [tk[0] - 0.01, tk[0] + 0.01], [100.0, 100.0],
                   "limit", RED, width=1.0)]
    peaks += [Trace(tk, share[:, i], f"M{i + 1}", joint_color(i), width=1.0, marker=3.0) for i in range(n)]
    log_chart(rec, "front/chart_peaks", peaks, x_name="cycle time t_k [s]", y_name="peak |M_i| / M_max,i [%]",
              pad=_PAD)
    log_chart(rec, "front/chart_rms", [Trace(tk, [p.rms_torque for p in front], "RMS", PURPLE, marker=4.0)],
              x_name="cycle time t_k [s]", y_name="weighted RMS torque [N·m]", pad=_PAD)
    mid = [(s["cycle_time"][0] + s["cycle_time"][1]) / 2 for s in slopes] if len(front) > 1 else []
    log_chart(rec, "front/chart_slope", [Trace(mid, [s["df_dt"] for s in slopes], "df/dt_k", PURPLE, marker=4.0)]
              if mid else [], x_name="cycle time t_k [s], middle of each pair", y_name="df/dt_k [N²·m²]", pad=_PAD,
              note="" if mid else "one point: no slope", x_range=None if mid else (tk[0] - 0.5, tk[0] + 0.5))


def _log_sweep_charts(rec, rows) -> None:
    feas = [r for r in rows if r.found is not None and r.found.feasible]
    best = [r for r in rows if r.best is not None]
    searched = [r for r in rows if r.found is not None]
    caps = [r.cap for r in rows]
    traces = []
    if best:
        traces.append(Trace([r.cap for r in best], [r.best_f for r in best], "best front f under the cap", BLUE))
    if feas:
        traces.append(Trace([r.cap for r in feas], [r.found.f for r in feas], "this cap's search", _SEARCH_COLOR,
                            width=0.0, marker=_SEARCH_MARKER))
    misses = [r.cap for r in searched if not r.found.feasible]
    bare = [r.cap for r in rows if r.best is None]  # no cycle found is admissible under these caps
    note = ", ".join(([f"no cycle found is admissible under caps ≤ {max(bare):.3f} s"] if bare else [])
                     + ([f"{len(misses)} cap(s) whose own search found none"] if misses else []))
    log_chart(rec, "sweep/chart_f", traces, x_name="cap t^(k) [s]", y_name="f [N²·m²·s]", pad=_PAD, note=note,
              x_range=(min(caps), max(caps)))
    traces = [Trace([min(caps), max(caps)], [min(caps), max(caps)], "t_k = cap", GREY, width=1.0)]
    if feas:
        traces.append(Trace([r.cap for r in feas], [r.found.cycle_time for r in feas], "this cap's search: t_k",
                            _SEARCH_COLOR, width=0.0, marker=_SEARCH_MARKER))
    log_chart(rec, "sweep/chart_cycle_time", traces, x_name="cap t^(k) [s]", y_name="t_k of the search [s]",
              pad=_PAD, x_range=(min(caps), max(caps)))


def _log_sweep(rec, rows) -> None:
    best = [r for r in rows if r.best is not None]
    if best:
        log_series(rec, "sweep/best_f", [duration_column("cap", [r.cap for r in best])], [r.best_f for r in best],
                   "best front f under the cap [N²·m²·s]", BLUE, width=_LINE_WIDTH)
    feas = [r for r in rows if r.found is not None and r.found.feasible]
    if feas:
        cap = [duration_column("cap", [r.cap for r in feas])]
        log_series(rec, "sweep/search_f", cap, [r.found.f for r in feas], "this cap's search: f", GREY,
                   marker_size=_MARKER_SIZE)
        log_series(rec, "sweep/search_cycle_time", cap, [r.found.cycle_time for r in feas],
                   "this cap's search: t_k [s]", GREY, marker_size=_MARKER_SIZE)


def _blueprint() -> rrb.Blueprint:
    points = rrb.Vertical(chart_view("front/chart_rms", "Weighted RMS torque of each front point"),
                          chart_view("front/chart_slope", "Slope df/dt_k between neighbours"), name="Front points")
    sweep = rrb.Vertical(chart_view("sweep/chart_f", "Each cap's search: f"),
                         chart_view("sweep/chart_cycle_time", "Each cap's search: t_k"), name="Sweep")
    right = rrb.Tabs(rrb.TextDocumentView(origin="front/table", name="Table"), points, sweep, active_tab=0)
    left = rrb.Vertical(chart_view("front/chart", "Cost-time front: f against t_k (green: passed the MuJoCo replay)"),
                        chart_view("front/chart_peaks", "Peak torque of each front point, as a share of its limit"),
                        row_shares=[3, 2])
    return rrb.Blueprint(rrb.Horizontal(left, right, column_shares=[3, 2]), *panels("front_point"))


def write_front_recording(path, sc: Scenario, front: Sequence, rows: Sequence, slopes: Sequence[dict],
                          t_fast: float, *, recording_id: str | None = None) -> Path:
    """Write the front as a Rerun recording with a default blueprint.

    The entities and timelines are listed in the module docstring.

    Args:
      path: the .rrd file to write (its folder must exist). An existing file is replaced.
      sc: the scenario (its name titles the recording and the table).
      front: the front's points in increasing t_k (:class:`workcycle.sim.jobs.pareto.FrontPoint`, or
        objects with its attributes): ``index``, ``cap`` [s], ``f`` [N²·m²·s], ``cycle_time`` [s],
        ``peak_torque`` (n,) [N·m], ``torque_limit`` (n,) [N·m] (n joints, the same for every point),
        ``rms_torque`` [N·m], ``passed`` and ``reasons``.
      rows: the sweep's caps in increasing cap (:class:`workcycle.optimizer.search.pareto.SweepCap`): ``cap``
        [s], ``found`` (None when skipped; else with ``f``, ``cycle_time``, ``feasible``),
        ``best`` (a front index or None) and ``best_f``.
      slopes: df/dt_k between neighbouring front points, one dict per pair with ``cycle_time``
        [t_i, t_i+1] [s] and ``df_dt`` [N²·m²] (``workcycle.optimizer.search.pareto.slopes(front)``).
      t_fast: the shortest cycle the velocity limits allow [s].
      recording_id: the Rerun recording id; None lets Rerun draw one.
    Returns:
      The path written.
    Raises:
      ValueError: the front's points do not all have n peak torques and n limits, or rows is empty.
      FileNotFoundError: the folder of path does not exist.
      OSError: the file was not written.
    On any error the partial file is removed.
    """
    path = Path(path)
    if front:
        _joint_count(front)  # check before the file is opened
    if not rows:
        raise ValueError("rows: the sweep has no caps")
    if not path.parent.is_dir():
        raise FileNotFoundError(f"recording: no such folder {str(path.parent)!r}")
    with rrd_file(path, _blueprint(), f"{sc.name}: cost-time front, {len(front)} point(s)", FRONT_APPLICATION_ID,
                  recording_id) as rec:
        if front:
            _log_front(rec, front, slopes)
        _log_front_charts(rec, front, rows, slopes, t_fast)
        _log_sweep(rec, rows)
        _log_sweep_charts(rec, rows)
        rec.log("front/table", rr.TextDocument(_front_markdown(sc, front, rows, slopes, t_fast),
                                               media_type=rr.MediaType.MARKDOWN), static=True)
    return path
