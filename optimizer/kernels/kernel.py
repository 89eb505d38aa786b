"""Compiled swarm evaluation: profile, dynamics, cost integral and continuous torque peaks.

The kernel compiles the very functions the NumPy code uses (``profile.local_motion`` with its
helpers, and ``dynamics.torque_from_trig``), so the two paths cannot drift apart; tests compare
them.

Per particle it samples the cycle [0, T] (T = min(t_k, horizon)) on N = 2·⌈T / (2·dt)⌉ equal
intervals of h = T / N <= dt and integrates M_i² with composite Simpson's rule. The samples are
computed one array pass at a time (profile, trigonometry, torque) so that the compiler can
vectorise them.

Peaks of |M_i| are then made continuous: every sampled local maximum at or above
``refine_from[i]`` is refined by a golden-section search over the two intervals around it, which
converges to the true maximum of the piecewise smooth, locally unimodal torque, kinks included.
"""

from __future__ import annotations

import hashlib
import math
import types
from pathlib import Path

import numba
import numpy as np

from workcycle.optimizer.arm import dynamics
from workcycle.optimizer.motion import profile
from workcycle.optimizer.motion.profile import SCURVE, TRAPEZOID

#: sha256 of the sources the kernel inlines from other files (profile.py, dynamics.py). numba
#: keys a cache entry on the compiled function's own file (kernel.py), bytecode and closure, not
#: on what it inlines from elsewhere; the entry points hold this digest in their closures
#: (:func:`_entry_points`), so that an edit to those files cannot load a stale kernel.
SOURCES_DIGEST = hashlib.sha256(b"".join(Path(m.__file__).read_bytes() for m in (profile, dynamics))).hexdigest()

# The floating-point freedoms the compiler may take: no signed zeros, fused multiply-adds and
# reassociation. Not the full fastmath=True: with nnan, ninf and arcp too, a kernel compiled in
# this process and the same kernel loaded from numba's cache differ in the last bit.
FASTMATH = {"nsz", "contract", "reassoc"}
_jit = numba.njit(inline="always", cache=True, fastmath=FASTMATH)


def _compile(fn, **deps):
    """Compile a NumPy-path function for scalars, its calls bound to compiled versions."""
    g = dict(fn.__globals__)
    g.update(deps)
    return _jit(types.FunctionType(fn.__code__, g, fn.__name__, fn.__defaults__))


_torque = _compile(dynamics.torque_from_trig)
compiled_duration = _compile(profile.duration)
_phase = _compile(profile.phase)
_trapezoid = _compile(profile.trapezoid_phase)
_local = _compile(profile.local_motion, phase=_phase, trapezoid_phase=_trapezoid, duration=compiled_duration)

@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def _worst(tau, spread, qd, qdd, b, f, a):
    """The worst |τ| over a box (workcycle.optimizer.arm.uncertainty): tau at the box's centre
    before the joint effects, spread the payload's and links' Σ|Δ·∂τ/∂π|, and b, f, a the
    joint effects' half-widths (at rest, the static friction adds its whole bound 2f)."""
    sgn = 1.0 if qd > 0.0 else (-1.0 if qd < 0.0 else 0.0)
    fric = f if qd != 0.0 else 2.0 * f
    return abs(tau + b * qd + f * sgn + a * qdd) + spread + b * abs(qd) + fric + a * abs(qdd)


