"""The work-cycle objective (eqs. (3), (15), (16)), its 18 constraints (10), (11) and the
paper's penalty (12)-(14), (17), evaluated for a whole swarm in one call.

Integration rule: each particle's cycle [0, t_k] is split into N = 2·⌈t_k / (2·dt)⌉ equal
intervals (h = t_k / N <= dt) and ∫ M_i² dt is taken with composite Simpson's rule, so the
integral ends exactly at t_k. At the paper's x* this gives 4767.12, the exact integral (the
paper's fixed-step value is 4765.15). A cycle longer than ``horizon`` (twice the cycle-time cap
by default; it is infeasible by eq. 11 anyway) is integrated up to the horizon only.

Torque peaks are continuous-time: see :mod:`optimizer._kernel`. A result called feasible here
keeps |M_i| <= M_max,i at every instant of the planned motion, not only at the samples.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from . import _kernel
from .params import ArmParams, dynamics_coefficients
from .profile import timing

__all__ = ["Problem", "Evaluation", "constraint_names", "penalty", "paper_h", "REFINE_MARGIN"]

#: In the swarm evaluation, peaks of joints whose sampled peak is below (1 − REFINE_MARGIN)·M_max
#: are left at their sampled value: the continuous peak exceeds the sampled one by far less
#: (about 0.2 % at dt = 5 ms, tested), so such a joint is feasible either way.
REFINE_MARGIN = 0.02

#: A peak torque counts as within its limit only this far below it [N·m]. The continuous peak
#: is exact to about 1e-12 N·m, and MuJoCo's inverse dynamics agrees with this model to about
#: 1e-12 N·m, so an optimum on its limit could otherwise fail the replay's no-tolerance check by
#: round-off alone.
TORQUE_ROUNDOFF = 1e-9


def constraint_names() -> tuple[str, ...]:
    """Names of the 18 constraints σ_k(x) <= 0, in the order of Evaluation.sigma."""
    names = []
    names += [f"v{i} >= 0" for i in (1, 2, 3)]
    names += [f"v{i} <= v_max" for i in (1, 2, 3)]
    names += [f"t{i} >= 0" for i in (1, 2, 3)]
    names += [f"t{i} <= t_max" for i in (1, 2, 3)]
    names += [f"|M{i}| <= M_max" for i in (1, 2, 3)]
    names += [f"t_d{i} > 0" for i in (1, 2, 3)]
    return tuple(names)


CONSTRAINTS = constraint_names()


def paper_h(n) -> np.ndarray:
    """The paper's penalty schedule h(n) = n·√n, eq. (14); n is the iteration number (>= 1)."""
    n = np.asarray(n, dtype=float)
    return n * np.sqrt(n)


def penalty(sigma, n, alpha: float = 100.0, weights=None) -> np.ndarray:
    """The paper's penalty F = α·h(n)·Σ_k p_k·max(σ_k, 0), eq. (13).

    Args:
      sigma: (..., 18) constraint values, feasible where <= 0 [mixed units: rad/s, s, N·m].
      n: iteration number (>= 1).
      alpha: α, the overall penalty factor.
      weights: (18,) p_k, 1 by default.
    Returns:
      (...,) penalty values.
    """
    sigma = np.asarray(sigma, dtype=float)
    p = np.ones(sigma.shape[-1]) if weights is None else np.asarray(weights, dtype=float)
    return alpha * paper_h(n) * np.sum(p * np.maximum(sigma, 0.0), axis=-1)


