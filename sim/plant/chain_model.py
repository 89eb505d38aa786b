"""The plain description of a serial chain (:class:`workcycle.optimizer.arm.chain.Chain`) read from a
compiled MuJoCo model by name.

:func:`chain_joints` walks from a site's body up to the world by ``model.body_parentid`` and
checks the structure: every joint of the model is a hinge, every body on that path with a joint
is one link of the chain and has exactly one, and no other body has a joint.
:func:`chain_from_model` reads the description of that chain.
A body without a joint is welded to the nearest moving body above it:
- above the first joint (a fixed base): its offset folds into the first link's pos/quat;
- between two joints: its offset folds into the next link's pos/quat and its mass, centre of
  mass and inertia into the link above it;
- below the last joint (a flange, a tool, the paper arm's ``payload`` body): its mass and
  inertia fold into the last link, and the site's position is expressed in the last link's frame.
Fixed bodies off the path that hang from a link fold in the same way; a body with a joint off the
path (a branch) is refused. A joint's reference angle (``ref``, MuJoCo's ``qpos0``) folds into
its body's pos/quat, so that the chain's q is MuJoCo's qpos.

Not part of the description, so not read: armature, damping, friction, joint limits, contacts,
actuators. For a model with any of these, MuJoCo's ``mj_inverse`` differs from the chain's.
"""

from __future__ import annotations

import mujoco
import numpy as np

from workcycle.optimizer.arm.chain import Chain, quat_to_matrix
from workcycle.optimizer.base.errors import InputError

__all__ = ["chain_from_model", "chain_joints"]


def _mul_quat(a, b) -> np.ndarray:
    """The Hamilton product a ⊗ b of (w, x, y, z) quaternions: rotate by b, then by a."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw])


def _compose(pose_a, pose_b):
    """Pose b (pos, quat in frame a) composed onto pose a (in its parent): b in a's parent."""
    pa, qa = pose_a
    pb, qb = pose_b
    return pa + quat_to_matrix(qa) @ pb, _mul_quat(qa, qb)


def _add_inertia(acc, m, c, inertia):
    """Add a body (mass m, centre of mass c, inertia about c, all in one frame) to acc, the
    running (mass, first moment, inertia about the frame's origin)."""
    m_acc, mc_acc, i_acc = acc
    return (m_acc + m, mc_acc + m * c, i_acc + inertia + m * (c @ c * np.eye(3) - np.outer(c, c)))


def _kind(value) -> str:
    """A MuJoCo enum value in words: mjJNT_SLIDE is "SLIDE"."""
    return value.name.split("_", 1)[-1]


def _namer(model: mujoco.MjModel, source: str):
    def err(element: str, reason: str) -> InputError:
        return InputError(f"{source}: {element}", reason)

    def body_name(b: int) -> str:
        return model.body(b).name or f"#{b}"

    def joint_name(j: int) -> str:
        return model.joint(j).name or f"#{j}"

    return err, body_name, joint_name


def chain_joints(model: mujoco.MjModel, site: str, *, source: str = "robot.mjcf") -> tuple[int, ...]:
    """The ids of the joints from the world to a site, base first, once the model is checked to be
    a serial chain of hinges ending at that site.

    Checks, in order: the site exists; every joint of the model is a hinge (a free, ball or slide
    joint anywhere is refused by name); every body between the world and the site with a joint
    has exactly one; no body off that path has a joint (a branch, or a joint below the site); the
    model has no degree of freedom beyond the chain's.

    Raises:
      InputError: "<source>: site 's'", "<source>: joint 'x'" or "<source>: body 'b'" (the element
        at fault) and the reason, e.g. "must be a hinge, got SLIDE".
    """
    err, body_name, joint_name = _namer(model, source)
    try:
        sid = model.site(site).id
    except KeyError:
        raise err(f"site {site!r}", "missing from the model") from None
    for j in range(model.njnt):
        if model.jnt_type[j] != mujoco.mjtJoint.mjJNT_HINGE:
            raise err(f"joint {joint_name(j)!r}", f"must be a hinge, got {_kind(mujoco.mjtJoint(model.jnt_type[j]))}")
    # The path from the world down to the site's body.
    path = []
    b = int(model.site_bodyid[sid])
    while b != 0:
        path.append(b)
        b = int(model.body_parentid[b])
    path.reverse()
    moving = [b for b in path if model.body_jntnum[b] > 0]
    if not moving:
        raise err(f"site {site!r}", "no joint between it and the world")
    for b in moving:
        if model.body_jntnum[b] != 1:
            names = ", ".join(repr(joint_name(j)) for j in range(model.body_jntadr[b],
                                                                    model.body_jntadr[b] + model.body_jntnum[b]))
            raise err(f"body {body_name(b)!r}", f"must have exactly one hinge joint, has {names}")
    on_chain = set(moving)
    for b in range(1, model.nbody):
        if model.body_jntnum[b] > 0 and b not in on_chain:
            j = int(model.body_jntadr[b])
            raise err(f"joint {joint_name(j)!r}", f"in body {body_name(b)!r}, which is not on the chain from "
                      f"the world to site {site!r} (a branch, or below the site)")
    if model.njnt != len(moving) or model.nv != len(moving) or model.nq != len(moving):
        raise err("model", f"expected {len(moving)} degrees of freedom (the chain's), got {model.nv}")
    return tuple(int(model.body_jntadr[b]) for b in moving)


