"""Compiled swarm evaluation for a serial chain of n hinges: the contract of
:func:`workcycle.optimizer.kernels.kernel.evaluate_swarm`, with the chain's recursive Newton-Euler torque
(:mod:`workcycle.optimizer.arm.chain_rnea`) in place of the 3R closed form.

Per particle the cycle [0, T] (T = min(t_k, horizon)) is sampled at N = 2·⌈T / (2·dt)⌉
intervals of h = T / N, a block of samples at a time, all in the passes' scratch: the joints'
profiles by the 3R kernel's own function (``fill_joint``, its start moved back to the block's
first sample), then sines and cosines once per joint and sample, then the passes, which the
compiler vectorises over the block. ∫τ_j² dt is Simpson's rule, and the sampled local maxima of
|τ_j| at or above ``refine_from[j]`` are refined by the 3R kernel's golden-section search, each
probe a one-sample block. A particle's results do not depend on the batch it is in (tested).

The arguments' writable or read-only flags are part of numba's signature: each combination
compiles once (~15 s, then cached). Problem passes a read-only q_start and models.
"""

from __future__ import annotations

import hashlib
import math
from pathlib import Path

import numba
import numpy as np

from workcycle.optimizer.arm import chain_rnea
from workcycle.optimizer.arm.chain_rnea import BLOCK, QD, QDD, Q, rnea_block, row, scratch, torque_row
from workcycle.optimizer.kernels import kernel
from workcycle.optimizer.kernels.kernel import FASTMATH, compiled_duration, fill_joint, joint_at, simpson_of_squares
from workcycle.optimizer.motion import profile

__all__ = ["SOURCES_DIGEST", "cycle_end", "evaluate_swarm"]

#: sha256 of the sources this kernel inlines or calls from other files (see kernel.py's
#: SOURCES_DIGEST): the profile, the 3R kernel's helpers and the compiled passes. The entry
#: points hold it in their closures, so that an edit there cannot load a stale cached kernel.
SOURCES_DIGEST = hashlib.sha256(b"".join(Path(m.__file__).read_bytes()
                                         for m in (profile, kernel, chain_rnea))).hexdigest()

# Golden-section iterations and ratio: the 3R kernel's (a 2·dt bracket shrinks to ~3e-13 s).
_GOLDEN_ITERS = 60
_INVPHI = (math.sqrt(5.0) - 1.0) / 2.0


