"""The cost-time front of `workcycle pareto` as a PNG: :func:`write_front_plot` writes one file
(``front.png`` in its run folder), f against t_k with the validation verdicts, and the slope
df/dt_k between neighbouring points. matplotlib's Agg backend, as :mod:`workcycle.sim.outputs.plots`.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from workcycle.optimizer.scenario.loader import Scenario
from workcycle.sim.outputs.plots import DPI, figure, require_matplotlib

__all__ = ["front_figure", "infeasible_band", "write_front_plot"]

#: Front points closer than this share of the t_k axis get one f label between them.
_LABEL_GAP = 0.03


def infeasible_band(front: Sequence, rows: Sequence, t_fast: float) -> tuple[float, float] | None:
    """The cycle times [s] where no feasible cycle was found: from the shortest cycle the
    velocity limits allow to the front's first point (to the longest cap when the front is
    empty), or None when that is empty. It ends at the shortest cycle found, never beyond: a
    search can miss under a cap where a shorter cap's search found one.

    Args: as :func:`write_front_plot`.
    """
    end = front[0].cycle_time if front else max([r.cap for r in rows] + [t_fast])
    return (t_fast, end) if end > t_fast else None


def write_front_plot(path, sc: Scenario, front: Sequence, rows: Sequence, slopes: Sequence[dict],
                     t_fast: float) -> Path:
    """Draw the cost-time front: f against t_k with the validation verdicts (top) and df/dt_k
    between neighbouring points (bottom).

    Args:
      path: the PNG file to write (its folder must exist); an existing file is replaced.
      sc: the scenario (its name titles the figure).
      front: the front's points in increasing t_k (:class:`workcycle.sim.jobs.pareto.FrontPoint`, or
        objects with its attributes ``index``, ``f`` [N²·m²·s], ``cycle_time`` [s], ``passed``).
      rows: the sweep's caps in increasing cap (:class:`workcycle.optimizer.search.pareto.SweepCap`): ``cap``
        [s] and ``found`` (None when skipped; else with ``f``, ``cycle_time``, ``feasible``).
      slopes: one dict per pair of neighbouring front points with ``cycle_time`` [t_i, t_i+1]
        [s], ``dt`` [s] and ``df_dt`` [N²·m²] (``workcycle.optimizer.search.pareto.slopes(front)``).
      t_fast: the shortest cycle the velocity limits allow [s].
    Returns:
      The path written.
    Raises:
      InputError: matplotlib is not installed (:func:`require_matplotlib`).
    """
    path = Path(path)
    front_figure(sc, front, rows, slopes, t_fast).savefig(path, dpi=DPI)
    return path


def front_figure(sc: Scenario, front: Sequence, rows: Sequence, slopes: Sequence[dict], t_fast: float):
    """The matplotlib Figure :func:`write_front_plot` writes (same arguments, without the path)."""
    require_matplotlib()
    fig = figure(8, 7)
    fig.subplots_adjust(left=0.12, right=0.97, top=0.92, bottom=0.08, hspace=0.3)
    top, bottom = fig.subplots(2, 1, sharex=True, height_ratios=[3, 1.3])
    others = [r.found for r in rows if r.found is not None and r.found.feasible]
    if others:
        top.scatter([fd.cycle_time for fd in others], [fd.f for fd in others], s=50,
                    facecolors="none", edgecolors="0.6", label="each cap's search result", zorder=2)
    if front:
        # the front as a step: the cheapest known cycle with t_k <= the value on the x axis
        t_end = max([r.cap for r in rows] + [front[-1].cycle_time])
        top.step([p.cycle_time for p in front] + [t_end], [p.f for p in front] + [front[-1].f],
                 where="post", color="#1f77b4", lw=1.2, zorder=3,
                 label="front: cheapest known cycle with t_k <= x")
        for passed, style in ((True, dict(marker="o", color="#2ca02c", label="front point: validation passed")),
                              (False, dict(marker="X", color="#d62728", label="front point: validation FAILED"))):
            sel = [p for p in front if p.passed == passed]
            if sel:
                top.scatter([p.cycle_time for p in sel], [p.f for p in sel], s=45, zorder=4,
                            marker=style["marker"], color=style["color"], label=style["label"])
        # one label per cluster of points closer than _LABEL_GAP of the axis: the cluster's last
        # (cheapest), so that near-copies do not print over each other
        span = max([r.cap for r in rows] + [front[-1].cycle_time]) - min(t_fast, front[0].cycle_time)
        labelled: list = []
        for p in front:
            if labelled and p.cycle_time - labelled[-1].cycle_time < _LABEL_GAP * span:
                labelled[-1] = p
            else:
                labelled.append(p)
        for p in labelled:
            top.annotate(f"{p.f:.0f}", (p.cycle_time, p.f), textcoords="offset points",
                         xytext=(6, 6), fontsize=8)
    top.axvline(t_fast, color="0.3", ls="--", lw=0.9,
                label=f"shortest cycle the velocity limits allow ({t_fast:.3f} s)")
    band = infeasible_band(front, rows, t_fast)
    if band is not None:
        top.axvspan(*band, color="#d62728", alpha=0.07,
                    label=f"no feasible cycle found with t_k < {band[1]:.3f} s")
    shown = [p.f for p in front] + [fd.f for fd in others]
    if shown:
        lo, hi = min(shown), max(shown)
        pad = max(0.08 * (hi - lo), 0.01 * abs(hi), 1e-9)
        top.set_ylim(lo - pad, hi + 3 * pad)  # room above for the legend
    misses = [r.cap for r in rows if r.found is not None and not r.found.feasible]
    if misses:
        top.plot(misses, [top.get_ylim()[0]] * len(misses), linestyle="none", marker="x", color="#d62728",
                 ms=7, clip_on=False, zorder=5, label="cap whose own search found no feasible cycle")
    top.ticklabel_format(axis="y", useOffset=False, style="plain")
    top.set_ylabel("cost f [N²·m²·s]")
    top.set_title(f"Cost-time front of scenario {sc.name!r}: {len(front)} point(s), "
                  f"{sum(p.passed for p in front)} validated in MuJoCo\n"
                  "(every cycle found that no other is both no longer and no costlier than)", fontsize=10)
    top.grid(alpha=0.3)
    top.legend(fontsize=8, loc="best", framealpha=0.85)
    if len(front) > 1:
        mid = [(s["cycle_time"][0] + s["cycle_time"][1]) / 2 for s in slopes]
        bottom.bar(mid, [s["df_dt"] for s in slopes], width=[0.8 * s["dt"] for s in slopes], color="#9467bd")
    else:
        bottom.text(0.5, 0.5, "one point or none: no slope", transform=bottom.transAxes, ha="center",
                    va="center", color="0.4")
    bottom.axhline(0.0, color="0.3", lw=0.8)
    bottom.set_ylabel("df/dt_k [N²·m²]")
    bottom.set_xlabel("cycle time t_k [s]")
    bottom.grid(alpha=0.3)
    return fig
