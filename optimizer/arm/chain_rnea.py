"""Compiled recursive Newton-Euler passes of a serial chain, vectorised over blocks of samples.

The chain is carried in joint frames (:func:`workcycle.optimizer.arm.chain.kernel_arrays`): frame i
has its origin on joint i's axis and its z axis along it, so that frame i sits in frame i-1 at
Trans(d_i)·C_i·Rz(q_i) (frame -1 is the base). A vector of frame i-1 enters frame i as
Rz(q_i)ᵀ·C_iᵀ·v, so a body's pose is never composed as a matrix, and its inertia is constant.

The passes run over a block of up to :data:`BLOCK` samples at a time. First the sines and
cosines of the joint angles (:func:`trig_block`: a branch-free sin/cos, which vectorises where
libm's calls do not; within 1 ulp of libm's on joint angles). Then the forward pass carries, body
by body, each frame's angular velocity ω, acceleration α and origin acceleration a (gravity as an
upward acceleration of the base), and the body's force F and moment N about its origin; the
backward pass adds each child's force and moment, and joint i's torque is the moment's z.

The state lives in one scratch vector (:func:`scratch`) in groups of :data:`GROUP` rows of BLOCK
samples: group 0 is the base, group i + 1 body i (its q, sin q, cos q, q̇, q̈, ω, α, a, F, N).
Each sample loop indexes a view that starts at a group, at fixed offsets from it (two
neighbouring groups at most), and reads the chain's constants before the loop: the compiler can
then prove the samples independent (and the indices non-negative) and vectorise the loop. A caller
fills the Q, QD and QDD rows of each joint's group, runs :func:`rnea_block` (which computes the
SIN and COS rows), and reads the torques at :func:`torque_row`.
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["BLOCK", "GROUP", "REDUCED", "inverse_batch", "kinematics_batch", "mass_batch", "rnea_block", "row",
           "scratch", "torque_row", "trig_block"]

#: Samples per block. The scratch of a 6-joint chain, 7·20·BLOCK doubles, then fits the L1 cache.
BLOCK = 32
#: Rows per group of the scratch, and the offset of each row in its group.
Q, SIN, COS, QD, QDD, OMEGA, ALPHA, ACCEL, FORCE, MOMENT = 0, 1, 2, 3, 4, 5, 8, 11, 14, 17
GROUP = 20
_G = GROUP * BLOCK  # doubles per group

_inline = numba.njit(inline="always", cache=True)


@_inline
def row(group, r):
    """Index of row r of a group (0: the base, i + 1: body i) in the scratch vector."""
    return (group * GROUP + r) * BLOCK


@_inline
def torque_row(j):
    """Index in the scratch vector of joint j's torques [N·m], after :func:`rnea_block`."""
    return row(j + 1, MOMENT + 2)


@_inline
def scratch(n, gravity):
    """The scratch vector of an n-joint chain under gravity (3,) [m/s²] in the base frame: the
    base rows hold ω = α = 0 and a = -g for every sample, and are never written again."""
    w = np.zeros((n + 1) * _G)
    for r in range(3):
        for k in range(BLOCK):
            w[row(0, ACCEL + r) + k] = -gravity[r]
    return w


# sin and cos, vectorised: Cody-Waite reduction by π/2 in three 33-bit parts (exact products
# for |x| < 2^20·π/2), then fdlibm's kernels (FreeBSD k_sin.c, k_cos.c) on [-π/4, π/4]. Against
# libm: at most 2^-53 apart, and 2 ulp where the value is not near a zero (tests/test_chain.py;
# 1 ulp on [-10, 10] rad). Beyond REDUCED, libm's own. About 10x faster per angle than libm.
_INVPIO2 = 6.36619772367581382433e-01
_PIO2_1, _PIO2_2, _PIO2_3 = 1.57079632673412561417e+00, 6.07710050630396597660e-11, 2.02226624871116645580e-21
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11
#: Largest |q| [rad] reduced here; larger angles (never a joint's) go to libm.
REDUCED = 1e5


