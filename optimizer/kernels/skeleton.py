"""The swarm kernel's skeleton, shared by every torque back end: the joints' profiles at the
samples, the cost quadrature, the continuous torque peaks and the cycle's end.

Per particle the cycle [0, T] (T = min(t_k, horizon)) is sampled on N = 2·⌈T / (2·dt)⌉ equal
intervals of h = T / N <= dt, and ∫ τ_j² dt is taken with composite Simpson's rule. Peaks of
|τ_j| are then made continuous: every sampled local maximum at or above ``refine_from[j]`` is
refined by a golden-section search over the two intervals around it, which converges to the
true maximum of the piecewise smooth, locally unimodal torque, kinks included.

The one variable part is the torque block, given by a back end (closed_form for the paper's 3R
arm, chain for any serial chain) as three compiled functions:

- ``workspace(plant, n)``: a particle's scratch (whatever its block and probe share);
- ``block(ws, xp, qa, s, ta, tz, models, plant, m, h)``: (cost, peak), two (n, m) arrays of
  |τ_j| at the samples i·h: the nominal plant's for the cost, and the one whose peaks count
  (the worst case over a box of plants, or the nominal one again);
- ``probe(t, j, xp, qa, s, ta, tz, models, plant, ws)``: that peak magnitude of joint j at time t.

:func:`specialise` binds a back end into the skeleton and compiles it. The plant is a tuple of
the back end's arrays (its coefficients, rows of a box, ...).
"""

from __future__ import annotations

import hashlib
import math
import types
from pathlib import Path

import numba

from workcycle.optimizer.motion import profile
from workcycle.optimizer.motion.profile import SCURVE, TRAPEZOID

__all__ = ["FASTMATH", "SOURCES", "compile_with", "compiled_duration", "digest", "fill_joint", "joint_at",
           "simpson_of_squares", "specialise", "worst"]

#: The floating-point freedoms the compiler may take: none. With fused multiply-adds and
#: reassociation allowed ({"nsz", "contract", "reassoc"} before), which products LLVM fuses
#: depends on the order of the IR it is handed, and that order on the process that compiles:
#: the same kernel compiled by the command line and by another program differed in the last
#: bit of a torque (and so of f), and a search's result changed with the process that filled
#: numba's cache. Under strict IEEE arithmetic every optimisation preserves each value, so the
#: bits are the source's, whoever compiles (tests/test_faults.py). The sample loops still
#: vectorise: they are elementwise; the sums are written in a fixed order.
FASTMATH = False
_jit = numba.njit(inline="always", cache=True, fastmath=FASTMATH)

#: The files the skeleton inlines (the profile, this one); a back end's digest covers them too.
SOURCES = (profile.__file__, __file__)

# A sample this close to a joint's end [s] is its end: the cycle's last sample, i·h at i = m - 1,
# is t_k to round-off only, and may fall an ulp short of the slowest joint's end, where a
# trapezoid's acceleration still jumps (round-off of i·h - t0 at t up to the 20 s horizon).
_END_ROUNDING = 1e-12
# Golden-section iterations: shrink a 2·dt bracket by 0.618⁶⁰ ≈ 3e-13, far below 1e-12 s.
_GOLDEN_ITERS = 60
_INVPHI = (math.sqrt(5.0) - 1.0) / 2.0


def compile_with(fn, **deps):
    """Compile a NumPy-path function for scalars (inlined where called), its calls bound to
    compiled versions ``deps``, so that the kernel and the NumPy code cannot drift apart."""
    g = dict(fn.__globals__)
    g.update(deps)
    return _jit(types.FunctionType(fn.__code__, g, fn.__name__, fn.__defaults__))


