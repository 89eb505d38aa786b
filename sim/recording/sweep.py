"""The recording of a sweep (``sweep.rrd``, application id ``workcycle-sweep``), and the map of
its points that the heat map (:mod:`workcycle.sim.outputs.sweep_table`) draws too.

Entities:

* ``sweep/map/cells``: one point per sweep point at its two mapped axes' values, coloured by f
  (dark blue: cheapest, yellow: dearest), its label the value of f; ``sweep/map/infeasible``:
  the points no cycle passed at, in red, labelled with the verdict; ``sweep/map/best``: the
  cheapest passing point, ringed;
* ``sweep/table``: the table of every point, as markdown.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from workcycle.sim.recording.helpers import panels, rrd_file
from workcycle.sim.recording.palette import GREY, RED

__all__ = ["SWEEP_APPLICATION_ID", "SweepMap", "colormap", "sweep_map", "write_sweep_recording"]

#: The application id of a sweep's recording.
SWEEP_APPLICATION_ID = "workcycle-sweep"
#: The axes a map prefers: the base's x and y.
_PREFERRED = ("robot.base[0]", "robot.base[1]")
#: matplotlib's viridis at 0, 1/4, ..., 1 (RGB 0-255), from which :func:`colormap` interpolates.
_VIRIDIS = np.array([(68, 1, 84), (59, 82, 139), (33, 145, 140), (94, 201, 98), (253, 231, 37)], dtype=float)


def colormap(u) -> np.ndarray:
    """(n, 3) uint8 colours of viridis at u: (n,) in [0, 1]."""
    u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0) * (len(_VIRIDIS) - 1)
    i = np.minimum(np.floor(u).astype(int), len(_VIRIDIS) - 2)
    w = (u - i)[:, None]
    return np.rint(_VIRIDIS[i] * (1 - w) + _VIRIDIS[i + 1] * w).astype(np.uint8)


@dataclasses.dataclass(frozen=True)
class SweepMap:
    """The points of a sweep on two axes (or one, y then 0).

    Attributes:
      x_field, y_field: the mapped axes' fields (y_field "" for one axis).
      x, y: (n,) each point's values.  f: (n,) [N²·m²·s], NaN where none passed.
      passed: (n,) bool.  verdict: (n,) str.  best: the cheapest passing point's position in
        the arrays, or None.  step: (2,) the smallest spacing of the values on each axis (1 where
        there is one value).
    """

    x_field: str
    y_field: str
    x: np.ndarray
    y: np.ndarray
    f: np.ndarray
    passed: np.ndarray
    verdict: tuple[str, ...]
    best: int | None
    step: tuple[float, float]


def _numeric(rows: Sequence[dict], field: str) -> bool:
    return all(isinstance(r["values"].get(field), (int, float)) and not isinstance(r["values"].get(field), bool)
               for r in rows)


def _step(v: np.ndarray) -> float:
    d = np.diff(np.unique(v))
    return float(d.min()) if d.size else 1.0


def sweep_map(fields: Sequence[str], rows: Sequence[dict]) -> SweepMap | None:
    """The map of a sweep's rows on the base's x and y where both are axes, else on its first
    two numeric axes (or its one); None when no axis is numeric (a list of files)."""
    numeric = [f for f in fields if _numeric(rows, f)]
    if not numeric or not rows:
        return None
    chosen = list(_PREFERRED) if all(f in numeric for f in _PREFERRED) else numeric[:2]
    x = np.array([float(r["values"][chosen[0]]) for r in rows])
    y = np.array([float(r["values"][chosen[1]]) for r in rows]) if len(chosen) > 1 else np.zeros(len(rows))
    f = np.array([r["f"] if r["verdict"] == "passed" else math.nan for r in rows], dtype=float)
    passed = np.array([r["verdict"] == "passed" for r in rows])
    best = int(np.nanargmin(f)) if passed.any() else None
    return SweepMap(chosen[0], chosen[1] if len(chosen) > 1 else "", x, y, f, passed,
                    tuple(r["verdict"] for r in rows), best, (_step(x), _step(y)))


def _markdown(fields: Sequence[str], rows: Sequence[dict]) -> str:
    head = ["point", *fields, "f [N²·m²·s]", "t_k [s]", "verdict", "run folder"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        vals = [f"{r['values'][k]:.6g}" if isinstance(r["values"][k], float) else str(r["values"][k]) for k in fields]
        f = "–" if math.isnan(r["f"]) else f"{r['f']:.2f}"
        tk = "–" if math.isnan(r["t_k"]) else f"{r['t_k']:.3f}"
        verdict = r["verdict"] + (f": {r['reason']}" if r["reason"] else "")
        lines.append("| " + " | ".join([str(r["index"]), *vals, f, tk, verdict, r["run_folder"] or "–"]) + " |")
    return "\n".join(lines)


def write_sweep_recording(path: Path, name: str, fields: Sequence[str], rows: Sequence[dict]) -> Path:
    """Write ``sweep.rrd``: the map of f (where two numeric axes or one map it) and the table."""
    m = sweep_map(fields, rows)
    blueprint = rrb.Blueprint(
        rrb.Horizontal(rrb.Spatial2DView(origin="sweep/map", name="f over the sweep"),
                       rrb.TextDocumentView(origin="sweep/table", name="Table"), column_shares=[3, 2]),
        *panels("index"))
    title = f"{name}: sweep of {len(rows)} point(s)"
    with rrd_file(Path(path), blueprint, title, SWEEP_APPLICATION_ID) as rec:
        rec.log("sweep/table", rr.TextDocument(_markdown(fields, rows), media_type=rr.MediaType.MARKDOWN),
                static=True)
        if m is not None:
            radius = 0.45 * min(s for s in m.step if s > 0)
            pos = np.stack([m.x, m.y], axis=1)
            ok = m.passed
            if ok.any():
                fo = m.f[ok]
                span = float(fo.max() - fo.min())
                u = (fo - fo.min()) / span if span > 0 else np.zeros_like(fo)
                rec.log("sweep/map/cells", rr.Points2D(pos[ok], radii=radius, colors=colormap(u),
                                                       labels=[f"f {v:.1f}" for v in fo]), static=True)
            if (~ok).any():
                labels = [v for v, o in zip(m.verdict, ok, strict=True) if not o]
                rec.log("sweep/map/infeasible", rr.Points2D(pos[~ok], radii=radius, colors=[RED], labels=labels),
                        static=True)
            if m.best is not None:
                rec.log("sweep/map/best", rr.Points2D(pos[[m.best]], radii=radius * 1.15, colors=[GREY],
                                                      labels=[f"best: f {m.f[m.best]:.2f}"]), static=True)
    return Path(path)
