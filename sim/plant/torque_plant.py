"""A real arm's file as it comes, made the harness's own torque-driven plant, in memory:
:func:`torque_driven` takes the parsed MJCF (:class:`mujoco.MjSpec`; the file on disk is never
touched) and returns a spec of the same arm that the chain reader and the plant builder use.

What it does, in order:

1. **Refusals** (one line each, saying what to do): a floating base (a free joint), gravcomp (a
   force that bypasses the drives), a ball joint, a closed loop (a connect or weld equality, or
   a joint equality or tendon that couples a chain joint), an actuator with armature or damping
   of its own.
2. **The end effector** (``robot.site``): a site or a body (its origin), with an optional offset
   in its frame; a site named ``workcycle_ee`` is added there when it is a body or has an offset.
   Without a name, the model's one site at the chain's end (a site whose body has no hinge below
   it); otherwise the error lists the candidates.
3. **The chain**: the joints on the path from the world to the end effector, each a hinge
   (a slide or any other joint there is refused, naming it).
4. **Joints off the chain** (fingers) are locked at ``lock[name]``, else at the file's ``home``
   keyframe, else at the middle of their range (else their reference position): the joint is
   removed and its body fixed at that pose, so it rides on the chain as rigid mass. Equalities
   and tendons among locked joints go with them; keyframes keep their names and the chain joints'
   angles (e.g. ``near = "home"``), and sensors are dropped (they exert no force).
5. **The drives**: every actuator is removed, and one motor per chain joint added (gear 1, its
   control range the torque limit). A joint's limit is the smallest of its actuators'
   forceranges (times |gear|), a plain motor's ctrlrange (times |gear|) and the joint's
   actuatorfrcrange, whichever the file gives; where it gives none, ``limits.torque``'s value,
   which is then required.

Armature, damping and frictionloss stay as the file gives them: they are part of the plant.
Every value read goes through the schema's range of the field it stands for, naming the element.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.base.values import fmt_numbers, one_line
from workcycle.optimizer.config.schema import in_range

__all__ = ["EE_SITE", "MOTOR_PREFIX", "TorquePlant", "lock_values", "torque_driven"]

#: The site added at the end effector when robot.site names a body or gives an offset.
EE_SITE = "workcycle_ee"
#: The harness's motors are named this plus the joint's name.
MOTOR_PREFIX = "workcycle_motor_"
#: Largest difference of a body's pose, locked joints removed, from the file's at the lock [m, -]:
#: round-off of composing a few rotations (a failure here is a bug, not bad input).
_POSE_ROUNDOFF = 1e-9


@dataclasses.dataclass(frozen=True, eq=False)
class TorquePlant:
    """The torque-driven spec of a robot file (:func:`torque_driven`).

    Attributes:
      spec: the spec (not compiled), one motor per chain joint.
      site: the end-effector site's name in it.
      joints: the chain's joint names, base first.
      torque_limit: (n,) each chain joint's torque limit [N·m].
      limit_source: (n,) where each limit came from, in words.
      locked: joint name -> the value it is locked at [rad or m], for the joints off the chain.
      end_effector: the file's site or body that is the end effector (robot.site, or the one
        chosen where it is "").
    """

    spec: mujoco.MjSpec
    site: str
    joints: tuple[str, ...]
    torque_limit: np.ndarray
    limit_source: tuple[str, ...]
    locked: dict
    end_effector: str = ""


def _name(model, obj, i: int, kind: str) -> str:
    name = mujoco.mj_id2name(model, obj, i)
    return f"{kind} {name!r}" if name else f"{kind} #{i}"


def _refuse_what_cannot_be_driven(model: mujoco.MjModel, err) -> None:
    obj = mujoco.mjtObj
    for j in range(model.njnt):
        t = mujoco.mjtJoint(model.jnt_type[j])
        if t == mujoco.mjtJoint.mjJNT_FREE:
            raise err(_name(model, obj.mjOBJ_JOINT, j, "joint"), "a floating base is not supported: the arm must be "
                      "fixed to the world (use the robot's file without its free joint)")
        if t == mujoco.mjtJoint.mjJNT_BALL:
            raise err(_name(model, obj.mjOBJ_JOINT, j, "joint"), "ball joints are not supported: a chain joint must "
                      "be a hinge (and a joint off the chain a hinge or a slide, to be locked)")
    for b in range(1, model.nbody):
        if model.body_gravcomp[b] != 0:
            raise err(_name(model, obj.mjOBJ_BODY, b, "body"), f"gravcomp {model.body_gravcomp[b]:g} is a force that "
                      "bypasses the drives, which the analytic model cannot have: use a file without gravcomp")
    for e in range(model.neq):
        kind = mujoco.mjtEq(model.eq_type[e])
        if kind in (mujoco.mjtEq.mjEQ_CONNECT, mujoco.mjtEq.mjEQ_WELD):
            raise err(_name(model, obj.mjOBJ_EQUALITY, e, "equality"), f"a {kind.name.split('_', 1)[-1].lower()} "
                      "constraint closes a loop: only open serial chains are supported")
        if kind not in (mujoco.mjtEq.mjEQ_JOINT,):
            raise err(_name(model, obj.mjOBJ_EQUALITY, e, "equality"), f"a {kind.name.split('_', 1)[-1].lower()} "
                      "constraint is not supported (only joint couplings among joints off the chain)")
    for a in range(model.nu):
        for attr in ("armature", "damping"):
            v = float(getattr(model, f"actuator_{attr}")[a])
            if v != 0.0:
                raise err(_name(model, obj.mjOBJ_ACTUATOR, a, "actuator"), f"{attr} {v:g} of its own is not "
                          "supported: give it to the joint instead")


def _end_effector(model: mujoco.MjModel, name: str, err, source: str) -> tuple[str, int]:
    """("site" or "body", id) of robot.site (see the module docstring)."""
    if name:
        if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name) >= 0:
            return "site", model.site(name).id
        if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name) >= 0:
            return "body", model.body(name).id
        raise InputError("robot.site", f"{source} has no site or body {name!r}")
    hinge_below = np.zeros(model.nbody, dtype=bool)
    for b in range(model.nbody - 1, 0, -1):  # children come after their parents
        if hinge_below[b] or any(model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE
                                 for j in range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b])):
            hinge_below[model.body_parentid[b]] = True
    at_end = [s for s in range(model.nsite) if not hinge_below[model.site_bodyid[s]]]
    if len(at_end) == 1:
        return "site", at_end[0]
    sites = ", ".join(repr(model.site(s).name or f"#{s}") for s in range(model.nsite)) or "none"
    tips = [b for b in range(1, model.nbody) if not hinge_below[b] and model.body_jntnum[b] > 0]
    bodies = ", ".join(repr(model.body(b).name) for b in tips[:8]) or "none"
    raise InputError("robot.site", f"{source} has {'no site' if not at_end else f'{len(at_end)} sites'} at the "
                     f"chain's end; name the end effector's site or body (sites: {sites}; bodies at the ends of "
                     f"chains: {bodies})")


def lock_values(model: mujoco.MjModel, joints, lock: dict | None, err) -> dict[str, float]:
    """The value each joint (ids) off the chain is locked at: lock's, else the home keyframe's,
    else the middle of its range, else its reference position; each inside its range."""
    lock = dict(lock or {})
    home = model.key("home").qpos if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home") >= 0 else None
    out = {}
    for j in joints:
        name = model.joint(j).name
        adr = int(model.jnt_qposadr[j])
        lo, hi = (float(v) for v in model.jnt_range[j])
        if name in lock:
            value = float(lock.pop(name))
            if not np.isfinite(value) or (model.jnt_limited[j] and not lo <= value <= hi):
                raise InputError(f"robot.lock.{name}", f"must lie in the joint's range [{lo:g}, {hi:g}], got {value!r}")
        elif home is not None:
            value = float(home[adr])
        elif model.jnt_limited[j]:
            value = 0.5 * (lo + hi)
        else:
            value = float(model.qpos0[adr])
        out[name] = value
    if lock:
        raise InputError(f"robot.lock.{next(iter(lock))}", "is not a joint off the chain (the joints locked: "
                         f"{', '.join(repr(k) for k in out) or 'none'})")
    return out


def _limit(model: mujoco.MjModel, j: int, source: str) -> tuple[float | None, str]:
    """The torque limit the file gives chain joint j [N·m] (None: none) and where it comes from."""
    bounds = []
    jname = model.joint(j).name
    for a in range(model.nu):
        if model.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_JOINT or model.actuator_trnid[a, 0] != j:
            continue
        g = abs(float(model.actuator_gear[a, 0]))
        if g == 0.0:  # drives nothing
            continue
        aname = model.actuator(a).name or f"#{a}"
        if model.actuator_forcelimited[a]:
            lo, hi = (float(v) for v in model.actuator_forcerange[a])
            bounds.append((g * min(-lo, hi), f"actuator {aname!r} forcerange"))
        plain = (model.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_NONE
                 and model.actuator_gaintype[a] == mujoco.mjtGain.mjGAIN_FIXED
                 and model.actuator_dyntype[a] == mujoco.mjtDyn.mjDYN_NONE)
        if plain and model.actuator_ctrllimited[a]:  # a motor: its control is a torque
            lo, hi = (float(v) for v in model.actuator_ctrlrange[a])
            bounds.append((g * float(model.actuator_gainprm[a, 0]) * min(-lo, hi), f"actuator {aname!r} ctrlrange"))
    if model.jnt_actfrclimited[j]:
        lo, hi = (float(v) for v in model.jnt_actfrcrange[j])
        bounds.append((min(-lo, hi), f"joint {jname!r} actuatorfrcrange"))
    if not bounds:
        return None, ""
    value, where = min(bounds)
    return in_range(f"{source}: {where}", value, "limits", "torque"), where


def _check_joint_values(model: mujoco.MjModel, joints, source: str) -> None:
    """Gravity, every body's mass and inertia, and the chain joints' armature, damping and
    frictionloss through the schema's ranges of the fields they stand for."""
    in_range(f"{source}: option gravity (its magnitude)", np.linalg.norm(model.opt.gravity), "robot", "gravity")
    for b in range(1, model.nbody):
        where = f"{source}: body {model.body(b).name or f'#{b}'!r}"
        if model.body_mass[b] > 0:  # a massless frame body is allowed
            in_range(f"{where} mass", model.body_mass[b], "robot", "masses")
            for v in model.body_inertia[b]:
                if v != 0.0:  # 0: a point mass (MuJoCo refuses one that moves alone)
                    in_range(f"{where} inertia", v, "robot", "inertia")
    for j in joints:
        dof = int(model.jnt_dofadr[j])
        where = f"{source}: joint {model.joint(j).name!r}"
        in_range(f"{where} armature", model.dof_armature[dof], "uncertainty", "armature")
        in_range(f"{where} damping", model.dof_damping[dof], "uncertainty", "damping")
        in_range(f"{where} frictionloss", model.dof_frictionloss[dof], "uncertainty", "friction")