def chain_from_model(model: mujoco.MjModel, site: str, *, source: str = "robot.mjcf") -> Chain:
    """The chain from the world to a site, as the optimizer's plain description.

    Args:
      model: a compiled MuJoCo model.
      site: the end-effector site's name; it is the chain's ``site`` (in the last link's frame).
      source: how error messages name the model's file.
    Returns:
      A Chain with payload 0 (the caller adds the payload: ``chain.replace(payload=...)``); its
      joints in order from the base (:func:`chain_joints`), with their armature, damping and
      frictionloss; its gravity ``model.opt.gravity`` (zero if disabled).
    Raises:
      InputError: the model is not a serial chain of hinges ending at the site
        (:func:`chain_joints`), or a body of the chain has gravity compensation; the field names
        the element, e.g. "robot.mjcf: joint 'x'", reason "must be a hinge, got SLIDE".
    """
    err, body_name, _ = _namer(model, source)
    joints = chain_joints(model, site, source=source)
    sid = model.site(site).id
    moving = [int(model.jnt_bodyid[j]) for j in joints]
    # Every body's owner: the nearest body with a joint at or above it (0: fixed to the world).
    owner = np.zeros(model.nbody, dtype=int)
    for b in range(1, model.nbody):  # parents come before their children in MuJoCo's order
        owner[b] = b if model.body_jntnum[b] > 0 else owner[model.body_parentid[b]]
    # Each body's pose in its owner's frame (pos, quat), from the owner down through fixed bodies.
    pose = {}
    for b in range(1, model.nbody):
        if owner[b] == 0:
            continue
        if owner[b] == b:
            pose[b] = (np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]))
        else:
            pose[b] = _compose(pose[model.body_parentid[b]], (model.body_pos[b], model.body_quat[b]))
    for b in range(1, model.nbody):
        if owner[b] != 0 and model.body_gravcomp[b] != 0:
            raise err(f"body {body_name(b)!r}", f"gravity compensation must be 0, got {model.body_gravcomp[b]:g}")

    n = len(moving)
    pos, quat = np.zeros((n, 3)), np.zeros((n, 4))
    axis, anchor = np.zeros((n, 3)), np.zeros((n, 3))
    index = {b: i for i, b in enumerate(moving)}
    for i, b in enumerate(moving):
        j = int(model.body_jntadr[b])
        parent = int(model.body_parentid[b])
        # b's frame at qpos0 in the frame of the link above (or of the world, through fixed bodies)
        above = (np.zeros(3), np.array([1.0, 0, 0, 0]))
        chain_up = []
        p = parent
        while p != 0 and model.body_jntnum[p] == 0:
            chain_up.append(p)
            p = int(model.body_parentid[p])
        for f in reversed(chain_up):
            above = _compose(above, (model.body_pos[f], model.body_quat[f]))
        p0, q0 = _compose(above, (model.body_pos[b], model.body_quat[b]))
        a = np.array(model.jnt_axis[j], dtype=float)
        a /= np.linalg.norm(a)
        c = np.array(model.jnt_pos[j], dtype=float)
        # fold the reference angle: T(p0, q0)·Trans(c)·Rot(a, -ref)·Trans(-c), then Rot(a, q)
        ref = float(model.qpos0[model.jnt_qposadr[j]])
        if ref != 0.0:
            qr = np.concatenate([[np.cos(-ref / 2)], np.sin(-ref / 2) * a])
            p0 = p0 + quat_to_matrix(q0) @ (c - quat_to_matrix(qr) @ c)
            q0 = _mul_quat(q0, qr)
        pos[i], quat[i] = p0, q0 / np.linalg.norm(q0)
        axis[i], anchor[i] = a, c
    # Mass properties: every body owned by a link, in that link's frame.
    acc = [(0.0, np.zeros(3), np.zeros((3, 3))) for _ in range(n)]
    for b in range(1, model.nbody):
        if owner[b] == 0:
            continue
        pb, qb = pose[b]
        rb = quat_to_matrix(qb)
        ri = rb @ quat_to_matrix(model.body_iquat[b])
        c = pb + rb @ model.body_ipos[b]
        inertia = ri @ np.diag(model.body_inertia[b]) @ ri.T
        i = index[owner[b]]
        acc[i] = _add_inertia(acc[i], float(model.body_mass[b]), c, inertia)
    mass, com, inert = np.zeros(n), np.zeros((n, 3)), np.zeros((n, 3, 3))
    for i, (m, mc, i_origin) in enumerate(acc):
        c = mc / m if m > 0 else np.zeros(3)
        mass[i], com[i] = m, c
        inert[i] = i_origin - m * (c @ c * np.eye(3) - np.outer(c, c))
        inert[i] = 0.5 * (inert[i] + inert[i].T)
    # The site in the last link's frame.
    sb = int(model.site_bodyid[sid])
    if owner[sb] != moving[-1]:  # cannot happen: the site's body is on the path below the last joint
        raise err(f"site {site!r}", "is not carried by the last joint")
    ps, qs = pose[sb]
    site_pos = ps + quat_to_matrix(qs) @ model.site_pos[sid]
    gravity = np.array(model.opt.gravity, dtype=float)
    if model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_GRAVITY:
        gravity = np.zeros(3)
    dofs = [int(model.jnt_dofadr[j]) for j in joints]
    try:
        return Chain(pos=pos, quat=quat, axis=axis, anchor=anchor, mass=mass, com=com, inertia=inert,
                     gravity=gravity, payload=0.0, site=site_pos, armature=model.dof_armature[dofs],
                     damping=model.dof_damping[dofs], frictionloss=model.dof_frictionloss[dofs])
    except InputError as e:
        raise err(f"site {site!r}", f"the chain read from the model is not valid: {e.field}: {e.reason}") from None
