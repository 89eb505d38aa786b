"""Closed-form Lagrange dynamics of the 3R arm (paper eqs. (1), (2)).

Pure functions on arrays, batched over leading axes. With q = (φ1, φ2, φ3) the equations of
motion are M(q)·q̈ + c(q, q̇) + g(q) = τ, where the mass matrix is block diagonal (joint 1
decouples from the planar pair in M, not in the centrifugal terms). The lumped constants come
from :func:`workcycle.optimizer.arm.params.dynamics_coefficients`.

``torque_from_trig`` is written with arithmetic only, so the same function serves NumPy arrays
here and scalars inside the compiled objective kernel.
"""

from __future__ import annotations

import numpy as np

from workcycle.optimizer.arm.params import ArmParams, dynamics_coefficients
from workcycle.optimizer.base.errors import InputError

__all__ = [
    "bias_forces",
    "gravity_torque",
    "inverse_dynamics",
    "kinetic_energy",
    "mass_matrix",
    "potential_energy",
    "torque_from_trig",
]


def torque_from_trig(k, s2, c2, s3, c3, qd1, qd2, qd3, qdd1, qdd2, qdd3):
    """Joint torques from sines and cosines of φ2, φ3 and the joint rates.

    Args:
      k: (8,) coefficients from dynamics_coefficients.
      s2, c2, s3, c3: sin/cos of φ2 and φ3, any matching shapes.
      qd1..qd3: joint velocities [rad/s]; qdd1..qdd3: joint accelerations [rad/s²].
    Returns:
      (τ1, τ2, τ3) [N·m], each of the broadcast shape.
    """
    s23 = s2 * c3 + c2 * s3
    c23 = c2 * c3 - s2 * s3
    kA = k[1]
    kB = k[2]
    kC = k[3]
    kD = k[4]
    m11 = k[0] + kA * s2 * s2 + kB * s23 * s23 + 2.0 * kC * s2 * s23
    # ∂M11/∂φ2 and ∂M11/∂φ3
    dm2 = 2.0 * (kA * s2 * c2 + kB * s23 * c23 + kC * (c2 * s23 + s2 * c23))
    dm3 = 2.0 * (kB * s23 * c23 + kC * s2 * c23)
    cc3 = kC * c3
    cs3 = kC * s3
    m23 = kD + cc3
    m22 = k[5] + kD + 2.0 * cc3
    g3 = -k[7] * s23
    g2 = -k[6] * s2 + g3
    tau1 = m11 * qdd1 + (dm2 * qd2 + dm3 * qd3) * qd1
    tau2 = (
        m22 * qdd2
        + m23 * qdd3
        - cs3 * (2.0 * qd2 * qd3 + qd3 * qd3)
        - 0.5 * dm2 * qd1 * qd1
        + g2
    )
    tau3 = m23 * qdd2 + kD * qdd3 + cs3 * qd2 * qd2 - 0.5 * dm3 * qd1 * qd1 + g3
    return tau1, tau2, tau3


def _coefficients(params: ArmParams | np.ndarray) -> np.ndarray:
    if isinstance(params, ArmParams):
        return dynamics_coefficients(params)
    k = np.asarray(params, dtype=float)
    if k.shape != (8,):
        raise InputError("params", f"expected ArmParams or 8 coefficients, got shape {k.shape}")
    return k


def _split(name: str, a) -> np.ndarray:
    a = np.asarray(a, dtype=float)
    if a.shape[-1:] != (3,):
        raise InputError(name, f"expected shape (..., 3), got {a.shape}")
    return a


def inverse_dynamics(q, qd, qdd, params: ArmParams | np.ndarray) -> np.ndarray:
    """Joint torques that produce a motion.

    Args:
      q: (..., 3) joint angles [rad].
      qd: (..., 3) joint velocities [rad/s].
      qdd: (..., 3) joint accelerations [rad/s²].
      params: the arm, or its (8,) dynamics coefficients.
    Returns:
      (..., 3) actuator torques M1..M3 [N·m].
    """
    k = _coefficients(params)
    q, qd, qdd = _split("q", q), _split("qd", qd), _split("qdd", qdd)
    q, qd, qdd = np.broadcast_arrays(q, qd, qdd)
    t = torque_from_trig(
        k,
        np.sin(q[..., 1]),
        np.cos(q[..., 1]),
        np.sin(q[..., 2]),
        np.cos(q[..., 2]),
        qd[..., 0],
        qd[..., 1],
        qd[..., 2],
        qdd[..., 0],
        qdd[..., 1],
        qdd[..., 2],
    )
    return np.stack(t, axis=-1)


def mass_matrix(q, params: ArmParams | np.ndarray) -> np.ndarray:
    """Joint-space mass matrix.

    Args:
      q: (..., 3) joint angles [rad].
    Returns:
      (..., 3, 3) symmetric positive-definite mass matrix [kg·m²].
    """
    k = _coefficients(params)
    q = _split("q", q)
    s2, c3 = np.sin(q[..., 1]), np.cos(q[..., 2])
    s23 = np.sin(q[..., 1] + q[..., 2])
    out = np.zeros(q.shape[:-1] + (3, 3))
    out[..., 0, 0] = k[0] + k[1] * s2**2 + k[2] * s23**2 + 2.0 * k[3] * s2 * s23
    out[..., 1, 1] = k[5] + k[4] + 2.0 * k[3] * c3
    out[..., 1, 2] = out[..., 2, 1] = k[4] + k[3] * c3
    out[..., 2, 2] = k[4]
    return out


def gravity_torque(q, params: ArmParams | np.ndarray) -> np.ndarray:
    """Gravity term g(q) = ∂V/∂q.

    Args:
      q: (..., 3) joint angles [rad].
    Returns:
      (..., 3) torques that hold the arm still at q [N·m].
    """
    k = _coefficients(params)
    q = _split("q", q)
    s2, s23 = np.sin(q[..., 1]), np.sin(q[..., 1] + q[..., 2])
    g3 = -k[7] * s23
    return np.stack([np.zeros_like(s2), -k[6] * s2 + g3, g3], axis=-1)


def bias_forces(q, qd, params: ArmParams | np.ndarray) -> np.ndarray:
    """Centrifugal, Coriolis and gravity torques c(q, q̇) + g(q).

    Args:
      q: (..., 3) joint angles [rad].
      qd: (..., 3) joint velocities [rad/s].
    Returns:
      (..., 3) bias torques [N·m] (MuJoCo's ``qfrc_bias``).
    """
    q = _split("q", q)
    return inverse_dynamics(q, qd, np.zeros_like(q), params)


def kinetic_energy(q, qd, params: ArmParams | np.ndarray) -> np.ndarray:
    """Kinetic energy ½·q̇ᵀM(q)q̇.

    Args:
      q: (..., 3) joint angles [rad]; qd: (..., 3) joint velocities [rad/s].
    Returns:
      (...,) kinetic energy [J].
    """
    m = mass_matrix(q, params)
    qd = _split("qd", qd)
    return 0.5 * np.einsum("...i,...ij,...j->...", qd, m, qd)


def potential_energy(q, params: ArmParams | np.ndarray) -> np.ndarray:
    """Gravitational potential energy relative to the height of joint 2.

    Args:
      q: (..., 3) joint angles [rad].
    Returns:
      (...,) potential energy [J].
    """
    k = _coefficients(params)
    q = _split("q", q)
    return k[6] * np.cos(q[..., 1]) + k[7] * np.cos(q[..., 1] + q[..., 2])