# Golden-section iterations: shrink a 2·dt bracket by 0.618⁶⁰ ≈ 3e-13, far below 1e-12 s.
_GOLDEN_ITERS = 60
_INVPHI = (math.sqrt(5.0) - 1.0) / 2.0


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def joint_at(model, t, t0, v, ta, tz, s):
    """Displacement from A, velocity and acceleration of one joint at time t (scalars)."""
    if v <= 0.0 or s == 0.0:
        return 0.0, 0.0, 0.0
    tau = t - t0
    if tau <= 0.0:
        return 0.0, 0.0, 0.0
    if tau >= compiled_duration(model, abs(s), v, ta, tz):
        return s, 0.0, 0.0
    return _local(model, tau, v, s, ta, tz)


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def fill_joint(model, m, h, t0, v, ta, tz, s, q0, q, qd, qdd):
    """One joint's q, qd, qdd at the samples i·h, i < m, written into q, qd, qdd.

    The model is chosen outside the sample loops, whose bodies are branch-free so that they
    vectorise; the samples after the motion's end are then set to B exactly.
    """
    if v <= 0.0 or s == 0.0:
        for i in range(m):
            q[i] = q0
            qd[i] = 0.0
            qdd[i] = 0.0
        return
    s_abs = abs(s)
    sgn = 1.0 if s > 0.0 else -1.0
    t_end = compiled_duration(model, s_abs, v, ta, tz)
    delta = s_abs / v
    if model == SCURVE:
        for i in range(m):
            tau = i * h - t0
            p0, v0, a0 = _phase(tau, v, ta, tz)
            p1, v1, a1 = _phase(tau - delta, v, ta, tz)
            q[i] = q0 + sgn * (p0 - p1)
            qd[i] = sgn * (v0 - v1)
            qdd[i] = sgn * (a0 - a1)
    elif model == TRAPEZOID:
        for i in range(m):
            tau = i * h - t0
            p0, v0, a0 = _trapezoid(tau, v, tz)
            p1, v1, a1 = _trapezoid(tau - delta, v, tz)
            q[i] = q0 + sgn * (p0 - p1)
            qd[i] = sgn * (v0 - v1)
            qdd[i] = sgn * (a0 - a1)
    else:
        for i in range(m):
            a, b, c = _local(model, i * h - t0, v, s, ta, tz)
            q[i] = q0 + a
            qd[i] = b
            qdd[i] = c
    first = int(math.ceil((t0 + t_end) / h)) - 1 if h > 0.0 else m
    for i in range(max(first, 0), m):
        if i * h - t0 >= t_end:
            q[i] = q0 + s
            qd[i] = 0.0
            qdd[i] = 0.0


# No fastmath: the order of the sum must not depend on alignment.
# Said explicitly: numba compiles a callee whose fastmath is unset with its caller's, and caches
# that build under the callee's name.
@numba.njit(cache=True, fastmath=False)
def _simpson_of_squares(a, h):
    """Composite Simpson's rule of a² over equal intervals h, len(a) odd.

    The sum runs in four fixed interleaved partial sums, so it is the same bit for bit however
    the array is aligned in memory (a vectorised reduction under fastmath is not).
    """
    m = a.shape[0]
    s0 = 0.0
    s1 = 0.0
    s2 = 0.0
    s3 = 0.0
    i = 1
    while i + 3 < m - 1:
        s0 += a[i] * a[i]
        s1 += a[i + 1] * a[i + 1]
        s2 += a[i + 2] * a[i + 2]
        s3 += a[i + 3] * a[i + 3]
        i += 4
    while i < m - 1:  # the rest, in order; odd i carry weight 4, even i weight 2
        if (i - 1) % 4 == 0:
            s0 += a[i] * a[i]
        elif (i - 1) % 4 == 1:
            s1 += a[i] * a[i]
        elif (i - 1) % 4 == 2:
            s2 += a[i] * a[i]
        else:
            s3 += a[i] * a[i]
        i += 1
    # partial sums 0 and 2 hold the odd samples (weight 4), 1 and 3 the even ones (weight 2)
    inner = 4.0 * (s0 + s2) + 2.0 * (s1 + s3)
    return (a[0] * a[0] + inner + a[m - 1] * a[m - 1]) * h / 3.0


#: The same compiled function under a public name, for the chain kernel (chain_kernel.py).
simpson_of_squares = _simpson_of_squares


