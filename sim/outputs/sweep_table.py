"""A sweep's results: the Parquet table, the heat map and the recording, written whole.

``results.parquet`` has one row per point, in index order, with the columns

* ``index``; one column per axis, named by its field (``robot.base[0]``; a list of files:
  ``scenario``), float64 (list<float64> for a list-valued field, string for a file);
* ``f`` [N²·m²·s] and ``t_k`` [s] of the chosen cycle (NaN where none passed);
* ``verdict``: ``passed``, ``failed`` (no candidate passed the replay) or ``invalid`` (the point's
  scenario cannot be built: a task point out of reach from that base); ``reason``: why not;
* ``peak_torque``: (n,) peak |τ| the plant requires along the cycle replayed [N·m];
* ``run_folder``: the point's run folder, relative to the sweep's folder;
* ``fingerprint`` and ``seed``: the point's key.

Nothing in it depends on where or when a point ran. ``heatmap.png`` draws f over the base's x
and y (or the first two numeric axes), the cells where no cycle passed crossed out in red.
Every file is written under a temporary name, read back (:func:`workcycle.sim.outputs.rundir.verify_folder`)
and then renamed into the sweep's folder.
"""

from __future__ import annotations

import math
import os
import secrets
import shutil
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from workcycle.optimizer.config.schema import FIELDS
from workcycle.sim.outputs.rundir import verify_folder
from workcycle.sim.recording.sweep import sweep_map, write_sweep_recording

__all__ = ["FILES", "format_sweep", "table", "write_outputs", "write_heat_map"]

FILES = {"table": "results.parquet", "heatmap": "heatmap.png", "recording": "sweep.rrd"}


def _column(values: list):
    if all(isinstance(v, str) for v in values):
        return pa.array(values, pa.string())
    if all(isinstance(v, list) for v in values):
        return pa.array([[float(a) for a in v] for v in values], pa.list_(pa.float64()))
    return pa.array([float(v) for v in values], pa.float64())


def table(fields: Sequence[str], rows: Sequence[dict]) -> pa.Table:
    """The results table of a sweep's rows (module docstring)."""
    cols = {"index": pa.array([r["index"] for r in rows], pa.int64())}
    for name in fields:
        cols[name] = _column([r["values"][name] for r in rows])
    cols["f"] = pa.array([float(r["f"]) for r in rows], pa.float64())
    cols["t_k"] = pa.array([float(r["t_k"]) for r in rows], pa.float64())
    cols["verdict"] = pa.array([r["verdict"] for r in rows], pa.string())
    cols["peak_torque"] = pa.array([[float(v) for v in r["peak_torque"]] for r in rows], pa.list_(pa.float64()))
    cols["run_folder"] = pa.array([r["run_folder"] for r in rows], pa.string())
    cols["fingerprint"] = pa.array([r["fingerprint"] for r in rows], pa.string())
    cols["seed"] = pa.array([r["seed"] for r in rows], pa.int64())
    cols["reason"] = pa.array([r["reason"] for r in rows], pa.string())
    return pa.table(cols)


def _label(field: str) -> str:
    """An axis's label: its field and unit (robot.base: m for x, y, z and rad for yaw)."""
    if field.startswith("robot.base["):
        part = {"0": "x [m]", "1": "y [m]", "2": "z [m]", "3": "yaw [rad]"}.get(field[11:-1], "")
        return f"{field}: base {part}"
    section, _, key = field.partition(".")
    unit = FIELDS.get(section, {}).get(key.split("[")[0].split(".")[0])
    return f"{field} [{unit.unit}]" if unit is not None and unit.unit else field


def write_heat_map(path: Path, name: str, fields: Sequence[str], rows: Sequence[dict]) -> Path | None:
    """Draw f over the sweep's map (:func:`workcycle.sim.recording.sweep.sweep_map`): a heat map
    for two axes, a line for one. Returns the path, or None when there is nothing to map (a
    list of files) or matplotlib is missing."""
    m = sweep_map(fields, rows)
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError:
        return None
    if m is None:
        return None
    fig = Figure(figsize=(7.5, 6.0 if m.y_field else 4.5), dpi=120)
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    fig.subplots_adjust(left=0.13, right=0.97, top=0.92, bottom=0.2)
    bad = ~m.passed
    if m.y_field:
        xs, ys = np.unique(m.x), np.unique(m.y)
        grid = np.full((ys.size, xs.size), math.nan)
        on_grid = xs.size * ys.size == len(m.x)
        for xi, yi, fi in zip(m.x, m.y, m.f, strict=True):  # the cheapest of a cell's points
            j, i = np.searchsorted(ys, yi), np.searchsorted(xs, xi)
            if not math.isnan(fi) and not fi >= grid[j, i]:
                grid[j, i] = fi
        if on_grid:
            dx, dy = m.step
            im = ax.imshow(grid, origin="lower", cmap="viridis", aspect="auto",
                           extent=(xs[0] - dx / 2, xs[-1] + dx / 2, ys[0] - dy / 2, ys[-1] + dy / 2))
            lo, hi = np.nanmin(grid), np.nanmax(grid)
            for xi, yi, fi in zip(m.x, m.y, m.f, strict=True):
                if not math.isnan(fi):  # dark text on the light (dear) end of viridis
                    light = hi > lo and (fi - lo) / (hi - lo) > 0.6
                    ax.text(xi, yi, f"{fi:.0f}", ha="center", va="center", fontsize=8,
                            color="black" if light else "white")
        else:  # a sample: each point where it fell
            im = ax.scatter(m.x[~bad], m.y[~bad], c=m.f[~bad], cmap="viridis", s=80)
        fig.colorbar(im, ax=ax, label="f [N²·m²·s]")
        if bad.any():
            ax.scatter(m.x[bad], m.y[bad], marker="x", s=90, color="#d62728", linewidths=2,
                       label="no passing cycle (infeasible or out of reach)")
        if m.best is not None:
            ax.scatter([m.x[m.best]], [m.y[m.best]], marker="o", s=420, facecolors="none", edgecolors="#ff7f0e",
                       linewidths=2.5, label=f"best: f {m.f[m.best]:.2f}")
        ax.set_ylabel(_label(m.y_field))
    else:
        order = np.argsort(m.x)
        ax.plot(m.x[order], m.f[order], "o-", color="#1f77b4", label="f of the chosen cycle")
        if bad.any():
            ax.scatter(m.x[bad], np.full(bad.sum(), np.nanmin(m.f) if m.passed.any() else 0.0), marker="x",
                       s=90, color="#d62728", label="no passing cycle")
        ax.set_ylabel("f [N²·m²·s]")
        ax.grid(alpha=0.3)
    ax.set_xlabel(_label(m.x_field))
    ax.set_title(f"Sweep {name!r}: {int(m.passed.sum())} of {len(m.x)} points pass")
    if ax.get_legend_handles_labels()[0]:  # below the axes: no cell hidden
        ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.1), ncols=2, frameon=False)
    fig.savefig(path, dpi=120)
    return Path(path)