@dataclasses.dataclass(frozen=True)
class Evaluation:
    """The objective of a swarm of n cycles.

    Attributes:
      x: (n, 6) the decision vectors evaluated [rad/s, s].
      f: (n,) Σ w_i·P_i [N²·m²·s].
      P: (n, 3) P_i = ∫_0^{t_k} M_i² dt [N²·m²·s].
      sigma: (n, 18) constraint values σ_k(x), feasible where <= 0, named by CONSTRAINTS.
      cycle_time: (n,) t_k(x) [s].
      peak_torque: (n, 3) max |M_i| over the cycle [N·m].
      peak_time: (n, 3) when that maximum occurs [s].
      sampled_peak: (n, 3) max |M_i| over the integration samples only [N·m].
    """

    x: np.ndarray
    f: np.ndarray
    P: np.ndarray
    sigma: np.ndarray
    cycle_time: np.ndarray
    peak_torque: np.ndarray
    peak_time: np.ndarray
    sampled_peak: np.ndarray

    @property
    def violation(self) -> np.ndarray:
        """(n,) Σ_k max(σ_k, 0), the unweighted total violation (0 when feasible)."""
        return np.sum(np.maximum(self.sigma, 0.0), axis=-1)

    @property
    def feasible(self) -> np.ndarray:
        """(n,) True where every σ_k <= 0."""
        return np.all(self.sigma <= 0.0, axis=-1)

    def violations(self, i: int = 0) -> dict[str, float]:
        """Violated constraints of particle i: name -> amount σ_k > 0."""
        return {name: float(v) for name, v in zip(CONSTRAINTS, self.sigma[i]) if v > 0.0}


def _vec3(name, value, positive=False, nonneg=False):
    a = np.asarray(value, dtype=float)
    if a.shape == ():
        a = np.full(3, float(a))
    if a.shape != (3,):
        raise ValueError(f"{name}: expected a scalar or 3 values, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: values must be finite")
    if positive and np.any(a <= 0):
        raise ValueError(f"{name}: values must be positive")
    if nonneg and np.any(a < 0):
        raise ValueError(f"{name}: values must be non-negative")
    return a


