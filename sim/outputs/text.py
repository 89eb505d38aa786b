"""The text the commands print: one formatter per command's report.

Each takes the report a job returned (:mod:`workcycle.sim.jobs.commands`, :mod:`workcycle.sim.jobs.pipeline`,
:mod:`workcycle.sim.jobs.pareto`) and returns lines for a terminal; none computes anything new.
"""

from __future__ import annotations

import shlex
import shutil
import sys
from pathlib import Path

import numpy as np

from workcycle.optimizer.base.names import constraint_unit, entry_text, is_profile
from workcycle.optimizer.scenario.loader import Scenario
from workcycle.optimizer.search.pareto import STOP_AFTER_INFEASIBLE

__all__ = ["viewer_command", "task_lines", "title", "verdict_line", "format_evaluation", "format_optimization",
           "format_run", "format_front"]


def _printable(text: str) -> str:
    """text as it can be shown on a terminal: control characters escaped."""
    return text if text.isprintable() else text.encode("unicode_escape").decode("ascii")


def viewer_command() -> str:
    """How to start the Rerun viewer from any shell: ``rerun`` where it is on PATH as this
    interpreter's own, else the full path of the one installed beside this interpreter (a venv
    that is not active), else ``python -m rerun`` with this interpreter."""
    beside = Path(sys.executable).parent / "rerun"
    found = shutil.which("rerun")
    if found is not None and beside.exists() and Path(found).resolve() == beside.resolve():
        return "rerun"
    if beside.exists():
        return shlex.quote(str(beside))
    return f"{shlex.quote(sys.executable)} -m rerun"


def title(sc: Scenario) -> str:
    """``scenario <name> (<file>)``: the scenario a report is about."""
    return f"scenario {sc.name}" + (f" ({_printable(str(sc.source))})" if sc.source else "")


def verdict_line(r: dict) -> str:
    """The analytic verdict of a report with keys feasible and violations."""
    if r["feasible"]:
        return "verdict: feasible"
    viol = ", ".join(f"{k} by {v:.4g} {constraint_unit(k)}" for k, v in r["violations"].items())
    return f"verdict: infeasible: it breaks {viol}"


def _angles(q) -> str:
    return "[" + ", ".join(f"{a:.4f}" for a in q) + "]"


def task_lines(task: dict) -> list[str]:
    """One line per Cartesian task point: the point, what chose the solution, and the joint
    angles solved (task: :func:`workcycle.sim.jobs.commands.task_points`)."""
    out = []
    for k, row in task.items():
        if "point" not in row:
            continue
        point = ", ".join(f"{a:g}" for a in row["point"])
        if "near" in row:
            how = (f"near keyframe {row['near']!r}" if isinstance(row["near"], str)
                   else f"near {_angles(row['near'])}")
        else:
            how = f"reach {row['reach']:+d}, elbow {row['elbow']:+d}"
        line = (f"{row.get('label', 'task.' + k)}: point ({point}) m from {how} -> joints {_angles(row['joints'])} rad"
                f" (site {row['error']:.2g} m from the point")
        if "moved" in row:
            j = int(abs(row["moved"]).argmax())
            line += f"; largest change from near: joint {j + 1} by {row['moved'][j]:+.4f} rad"
        out.append(line + ")")
    return out


def move_lines(moves: list[dict], replayed: list[dict] | None = None) -> list[str]:
    """A cycle's lines per move: its stops, what it carries, when it runs, its cost and torque
    peaks (moves: the analytic rows of CycleProblem.move_rows), and, when replayed (the rows of
    the validation's report), its tracking and arrival errors in MuJoCo."""
    out = []
    for k, m in enumerate(moves):
        peaks = ", ".join(f"{p:.2f}" for p in m["peak_torque"])
        line = (f"  move {m['move']}: {m['from']} -> {m['to']}, {m['payload']:g} kg, t {m['start']:.3f} s + "
                f"{m['duration']:.3f} s, f {m['f']:.2f}, peak |M| [{peaks}] N·m")
        if m["dwell"]:
            line += f"; then {m['dwell']:g} s at {m['to']}, f {m['dwell_f']:.2f}"
        if replayed:
            rp = replayed[k]
            line += (f"; MuJoCo: tracking {float(np.max(rp['max_tracking_error'])):.3g} rad, "
                     f"arrival {rp['arrival_error']:.3g} m")
        out.append(line)
    return out


