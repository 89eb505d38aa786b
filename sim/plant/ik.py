"""Inverse kinematics of a site's position: damped least squares on MuJoCo's site Jacobian.

:func:`solve_point` finds joint angles that put a site at a point, starting from a configuration
the user gives (``near``): the solver moves the joints as little as it can, so ``near`` picks the
branch (elbow up or down, shoulder left or right). Each iteration is a Levenberg-Marquardt step

    Δq = Jᵀ (J Jᵀ + λ² I)⁻¹ e,    e = point - site(q),  J = ∂site/∂q (3×n, ``mj_jacSite``),

with λ lowered after a step that brings the site closer (towards Gauss-Newton, which converges
quadratically) and raised after one that does not (towards a short gradient step, safe near a
singularity). A limited joint stays in its range: a joint at a bound that the step would push
further is held there and the step is solved for the others. The solve stops when the site is
within RESIDUAL_TOL of the point, or raises
:class:`~workcycle.optimizer.arm.kinematics.UnreachableError` (naming the residual and the nearest
point reached) when it can get no closer or runs out of iterations.
"""

from __future__ import annotations

import mujoco
import numpy as np

from workcycle.optimizer.arm.kinematics import UnreachableError
from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.base.values import fmt_numbers

__all__ = ["MAX_ITERATIONS", "RESIDUAL_TOL", "solve_point"]

#: Position residual at which the solve has converged [m]. Round-off in a site position of an
#: arm ~1 m long is ~1e-16 m; 1e-10 m is far above it (reachable in a few Gauss-Newton steps) and
#: far below anything a task can tell apart (the joint angles are then right to ~1e-10 rad).
RESIDUAL_TOL = 1e-10

#: Most iterations of one solve. A reachable point away from singularities takes ~5-20; the
#: bound only stops a solve that cannot converge (a point out of reach, a stalled limit).
MAX_ITERATIONS = 500

#: Starting damping λ [m] (J is in m/rad), and its range: λ/10 after a step that helps, 10·λ
#: after one that does not. At LAMBDA_MIN the step is Gauss-Newton to round-off; at LAMBDA_MAX
#: the step is shorter than ~1e-16 rad for any residual the arm could have, so no step can help.
LAMBDA_START = 1e-2
LAMBDA_MIN = 1e-12
LAMBDA_MAX = 1e8

#: Largest change of any joint in one step [rad]: keeps a far-off start from jumping branches.
MAX_STEP = 0.5


def _dof_indices(model: mujoco.MjModel, qpos_index, field: str) -> tuple[np.ndarray, np.ndarray]:
    """(qpos addresses, dof addresses) of the joints solved for: all of a model whose joints are
    all 1-dof (qpos_index None), else those whose qpos addresses are given."""
    one_dof = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
    by_qpos = {int(model.jnt_qposadr[j]): j for j in range(model.njnt) if int(model.jnt_type[j]) in one_dof}
    if qpos_index is None:
        if len(by_qpos) != model.njnt or model.nq != model.nv:
            raise InputError(field, "the model has joints with more than one degree of freedom: give qpos_index")
        qpos = np.array(sorted(by_qpos), dtype=int)
    else:
        qpos = np.asarray(qpos_index, dtype=int).reshape(-1)
        bad = [int(i) for i in qpos if int(i) not in by_qpos]
        if bad or len(set(qpos.tolist())) != qpos.size or qpos.size == 0:
            raise InputError(field, f"qpos_index must name distinct hinge or slide joints' qpos addresses, "
                             f"got {qpos.tolist()}")
    joints = np.array([by_qpos[int(i)] for i in qpos], dtype=int)
    return qpos, joints


