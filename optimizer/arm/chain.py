"""Analytic dynamics of a general serial chain of hinge joints: recursive Newton-Euler.

:class:`Chain` is the plain description (body offsets and orientations, joint axes and anchors,
masses, centres of mass, full inertia tensors, gravity, a payload at a site);
``workcycle.sim.plant.chain_model.chain_from_model`` reads it from a MuJoCo model. This module never
imports mujoco. Kinematics follow MuJoCo: body i (child of body i-1; body 0 of the base, the
world frame) sits in its parent at T(pos_i, quat_i)·Trans(anchor_i)·Rot(axis_i, q_i)·Trans(-anchor_i).

For the compiled passes (:mod:`workcycle.optimizer.arm.chain_rnea`) the chain is restated once in
joint frames, each with its origin on its joint's axis and its z axis along it, and the payload
folded into the last body (:func:`kernel_arrays`). Functions are batched over leading axes, and
run numba kernels (``cache=True``) over the flattened batch, each sample on its own: a batch
gives the same bits as its samples one at a time.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np

from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.base.values import frozen

__all__ = [
    "JOINT_EFFECTS",
    "REST_SPEED",
    "Chain",
    "coulomb_sign",
    "effect_arrays",
    "frame_origins",
    "gravity_torque",
    "inverse_dynamics",
    "kernel_arrays",
    "mass_matrix",
    "positions",
    "quat_to_matrix",
    "static_friction",
]

#: How far from 1 the norm of a joint axis or a body quaternion may be. MuJoCo normalises both
#: when it compiles a model, so a description read from one is unit to round-off (~1e-16); 1e-9
#: leaves room for values typed with 10 digits and still catches a wrong vector.
UNIT_NORM_TOL = 1e-9

#: How far from symmetric an inertia tensor may be, relative to its largest entry. A tensor
#: built as R·diag·Rᵀ is symmetric to a few ulps; 1e-12 catches a transposed or mistyped one.
SYMMETRY_TOL = 1e-12

#: The joint effects of a chain, the fields that are each (n,) and >= 0.
JOINT_EFFECTS = ("armature", "damping", "frictionloss")

#: A joint slower than this is at rest for its Coulomb friction [rad/s]: the round-off of a
#: displacement solved to ~1e-16 rad makes a joint that does not move "move" at ~1e-18 rad/s,
#: which must not switch its whole friction on.
REST_SPEED = 1e-9


def quat_to_matrix(quat) -> np.ndarray:
    """Rotation matrices of unit quaternions.

    Args:
      quat: (..., 4) unit quaternions (w, x, y, z).
    Returns:
      (..., 3, 3) rotation matrices R, mapping child-frame vectors into the parent frame.
    """
    w, x, y, z = np.moveaxis(np.asarray(quat, dtype=float), -1, 0)
    rows = [[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]]
    return np.moveaxis(np.array(rows), (0, 1), (-2, -1))


@dataclasses.dataclass(frozen=True, eq=False)
class Chain:
    """A serial chain of n hinge joints, one per body, SI units. Arrays are read-only copies.

    Attributes:
      pos: (n, 3) origin of body i's frame in its parent's frame at q = 0 [m]; body 0's parent
        is the base (the world frame).
      quat: (n, 4) orientation (w, x, y, z) of body i's frame in its parent's frame at q = 0.
      axis: (n, 3) unit hinge axis of joint i in body i's frame.
      anchor: (n, 3) a point on joint i's axis, in body i's frame [m].
      mass: (n,) body masses [kg].
      com: (n, 3) centre of mass of body i in its frame [m].
      inertia: (n, 3, 3) inertia tensor of body i about its centre of mass, in its frame [kg·m²].
      gravity: (3,) gravitational acceleration in the base frame [m/s²], e.g. (0, 0, -9.81).
      payload: point mass at the site, carried by the last body [kg].
      site: (3,) the end-effector site in the last body's frame [m].
      armature: (n,) rotor inertia reflected to each joint [kg·m²]: armature·q̈ (MuJoCo's
        ``armature``).
      damping: (n,) viscous damping of each joint [N·m·s/rad]: damping·q̇.
      frictionloss: (n,) Coulomb friction of each joint [N·m]: frictionloss·sign(q̇) in motion;
        at rest (|q̇| <= REST_SPEED) the static friction takes any value within ±frictionloss, so
        a torque bound adds the whole of it there (:func:`static_friction`).
    """

    pos: np.ndarray
    quat: np.ndarray
    axis: np.ndarray
    anchor: np.ndarray
    mass: np.ndarray
    com: np.ndarray
    inertia: np.ndarray
    gravity: np.ndarray
    payload: float = 0.0
    site: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))
    armature: np.ndarray | None = None
    damping: np.ndarray | None = None
    frictionloss: np.ndarray | None = None

    def __post_init__(self) -> None:
        mass = np.array(self.mass, dtype=float)
        if mass.ndim != 1 or mass.size == 0:
            raise InputError("mass", f"expected shape (n,) with n >= 1, got {mass.shape}")
        n = mass.size
        fields = {"pos": (n, 3), "quat": (n, 4), "axis": (n, 3), "anchor": (n, 3), "mass": (n,),
                  "com": (n, 3), "inertia": (n, 3, 3), "gravity": (3,), "site": (3,)}
        for name in JOINT_EFFECTS:
            if getattr(self, name) is None:
                object.__setattr__(self, name, np.zeros(n))
            fields[name] = (n,)
        for name, shape in fields.items():
            object.__setattr__(self, name, frozen(name, getattr(self, name), shape))
        for name in JOINT_EFFECTS:
            if np.any(getattr(self, name) < 0):
                raise InputError(name, f"must be >= 0 on every joint, got {getattr(self, name).tolist()}")
        for name in ("axis", "quat"):
            norm = np.linalg.norm(getattr(self, name), axis=-1)
            bad = np.flatnonzero(np.abs(norm - 1.0) > UNIT_NORM_TOL)
            if bad.size:
                raise InputError(name, f"row {bad[0]} has norm {norm[bad[0]]!r}, expected 1")
        if np.any(self.mass < 0):
            raise InputError("mass", f"masses must be non-negative, got {self.mass.tolist()}")
        asym = np.abs(self.inertia - np.swapaxes(self.inertia, -1, -2)).max(axis=(-1, -2))
        scale = np.abs(self.inertia).max(axis=(-1, -2))
        bad = np.flatnonzero(asym > SYMMETRY_TOL * np.maximum(scale, np.finfo(float).tiny))
        if bad.size:
            raise InputError("inertia", f"body {bad[0]}'s tensor is not symmetric")
        payload = float(self.payload)
        if not (math.isfinite(payload) and payload >= 0):
            raise InputError("payload", f"must be a finite non-negative mass, got {self.payload!r}")
        object.__setattr__(self, "payload", payload)

    @property
    def n(self) -> int:  # the number of joints
        return self.mass.size

    @property
    def has_effects(self) -> bool:
        """True when a joint has armature, damping or Coulomb friction."""
        return bool(self.armature.any() or self.damping.any() or self.frictionloss.any())

    def rigid(self) -> Chain:
        """The same chain without its joint effects (armature, damping, friction)."""
        zeros = np.zeros(self.n)
        return self.replace(armature=zeros, damping=zeros, frictionloss=zeros)

    def replace(self, **changes) -> Chain:
        """A copy with some fields changed (e.g. ``chain.replace(payload=3.0)``), validated again."""
        return dataclasses.replace(self, **changes)


# The arrays the kernels use: the chain in joint frames (see chain_rnea), payload folded in.

def _joint_bases(axis: np.ndarray) -> np.ndarray:
    """(n, 3, 3) rotations U_i whose third column is axis i: body i's frame to joint frame i's."""
    out = np.empty((axis.shape[0], 3, 3))
    for i, a in enumerate(axis):
        e = np.eye(3)[np.argmin(np.abs(a))]  # the base vector least aligned with the axis
        x = e - (e @ a) * a
        x /= np.linalg.norm(x)
        out[i] = np.column_stack([x, np.cross(a, x), a])
    return out


@functools.lru_cache(maxsize=32)
def _prepared_cached(chain: Chain):
    n = chain.n
    r0 = quat_to_matrix(chain.quat)
    u = _joint_bases(chain.axis)
    u_parent = np.concatenate([np.eye(3)[None], u[:-1]])
    anchor_parent = np.concatenate([np.zeros((1, 3)), chain.anchor[:-1]])
    # frame i in frame i-1: Trans(d_i)·C_i·Rz(q_i), C_i = U_{i-1}ᵀ·r0_i·U_i (Rot(a, q)·U = U·Rz(q))
    rot = np.einsum("iba,ibc,icd->iad", u_parent, r0, u)
    offset = np.einsum("iba,ib->ia", u_parent, chain.pos + np.einsum("iab,ib->ia", r0, chain.anchor) - anchor_parent)

    def to_joint(i, p):  # a point of body i's frame in joint frame i
        return u[i].T @ (p - chain.anchor[i])

    mass, com, inertia, mp = chain.mass.copy(), chain.com.copy(), chain.inertia.copy(), chain.payload
    if mp > 0:  # a point mass at the site joins the last body (parallel axis theorem)
        m0, c0, mt = mass[-1], com[-1], mass[-1] + mp
        ct = (m0 * c0 + mp * chain.site) / mt
        d0, dp = c0 - ct, chain.site - ct
        inertia[-1] = (inertia[-1] + m0 * (d0 @ d0 * np.eye(3) - np.outer(d0, d0))
                       + mp * (dp @ dp * np.eye(3) - np.outer(dp, dp)))
        mass[-1], com[-1] = mt, ct
    c = np.array([to_joint(i, com[i]) for i in range(n)])
    about_origin = (np.einsum("iba,ibc,icd->iad", u, inertia, u)
                    + mass[:, None, None] * (np.einsum("ia,ia->i", c, c)[:, None, None] * np.eye(3)
                                             - np.einsum("ia,ib->iab", c, c)))
    sym = np.stack([about_origin[:, 0, 0], about_origin[:, 1, 1], about_origin[:, 2, 2], about_origin[:, 0, 1],
                    about_origin[:, 0, 2], about_origin[:, 1, 2]], axis=1)
    # points of each joint frame: the body's origin, its centre of mass (without the payload), the site
    points = np.zeros((n, 3, 3))
    for i in range(n):
        points[i, 0], points[i, 1] = to_joint(i, np.zeros(3)), to_joint(i, chain.com[i])
    points[n - 1, 2] = to_joint(n - 1, chain.site)
    arrays = (rot, offset, mass[:, None] * c, sym, mass, chain.gravity, points)
    out = tuple(np.ascontiguousarray(a, dtype=np.float64) for a in arrays)
    for a in out:
        a.flags.writeable = False
    return out


def _prepared(chain: Chain):
    if not isinstance(chain, Chain):
        raise InputError("chain", f"expected a Chain, got {type(chain).__name__}")
    return _prepared_cached(chain)


def kernel_arrays(chain: Chain) -> tuple[np.ndarray, ...]:
    """The chain as the compiled passes take it (:mod:`workcycle.optimizer.arm.chain_rnea`): joint
    frames, the payload folded into the last body. Read-only, C-contiguous float64 arrays:

      rot: (n, 3, 3) C_i, joint frame i's orientation in frame i-1 at q = 0 (frame -1: the base).
      offset: (n, 3) d_i, frame i's origin (on joint i's axis) in frame i-1 [m].
      moment: (n, 3) m_i·c_i, body i's first moment of mass in frame i [kg·m].
      inertia: (n, 6) body i's inertia about frame i's origin, in frame i, as
        (xx, yy, zz, xy, xz, yz) [kg·m²].
      mass: (n,) body masses [kg].
      gravity: (3,) gravitational acceleration in the base frame [m/s²].
    """
    return _prepared(chain)[:6]


# Public functions.

def _states(chain: Chain, **arrays) -> tuple[tuple, list[np.ndarray]]:
    """Broadcast the (..., n) arrays together; return the batch shape and (m, n) copies."""
    n = chain.n
    out = []
    for name, a in arrays.items():
        a = np.asarray(a, dtype=float)
        if a.ndim == 0 or a.shape[-1] != n:
            raise InputError(name, f"expected shape (..., {n}), got {a.shape}")
        out.append(a)
    try:
        out = np.broadcast_arrays(*out)
    except ValueError:
        shapes = ", ".join(f"{k} {a.shape}" for k, a in zip(arrays, out, strict=True))
        raise InputError(", ".join(arrays), f"shapes do not broadcast: {shapes}") from None
    batch = out[0].shape[:-1]
    return batch, [np.ascontiguousarray(a.reshape(-1, n)) for a in out]


def inverse_dynamics(q, qd, qdd, chain: Chain) -> np.ndarray:
    """Joint torques that produce a motion (recursive Newton-Euler, gravity and payload included).

    Args:
      q, qd, qdd: (..., n) joint angles [rad], velocities [rad/s], accelerations [rad/s²]; they
        broadcast together.
    Returns:
      (..., n) joint torques [N·m]: M(q)·q̈ + c(q, q̇) + g(q) + armature·q̈ + damping·q̇ +
      frictionloss·sign(q̇) (MuJoCo's ``qfrc_inverse`` of the chain's model without contacts and
      limits, for frictionloss 0).
    """
    rot, offset, moment, inertia, mass, g, _ = _prepared(chain)
    batch, (q, qd, qdd) = _states(chain, q=q, qd=qd, qdd=qdd)
    out = np.empty_like(q)
    if q.shape[0]:
        from workcycle.optimizer.arm import chain_rnea  # numba: loaded where the passes run

        chain_rnea.inverse_batch(q, qd, qdd, rot, offset, moment, inertia, mass, g, out)
    if chain.has_effects:  # the order of the compiled kernel's sums (workcycle.optimizer.kernels.chain)
        out = out + chain.armature * qdd + chain.damping * qd + chain.frictionloss * coulomb_sign(qd)
    return out.reshape(batch + (chain.n,))


def coulomb_sign(qd) -> np.ndarray:
    """sign(q̇) of the Coulomb friction: ±1 in motion, 0 at rest (|q̇| <= REST_SPEED); qd (..., n)
    joint velocities [rad/s]."""
    qd = np.asarray(qd, dtype=float)
    return np.where(qd > REST_SPEED, 1.0, np.where(qd < -REST_SPEED, -1.0, 0.0))


def static_friction(qd, chain: Chain) -> np.ndarray:
    """(..., n) what a torque bound adds at rest [N·m]: the whole static friction frictionloss_j
    where |q̇_j| <= REST_SPEED, else 0 (qd: (..., n) joint velocities [rad/s])."""
    qd = np.asarray(qd, dtype=float)
    return np.where(np.abs(qd) <= REST_SPEED, chain.frictionloss, 0.0)


def effect_arrays(chain: Chain) -> np.ndarray:
    """(3, n) the joint effects as the compiled kernel takes them: rows damping [N·m·s/rad],
    frictionloss [N·m], armature [kg·m²]; (3, 0) for a chain without any (read-only)."""
    out = (np.ascontiguousarray(np.stack([chain.damping, chain.frictionloss, chain.armature]))
           if chain.has_effects else np.zeros((3, 0)))
    out.flags.writeable = False
    return out


def gravity_torque(q, chain: Chain) -> np.ndarray:
    """Torques g(q) = ∂V/∂q [N·m], (..., n), that hold the chain still at q (..., n) [rad]."""
    zero = np.zeros_like(np.asarray(q, dtype=float))
    return inverse_dynamics(q, zero, zero, chain)


def mass_matrix(q, chain: Chain) -> np.ndarray:
    """Joint-space mass matrix; column j is the torque of a unit q̈_j at rest without gravity.

    Args:
      q: (..., n) joint angles [rad].
    Returns:
      (..., n, n) symmetric positive semi-definite mass matrix [kg·m²], armature on its
      diagonal (MuJoCo's ``mj_fullM``).
    """
    rot, offset, moment, inertia, mass, _, _ = _prepared(chain)
    batch, (q,) = _states(chain, q=q)
    out = np.empty((q.shape[0], chain.n, chain.n))
    if q.shape[0]:
        from workcycle.optimizer.arm import chain_rnea

        chain_rnea.mass_batch(q, rot, offset, moment, inertia, mass, out)
        if chain.armature.any():
            out += np.diag(chain.armature)
    return out.reshape(batch + (chain.n, chain.n))


def _points(q, chain: Chain) -> tuple[tuple, np.ndarray]:
    """The batch shape, and (m, n, 3, 3): per joint frame, the base-frame body origin, centre of
    mass (without the payload) and, in the last frame, the site [m]."""
    rot, offset, _, _, _, _, points = _prepared(chain)
    batch, (q,) = _states(chain, q=q)
    out = np.zeros((q.shape[0], chain.n, 3, 3))
    if q.shape[0]:
        from workcycle.optimizer.arm import chain_rnea

        chain_rnea.kinematics_batch(q, rot, offset, points, out)
    return batch, out


def positions(q, chain: Chain) -> tuple[np.ndarray, np.ndarray]:
    """Base-frame centres of mass and the site.

    Args:
      q: (..., n) joint angles [rad].
    Returns:
      (..., n, 3) the bodies' centres of mass (the last one's without the payload) [m], and
      (..., 3) the site [m].
    """
    batch, p = _points(q, chain)
    return p[:, :, 1].reshape(batch + (chain.n, 3)), p[:, -1, 2].reshape(batch + (3,))


def frame_origins(q, chain: Chain) -> np.ndarray:
    """The points that draw the arm: the base origin, each body frame's origin, the site.

    Args:
      q: (..., n) joint angles [rad].
    Returns:
      (..., n + 2, 3) base-frame positions [m]: (0, 0, 0); the origin of body i's frame at q
      for i = 0..n-1 (MuJoCo's ``xpos`` of the body holding joint i); the site.
    """
    batch, p = _points(q, chain)
    out = np.concatenate([np.zeros((p.shape[0], 1, 3)), p[:, :, 0], p[:, -1:, 2]], axis=1)
    return out.reshape(batch + (chain.n + 2, 3))
