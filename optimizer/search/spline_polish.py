"""The spline's gradient polish: SciPy's SLSQP on x = (control points, T), with exact derivatives.

The polish solves the spline's problem on a fixed grid in normalised time, u_i = i/N (N even,
h = T/N about ``2·dt``): f ≈ T·Σ_i ω_i Σ_j w_j M_j(u_i)², with ω the Simpson weights on [0, 1],
under |M_j(u_i)| <= M_max,j − δ_j and |q̇_j(u_i)| <= v_max,j (and the jerk limit), the control
points in their box and T in [T_min, t^(k)] as bounds.

Derivatives are exact: M is linear in the control points through q, q̇ = q'(u)/T and
q̈ = q''(u)/T², so ∂M/∂c = ∂M/∂q·N + ∂M/∂q̇·N'/T + ∂M/∂q̈·N''/T², and ∂M/∂T follows from
∂q̇/∂T = −q̇/T, ∂q̈/∂T = −2q̈/T. The partials of the closed-form dynamics ∂M/∂(q, q̇, q̈) come from
complex-step differentiation of the very function the objective uses
(workcycle.optimizer.arm.dynamics.torque_from_trig), which has no truncation error: they are exact
to round-off (tests compare the whole gradient with central differences).

Only the constraints near their limits enter SLSQP (those within ``_ACTIVE_BAND`` of it, at least
every local maximum): SLSQP's dense subproblem grows with their number. After each solve, the
constraints that came near are added and SLSQP runs again from there, until none is added. The
result is then evaluated exactly (Problem.evaluate, continuous peaks); where a peak between the
polish's samples exceeds a limit, that joint's δ grows by the excess and the polish runs again.
"""

from __future__ import annotations

import numpy as np

from workcycle.optimizer.arm.backend import closed_form
from workcycle.optimizer.arm.dynamics import torque_from_trig
from workcycle.optimizer.arm.params import dynamics_coefficients
from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.motion import spline
from workcycle.optimizer.problem.objective import TORQUE_ROUNDOFF

__all__ = ["PolishGrid", "polish"]

#: A constraint enters SLSQP when its slack is below this fraction of its limit (0.3 gives the same
#: optima with about twice the constraints, and SLSQP's time grows with them).
_ACTIVE_BAND = 0.1
#: The complex step [1]: far below round-off of any entry, exact for analytic functions.
_STEP = 1e-30
#: Rounds of "solve, add the constraints that came near" and of "tighten a limit and solve again".
_ROUNDS = 5
_TIGHTEN_ROUNDS = 4
#: SLSQP's settings: its iteration limit per solve, and its tolerance on f (relative to f ~ 1e3).
_MAXITER = 200
_FTOL = 1e-10
#: First torque and velocity back-off δ below the limits, as a fraction of them (grown when needed).
_FIRST_BACKOFF = 2e-4


def _torque(k, q, qd, qdd):
    """(m, 3) torques of the 3R arm at states (m, 3), complex or real."""
    return np.stack(torque_from_trig(k, np.sin(q[:, 1]), np.cos(q[:, 1]), np.sin(q[:, 2]), np.cos(q[:, 2]),
                                     qd[:, 0], qd[:, 1], qd[:, 2], qdd[:, 0], qdd[:, 1], qdd[:, 2]), axis=1)