# No fastmath: reassociation would cancel the reduction's and k_cos's error terms.
# Said explicitly: numba compiles a callee whose fastmath is unset with its caller's, and caches
# that build under the callee's name.
@numba.njit(cache=True, fastmath=False)
def trig_block(w, n, b):
    """The SIN and COS rows of every joint from its Q row, at samples k < b."""
    for j in range(n):
        g = w[row(j + 1, 0):row(j + 2, 0)]  # fixed offsets from here
        for k in range(b):
            x = g[Q * BLOCK + k]
            fn = math.floor(x * _INVPIO2 + 0.5)
            r = ((x - fn * _PIO2_1) - fn * _PIO2_2) - fn * _PIO2_3  # x - fn·π/2, |r| <= π/4
            z = r * r
            sn = r + z * r * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))))
            hz = 0.5 * z
            one = 1.0 - hz
            cs = one + (((1.0 - one) - hz) + z * (z * (_C1 + z * (_C2 + z * _C3))
                                                  + z * z * z * z * (_C4 + z * (_C5 + z * _C6))))
            quad = np.int64(fn) & 3  # x in quadrant 0: (sin, cos) = (sn, cs); 1: (cs, -sn); 2, 3: negated
            s1 = sn if (quad & 1) == 0 else cs
            c1 = cs if (quad & 1) == 0 else sn
            g[SIN * BLOCK + k] = s1 if quad < 2 else -s1
            g[COS * BLOCK + k] = c1 if quad == 0 or quad == 3 else -c1
        for k in range(b):
            x = g[Q * BLOCK + k]
            if abs(x) > REDUCED:
                g[SIN * BLOCK + k] = math.sin(x)
                g[COS * BLOCK + k] = math.cos(x)


@_inline
def _forward(w, i, b, rot, offset, moment, inertia, mass):
    """Body i's ω, α, a, F and N at samples k < b, from its parent's (group i) ω, α, a."""
    g = w[i * _G:(i + 2) * _G]  # the parent's group, then the body's: fixed offsets from here
    c00, c01, c02 = rot[i, 0, 0], rot[i, 0, 1], rot[i, 0, 2]
    c10, c11, c12 = rot[i, 1, 0], rot[i, 1, 1], rot[i, 1, 2]
    c20, c21, c22 = rot[i, 2, 0], rot[i, 2, 1], rot[i, 2, 2]
    d0, d1, d2 = offset[i, 0], offset[i, 1], offset[i, 2]
    h0, h1, h2 = moment[i, 0], moment[i, 1], moment[i, 2]
    ixx, iyy, izz = inertia[i, 0], inertia[i, 1], inertia[i, 2]
    ixy, ixz, iyz = inertia[i, 3], inertia[i, 4], inertia[i, 5]
    m = mass[i]
    for k in range(b):
        w0, w1, w2 = g[OMEGA * BLOCK + k], g[(OMEGA + 1) * BLOCK + k], g[(OMEGA + 2) * BLOCK + k]
        l0, l1, l2 = g[ALPHA * BLOCK + k], g[(ALPHA + 1) * BLOCK + k], g[(ALPHA + 2) * BLOCK + k]
        # the body's origin is a point of the parent: a_p + α_p × d + ω_p × (ω_p × d)
        y0, y1, y2 = w1 * d2 - w2 * d1, w2 * d0 - w0 * d2, w0 * d1 - w1 * d0
        b0 = g[ACCEL * BLOCK + k] + (l1 * d2 - l2 * d1) + (w1 * y2 - w2 * y1)
        b1 = g[(ACCEL + 1) * BLOCK + k] + (l2 * d0 - l0 * d2) + (w2 * y0 - w0 * y2)
        b2 = g[(ACCEL + 2) * BLOCK + k] + (l0 * d1 - l1 * d0) + (w0 * y1 - w1 * y0)
        # into the body's frame: Cᵀ, then Rz(q)ᵀ
        s = g[_G + SIN * BLOCK + k]
        cq = g[_G + COS * BLOCK + k]
        qd = g[_G + QD * BLOCK + k]
        qdd = g[_G + QDD * BLOCK + k]
        u0, u1, u2 = c00 * w0 + c10 * w1 + c20 * w2, c01 * w0 + c11 * w1 + c21 * w2, c02 * w0 + c12 * w1 + c22 * w2
        w0, w1 = cq * u0 + s * u1, cq * u1 - s * u0
        w2 = u2 + qd
        u0, u1, u2 = c00 * l0 + c10 * l1 + c20 * l2, c01 * l0 + c11 * l1 + c21 * l2, c02 * l0 + c12 * l1 + c22 * l2
        # α = Eα_p + z q̈ + (Eω_p) × z q̇
        l0, l1 = cq * u0 + s * u1 + w1 * qd, cq * u1 - s * u0 - w0 * qd
        l2 = u2 + qdd
        u0, u1, u2 = c00 * b0 + c10 * b1 + c20 * b2, c01 * b0 + c11 * b1 + c21 * b2, c02 * b0 + c12 * b1 + c22 * b2
        a0, a1, a2 = cq * u0 + s * u1, cq * u1 - s * u0, u2
        g[_G + OMEGA * BLOCK + k], g[_G + (OMEGA + 1) * BLOCK + k], g[_G + (OMEGA + 2) * BLOCK + k] = w0, w1, w2
        g[_G + ALPHA * BLOCK + k], g[_G + (ALPHA + 1) * BLOCK + k], g[_G + (ALPHA + 2) * BLOCK + k] = l0, l1, l2
        g[_G + ACCEL * BLOCK + k], g[_G + (ACCEL + 1) * BLOCK + k], g[_G + (ACCEL + 2) * BLOCK + k] = a0, a1, a2
        # F = m a + α × h + ω × (ω × h), h the first moment of mass m·c
        y0, y1, y2 = w1 * h2 - w2 * h1, w2 * h0 - w0 * h2, w0 * h1 - w1 * h0
        g[_G + FORCE * BLOCK + k] = m * a0 + (l1 * h2 - l2 * h1) + (w1 * y2 - w2 * y1)
        g[_G + (FORCE + 1) * BLOCK + k] = m * a1 + (l2 * h0 - l0 * h2) + (w2 * y0 - w0 * y2)
        g[_G + (FORCE + 2) * BLOCK + k] = m * a2 + (l0 * h1 - l1 * h0) + (w0 * y1 - w1 * y0)
        # N = I α + ω × I ω + h × a, I the inertia about the origin
        e0 = ixx * w0 + ixy * w1 + ixz * w2
        e1 = ixy * w0 + iyy * w1 + iyz * w2
        e2 = ixz * w0 + iyz * w1 + izz * w2
        g[_G + MOMENT * BLOCK + k] = (ixx * l0 + ixy * l1 + ixz * l2 + (w1 * e2 - w2 * e1)
                                     + (h1 * a2 - h2 * a1))
        g[_G + (MOMENT + 1) * BLOCK + k] = (ixy * l0 + iyy * l1 + iyz * l2 + (w2 * e0 - w0 * e2)
                                           + (h2 * a0 - h0 * a2))
        g[_G + (MOMENT + 2) * BLOCK + k] = (ixz * l0 + iyz * l1 + izz * l2 + (w0 * e1 - w1 * e0)
                                           + (h0 * a1 - h1 * a0))


