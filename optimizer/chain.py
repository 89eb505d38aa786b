"""Analytic dynamics of a general serial chain of hinge joints: recursive Newton-Euler.

The chain is described by :class:`Chain`, a plain set of arrays (body offsets and orientations,
joint axes and anchors, masses, centres of mass, full inertia tensors, gravity, a payload point
mass at a site). ``workcycle.sim.chain_model.chain_from_model`` reads it from a compiled MuJoCo
model; this module never imports mujoco.

Kinematics (MuJoCo's convention): body i is a child of body i-1 (body 0 of the base, which is
the world frame). At q_i = 0 its frame sits at ``pos[i]`` with orientation ``quat[i]`` in its
parent's frame; joint i turns it by q_i about ``axis[i]`` through the point ``anchor[i]``, both
in body i's frame. So the pose of body i in its parent is

    T(pos_i, quat_i) · Trans(anchor_i) · Rot(axis_i, q_i) · Trans(-anchor_i).

The recursion runs in the base frame: the forward pass carries each body's angular velocity and
acceleration and the linear acceleration of its joint anchor (gravity enters as an upward
acceleration of the base); the backward pass sums forces and moments about each anchor, and the
torque is the moment's component along the joint axis. The payload is folded once into the last
body's mass, centre of mass and inertia (:func:`_prepared`).

All functions are batched over leading axes and run a numba kernel (``cache=True``) over the
flattened batch; each sample is computed on its own, so a batch gives the same bits as its
samples one at a time.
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
    "kinetic_energy",
    "mass_matrix",
    "potential_energy",
    "quat_to_matrix",
    "site_position",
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
    q = np.asarray(quat, dtype=float)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    out = np.empty(q.shape[:-1] + (3, 3))
    out[..., 0, 0] = 1 - 2 * (y * y + z * z)
    out[..., 0, 1] = 2 * (x * y - w * z)
    out[..., 0, 2] = 2 * (x * z + w * y)
    out[..., 1, 0] = 2 * (x * y + w * z)
    out[..., 1, 1] = 1 - 2 * (x * x + z * z)
    out[..., 1, 2] = 2 * (y * z - w * x)
    out[..., 2, 0] = 2 * (x * z - w * y)
    out[..., 2, 1] = 2 * (y * z + w * x)
    out[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return out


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
    def n(self) -> int:
        """The number of joints."""
        return self.mass.size

    def replace(self, **changes) -> Chain:
        """A copy with some fields changed (e.g. ``chain.replace(payload=3.0)``), validated again."""
        return dataclasses.replace(self, **changes)


# ---------------------------------------------------------------------------------------------
# The arrays the kernels use: the payload folded into the last body, rotations as matrices.

@functools.lru_cache(maxsize=32)
def _prepared_cached(chain: Chain):
    r0 = np.ascontiguousarray(quat_to_matrix(chain.quat))
    mass = chain.mass.copy()
    com = chain.com.copy()
    inertia = chain.inertia.copy()
    mp = chain.payload
    if mp > 0:  # a point mass at the site joins the last body (parallel axis theorem)
        m0, c0 = mass[-1], com[-1]
        mt = m0 + mp
        ct = (m0 * c0 + mp * chain.site) / mt
        d0, dp = c0 - ct, chain.site - ct
        inertia[-1] = (inertia[-1] + m0 * (d0 @ d0 * np.eye(3) - np.outer(d0, d0))
                       + mp * (dp @ dp * np.eye(3) - np.outer(dp, dp)))
        mass[-1], com[-1] = mt, ct
    arrays = (r0, chain.pos, chain.axis, chain.anchor, mass, com, inertia, chain.gravity)
    return tuple(np.ascontiguousarray(a, dtype=np.float64) for a in arrays)


def _prepared(chain: Chain):
    if not isinstance(chain, Chain):
        raise InputError("chain", f"expected a Chain, got {type(chain).__name__}")
    return _prepared_cached(chain)


# ---------------------------------------------------------------------------------------------
# Kernels. Per sample: _kinematics fills base-frame axes z, anchors p, centres of mass c and
# inertias I (and rotations R); _rnea runs the two passes on them.

@numba.njit(cache=True, inline="always")
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@numba.njit(cache=True)
def _kinematics(q, k, r0, p0, axis, anchor, com, inertia, R, z, p, c, kc, iw, o, work):
    """Base-frame pose of every body at q[k] (n,): R (n,3,3) rotation, z (n,3) joint axis,
    p (n,3) joint anchor, c[kc] (n,3) centre of mass, iw (n,3,3) inertia about the centre of mass,
    o (n,3) origin; work (3,3,3) is scratch."""
    # Every array is indexed in full, never sliced: a view costs a reference count, which
    # threads sharing an array contend for. work[0]: body i's rotation in its parent; work[1]:
    # R·I; work[2, 0]: joint i's anchor in the parent frame.
    n = q.shape[1]
    for i in range(n):
        ax0, ax1, ax2 = axis[i, 0], axis[i, 1], axis[i, 2]
        s = math.sin(q[k, i])
        cq = math.cos(q[k, i])
        v = 1.0 - cq
        # Rodrigues: the joint's rotation in body i's frame
        rj00 = cq + v * ax0 * ax0
        rj01 = v * ax0 * ax1 - s * ax2
        rj02 = v * ax0 * ax2 + s * ax1
        rj10 = v * ax1 * ax0 + s * ax2
        rj11 = cq + v * ax1 * ax1
        rj12 = v * ax1 * ax2 - s * ax0
        rj20 = v * ax2 * ax0 - s * ax1
        rj21 = v * ax2 * ax1 + s * ax0
        rj22 = cq + v * ax2 * ax2
        # rl = r0_i · rj
        for a in range(3):
            b0, b1, b2 = r0[i, a, 0], r0[i, a, 1], r0[i, a, 2]
            work[0, a, 0] = b0 * rj00 + b1 * rj10 + b2 * rj20
            work[0, a, 1] = b0 * rj01 + b1 * rj11 + b2 * rj21
            work[0, a, 2] = b0 * rj02 + b1 * rj12 + b2 * rj22
        # the anchor in the parent frame does not move with q: pos + r0·anchor
        for a in range(3):
            work[2, 0, a] = (p0[i, a] + r0[i, a, 0] * anchor[i, 0] + r0[i, a, 1] * anchor[i, 1]
                             + r0[i, a, 2] * anchor[i, 2])
        # into the base frame through the parent's pose (the base itself for i = 0)
        if i == 0:
            for a in range(3):
                p[i, a] = work[2, 0, a]
                for b in range(3):
                    R[i, a, b] = work[0, a, b]
        else:
            for a in range(3):
                p[i, a] = (o[i - 1, a] + R[i - 1, a, 0] * work[2, 0, 0] + R[i - 1, a, 1] * work[2, 0, 1]
                           + R[i - 1, a, 2] * work[2, 0, 2])
                for b in range(3):
                    R[i, a, b] = (R[i - 1, a, 0] * work[0, 0, b] + R[i - 1, a, 1] * work[0, 1, b]
                                  + R[i - 1, a, 2] * work[0, 2, b])
        d0 = com[i, 0] - anchor[i, 0]
        d1 = com[i, 1] - anchor[i, 1]
        d2 = com[i, 2] - anchor[i, 2]
        for a in range(3):
            z[i, a] = R[i, a, 0] * ax0 + R[i, a, 1] * ax1 + R[i, a, 2] * ax2
            # the centre of mass: anchor + R·(com - anchor); the origin: anchor - R·anchor
            c[kc, i, a] = p[i, a] + R[i, a, 0] * d0 + R[i, a, 1] * d1 + R[i, a, 2] * d2
            o[i, a] = p[i, a] - (R[i, a, 0] * anchor[i, 0] + R[i, a, 1] * anchor[i, 1] + R[i, a, 2] * anchor[i, 2])
        # iw = ri · I · riᵀ
        for a in range(3):
            for b in range(3):
                work[1, a, b] = (R[i, a, 0] * inertia[i, 0, b] + R[i, a, 1] * inertia[i, 1, b]
                                 + R[i, a, 2] * inertia[i, 2, b])
        for a in range(3):
            for b in range(3):
                iw[i, a, b] = work[1, a, 0] * R[i, b, 0] + work[1, a, 1] * R[i, b, 1] + work[1, a, 2] * R[i, b, 2]


@numba.njit(cache=True)
def _rnea(qd, qdd, k, g, mass, z, p, c, kc, iw, tau, kt, f, mom):
    """The Newton-Euler passes at one pose (from _kinematics, centres of mass c[kc]): tau[kt]
    (n,) [N·m] for joint rates qd[k] (n,), accelerations qdd[k] (n,) and gravity g (3,) in the
    base frame. Scratch: f (n,3), the
    net force on each body [N], and mom (n,3), the net moment about its anchor [N·m]."""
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
            a0 += x0 + u0
            a1 += x1 + u1
            a2 += x2 + u2
        # ω = ω_p + z q̇;  α = α_p + z q̈ + ω_p × z q̇
        e0, e1, e2 = _cross(w0, w1, w2, z0, z1, z2)
        al0 += z0 * qdd[k, i] + e0 * qd[k, i]
        al1 += z1 * qdd[k, i] + e1 * qd[k, i]
        al2 += z2 * qdd[k, i] + e2 * qd[k, i]
        w0 += z0 * qd[k, i]
        w1 += z1 * qd[k, i]
        w2 += z2 * qd[k, i]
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
            mom[i, 0] += mom[i + 1, 0] + k0
            mom[i, 1] += mom[i + 1, 1] + k1
            mom[i, 2] += mom[i + 1, 2] + k2
            f[i, 0] += f[i + 1, 0]
            f[i, 1] += f[i + 1, 1]
            f[i, 2] += f[i + 1, 2]
        tau[kt, i] = z[i, 0] * mom[i, 0] + z[i, 1] * mom[i, 1] + z[i, 2] * mom[i, 2]


#: Samples per block of the batch kernels: each block allocates its scratch once.
_BLOCK = 256


@numba.njit(cache=True)
def _scratch(n):
    return (np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 3)), np.empty((1, n, 3)),
            np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((3, 3, 3)), np.empty((n, 3)), np.empty((n, 3)))


@numba.njit(cache=True, parallel=True)
def _inverse_batch(q, qd, qdd, r0, p0, axis, anchor, mass, com, inertia, g, out):
    m, n = q.shape
    for blk in numba.prange((m + _BLOCK - 1) // _BLOCK):
        R, z, p, c, iw, o, work, f, mom = _scratch(n)
        for k in range(blk * _BLOCK, min(m, (blk + 1) * _BLOCK)):
            _kinematics(q, k, r0, p0, axis, anchor, com, inertia, R, z, p, c, 0, iw, o, work)
            _rnea(qd, qdd, k, g, mass, z, p, c, 0, iw, out, k, f, mom)


@numba.njit(cache=True, parallel=True)
def _mass_batch(q, r0, p0, axis, anchor, mass, com, inertia, out):
    """out[k] (n, n): column j is the torque of a unit q̈_j at rest without gravity."""
    m, n = q.shape
    for blk in numba.prange((m + _BLOCK - 1) // _BLOCK):
        R, z, p, c, iw, o, work, f, mom = _scratch(n)
        zero = np.zeros((n, n))  # rows indexed like unit's
        unit = np.zeros((n, n))
        for j in range(n):
            unit[j, j] = 1.0
        g0 = np.zeros(3)
        col = np.empty((1, n))
        for k in range(blk * _BLOCK, min(m, (blk + 1) * _BLOCK)):
            _kinematics(q, k, r0, p0, axis, anchor, com, inertia, R, z, p, c, 0, iw, o, work)
            for j in range(n):
                _rnea(zero, unit, j, g0, mass, z, p, c, 0, iw, col, 0, f, mom)
                for i in range(n):
                    out[k, i, j] = col[0, i]
            # symmetric to round-off already; make it exact (the mean of the two triangles)
            for i in range(n):
                for j in range(i + 1, n):
                    s = 0.5 * (out[k, i, j] + out[k, j, i])
                    out[k, i, j] = s
                    out[k, j, i] = s


@numba.njit(cache=True, parallel=True)
def _poses_batch(q, r0, p0, axis, anchor, com, inertia, site, c_out, site_out):
    """Base-frame centres of mass c_out (m, n, 3) and the site site_out (m, 3)."""
    m, n = q.shape
    for blk in numba.prange((m + _BLOCK - 1) // _BLOCK):
        R, z, p, c, iw, o, work, f, mom = _scratch(n)
        for k in range(blk * _BLOCK, min(m, (blk + 1) * _BLOCK)):
            _kinematics(q, k, r0, p0, axis, anchor, com, inertia, R, z, p, c_out, k, iw, o, work)
            for a in range(3):
                d = 0.0
                for b in range(3):
                    d += R[n - 1, a, b] * (site[b] - anchor[n - 1, b])
                site_out[k, a] = p[n - 1, a] + d


# ---------------------------------------------------------------------------------------------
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
      q: (..., n) joint angles [rad].
      qd: (..., n) joint velocities [rad/s].
      qdd: (..., n) joint accelerations [rad/s²]. The three broadcast together.
      chain: the chain.
    Returns:
      (..., n) joint torques [N·m]: M(q)·q̈ + c(q, q̇) + g(q) (MuJoCo's ``qfrc_inverse`` for a
      model without armature, damping, friction or contacts).
    """
    r0, p0, axis, anchor, mass, com, inertia, g = _prepared(chain)
    batch, (q, qd, qdd) = _states(chain, q=q, qd=qd, qdd=qdd)
    out = np.empty_like(q)
    if q.shape[0]:
        _inverse_batch(q, qd, qdd, r0, p0, axis, anchor, mass, com, inertia, g, out)
    return out.reshape(batch + (chain.n,))


