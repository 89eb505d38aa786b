"""The torque block of the paper's 3R arm in closed form, and the swarm kernel built on it
(:mod:`workcycle.optimizer.kernels.skeleton`).

The block compiles the very functions the NumPy code uses (``dynamics.torque_from_trig``, and
the profile through the skeleton), so the two paths cannot drift apart; tests compare them. The
samples are computed one array pass at a time (profile, trigonometry, torque) so that the
compiler can vectorise them.

The plant is ``(k, rows, terms)``: k (8,) the dynamics coefficients; rows (r, 8) the
coefficients of a box's half-widths, Δ_k·∂k/∂π_k ((0, 8): none); terms (3, 3) the joint
effects' half-widths b/2, f_c/2, a/2 by joint ((3, 0): none). With a box, the peaks are those
of the worst case over it; the cost is always the nominal plant's.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from workcycle.optimizer.arm import dynamics
from workcycle.optimizer.kernels import skeleton
from workcycle.optimizer.kernels.skeleton import FASTMATH, compile_with, fill_joint, joint_at
from workcycle.optimizer.kernels.skeleton import worst as _worst

__all__ = ["ENTRY_POINTS", "SOURCES_DIGEST", "cycle_end", "evaluate_swarm"]

#: sha256 of the files the kernel inlines (the skeleton's, dynamics.py and this one).
SOURCES_DIGEST = skeleton.digest(dynamics.__file__, __file__)

_torque = compile_with(dynamics.torque_from_trig)


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def _workspace(plant, n):
    """The 3R block shares nothing with its probe."""
    return np.empty(0)


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def _block(ws, xp, qa, s, ta, tz, models, plant, m, h):
    """(cost, peak): (3, m) |M_j| of the nominal plant and, with a box, its worst case (else the
    same array) at the samples i·h."""
    k, rows, terms = plant
    buf = np.empty((9, m))
    for j in range(3):
        fill_joint(models[j], m, h, xp[3 + j], xp[j], ta[j], tz[j], s[j], qa[j],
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
    if rows.shape[0] == 0 and terms.shape[1] == 0:
        return mag, mag
    worst = np.empty((3, m))  # the worst case over the box at every sample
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
            worst[j, i] = _worst(tj, spread[j], buf[3 * j + 1, i], buf[3 * j + 2, i],
                                 terms[0, j], terms[1, j], terms[2, j])
    return mag, worst


def _probe_fn(sources):
    def probe(t, j, xp, qa, s, ta, tz, models, plant, ws):
        """|M_j| at time t, or with a box its worst case."""
        sources  # noqa: B018 (held in the closure: see skeleton._templates)
        k, rows, terms = plant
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
    return probe


_probe = numba.njit(cache=True, fastmath=FASTMATH)(_probe_fn(SOURCES_DIGEST))
_kernel = skeleton.specialise(_workspace, _block, _probe, SOURCES_DIGEST)
#: See skeleton._templates' swarm; plant = (k, rows, terms).
evaluate_swarm = _kernel.evaluate_swarm
cycle_end = _kernel.cycle_end
#: Every compiled function that is not inlined; each holds SOURCES_DIGEST in its closure.
ENTRY_POINTS = (_probe, _kernel.golden_max, cycle_end, evaluate_swarm)