@_inline
def _backward(w, i, b, rot, offset):
    """Add child i + 1's force and moment (group i + 2), carried into body i's frame, to body
    i's (group i + 1), at samples k < b."""
    g = w[(i + 1) * _G:(i + 3) * _G]  # the body's group, then the child's
    c00, c01, c02 = rot[i + 1, 0, 0], rot[i + 1, 0, 1], rot[i + 1, 0, 2]
    c10, c11, c12 = rot[i + 1, 1, 0], rot[i + 1, 1, 1], rot[i + 1, 1, 2]
    c20, c21, c22 = rot[i + 1, 2, 0], rot[i + 1, 2, 1], rot[i + 1, 2, 2]
    d0, d1, d2 = offset[i + 1, 0], offset[i + 1, 1], offset[i + 1, 2]
    for k in range(b):
        s = g[_G + SIN * BLOCK + k]
        cq = g[_G + COS * BLOCK + k]
        # C·Rz(q)·f of the child
        f0, f1 = g[_G + FORCE * BLOCK + k], g[_G + (FORCE + 1) * BLOCK + k]
        u0, u1, u2 = cq * f0 - s * f1, s * f0 + cq * f1, g[_G + (FORCE + 2) * BLOCK + k]
        r0, r1, r2 = c00 * u0 + c01 * u1 + c02 * u2, c10 * u0 + c11 * u1 + c12 * u2, c20 * u0 + c21 * u1 + c22 * u2
        n0, n1 = g[_G + MOMENT * BLOCK + k], g[_G + (MOMENT + 1) * BLOCK + k]
        u0, u1, u2 = cq * n0 - s * n1, s * n0 + cq * n1, g[_G + (MOMENT + 2) * BLOCK + k]
        g[FORCE * BLOCK + k] += r0
        g[(FORCE + 1) * BLOCK + k] += r1
        g[(FORCE + 2) * BLOCK + k] += r2
        # its moment about our origin: C·Rz(q)·n + d × (C·Rz(q)·f)
        g[MOMENT * BLOCK + k] += c00 * u0 + c01 * u1 + c02 * u2 + (d1 * r2 - d2 * r1)
        g[(MOMENT + 1) * BLOCK + k] += c10 * u0 + c11 * u1 + c12 * u2 + (d2 * r0 - d0 * r2)
        g[(MOMENT + 2) * BLOCK + k] += c20 * u0 + c21 * u1 + c22 * u2 + (d0 * r1 - d1 * r0)


