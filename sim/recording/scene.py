"""The 3D view's furniture in a run's recording (:mod:`workcycle.sim.recording.run`): a scale bar,
the base frame's axes, and an invisible margin around the scene. Lengths in m.
"""

from __future__ import annotations

import math

import numpy as np
import rerun as rr

__all__ = ["MARGIN", "AXIS_COLORS", "finite_rows", "log_margin", "log_scale", "nice_length"]

#: The 3D view frames the scene with this share of its size to spare on each side, room for the
#: labels of A and B (which the viewer centres on their points).
MARGIN = 0.2
#: The base frame's x, y and z axes (RGB).
AXIS_COLORS = ((230, 80, 80), (80, 200, 80), (90, 140, 255))


def finite_rows(points: np.ndarray) -> np.ndarray:
    """The rows of points (m, 3) whose coordinates are all finite."""
    return points[np.all(np.isfinite(points), axis=1)]


def nice_length(span: float) -> float:
    """A scale bar's length [m]: 1, 2 or 5 times a power of ten, about a quarter of ``span``."""
    raw = max(span, 1e-3) / 4
    mag = 10.0 ** math.floor(math.log10(raw))
    return max(m * mag for m in (1, 2, 5) if m * mag <= raw * 1.0000001)


def log_scale(rec, points: np.ndarray, path: np.ndarray) -> None:
    """A scale bar on the floor under the middle of the end effector's path (points the view
    frames, of which the finite ones count, and the planned path (T, 3) [m]), along x, and the
    base frame's axes."""
    points = finite_rows(points)
    lo, hi = points.min(axis=0), points.max(axis=0)
    length = nice_length(float(np.max(hi[:2] - lo[:2])))
    middle = np.append(np.mean(path[:, :2], axis=0), 0.0)
    a, b = middle - [length / 2, 0.0, 0.0], middle + [length / 2, 0.0, 0.0]
    tick = np.array([0.0, 0.04 * length, 0.0])
    rec.log("world/scale", rr.LineStrips3D([[a, b], [a - tick, a + tick], [b - tick, b + tick]], radii=[-2.0],
                                           colors=[(230, 230, 230)], labels=[f"{length:g} m", "", ""],
                                           show_labels=True), static=True)
    axes = np.eye(3) * 0.5 * length
    rec.log("world/axes", rr.Arrows3D(vectors=axes, radii=[-1.5], colors=list(AXIS_COLORS), labels=["x", "y", "z"],
                                      show_labels=True), static=True)


def log_margin(rec, points: np.ndarray) -> None:
    """Invisible corners a share :data:`MARGIN` beyond the scene's box (points (m, 3) [m]): the
    view frames them too, so that the labels of points at the box's edge (A, B) are not cut off
    at the panel's edge."""
    points = finite_rows(points)
    lo, hi = points.min(axis=0), points.max(axis=0)
    pad = MARGIN * float(np.max(hi - lo))
    corners = np.array([[x, y, z] for x in (lo[0] - pad, hi[0] + pad) for y in (lo[1] - pad, hi[1] + pad)
                        for z in (lo[2], hi[2] + pad)])
    rec.log("world/margin", rr.Points3D(corners, radii=[-0.01], colors=[(0, 0, 0, 0)]), static=True)