compiled_duration = compile_with(profile.duration)
_phase = compile_with(profile.phase)
_trapezoid = compile_with(profile.trapezoid_phase)
_local = compile_with(profile.local_motion, phase=_phase, trapezoid_phase=_trapezoid, duration=compiled_duration)


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def worst(tau, spread, qd, qdd, b, f, a):
    """The worst |τ| over a box (workcycle.optimizer.arm.uncertainty): tau at the box's centre
    before the joint effects, spread the payload's and links' Σ|Δ·∂τ/∂π|, and b, f, a the
    joint effects' half-widths (at rest, the static friction adds its whole bound 2f)."""
    sgn = 1.0 if qd > 0.0 else (-1.0 if qd < 0.0 else 0.0)
    fric = f if qd != 0.0 else 2.0 * f
    return abs(tau + b * qd + f * sgn + a * qdd) + spread + b * abs(qd) + fric + a * abs(qdd)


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
    first = int(math.ceil((t0 + t_end - _END_ROUNDING) / h)) - 1 if h > 0.0 else m
    for i in range(max(first, 0), m):
        if i * h - t0 >= t_end - _END_ROUNDING:
            q[i] = q0 + s
            qd[i] = 0.0
            qdd[i] = 0.0


@numba.njit(cache=True)  # no fastmath: the order of the sum must not depend on alignment
def simpson_of_squares(a, h):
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


def _templates(sources: str):
    """The skeleton's entry points as plain functions. Their globals ``_workspace``, ``_block``,
    ``_probe``, ``_golden_max`` and ``cycle_end`` are bound by :func:`specialise`; each holds
    ``sources`` (the back end's digest) in its closure, which numba hashes into the key of its
    cache entry, so that a back end's edit selects a new entry, and two back ends never share one.
    """

    def golden_max(lo, hi, j, xp, qa, s, ta, tz, models, plant, ws):
        """The largest probe of joint j on [lo, hi] and its time, by golden-section search."""
        sources  # noqa: B018 (held in the closure: see _templates)
        a = lo
        b = hi
        c = b - _INVPHI * (b - a)
        d = a + _INVPHI * (b - a)
        fc = _probe(c, j, xp, qa, s, ta, tz, models, plant, ws)  # noqa: F821 (bound by specialise)
        fd = _probe(d, j, xp, qa, s, ta, tz, models, plant, ws)  # noqa: F821
        for _ in range(_GOLDEN_ITERS):
            if fc >= fd:
                b = d
                d = c
                fd = fc
                c = b - _INVPHI * (b - a)
                fc = _probe(c, j, xp, qa, s, ta, tz, models, plant, ws)  # noqa: F821
            else:
                a = c
                c = d
                fc = fd
                d = a + _INVPHI * (b - a)
                fd = _probe(d, j, xp, qa, s, ta, tz, models, plant, ws)  # noqa: F821
        if fc >= fd:
            return fc, c
        return fd, d

    def end_of_cycle(xp, s, ta, tz, models):
        """t_k of one particle [s]: xp (2n,) its x, s (n,) paths, ta, tz (n,) its shape, models
        (n,); inf if a joint that must move never starts."""
        sources  # noqa: B018 (held in the closure: see _templates)
        n = s.shape[0]
        t_end = 0.0
        for j in range(n):
            if s[j] != 0.0:
                if xp[j] > 0.0:
                    t_end = max(t_end, xp[n + j] + compiled_duration(models[j], abs(s[j]), xp[j], ta[j], tz[j]))
                else:
                    t_end = math.inf
        return t_end

    def swarm(x, qa, s, ta, tz, models, plant, dt, horizon, refine_from, out_p, out_peak, out_tpeak, out_speak):
        """Fill the cost integrals and the peak torques of a swarm of P cycles of an n-joint arm.

        With a box of plants (in the plant, see the back end) the peaks are those of the worst
        case of |τ_j| over the box (workcycle.optimizer.arm.uncertainty); the integrals are always
        the nominal plant's.

        Args:
          x: (P, 2n) C-contiguous decision vectors (v1..vn [rad/s], t1..tn [s]).
          qa: (n,) joint angles at A [rad].  s: (n,) signed paths [rad].
          ta, tz: (P, n) shape constants per particle and joint [s].
          models: (n,) int64 motion model ids (workcycle.optimizer.motion.profile).
          plant: the back end's tuple of arrays.
          dt: largest integration step [s].  horizon: latest time integrated [s].
          refine_from: (n,) refine sampled local maxima of |τ_j| at or above this [N·m].
          out_p: (P, n) ∫ τ_j² dt [N²·m²·s].
          out_peak: (P, n) max |τ_j| over the continuous cycle [N·m] (exact where refined).
          out_tpeak: (P, n) time of that maximum [s].
          out_speak: (P, n) max |τ_j| over the samples only [N·m].
        """
        sources  # noqa: B018 (held in the closure: see _templates)
        n = qa.shape[0]
        for ip in numba.prange(x.shape[0]):
            xp = x[ip]
            tap = ta[ip]
            tzp = tz[ip]
            big_t = min(cycle_end(xp, s, tap, tzp, models), horizon)  # noqa: F821 (bound by specialise)
            n_int = 2 * max(1, int(math.ceil(big_t / (2.0 * dt))))
            h = big_t / n_int
            m = n_int + 1
            ws = _workspace(plant, n)  # noqa: F821
            cost, mag = _block(ws, xp, qa, s, tap, tzp, models, plant, m, h)  # noqa: F821
            for j in range(n):
                out_p[ip, j] = simpson_of_squares(cost[j], h)
            for j in range(n):
                mj = mag[j]
                pk = 0.0
                tpk = 0.0
                for i in range(m):
                    if mj[i] > pk:
                        pk = mj[i]
                        tpk = i * h
                out_speak[ip, j] = pk
                if pk >= refine_from[j] and h > 0.0:
                    for i in range(m):
                        a = mj[i]
                        if a < refine_from[j]:
                            continue
                        # the first sample of a plateau stands for the whole plateau
                        if i > 0 and mj[i - 1] >= a:
                            continue
                        if i < m - 1 and mj[i + 1] > a:
                            continue
                        lo = max(0.0, (i - 1) * h)
                        hi = min(big_t, (i + 1) * h)
                        val, tv = _golden_max(lo, hi, j, xp, qa, s, tap, tzp, models, plant, ws)  # noqa: F821
                        if val > pk:
                            pk = val
                            tpk = tv
                out_peak[ip, j] = pk
                out_tpeak[ip, j] = tpk

    return golden_max, end_of_cycle, swarm


