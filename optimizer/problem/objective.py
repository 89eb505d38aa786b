"""The work-cycle objective (eqs. (3), (15), (16)) and its constraints σ(x) <= 0 (eqs. (10),
(11): the paper's 18, and 15 more when the profile's shape is free), evaluated for a whole
swarm in one call. The paper's penalty (12)-(14) that turns σ into a cost is in
:mod:`workcycle.optimizer.search.paper_swarm`.

Integration rule: each particle's cycle [0, t_k] is split into N = 2·⌈t_k / (2·dt)⌉ equal
intervals (h = t_k / N <= dt) and ∫ M_i² dt is taken with composite Simpson's rule, so the
integral ends exactly at t_k. At the paper's x* this gives 4767.12, the exact integral (the
paper's fixed-step value is 4765.15). A cycle longer than ``horizon`` (twice the cycle-time cap;
it is infeasible by eq. 11 anyway) is integrated up to the horizon only.

Torque peaks are continuous-time: see :mod:`workcycle.optimizer.kernels.skeleton`. A result called feasible here
keeps |M_i| <= M_max,i at every instant of the planned motion, not only at the samples.
"""

from __future__ import annotations

import dataclasses
import importlib

import numpy as np

from workcycle.optimizer.arm import backend
from workcycle.optimizer.arm.backend import Arm
from workcycle.optimizer.arm.uncertainty import Uncertainty
from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.base.names import constraint_names, x_names
from workcycle.optimizer.base.values import per_joint
from workcycle.optimizer.motion.profile import (
    MODELS,
    SCURVE,
    TRAPEZOID,
    Timing,
    duration,
    has_cruise,
    model_ids,
    peak_jerk,
    timing,
    trajectory,
    velocity_for_duration,
)
from workcycle.optimizer.problem.limits import CycleLimits

__all__ = ["REFINE_MARGIN", "Evaluation", "Problem", "constraint_names"]

#: In the swarm evaluation, peaks of joints whose sampled peak is below (1 − REFINE_MARGIN)·M_max
#: are left at their sampled value: the continuous peak exceeds the sampled one by far less
#: (about 0.2 % at dt = 5 ms, tested), so such a joint is feasible either way.
REFINE_MARGIN = 0.02

#: A peak torque counts as within its limit only this far below it [N·m]. The continuous peak
#: is exact to about 1e-12 N·m, and MuJoCo's inverse dynamics agrees with this model to about
#: 1e-12 N·m, so an optimum on its limit could otherwise fail the replay's no-tolerance check by
#: round-off alone.
TORQUE_ROUNDOFF = 1e-9

#: The kernel of each torque back end (workcycle.optimizer.arm.backend.BACKENDS), imported at the
#: first evaluation: numba loads only where a kernel runs (a replay of the 3R arm needs none).
_KERNELS = {"closed_form": "workcycle.optimizer.kernels.closed_form", "chain": "workcycle.optimizer.kernels.chain"}

#: Swarms smaller than this are evaluated on one thread. A particle costs about 0.1 ms; below
#: about 64 per thread the fork and join cost more than the second thread gives, and on a shared
#: machine a worker that the OS has descheduled holds up every call at the join (9 particles:
#: 1.4 ms on one thread, 5.7 ms on two, load average 2.6 on 2 cores). The default search's
#: swarms (20, 30) and polishes (9, 13) all run single-threaded; each particle's bits are the
#: same on any number of threads (tests/test_objective.py).
THREADED_FROM = 128

# Smallest t_a (and trapezoid t_z) a free shape is evaluated with [s]; below its bound the
# shape is penalised anyway, this only keeps the motion defined.
_SHAPE_FLOOR = 1e-6


#: The constraints of the paper's 3-joint problem.
CONSTRAINTS = constraint_names()
#: The constraints of a 3-joint problem whose profile shape is free (x of 12 dimensions).
CONSTRAINTS_FREE = constraint_names(shape_free=True)


@dataclasses.dataclass(frozen=True)
class Evaluation:
    """The objective of a swarm of p cycles of an arm of n joints.

    Attributes:
      x: (p, d) the decision vectors evaluated (d = 2n, or 4n with a free shape) [rad/s, s].
      f: (p,) Σ w_i·P_i [N²·m²·s].
      P: (p, n) P_i = ∫_0^{t_k} M_i² dt [N²·m²·s].
      sigma: (p, m) constraint values σ_k(x), feasible where <= 0, named by ``names``.
      cycle_time: (p,) t_k(x) [s].
      peak_torque: (p, n) max |M_i| over the cycle [N·m].
      peak_time: (p, n) when that maximum occurs [s].
      sampled_peak: (p, n) max |M_i| over the integration samples only [N·m].
    """

    x: np.ndarray
    f: np.ndarray
    P: np.ndarray
    sigma: np.ndarray
    cycle_time: np.ndarray
    peak_torque: np.ndarray
    peak_time: np.ndarray
    sampled_peak: np.ndarray
    names: tuple[str, ...] = CONSTRAINTS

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
        return {name: float(v) for name, v in zip(self.names, self.sigma[i], strict=True) if v > 0.0}


