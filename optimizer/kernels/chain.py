"""The torque block of a serial chain of n hinges, and the swarm kernel built on it
(:mod:`workcycle.optimizer.kernels.skeleton`): the chain's recursive Newton-Euler passes
(:mod:`workcycle.optimizer.arm.chain_rnea`) in place of the 3R closed form.

The samples are computed a block of :data:`~workcycle.optimizer.arm.chain_rnea.BLOCK` at a time,
all in the passes' scratch (the particle's workspace): the joints' profiles (the skeleton's
``fill_joint``, its start moved back to the block's first sample), then the passes, which the
compiler vectorises over the block. Each golden-section probe is a one-sample block. A
particle's results do not depend on the batch it is in (tested).

The plant is the tuple of :func:`workcycle.optimizer.arm.chain.kernel_arrays` (rot, offset,
moment, inertia, mass, gravity), then a box's rows (workcycle.optimizer.arm.uncertainty): moment
(r, n, 3), inertia (r, n, 6) and mass (r, n) of each row's chain, whose torque is Δ_k·∂τ/∂π_k
(the payload's and each link's: the torque is linear in them), terms (3, n), the box's joint
effects' half-widths b/2, f_c/2, a/2 ((3, 0): none), and effects (3, n), the chain's own joint
effects, damping, frictionloss and armature (:func:`workcycle.optimizer.arm.chain.effect_arrays`;
(3, 0): none). The torque is the passes' plus armature·q̈ + damping·q̇ + frictionloss·sign(q̇),
summed in that order as :func:`workcycle.optimizer.arm.chain.inverse_dynamics` does; at rest
(|q̇| <= REST_SPEED) the sign is 0 and a peak adds the whole static friction. With a box, the
peaks are those of the worst case over it, by the rows' extra passes; the cost is always the
nominal plant's. The arguments'
writable or read-only flags are part of numba's signature: each combination compiles once
(~15 s, then cached). Problem passes a read-only q_start and models.
"""

from __future__ import annotations

import numba
import numpy as np

from workcycle.optimizer.arm import chain as arm_chain
from workcycle.optimizer.arm import chain_rnea
from workcycle.optimizer.arm.chain import REST_SPEED
from workcycle.optimizer.arm.chain_rnea import BLOCK, QD, QDD, Q, rnea_block, row, scratch, torque_row
from workcycle.optimizer.kernels import skeleton
from workcycle.optimizer.kernels.skeleton import FASTMATH, fill_joint, joint_at, worst

__all__ = ["ENTRY_POINTS", "SOURCES_DIGEST", "cycle_end", "evaluate_swarm"]

