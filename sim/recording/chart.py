"""Static charts drawn in a Rerun 2D view: plots that show whole on opening, on no timeline.

A Rerun time-series view plots against the viewer's active timeline, one for the whole viewer. A
run's recording plays its cycle on ``time``; a plot against the search's iteration or against the
candidates would be empty there. So these plots are drawn as static 2D geometry: a frame, grid
lines, tick labels, axis names, the curves or markers, and a label beside each curve that names it
(no legend box to cover the data; a set of markers is named in a row under the box). They show
the same on every timeline.

Every chart is drawn in the same box of scene units, ``[0, WIDTH] x [0, HEIGHT]`` with y up, its
labels in a fixed margin around it, so that :func:`chart_view` frames any chart of any data with
the same visual bounds: a blueprint holding chart views depends on no data. The numbers are the
data's own: tick labels give the values in the axis' unit (a log axis is labelled in decades,
1e-3, 0.01, ...). The charts do not rescale their ticks when zoomed; the scalars behind them are
in the recordings too, for the viewer's own time-series views.

Each chart is the entity tree under one path ``P``: ``P`` (view coordinates: x right, y up),
``P/frame``, ``P/grid``, ``P/ticks``, ``P/axes`` (the axis names), ``P/trace/{k}`` (trace k's line
strips; its markers at ``P/trace/{k}/markers``, their labels at ``P/trace/{k}/labels``),
``P/names`` (each trace's name beside it) and ``P/note`` (a remark, such as why nothing is drawn).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from workcycle.sim.recording.palette import lighter

__all__ = ["HEIGHT", "WIDTH", "Trace", "chart_view", "log_chart", "log_ticks", "nice_ticks", "tick_label"]

#: The box every chart is drawn in [scene units], wider than tall, like a printed plot.
WIDTH, HEIGHT = 2.0, 1.0
# The margin around the box that the view shows, for tick labels, axis names and the curves'
# names [scene units]: left, right, below and above.
_LEFT, _RIGHT, _BELOW, _ABOVE = 0.16, 0.26, 0.3, 0.16
# Share of the data's span added on each side, so that no marker sits on the frame.
_PAD = 0.05
# Values this close, relative to their size, are one value: the axis spans ±10 % around it (tick
# labels could not tell them apart).
_SAME = 1e-9
# Fixed-point tick labels up to this many decimals; finer steps are written with an exponent.
_MAX_DECIMALS = 4
# Ticks wanted per axis (the nice-number rule picks between about 3 and 7).
_TICKS = 5
# The most decades labelled on a log axis (more are thinned to every 2nd, 3rd, ...).
_LOG_TICKS = 7
# How far above its curve's last point a name sits [scene units]: clear of a marker there.
_NAME_RISE = 0.065
# Smallest vertical distance between two curves' names [scene units] (about a text line at the
# view sizes of the layouts).
_NAME_GAP = 0.075
# Colours: frame and tick labels, grid lines, axis names, notes.
_FRAME, _GRID, _TEXT = (150, 150, 150), (48, 48, 48), (215, 215, 215)
# Line widths and the invisible marker under a label [ui points].
_W_FRAME, _W_GRID, _R_LABEL = 1.0, 0.5, 0.01
# The names of marker-only traces: in a row under the x axis' name, this far below the box, the
# first this far from the box's right end and the next ones this far apart [scene units].
_KEY_DROP, _KEY_RIGHT, _KEY_STEP = 0.2, 0.15, 0.42
# How far below its marker a point's label sits [scene units].
_POINT_LABEL_DROP = 0.055
# How much lighter a curve's name is than its curve: legible on the viewer's dark background.
_NAME_LIGHTEN = 0.35


@dataclass(frozen=True)
class Trace:
    """One curve or set of markers of a chart.

    Attributes:
      x, y: (m,) the points, in the axes' units; non-finite points (and non-positive y on a log
        axis) are left out, splitting a line.
      name: its name, written beside it (empty: none).
      color: RGB, components 0-255.
      width: the line's width [ui points]; 0 draws no line.
      marker: the markers' radius [ui points]; 0 draws none.
      point_labels: (m,) a short text written under each marker (None: none).
    """

    x: Sequence[float]
    y: Sequence[float]
    name: str
    color: Sequence[int]
    width: float = 1.5
    marker: float = 0.0
    point_labels: Sequence[str] | None = None


def chart_view(origin: str, name: str) -> rrb.Spatial2DView:
    """A 2D view framing the chart at ``origin`` (any chart: the bounds are the box's)."""
    return rrb.Spatial2DView(origin=origin, name=name, visual_bounds=rrb.VisualBounds2D(
        x_range=(-_LEFT, WIDTH + _RIGHT), y_range=(-_BELOW, HEIGHT + _ABOVE)))


def nice_ticks(lo: float, hi: float, count: int = _TICKS) -> np.ndarray:
    """Ticks at 1, 2 or 5 times a power of ten, about ``count`` of them, within [lo, hi]."""
    span = hi - lo
    if not (math.isfinite(span) and span > 0):
        return np.array([lo])
    raw = span / count
    mag = 10.0 ** math.floor(math.log10(raw))
    step = next(m * mag for m in (1, 2, 5, 10) if m * mag >= raw)
    first = math.ceil(lo / step - 1e-9)
    return np.array([k * step for k in range(first, math.floor(hi / step + 1e-9) + 1)])


def log_ticks(lo: float, hi: float) -> np.ndarray:
    """Decades k (for 10^k) within [lo, hi] (in decades), at most :data:`_LOG_TICKS` of them."""
    first, last = math.ceil(lo - 1e-9), math.floor(hi + 1e-9)
    if last < first:
        return np.array([round((lo + hi) / 2)], dtype=float)
    step = max(1, math.ceil((last - first + 1) / _LOG_TICKS))
    return np.arange(first, last + 1, step, dtype=float)


def tick_label(v: float, step: float, log: bool = False) -> str:
    """A tick's text: a decade 10^v on a log axis (``1e-6``, ``0.01``, ``1``, ``100``, ``1e4``), else
    the value with as many decimals as the step needs, or in exponent form for very small or very
    large values."""
    if log:
        k = round(v)
        return f"{10.0 ** k:g}" if -2 <= k <= 3 else f"1e{k}"
    if v == 0 or abs(v) < 1e-9 * abs(step):
        return "0"
    decimals = max(0, -math.floor(math.log10(abs(step)) + 1e-9))
    if decimals <= _MAX_DECIMALS and abs(v) < 1e5:
        return f"{v:.{decimals}f}"
    # as many significant digits as tell this tick from the next one
    digits = min(max(math.ceil(math.log10(abs(v) / abs(step)) - 1e-9) + 1, 1), 12)
    return f"{v:.{digits}g}"


def _range(values: list[np.ndarray], pad: float) -> tuple[float, float]:
    vals = np.concatenate([v[np.isfinite(v)] for v in values]) if values else np.array([])
    if vals.size == 0:
        return 0.0, 1.0
    lo, hi = float(vals.min()), float(vals.max())
    if hi - lo <= _SAME * max(abs(lo), abs(hi)):  # one value, or round-off apart: ±10 % around it
        half = abs(lo) * 0.1 if lo else 1.0
        return lo - half, hi + half
    return lo - pad * (hi - lo), hi + pad * (hi - lo)


def _segments(px: np.ndarray, py: np.ndarray) -> list[np.ndarray]:
    """The runs of finite points of a polyline, each of two points or more."""
    ok = np.isfinite(px) & np.isfinite(py)
    runs, start = [], None
    for k, good in enumerate(np.append(ok, False)):
        if good and start is None:
            start = k
        elif not good and start is not None:
            if k - start >= 2:
                runs.append(np.column_stack([px[start:k], py[start:k]]))
            start = None
    return runs


def _spread(anchors: list[float], gap: float, lo: float, hi: float) -> list[float]:
    """Move the names' heights apart to at least ``gap``, in order, within [lo, hi]."""
    order = np.argsort(anchors, kind="stable")
    ys = [anchors[k] for k in order]
    for k in range(1, len(ys)):
        ys[k] = max(ys[k], ys[k - 1] + gap)
    over = ys[-1] - hi if ys else 0.0
    if over > 0:
        ys = [y - over for y in ys]
    for k in range(len(ys) - 2, -1, -1):
        ys[k] = min(ys[k], ys[k + 1] - gap)
    ys = [max(y, lo) for y in ys]
    out = [0.0] * len(ys)
    for k, y in zip(order, ys, strict=True):
        out[k] = y
    return out


def log_chart(rec: rr.RecordingStream, entity: str, traces: Sequence[Trace], *, x_name: str, y_name: str,
              log_y: bool = False, x_ticks: Sequence[tuple[float, str]] | None = None, note: str = "",
              x_range: tuple[float, float] | None = None, y_range: tuple[float, float] | None = None,
              pad: float = _PAD) -> None:
    """Log a static chart under ``entity`` (see the module docstring for its entities).

    Args:
      rec: the recording stream.
      entity: the chart's path, the origin of its :func:`chart_view`.
      traces: the curves and markers, drawn in order (the last on top).
      x_name, y_name: the axes' names with their units, e.g. ``"iteration"``, ``"f − f_best [N²·m²·s]"``.
      log_y: a log y axis: y is drawn as log10(y), and points with y <= 0 are left out.
      x_ticks: (value, label) pairs to use instead of computed x ticks (categories such as
        candidate numbers).
      note: a remark written in the box, e.g. why a trace is empty.
      x_range, y_range: the ranges to show, in the data's units, padded as the data's are
        (None: the data's).
      pad: the share of the data's span added on each side (markers want more room than lines).
    """
    xs = [np.asarray(t.x, dtype=float) for t in traces]
    ys = []
    for t in traces:
        y = np.asarray(t.y, dtype=float)
        if log_y:
            with np.errstate(divide="ignore", invalid="ignore"):
                y = np.where(y > 0, np.log10(np.where(y > 0, y, 1.0)), np.nan)
        ys.append(y)
    x_lo, x_hi = _range(xs + ([np.array([v for v, _ in x_ticks])] if x_ticks else []), pad)
    y_lo, y_hi = _range([y[np.isfinite(x)] for x, y in zip(xs, ys, strict=True)], pad)
    if x_range is not None:
        x_lo, x_hi = _range([np.asarray(x_range, dtype=float)], pad)
    if y_range is not None:
        y_lo, y_hi = _range([np.log10(y_range) if log_y else np.asarray(y_range, dtype=float)], pad)

    def sx(x):
        return (np.asarray(x, dtype=float) - x_lo) / (x_hi - x_lo) * WIDTH

    def sy(y):
        return (np.asarray(y, dtype=float) - y_lo) / (y_hi - y_lo) * HEIGHT

    rec.log(entity, rr.ViewCoordinates.RUF, static=True)
    rec.log(f"{entity}/frame", rr.LineStrips2D([[[0, 0], [WIDTH, 0], [WIDTH, HEIGHT], [0, HEIGHT], [0, 0]]],
                                               colors=[_FRAME], radii=[-_W_FRAME], draw_order=1.0), static=True)
    if x_ticks is None:
        xt = nice_ticks(x_lo, x_hi)
        x_ticks = [(v, tick_label(v, xt[1] - xt[0] if len(xt) > 1 else v)) for v in xt]
    yt = log_ticks(y_lo, y_hi) if log_y else nice_ticks(y_lo, y_hi)
    y_step = yt[1] - yt[0] if len(yt) > 1 else 1.0
    y_ticks = [(v, tick_label(v, y_step, log_y)) for v in yt]
    grid = ([[[sx(v), 0], [sx(v), HEIGHT]] for v, _ in x_ticks]
            + [[[0, sy(v)], [WIDTH, sy(v)]] for v, _ in y_ticks])
    rec.log(f"{entity}/grid", rr.LineStrips2D(grid, colors=[_GRID], radii=[-_W_GRID], draw_order=0.5), static=True)
    # Tick labels: below the frame for x; on the left edge for y, except at the bottom corner when
    # an x label is there too.
    corner = any(sx(v) < 0.1 * WIDTH for v, _ in x_ticks)
    y_shown = [(v, s) for v, s in y_ticks if not (corner and sy(v) < 0.06 * HEIGHT)]
    tick_xy = [[sx(v), -0.045] for v, _ in x_ticks] + [[0.0, sy(v)] for v, _ in y_shown]
    tick_text = [s for _, s in x_ticks] + [s for _, s in y_shown]
    rec.log(f"{entity}/ticks", rr.Points2D(tick_xy, radii=[-_R_LABEL], colors=[_FRAME], labels=tick_text,
                                           show_labels=True, draw_order=5.0), static=True)
    # The axes' names: the x axis' below its tick labels, the y axis' above the box, both centred
    # (a label is drawn centred on its point, and text cannot turn to run along the y axis).
    rec.log(f"{entity}/axes", rr.Points2D(
        [[WIDTH / 2, -0.13], [WIDTH / 2, HEIGHT + 0.08]], radii=[-_R_LABEL], colors=[_TEXT],
        labels=[x_name, y_name + (" (log scale)" if log_y else "")], show_labels=True, draw_order=5.0), static=True)
    names, anchors, colors = [], [], []  # a curve is named by its end, a set of markers in the bottom row
    for k, (t, x, y) in enumerate(zip(traces, xs, ys, strict=True)):
        px, py = sx(x), sy(y)
        inside = np.isfinite(px) & np.isfinite(py)
        if t.width > 0:
            strips = _segments(px, py)
            if strips:
                rec.log(f"{entity}/trace/{k}", rr.LineStrips2D(strips, colors=[t.color], radii=[-t.width],
                                                               draw_order=2.0 + 0.01 * k), static=True)
        if t.marker > 0 and inside.any():
            rec.log(f"{entity}/trace/{k}/markers", rr.Points2D(
                np.column_stack([px[inside], py[inside]]), colors=[t.color], radii=[-t.marker],
                draw_order=3.0 + 0.01 * k), static=True)
        if t.point_labels is not None and inside.any():
            rec.log(f"{entity}/trace/{k}/labels", rr.Points2D(
                np.column_stack([px[inside], py[inside] - _POINT_LABEL_DROP]), colors=[lighter(t.color, _NAME_LIGHTEN)],
                radii=[-_R_LABEL], labels=[str(s) for s, ok in zip(t.point_labels, inside, strict=True) if ok],
                show_labels=True, draw_order=6.0), static=True)
        if t.name and inside.any():
            last = np.flatnonzero(inside)[-1]
            names.append(t.name)
            anchors.append(None if t.width == 0 else (float(px[last]), float(py[last])))
            colors.append(lighter(t.color, _NAME_LIGHTEN))
    if names:
        lines = [k for k, a in enumerate(anchors) if a is not None]
        heights = _spread([anchors[k][1] + _NAME_RISE for k in lines], _NAME_GAP, 0.04, HEIGHT - 0.03)
        xy = [[0.0, 0.0]] * len(names)
        for k, h in zip(lines, heights, strict=True):
            # a curve's name centred at its last point, pulled into the box so that it stays inside
            xy[k] = [min(max(anchors[k][0], 0.18 * WIDTH), 0.84 * WIDTH), h]
        marks = [k for k, a in enumerate(anchors) if a is None]
        for j, k in enumerate(marks):
            # a set of markers has no end to name it by: a row under the box, from the right
            xy[k] = [WIDTH - _KEY_RIGHT - j * _KEY_STEP, -_KEY_DROP]
        rec.log(f"{entity}/names", rr.Points2D(xy, radii=[-_R_LABEL], colors=colors, labels=names, show_labels=True,
                                               draw_order=6.0), static=True)
    if note:  # at the top of the box, clear of the names, which sit by their curves' ends
        rec.log(f"{entity}/note", rr.Points2D([[WIDTH / 2, HEIGHT - 0.08]], radii=[-_R_LABEL], colors=[_TEXT],
                                              labels=[note], show_labels=True, draw_order=6.0), static=True)
