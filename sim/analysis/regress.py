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
scenario's MJCF when it names one (contacts off: random states may go through the floor). Per
joint it reports the largest absolute difference and the relative difference, the largest
absolute difference divided by the largest magnitude of the MuJoCo value over the same samples
(a normwise relative error, which stays meaningful where a torque crosses zero). For the mass
matrix, "joint i" is row i.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from workcycle.optimizer.arm import backend as arms
from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.config.paper import PAPER_X
from workcycle.optimizer.scenario.loader import Scenario
from workcycle.optimizer.search.optimize import slack_map, synchronised_seeds
from workcycle.sim.plant.model import Plant, without_contacts
from workcycle.sim.validate.replay import plan_times

__all__ = ["MASS_TOLERANCE", "RELATIVE_TOLERANCE", "TORQUE_TOLERANCE", "Comparison", "RegressionReport",
           "compare_all", "default_x", "mujoco_terms", "random_states", "regress"]


def default_x(scenario) -> np.ndarray:
    """The cycle regressed when none is named: the paper's x* where it fits the scenario (6
    numbers, a cycle that ends, settling included, within the replay's horizon), else the
    shortest synchronised motion of the problem (every joint starts at 0, all end together)."""
    pr = scenario.problem
    if pr.dim == PAPER_X.size:
        tk = pr.timing(PAPER_X[None]).cycle_time[0]
        if tk + scenario.validation.settle_time <= pr.horizon:
            return PAPER_X
    return slack_map(pr)(synchronised_seeds(pr, 3)[:1])[0]


#: Default tolerance on torques [N·m]: both sides are exact, so only round-off separates them.
TORQUE_TOLERANCE = 1e-9
#: Default tolerance on mass-matrix entries [kg·m²], round-off as well.
MASS_TOLERANCE = 1e-12
#: A joint whose largest difference exceeds the absolute tolerance still agrees when that is
#: within this fraction of its largest magnitude: round-off of torques of 100 N·m and more,
#: summed over a chain of many bodies, reaches 1e-9 N·m; 1e-12 is a few thousand ulps.
RELATIVE_TOLERANCE = 1e-12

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
      trajectory, random: name -> Comparison ("torque", "bias", "gravity", "mass_matrix").
      tolerance: torque tolerance [N·m].  mass_tolerance: mass-matrix tolerance [kg·m²].
    """

    x: np.ndarray
    seed: int
    samples: int
    tolerance: float
    mass_tolerance: float
    trajectory: dict[str, Comparison]
    random: dict[str, Comparison]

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
        }


def random_states(n: int, seed: int, joints: int = 3) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Random joint states of an arm of ``joints`` joints; for the 3R arm, the first half with
    φ3 > 0 and the rest with φ3 < 0.

    Returns:
      q (n, joints) [rad] uniform in [−π, π) (a 3R arm's φ3 of either sign, away from 0 and ±π),
      qd (n, joints) [rad/s] uniform in ±_QD_RANGE, qdd (n, joints) [rad/s²] uniform in ±_QDD_RANGE.
    """
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi, np.pi, size=(n, joints))
    if joints == 3:
        elbow = np.where(np.arange(n) < (n + 1) // 2, 1.0, -1.0)
        q[:, 2] = elbow * rng.uniform(_ELBOW_MARGIN, np.pi - _ELBOW_MARGIN, size=n)
    qd = rng.uniform(-_QD_RANGE, _QD_RANGE, size=(n, joints))
    qdd = rng.uniform(-_QDD_RANGE, _QDD_RANGE, size=(n, joints))
    return q, qd, qdd


def mujoco_terms(model: mujoco.MjModel, q, qd, qdd) -> dict[str, np.ndarray]:
    """MuJoCo's dynamics at a batch of states (contacts off).

    Args:
      q, qd, qdd: (k, n) joint angles [rad], velocities [rad/s], accelerations [rad/s²].
    Returns:
      "torque" (k, n) qfrc_inverse [N·m], "bias" (k, n) qfrc_bias [N·m], "gravity" (k, n)
      qfrc_bias at zero velocity [N·m], "mass_matrix" (k, n, n) from mj_fullM [kg·m²].
    """
    m = without_contacts(model)
    d = mujoco.MjData(m)
    k, nv = len(q), m.nv
    out = {"torque": np.empty((k, nv)), "bias": np.empty((k, nv)), "gravity": np.empty((k, nv)),
           "mass_matrix": np.empty((k, nv, nv))}
    dense = np.empty((m.nv, m.nv))
    for i in range(k):
        d.qpos[:] = q[i]
        d.qvel[:] = qd[i]
        d.qacc[:] = qdd[i]
        mujoco.mj_inverse(m, d)
        out["torque"][i] = d.qfrc_inverse
        out["bias"][i] = d.qfrc_bias
        mujoco.mj_fullM(m, d, dense)
        out["mass_matrix"][i] = dense
        d.qvel[:] = 0.0
        d.qacc[:] = 0.0
        mujoco.mj_inverse(m, d)
        out["gravity"][i] = d.qfrc_bias
    return out


def compare_all(arm, model, q, qd, qdd, tol, mass_tol, rel_tol=RELATIVE_TOLERANCE) -> dict[str, Comparison]:
    """Every analytic quantity against MuJoCo's at a batch of states (see :func:`mujoco_terms`).

    Args:
      arm: the analytic side (a 3R arm or a chain).  model: the MuJoCo side, a model of the arm.
      q, qd, qdd: (k, n) joint angles [rad], velocities [rad/s], accelerations [rad/s²].
      tol: torque tolerance [N·m].  mass_tol: mass-matrix tolerance [kg·m²].
      rel_tol: the relative tolerance where an absolute one is exceeded.
    Returns:
      "torque", "bias", "gravity" and "mass_matrix" -> Comparison.
    """
    mj = mujoco_terms(model, q, qd, qdd)
    return {
        "torque": _compare("torque", "N·m", arms.inverse_dynamics(q, qd, qdd, arm), mj["torque"], tol, rel_tol),
        "bias": _compare("bias", "N·m", arms.inverse_dynamics(q, qd, np.zeros_like(qd), arm), mj["bias"], tol, rel_tol),
        "gravity": _compare("gravity", "N·m", arms.gravity_torque(q, arm), mj["gravity"], tol, rel_tol),
        "mass_matrix": _compare("mass_matrix", "kg·m²", arms.mass_matrix(q, arm), mj["mass_matrix"], mass_tol, rel_tol),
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
    model = Plant(pr.arm, mjcf=scenario.mjcf, site=scenario.site).build(pr.torque_limit, scenario.validation.timestep)
    t, _ = plan_times(scenario, x)
    q, qd, qdd = pr.trajectory(x, t)
    trajectory = compare_all(pr.arm, model, q, qd, qdd, tolerance, mass_tolerance, relative_tolerance)
    rq, rqd, rqdd = random_states(samples, seed, pr.n)
    random = compare_all(pr.arm, model, rq, rqd, rqdd, tolerance, mass_tolerance, relative_tolerance)
    return RegressionReport(x=x, seed=seed, samples=samples, tolerance=tolerance,
                            mass_tolerance=mass_tolerance, trajectory=trajectory, random=random)
