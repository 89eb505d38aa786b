"""Forward and inverse kinematics of the 3R arm in the spec's convention.

φ1 turns about the vertical axis, φ2 is the angle of link 2 from the upward vertical and φ3 the
angle of link 3 relative to link 2:

    ρ = l2·sin φ2 + l3·sin(φ2 + φ3)        (signed horizontal reach)
    x = ρ·cos φ1,  y = ρ·sin φ1,  z = l1 + l2·cos φ2 + l3·cos(φ2 + φ3)
"""

from __future__ import annotations

import math

import numpy as np

from workcycle.optimizer.arm.params import ArmParams
from workcycle.optimizer.base.errors import InputError

__all__ = ["UnreachableError", "branch_of", "end_effector", "inverse_kinematics", "joint_positions"]

# Tolerance on |cos φ3| beyond 1 accepted as round-off at the boundary of the workspace.
_REACH_ROUNDOFF = 1e-12


class UnreachableError(InputError):
    """A Cartesian point lies outside the arm's workspace; ``field`` names the point."""


def joint_positions(q, params: ArmParams) -> np.ndarray:
    """Positions of the base, joint 2, joint 3 and the end effector.

    Args:
      q: (..., 3) joint angles [rad].
    Returns:
      (..., 4, 3) points [m]: base origin, joint 2 (top of link 1), joint 3, end effector Ω.
    """
    q = np.asarray(q, dtype=float)
    l1, l2, l3 = params.lengths
    c1, s1 = np.cos(q[..., 0]), np.sin(q[..., 0])
    rho2 = l2 * np.sin(q[..., 1])
    z2 = l1 + l2 * np.cos(q[..., 1])
    rho3 = rho2 + l3 * np.sin(q[..., 1] + q[..., 2])
    z3 = z2 + l3 * np.cos(q[..., 1] + q[..., 2])
    zero = np.zeros_like(c1)
    pts = [
        (zero, zero, zero),
        (zero, zero, zero + l1),
        (rho2 * c1, rho2 * s1, z2),
        (rho3 * c1, rho3 * s1, z3),
    ]
    return np.stack([np.stack(p, axis=-1) for p in pts], axis=-2)


def end_effector(q, params: ArmParams) -> np.ndarray:
    """End-effector position.

    Args:
      q: (..., 3) joint angles [rad].
    Returns:
      (..., 3) position of Ω in the base frame [m].
    """
    return joint_positions(q, params)[..., 3, :]


def branch_of(q, params: ArmParams) -> tuple[int, int]:
    """The (reach sign, elbow sign) branch of a configuration, each +1 or -1.

    Args:
      q: (3,) joint angles [rad]; a zero reach or elbow angle counts as +1.
    """
    q = np.asarray(q, dtype=float)
    _, l2, l3 = params.lengths
    rho = l2 * math.sin(q[1]) + l3 * math.sin(q[1] + q[2])
    return (1 if rho >= 0 else -1), (1 if q[2] >= 0 else -1)


def inverse_kinematics(point, reach: int, elbow: int, params: ArmParams, name: str = "point") -> np.ndarray:
    """Joint angles that put the end effector at a point, on a chosen branch.

    Args:
      point: (3,) target position of Ω in the base frame [m].
      reach: +1 if the signed reach ρ is positive (the arm leans towards the point), -1 if it
        leans back over its base.
      elbow: sign of φ3, +1 or -1.
      name: how the point is called in error messages.
    Returns:
      (3,) joint angles (φ1, φ2, φ3) [rad], with φ1 and φ2 in (-π, π] and φ3 in [-π, π].
    Raises:
      UnreachableError: the point lies outside the workspace, or on the vertical axis where φ1 is
        undefined.
    """
    p = np.asarray(point, dtype=float)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise InputError(name, "expected 3 finite coordinates")
    if reach not in (1, -1):
        raise InputError(name, f"reach must be +1 or -1, got {reach!r}")
    if elbow not in (1, -1):
        raise InputError(name, f"elbow must be +1 or -1, got {elbow!r}")
    l1, l2, l3 = params.lengths
    x, y, z = p
    r_xy = math.hypot(x, y)
    if r_xy == 0.0:
        raise UnreachableError(name, "lies on the base axis, where φ1 is undefined")
    rho = reach * r_xy
    phi1 = math.atan2(reach * y, reach * x)
    h = z - l1
    d2 = rho * rho + h * h
    c3 = (d2 - l2 * l2 - l3 * l3) / (2.0 * l2 * l3)
    if abs(c3) > 1.0 + _REACH_ROUNDOFF:
        dist = math.sqrt(d2)
        raise UnreachableError(
            name, f"({x:g}, {y:g}, {z:g}) m is out of reach: its distance {dist:.4g} m from "
            f"joint 2 is outside [{abs(l2 - l3):.4g}, {l2 + l3:.4g}] m"
        )
    c3 = min(1.0, max(-1.0, c3))
    phi3 = elbow * math.acos(c3)
    # ρ = l2 sinφ2 + l3 sin(φ2+φ3), h = l2 cosφ2 + l3 cos(φ2+φ3): rotate (ρ, h) back by the
    # direction of link 3 relative to link 2.
    a = l2 + l3 * math.cos(phi3)
    b = l3 * math.sin(phi3)
    phi2 = math.atan2(a * rho - b * h, a * h + b * rho)
    return np.array([phi1, phi2, phi3])