def format_evaluation(sc: Scenario, r: dict) -> str:
    """The table printed by `workcycle evaluate` (r: :func:`workcycle.sim.jobs.commands.evaluation_report`),
    one line per joint: n is the length of ``r["torque_limit"]``."""
    x, n = r["x"], len(r["torque_limit"])
    lines = [title(sc), *task_lines(r.get("task", {}))]
    if r.get("moves"):  # a cycle: its joints' peaks and integrals over the whole cycle, then each move
        lines.append("joint   peak |M| / limit [N·m]      P_i (the whole cycle)")
        lines += [f"  {i + 1}   {r['peak_torque'][i]:9.4f} / {r['torque_limit'][i]:<8.4g}   {r['P'][i]:10.3f}"
                  for i in range(n)]
    else:
        lines.append("joint   path s   v [rad/s]   start [s]   motion [s]   peak |M| / limit [N·m]      P_i")
    spline = not is_profile(sc.problem.x_names)  # x holds no velocities or starts: every joint starts at 0
    for i in range(0 if r.get("moves") else n):
        v, start = (f"{'–':>9}", f"{0.0:9.4f}") if spline else (f"{x[i]:9.4f}", f"{x[n + i]:9.4f}")
        lines.append(
            f"  {i + 1}   {r['path'][i]:+7.4f}   {v}   {start}   {r['duration'][i]:10.4f}"
            f"   {r['peak_torque'][i]:9.4f} / {r['torque_limit'][i]:<8.4g}   {r['P'][i]:10.3f}"
        )
    lines.append(f"f = {r['f']:.3f}   t_k = {r['cycle_time']:.4f} s")
    lines += move_lines(r.get("moves", []))
    lines.append(verdict_line(r))
    return "\n".join(lines)


def format_optimization(sc: Scenario, rep: dict) -> str:
    """The summary printed by `workcycle optimize`."""
    x = rep["x"]
    form = ",".join(sc.problem.x_names)
    units = "rad/s" if is_profile(sc.problem.x_names) else "rad"
    lines = [
        f"scenario {sc.name}, algorithm {rep['algorithm']}, seed {rep['seed']}: "
        f"{rep['evaluations']} evaluations in {rep['elapsed_s']:.2f} s ({rep['stop_reason']})",
        *task_lines(rep.get("task", {})),
        "x = " + ",".join(entry_text(a) for a in x) + f"   ({form} [{units}, s])",
        f"f = {rep['f']:.3f}   t_k = {rep['cycle_time']:.4f} s",
        *move_lines(rep.get("moves", [])),
        "peak |M| / limit [N·m]: " + "   ".join(
            f"M{i + 1} {p:.4f} / {lim:g}"
            for i, (p, lim) in enumerate(zip(rep["peak_torque"], rep["torque_limit"], strict=True))),
        verdict_line(rep),
    ]
    return "\n".join(lines)


def _robust_lines(rob: dict, chosen) -> list[str]:
    """The robust run's lines: the box's plants, the nominal optimum on them, the price and the
    uniform reserve that would be needed instead."""
    out = []
    rb = rob["robustness"]
    if rb:
        out.append(f"box of plants: {rb['passed']} of {rb['plants']} pass ({rb['vertices_passed']} of "
                   f"{rb['vertices']} vertices), judged on tracking <= {rb['max_tracking_error']:.3g} rad and the "
                   f"final position <= {rb['max_final_error']:.3g} m")
    n = rob["nominal"]
    out.append(f"nominal optimum: f = {n['f']:.2f}, t_k = {n['cycle_time']:.3f} s; on the same plants "
               f"{n['plants_passed']} of {n['plants']} pass ({n['vertices_passed']} of {n['vertices']} vertices)")
    if chosen is not None and "price" in rob:
        p = rob["price"]
        out.append(f"price of robustness: Δf = {p['df']:+.2f} ({100 * p['df'] / n['f']:+.1f} %), "
                   f"Δt_k = {p['dcycle_time']:+.3f} s")
    res = rob["reserve"]
    if res["optimum"]:
        o = res["optimum"]
        out.append(f"a uniform torque_reserve instead: {res['torque_reserve']:.4f} passes the same plants at "
                   f"f = {o['f']:.2f}, t_k = {o['cycle_time']:.3f} s (bisection, {res['probes']} searches of "
                   f"{res['budget']} evaluations)")
    else:
        out.append(f"a uniform torque_reserve instead: none up to {res['searched'][1]:g} passes the same plants")
    return out


