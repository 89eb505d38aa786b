"""Analytic dynamics of a general serial chain of hinge joints: recursive Newton-Euler.

:class:`Chain` is the plain description (body offsets and orientations, joint axes and anchors,
masses, centres of mass, full inertia tensors, gravity, a payload at a site);
``workcycle.sim.chain_model.chain_from_model`` reads it from a MuJoCo model. This module never
imports mujoco. Kinematics follow MuJoCo: body i (child of body i-1; body 0 of the base, the
world frame) sits in its parent at T(pos_i, quat_i)·Trans(anchor_i)·Rot(axis_i, q_i)·Trans(-anchor_i).

The recursion runs in the base frame: the forward pass carries each body's angular velocity and
acceleration and the acceleration of its joint anchor (gravity as an upward acceleration of the
base); the backward pass sums forces and moments about each anchor, and the torque is the moment
along the joint axis. The payload is folded into the last body once (:func:`_prepared`).
Functions are batched over leading axes, and run numba kernels (``cache=True``) over the flattened
batch, each sample on its own: a batch gives the same bits as its samples one at a time.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numba
import numpy as np

from .errors import InputError

__all__ = [
    "Chain",
    "gravity_torque",
    "inverse_dynamics",
    "mass_matrix",
    "positions",
    "quat_to_matrix",
]

#: How far from 1 the norm of a joint axis or a body quaternion may be. MuJoCo normalises both
#: when it compiles a model, so a description read from one is unit to round-off (~1e-16); 1e-9
#: leaves room for values typed with 10 digits and still catches a wrong vector.
UNIT_NORM_TOL = 1e-9

#: How far from symmetric an inertia tensor may be, relative to its largest entry. A tensor
#: built as R·diag·Rᵀ is symmetric to a few ulps; 1e-12 catches a transposed or mistyped one.
SYMMETRY_TOL = 1e-12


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


def _frozen(name: str, value, shape: tuple) -> np.ndarray:
    a = np.array(value, dtype=float)  # a copy: the caller's array may change later
    if a.shape != shape:
        raise InputError(name, f"expected shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InputError(name, "values must be finite")
    a.flags.writeable = False
    return a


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

    def __post_init__(self) -> None:
        mass = np.array(self.mass, dtype=float)
        if mass.ndim != 1 or mass.size == 0:
            raise InputError("mass", f"expected shape (n,) with n >= 1, got {mass.shape}")
        n = mass.size
        fields = {"pos": (n, 3), "quat": (n, 4), "axis": (n, 3), "anchor": (n, 3), "mass": (n,),
                  "com": (n, 3), "inertia": (n, 3, 3), "gravity": (3,), "site": (3,)}
        for name, shape in fields.items():
            object.__setattr__(self, name, _frozen(name, getattr(self, name), shape))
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

    def replace(self, **changes) -> Chain:
        """A copy with some fields changed (e.g. ``chain.replace(payload=3.0)``), validated again."""
        return dataclasses.replace(self, **changes)


# The arrays the kernels use: the payload folded into the last body, rotations as matrices.

@functools.lru_cache(maxsize=32)
def _prepared_cached(chain: Chain):
    r0 = np.ascontiguousarray(quat_to_matrix(chain.quat))
    mass, com, inertia, mp = chain.mass.copy(), chain.com.copy(), chain.inertia.copy(), chain.payload
    if mp > 0:  # a point mass at the site joins the last body (parallel axis theorem)
        m0, c0, mt = mass[-1], com[-1], mass[-1] + mp
        ct = (m0 * c0 + mp * chain.site) / mt
        d0, dp = c0 - ct, chain.site - ct
        inertia[-1] = (inertia[-1] + m0 * (d0 @ d0 * np.eye(3) - np.outer(d0, d0))
                       + mp * (dp @ dp * np.eye(3) - np.outer(dp, dp)))
        mass[-1], com[-1] = mt, ct
    # Rodrigues, Rot(a, q) = 1 + sin q·K + (1 - cos q)·K² with K = [a]×: r0·Rot = r0 + s·r0K + v·r0K².
    kx = np.cross(chain.axis[:, None, :], -np.eye(3)[None])  # kx[i] @ v = axis_i × v
    rk = np.stack([r0, r0 @ kx, r0 @ kx @ kx], axis=1)
    pa = chain.pos + np.einsum("iab,ib->ia", r0, chain.anchor)  # the anchor in the parent's frame
    arrays = (rk, pa, chain.axis, chain.anchor, mass, com, inertia, chain.gravity)
    return tuple(np.ascontiguousarray(a, dtype=np.float64) for a in arrays)


def _prepared(chain: Chain):
    if not isinstance(chain, Chain):
        raise InputError("chain", f"expected a Chain, got {type(chain).__name__}")
    return _prepared_cached(chain)


# Kernels. Per sample: _kinematics fills base-frame axes z, anchors p, centres of mass c and
# inertias I (and rotations R); _rnea runs the two passes on them.

@numba.njit(cache=True, inline="always")
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@numba.njit(cache=True, inline="always")
def _mm(a, b):
    """The product of two row-major 3×3 matrices held as 9-tuples."""
    return (a[0] * b[0] + a[1] * b[3] + a[2] * b[6], a[0] * b[1] + a[1] * b[4] + a[2] * b[7],
            a[0] * b[2] + a[1] * b[5] + a[2] * b[8],
            a[3] * b[0] + a[4] * b[3] + a[5] * b[6], a[3] * b[1] + a[4] * b[4] + a[5] * b[7],
            a[3] * b[2] + a[4] * b[5] + a[5] * b[8],
            a[6] * b[0] + a[7] * b[3] + a[8] * b[6], a[6] * b[1] + a[7] * b[4] + a[8] * b[7],
            a[6] * b[2] + a[7] * b[5] + a[8] * b[8])


@numba.njit(cache=True, inline="always")
def _mv(a, x0, x1, x2):
    """A row-major 3×3 matrix (9-tuple) times a vector."""
    return (a[0] * x0 + a[1] * x1 + a[2] * x2, a[3] * x0 + a[4] * x1 + a[5] * x2,
            a[6] * x0 + a[7] * x1 + a[8] * x2)


@numba.njit(cache=True)
def _kinematics(q, k, rk, pa, axis, anchor, com, inertia, R, z, p, c, kc, iw):
    """Base-frame pose of every body at q[k] (n,): R (n,3,3) rotation, z (n,3) joint axis,
    p (n,3) joint anchor, c[kc] (n,3) centre of mass, iw (n,3,3) inertia about the centre of
    mass. rk, pa: from _prepared. Matrices are carried as tuples of scalars (registers)."""
    n = q.shape[1]
    rp = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)  # the parent's rotation, origin
    o0 = o1 = o2 = 0.0
    for i in range(n):
        ax0, ax1, ax2 = axis[i, 0], axis[i, 1], axis[i, 2]
        s, v = math.sin(q[k, i]), 1.0 - math.cos(q[k, i])
        # body i's rotation in its parent: r0·Rot(axis, q) (see _prepared)
        rl = (rk[i, 0, 0, 0] + s * rk[i, 1, 0, 0] + v * rk[i, 2, 0, 0],
              rk[i, 0, 0, 1] + s * rk[i, 1, 0, 1] + v * rk[i, 2, 0, 1],
              rk[i, 0, 0, 2] + s * rk[i, 1, 0, 2] + v * rk[i, 2, 0, 2],
              rk[i, 0, 1, 0] + s * rk[i, 1, 1, 0] + v * rk[i, 2, 1, 0],
              rk[i, 0, 1, 1] + s * rk[i, 1, 1, 1] + v * rk[i, 2, 1, 1],
              rk[i, 0, 1, 2] + s * rk[i, 1, 1, 2] + v * rk[i, 2, 1, 2],
              rk[i, 0, 2, 0] + s * rk[i, 1, 2, 0] + v * rk[i, 2, 2, 0],
              rk[i, 0, 2, 1] + s * rk[i, 1, 2, 1] + v * rk[i, 2, 2, 1],
              rk[i, 0, 2, 2] + s * rk[i, 1, 2, 2] + v * rk[i, 2, 2, 2])
        an0, an1, an2 = anchor[i, 0], anchor[i, 1], anchor[i, 2]
        # the anchor does not move with q_i: pa in the parent, into the base frame
        u0, u1, u2 = _mv(rp, pa[i, 0], pa[i, 1], pa[i, 2])
        pa0, pa1, pa2 = o0 + u0, o1 + u1, o2 + u2
        ri = _mm(rp, rl)
        z0, z1, z2 = _mv(ri, ax0, ax1, ax2)
        # the centre of mass: anchor + R·(com - anchor); the origin: anchor - R·anchor
        d0, d1, d2 = _mv(ri, com[i, 0] - an0, com[i, 1] - an1, com[i, 2] - an2)
        e0, e1, e2 = _mv(ri, an0, an1, an2)
        o0, o1, o2 = pa0 - e0, pa1 - e1, pa2 - e2
        p[i, 0], p[i, 1], p[i, 2] = pa0, pa1, pa2
        z[i, 0], z[i, 1], z[i, 2] = z0, z1, z2
        c[kc, i, 0], c[kc, i, 1], c[kc, i, 2] = pa0 + d0, pa1 + d1, pa2 + d2
        # iw = ri · I · riᵀ
        ib = (inertia[i, 0, 0], inertia[i, 0, 1], inertia[i, 0, 2], inertia[i, 1, 0], inertia[i, 1, 1],
              inertia[i, 1, 2], inertia[i, 2, 0], inertia[i, 2, 1], inertia[i, 2, 2])
        rt = (ri[0], ri[3], ri[6], ri[1], ri[4], ri[7], ri[2], ri[5], ri[8])
        w = _mm(_mm(ri, ib), rt)
        for a in range(3):
            for b in range(3):
                iw[i, a, b] = w[3 * a + b]
                R[i, a, b] = ri[3 * a + b]
        rp = ri


@numba.njit(cache=True)
def _rnea(qd, qdd, k, g, mass, z, p, c, kc, iw, tau, kt, f, mom):
    """The Newton-Euler passes at one pose (from _kinematics, centres of mass c[kc]): tau[kt]
    (n,) [N·m] for joint rates qd[k] (n,), accelerations qdd[k] (n,) and gravity g (3,) in the
    base frame. Scratch: f (n,3) net force on each body [N], mom (n,3) moment about its anchor."""
    n = qd.shape[1]
    w0 = w1 = w2 = 0.0  # the parent's angular velocity, acceleration, anchor acceleration
    al0 = al1 = al2 = 0.0
    a0, a1, a2 = -g[0], -g[1], -g[2]  # gravity as an upward acceleration of the base
    pp0 = pp1 = pp2 = 0.0  # the parent's anchor (any base point serves for i = 0)
    for i in range(n):
        z0, z1, z2 = z[i, 0], z[i, 1], z[i, 2]
        # the new anchor is a point of the parent: a = a_p + α_p × r + ω_p × (ω_p × r)
        if i > 0:
            r0_, r1_, r2_ = p[i, 0] - pp0, p[i, 1] - pp1, p[i, 2] - pp2
            x0, x1, x2 = _cross(al0, al1, al2, r0_, r1_, r2_)
            y0, y1, y2 = _cross(w0, w1, w2, r0_, r1_, r2_)
            u0, u1, u2 = _cross(w0, w1, w2, y0, y1, y2)
            a0, a1, a2 = a0 + x0 + u0, a1 + x1 + u1, a2 + x2 + u2
        # ω = ω_p + z q̇;  α = α_p + z q̈ + ω_p × z q̇
        e0, e1, e2 = _cross(w0, w1, w2, z0, z1, z2)
        al0 += z0 * qdd[k, i] + e0 * qd[k, i]
        al1 += z1 * qdd[k, i] + e1 * qd[k, i]
        al2 += z2 * qdd[k, i] + e2 * qd[k, i]
        w0, w1, w2 = w0 + z0 * qd[k, i], w1 + z1 * qd[k, i], w2 + z2 * qd[k, i]
        pp0, pp1, pp2 = p[i, 0], p[i, 1], p[i, 2]
        # the centre of mass: a_c = a + α × r + ω × (ω × r); F = m a_c
        r0_, r1_, r2_ = c[kc, i, 0] - pp0, c[kc, i, 1] - pp1, c[kc, i, 2] - pp2
        x0, x1, x2 = _cross(al0, al1, al2, r0_, r1_, r2_)
        y0, y1, y2 = _cross(w0, w1, w2, r0_, r1_, r2_)
        u0, u1, u2 = _cross(w0, w1, w2, y0, y1, y2)
        m = mass[i]
        F0, F1, F2 = m * (a0 + x0 + u0), m * (a1 + x1 + u1), m * (a2 + x2 + u2)
        f[i, 0], f[i, 1], f[i, 2] = F0, F1, F2
        # N = I α + ω × I ω, then the moment about the anchor: N + r × F
        h0 = iw[i, 0, 0] * w0 + iw[i, 0, 1] * w1 + iw[i, 0, 2] * w2
        h1 = iw[i, 1, 0] * w0 + iw[i, 1, 1] * w1 + iw[i, 1, 2] * w2
        h2 = iw[i, 2, 0] * w0 + iw[i, 2, 1] * w1 + iw[i, 2, 2] * w2
        v0, v1, v2 = _cross(w0, w1, w2, h0, h1, h2)
        k0, k1, k2 = _cross(r0_, r1_, r2_, F0, F1, F2)
        mom[i, 0] = iw[i, 0, 0] * al0 + iw[i, 0, 1] * al1 + iw[i, 0, 2] * al2 + v0 + k0
        mom[i, 1] = iw[i, 1, 0] * al0 + iw[i, 1, 1] * al1 + iw[i, 1, 2] * al2 + v1 + k1
        mom[i, 2] = iw[i, 2, 0] * al0 + iw[i, 2, 1] * al1 + iw[i, 2, 2] * al2 + v2 + k2
    for i in range(n - 1, -1, -1):
        if i < n - 1:  # the child's force and its moment, carried from its anchor to ours
            d0, d1, d2 = p[i + 1, 0] - p[i, 0], p[i + 1, 1] - p[i, 1], p[i + 1, 2] - p[i, 2]
            k0, k1, k2 = _cross(d0, d1, d2, f[i + 1, 0], f[i + 1, 1], f[i + 1, 2])
            for a, ka in ((0, k0), (1, k1), (2, k2)):
                mom[i, a] += mom[i + 1, a] + ka
                f[i, a] += f[i + 1, a]
        tau[kt, i] = z[i, 0] * mom[i, 0] + z[i, 1] * mom[i, 1] + z[i, 2] * mom[i, 2]


#: Samples per block of the batch kernels: each block allocates its scratch once.
_BLOCK = 256


@numba.njit(cache=True)
def _scratch(n):
    return (np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 3)), np.empty((1, n, 3)),
            np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 3)))


@numba.njit(cache=True, parallel=True)
def _inverse_batch(q, qd, qdd, rk, pa, axis, anchor, mass, com, inertia, g, out):
    m, n = q.shape
    for blk in numba.prange((m + _BLOCK - 1) // _BLOCK):
        R, z, p, c, iw, f, mom = _scratch(n)
        for k in range(blk * _BLOCK, min(m, (blk + 1) * _BLOCK)):
            _kinematics(q, k, rk, pa, axis, anchor, com, inertia, R, z, p, c, 0, iw)
            _rnea(qd, qdd, k, g, mass, z, p, c, 0, iw, out, k, f, mom)


@numba.njit(cache=True, parallel=True)
def _mass_batch(q, rk, pa, axis, anchor, mass, com, inertia, out):
    """out[k] (n, n): column j is the torque of a unit q̈_j at rest without gravity."""
    m, n = q.shape
    for blk in numba.prange((m + _BLOCK - 1) // _BLOCK):
        R, z, p, c, iw, f, mom = _scratch(n)
        zero, unit, g0, col = np.zeros((n, n)), np.eye(n), np.zeros(3), np.empty((1, n))  # row j: q̇, q̈
        for k in range(blk * _BLOCK, min(m, (blk + 1) * _BLOCK)):
            _kinematics(q, k, rk, pa, axis, anchor, com, inertia, R, z, p, c, 0, iw)
            for j in range(n):
                _rnea(zero, unit, j, g0, mass, z, p, c, 0, iw, col, 0, f, mom)
                for i in range(n):
                    out[k, i, j] = col[0, i]
            for i in range(n):  # symmetric to round-off already; exactly: the triangles' mean
                for j in range(i + 1, n):
                    out[k, i, j] = out[k, j, i] = 0.5 * (out[k, i, j] + out[k, j, i])


@numba.njit(cache=True, parallel=True)
def _poses_batch(q, rk, pa, axis, anchor, com, inertia, site, c_out, site_out):
    """Base-frame centres of mass c_out (m, n, 3) and the site site_out (m, 3)."""
    m, n = q.shape
    for blk in numba.prange((m + _BLOCK - 1) // _BLOCK):
        R, z, p, c, iw, f, mom = _scratch(n)
        for k in range(blk * _BLOCK, min(m, (blk + 1) * _BLOCK)):
            _kinematics(q, k, rk, pa, axis, anchor, com, inertia, R, z, p, c_out, k, iw)
            for a in range(3):
                d = 0.0
                for b in range(3):
                    d += R[n - 1, a, b] * (site[b] - anchor[n - 1, b])
                site_out[k, a] = p[n - 1, a] + d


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
      (..., n) joint torques [N·m]: M(q)·q̈ + c(q, q̇) + g(q) (MuJoCo's ``qfrc_inverse`` for a
      model without armature, damping, friction or contacts).
    """
    rk, pa, axis, anchor, mass, com, inertia, g = _prepared(chain)
    batch, (q, qd, qdd) = _states(chain, q=q, qd=qd, qdd=qdd)
    out = np.empty_like(q)
    if q.shape[0]:
        _inverse_batch(q, qd, qdd, rk, pa, axis, anchor, mass, com, inertia, g, out)
    return out.reshape(batch + (chain.n,))