def _weighted_sum(p: np.ndarray, w: np.ndarray) -> np.ndarray:
    """(p,) Σ_j w_j·P[:, j], summed joint by joint in order (so that a particle's f does not
    depend on the batch it is in, as a vectorised reduction might)."""
    f = p[:, 0] * w[0]
    for j in range(1, p.shape[1]):
        f = f + p[:, j] * w[j]
    return f


@dataclasses.dataclass(frozen=True, eq=False)
class Problem(CycleLimits):
    """One work-cycle optimisation problem (spec §3-5) in SI units; every field is required
    (a scenario file's defaults are those of :data:`workcycle.optimizer.config.schema.FIELDS`).

    Attributes:
      arm: the manipulator, of n joints: the paper's 3R arm in closed form (ArmParams) or a
        general serial chain (Chain).
      q_start, q_end: (n,) joint angles at A and B [rad].
      t_accel: (n,) t_a per joint [s] (> 0 for an S-curve joint; unused by other models).
      t_const: (n,) t_z per joint [s] (>= 0; the acceleration time, > 0, of a trapezoid joint).
      v_max: (n,) velocity limits [rad/s].
      torque_limit: (n,) M_max per joint [N·m].
      cycle_cap: t^(k), the cycle-time cap [s].
      weights: (n,) w_i of eq. (15).
      dt: largest integration step [s].
      torque_reserve: fraction of each torque limit held back from the search, in [0, 1).
      motion: the motion model of each joint (workcycle.optimizer.motion.profile.MODELS), or one for all.
      shape_free: when True, each joint's t_a and t_z are decision variables too, and x is
        (v1..n, t1..n, t_a1..n, t_z1..n); t_accel and t_const are then only a starting shape.
      t_accel_min, t_accel_max: (n,) bounds of a free t_a [s] (the minimum is a jerk bound).
      t_const_max: (n,) upper bound of a free t_z [s].
      max_jerk: (n,) jerk limit of a free shape [rad/s³] (inf: none).
      uncertainty: a box of plants whose every member must keep the torque limits
        (workcycle.optimizer.arm.uncertainty); None or an empty box is the nominal plant alone.
        The cost is always the nominal plant's.
    """

    arm: Arm
    q_start: np.ndarray
    q_end: np.ndarray
    t_accel: np.ndarray
    t_const: np.ndarray
    v_max: np.ndarray
    torque_limit: np.ndarray
    cycle_cap: float
    weights: np.ndarray
    dt: float
    torque_reserve: float
    motion: tuple[str, ...] | str
    shape_free: bool
    t_accel_min: np.ndarray
    t_accel_max: np.ndarray
    t_const_max: np.ndarray
    max_jerk: np.ndarray
    uncertainty: Uncertainty | None = None

    def __post_init__(self) -> None:
        backend.check_arm(self.arm)
        n = self.arm.n
        fields = {
            "q_start": per_joint("q_start", self.q_start, n),
            "q_end": per_joint("q_end", self.q_end, n),
            "t_accel": per_joint("t_accel", self.t_accel, n, lo=0.0),
            "t_const": per_joint("t_const", self.t_const, n, lo=0.0),
            "v_max": per_joint("v_max", self.v_max, n, lo=0.0, lo_open=True),
            "torque_limit": per_joint("torque_limit", self.torque_limit, n, lo=0.0, lo_open=True),
            "weights": per_joint("weights", self.weights, n, lo=0.0),
            "t_accel_min": per_joint("t_accel_min", self.t_accel_min, n, lo=0.0, lo_open=True),
            "t_accel_max": per_joint("t_accel_max", self.t_accel_max, n, lo=0.0, lo_open=True),
            "t_const_max": per_joint("t_const_max", self.t_const_max, n, lo=0.0, lo_open=True),
            "max_jerk": per_joint("max_jerk", self.max_jerk, n, lo=0.0, lo_open=True, allow_inf=True),
        }
        for name, arr in fields.items():
            object.__setattr__(self, name, arr)
        models = model_ids(self.motion, n)
        models.setflags(write=False)
        object.__setattr__(self, "motion", tuple(MODELS[m] for m in models))
        object.__setattr__(self, "_models", models)
        object.__setattr__(self, "shape_free", bool(self.shape_free))
        for j, m in enumerate(models):
            if self.shape_free:  # t_accel and t_const are then only a starting shape
                break
            if m == SCURVE and self.t_accel[j] <= 0:
                raise InputError("t_accel", f"joint {j + 1} is an S-curve, whose t_a must be > 0")
            if m == TRAPEZOID and self.t_const[j] <= 0:
                raise InputError("t_const", f"joint {j + 1} is a trapezoid, whose acceleration "
                                 "time t_z must be > 0")
        if np.any(self.t_accel_min > self.t_accel_max):
            raise InputError("t_accel_min", "must not exceed t_accel_max")
        box = self.checked_box(n)
        object.__setattr__(self, "uncertainty", box)
        # the box's rows, computed once per problem: the kernel, the checks and the recordings use them
        rows = backend.box_rows(box, self.arm)
        object.__setattr__(self, "_box_rows", rows)
        object.__setattr__(self, "_kernel_module", _KERNELS[backend.torque_backend(self.arm)])
        object.__setattr__(self, "_plant", backend.kernel_plant(self.arm, box, rows))
        # fixed per problem, so computed once: the names, and the joints with no cruise to keep
        # positive (no path, or a model without one)
        object.__setattr__(self, "_names", constraint_names(self.shape_free, n))
        object.__setattr__(self, "_no_cruise", (self.path == 0.0) | ~np.array([has_cruise(int(m)) for m in models]))

    # -- derived quantities -------------------------------------------------------------------
    @property
    def dim(self) -> int:
        """Length of a decision vector: 2n, or 4n when the shape is free."""
        return (4 if self.shape_free else 2) * self.n

    @property
    def x_names(self) -> tuple[str, ...]:
        """The names of x's entries (:func:`workcycle.optimizer.base.names.x_names`)."""
        return x_names(self.n, self.shape_free)

    @property
    def models(self) -> np.ndarray:
        """(n,) motion model ids (workcycle.optimizer.motion.profile)."""
        return self._models

    @property
    def constraint_names(self) -> tuple[str, ...]:
        """Names of the constraints, in the order of Evaluation.sigma."""
        return self._names

    def shape_of(self, x) -> tuple[np.ndarray, np.ndarray]:
        """t_a and t_z of decision vectors: (p, n) each [s]."""
        x = np.atleast_2d(np.asarray(x, dtype=float))
        n = self.n
        if self.shape_free:
            return x[:, 2 * n:3 * n], x[:, 3 * n:4 * n]
        p = x.shape[0]
        return np.broadcast_to(self.t_accel, (p, n)), np.broadcast_to(self.t_const, (p, n))

    def _shortest_shape(self):
        if self.shape_free:
            return self.t_accel_min, np.zeros(self.n)
        return self.t_accel, self.t_const

    def fastest_motion(self) -> np.ndarray:
        """(n,) each joint's shortest motion: at its velocity limit, with the shortest shape
        allowed [s] (0 for a joint that does not move)."""
        ta, tz = self._shortest_shape()
        return np.array([duration(int(m), abs(s), v, a, z) if s != 0 else 0.0
                         for m, s, v, a, z in zip(self._models, self.path, self.v_max, ta, tz, strict=True)])

    def v_min(self) -> np.ndarray:
        """(n,) slowest peak velocities that still let each joint finish within the cap when it
        starts at 0, with the shortest shape allowed [rad/s]."""
        ta, tz = self._shortest_shape()
        return np.array([velocity_for_duration(int(m), abs(s), self.cycle_cap, a, z)
                         for m, s, a, z in zip(self._models, self.path, ta, tz, strict=True)])

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(d,) lower and upper bounds of a search box that contains every feasible x."""
        n = self.n
        lo = np.concatenate([np.minimum(self.v_min(), self.v_max), np.zeros(n)])
        hi = np.concatenate([self.v_max, np.full(n, self.cycle_cap)])
        if self.shape_free:
            lo = np.concatenate([lo, self.t_accel_min, np.zeros(n)])
            hi = np.concatenate([hi, self.t_accel_max, self.t_const_max])
        return lo, hi

    def timing(self, x) -> Timing:
        """Timing (eqs. (5), (11)) of decision vectors x of shape (..., d)."""
        return timing(x, self.path, self.t_accel, self.t_const, self.cycle_cap, self._models)

    # -- evaluation ---------------------------------------------------------------------------
    def evaluate(self, x, refine: str = "near-limit") -> Evaluation:
        """Evaluate a swarm.

        Args:
          x: (p, d) or (d,) decision vectors (v1..vn [rad/s], t1..tn [s], and with a free
            shape t_a1..n, t_z1..n [s]); d = 2n or 4n.
          refine: "near-limit" refines the torque peaks of joints whose sampled peak comes
            within REFINE_MARGIN of the limit (enough for exact feasibility, and fast);
            "all" refines every sampled local maximum, so every reported peak is exact.
        Returns:
          The Evaluation, with a leading axis of p (1 for a single x).
        """
        x = self.checked_swarm(x)
        p_count, nj = x.shape[0], self.n
        x = np.ascontiguousarray(x)
        lim = self.effective_torque_limit
        if refine == "near-limit":
            refine_from = (1.0 - REFINE_MARGIN) * lim
        elif refine == "all":
            refine_from = np.zeros(nj)
        else:
            raise InputError("refine", f"expected 'near-limit' or 'all', got {refine!r}")
        ta, tz = self.shape_of(x)
        if self.shape_free:
            # a free shape outside its bounds is penalised below; the motion itself needs
            # t_a > 0 and t_z >= 0 (> 0 for a trapezoid) to be defined
            ta = np.maximum(ta, _SHAPE_FLOOR)
            tz = np.maximum(tz, np.where(self._models == TRAPEZOID, _SHAPE_FLOOR, 0.0))
            x_eval = np.concatenate([x[:, :2 * nj], ta, tz], axis=1)
        else:
            x_eval = x
        p = np.empty((p_count, nj))
        peak = np.empty((p_count, nj))
        tpeak = np.empty((p_count, nj))
        speak = np.empty((p_count, nj))
        # fresh writable copies: a read-only view (a single x, whose broadcast t_a is already
        # contiguous, or a read-only x) would be a second signature, compiled again (~25 s)
        args = (np.array(x_eval[:, :2 * nj], order="C"), self.q_start, self.path, np.array(ta, order="C"),
                np.array(tz, order="C"), self._models)
        outs = (float(self.dt), float(self.horizon), refine_from, p, peak, tpeak, speak)
        kernel = importlib.import_module(self._kernel_module)
        import numba  # loaded with the kernel

        threads = numba.get_num_threads()
        if p_count < THREADED_FROM and threads > 1:
            numba.set_num_threads(1)
            try:
                kernel.evaluate_swarm(*args, self._plant, *outs)
            finally:
                numba.set_num_threads(threads)
        else:
            kernel.evaluate_swarm(*args, self._plant, *outs)
        tm = self.timing(x_eval)
        v, t0 = x[:, :nj], x[:, nj:2 * nj]
        sigma = [-v, v - self.v_max, -t0, t0 - tm.t_max, peak - (lim - TORQUE_ROUNDOFF), -tm.cruise]
        sigma[5] = np.where(self._no_cruise, 0.0, sigma[5])
        if self.shape_free:
            ta_x, tz_x = x[:, 2 * nj:3 * nj], x[:, 3 * nj:4 * nj]
            jerk = np.empty((p_count, nj))
            with np.errstate(divide="ignore", invalid="ignore"):
                for j in range(nj):
                    jerk[:, j] = peak_jerk(int(self._models[j]), abs(self.path[j]), tm.v[:, j],
                                           ta[:, j], tz[:, j])
                over = np.where(np.isinf(self.max_jerk), 0.0, jerk - self.max_jerk)
            over = np.where(self.path == 0.0, 0.0, np.nan_to_num(over, nan=0.0, posinf=np.inf))
            sigma += [self.t_accel_min - ta_x, ta_x - self.t_accel_max, -tz_x,
                      tz_x - self.t_const_max, over]
        return Evaluation(
            x=x,
            # elementwise, so that a particle's f does not depend on the batch it is in
            f=_weighted_sum(p, self.weights),
            P=p,
            sigma=np.concatenate(sigma, axis=1),
            cycle_time=tm.cycle_time,
            peak_torque=peak,
            peak_time=tpeak,
            sampled_peak=speak,
            names=self.constraint_names,
        )

    def trajectory(self, x, t):
        """Planned joint trajectories of cycles at given times.

        Args:
          x: (d,) or (p, d) decision vectors.  t: (n_times,) times [s].
        Returns:
          q, qd, qdd: (n_times, n) or (p, n_times, n) [rad, rad/s, rad/s²].
        """
        return trajectory(t, x, self.q_start, self.path, self.t_accel, self.t_const, self._models)