class PolishGrid:
    """The polish's objective and constraints on a fixed grid of N + 1 samples in u, with their
    exact derivatives (see the module's docstring). Closed-form 3R arms, nominal plant."""

    def __init__(self, problem, n_intervals: int):
        if not closed_form(problem.arm) or not problem.uncertainty.empty:
            raise InputError("motion.model", "the spline's polish needs the 3R arm in closed form and no "
                             "[uncertainty] box")
        self.problem = problem
        self.k = dynamics_coefficients(problem.arm)
        self.m = n_intervals
        u = np.arange(n_intervals + 1) / n_intervals
        inside = ((u > 0.0) & (u < 1.0))[:, None]
        self.basis = [spline.basis(u, problem.knots, 0)] + [
            np.where(inside, spline.basis(u, problem.knots, o), 0.0) for o in (1, 2, 3)]
        self.free = [b[:, 3:-3] for b in self.basis]  # the free control points' columns
        w = np.full(n_intervals + 1, 2.0)
        w[1::2] = 4.0
        w[0] = w[-1] = 1.0
        self.omega = w / (3.0 * n_intervals)
        self.jerk = bool(np.isfinite(problem.max_jerk).any())

    def states(self, x):
        """q, q̇, q̈, d³q/dt³ at the grid, each (N + 1, n), for one x (d,)."""
        pr = self.problem
        c = spline.control_points(x, pr.q_start, pr.q_end, pr.knots)
        big_t = x[-1]
        return tuple(b @ c / big_t**o for o, b in enumerate(self.basis))

    def values(self, x):
        """f, the torques (N + 1, n), velocities and jerks at the grid, for one x (real or complex)."""
        q, qd, qdd, jerk = self.states(x)
        tau = _torque(self.k, q, qd, qdd)
        f = x[-1] * (self.omega @ (tau * tau @ self.problem.weights))
        return f, tau, qd, jerk

    def derivatives(self, x):
        """f, ∂f/∂x (d,), and the torques, velocities and jerks with their Jacobians (N + 1, n, d)."""
        pr = self.problem
        n, kk, d = pr.n, pr.knots, x.size
        big_t = x[-1]
        q, qd, qdd, jerk = self.states(x)
        tau = _torque(self.k, q, qd, qdd)
        partial = []
        for which in range(3):  # ∂τ/∂q, ∂τ/∂q̇, ∂τ/∂q̈, each (N + 1, n, n): [sample, torque, joint]
            jac = np.empty(q.shape + (n,))
            for i in range(n):
                args = [q.astype(complex), qd.astype(complex), qdd.astype(complex)]
                args[which][:, i] += 1j * _STEP
                jac[:, :, i] = _torque(self.k, *args).imag / _STEP
            partial.append(jac)
        jq, jqd, jqdd = partial
        dtau = np.zeros(tau.shape + (d,))
        dqd = np.zeros(tau.shape + (d,))
        djerk = np.zeros(tau.shape + (d,))
        b0, b1, b2, b3 = self.free
        for i in range(n):
            cols = slice(i * kk, (i + 1) * kk)
            dtau[:, :, cols] = (jq[:, :, i, None] * b0[:, None, :] + jqd[:, :, i, None] * b1[:, None, :] / big_t
                                + jqdd[:, :, i, None] * b2[:, None, :] / big_t**2)
            dqd[:, i, cols] = b1 / big_t
            djerk[:, i, cols] = b3 / big_t**3
        dtau[:, :, -1] = np.einsum("sji,si->sj", jqd, -qd / big_t) + np.einsum("sji,si->sj", jqdd, -2.0 * qdd / big_t)
        dqd[:, :, -1] = -qd / big_t
        djerk[:, :, -1] = -3.0 * jerk / big_t
        integral = self.omega @ (tau * tau @ pr.weights)
        grad = big_t * np.einsum("s,sj,sjd->d", self.omega, 2.0 * tau * pr.weights, dtau)
        grad[-1] += integral
        return big_t * integral, grad, (tau, dtau), (qd, dqd), (jerk, djerk)

    def constraints(self, x, lim_tau, lim_v, lim_jerk):
        """f, ∂f/∂x and the constraint values g >= 0 (all of them) with their Jacobian."""
        f, grad, (tau, dtau), (qd, dqd), (jerk, djerk) = self.derivatives(x)
        d = x.size
        parts = [(tau, dtau, lim_tau), (qd, dqd, lim_v)] + ([(jerk, djerk, lim_jerk)] if self.jerk else [])
        g, jac = [], []
        for val, dval, lim in parts:
            lim = np.where(np.isinf(lim), 1e300, lim)
            g += [(lim - val).ravel(), (lim + val).ravel()]
            jac += [-dval.reshape(-1, d), dval.reshape(-1, d)]
        return f, grad, np.concatenate(g), np.concatenate(jac), np.concatenate(
            [np.tile(np.where(np.isinf(lim), 1e300, lim), 2 * val.shape[0]) for val, _, lim in parts])


