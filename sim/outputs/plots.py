"""PNG figures for readers without the Rerun viewer (``workcycle run --plots``, ``workcycle pareto --plots``).

:func:`write_plots` draws the paper's Figs. 6-8 from a replay and the search's convergence from
its history (the cost-time front of `workcycle pareto` is :mod:`workcycle.sim.outputs.front_plot`'s).
They use matplotlib's Agg backend (no display needed). matplotlib is the optional extra
``workcycle[plots]``; it is imported only when a figure is drawn, and
:func:`require_matplotlib` checks for it before any work is spent.

Files written by :func:`write_plots` into the folder:

* ``fig6_joint_velocities.png``: planned and simulated joint velocities [rad/s], and their
  difference.
* ``fig7_torques.png``: one panel per joint, the analytic (feed-forward) torque and the torque the
  plant requires (MuJoCo's inverse dynamics along the plan) [N·m] with the limits ±M_max; below
  them the margin to the limit M_max − |M required| [N·m] on a log scale, and the applied minus
  the analytic torque [mN·m] (the feedback and the clamp), each joint in its colour.
* ``fig8_trajectories.png``: the end-effector path (planned and simulated) and the path of joint n
  (the last point of the arm's skeleton before the end effector: joint 3 of the paper's arm),
  projected on the base frame's planes xy, xz and yz [m], with points A and B and the arm at both
  (drawn through :func:`workcycle.optimizer.arm.backend.skeleton`).

The number of joints n is the length of ``replay.torque_limit``; the arrays are (T, n).
* ``convergence.png``: f − f_best of the best point on a log scale (f_best: the cheapest feasible
  best), its violation and penalty on a log scale (a panel only when one is not 0 throughout), and
  the swarm's spread, against the iteration, the polish phases shaded (only when the history is
  not empty).

"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from workcycle.optimizer.arm import backend as arm_model
from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.scenario.loader import Scenario
from workcycle.optimizer.search.swarm import IterLog
from workcycle.sim.recording.cycle import stop_labels
from workcycle.sim.recording.palette import BLUE, GREEN, ORANGE, PURPLE, RED, hex_color, joint_color

__all__ = ["DPI", "FILES", "figure", "figures", "require_matplotlib", "write_plots"]

FILES = {
    "fig6": "fig6_joint_velocities.png",
    "fig7": "fig7_torques.png",
    "fig8": "fig8_trajectories.png",
    "convergence": "convergence.png",
}


def require_matplotlib() -> None:
    """Fail at once, before any work is spent, when matplotlib is missing.

    Raises:
      InputError: field "plots".
    """
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        raise InputError("plots", "needs matplotlib, an optional extra: pip install matplotlib, or install "
                         "workcycle with its plots extra (README, Installing)") from None


#: The figures' resolution [dots per inch].
DPI = 120
_LIMIT_COLOR = hex_color(RED)
# Fig. 6's legend stays inside the axes for up to this many joints; for more, it stands to the
# right of them, which end at this fraction of the figure's width.
_LEGEND_INSIDE, _RIGHT_OF_OUTSIDE_LEGEND = 3, 0.82
# Fig. 7's layout [in]: the height of one joint's panel, of the margin and the difference panels
# below them, the figure's height outside the panels and its top and bottom margins (11.4 in tall
# for the paper's arm).
_TORQUE_PANEL_HEIGHT, _TORQUE_EXTRA_HEIGHT, _TORQUE_FIGURE_MARGIN = 2.2, 1.7, 1.4
_TORQUE_TOP, _TORQUE_BOTTOM = 0.64, 0.88
# ... and the distance of its title from the top [in], above the first panel's own title.
_TORQUE_SUPTITLE = 0.12
# The floor of Fig. 7's log-scale margin panel [N·m]: a margin at or below it (the replay's
# required-torque check fails at 0) is drawn on it.
_MARGIN_FLOOR = 1e-4
# How a cycle's dwells and every other move are shaded on the time axes.
_BANDS = {"dwell": dict(color="0.5", alpha=0.15), "move": dict(color="#1f77b4", alpha=0.06)}


def figure(width, height):
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError:
        require_matplotlib()
        raise
    # Fixed margins (set by each figure) rather than a layout engine: constrained layout would
    # double the time to draw.
    fig = Figure(figsize=(width, height), dpi=DPI)
    FigureCanvasAgg(fig)
    return fig


def _mark_cycle_end(ax, replay, names: bool = False) -> None:
    """t_k, and a cycle's moves (every other one tinted, named on top with ``names``) and dwells
    (grey) as bands on the time axis."""
    tk = replay.cycle_time
    ax.axvline(tk, color="0.4", lw=0.8, ls=":", label=f"t_k = {tk:.3f} s")
    for seg in getattr(replay, "segments", ()):
        if seg.kind == "dwell" or seg.index % 2:
            ax.axvspan(seg.start, seg.end, lw=0, zorder=0, **_BANDS[seg.kind])
        if names and seg.kind == "move":
            ax.text((seg.start + seg.end) / 2, 0.97, f"move {seg.index + 1}", transform=ax.get_xaxis_transform(),
                    ha="center", va="top", fontsize=8, color="0.3")


def _fig6(replay, title):
    t = np.asarray(replay.time)
    plan, sim = np.asarray(replay.qd_plan), np.asarray(replay.qd_sim)
    fig = figure(9, 6.5)
    top, bottom = fig.subplots(2, 1, sharex=True, height_ratios=[3, 1])
    fig.subplots_adjust(left=0.11, right=0.98, top=0.94, bottom=0.08, hspace=0.08)
    for i in range(plan.shape[1]):
        c = hex_color(joint_color(i))
        top.plot(t, plan[:, i], color=c, lw=3.5, alpha=0.35, label=f"joint {i + 1} planned")
        top.plot(t, sim[:, i], color=c, lw=1.2, label=f"joint {i + 1} simulated")
        bottom.plot(t, sim[:, i] - plan[:, i], color=c, lw=1.0, label=f"joint {i + 1}")
    _mark_cycle_end(top, replay, names=True)
    _mark_cycle_end(bottom, replay)
    top.set_ylabel("joint velocity [rad/s]")
    top.set_title(f"Fig. 6: joint velocities, planned and simulated — {title}")
    if plan.shape[1] <= _LEGEND_INSIDE:
        top.legend(loc="center right", fontsize=8, ncols=2)
    else:  # a legend of 2n + 1 entries would hide the curves: it goes to the right of the axes
        fig.subplots_adjust(right=_RIGHT_OF_OUTSIDE_LEGEND)
        top.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, fontsize=8)
    top.grid(alpha=0.3)
    bottom.set_ylabel("simulated − planned\n[rad/s]")
    bottom.set_xlabel("time [s]")
    bottom.grid(alpha=0.3)
    bottom.ticklabel_format(axis="y", style="sci", scilimits=(-2, 2))
    return fig


def _fig7(replay, title):
    t = np.asarray(replay.time)
    lim = np.asarray(replay.torque_limit, dtype=float)
    ff, required = np.asarray(replay.tau_ff), np.asarray(replay.tau_required)
    applied = np.asarray(replay.tau_applied)
    n = len(lim)
    height = _TORQUE_FIGURE_MARGIN + _TORQUE_PANEL_HEIGHT * n + _TORQUE_EXTRA_HEIGHT * 2
    fig = figure(9, height)
    axes = np.atleast_1d(fig.subplots(n + 2, 1, sharex=True, height_ratios=[_TORQUE_PANEL_HEIGHT] * n
                                      + [_TORQUE_EXTRA_HEIGHT] * 2))
    fig.subplots_adjust(left=0.1, right=0.98, top=1 - _TORQUE_TOP / height, bottom=_TORQUE_BOTTOM / height,
                        hspace=0.35)
    margin = lim - np.abs(required)  # (T, n) [N·m]
    for i, ax in enumerate(axes[:n]):
        ax.plot(t, ff[:, i], color=hex_color(BLUE), lw=3.5, alpha=0.35, label="analytic (feed-forward)")
        ax.plot(t, required[:, i], color=hex_color(PURPLE), lw=1.0, label="required (MuJoCo inverse dynamics)")
        for sign in (1, -1):
            ax.axhline(sign * lim[i], color=_LIMIT_COLOR, lw=1.0, ls="-.",
                       label="limits ±M_max" if sign > 0 else None)
        k = int(np.argmin(margin[:, i]))
        ax.set_ylabel(f"M{i + 1} [N·m]")
        ax.set_title(f"joint {i + 1}: peak |required| {np.max(np.abs(required[:, i])):.3f} of {lim[i]:g} N·m, "
                     f"smallest margin {margin[k, i]:.3g} N·m at t = {t[k]:.3f} s", fontsize=9, loc="left")
        ax.set_ylim(-1.15 * lim[i], 1.15 * lim[i])
        _mark_cycle_end(ax, replay, names=i == 0)
    ax_m, ax_d = axes[n], axes[n + 1]
    for i in range(n):
        c = hex_color(joint_color(i))
        # the margin on a log scale, where its approach to 0 shows; a margin <= 0 (over the limit) sits
        # on the floor, marked
        ax_m.plot(t, np.maximum(margin[:, i], _MARGIN_FLOOR), color=c, lw=1.0, label=f"joint {i + 1}")
        over = margin[:, i] <= 0
        if over.any():
            ax_m.plot(t[over], np.full(over.sum(), _MARGIN_FLOOR), "x", color=_LIMIT_COLOR, ms=4)
        ax_d.plot(t, (applied[:, i] - ff[:, i]) * 1e3, color=c, lw=1.0, label=f"joint {i + 1}")
    ax_m.set_yscale("log")
    ax_m.set_ylabel("M_max − |M required|\n[N·m], log")
    ax_m.set_title("margin to the limit (the replay fails where it reaches 0)", fontsize=9, loc="left")
    # the joints' colours once, in the margin panel, where the lines leave room
    ax_m.legend(loc="best", fontsize=7, ncols=min(n, 6), framealpha=0.85)
    ax_d.set_ylabel("applied − analytic\n[mN·m]")
    ax_d.set_title("feedback and clamp: applied minus analytic torque", fontsize=9, loc="left")
    ax_d.axhline(0.0, color="0.4", lw=0.6)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", fontsize=8, ncols=4)
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(f"Fig. 7: joint torques — {title}", y=1 - _TORQUE_SUPTITLE / height)
    return fig


def _fig8(scenario, replay, title):
    arm = scenario.problem.arm
    n = np.shape(replay.torque_limit)[0]
    # The skeleton's last point before the end effector: joint n (joint 3, the elbow, of the paper's arm).
    last_joint = arm_model.skeleton(np.asarray(replay.q_sim), arm)[:, -2]
    # the arm at A and B, or at each stop of a cycle, named as the recording names them
    poses = [(arm_model.skeleton(q, arm), label.split(" (")[0]) for _, q, label in stop_labels(scenario)]
    at = "arm at each stop" if "cycle" in getattr(scenario, "resolved", {}) else "arm at A and at B"
    planned, simulated = np.asarray(replay.ee_plan), np.asarray(replay.ee_sim)
    fig = figure(13, 5)
    axes = fig.subplots(1, 3)
    fig.subplots_adjust(left=0.05, right=0.99, top=0.87, bottom=0.11, wspace=0.22)
    for ax, (a, b), plane in zip(axes, ((0, 1), (0, 2), (1, 2)), ("xy", "xz", "yz"), strict=True):
        for k, (pose, _) in enumerate(poses):
            ax.plot(pose[:, a], pose[:, b], color="0.6", lw=2.5, marker="o", ms=4,
                    label=None if k else at)
        ax.plot(planned[:, a], planned[:, b], color="#1f77b4", lw=4, alpha=0.35, label="end effector, planned")
        ax.plot(simulated[:, a], simulated[:, b], color="#1f77b4", lw=1.2, label="end effector, simulated")
        ax.plot(last_joint[:, a], last_joint[:, b], color="#ff7f0e", lw=1.2, label=f"joint {n}, simulated")
        if arm_model.closed_form(arm):  # the paper's arm: joint 2 sits still on top of the column
            ax.plot(poses[0][0][1, a], poses[0][0][1, b], "s", color="#2ca02c", ms=6, label="joint 2 (fixed)")
        for pose, name in poses:
            ax.plot(pose[-1, a], pose[-1, b], "o", color=_LIMIT_COLOR, ms=7)
            ax.annotate(name, (pose[-1, a], pose[-1, b]), textcoords="offset points", xytext=(6, 6),
                        color=_LIMIT_COLOR, fontweight="bold")
        ax.set_xlabel(f"{plane[0]} [m]")
        ax.set_ylabel(f"{plane[1]} [m]")
        ax.set_title(f"plane {plane}")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=7)
    fig.suptitle(f"Fig. 8: trajectories of the end effector and joint {n} in the base frame — {title}")
    return fig


def _convergence(history: Sequence[IterLog], title):
    it = np.array([h.iteration for h in history])
    f = np.array([h.best_f for h in history])
    feas = np.array([bool(h.best_feasible) for h in history])
    pen = np.array([h.best_penalty for h in history])
    vio = np.array([h.best_violation for h in history])
    spread = np.array([h.spread for h in history])
    phases = np.array([h.phase for h in history])
    f_best = float(np.min(f[feas])) if feas.any() else float(np.min(f))
    gap = f - f_best
    # the violation panel only when there is something to show: no all-zero panel
    with_violation = bool(np.any(vio > 0) or np.any(pen > 0))
    fig = figure(9, 8 if with_violation else 6.2)
    axes = fig.subplots(3 if with_violation else 2, 1, sharex=True)
    ax_f, ax_s = axes[0], axes[-1]
    fig.subplots_adjust(left=0.12, right=0.98, top=0.9, bottom=0.08, hspace=0.14)
    for ax in axes:  # the polish phases as shaded bands, not lines that read as a grid
        for k0, k1 in _runs(phases == "polish"):
            ax.axvspan(it[k0] - 0.5, it[k1] + 0.5, color=hex_color(PURPLE), alpha=0.12, lw=0,
                       label="polish phase" if ax is ax_f and k0 == _runs(phases == "polish")[0][0] else None)
    pos = gap > 0
    ax_f.plot(it, np.where(pos & feas, gap, np.nan), color=hex_color(BLUE), lw=1.2, label="best is feasible")
    if not feas.all():
        ax_f.plot(it[~feas & pos], gap[~feas & pos], ".", color=_LIMIT_COLOR, ms=3, label="best is infeasible")
    reached = it[np.flatnonzero(feas & (f == f_best))[0]] if feas.any() else None
    if reached is not None:
        ax_f.axvline(reached, color="0.3", ls=":", lw=0.9, label=f"f_best reached (iteration {reached})")
    ax_f.set_yscale("log")
    ax_f.set_ylabel("f − f_best [N²·m²·s]")
    ax_f.set_title(f"f_best = {f_best:.2f} N²·m²·s ({'feasible' if feas.any() else 'infeasible'}); "
                   f"the curve ends where the best reaches it", fontsize=9, loc="left")
    ax_f.legend(loc="upper right", fontsize=8)
    if with_violation:
        ax_p = axes[1]
        for v, name, color in ((pen, "penalty F of the best [N²·m²·s]", _LIMIT_COLOR),
                               (vio, "violation Σ max(σ, 0) of the best", hex_color(ORANGE))):
            if np.any(v > 0):
                ax_p.plot(it, np.where(v > 0, v, np.nan), color=color, lw=1.2, label=name)
        ax_p.set_yscale("log")
        ax_p.set_ylabel("penalty, violation")
        ax_p.legend(loc="upper right", fontsize=8)
    ax_s.plot(it, spread, color=hex_color(GREEN), lw=1.2)
    if np.all(spread > 0):
        ax_s.set_yscale("log")
    ax_s.set_ylabel("swarm spread\n[fraction of the box]")
    ax_s.set_xlabel("iteration")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle(f"Search convergence — {title}")
    return fig


def _runs(mask) -> list[tuple[int, int]]:
    """(first, last) positions of each run of True in mask."""
    idx = np.flatnonzero(np.diff(np.concatenate([[0], np.asarray(mask, dtype=int), [0]])))
    return list(zip(idx[::2], idx[1::2] - 1, strict=True))


def write_plots(folder, scenario: Scenario, replay, history: Sequence[IterLog]) -> list[Path]:
    """Draw Figs. 6-8 of a replay and the convergence of its search as PNG files.

    Args:
      folder: an existing folder; the files (see :data:`FILES`) are replaced if present.
      scenario: the scenario of the cycle (arm, points A and B, name).
      replay: a :class:`workcycle.sim.validate.replay.Replay` of an arm of n joints: ``time`` (T,) [s],
        ``qd_plan``/``qd_sim`` (T, n) [rad/s], ``q_sim`` (T, n) [rad], ``tau_ff``/``tau_applied``/``tau_required``
        (T, n) [N·m], ``ee_plan``/``ee_sim`` (T, 3) [m], ``torque_limit`` (n,) [N·m], ``cycle_time`` [s].
      history: the search's IterLog entries; the convergence figure is skipped when empty.
    Returns:
      The paths written, in the order of :data:`FILES`.
    Raises:
      InputError: matplotlib is not installed (:func:`require_matplotlib`).
      FileNotFoundError: folder does not exist.
    """
    folder = Path(folder)
    require_matplotlib()  # fail early, before anything is drawn
    if not folder.is_dir():
        raise FileNotFoundError(f"plots: no such folder {str(folder)!r}")
    out = []
    for key, fig in figures(scenario, replay, history).items():
        path = folder / FILES[key]
        fig.savefig(path, dpi=DPI)
        out.append(path)
    return out


def figures(scenario: Scenario, replay, history: Sequence[IterLog]) -> dict:
    """The figures :func:`write_plots` writes, as matplotlib Figures keyed as :data:`FILES`
    (``convergence`` only with a history); the arguments are write_plots'."""
    require_matplotlib()
    title = f"scenario {scenario.name!r}, t_k = {replay.cycle_time:.3f} s"
    out = {"fig6": _fig6(replay, title), "fig7": _fig7(replay, title), "fig8": _fig8(scenario, replay, title)}
    if len(history):
        out["convergence"] = _convergence(list(history), f"scenario {scenario.name!r}")
    return out