def digest(*files) -> str:
    """sha256 of the skeleton's and a back end's source files, for the entry points' closures.

    numba keys a cache entry on the compiled function's own file, bytecode and closure, not on
    what it inlines from elsewhere; with this digest in their closures, an edit to any of those
    files cannot load a stale kernel, and nothing needs deleting.
    """
    return hashlib.sha256(b"".join(Path(f).read_bytes() for f in (*SOURCES, *files))).hexdigest()


def specialise(workspace, block, probe, sources: str) -> types.SimpleNamespace:
    """The skeleton compiled around one back end's torque block (see the module's docstring).

    Args:
      workspace, block, probe: the back end's compiled functions (block inlined: njit(inline=
        "always")); probe is called from the golden-section search.
      sources: the back end's :func:`digest`.
    Returns:
      A namespace of the entry points: ``evaluate_swarm`` (threaded over particles), ``cycle_end``
      and ``golden_max``.
    """
    golden_fn, end_fn, swarm_fn = _templates(sources)
    g = dict(globals())
    g.update(_workspace=workspace, _block=block, _probe=probe)

    def bind(fn):
        return types.FunctionType(fn.__code__, g, fn.__name__, fn.__defaults__, fn.__closure__)

    golden_max = numba.njit(cache=True, fastmath=FASTMATH)(bind(golden_fn))
    cycle_end = numba.njit(cache=True, fastmath=FASTMATH)(bind(end_fn))
    g.update(_golden_max=golden_max, cycle_end=cycle_end)
    # One build, threaded over particles, serves every swarm size. A second, single-threaded
    # build would save about 0.02 ms for one particle, but the compiler vectorises the two
    # differently, and a particle's f would then change in its last bit with the size of its batch.
    evaluate_swarm = numba.njit(parallel=True, cache=True, fastmath=FASTMATH)(bind(swarm_fn))
    cycle_end.__doc__ = end_fn.__doc__
    evaluate_swarm.__doc__ = swarm_fn.__doc__
    return types.SimpleNamespace(evaluate_swarm=evaluate_swarm, cycle_end=cycle_end, golden_max=golden_max)