def _solve(grid: PolishGrid, x0, limits, bounds, chosen):
    """SLSQP rounds on the near constraints, from x0 and the constraints ``chosen`` before (a
    mask, or an empty one); returns (x, the constraints chosen, objective evaluations)."""
    from scipy.optimize import minimize  # SciPy loads where a spline is polished (0.4 s)

    cache: dict = {}

    def full(x):
        key = x.tobytes()
        if key not in cache:
            cache.clear()
            f, grad, g, jac, scale = grid.constraints(x, *limits)
            # scaled to O(1): f by its start, each constraint by its limit (SLSQP is not scale-free)
            cache[key] = (f / f_unit, grad / f_unit, g / scale, jac / scale[:, None], scale)
        return cache[key]

    x = np.array(x0, dtype=float)
    f_unit = 1.0
    f_unit = max(abs(float(full(x)[0])), 1.0)  # the unit of f: its value at the start
    cache.clear()
    evals = 0
    for k in range(_ROUNDS):
        g = full(x)[2]
        near = g < _ACTIVE_BAND
        if k and not np.any(near & ~chosen):
            break
        chosen = near if not chosen.size else (chosen | near)
        sel = np.flatnonzero(chosen)
        r = minimize(lambda z: full(z)[0], x, jac=lambda z: full(z)[1], method="SLSQP", bounds=bounds,
                     constraints=[{"type": "ineq", "fun": lambda z, sel=sel: full(z)[2][sel],
                                   "jac": lambda z, sel=sel: full(z)[3][sel]}],
                     options={"maxiter": _MAXITER, "ftol": _FTOL})
        evals += int(r.nfev)
        x = np.clip(r.x, bounds[:, 0], bounds[:, 1])
    return x, chosen, evals


def polish(problem, x0, step: float | None = None):
    """Polish a spline's decision vector x0 (d,) with SLSQP; returns (x, evaluations).

    The result keeps every limit in continuous time (Problem.evaluate with refine="all"), or is x0
    itself when the polish finds nothing feasible and cheaper.
    """
    x0 = np.asarray(x0, dtype=float)
    step = 2.0 * problem.dt if step is None else step
    m = 2 * max(1, int(np.ceil(x0[-1] / (2.0 * step))))
    grid = PolishGrid(problem, m)
    lo, hi = problem.bounds()
    bounds = np.column_stack([lo, hi])
    lim_t = problem.effective_torque_limit - TORQUE_ROUNDOFF
    back_t = _FIRST_BACKOFF * lim_t
    back_v = _FIRST_BACKOFF * problem.v_max
    back_j = _FIRST_BACKOFF * np.where(np.isinf(problem.max_jerk), 0.0, problem.max_jerk)
    best = problem.evaluate(x0, refine="all")
    best_x, evals = x0, 0
    x = x0
    n = problem.n
    chosen = np.zeros(0, dtype=bool)
    for _ in range(_TIGHTEN_ROUNDS):
        x, chosen, e = _solve(grid, x, (lim_t - back_t, problem.v_max - back_v, problem.max_jerk - back_j),
                              bounds, chosen)
        evals += e
        ev = problem.evaluate(x, refine="all")
        over = np.maximum(ev.sigma[0, :3 * n].reshape(3, n), 0.0)  # torque, velocity, box
        if not over.any() and np.all(ev.sigma[0] <= 0.0):
            if not best.feasible[0] or ev.f[0] < best.f[0]:
                best, best_x = ev, x
            break
        back_t = back_t + 2.0 * over[0]
        back_v = back_v + 2.0 * over[1]
        over_j = np.maximum(ev.sigma[0, 3 * n:4 * n], 0.0)
        back_j = back_j + 2.0 * over_j
    return best_x, evals