def gravity_torque(q, chain: Chain) -> np.ndarray:
    """Torques that hold the chain still at q: g(q) = ∂V/∂q.

    Args:
      q: (..., n) joint angles [rad].
    Returns:
      (..., n) [N·m].
    """
    q = np.asarray(q, dtype=float)
    zero = np.zeros_like(q)
    return inverse_dynamics(q, zero, zero, chain)


def mass_matrix(q, chain: Chain) -> np.ndarray:
    """Joint-space mass matrix, column by column: the torques of a unit acceleration of one joint
    at rest without gravity.

    Args:
      q: (..., n) joint angles [rad].
    Returns:
      (..., n, n) symmetric positive semi-definite mass matrix [kg·m²] (MuJoCo's ``mj_fullM``
      without armature).
    """
    r0, p0, axis, anchor, mass, com, inertia, _ = _prepared(chain)
    batch, (q,) = _states(chain, q=q)
    out = np.empty((q.shape[0], chain.n, chain.n))
    if q.shape[0]:
        _mass_batch(q, r0, p0, axis, anchor, mass, com, inertia, out)
    return out.reshape(batch + (chain.n, chain.n))


def _poses(q, chain: Chain):
    r0, p0, axis, anchor, mass, com, inertia, _ = _prepared(chain)
    batch, (q,) = _states(chain, q=q)
    c = np.empty((q.shape[0], chain.n, 3))
    s = np.empty((q.shape[0], 3))
    if q.shape[0]:
        _poses_batch(q, r0, p0, axis, anchor, com, inertia, np.ascontiguousarray(chain.site), c, s)
    return batch, c, s, mass


def site_position(q, chain: Chain) -> np.ndarray:
    """The site's position in the base frame.

    Args:
      q: (..., n) joint angles [rad].
    Returns:
      (..., 3) [m].
    """
    batch, _, s, _ = _poses(q, chain)
    return s.reshape(batch + (3,))


def potential_energy(q, chain: Chain) -> np.ndarray:
    """Gravitational potential energy −Σ mᵢ g·cᵢ (payload included), zero at the base origin.

    Args:
      q: (..., n) joint angles [rad].
    Returns:
      (...,) [J].
    """
    batch, c, _, mass = _poses(q, chain)  # mass and c: the payload is folded into the last body
    return -(np.einsum("i,kij,j->k", mass, c, chain.gravity)).reshape(batch)


def kinetic_energy(q, qd, chain: Chain) -> np.ndarray:
    """Kinetic energy ½·q̇ᵀM(q)q̇.

    Args:
      q: (..., n) joint angles [rad]; qd: (..., n) joint velocities [rad/s].
    Returns:
      (...,) [J].
    """
    batch, (q, qd) = _states(chain, q=q, qd=qd)
    m = mass_matrix(q, chain)
    return (0.5 * np.einsum("ki,kij,kj->k", qd, m, qd)).reshape(batch)