def gravity_torque(q, chain: Chain) -> np.ndarray:
    """Torques g(q) = ∂V/∂q [N·m], (..., n), that hold the chain still at q (..., n) [rad]."""
    zero = np.zeros_like(np.asarray(q, dtype=float))
    return inverse_dynamics(q, zero, zero, chain)


def mass_matrix(q, chain: Chain) -> np.ndarray:
    """Joint-space mass matrix; column j is the torque of a unit q̈_j at rest without gravity.

    Args:
      q: (..., n) joint angles [rad].
    Returns:
      (..., n, n) symmetric positive semi-definite mass matrix [kg·m²] (MuJoCo's ``mj_fullM``
      without armature).
    """
    rk, pa, axis, anchor, mass, com, inertia, _ = _prepared(chain)
    batch, (q,) = _states(chain, q=q)
    out = np.empty((q.shape[0], chain.n, chain.n))
    if q.shape[0]:
        _mass_batch(q, rk, pa, axis, anchor, mass, com, inertia, out)
    return out.reshape(batch + (chain.n, chain.n))


def positions(q, chain: Chain) -> tuple[np.ndarray, np.ndarray]:
    """Base-frame centres of mass and the site.

    Args:
      q: (..., n) joint angles [rad].
    Returns:
      (..., n, 3) the bodies' centres of mass (the last one's without the payload) [m], and
      (..., 3) the site [m].
    """
    rk, pa, axis, anchor, _, _, _, _ = _prepared(chain)
    batch, (q,) = _states(chain, q=q)
    c = np.empty((q.shape[0], chain.n, 3))
    s = np.empty((q.shape[0], 3))
    if q.shape[0]:
        _poses_batch(q, rk, pa, axis, anchor, np.ascontiguousarray(chain.com), np.ascontiguousarray(chain.inertia),
                     np.ascontiguousarray(chain.site), c, s)
    return c.reshape(batch + (chain.n, 3)), s.reshape(batch + (3,))
