"""The markdown documents of a run's recording (:mod:`workcycle.sim.recording.run`): the candidates'
table, the summary of the replayed cycle, for an arm of n joints, and the search's summary.
Plain text, no Rerun.
"""

from __future__ import annotations

import math

import numpy as np

from workcycle.optimizer.base.names import entry_text, entry_unit, is_cycle, is_profile, x_names
from workcycle.sim.recording.cycle import moves_markdown

__all__ = ["candidates_markdown", "search_markdown", "summary_markdown"]


def _fmt(v, spec=".4g") -> str:
    try:
        v = float(v)
    except (TypeError, ValueError):
        return "–"
    return format(v, spec) if math.isfinite(v) else "–"


def _joined(values, spec) -> str:
    return ", ".join(entry_text(v, spec) for v in values)


def candidates_markdown(cands: list[dict], shown_x: np.ndarray, n: int, shape_free: bool,
                        names: tuple[str, ...] | None = None) -> str:
    """The candidates' table: one row per candidate with x by groups of n, f, t_k and the verdicts.

    Args:
      cands: dicts with ``index``, ``x`` (2n,) or (4n,) [rad/s, s], ``f``, ``cycle_time`` [s],
        ``feasible``, ``passed`` and ``reasons``.
      shown_x: (d,) the x of the replayed cycle, whose row is starred.
      n: the number of joints.
      shape_free: the columns include t_a and t_z (x of 4n entries).
    """
    if not cands:
        return "# Candidates\n\nNo candidates were replayed.\n"
    if names is not None and is_cycle(names):  # a cycle: a column per move and kind of entry
        return _cycle_candidates(cands, shown_x, names)
    if names is not None and not is_profile(names):  # the spline: a column per joint, then T
        return _spline_candidates(cands, shown_x, n, names)
    names = np.reshape(x_names(n, shape_free), (-1, n))  # one row per group: v, t (, ta, tz)
    groups = [", ".join(g) + (" [rad/s]" if g[0].startswith("v") else " [s]") for g in names]
    lines = [
        "# Candidates",
        "",
        f"{len(cands)} candidate(s); {sum(bool(c['passed']) for c in cands)} passed validation. "
        "★ marks the cycle replayed in this recording.",
        "",
        f"| # | {' | '.join(groups)} | f | t_k [s] | analytic | simulation | reasons |",
        "|---" * (len(groups) + 6) + "|",
    ]
    for c in cands:
        x = c["x"]
        lines.append(_candidate_row(c, shown_x, [_joined(x[k * n:(k + 1) * n], ".5g" if k == 0 else ".4g")
                                                 if len(x) > k * n else "–" for k in range(len(groups))]))
    return "\n".join(lines) + "\n"


def _candidate_row(c: dict, shown_x: np.ndarray, cells: list[str]) -> str:
    """A candidate's row of the table: its index (★ where it is the replayed cycle), the cells of
    its x, then f, t_k, the analytic and simulated verdicts and the reasons."""
    star = " ★" if np.array_equal(c["x"], shown_x) else ""
    reasons = "; ".join(str(r) for r in c["reasons"]).replace("|", "\\|") or "–"
    return (f"| {c['index']}{star} | {' | '.join(cells)} | {_fmt(c['f'], '.2f')} | {_fmt(c['cycle_time'], '.4f')} "
            f"| {'feasible' if c['feasible'] else 'infeasible'} | {'passed' if c['passed'] else 'FAILED'} "
            f"| {reasons} |")


def _cycle_candidates(cands: list[dict], shown_x: np.ndarray, names: tuple[str, ...]) -> str:
    """The candidates' table of a cycle: for each move, its velocities [rad/s] and its start
    times [s] (and a free shape's t_a, t_z [s]), a column each."""
    groups: dict[str, list[int]] = {}
    for i, name in enumerate(names):  # m2.ta3 -> "m2 ta"
        move, entry = name.split(".")
        groups.setdefault(f"{move} {entry.rstrip('0123456789')}", []).append(i)
    heads = [f"{g} [{entry_unit(names[idx[0]].split('.')[1])}]" for g, idx in groups.items()]
    lines = ["# Candidates", "", f"{len(cands)} candidate(s); {sum(bool(c['passed']) for c in cands)} passed "
             "validation. ★ marks the cycle replayed in this recording.", "",
             f"| # | {' | '.join(heads)} | f | t_k [s] | analytic | simulation | reasons |",
             "|---" * (len(heads) + 6) + "|"]
    for c in cands:
        lines.append(_candidate_row(c, shown_x, [_joined(c["x"][idx], ".4g") for idx in groups.values()]))
    return "\n".join(lines) + "\n"


def _spline_candidates(cands: list[dict], shown_x: np.ndarray, n: int, names: tuple[str, ...]) -> str:
    """The candidates' table of a spline: each joint's control points in one column [rad], then T."""
    k = (len(names) - 1) // n
    lines = ["# Candidates", "", f"{len(cands)} candidate(s); {sum(bool(c['passed']) for c in cands)} passed "
             "validation. ★ marks the cycle replayed in this recording.", "",
             f"| # | {' | '.join(f'q{j}_k1..k{k} [rad]' for j in range(1, n + 1))} | T [s] | f | t_k [s] "
             "| analytic | simulation | reasons |", "|---" * (n + 7) + "|"]
    for c in cands:
        x = c["x"]
        lines.append(_candidate_row(c, shown_x, [_joined(x[j * k:(j + 1) * k], ".4g") or "–" for j in range(n)]
                                    + [_fmt(x[-1], ".4f")]))
    return "\n".join(lines) + "\n"


