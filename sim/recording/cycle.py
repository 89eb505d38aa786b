"""A cycle of moves in a recording: its stops labelled, its moves and dwells on the timeline, and
a row per move in the summary. A single move's recording has none of it but the labels A and B.

On the ``time`` timeline, the "Cycle" tab plots what the arm carries [kg] and which move runs (0
while the arm dwells), and its log holds one line where each move and each dwell begins, so that
a click on a line moves the time cursor there.
"""

from __future__ import annotations

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from workcycle.optimizer.scenario.cycle_fields import point_joints
from workcycle.sim.recording.helpers import duration_column, log_series
from workcycle.sim.recording.helpers import time_series_view as ts
from workcycle.sim.recording.palette import BLUE, ORANGE

__all__ = ["cycle_tab", "log_cycle", "moves_markdown", "stop_labels"]

#: The width of the step series [ui points].
_WIDTH = 2.0


def stop_labels(scenario) -> list[tuple[str, np.ndarray, str]]:
    """(entity name, joints (n,) [rad], label) of each point to mark in 3D: a cycle's stops by
    name, with what happens there, or a single move's A and B."""
    if "cycle" not in getattr(scenario, "resolved", {}):
        return [("A", scenario.problem.q_start, "A (start)"), ("B", scenario.problem.q_end, "B (end)")]
    out = []
    for k, (name, q) in enumerate(point_joints(scenario.resolved).items()):
        stop = scenario.resolved["cycle"]["stops"][k]
        what = ([f"dwell {stop['dwell']:g} s"] if stop["dwell"] else []) + (
            [f"pick {stop['pick']:g} kg"] if stop["pick"] else []) + (["place"] if stop["place"] else [])
        out.append((f"stop{k + 1}", q, f"{k + 1}. {name}" + (f" ({', '.join(what)})" if what else "")))
    return out


def cycle_tab() -> rrb.Vertical:
    """The "Cycle" tab: the payload and the move index over time, and the log of segments."""
    return rrb.Vertical(ts("cycle/payload", "What the arm carries [kg]"),
                        ts("cycle/move", "Move under way (0: dwelling at a stop)"),
                        rrb.TextLogView(origin="cycle/segments", name="Moves and dwells"),
                        row_shares=[2, 2, 1], name="Cycle")


def log_cycle(rec: rr.RecordingStream, scenario, replay) -> None:
    """Log a cycle's segments (replay.segments, in time order) on the ``time`` timeline."""
    segments = replay.segments
    stops = scenario.problem.stops
    time = np.asarray(replay.time, dtype=float)
    carried = scenario.problem.payload_at(replay.x, time)
    move = np.zeros(time.shape)
    for s in segments:
        move[time >= s.start] = s.index + 1 if s.kind == "move" else 0
    t = duration_column("time", time)
    log_series(rec, "cycle/payload", [t], carried, "payload [kg]", ORANGE, width=_WIDTH)
    log_series(rec, "cycle/move", [t], move, "move", BLUE, width=_WIDTH)
    texts = [f"move {s.index + 1}: {stops[s.index]} → {stops[s.index + 1]}, {s.payload:g} kg, "
             f"{s.start:.3f}–{s.end:.3f} s" if s.kind == "move" else
             f"dwell at {stops[s.index]}: {s.payload:g} kg held, {s.start:.3f}–{s.end:.3f} s" for s in segments]
    rec.send_columns("cycle/segments", indexes=[duration_column("time", [s.start for s in segments])],
                     columns=rr.TextLog.columns(text=texts, level=["INFO"] * len(texts)))


def moves_markdown(scenario, replay) -> list[str]:
    """The summary's rows of a cycle: per move its stops, payload, times, peak applied torque
    and largest tracking error in the replay (none for a single move)."""
    moves = [s for s in getattr(replay, "segments", ()) if s.kind == "move"]
    if not moves:
        return []
    pr = scenario.problem
    stops, n, x = pr.stops, pr.n, np.asarray(replay.x, dtype=float)
    time = np.asarray(replay.time, dtype=float)
    lines = ["", "| move | from → to | payload [kg] | start [s] | duration [s] | v [rad/s] | t [s] | "
                 "peak applied torque [N·m] | max tracking error [rad] |", "|---|---|---|---|---|---|---|---|---|"]
    for s in moves:
        xk = x[pr.slices[s.index]]
        w = (time >= s.start) & (time <= s.end)
        peak = np.abs(np.asarray(replay.tau_applied)[w]).max(axis=0)
        err = np.abs(np.asarray(replay.q_sim)[w] - np.asarray(replay.q_plan)[w]).max()
        lines.append(f"| {s.index + 1} | {stops[s.index]} → {stops[s.index + 1]} | {s.payload:g} | {s.start:.3f} | "
                     f"{s.end - s.start:.3f} | {', '.join(f'{v:.4g}' for v in xk[:n])} | "
                     f"{', '.join(f'{v:.4g}' for v in xk[n:2 * n])} | {', '.join(f'{p:.2f}' for p in peak)} | "
                     f"{err:.2e} |")
    dwells = [s for s in replay.segments if s.kind == "dwell"]
    if dwells:
        lines += ["", "Dwells: " + "; ".join(f"{stops[s.index]} {s.end - s.start:g} s holding {s.payload:g} kg"
                                              for s in dwells)]
    return lines
