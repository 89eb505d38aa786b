"""The work-cycle problem of the free-form ``spline`` motion model (workcycle.optimizer.motion.spline).

The same objective, constraints and integration rule as :class:`~workcycle.optimizer.problem.
objective.Problem`, on the spline's decision vector x = (control points [rad], T [s]):

- f = Σ w_i·∫_0^{t_k} M_i² dt by composite Simpson's rule over N = 2·⌈t_k/(2·dt)⌉ equal
  intervals (t_k = T, integrated up to the horizon 2·t^(k) at most);
- torque peaks continuous in time: every sampled local maximum of |M_j| at or above
  (1 − REFINE_MARGIN)·M_max (every one with refine="all") is refined by a golden-section search
  over the two intervals around it, as in the S-curve kernel; the same for |q̇_j| against v_max
  and, with a jerk limit, |d³q_j/dt³|;
- the control points within the A–B box plus ``margin`` (which keeps the path in it), and
  T_min <= T <= t^(k).

With a box of plants (``uncertainty``), the torque peaks are those of the worst case over it; the
cost is the nominal plant's. The torques come from the arm's own inverse dynamics
(workcycle.optimizer.arm.backend), in NumPy: any arm, the paper's in closed form.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np

from workcycle.optimizer.arm import backend
from workcycle.optimizer.arm.backend import Arm
from workcycle.optimizer.arm.uncertainty import Uncertainty
from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.base.names import spline_constraint_names
from workcycle.optimizer.base.values import per_joint
from workcycle.optimizer.motion import spline
from workcycle.optimizer.motion.profile import Timing
from workcycle.optimizer.problem.limits import CycleLimits
from workcycle.optimizer.problem.objective import REFINE_MARGIN, TORQUE_ROUNDOFF, Evaluation

__all__ = ["SplineProblem"]

# Golden-section iterations: shrink a 2·dt bracket by 0.618⁶⁰ ≈ 3e-13 (the kernel's).
_GOLDEN_ITERS = 60
_INVPHI = (math.sqrt(5.0) - 1.0) / 2.0
# Shortest duration evaluated [s]: a T below T_min is penalised anyway, this keeps it defined.
_T_FLOOR = 1e-3


@dataclasses.dataclass(frozen=True, eq=False)
class SplineProblem(CycleLimits):
    """A work-cycle problem whose every joint follows the spline; fields as Problem's, plus:

    Attributes:
      knots: K, the free control points per joint.
      margin: how far the path may go beyond each joint's A–B box [rad].
      max_jerk: (n,) jerk limit per joint [rad/s³] (inf: none).
    """

    arm: Arm
    q_start: np.ndarray
    q_end: np.ndarray
    v_max: np.ndarray
    torque_limit: np.ndarray
    cycle_cap: float
    weights: np.ndarray
    dt: float
    torque_reserve: float
    knots: int
    margin: float
    max_jerk: np.ndarray
    uncertainty: Uncertainty | None = None

    def __post_init__(self) -> None:
        backend.check_arm(self.arm)
        n = self.arm.n
        for name, kw in (("q_start", {}), ("q_end", {}), ("v_max", {"lo": 0.0, "lo_open": True}),
                         ("torque_limit", {"lo": 0.0, "lo_open": True}), ("weights", {"lo": 0.0}),
                         ("max_jerk", {"lo": 0.0, "lo_open": True, "allow_inf": True})):
            object.__setattr__(self, name, per_joint(name, getattr(self, name), n, **kw))
        object.__setattr__(self, "knots", spline.check_knots(self.knots))
        object.__setattr__(self, "margin", spline.check_margin(self.margin))
        box = self.checked_box(n)
        object.__setattr__(self, "uncertainty", box)
        object.__setattr__(self, "_box_rows", backend.box_rows(box, self.arm))

    # -- what every problem offers --------------------------------------------------------------
    shape_free = False

    @property
    def motion(self) -> tuple[str, ...]:
        return ("spline",) * self.n

    @property
    def dim(self) -> int:
        """Length of x: n·K + 1."""
        return spline.layout_dim(self.n, self.knots)

    @property
    def x_names(self) -> tuple[str, ...]:
        return spline.x_names(self.n, self.knots)

    @property
    def constraint_names(self) -> tuple[str, ...]:
        return spline_constraint_names(self.n)

    @property
    def joint_box(self) -> tuple[np.ndarray, np.ndarray]:
        """(n,) each joint's lowest and highest angle allowed [rad]: the A–B box ± margin."""
        lo = np.minimum(self.q_start, self.q_end) - self.margin
        hi = np.maximum(self.q_start, self.q_end) + self.margin
        return lo, hi

    def t_min(self) -> float:
        """The shortest duration allowed [s]: max_j |s_j| / v_max,j."""
        return max(spline.slowest_bound(self.path, self.v_max), self.dt)

    def fastest_motion(self) -> np.ndarray:
        """(n,) each joint's shortest motion at its velocity limit [s] (0 for a joint that does not move)."""
        return np.abs(self.path) / self.v_max

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(d,) the search box: every control point in its joint's box, T in [T_min, t^(k)]."""
        lo, hi = self.joint_box
        k = self.knots
        return (np.concatenate([np.repeat(lo, k), [self.t_min()]]),
                np.concatenate([np.repeat(hi, k), [self.cycle_cap]]))

    def timing(self, x) -> Timing:
        """Timing of decision vectors x (..., d): every joint starts at 0 and ends at T."""
        x = np.asarray(x, dtype=float)
        big_t = np.broadcast_to(x[..., -1:], x.shape[:-1] + (self.n,))
        zero = np.zeros_like(big_t)
        return Timing(v=zero, t0=zero, accel=zero, cruise=zero, duration=big_t, end=big_t,
                      t_max=self.cycle_cap - big_t, cycle_time=x[..., -1])

    def trajectory(self, x, t):
        """Planned joint trajectories: x (d,) or (p, d), t (n_times,) [s] ->
        q, qd, qdd of (n_times, n) or (p, n_times, n) [rad, rad/s, rad/s²]."""
        x = np.asarray(x, dtype=float)
        xs = np.atleast_2d(x)
        c = spline.control_points(xs, self.q_start, self.q_end, self.knots)
        out = [spline.spline_motion(t, c[i], max(xs[i, -1], _T_FLOOR), self.knots) for i in range(xs.shape[0])]
        q, qd, qdd = (np.stack([o[k] for o in out]) for k in range(3))
        return (q[0], qd[0], qdd[0]) if x.ndim == 1 else (q, qd, qdd)

    # -- evaluation -------------------------------------------------------------------------------
    def torques(self, q, qd, qdd) -> tuple[np.ndarray, np.ndarray]:
        """(nominal τ, the magnitude whose peaks count) at (..., n) states [N·m]."""
        tau = backend.inverse_dynamics(q, qd, qdd, self.arm)
        if self.uncertainty.empty:
            return tau, np.abs(tau)
        return tau, backend.worst_case(self.uncertainty, self._box_rows, q, qd, qdd, self.arm)

    def _probe(self, c, big_t, ip, j, t, kind):
        """Magnitudes |M_j|, |q̇_j| or |d³q_j/dt³| (kind 0, 1, 2) of particles ip at times t (M,)."""
        u = t / big_t[ip]
        inside = ((u > 0.0) & (u < 1.0))[:, None]
        cp = c[ip]

        def deriv(order):
            b = spline.basis(u, self.knots, order)
            v = np.einsum("mc,mcn->mn", b, cp)
            return v if order == 0 else np.where(inside, v / big_t[ip, None] ** order, 0.0)

        rows = np.arange(t.shape[0])
        if kind == 1:
            return np.abs(deriv(1))[rows, j]
        if kind == 2:
            return np.abs(deriv(3))[rows, j]
        return self.torques(deriv(0), deriv(1), deriv(2))[1][rows, j]

    def _refine(self, mags, hs, ends, c, big_t, thresh, kind):
        """Continuous peaks (p, n) and their times from sampled magnitudes (one (m_p, n) array
        per particle): every sampled local maximum >= thresh (n,) refined by golden section."""
        p, n = len(mags), self.n
        peak = np.empty((p, n))
        tpeak = np.empty((p, n))
        sampled = np.empty((p, n))
        cand = []
        for ip, a in enumerate(mags):
            sampled[ip] = a.max(axis=0)
            tpeak[ip] = np.argmax(a, axis=0) * hs[ip]
            pad_lo = np.vstack([np.full((1, n), -np.inf), a[:-1]])
            pad_hi = np.vstack([a[1:], np.full((1, n), -np.inf)])
            i_s, j_s = np.nonzero((a >= thresh) & (pad_lo < a) & (pad_hi <= a))
            if i_s.size:
                cand.append((np.full(i_s.size, ip), j_s, np.maximum(0.0, (i_s - 1) * hs[ip]),
                             np.minimum(ends[ip], (i_s + 1) * hs[ip])))
        peak[:] = sampled
        if not cand:
            return peak, tpeak, sampled
        ip, j, a, b = (np.concatenate(z) for z in zip(*cand, strict=True))
        cc = b - _INVPHI * (b - a)
        d = a + _INVPHI * (b - a)
        fc = self._probe(c, big_t, ip, j, cc, kind)
        fd = self._probe(c, big_t, ip, j, d, kind)
        for _ in range(_GOLDEN_ITERS):
            left = fc >= fd
            b = np.where(left, d, b)
            a = np.where(left, a, cc)
            new_c = np.where(left, b - _INVPHI * (b - a), d)
            new_d = np.where(left, cc, a + _INVPHI * (b - a))
            fnew = self._probe(c, big_t, ip, j, np.where(left, new_c, new_d), kind)
            fc, fd = np.where(left, fnew, fd), np.where(left, fc, fnew)
            cc, d = new_c, new_d
        val = np.maximum(fc, fd)
        tv = np.where(fc >= fd, cc, d)
        for k in range(ip.size):
            if val[k] > peak[ip[k], j[k]]:
                peak[ip[k], j[k]] = val[k]
                tpeak[ip[k], j[k]] = tv[k]
        return peak, tpeak, sampled

    def evaluate(self, x, refine: str = "near-limit") -> Evaluation:
        """Evaluate a swarm: x (p, d) or (d,); refine as Problem.evaluate's. Returns the Evaluation."""
        x = self.checked_swarm(x)
        if refine not in ("near-limit", "all"):
            raise InputError("refine", f"expected 'near-limit' or 'all', got {refine!r}")
        p, n = x.shape[0], self.n
        big_t = np.maximum(x[:, -1], _T_FLOOR)
        c = spline.control_points(x, self.q_start, self.q_end, self.knots)
        jerk = bool(np.isfinite(self.max_jerk).any())
        cost = np.empty((p, n))
        mags, vels, jerks, hs, ends = [], [], [], [], []
        for ip in range(p):
            end = min(big_t[ip], self.horizon)
            m = 2 * max(1, math.ceil(end / (2.0 * self.dt)))
            h = end / m
            states = _grid(self.knots, m, end / big_t[ip], jerk)
            q, qd, qdd = (states[k] @ c[ip] / big_t[ip] ** k for k in range(3))
            tau, mag = self.torques(q, qd, qdd)
            cost[ip] = _simpson_weights(m) @ (tau * tau) * h
            mags.append(mag)
            vels.append(np.abs(qd))
            if jerk:
                jerks.append(np.abs(states[3] @ c[ip]) / big_t[ip] ** 3)
            hs.append(h)
            ends.append(end)
        lim = self.effective_torque_limit
        near = 0.0 if refine == "all" else 1.0 - REFINE_MARGIN
        peak, tpeak, speak = self._refine(mags, hs, ends, c, big_t, near * lim, 0)
        vpeak = self._refine(vels, hs, ends, c, big_t, near * self.v_max, 1)[0]
        over_jerk = np.zeros((p, n))
        if jerk:
            jpeak = self._refine(jerks, hs, ends, c, big_t, near * np.where(np.isinf(self.max_jerk), np.inf,
                                                                            self.max_jerk), 2)[0]
            over_jerk = np.where(np.isinf(self.max_jerk), 0.0, jpeak - self.max_jerk)
        lo, hi = self.joint_box
        sigma = np.concatenate([peak - (lim - TORQUE_ROUNDOFF), vpeak - self.v_max, spline.within_box(c, lo, hi),
                                over_jerk, (self.t_min() - x[:, -1])[:, None],
                                (x[:, -1] - self.cycle_cap)[:, None]], axis=1)
        f = cost[:, 0] * self.weights[0]
        for j in range(1, n):
            f = f + cost[:, j] * self.weights[j]
        return Evaluation(x=x, f=f, P=cost, sigma=sigma, cycle_time=x[:, -1].copy(), peak_torque=peak,
                          peak_time=tpeak, sampled_peak=speak, names=self.constraint_names)


@functools.lru_cache(maxsize=256)
def _grid(knots: int, m: int, u_end: float, jerk: bool) -> tuple[np.ndarray, ...]:
    """The basis and its derivatives (w.r.t. u) at u_i = i·u_end/m, i = 0..m: (m + 1, K + 6) each;
    the derivatives are 0 at the ends (the arm at rest) and beyond them."""
    u = np.arange(m + 1) * (u_end / m)
    inside = ((u > 0.0) & (u < 1.0))[:, None]
    out = [spline.basis(u, knots, 0)]
    for order in range(1, 4 if jerk else 3):
        out.append(np.where(inside, spline.basis(u, knots, order), 0.0))
    for a in out:
        a.setflags(write=False)
    return tuple(out)


@functools.lru_cache(maxsize=64)
def _simpson_weights(m: int) -> np.ndarray:
    """(m + 1,) composite Simpson weights over m (even) unit intervals: 1, 4, 2, …, 4, 1, over 3."""
    w = np.full(m + 1, 2.0)
    w[1::2] = 4.0
    w[0] = w[-1] = 1.0
    w /= 3.0
    w.setflags(write=False)
    return w