def _entry_points(sources: str):
    """The kernel's compiled entry points as plain functions, each holding ``sources`` (the
    digest of the files it inlines) in its closure.

    numba hashes a function's closure into the key of its cache entry, so an edit to
    profile.py or dynamics.py selects a new entry instead of loading a stale kernel, and
    nothing needs deleting. Calls between entry points go through the module's compiled
    versions (``_abs_torque``, ``_golden_max``, ``cycle_end``).
    """

    def abs_torque(t, j, xp, qa, s, ta, tz, k, models, rows, terms):
        """|M_j| at time t, or with an uncertainty (rows, terms: see swarm) its worst case."""
        sources  # noqa: B018 (held in the closure: see _entry_points)
        d1, qd1, qdd1 = joint_at(models[0], t, xp[3], xp[0], ta[0], tz[0], s[0])
        d2, qd2, qdd2 = joint_at(models[1], t, xp[4], xp[1], ta[1], tz[1], s[1])
        d3, qd3, qdd3 = joint_at(models[2], t, xp[5], xp[2], ta[2], tz[2], s[2])
        q2 = qa[1] + d2
        q3 = qa[2] + d3
        s2, c2, s3, c3 = math.sin(q2), math.cos(q2), math.sin(q3), math.cos(q3)
        m = _torque(k, s2, c2, s3, c3, qd1, qd2, qd3, qdd1, qdd2, qdd3)
        if rows.shape[0] == 0 and terms.shape[1] == 0:
            return abs(m[j])
        qd = (qd1, qd2, qd3)[j]
        qdd = (qdd1, qdd2, qdd3)[j]
        spread = 0.0
        for r in range(rows.shape[0]):
            spread += abs(_torque(rows[r], s2, c2, s3, c3, qd1, qd2, qd3, qdd1, qdd2, qdd3)[j])
        return _worst(m[j], spread, qd, qdd, terms[0, j], terms[1, j], terms[2, j])

    def golden_max(lo, hi, j, xp, qa, s, ta, tz, k, models, rows, terms):
        sources  # noqa: B018 (held in the closure: see _entry_points)
        a = lo
        b = hi
        c = b - _INVPHI * (b - a)
        d = a + _INVPHI * (b - a)
        fc = _abs_torque(c, j, xp, qa, s, ta, tz, k, models, rows, terms)
        fd = _abs_torque(d, j, xp, qa, s, ta, tz, k, models, rows, terms)
        for _ in range(_GOLDEN_ITERS):
            if fc >= fd:
                b = d
                d = c
                fd = fc
                c = b - _INVPHI * (b - a)
                fc = _abs_torque(c, j, xp, qa, s, ta, tz, k, models, rows, terms)
            else:
                a = c
                c = d
                fc = fd
                d = a + _INVPHI * (b - a)
                fd = _abs_torque(d, j, xp, qa, s, ta, tz, k, models, rows, terms)
        if fc >= fd:
            return fc, c
        return fd, d

    def end_of_cycle(xp, s, ta, tz, models):
        """t_k of one particle [s]; inf if a joint that must move never starts."""
        sources  # noqa: B018 (held in the closure: see _entry_points)
        t_end = 0.0
        for j in range(3):
            if s[j] != 0.0:
                if xp[j] > 0.0:
                    t_end = max(t_end, xp[3 + j] + compiled_duration(models[j], abs(s[j]), xp[j], ta[j], tz[j]))
                else:
                    t_end = math.inf
        return t_end

    def swarm(x, qa, s, ta, tz, models, k, dt, horizon, refine_from,
              out_p, out_peak, out_tpeak, out_speak, rows, terms):
        """Fill the cost integrals and the peak torques of a swarm.

        With an uncertainty (rows or terms not empty) the peaks are those of the worst case of
        |M_i| over its box of plants (workcycle.optimizer.arm.uncertainty); the integrals are always
        the nominal plant's.

        Args:
          x: (n, 6) decision vectors (v [rad/s], t0 [s]).
          qa: (3,) joint angles at A [rad].  s: (3,) signed paths [rad].
          ta, tz: (n, 3) shape constants per particle and joint [s].
          models: (3,) int64 motion model ids (workcycle.optimizer.motion.profile).
          k: (8,) dynamics coefficients.
          dt: largest integration step [s].  horizon: latest time integrated [s].
          refine_from: (3,) refine sampled local maxima of |M_i| at or above this [N·m].
          out_p: (n, 3) ∫ M_i² dt [N²·m²·s].
          out_peak: (n, 3) max |M_i| over the continuous cycle [N·m] (exact where refined).
          out_tpeak: (n, 3) time of that maximum [s].
          out_speak: (n, 3) max |M_i| over the samples only [N·m].
          rows: (r, 8) coefficients of the box's half-widths, Δ_k·∂k/∂π_k ((0, 8): none).
          terms: (3, 3) the joint effects' half-widths b/2, f_c/2, a/2 by joint ((3, 0): none).
        """
        sources  # noqa: B018 (held in the closure: see _entry_points)
        n = x.shape[0]
        robust = rows.shape[0] > 0 or terms.shape[1] > 0
        for ip in numba.prange(n):
            xp = x[ip]
            tap = ta[ip]
            tzp = tz[ip]
            big_t = min(cycle_end(xp, s, tap, tzp, models), horizon)
            n_int = 2 * max(1, int(math.ceil(big_t / (2.0 * dt))))
            h = big_t / n_int
            m = n_int + 1
            buf = np.empty((9, m))
            for j in range(3):
                fill_joint(models[j], m, h, xp[3 + j], xp[j], tap[j], tzp[j], s[j], qa[j],
                      buf[3 * j], buf[3 * j + 1], buf[3 * j + 2])
            trig = np.empty((4, m))
            for i in range(m):
                trig[0, i] = math.sin(buf[3, i])
                trig[1, i] = math.cos(buf[3, i])
                trig[2, i] = math.sin(buf[6, i])
                trig[3, i] = math.cos(buf[6, i])
            mag = np.empty((3, m))
            for i in range(m):
                t1, t2, t3 = _torque(k, trig[0, i], trig[1, i], trig[2, i], trig[3, i],
                                     buf[1, i], buf[4, i], buf[7, i], buf[2, i], buf[5, i], buf[8, i])
                mag[0, i] = abs(t1)
                mag[1, i] = abs(t2)
                mag[2, i] = abs(t3)
            for j in range(3):
                out_p[ip, j] = _simpson_of_squares(mag[j], h)
            if robust:  # the worst case over the box at every sample, in place of |M_i|
                for i in range(m):
                    t1, t2, t3 = _torque(k, trig[0, i], trig[1, i], trig[2, i], trig[3, i],
                                         buf[1, i], buf[4, i], buf[7, i], buf[2, i], buf[5, i], buf[8, i])
                    spread = np.zeros(3)
                    for r in range(rows.shape[0]):
                        u1, u2, u3 = _torque(rows[r], trig[0, i], trig[1, i], trig[2, i], trig[3, i],
                                             buf[1, i], buf[4, i], buf[7, i], buf[2, i], buf[5, i], buf[8, i])
                        spread[0] += abs(u1)
                        spread[1] += abs(u2)
                        spread[2] += abs(u3)
                    for j, tj in enumerate((t1, t2, t3)):
                        mag[j, i] = _worst(tj, spread[j], buf[3 * j + 1, i], buf[3 * j + 2, i],
                                           terms[0, j], terms[1, j], terms[2, j])
            for j in range(3):
                pk = 0.0
                tpk = 0.0
                for i in range(m):
                    if mag[j, i] > pk:
                        pk = mag[j, i]
                        tpk = i * h
                out_speak[ip, j] = pk
                if pk >= refine_from[j] and h > 0.0:
                    for i in range(m):
                        a = mag[j, i]
                        if a < refine_from[j]:
                            continue
                        # the first sample of a plateau stands for the whole plateau
                        if i > 0 and mag[j, i - 1] >= a:
                            continue
                        if i < m - 1 and mag[j, i + 1] > a:
                            continue
                        lo = max(0.0, (i - 1) * h)
                        hi = min(big_t, (i + 1) * h)
                        val, tv = _golden_max(lo, hi, j, xp, qa, s, tap, tzp, k, models, rows, terms)
                        if val > pk:
                            pk = val
                            tpk = tv
                out_peak[ip, j] = pk
                out_tpeak[ip, j] = tpk

    return abs_torque, golden_max, end_of_cycle, swarm


_abs_fn, _golden_fn, _end_fn, _swarm_fn = _entry_points(SOURCES_DIGEST)
_abs_torque = numba.njit(cache=True, fastmath=FASTMATH)(_abs_fn)
_golden_max = numba.njit(cache=True, fastmath=FASTMATH)(_golden_fn)
cycle_end = numba.njit(cache=True, fastmath=FASTMATH)(_end_fn)
cycle_end.__doc__ = _end_fn.__doc__

# One build, threaded over particles, serves every swarm size. A second, single-threaded build
# would save about 0.02 ms for one particle, but the compiler vectorises the two differently,
# and a particle's f would then change in its last bit with the size of its batch.
evaluate_swarm = numba.njit(parallel=True, cache=True, fastmath=FASTMATH)(_swarm_fn)
evaluate_swarm.__doc__ = _swarm_fn.__doc__
