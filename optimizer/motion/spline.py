"""The free-form motion model ``spline``: every joint follows a quintic B-spline (C⁴) from A to B.

Joint j's path over the cycle [0, T] is q_j(t) = Σ_i c_ij·N_i(t/T), with N_i the clamped B-spline
basis of degree 5 on [0, 1] with K interior knots, and K + 6 control points c_ij. The first three
control points are A and the last three B, so that the arm is at rest at both ends (q̇ = q̈ = 0,
the degree-5 spline's value, slope and curvature at an end depend on its first three control
points only). The K control points between are free: the decision vector is

    x = (q1_k1 .. q1_kK, q2_k1 .. q2_kK, …, qn_k1 .. qn_kK, T)   [rad, …, rad, s]

(names from :func:`x_names`). A B-spline lies in the convex hull of its control points, so
control points within the joint's A–B box (widened by ``motion.margin``) keep the whole path in
it; the search box is that box.

The interior knots are clustered towards both ends, u_k = (1 − cos(π·k/(K + 1)))/2: a cheap
rest-to-rest move brakes and accelerates hard at its ends, where q̈ must still start from 0.

With K = 0 the spline is the Bézier curve of degree 5 with control points (A, A, A, B, B, B),
which is exactly the quintic rest-to-rest polynomial s·(10u³ − 15u⁴ + 6u⁵) of the ``quintic``
model (tested to round-off).

The basis comes from SciPy's ``BSpline`` (one vector-valued spline whose control points are the
identity), so its derivatives are exact polynomials, not differences.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from workcycle.optimizer.base.errors import InputError

__all__ = ["DEGREE", "MAX_KNOTS", "basis", "check_knots", "check_margin", "control_points", "knot_vector",
           "layout_dim", "slowest_bound", "spline_motion", "straight_line", "within_box", "x_names"]

#: Degree of the B-spline: 5, so that q is C⁴ and the jerk is continuous.
DEGREE = 5
#: Most free control points per joint (a bound on one evaluation's work).
MAX_KNOTS = 64
#: Control points fixed at each end (A three times, B three times): q̇ = q̈ = 0 there.
_FIXED = 3


def check_knots(knots) -> int:
    """The number K of free control points per joint, checked (an int in [0, MAX_KNOTS])."""
    if isinstance(knots, bool) or not isinstance(knots, (int, np.integer)) or not 0 <= knots <= MAX_KNOTS:
        raise InputError("knots", f"expected an integer from 0 to {MAX_KNOTS}, got {knots!r}")
    return int(knots)


def layout_dim(n: int, knots: int) -> int:
    """Length of x for n joints and K free control points each: n·K + 1."""
    return n * knots + 1


def x_names(n: int, knots: int) -> tuple[str, ...]:
    """The names of x's entries: ``q<joint>_k<knot>`` [rad], then ``T`` [s]."""
    return tuple(f"q{j}_k{k}" for j in range(1, n + 1) for k in range(1, knots + 1)) + ("T",)


@functools.lru_cache(maxsize=None)
def knot_vector(knots: int) -> np.ndarray:
    """(K + 12,) the clamped knot vector on [0, 1]: 0 six times, the K interior knots
    (clustered towards the ends), 1 six times."""
    k = np.arange(1, knots + 1)
    inner = 0.5 - 0.5 * np.cos(np.pi * k / (knots + 1))
    t = np.concatenate([np.zeros(DEGREE + 1), inner, np.ones(DEGREE + 1)])
    t.setflags(write=False)
    return t


@functools.lru_cache(maxsize=None)
def _splines(knots: int) -> tuple:
    """The basis as vector-valued splines (SciPy's BSpline) and their first three derivatives
    (w.r.t. u)."""
    from scipy.interpolate import BSpline  # SciPy loads with the first spline (0.4 s), not for every scenario

    ncp = knots + 2 * _FIXED
    b = BSpline(knot_vector(knots), np.eye(ncp), DEGREE, extrapolate=False)
    return (b, b.derivative(1), b.derivative(2), b.derivative(3))