def torque_driven(spec: mujoco.MjSpec, *, site: str = "", offset=(0.0, 0.0, 0.0), lock: dict | None = None,
                  torque_limit=None, source: str = "robot.mjcf") -> TorquePlant:
    """The torque-driven plant of a robot's spec (see the module docstring); spec is not changed.

    Args:
      spec: the parsed file.  site: robot.site, a site's or a body's name ("": the one at the end).
      offset: (3,) the end effector's offset in the site's or body's frame [m].
      lock: joint name -> value [rad or m] for joints off the chain (robot.lock).
      torque_limit: (n,) limits.torque [N·m], used where the file gives a joint no limit (None:
        not given).
      source: how messages name the file.
    Raises:
      InputError: one line naming the element (``source: joint 'x'``) or the field (robot.site,
        robot.lock.<joint>, limits.torque) and what to do.
    """
    def err(element: str, reason: str) -> InputError:
        return InputError(f"{source}: {element}", reason)

    spec = spec.copy()
    try:
        model = spec.copy().compile()
    except ValueError as e:
        raise InputError(source, f"MuJoCo cannot compile it: {one_line(e)}") from None
    if model.njnt == 0:
        raise InputError(source, "has no joints: it is not an arm (a chain of hinges from the world to the end "
                         "effector)")
    _refuse_what_cannot_be_driven(model, err)
    kind, ee = _end_effector(model, site, err, source)
    offset = np.asarray(offset, dtype=float)
    body = int(model.site_bodyid[ee]) if kind == "site" else ee
    path = []
    b = body
    while b != 0:
        path.append(b)
        b = int(model.body_parentid[b])
    for b in path:
        for j in range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b]):
            if not model.joint(j).name:
                raise err(f"joint #{j}", "needs a name (the outputs name each joint)")
        if model.body_jntnum[b] > 1:
            names = ", ".join(repr(model.joint(j).name or f"#{j}")
                              for j in range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b]))
            raise err(_name(model, mujoco.mjtObj.mjOBJ_BODY, b, "body"), f"must have exactly one hinge joint on the "
                      f"chain to the end effector, has {names}")
    chain = [j for b in reversed(path)
             for j in range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b])]
    for j in chain:
        if model.jnt_type[j] != mujoco.mjtJoint.mjJNT_HINGE:
            kind = mujoco.mjtJoint(model.jnt_type[j]).name.split("_", 1)[-1].lower()
            raise err(f"joint {model.joint(j).name!r}", f"is a {kind} on the chain to the end effector, which must "
                      "be of hinges: name an end effector before it")
    if not chain:
        raise InputError("robot.site", f"{site or model.site(ee).name!r} has no joint between it and the world")
    off = [j for j in range(model.njnt) if j not in chain]
    for j in off:
        if model.body_jntnum[model.jnt_bodyid[j]] != 1:
            raise err(f"body {model.body(model.jnt_bodyid[j]).name!r}", "a body off the chain with several joints "
                      "cannot be locked")
    locked = lock_values(model, off, lock, err)
    _check_joint_values(model, chain, source)
    _couplings(model, spec, set(off), err)

    limits, sources = [], []
    given = None
    if torque_limit is not None:
        given = np.asarray(torque_limit, dtype=float).reshape(-1)
        if given.size not in (1, len(chain)):
            raise InputError("limits.torque", f"expected a scalar or {len(chain)} values, one per joint of the "
                             f"chain, got {given.size}")
        given = np.broadcast_to(given, (len(chain),))
    for i, j in enumerate(chain):
        value, where = _limit(model, j, source)
        if value is None:
            if given is None:
                raise InputError("limits.torque", f"required: {source} gives joint {model.joint(j).name!r} no torque "
                                 f"limit (no forcerange on its actuator, no actuatorfrcrange); give limits.torque, "
                                 f"{len(chain)} values [N·m] in chain order")
            value, where = float(given[i]), "limits.torque"
        limits.append(value)
        sources.append(where)

    ee_site = _place_end_effector(spec, model, kind, ee, offset)
    q_lock = model.qpos0.copy()
    for j in off:
        q_lock[model.jnt_qposadr[j]] = locked[model.joint(j).name]
    for j in off:
        _lock(spec, model, j, locked[model.joint(j).name])
    for a in list(spec.actuators):
        spec.delete(a)
    for s in list(spec.sensors):
        spec.delete(s)
    # Keyframes keep their name and the chain joints' angles (their other sizes change).
    keys = [(model.key(k).name, [float(model.key(k).qpos[model.jnt_qposadr[j]]) for j in sorted(chain)])
            for k in range(model.nkey)]
    for k in list(spec.keys):
        spec.delete(k)
    for name, qpos in keys:
        spec.add_key(name=name, qpos=qpos)
    names = [model.joint(j).name for j in chain]
    for name, limit in zip(names, limits, strict=True):
        m = spec.add_actuator(name=MOTOR_PREFIX + name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        m.set_to_motor()
        m.gear = [1.0, 0, 0, 0, 0, 0]
        m.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        m.ctrlrange = [-limit, limit]
    _verify_poses(spec, model, q_lock, chain, source)
    return TorquePlant(spec=spec, site=ee_site, joints=tuple(names), torque_limit=np.array(limits),
                       limit_source=tuple(sources), locked=locked,
                       end_effector=model.site(ee).name if kind == "site" else model.body(ee).name)


def _couplings(model: mujoco.MjModel, spec: mujoco.MjSpec, off: set, err) -> None:
    """Delete the joint equalities and tendons among locked joints; refuse any that involve a
    chain joint."""
    obj = mujoco.mjtObj
    for e in range(model.neq):
        joints = [int(model.eq_obj1id[e])] + ([int(model.eq_obj2id[e])] if model.eq_obj2id[e] >= 0 else [])
        if not set(joints) <= off:
            raise err(_name(model, obj.mjOBJ_EQUALITY, e, "equality"), "couples a chain joint: each chain joint "
                      "must move on its own drive")
    for eq in list(spec.equalities):
        spec.delete(eq)
    for t in range(model.ntendon):
        for w in range(model.tendon_adr[t], model.tendon_adr[t] + model.tendon_num[t]):
            if model.wrap_type[w] != mujoco.mjtWrap.mjWRAP_JOINT or int(model.wrap_objid[w]) not in off:
                raise err(_name(model, obj.mjOBJ_TENDON, t, "tendon"), "spans a chain joint or a path in space: "
                          "only tendons among the joints off the chain (a gripper's) are supported")
    for t in list(spec.tendons):
        spec.delete(t)


def _place_end_effector(spec, model, kind: str, ee: int, offset: np.ndarray) -> str:
    if kind == "site" and not offset.any():
        return model.site(ee).name
    if kind == "site":
        body = spec.body(model.body(model.site_bodyid[ee]).name)
        rot = np.empty(9)
        mujoco.mju_quat2Mat(rot, model.site_quat[ee])
        pos, quat = model.site_pos[ee] + rot.reshape(3, 3) @ offset, model.site_quat[ee]
    else:
        body = spec.body(model.body(ee).name)
        pos, quat = offset, np.array([1.0, 0.0, 0.0, 0.0])
    body.add_site(name=EE_SITE, pos=[float(v) for v in pos], quat=[float(v) for v in quat])
    return EE_SITE


def _lock(spec: mujoco.MjSpec, model: mujoco.MjModel, j: int, value: float) -> None:
    """Remove joint j from the spec, fixing its body at the pose the joint's value gives it."""
    b = int(model.jnt_bodyid[j])
    body = spec.body(model.body(b).name)
    pos, quat = model.body_pos[b].copy(), model.body_quat[b].copy()
    rot = np.empty(9)
    mujoco.mju_quat2Mat(rot, quat)
    rot = rot.reshape(3, 3)
    axis, anchor = model.jnt_axis[j], model.jnt_pos[j]
    d = value - float(model.qpos0[model.jnt_qposadr[j]])  # the body's pose in the file is at qpos0
    if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_SLIDE:
        pos = pos + rot @ (axis * d)
    else:
        turn = np.empty(4)
        mujoco.mju_axisAngle2Quat(turn, axis, d)
        r = np.empty(9)
        mujoco.mju_quat2Mat(r, turn)
        pos = pos + rot @ (anchor - r.reshape(3, 3) @ anchor)
        out = np.empty(4)
        mujoco.mju_mulQuat(out, quat, turn)
        quat = out
    body.pos = [float(v) for v in pos]
    body.quat = [float(v) for v in quat]
    body.alt.type = mujoco.mjtOrientation.mjORIENTATION_QUAT
    spec.delete(spec.joint(model.joint(j).name))


def _verify_poses(spec: mujoco.MjSpec, model: mujoco.MjModel, q_lock: np.ndarray, chain, source: str) -> None:
    """Every body of the torque-driven model at its reference pose sits where the file's model
    puts it with the locked joints at their values (a failure is a bug)."""
    try:
        new = spec.copy().compile()
    except ValueError as e:
        raise InputError(source, f"MuJoCo refuses the torque-driven plant: {one_line(e)}") from None
    d0, d1 = mujoco.MjData(model), mujoco.MjData(new)
    d0.qpos[:] = q_lock
    mujoco.mj_kinematics(model, d0)
    mujoco.mj_kinematics(new, d1)
    for b in range(1, model.nbody):  # no body is added or removed: the ids are the file's
        nb = b
        gap = max(np.abs(d0.xpos[b] - d1.xpos[nb]).max(),
                  min(np.abs(d0.xquat[b] - d1.xquat[nb]).max(), np.abs(d0.xquat[b] + d1.xquat[nb]).max()))
        if gap > _POSE_ROUNDOFF:
            raise AssertionError(f"body {model.body(b).name!r} moved by {gap:g} when its joints were locked "
                                 f"({fmt_numbers(d0.xpos[b])} -> {fmt_numbers(d1.xpos[nb])})")