#: sha256 of the files the kernel inlines or calls (the skeleton's, the passes, the chain's
#: REST_SPEED, this one).
SOURCES_DIGEST = skeleton.digest(chain_rnea.__file__, arm_chain.__file__, __file__)


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def _workspace(plant, n):
    """The passes' scratch, shared by the block and the probes."""
    return scratch(n, plant[5])


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def _add_effects(tau, qd, qdd, effects, j):
    """The joint effects of joint j added to its torques tau (b,) at velocities qd and
    accelerations qdd (b,), in place."""
    b, f, a = effects[0, j], effects[1, j], effects[2, j]
    for k in range(tau.shape[0]):
        v = qd[k]
        sgn = 1.0 if v > REST_SPEED else (-1.0 if v < -REST_SPEED else 0.0)
        tau[k] = tau[k] + a * qdd[k] + b * v + f * sgn


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def _bound(tau0, spread, qd, qdd, terms, effects, j):
    """The largest |τ_j| of a sample: with a box, its worst case (the skeleton's ``worst``); at
    rest, plus the chain's whole static friction."""
    if terms.shape[1] > 0:
        out = worst(tau0, spread, qd, qdd, terms[0, j], terms[1, j], terms[2, j])
    else:
        out = abs(tau0) + spread
    if effects.shape[1] > 0 and abs(qd) <= REST_SPEED:
        out += effects[1, j]
    return out


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def _block(ws, xp, qa, s, ta, tz, models, plant, m, h):
    """(cost, peak): (n, m) |τ_j| at the samples i·h and, with a box, its worst case (else the
    same array)."""
    rot, offset, moment, inertia, mass, _, row_moment, row_inertia, row_mass, terms, effects = plant
    n = qa.shape[0]
    robust = row_mass.shape[0] > 0 or terms.shape[1] > 0 or effects.shape[1] > 0
    mag = np.empty((n, m))
    peak = np.empty((n, m)) if robust else mag
    tau0 = np.empty((n, BLOCK))
    spread = np.empty((n, BLOCK))
    for k0 in range(0, m, BLOCK):
        b = min(BLOCK, m - k0)
        for j in range(n):  # samples k0 + k: the profile with its start moved by -k0·h
            rq = row(j + 1, Q)
            rv = row(j + 1, QD)
            ra = row(j + 1, QDD)
            fill_joint(models[j], b, h, xp[n + j] - k0 * h, xp[j], ta[j], tz[j], s[j], qa[j],
                       ws[rq:rq + b], ws[rv:rv + b], ws[ra:ra + b])
        rnea_block(ws, n, b, rot, offset, moment, inertia, mass)
        if effects.shape[1] > 0:
            for j in range(n):
                _add_effects(ws[torque_row(j):torque_row(j) + b], ws[row(j + 1, QD):row(j + 1, QD) + b],
                             ws[row(j + 1, QDD):row(j + 1, QDD) + b], effects, j)
        for j in range(n):
            tau = ws[torque_row(j):torque_row(j) + b]  # views: indices from 0, no wrap-around
            mj = mag[j, k0:k0 + b]
            for k in range(b):
                mj[k] = abs(tau[k])
        if robust:
            for j in range(n):
                tau = ws[torque_row(j):torque_row(j) + b]
                for k in range(b):
                    tau0[j, k] = tau[k]
                    spread[j, k] = 0.0
            for r in range(row_mass.shape[0]):
                rnea_block(ws, n, b, rot, offset, row_moment[r], row_inertia[r], row_mass[r])
                for j in range(n):
                    tau = ws[torque_row(j):torque_row(j) + b]
                    for k in range(b):
                        spread[j, k] += abs(tau[k])
            for j in range(n):
                for k in range(b):
                    peak[j, k0 + k] = _bound(tau0[j, k], spread[j, k], ws[row(j + 1, QD) + k],
                                             ws[row(j + 1, QDD) + k], terms, effects, j)
    return mag, peak


def _probe_fn(sources):
    def probe(t, j, xp, qa, s, ta, tz, models, plant, ws):
        """|τ_j| at time t, or with a box its worst case: one-sample blocks in the scratch ws."""
        sources  # noqa: B018 (held in the closure: see skeleton._templates)
        rot, offset, moment, inertia, mass, _, row_moment, row_inertia, row_mass, terms, effects = plant
        n = qa.shape[0]
        for i in range(n):
            d, v, a = joint_at(models[i], t, xp[n + i], xp[i], ta[i], tz[i], s[i])
            ws[row(i + 1, Q)] = qa[i] + d
            ws[row(i + 1, QD)] = v
            ws[row(i + 1, QDD)] = a
        rnea_block(ws, n, 1, rot, offset, moment, inertia, mass)
        if effects.shape[1] > 0:
            _add_effects(ws[torque_row(j):torque_row(j) + 1], ws[row(j + 1, QD):row(j + 1, QD) + 1],
                         ws[row(j + 1, QDD):row(j + 1, QDD) + 1], effects, j)
        tau = ws[torque_row(j)]
        if row_mass.shape[0] == 0 and terms.shape[1] == 0 and effects.shape[1] == 0:
            return abs(tau)
        spread = 0.0
        for r in range(row_mass.shape[0]):
            rnea_block(ws, n, 1, rot, offset, row_moment[r], row_inertia[r], row_mass[r])
            spread += abs(ws[torque_row(j)])
        return _bound(tau, spread, ws[row(j + 1, QD)], ws[row(j + 1, QDD)], terms, effects, j)
    return probe


_probe = numba.njit(cache=True, fastmath=FASTMATH)(_probe_fn(SOURCES_DIGEST))
_kernel = skeleton.specialise(_workspace, _block, _probe, SOURCES_DIGEST)
#: See skeleton._templates' swarm; plant = (*chain.kernel_arrays(chain), *rows, terms, effects) (see above).
evaluate_swarm = _kernel.evaluate_swarm
cycle_end = _kernel.cycle_end
#: Every compiled function that is not inlined; each holds SOURCES_DIGEST in its closure.
ENTRY_POINTS = (_probe, _kernel.golden_max, cycle_end, evaluate_swarm)
