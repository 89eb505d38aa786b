"""Regression of the analytic model against MuJoCo: ``workcycle regress``.

On the planned trajectory of a decision vector x, sampled at the validation time step, and on N
random states (q, q̇, q̈) drawn with ``numpy.random.default_rng(seed)``, half on each elbow
branch, it compares:

* the analytic torque (:func:`workcycle.optimizer.arm.dynamics.inverse_dynamics`) with ``mj_inverse``'s
  ``qfrc_inverse``;
* the analytic bias c(q, q̇) + g(q) with ``qfrc_bias``;
* the analytic gravity g(q) with ``qfrc_bias`` at zero velocity;
* the analytic mass matrix with ``mj_fullM``.

Both sides use the same :class:`~workcycle.optimizer.arm.params.ArmParams`; the MuJoCo side is the
model :func:`workcycle.sim.plant.model.build_model` compiles from ``assets/arm.xml``, or from the
scenario's MJCF when it names one. Per joint it reports the largest absolute difference and
the relative difference, the largest absolute difference divided by the largest magnitude of the
MuJoCo value over the same samples (a normwise relative error, which stays meaningful where a
torque crosses zero). For the mass matrix, "joint i" is row i.

**What is compared, and what is left out** (:data:`LEFT_OUT`, also in the report):

* The random states lie inside the joint ranges of the model (a joint without a range: [−π, π)).
* Joint-limit and contact forces are left out of MuJoCo's side: its inverse runs with the limit
  and contact constraints disabled (``mjDSBL_LIMIT``, ``mjDSBL_CONTACT``). The analytic model has
  neither, and a random state on a limit or through the floor would otherwise add their forces.
* Dry friction (``frictionloss``) is compared on its own, in the form MuJoCo's inverse uses. There
  it is a soft constraint, f_j = clamp((q̈_j + B·q̇_j)/R_j, ±frictionloss_j) with B = 2/(d_max·τ)
  from the joint's solref (τ) and solimp (d_max), R_j = (1 − d_0)/d_0 · dof_invweight0_j (d_0 =
  solimp[0], the impedance at zero violation), which reaches the Coulomb bound ±frictionloss only
  where |q̈_j + B·q̇_j| ≥ frictionloss_j·R_j. The "friction" row is MuJoCo's force (qfrc_inverse
  with friction minus without) against that law applied to the analytic model's frictionloss; the
  "torque" row is the rest of the dynamics, friction off on both sides.
"""

from __future__ import annotations

import copy
import dataclasses

import mujoco
import numpy as np

from workcycle.optimizer.arm import backend as arms
from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.base.names import is_cycle, is_profile
from workcycle.optimizer.config.paper import PAPER_X
from workcycle.optimizer.scenario.loader import Scenario
from workcycle.optimizer.search.optimize import slack_map, synchronised_seeds
from workcycle.optimizer.search.spline_search import spline_seeds
from workcycle.sim.analysis.tolerances import MASS_TOLERANCE, RELATIVE_TOLERANCE, TORQUE_TOLERANCE
from workcycle.sim.plant.model import Plant
from workcycle.sim.validate.replay import plan_times

__all__ = ["LEFT_OUT", "MASS_TOLERANCE", "RELATIVE_TOLERANCE", "TORQUE_TOLERANCE", "Comparison", "RegressionReport",
           "compare_all", "default_x", "joint_ranges", "mujoco_friction_law", "mujoco_terms", "random_states",
           "regress"]

#: What the comparison leaves out of MuJoCo's side, and why (in every report).
LEFT_OUT = ("joint-limit and contact forces: disabled in MuJoCo's inverse (the analytic model has neither)",
            "dry friction: compared on its own (row friction) in the soft form of MuJoCo's inverse, "
            "clamp((q̈ + B·q̇)/R, ±frictionloss); the torque row has it off on both sides")

#: The constraints disabled for MuJoCo's side of the comparison (see the module docstring).
_DISABLED = (mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_LIMIT)


def default_x(scenario) -> np.ndarray:
    """The cycle regressed when none is named: the paper's x* where it fits the scenario (6
    numbers, a cycle that ends, settling included, within the replay's horizon), else the
    shortest synchronised motion of the problem (every joint starts at 0, all end together), of
    each move for a cycle; for a spline, a straight-line motion from A to B."""
    pr = scenario.problem
    if is_cycle(pr.x_names):  # each move's shortest synchronised motion
        return np.concatenate([slack_map(p)(synchronised_seeds(p, 3)[:1])[0] for p in pr.moves])
    if not is_profile(pr.x_names):  # a spline: its straight-line motion of the second duration seeded
        return spline_seeds(pr)[1]
    if pr.dim == PAPER_X.size:
        tk = pr.timing(PAPER_X[None]).cycle_time[0]
        if tk + scenario.validation.settle_time <= pr.horizon:
            return PAPER_X
    return slack_map(pr)(synchronised_seeds(pr, 3)[:1])[0]



