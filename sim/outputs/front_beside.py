"""Another scenario's cost-time front beside this one's, on the same axes of ``front.png``.

`workcycle pareto SCENARIO --plots --beside OTHER/front.json` draws the front of an earlier
`workcycle pareto` run (its ``front.json``) as a second step curve on the figure of
:func:`workcycle.sim.outputs.front_plot.front_figure`, so that two motion models of the same task can be
compared: the spline's front beside the free S-curve's, say. The other front is read, checked and
named by its scenario; its points keep the verdicts of their own replay.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence

from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.base.files import MAX_RESULT_BYTES, read_text
from workcycle.sim.outputs.front_plot import front_figure
from workcycle.sim.outputs.plots import require_matplotlib

__all__ = ["Beside", "front_figure_beside", "read_beside", "write_front_plot_beside"]

_FIELD = "--beside"
_COLOR = "#ff7f0e"


class Beside:
    """A front read from a front.json: its scenario's name and its points, in increasing t_k.

    Attributes:
      scenario: the name of the other run's scenario.
      cycle_time: (k,) t_k of each front point [s].  f: (k,) its cost [N²·m²·s].
      passed: (k,) each point's verdict in its own replay.
    """

    def __init__(self, scenario: str, cycle_time: Sequence[float], f: Sequence[float], passed: Sequence[bool]):
        self.scenario, self.cycle_time, self.f, self.passed = scenario, list(cycle_time), list(f), list(passed)

    def to_dict(self) -> dict:
        return {"scenario": self.scenario, "cycle_time": self.cycle_time, "f": self.f, "passed": self.passed}


def read_beside(path) -> Beside:
    """Read a `workcycle pareto` run's front.json (a path to the file or to its run folder).

    Raises:
      InputError: (field "--beside") the file is missing, not JSON, or not a front.json.
    """
    from pathlib import Path

    p = Path(path)
    if p.is_dir():
        p = p / "front.json"
    text = read_text(p, _FIELD, MAX_RESULT_BYTES)
    try:
        doc = json.loads(text)
    except (ValueError, RecursionError):
        raise InputError(_FIELD, f"{str(p)!r} is not JSON") from None
    front = doc.get("front") if isinstance(doc, dict) else None
    if not isinstance(front, list) or not isinstance(doc.get("scenario"), str):
        raise InputError(_FIELD, f"{str(p)!r} is not the front.json of a `workcycle pareto` run")
    rows = []
    for k, row in enumerate(front):
        tk, f, ok = (row.get(key) if isinstance(row, dict) else None for key in ("cycle_time", "f", "passed"))
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in (tk, f)) \
                or not isinstance(ok, bool):
            raise InputError(_FIELD, f"{str(p)!r}: front[{k}] needs finite cycle_time and f, and passed")
        rows.append((float(tk), float(f), ok))
    rows.sort()
    return Beside(doc["scenario"], [r[0] for r in rows], [r[1] for r in rows], [r[2] for r in rows])


def write_front_plot_beside(path, sc, front, rows, slopes, t_fast: float, beside: Beside) -> None:
    """front.png as :func:`workcycle.sim.outputs.front_plot.write_front_plot` draws it, with the front
    ``beside`` on the same axes (its own step curve, points and labels)."""
    fig = front_figure_beside(sc, front, rows, slopes, t_fast, beside)
    fig.savefig(path, dpi=fig.dpi)  # the figure is made at the figures' resolution


def front_figure_beside(sc, front, rows, slopes, t_fast: float, beside: Beside):
    """The matplotlib Figure :func:`write_front_plot_beside` writes (same arguments, no path)."""
    require_matplotlib()
    fig = front_figure(sc, front, rows, slopes, t_fast)
    top = fig.axes[0]
    if beside.cycle_time:
        t_end = max(top.get_xlim()[1], beside.cycle_time[-1])
        top.step(beside.cycle_time + [t_end], beside.f + [beside.f[-1]], where="post", color=_COLOR, lw=1.2,
                 zorder=3, label=f"front of {beside.scenario!r} (its own run)")
        top.scatter(beside.cycle_time, beside.f, s=30, marker="s", color=_COLOR, zorder=4,
                    label=f"{beside.scenario!r}: " + ("every point validated" if all(beside.passed)
                                                      else f"{sum(beside.passed)} of {len(beside.f)} validated"))
        top.annotate(f"{beside.f[-1]:.0f}", (beside.cycle_time[-1], beside.f[-1]), textcoords="offset points",
                     xytext=(6, 6), fontsize=8, color=_COLOR)
        shown = [p.f for p in front] + beside.f
        lo, hi = min(shown), max(shown)
        pad = max(0.08 * (hi - lo), 0.01 * abs(hi), 1e-9)
        top.set_ylim(lo - pad, hi + 3 * pad)
        top.set_title(f"Cost-time fronts of {sc.name!r} ({len(front)} point(s), {sum(p.passed for p in front)} "
                      f"validated in MuJoCo) and {beside.scenario!r} ({len(beside.f)})", fontsize=10)
        top.legend(fontsize=8, loc="best", framealpha=0.85)
    return fig