def basis(u, knots: int, order: int = 0) -> np.ndarray:
    """(..., K + 6) the basis functions' order-th derivative d^order N_i/du^order at u in [0, 1]
    (u is clipped into [0, 1]); order in 0..3."""
    u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
    return np.nan_to_num(_splines(knots)[order](u), nan=0.0)


def control_points(x, q_a, q_b, knots: int) -> np.ndarray:
    """(..., K + 6, n) the control points of decision vectors x (..., n·K + 1): A three times,
    the free ones, B three times [rad]. Keeps x's dtype (complex x for complex-step derivatives)."""
    x = np.asarray(x)
    q_a = np.asarray(q_a, dtype=float)
    n = q_a.shape[0]
    if x.shape[-1] != layout_dim(n, knots):
        raise InputError("x", f"expected {layout_dim(n, knots)} entries for {n} joints and {knots} "
                         f"knots, got {x.shape[-1]}")
    lead = x.shape[:-1]
    free = np.swapaxes(x[..., :n * knots].reshape(lead + (n, knots)), -1, -2)  # (..., K, n)
    ends = [np.broadcast_to(q, lead + (_FIXED, n)).astype(x.dtype) for q in (q_a, np.asarray(q_b, dtype=float))]
    return np.concatenate([ends[0], free, ends[1]], axis=-2)


def spline_motion(t, c, big_t, knots: int, jerk: bool = False):
    """Joint motion of one cycle at times t, held at A before 0 and at B after T.

    Args:
      t: (m,) times [s].  c: (K + 6, n) control points [rad].  big_t: the duration T [s] > 0.
      knots: K.  jerk: also return the third derivative.
    Returns:
      q, qd, qdd [rad, rad/s, rad/s²] (and d³q/dt³ [rad/s³] with jerk), each (m, n).
    """
    t = np.asarray(t, dtype=float)
    u = t / big_t
    inside = ((u > 0.0) & (u < 1.0))[:, None]
    out = [basis(u, knots, 0) @ c]
    for order in range(1, 4 if jerk else 3):
        out.append(np.where(inside, basis(u, knots, order) @ c / big_t**order, 0.0))
    return tuple(out)


def within_box(c, lo, hi) -> np.ndarray:
    """(..., n) how far the control points c (..., K + 6, n) reach beyond [lo, hi] (n,) [rad],
    0 inside: a bound on how far the path itself does (convex hull)."""
    return np.maximum(np.max(c - hi, axis=-2), np.max(lo - c, axis=-2)).clip(min=0.0)


def slowest_bound(path, v_max) -> float:
    """The shortest T any motion can have [s]: max_j |s_j| / v_max,j (its mean speed is below its peak)."""
    return float(max(abs(s) / v for s, v in zip(path, v_max, strict=True)))


def straight_line(q_a, q_b, knots: int) -> np.ndarray:
    """(n·K,) free control points on the straight line from A to B in joint space, at the
    Greville abscissae (the quintic-like motion)."""
    t = knot_vector(knots)
    ncp = knots + 2 * _FIXED
    greville = np.array([t[i + 1:i + 1 + DEGREE].mean() for i in range(ncp)])[_FIXED:-_FIXED]
    q_a = np.asarray(q_a, dtype=float)
    q_b = np.asarray(q_b, dtype=float)
    return np.concatenate([q_a[j] + (q_b[j] - q_a[j]) * greville for j in range(q_a.shape[0])])


def check_margin(margin) -> float:
    """The overshoot allowed beyond the A–B box [rad], checked (finite, >= 0)."""
    if isinstance(margin, bool) or not isinstance(margin, (int, float)) or not (math.isfinite(margin) and margin >= 0):
        raise InputError("margin", f"expected a finite angle >= 0 [rad], got {margin!r}")
    return float(margin)