def write_outputs(folder: Path, spec, rows: Sequence[dict], *, plots: bool = True) -> dict[str, Path]:
    """Write the table, the heat map (with plots) and the recording into the sweep's folder,
    each replacing the one of an earlier run of the sweep only once all are read back."""
    stage = Path(folder) / f".tmp-summary-p{os.getpid()}-{secrets.token_hex(4)}"
    stage.mkdir()
    try:
        pq.write_table(table(spec.fields, rows), stage / FILES["table"])
        if plots:
            write_heat_map(stage / FILES["heatmap"], spec.name, spec.fields, rows)
        write_sweep_recording(stage / FILES["recording"], spec.name, spec.fields, rows)
        verify_folder(stage)
        out = {}
        for key, name in FILES.items():
            if (stage / name).exists():
                os.replace(stage / name, Path(folder) / name)
                out[key] = Path(folder) / name
        return out
    finally:
        shutil.rmtree(stage, ignore_errors=True)


#: How many rows of the table the summary prints.
_HEAD = 10


def _shown(path: Path) -> Path:
    """A path as the summary shows it: relative to the current folder where it is inside it."""
    try:
        return Path(path).relative_to(Path.cwd())
    except ValueError:
        return Path(path)


def format_sweep(spec, result) -> str:
    """The summary `workcycle sweep` prints: counts, the head of the table, the best point and
    the files (``result``: :class:`workcycle.sim.jobs.sweep.SweepResult`)."""
    rows = result.rows
    count = {v: sum(r["verdict"] == v for r in rows) for v in ("passed", "failed", "invalid")}
    lines = [f"sweep {spec.name}, seed {spec.seed}: {len(spec.points)} points: {count['passed']} passed, "
             f"{count['failed']} failed, {count['invalid']} invalid"
             + (f", {len(result.errors)} did not finish" if result.errors else "")
             + f"; {result.elapsed:.1f} s"]
    width = max([len(f) for f in spec.fields] + [8])
    lines.append(f"  {'point':>5}  " + "  ".join(f"{f:>{width}}" for f in spec.fields)
                 + f"  {'f':>10}  {'t_k [s]':>8}  verdict")
    for r in rows[:_HEAD]:
        vals = "  ".join(f"{r['values'][f]:>{width}.6g}" if isinstance(r["values"][f], float)
                         else f"{str(r['values'][f]):>{width}}" for f in spec.fields)
        f = "–" if math.isnan(r["f"]) else f"{r['f']:.2f}"
        tk = "–" if math.isnan(r["t_k"]) else f"{r['t_k']:.3f}"
        lines.append(f"  {r['index']:>5}  {vals}  {f:>10}  {tk:>8}  {r['verdict']}"
                     + (f" ({r['reason'][:70]})" if r["verdict"] == "invalid" else ""))
    if len(rows) > _HEAD:
        lines.append(f"  ... {len(rows) - _HEAD} more rows in the table")
    for index, message in sorted(result.errors.items()):
        lines.append(f"  point {index} did not finish: {message[:160]}")
    best = result.best
    if best is not None:
        where = ", ".join(f"{k} = {v:.6g}" if isinstance(v, float) else f"{k} = {v}" for k, v in best["values"].items())
        lines.append(f"best: point {best['index']} ({where}): f = {best['f']:.2f}, t_k = {best['t_k']:.3f} s, "
                     f"run folder {_shown(result.folder / best['run_folder'])}")
    else:
        lines.append("best: no point passed")
    if result.dashboard:
        lines.append(f"dashboard: {result.dashboard}")
    names = {"table": "table:    ", "heatmap": "heat map: ", "recording": "recording:"}
    for key, label in names.items():
        if key in result.files:
            shown = _shown(result.files[key])
            lines.append(f"{label} {shown}" + (f"   (open with: rerun {shown})" if key == "recording" else ""))
    return "\n".join(lines)
