"""A stated uncertainty of the plant (a scenario's ``[uncertainty]``) and the exact worst case of
each joint torque over it.

Rigid-body inverse dynamics is linear in the inertial parameters, and the plant effects the
analytic model leaves out enter linearly too: τ = τ(π₀) + Σ_k ∂τ/∂π_k·(π_k − π₀,k), with π the
payload mass, each link's mass scale (its mass, first moment and inertia together), each
joint's viscous damping b (b·q̇), Coulomb friction f_c (f_c·sign q̇) and armature a (a·q̈). Over
a box of such parameters, centre π_c and half-widths Δ, the largest |τ_j| at an instant is
therefore, exactly,

    |τ_j(π_c)| + Σ_k |∂τ_j/∂π_k|·Δ_k,

and at rest (q̇_j = 0) the static friction may take any value in [−f_c, f_c]: the bound adds
f_c. The payload's and the links' terms are torques of the same dynamics with other parameters,
the box's rows (workcycle.optimizer.arm.backend.box_rows: the 3R arm's lumped coefficients,
:meth:`Uncertainty.coefficient_rows`, or a chain with one parameter alone); the joint terms are per joint
(:meth:`Uncertainty.joint_terms`). An empty box gives |τ_j(π₀)| exactly.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from workcycle.optimizer.arm.params import ArmParams, dynamics_coefficients
from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.base.values import per_joint

__all__ = ["Uncertainty"]


@dataclasses.dataclass(frozen=True, eq=False)
class Uncertainty:
    """A box of plants around the nominal one, for an arm of n joints.

    Attributes:
      payload: half-width of the payload's range [kg]: the payload lies in nominal ± payload.
      mass_scale: (n,) half-width of each link's mass scale (fraction: 0.1 is ±10 %), below 1
        (at 1 a link of the box has no mass): the link's mass, first moment and inertia all
        scale by a factor in [1 − s, 1 + s].
      damping: (n,) largest viscous damping of each joint [N·m·s/rad], from 0.
      friction: (n,) largest Coulomb friction of each joint [N·m], from 0.
      armature: (n,) largest rotor inertia reflected to each joint [kg·m²], from 0.
    """

    payload: float
    mass_scale: np.ndarray
    damping: np.ndarray
    friction: np.ndarray
    armature: np.ndarray

    def __post_init__(self) -> None:
        if not (isinstance(self.payload, (int, float)) and math.isfinite(self.payload) and self.payload >= 0):
            raise InputError("payload", f"must be a finite number >= 0 [kg], got {self.payload!r}")
        n = np.size(self.damping)
        object.__setattr__(self, "payload", float(self.payload))
        object.__setattr__(self, "mass_scale", per_joint("mass_scale", self.mass_scale, n, lo=0.0, hi=1.0))
        if np.any(self.mass_scale >= 1.0):  # at 1 a link of the box's lightest plant has no mass
            raise InputError("mass_scale", f"values must be below 1, got {self.mass_scale.tolist()}")
        for name in ("damping", "friction", "armature"):
            object.__setattr__(self, name, per_joint(name, getattr(self, name), n, lo=0.0))

    @classmethod
    def none(cls, n: int) -> Uncertainty:
        """The empty box of an arm of n joints: the nominal plant only."""
        return cls(payload=0.0, mass_scale=np.zeros(n), damping=np.zeros(n), friction=np.zeros(n),
                   armature=np.zeros(n))

    @property
    def n(self) -> int:
        return self.damping.size

    @property
    def empty(self) -> bool:
        """True when the box holds the nominal plant alone."""
        return not (self.payload or self.mass_scale.any() or self.damping.any() or self.friction.any()
                    or self.armature.any())

    def check(self, arm) -> None:
        """Raise InputError unless the box fits the arm: n joints, a payload range >= 0."""
        if self.n != arm.n:
            raise InputError("uncertainty", f"has {self.n} joints, the arm {arm.n}")
        if self.payload > arm.payload:
            raise InputError("payload", f"the range ±{self.payload:g} kg reaches below 0 kg from the "
                             f"payload's {arm.payload:g} kg")

    def coefficient_rows(self, arm: ArmParams) -> np.ndarray:
        """(r, 8) the 3R dynamics coefficients of each parameter's half-width, Δ_k·∂k/∂π_k:
        τ computed with a row is Δ_k·∂τ/∂π_k. Rows of zero width are left out (r = 0 for an
        empty box)."""
        rows = []
        zeros3 = (0.0, 0.0, 0.0)
        if self.payload:
            unit = arm.replace(masses=zeros3, inertia=(zeros3,) * 3, payload=1.0)
            rows.append(self.payload * dynamics_coefficients(unit))
        for i, s in enumerate(self.mass_scale):
            if s:
                link = arm.replace(masses=tuple(m if j == i else 0.0 for j, m in enumerate(arm.masses)),
                                   inertia=tuple(r if j == i else zeros3 for j, r in enumerate(arm.inertia)),
                                   payload=0.0)
                rows.append(s * dynamics_coefficients(link))
        out = np.array(rows, dtype=float).reshape(-1, 8)
        out.setflags(write=False)
        return out

    def joint_terms(self) -> np.ndarray:
        """(3, n) the joint effects' half-widths, which are also their centres: rows b/2, f_c/2,
        a/2 [N·m·s/rad, N·m, kg·m²]."""
        out = np.stack([self.damping, self.friction, self.armature]) / 2.0
        out.setflags(write=False)
        return out

    def worst_torque(self, tau, qd, qdd, row_torques) -> np.ndarray:
        """The closed-form worst case of |τ_j| over the box, at given states (NumPy).

        Args:
          tau: (..., n) the nominal plant's torque [N·m].
          qd, qdd: (..., n) joint velocities [rad/s] and accelerations [rad/s²].
          row_torques: (r, ..., n) the torques of :meth:`coefficient_rows` (or a chain's
            equivalent) at the same states [N·m].
        Returns:
          (..., n) max over the box of |τ_j| [N·m].
        """
        b, f, a = self.joint_terms()
        qd, qdd = np.asarray(qd, dtype=float), np.asarray(qdd, dtype=float)
        centre = tau + b * qd + f * np.sign(qd) + a * qdd
        spread = np.sum(np.abs(row_torques), axis=0) if len(row_torques) else 0.0
        return np.abs(centre) + spread + b * np.abs(qd) + np.where(qd == 0.0, 2.0 * f, f) + a * np.abs(qdd)
