"""Physical parameters of the 3R arm and the coefficients its closed-form dynamics use.

The arm (spec §1): joint 1 turns about the vertical axis at the base; joints 2 and 3 turn about
parallel horizontal axes. Link 1 is a vertical column. Each link frame has its z axis along the
link and its y axis along the joint axis (for link 1, z is vertical). Inertia diagonals are about
each link's centre of mass in that frame.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.base.values import frozen
from workcycle.optimizer.config.schema import defaults

__all__ = ["PAPER_ARM", "ArmParams", "dynamics_coefficients"]


@dataclasses.dataclass(frozen=True)
class ArmParams:
    """Parameters of the 3R arm, SI units.

    Attributes:
      lengths: (3,) link lengths l1, l2, l3 [m].
      masses: (3,) link masses m1, m2, m3 [kg].
      com: (3,) centre-of-mass distance of each link from its proximal joint, along the link [m].
      inertia: (3, 3) row i is the inertia diagonal (Ixx, Iyy, Izz) of link i about its centre of
        mass, in the link frame (z along the link, y along the joint axis) [kg·m²].
      payload: point mass at the end effector, the tip of link 3 [kg].
      gravity: magnitude of gravitational acceleration, acting along -z [m/s²].
    """

    lengths: tuple[float, float, float]
    masses: tuple[float, float, float]
    com: tuple[float, float, float]
    inertia: tuple[tuple[float, float, float], ...]
    payload: float
    gravity: float

    def __post_init__(self) -> None:
        def vec3(name: str, value) -> tuple[float, float, float]:
            return tuple(float(a) for a in frozen(name, value, (3,)))

        lengths = vec3("lengths", self.lengths)
        masses = vec3("masses", self.masses)
        com = vec3("com", self.com)
        inertia = np.asarray(self.inertia, dtype=float)
        if inertia.shape != (3, 3):
            raise InputError("inertia", f"expected shape (3, 3), got {inertia.shape}")
        if not np.all(np.isfinite(inertia)) or np.any(inertia < 0):
            raise InputError("inertia", "values must be finite and non-negative")
        for i, (a, b, c) in enumerate(inertia):
            if a > b + c or b > a + c or c > a + b:
                raise InputError("inertia", f"link {i + 1}'s diagonal ({a:g}, {b:g}, {c:g}) is not a rigid "
                                 "body's: no moment may exceed the sum of the other two")
        if min(lengths) <= 0:
            raise InputError("lengths", "every link length must be positive")
        if min(masses) < 0:
            raise InputError("masses", "masses must be non-negative")
        for i, (c, length) in enumerate(zip(com, lengths, strict=True)):
            if not 0.0 <= c <= length:
                raise InputError("com", f"offset of link {i + 1} must lie on the link, in [0, {length}]")
        if not (math.isfinite(self.payload) and self.payload >= 0):
            raise InputError("payload", "must be a finite non-negative mass")
        if not (math.isfinite(self.gravity) and self.gravity >= 0):
            raise InputError("gravity", "must be finite and non-negative")
        object.__setattr__(self, "lengths", lengths)
        object.__setattr__(self, "masses", masses)
        object.__setattr__(self, "com", com)
        object.__setattr__(self, "inertia", tuple(tuple(float(v) for v in row) for row in inertia))
        object.__setattr__(self, "payload", float(self.payload))
        object.__setattr__(self, "gravity", float(self.gravity))

    @property
    def n(self) -> int:  # the number of joints
        return 3

    def replace(self, **changes) -> ArmParams:
        return dataclasses.replace(self, **changes)


#: The paper's arm: Tab. 2 and the inertia tensors of spec §1, the scenario schema's defaults.
PAPER_ARM = ArmParams(**{k: defaults("robot")[k]
                         for k in ("lengths", "masses", "com", "inertia", "payload", "gravity")})

# Indices into the coefficient vector returned by dynamics_coefficients.
K0, KA, KB, KC, KD, KE, KG2, KG3 = range(8)


def dynamics_coefficients(p: ArmParams) -> np.ndarray:
    """Lumped constants of the closed-form dynamics, shape (8,).

    With s2 = sin φ2, θ = φ2 + φ3 and ρ the horizontal reach, the kinetic energy of the chain is
    T = ½·M11·φ̇1² + ½·[φ̇2 φ̇3]·P·[φ̇2 φ̇3]ᵀ with

      M11 = K0 + A·sin²φ2 + B·sin²θ + 2C·sin φ2·sin θ
      P   = [[E + D + 2C·cos φ3, D + C·cos φ3], [D + C·cos φ3, D]]

    and the potential energy is V = G2·cos φ2 + G3·cos θ (+ const). The constants are
      K0 = J1zz + J2zz + J3zz
      A  = J2xx − J2zz + m2·r2² + (m3 + mp)·l2²
      B  = J3xx − J3zz + m3·r3² + mp·l3²
      C  = (m3·r3 + mp·l3)·l2
      D  = J3yy + m3·r3² + mp·l3²
      E  = J2yy + m2·r2² + (m3 + mp)·l2²
      G2 = g·(m2·r2 + (m3 + mp)·l2)
      G3 = g·(m3·r3 + mp·l3)
    """
    _, l2, l3 = p.lengths
    _, m2, m3 = p.masses
    _, r2, r3 = p.com
    (_, _, j1z), (j2x, j2y, j2z), (j3x, j3y, j3z) = p.inertia
    mp, g = p.payload, p.gravity
    k = np.empty(8)
    k[K0] = j1z + j2z + j3z
    k[KA] = j2x - j2z + m2 * r2**2 + (m3 + mp) * l2**2
    k[KB] = j3x - j3z + m3 * r3**2 + mp * l3**2
    k[KC] = (m3 * r3 + mp * l3) * l2
    k[KD] = j3y + m3 * r3**2 + mp * l3**2
    k[KE] = j2y + m2 * r2**2 + (m3 + mp) * l2**2
    k[KG2] = g * (m2 * r2 + (m3 + mp) * l2)
    k[KG3] = g * (m3 * r3 + mp * l3)
    return k