def _entry_points(sources: str):
    """The compiled entry points as plain functions holding ``sources`` in their closures (see
    kernel._entry_points); calls between them go through the module's compiled versions."""

    def abs_torque(t, j, xp, qa, s, ta, tz, models, arrays, w):
        sources  # noqa: B018 (held in the closure: see _entry_points)
        rot, offset, moment, inertia, mass, _ = arrays
        n = qa.shape[0]
        for i in range(n):
            d, v, a = joint_at(models[i], t, xp[n + i], xp[i], ta[i], tz[i], s[i])
            w[row(i + 1, Q)] = qa[i] + d
            w[row(i + 1, QD)] = v
            w[row(i + 1, QDD)] = a
        rnea_block(w, n, 1, rot, offset, moment, inertia, mass)
        return abs(w[torque_row(j)])

    def golden_max(lo, hi, j, xp, qa, s, ta, tz, models, arrays, w):
        sources  # noqa: B018 (held in the closure: see _entry_points)
        a = lo
        b = hi
        c = b - _INVPHI * (b - a)
        d = a + _INVPHI * (b - a)
        fc = _abs_torque(c, j, xp, qa, s, ta, tz, models, arrays, w)
        fd = _abs_torque(d, j, xp, qa, s, ta, tz, models, arrays, w)
        for _ in range(_GOLDEN_ITERS):
            if fc >= fd:
                b = d
                d = c
                fd = fc
                c = b - _INVPHI * (b - a)
                fc = _abs_torque(c, j, xp, qa, s, ta, tz, models, arrays, w)
            else:
                a = c
                c = d
                fc = fd
                d = a + _INVPHI * (b - a)
                fd = _abs_torque(d, j, xp, qa, s, ta, tz, models, arrays, w)
        if fc >= fd:
            return fc, c
        return fd, d

    def end_of_cycle(xp, s, ta, tz, models):
        """t_k of one particle [s]: xp (2n,) its x, s (n,) paths, ta, tz (n,) its shape, models
        (n,); inf if a joint that must move never starts."""
        sources  # noqa: B018 (held in the closure: see _entry_points)
        n = s.shape[0]
        t_end = 0.0
        for j in range(n):
            if s[j] != 0.0:
                if xp[j] > 0.0:
                    t_end = max(t_end, xp[n + j] + compiled_duration(models[j], abs(s[j]), xp[j], ta[j], tz[j]))
                else:
                    t_end = math.inf
        return t_end

    def swarm(x, qa, s, ta, tz, models, arrays, dt, horizon, refine_from,
              out_p, out_peak, out_tpeak, out_speak):
        """Fill the cost integrals and the peak torques of a swarm of an n-joint chain.

        Args:
          x: (P, 2n) C-contiguous decision vectors (v1..vn [rad/s], t1..tn [s]).
          qa: (n,) joint angles at A [rad].  s: (n,) signed paths [rad].
          ta, tz: (P, n) shape constants per particle and joint [s].
          models: (n,) int64 motion model ids (workcycle.optimizer.motion.profile).
          arrays: the tuple of workcycle.optimizer.arm.chain.kernel_arrays(chain).
          dt: largest integration step [s].  horizon: latest time integrated [s].
          refine_from: (n,) refine sampled local maxima of |τ_j| at or above this [N·m].
          out_p: (P, n) ∫ τ_j² dt [N²·m²·s].
          out_peak: (P, n) max |τ_j| over the continuous cycle [N·m] (exact where refined).
          out_tpeak: (P, n) time of that maximum [s].
          out_speak: (P, n) max |τ_j| over the samples only [N·m].
        """
        sources  # noqa: B018 (held in the closure: see _entry_points)
        rot, offset, moment, inertia, mass, gravity = arrays
        n = qa.shape[0]
        for ip in numba.prange(x.shape[0]):
            xp = x[ip]
            tap = ta[ip]
            tzp = tz[ip]
            big_t = min(cycle_end(xp, s, tap, tzp, models), horizon)
            n_int = 2 * max(1, int(math.ceil(big_t / (2.0 * dt))))
            h = big_t / n_int
            m = n_int + 1
            w = scratch(n, gravity)
            mag = np.empty((n, m))
            for k0 in range(0, m, BLOCK):
                b = min(BLOCK, m - k0)
                for j in range(n):  # samples k0 + k: the profile with its start moved by -k0·h
                    rq = row(j + 1, Q)
                    rv = row(j + 1, QD)
                    ra = row(j + 1, QDD)
                    fill_joint(models[j], b, h, xp[n + j] - k0 * h, xp[j], tap[j], tzp[j], s[j], qa[j],
                               w[rq:rq + b], w[rv:rv + b], w[ra:ra + b])
                rnea_block(w, n, b, rot, offset, moment, inertia, mass)
                for j in range(n):
                    tau = w[torque_row(j):torque_row(j) + b]  # views: indices from 0, no wrap-around
                    mj = mag[j, k0:k0 + b]
                    for k in range(b):
                        mj[k] = abs(tau[k])
            for j in range(n):
                out_p[ip, j] = simpson_of_squares(mag[j], h)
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
                        val, tv = _golden_max(lo, hi, j, xp, qa, s, tap, tzp, models, arrays, w)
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

# One build, threaded over particles, for every swarm size (see kernel.evaluate_swarm).
evaluate_swarm = numba.njit(parallel=True, cache=True, fastmath=FASTMATH)(_swarm_fn)
evaluate_swarm.__doc__ = _swarm_fn.__doc__