@dataclasses.dataclass(frozen=True, eq=False)
class Problem:
    """One work-cycle optimisation problem (spec §3-5) in SI units.

    Attributes:
      arm: the manipulator.
      q_start, q_end: (3,) joint angles at A and B [rad].
      t_accel: (3,) t_a per joint [s], > 0.
      t_const: (3,) t_z per joint [s], >= 0.
      v_max: (3,) velocity limits [rad/s].
      torque_limit: (3,) M_max per joint [N·m].
      cycle_cap: t^(k), the cycle-time cap [s].
      weights: (3,) w_i of eq. (15).
      dt: largest integration step [s].
      torque_reserve: fraction of each torque limit held back from the search, in [0, 1).
    """

    arm: ArmParams
    q_start: np.ndarray
    q_end: np.ndarray
    t_accel: np.ndarray = dataclasses.field(default_factory=lambda: np.full(3, 0.05))
    t_const: np.ndarray = dataclasses.field(default_factory=lambda: np.full(3, 0.1))
    v_max: np.ndarray = dataclasses.field(default_factory=lambda: np.full(3, 1.15))
    torque_limit: np.ndarray = dataclasses.field(default_factory=lambda: np.array([10.0, 50.0, 30.0]))
    cycle_cap: float = 10.0
    weights: np.ndarray = dataclasses.field(default_factory=lambda: np.array([0.1, 0.6, 0.3]))
    dt: float = 0.005
    torque_reserve: float = 0.0

    def __post_init__(self) -> None:
        fields = {
            "q_start": _vec3("q_start", self.q_start),
            "q_end": _vec3("q_end", self.q_end),
            "t_accel": _vec3("t_accel", self.t_accel, positive=True),
            "t_const": _vec3("t_const", self.t_const, nonneg=True),
            "v_max": _vec3("v_max", self.v_max, positive=True),
            "torque_limit": _vec3("torque_limit", self.torque_limit, positive=True),
            "weights": _vec3("weights", self.weights, nonneg=True),
        }
        for name, arr in fields.items():
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        if not (math.isfinite(self.cycle_cap) and self.cycle_cap > 0):
            raise ValueError("cycle_cap: must be a positive number of seconds")
        if not (math.isfinite(self.dt) and 0 < self.dt <= self.cycle_cap):
            raise ValueError("dt: must be positive and not longer than the cycle-time cap")
        if not (math.isfinite(self.torque_reserve) and 0 <= self.torque_reserve < 1):
            raise ValueError("torque_reserve: must be a fraction in [0, 1)")
        object.__setattr__(self, "_k", dynamics_coefficients(self.arm))

    # -- derived quantities -------------------------------------------------------------------
    @property
    def path(self) -> np.ndarray:
        """(3,) signed joint paths s_i = φ_i(B) − φ_i(A) [rad], eq. (4)."""
        return self.q_end - self.q_start

    @property
    def effective_torque_limit(self) -> np.ndarray:
        """(3,) the limits the search must respect, (1 − reserve)·M_max [N·m]."""
        return self.torque_limit * (1.0 - self.torque_reserve)

    @property
    def horizon(self) -> float:
        """Latest time integrated [s]: twice the cycle-time cap."""
        return 2.0 * self.cycle_cap

    @property
    def coefficients(self) -> np.ndarray:
        """(8,) lumped dynamics constants of the arm."""
        return self._k

    def v_min(self) -> np.ndarray:
        """(3,) slowest nominal velocities that still let each joint finish within the cap
        when it starts at 0 [rad/s]."""
        room = self.cycle_cap - 2.0 * self.t_accel - self.t_const
        return np.where(room > 0, np.abs(self.path) / np.maximum(room, 1e-300), np.inf)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(6,) lower and upper bounds of a search box that contains every feasible x."""
        lo = np.concatenate([np.minimum(self.v_min(), self.v_max), np.zeros(3)])
        hi = np.concatenate([self.v_max, np.full(3, self.cycle_cap)])
        return lo, hi

    # -- evaluation ---------------------------------------------------------------------------
    def evaluate(self, x, refine: str = "near-limit") -> Evaluation:
        """Evaluate a swarm.

        Args:
          x: (n, 6) or (6,) decision vectors (v1, v2, v3 [rad/s], t1, t2, t3 [s]).
          refine: "near-limit" refines the torque peaks of joints whose sampled peak comes
            within REFINE_MARGIN of the limit (enough for exact feasibility, and fast);
            "all" refines every sampled local maximum, so every reported peak is exact.
        Returns:
          The Evaluation, with a leading axis of n (1 for a single x).
        """
        x = np.asarray(x, dtype=float)
        if x.ndim == 1:
            x = x[None, :]
        if x.ndim != 2 or x.shape[1] != 6:
            raise ValueError(f"x: expected shape (n, 6) or (6,), got {x.shape}")
        if not np.all(np.isfinite(x)):
            raise ValueError("x: values must be finite")
        n = x.shape[0]
        x = np.ascontiguousarray(x)
        lim = self.effective_torque_limit
        if refine == "near-limit":
            refine_from = (1.0 - REFINE_MARGIN) * lim
        elif refine == "all":
            refine_from = np.zeros(3)
        else:
            raise ValueError(f"refine: expected 'near-limit' or 'all', got {refine!r}")
        ta = np.broadcast_to(self.t_accel, (n, 3))
        tz = np.broadcast_to(self.t_const, (n, 3))
        p = np.empty((n, 3))
        peak = np.empty((n, 3))
        tpeak = np.empty((n, 3))
        speak = np.empty((n, 3))
        _kernel.evaluate_swarm(
            x, self.q_start, self.path, np.ascontiguousarray(ta), np.ascontiguousarray(tz),
            self._k, float(self.dt), float(self.horizon), refine_from, p, peak, tpeak, speak,
        )
        tm = timing(x, self.path, self.t_accel, self.t_const, self.cycle_cap)
        v, t0 = x[:, :3], x[:, 3:]
        sigma = np.concatenate(
            [-v, v - self.v_max, -t0, t0 - tm.t_max, peak - (lim - TORQUE_ROUNDOFF), -tm.cruise], axis=1
        )
        # A joint with no path to travel has no cruise to keep positive.
        sigma[:, 15:18] = np.where(self.path == 0.0, 0.0, sigma[:, 15:18])
        return Evaluation(
            x=x,
            # elementwise, so that a particle's f does not depend on the batch it is in
            f=p[:, 0] * self.weights[0] + p[:, 1] * self.weights[1] + p[:, 2] * self.weights[2],
            P=p,
            sigma=sigma,
            cycle_time=tm.cycle_time,
            peak_torque=peak,
            peak_time=tpeak,
            sampled_peak=speak,
        )

    def trajectory(self, x, t):
        """Planned joint trajectories of cycles at given times.

        Args:
          x: (6,) or (n, 6) decision vectors.  t: (n_times,) times [s].
        Returns:
          q, qd, qdd: (n_times, 3) or (n, n_times, 3) [rad, rad/s, rad/s²].
        """
        from .profile import scurve

        return scurve(t, x, self.q_start, self.path, self.t_accel, self.t_const)