#: Ranges of the random states: |q̇| <= this [rad/s] (beyond the 1.15 rad/s limit)...
_QD_RANGE = 3.0
#: ... and |q̈| <= this [rad/s²] (the paper's cycle peaks near 11 rad/s²).
_QDD_RANGE = 30.0
#: Elbow angles closer than this to 0 or ±π are not drawn, so each branch is unambiguous [rad].
_ELBOW_MARGIN = 1e-3


@dataclasses.dataclass(frozen=True)
class Comparison:
    """One analytic quantity against MuJoCo's.

    Attributes:
      name: what was compared.  unit: its unit.
      max_abs: (n,) largest |analytic − MuJoCo| per joint (mass matrix: per row).
      max_rel: (n,) max_abs divided by the largest |MuJoCo| per joint; NaN where that largest
        |MuJoCo| is itself within the absolute tolerance of 0 (e.g. the gravity torque of a joint
        whose axis is vertical), where a relative difference means nothing.
      tolerance: the largest max_abs accepted.
      relative_tolerance: where max_abs exceeds tolerance, the largest max_rel accepted.
      samples: how many states were compared.
    """

    name: str
    unit: str
    max_abs: np.ndarray
    max_rel: np.ndarray
    tolerance: float
    samples: int
    relative_tolerance: float = RELATIVE_TOLERANCE

    @property
    def passed(self) -> bool:
        return bool(np.all((self.max_abs <= self.tolerance) | (self.max_rel <= self.relative_tolerance)))

    def to_dict(self) -> dict:
        return {"unit": self.unit, "max_abs": self.max_abs, "max_rel": self.max_rel,
                "tolerance": self.tolerance, "relative_tolerance": self.relative_tolerance,
                "samples": self.samples, "passed": self.passed}


def _compare(name: str, unit: str, analytic: np.ndarray, reference: np.ndarray, tol: float,
             rel: float) -> Comparison:
    diff = np.abs(analytic - reference)
    if analytic.ndim == 3:  # (k, n, n) -> per row
        diff = diff.max(axis=2)
        reference = np.abs(reference).max(axis=2)
    k, n = analytic.shape[:2]
    if k == 0:
        z = np.zeros(n)
        return Comparison(name, unit, z, z.copy(), tol, 0, rel)
    max_abs = diff.max(axis=0)
    scale = np.abs(reference).max(axis=0)
    # a reference within the absolute tolerance of 0 is round-off: no relative difference there
    max_rel = np.divide(max_abs, scale, out=np.full(n, np.nan), where=scale > tol)
    return Comparison(name, unit, max_abs, max_rel, tol, k, rel)


@dataclasses.dataclass(frozen=True)
class RegressionReport:
    """Analytic model against MuJoCo.

    Attributes:
      x: (d,) the decision vector (d = 2n, or 4n with a free shape) whose trajectory was compared.
      seed, samples: the random states' seed and count.
      trajectory, random: name -> Comparison ("torque", "bias", "gravity", "mass_matrix",
        "friction").
      tolerance: torque tolerance [N·m].  mass_tolerance: mass-matrix tolerance [kg·m²].
      left_out: what MuJoCo's side leaves out, and why (LEFT_OUT).
    """

    x: np.ndarray
    seed: int
    samples: int
    tolerance: float
    mass_tolerance: float
    trajectory: dict[str, Comparison]
    random: dict[str, Comparison]
    left_out: tuple[str, ...] = LEFT_OUT

    def _all(self):
        return list(self.trajectory.values()) + list(self.random.values())

    @property
    def max_abs_error(self) -> float:
        """Largest torque difference of any comparison in N·m (torque, bias, gravity)."""
        return float(max(c.max_abs.max() for c in self._all() if c.unit == "N·m"))

    @property
    def max_mass_matrix_error(self) -> float:
        """Largest mass-matrix difference [kg·m²]."""
        return float(max(c.max_abs.max() for c in self._all() if c.unit == "kg·m²"))

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self._all())

    def to_dict(self) -> dict:
        return {
            "passed": self.passed,
            "max_abs_error": self.max_abs_error,
            "max_mass_matrix_error": self.max_mass_matrix_error,
            "tolerance": self.tolerance,
            "mass_tolerance": self.mass_tolerance,
            "x": self.x,
            "seed": self.seed,
            "samples": self.samples,
            "trajectory": {k: c.to_dict() for k, c in self.trajectory.items()},
            "random": {k: c.to_dict() for k, c in self.random.items()},
            "left_out": list(self.left_out),
        }