@_inline
def rnea_block(w, n, b, rot, offset, moment, inertia, mass):
    """Joint torques at the first b <= BLOCK samples of the scratch w, whose Q, QD and QDD rows
    hold each joint's state; the arrays are kernel_arrays' (the gravity is in w's base)."""
    trig_block(w, n, b)
    for i in range(n):
        _forward(w, i, b, rot, offset, moment, inertia, mass)
    for i in range(n - 2, -1, -1):
        _backward(w, i, b, rot, offset)


# Batch kernels over (m, n) states, threaded over chunks of CHUNK samples; each chunk allocates
# its scratch once, and each sample's torque depends on that sample only.
_CHUNK = 8 * BLOCK


@numba.njit(cache=True, parallel=True)
def inverse_batch(q, qd, qdd, rot, offset, moment, inertia, mass, gravity, out):
    """out (m, n): torques [N·m] at states q, qd, qdd (m, n) [rad, rad/s, rad/s²]."""
    m, n = q.shape
    for c in numba.prange((m + _CHUNK - 1) // _CHUNK):
        w = scratch(n, gravity)
        for k0 in range(c * _CHUNK, min(m, (c + 1) * _CHUNK), BLOCK):
            b = min(BLOCK, m - k0)
            for j in range(n):
                for k in range(b):
                    w[row(j + 1, Q) + k] = q[k0 + k, j]
                    w[row(j + 1, QD) + k] = qd[k0 + k, j]
                    w[row(j + 1, QDD) + k] = qdd[k0 + k, j]
            rnea_block(w, n, b, rot, offset, moment, inertia, mass)
            for j in range(n):
                for k in range(b):
                    out[k0 + k, j] = w[torque_row(j) + k]


@numba.njit(cache=True, parallel=True)
def mass_batch(q, rot, offset, moment, inertia, mass, out):
    """out (m, n, n): column j is the torque of a unit q̈_j at rest without gravity, at q (m, n)."""
    m, n = q.shape
    for c in numba.prange((m + _CHUNK - 1) // _CHUNK):
        w = scratch(n, np.zeros(3))
        for k in range(c * _CHUNK, min(m, (c + 1) * _CHUNK)):
            for j0 in range(0, n, BLOCK):  # a block of columns j0 + l
                b = min(BLOCK, n - j0)
                for j in range(n):
                    for col in range(b):
                        w[row(j + 1, Q) + col] = q[k, j]
                        w[row(j + 1, QD) + col] = 0.0
                        w[row(j + 1, QDD) + col] = 1.0 if j == j0 + col else 0.0
                rnea_block(w, n, b, rot, offset, moment, inertia, mass)
                for j in range(n):
                    for col in range(b):
                        out[k, j, j0 + col] = w[torque_row(j) + col]
        for k in range(c * _CHUNK, min(m, (c + 1) * _CHUNK)):  # symmetric to round-off already;
            for i in range(n):                                # exactly: the triangles' mean
                for j in range(i + 1, n):
                    out[k, i, j] = out[k, j, i] = 0.5 * (out[k, i, j] + out[k, j, i])


@numba.njit(cache=True, parallel=True)
def kinematics_batch(q, rot, offset, points, out):
    """Base-frame positions of points fixed in the joint frames.

    Args:
      q: (m, n) joint angles [rad].
      rot, offset: (n, 3, 3), (n, 3) from kernel_arrays.
      points: (n, p, 3) points of each joint frame [m] (all p of every frame are written).
    Writes:
      out: (m, n, p, 3) the points in the base frame [m].
    """
    m, n = q.shape
    npt = points.shape[1]
    for k in numba.prange(m):
        r = np.eye(3)  # frame i-1's rotation and origin in the base
        o = np.zeros(3)
        rc = np.empty((3, 3))
        for i in range(n):
            for a in range(3):
                o[a] += r[a, 0] * offset[i, 0] + r[a, 1] * offset[i, 1] + r[a, 2] * offset[i, 2]
            for a in range(3):
                for b in range(3):
                    rc[a, b] = r[a, 0] * rot[i, 0, b] + r[a, 1] * rot[i, 1, b] + r[a, 2] * rot[i, 2, b]
            s, c = np.sin(q[k, i]), np.cos(q[k, i])
            for a in range(3):  # r = r·C_i·Rz(q_i)
                r[a, 0] = c * rc[a, 0] + s * rc[a, 1]
                r[a, 1] = c * rc[a, 1] - s * rc[a, 0]
                r[a, 2] = rc[a, 2]
            for j in range(npt):
                for a in range(3):
                    out[k, i, j, a] = (o[a] + r[a, 0] * points[i, j, 0] + r[a, 1] * points[i, j, 1]
                                       + r[a, 2] * points[i, j, 2])
