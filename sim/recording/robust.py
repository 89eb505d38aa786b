"""What a run's recording shows of a box of plants (``[uncertainty]``): the worst case of each
joint's torque over the box along the plan, against the limits, and each replayed plant's
verdict.

:func:`log_robustness` logs the series on the ``time`` timeline and a table as a static text
document; :func:`robustness_tab` is the blueprint's tab for them.
"""

from __future__ import annotations

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from workcycle.optimizer.arm import backend as arms
from workcycle.sim.recording.helpers import duration_column, log_series, time_series_view
from workcycle.sim.recording.palette import joint_color

__all__ = ["log_robustness", "robustness_tab"]

_LIMIT_COLOR = (214, 39, 40)
_WIDTH = 1.5


def robustness_tab(n: int) -> rrb.Container:
    """The "Robustness" tab: a panel per joint (worst case against the limit, and the nominal
    plant's own torque), and the plants' verdicts."""
    panels = [time_series_view(f"robust/j{i + 1}", f"Joint {i + 1}: worst |M| over the box vs limit [N·m]")
              for i in range(n)]
    return rrb.Horizontal(rrb.Vertical(*panels),
                          rrb.TextDocumentView(origin="robust/plants", name="Plants of the box"),
                          column_shares=[3, 2], name="Robustness")


def log_robustness(rec: rr.RecordingStream, scenario, replay, rb) -> None:
    """Log the box's worst case along the replayed plan and each plant's verdict.

    Args:
      scenario: the scenario (its 3R arm and problem.uncertainty, the box).
      replay: the nominal replay: ``time`` (T,) [s], ``q_plan``, ``qd_plan``, ``qdd_plan`` (T, n),
        ``tau_ff`` (T, n) [N·m], ``torque_limit`` (n,) [N·m].
      rb: the plants' :class:`workcycle.sim.analysis.robustness.RobustnessReport`.
    """
    pr = scenario.problem
    t = duration_column("time", replay.time)
    worst = arms.worst_case(pr.uncertainty, pr.box_rows, replay.q_plan, replay.qd_plan, replay.qdd_plan, pr.arm)
    limit = np.asarray(replay.torque_limit, dtype=float)
    ends = duration_column("time", [replay.time[0], replay.time[-1]])
    for i in range(pr.n):
        log_series(rec, f"robust/j{i + 1}/worst", [t], worst[:, i], f"M{i + 1} worst over the box [N·m]",
                   joint_color(i), width=_WIDTH)
        log_series(rec, f"robust/j{i + 1}/nominal", [t], np.abs(np.asarray(replay.tau_ff)[:, i]),
                   f"|M{i + 1}| nominal [N·m]", (150, 150, 150), width=1.0)
        log_series(rec, f"robust/j{i + 1}/limit", [ends], [limit[i]] * 2, f"M{i + 1},max [N·m]", _LIMIT_COLOR,
                   width=_WIDTH)
    rows = ["| # | kind | payload [kg] | max damping | max friction | max armature | verdict |",
            "|---|---|---|---|---|---|---|"]
    for k, (r, kind) in enumerate(zip(rb.reports, rb.kinds, strict=True)):
        p = r.plant
        verdict = "passed" if r.passed else f"**failed: {r.first_failure.label}**"
        rows.append(f"| {k + 1} | {kind} | {p.arm.payload:.4f} | {max(p.damping):.4g} | {max(p.frictionloss):.4g} | "
                    f"{max(p.armature):.4g} | {verdict} |")
    head = (f"**{rb.passed} of {rb.plants} plants pass** ({rb.vertices_passed} of {rb.vertices} vertices); "
            f"nominal payload {pr.arm.payload:g} kg ± {rb.box.payload:g} kg; "
            f"tracking <= {rb.thresholds[0]:.3g} rad, final position <= {rb.thresholds[1]:.3g} m.\n\n")
    rec.log("robust/plants", rr.TextDocument(head + "\n".join(rows), media_type=rr.MediaType.MARKDOWN), static=True)