def format_run(sc: Scenario, r) -> str:
    """The summary printed by `workcycle run`: candidates, the chosen cycle, its checks."""
    d = r.document
    lines = [f"scenario {sc.name}, seed {d['seed']}, algorithm {d['algorithm']}: "
             f"{d['search']['evaluations']} evaluations, {len(r.candidates)} "
             f"candidate{'' if len(r.candidates) == 1 else 's'} replayed"
             + (f" ({len(d['not_replayed'])} more not replayed: a cheaper one passed)"
                if d.get("not_replayed") else "")]
    lines += task_lines(d.get("task", {}))
    for c in r.candidates:
        verdict = "passed" if c.passed else "FAILED: " + "; ".join(c.reasons)
        lines.append(f"  candidate {c.index}: f {c.f:9.2f}  t_k {c.cycle_time:.3f} s  {verdict}")
    if r.chosen is not None:
        c = r.chosen
        form = ",".join(sc.problem.x_names)
        units = "rad/s" if is_profile(sc.problem.x_names) else "rad"
        lines.append("chosen x = " + ",".join(entry_text(a) for a in c.x) + f"   ({form} [{units}, s])")
        lines.append(f"chosen f = {c.f:.2f}, t_k = {c.cycle_time:.3f} s")
        lines += move_lines(d.get("moves", []), (d["validation"] or {}).get("moves"))
    if d["paper"]:
        p = d["paper"]
        lines.append(f"paper (published): f = {p['f']:.2f}, t_k = {p['cycle_time']:.2f} s; its x* here: "
                     f"f = {p['f_here']:.2f}, t_k = {p['cycle_time_here']:.3f} s, "
                     f"validation {'passed' if p['validation']['passed'] else 'failed'}")
        if r.chosen is not None:
            lines.append(f"  -> {100 * (1 - r.chosen.f / p['f']):.1f} % cheaper and "
                         f"{p['cycle_time'] - r.chosen.cycle_time:.2f} s shorter than the paper")
    if d.get("robust"):
        lines += _robust_lines(d["robust"], r.chosen)
    v = d["validation"]
    if v:
        lines.append("validation checks (value / threshold):")
        for ch in v["checks"]:
            thr = "" if ch["threshold"] is None else f" / {ch['threshold']:.4g}"
            val = "–" if ch["value"] is None else f"{ch['value']:.6g}"
            status = "FAIL" if not ch["passed"] else "warn" if ch.get("warning") else "ok  "
            lines.append(f"  {status} {ch['check']:<17} {val}{thr}"
                         f"  {ch['detail']}")
    t = d["timings_s"]
    lines.append(f"time: kernel {t['compile']:.2f} s, search {t['search']:.2f} s, validation {t['validation']:.2f} s, "
                 f"recording {t['recording']:.2f} s, total {t['total']:.2f} s")
    lines.append(f"run folder: {r.folder}")
    lines.append(f"recording:  {Path(r.folder) / 'recording.rrd'}   (open with: {viewer_command()} "
                 f"{shlex.quote(str(Path(r.folder) / 'recording.rrd'))})")
    if r.chosen is not None:
        lines.append("verdict: passed")
    elif d.get("robust") and "no candidate passed every plant of the box" in d["reasons"]:
        lines.append("verdict: FAILED: no candidate passed every plant of the box")
    elif d["reasons"] and d["reasons"][0] == "the search found no feasible cycle":
        lines.append("verdict: FAILED: the search found no feasible cycle (its best is replayed above)")
    else:
        lines.append("verdict: FAILED: no candidate passed validation")
    return "\n".join(lines)


def format_front(sc: Scenario, r) -> str:
    """The table printed by `workcycle pareto`: the sweep, the front and its slopes."""
    d = r.document
    rg = d["range"]
    opt = rg["optimum_cycle_time"]
    lines = [
        f"scenario {sc.name}, seed {d['seed']}: {d['points']} caps t^(k) from {rg['cap_lo']:.4f} to "
        f"{rg['cap_hi']:.4f} s, default search, {d['budget']['point_evaluations']} evaluations per cap",
        f"  shortest cycle the velocity limits allow: {rg['shortest_cycle']:.4f} s; the search under the "
        f"scenario's own cap of {rg['scenario_cap']:g} s (the anchor) found "
        + (f"f {d['anchor']['f']:.2f} at t_k {opt:.4f} s" if opt is not None else "no feasible cycle"),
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
    lines.append(f"front: {len(r.front)} point(s), every cycle found that no other is both no longer and no "
                 "costlier than; t_k increasing, f decreasing; each replayed in MuJoCo")
    if r.front:
        last = r.front[-1]
        lines.append(f"  the cheapest cycle any search found is its last point: f {last.f:.2f} at t_k "
                     f"{last.cycle_time:.4f} s")
    n = sc.problem.n
    peak_head = "peak " + ", ".join(f"|M{i + 1}|" for i in range(n)) + " [N·m]"
    width = max(len(peak_head), 8 * n - 2)  # n numbers of 6 characters, 2 between them
    lines.append(f"   #   cap [s]   t_k [s]  f [N²·m²·s]   {peak_head:<{width}}   RMS [N·m]"
                 "   df/dt_k [N²·m²]   validation")
    for p in r.front:
        slope = "" if p.index == 0 else f"{sl[p.index - 1]['df_dt']:.1f}"
        verdict = "passed" if p.passed else "FAILED: " + "; ".join(p.reasons)
        peaks = ", ".join(f"{a:6.2f}" for a in p.peak_torque)
        lines.append(f"  {p.index:2d}  {p.cap:8.4f}  {p.cycle_time:8.4f}  {p.f:11.2f}   {peaks:<{width}}"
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
    lines.append(f"recording:  {Path(r.folder) / 'recording.rrd'}   (open with: {viewer_command()} "
                 f"{shlex.quote(str(Path(r.folder) / 'recording.rrd'))})")
    lines.append("verdict: " + ("passed (every front point validated in MuJoCo)" if r.passed else
                                "FAILED: " + "; ".join(d["reasons"])))
    return "\n".join(lines)