def summary_markdown(scenario, replay, history, cands: list[dict]) -> str:
    """The summary of the replayed cycle: its x, t_k, peak torques and tracking errors per joint.

    Args:
      scenario: its ``name``, ``description`` and ``problem.n`` (the number of joints n).
      replay: ``x`` (2n,) or (4n,) [rad/s, s], ``time`` (T,) [s], ``cycle_time`` [s],
        ``torque_limit`` (n,) [N·m], ``tau_applied`` (T, n) [N·m], ``q_sim``/``q_plan`` (T, n) [rad].
      history: the search's IterLog entries (``iteration``, ``evaluations``), in order; may be empty.
      cands: the candidates (``passed`` of each is counted).
    """
    x = np.asarray(replay.x, dtype=float)
    n = scenario.problem.n
    limit = np.asarray(replay.torque_limit, dtype=float)
    peak = np.abs(np.asarray(replay.tau_applied)).max(axis=0)
    track = np.abs(np.asarray(replay.q_sim) - np.asarray(replay.q_plan)).max(axis=0)
    shape = (f", t_a = ({_joined(x[2 * n:3 * n], '.4g')}) s, t_z = ({_joined(x[3 * n:], '.4g')}) s"
             if len(x) == 4 * n else "")
    moves = bool(getattr(replay, "segments", ()))
    lines = [
        f"# {scenario.name}: replayed cycle",
        "",
        scenario.description,
        "",
        f"- x: {len(x)} entries, each move's below" if moves else
        f"- x: v = ({_joined(x[:n], '.5g')}) rad/s, t = ({_joined(x[n:2 * n], '.4g')}) s{shape}",
        f"- cycle time t_k = {replay.cycle_time:.4f} s; replayed {len(replay.time) - 1} steps of "
        f"{getattr(replay, 'timestep', float(replay.time[1] - replay.time[0])) * 1e3:g} ms",
        "- peak applied torque / limit [N·m]: "
        + ", ".join(f"{p:.3f} / {m:g}" for p, m in zip(peak, limit, strict=True)),
        "- max tracking error [rad]: " + ", ".join(f"{e:.2e}" for e in track),
        (f"- search: {history[-1].evaluations} evaluations of the objective in {history[-1].iteration} "
         "iterations" if history else "- search: none (the cycle was given)")
        + f"; candidates: {len(cands)}, {sum(bool(c['passed']) for c in cands)} passed",
        "",
        "The arm and the series play on the `time` timeline: ▶ at the bottom left. The cycle ends at "
        f"t_k = {replay.cycle_time:.3f} s; the time axes run on past it, where the arm holds at B, to leave "
        "room for the legends.",
        *moves_markdown(scenario, replay),
    ]
    return "\n".join(lines) + "\n"


def _phase_runs(phases: list[str]) -> list[tuple[str, int, int]]:
    """(phase, first, last) positions of each run of one phase."""
    runs = []
    for k, p in enumerate(phases):
        if runs and runs[-1][0] == p:
            runs[-1] = (p, runs[-1][1], k)
        else:
            runs.append((p, k, k))
    return runs


def search_markdown(history) -> str:
    """The search's summary: iterations, evaluations, the final best and when it was reached, the
    first feasible best and the phases.

    Args:
      history: IterLog entries (``iteration``, ``evaluations``, ``best_f``, ``best_feasible``,
        ``phase``), in order; may be empty.
    """
    if not history:
        return "# Search\n\nNo search history (the cycle was given, not searched).\n"
    f = np.array([h.best_f for h in history], dtype=float)
    feas = np.array([bool(h.best_feasible) for h in history])
    last = history[-1]
    lines = ["# Search", "", f"- {last.iteration} iterations, {last.evaluations} evaluations of the objective"]
    if feas.any():
        f_best = float(np.min(f[feas]))
        k = int(np.flatnonzero(feas & (f == f_best))[0])
        first = int(np.flatnonzero(feas)[0])
        lines += [f"- cheapest feasible best: f = {_fmt(f_best, '.6g')} N²·m²·s, reached at iteration "
                  f"{history[k].iteration} ({history[k].evaluations} evaluations)",
                  f"- first feasible best at iteration {history[first].iteration}"]
    else:
        lines.append("- the best point was never feasible")
    runs = _phase_runs([h.phase for h in history])
    counts = {p: sum(r[0] == p for r in runs) for p in dict.fromkeys(r[0] for r in runs)}
    lines.append("- phases: " + ", ".join(f"{c} × {p}" for p, c in counts.items()) + "; "
                 + ", ".join(f"{p} {history[a].iteration}–{history[b].iteration}" for p, a, b in runs[:6])
                 + (", …" if len(runs) > 6 else ""))
    lines += ["", "The charts show the whole search against the iteration; f − f_best, the violation and the "
              "spread on log scales. f − f_best ends where the best reaches f_best."]
    return "\n".join(lines) + "\n"