def joint_ranges(model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
    """(nv,) lower and (nv,) upper bounds [rad] of each joint's range, [−π, π) for a joint
    without one (the model's joints are the arm's hinges, one dof each)."""
    limited = model.jnt_limited.astype(bool)
    lo = np.where(limited, model.jnt_range[:, 0], -np.pi)
    hi = np.where(limited, model.jnt_range[:, 1], np.pi)
    return lo, hi


def random_states(n: int, seed: int, joints: int = 3, lo=None, hi=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Random joint states of an arm of ``joints`` joints; for the 3R arm without ranges, the
    first half with φ3 > 0 and the rest with φ3 < 0.

    Args:
      lo, hi: (joints,) each joint's range [rad] (None: [−π, π) for every joint).
    Returns:
      q (n, joints) [rad] uniform in [lo, hi) (a 3R arm's φ3 of either sign, away from 0 and ±π,
      when its range is [−π, π)), qd (n, joints) [rad/s] uniform in ±_QD_RANGE, qdd (n, joints)
      [rad/s²] uniform in ±_QDD_RANGE.
    """
    rng = np.random.default_rng(seed)
    lo = np.full(joints, -np.pi) if lo is None else np.asarray(lo, dtype=float)
    hi = np.full(joints, np.pi) if hi is None else np.asarray(hi, dtype=float)
    q = lo + (hi - lo) * rng.uniform(0.0, 1.0, size=(n, joints))
    if joints == 3 and lo[2] == -np.pi and hi[2] == np.pi:
        elbow = np.where(np.arange(n) < (n + 1) // 2, 1.0, -1.0)
        q[:, 2] = elbow * rng.uniform(_ELBOW_MARGIN, np.pi - _ELBOW_MARGIN, size=n)
    qd = rng.uniform(-_QD_RANGE, _QD_RANGE, size=(n, joints))
    qdd = rng.uniform(-_QDD_RANGE, _QDD_RANGE, size=(n, joints))
    return q, qd, qdd


def mujoco_friction_law(model: mujoco.MjModel, frictionloss, qd, qdd) -> np.ndarray:
    """Dry friction in the form MuJoCo's inverse gives it (see the module docstring): a soft
    constraint per joint, clamp((q̈ + B·q̇)/R, ±frictionloss).

    Args:
      model: the MuJoCo model (its solref, solimp and dof_invweight0 give B and R).
      frictionloss: (n,) dry friction of each joint [N·m].
      qd, qdd: (k, n) joint velocities [rad/s] and accelerations [rad/s²].
    Returns:
      (k, n) the friction torque in qfrc_inverse [N·m].
    """
    fl = np.asarray(frictionloss, dtype=float)
    timeconst = np.maximum(model.dof_solref[:, 0], 2.0 * model.opt.timestep)  # MuJoCo's floor on τ
    d0 = np.clip(model.dof_solimp[:, 0], mujoco.mjMINIMP, mujoco.mjMAXIMP)
    dmax = np.clip(model.dof_solimp[:, 1], mujoco.mjMINIMP, mujoco.mjMAXIMP)
    b = 2.0 / (dmax * timeconst)
    r = np.maximum((1.0 - d0) / d0 * model.dof_invweight0, mujoco.mjMINVAL)
    return np.clip((np.asarray(qdd) + b * np.asarray(qd)) / r, -fl, fl)


def mujoco_terms(model: mujoco.MjModel, q, qd, qdd) -> dict[str, np.ndarray]:
    """MuJoCo's dynamics at a batch of states, joint-limit and contact constraints disabled.

    Args:
      q, qd, qdd: (k, n) joint angles [rad], velocities [rad/s], accelerations [rad/s²].
    Returns:
      "torque" (k, n) qfrc_inverse without dry friction [N·m], "friction" (k, n) the dry
      friction's part of qfrc_inverse [N·m], "bias" (k, n) qfrc_bias [N·m], "gravity" (k, n)
      qfrc_bias at zero velocity [N·m], "mass_matrix" (k, n, n) from mj_fullM [kg·m²].
    """
    m = copy.copy(model)
    m.opt.disableflags |= _DISABLED
    frictionless = copy.copy(m)
    frictionless.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_FRICTIONLOSS
    d = mujoco.MjData(m)
    k, nv = len(q), m.nv
    out = {"torque": np.empty((k, nv)), "friction": np.empty((k, nv)), "bias": np.empty((k, nv)),
           "gravity": np.empty((k, nv)), "mass_matrix": np.empty((k, nv, nv))}
    dense = np.empty((m.nv, m.nv))
    for i in range(k):
        d.qpos[:] = q[i]
        d.qvel[:] = qd[i]
        d.qacc[:] = qdd[i]
        mujoco.mj_inverse(m, d)
        with_friction = d.qfrc_inverse.copy()
        mujoco.mj_inverse(frictionless, d)
        out["torque"][i] = d.qfrc_inverse
        out["friction"][i] = with_friction - d.qfrc_inverse
        out["bias"][i] = d.qfrc_bias
        mujoco.mj_fullM(m, d, dense)
        out["mass_matrix"][i] = dense
        d.qvel[:] = 0.0
        d.qacc[:] = 0.0
        mujoco.mj_inverse(frictionless, d)
        out["gravity"][i] = d.qfrc_bias
    return out


def compare_all(arm, model, q, qd, qdd, tol, mass_tol, rel_tol=RELATIVE_TOLERANCE,
                frictionloss=0.0) -> dict[str, Comparison]:
    """Every analytic quantity against MuJoCo's at a batch of states (see :func:`mujoco_terms`).

    Args:
      arm: the analytic side (a 3R arm or a chain).  model: the MuJoCo side, a model of the arm.
      q, qd, qdd: (k, n) joint angles [rad], velocities [rad/s], accelerations [rad/s²].
      tol: torque tolerance [N·m].  mass_tol: mass-matrix tolerance [kg·m²].
      rel_tol: the relative tolerance where an absolute one is exceeded.
      frictionloss: scalar or (n,) dry friction of each joint [N·m] the plant adds to the arm's own.
    Returns:
      "torque", "bias", "gravity", "mass_matrix" and "friction" -> Comparison.
    """
    mj = mujoco_terms(model, q, qd, qdd)
    fl = arms.joint_effects(arm)["frictionloss"] + np.broadcast_to(np.asarray(frictionloss, dtype=float), (model.nv,))
    frictionless = arms.without(arm, "frictionloss")  # friction is compared on its own
    rigid = arms.without(arm, "frictionloss", "damping")  # qfrc_bias has no passive forces
    return {
        "torque": _compare("torque", "N·m", arms.inverse_dynamics(q, qd, qdd, frictionless), mj["torque"], tol,
                           rel_tol),
        "bias": _compare("bias", "N·m", arms.inverse_dynamics(q, qd, np.zeros_like(qd), rigid), mj["bias"], tol,
                         rel_tol),
        "gravity": _compare("gravity", "N·m", arms.gravity_torque(q, arm), mj["gravity"], tol, rel_tol),
        "mass_matrix": _compare("mass_matrix", "kg·m²", arms.mass_matrix(q, arm), mj["mass_matrix"], mass_tol, rel_tol),
        "friction": _compare("friction", "N·m", mujoco_friction_law(model, fl, qd, qdd), mj["friction"], tol,
                             rel_tol),
    }


def regress(scenario: Scenario, x=PAPER_X, samples: int = 1000, seed: int = 0,
            tolerance: float = TORQUE_TOLERANCE, mass_tolerance: float = MASS_TOLERANCE,
            relative_tolerance: float = RELATIVE_TOLERANCE) -> RegressionReport:
    """Compare the analytic model with MuJoCo on x's planned trajectory and on random states.

    Args:
      scenario: gives the arm, the task and the validation time step.
      x: (d,) decision vector (v [rad/s], t [s], and t_a, t_z [s] with a free shape) sampled every
        ``scenario.validation.timestep`` from 0 to t_k.
      samples: number of random states (>= 0).  seed: their seed.
      tolerance: largest torque difference accepted [N·m].
      mass_tolerance: largest mass-matrix difference accepted [kg·m²].
      relative_tolerance: where a joint's difference exceeds its absolute tolerance, the largest
        relative difference accepted (0: the absolute tolerances alone).
    Raises:
      InputError: samples is not a whole number >= 0 (field "samples"), or x cannot be
        replayed (field "x", see :func:`workcycle.sim.validate.replay.plan_times`).
    """
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 0:
        raise InputError("samples", f"expected a whole number >= 0, got {samples!r}")
    pr = scenario.problem
    x = np.asarray(x, dtype=float)
    plant = Plant.of(scenario)
    model = plant.build(pr.torque_limit, scenario.validation.timestep)
    t, _ = plan_times(scenario, x)
    q, qd, qdd = pr.trajectory(x, t)
    trajectory = compare_all(pr.arm, model, q, qd, qdd, tolerance, mass_tolerance, relative_tolerance,
                             plant.frictionloss)
    lo, hi = joint_ranges(model)
    rq, rqd, rqdd = random_states(samples, seed, pr.n, lo, hi)
    random = compare_all(pr.arm, model, rq, rqd, rqdd, tolerance, mass_tolerance, relative_tolerance,
                         plant.frictionloss)
    return RegressionReport(x=x, seed=seed, samples=samples, tolerance=tolerance,
                            mass_tolerance=mass_tolerance, trajectory=trajectory, random=random)