def solve_point(model: mujoco.MjModel, site: str, point, near, *, field: str, qpos_index=None) -> np.ndarray:
    """Joint angles that put a site at a point, on the branch of a starting configuration.

    Args:
      model: a compiled MuJoCo model (its data is not touched: the solve has its own MjData).
      site: the site's name.
      point: (3,) target position of the site in the world frame [m].
      near: (n,) starting joint angles [rad] (clamped to the joints' ranges): picks the branch.
      field: how error messages name the point (a scenario field, e.g. "task.start").
      qpos_index: (n,) qpos addresses of the joints solved for; None: every joint of the model
        (all of them hinges or slides). The other joints stay at ``model.qpos0``.
    Returns:
      (n,) joint angles [rad] with the site within RESIDUAL_TOL of the point, limited joints
      within their ranges.
    Raises:
      InputError: ``field``, for a missing site or a point or near of the wrong shape.
      UnreachableError: ``field``, when the site cannot be brought within RESIDUAL_TOL of the
        point from near; the message gives the residual and the nearest point reached.
    """
    try:
        sid = model.site(site).id
    except KeyError:
        raise InputError(field, f"site {site!r} is missing from the model") from None
    target = np.asarray(point, dtype=float)
    if target.shape != (3,) or not np.all(np.isfinite(target)):
        raise InputError(field, f"expected 3 finite coordinates [m], got {np.asarray(point).tolist()!r}")
    qadr, joints = _dof_indices(model, qpos_index, field)
    dofs = np.asarray(model.jnt_dofadr[joints], dtype=int)
    n = joints.size
    q = np.asarray(near, dtype=float)
    if q.shape != (n,) or not np.all(np.isfinite(q)):
        raise InputError(field, f"near: expected {n} finite joint angles [rad], got {np.asarray(near).tolist()!r}")
    limited = model.jnt_limited[joints].astype(bool)
    lo = np.where(limited, model.jnt_range[joints, 0], -np.inf)
    hi = np.where(limited, model.jnt_range[joints, 1], np.inf)
    q = np.clip(q, lo, hi)

    data = mujoco.MjData(model)
    data.qpos[:] = model.qpos0
    jacp = np.zeros((3, model.nv))

    def site_at(qs: np.ndarray) -> np.ndarray:
        data.qpos[qadr] = qs
        mujoco.mj_kinematics(model, data)
        return data.site_xpos[sid].copy()

    e = target - site_at(q)
    r = float(np.linalg.norm(e))
    lam = LAMBDA_START
    for _ in range(MAX_ITERATIONS):
        if r < RESIDUAL_TOL:
            return q
        mujoco.mj_comPos(model, data)  # the Jacobian needs the com-based frames at the current q
        mujoco.mj_jacSite(model, data, jacp, None, sid)
        jac = jacp[:, dofs]
        dq = _step(jac, e, lam, q, lo, hi)
        big = np.max(np.abs(dq))
        if big > MAX_STEP:
            dq *= MAX_STEP / big
        trial = np.clip(q + dq, lo, hi)
        e_trial = target - site_at(trial)
        r_trial = float(np.linalg.norm(e_trial))
        if r_trial < r:
            q, e, r = trial, e_trial, r_trial
            lam = max(lam / 10.0, LAMBDA_MIN)
        else:
            site_at(q)  # back to the current pose for the next Jacobian
            lam *= 10.0
            if lam > LAMBDA_MAX:
                break
    if r < RESIDUAL_TOL:
        return q
    reached = site_at(q)
    raise UnreachableError(field, f"{fmt_numbers(target)} m is out of reach of site {site!r} from near = "
                           f"{fmt_numbers(near)} rad: the nearest point reached is {fmt_numbers(reached)} m, "
                           f"residual {r:.3g} m (tolerance {RESIDUAL_TOL:g} m); if the point is in the "
                           "workspace, another near may reach it")


def _step(jac: np.ndarray, e: np.ndarray, lam: float, q: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The damped least-squares step Jᵀ(JJᵀ + λ²I)⁻¹e, solved again without the joints it would
    push past a bound they sit at, until it pushes none (at most n solves)."""
    free = np.ones(q.size, dtype=bool)
    dq = np.zeros(q.size)
    for _ in range(q.size):
        jf = jac[:, free]
        dq[:] = 0.0
        dq[free] = jf.T @ np.linalg.solve(jf @ jf.T + lam * lam * np.eye(3), e)
        blocked = free & (((q <= lo) & (dq < 0)) | ((q >= hi) & (dq > 0)))
        if not blocked.any():
            break
        free &= ~blocked
        if not free.any():
            dq[:] = 0.0
            break
    return dq
