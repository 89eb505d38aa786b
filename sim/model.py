"""One description of the robot: the MJCF in ``assets/arm.xml`` and the analytic
:class:`workcycle.optimizer.params.ArmParams` cannot drift apart silently.

* :func:`params_from_model` reads the analytic parameters back from a compiled MuJoCo model, by
  name (``model.joint("j2")``, ``model.body("link3")``, ``model.actuator("m2")``), and rejects
  with a one-line :class:`ValueError` a model that is not a chain of the paper's shape.
* :func:`build_model` goes the other way: it loads the MJCF with :class:`mujoco.MjSpec` and
  applies every parameter of a scenario in code (lengths, masses, centres of mass, inertias,
  payload, gravity, torque limits, time step) plus the plant effects the analytic model leaves
  out (joint damping, dry friction, rotor armature), never by copying XML.

The chain (spec §1): bodies ``link1`` (child of the world, at the origin), ``link2`` at
(0, 0, l1) in link1, ``link3`` at (0, 0, l2) in link2 and ``payload`` (no joint, a point mass) at
(0, 0, l3) in link3, all with identity orientation; hinge ``j1`` about z in link1, ``j2`` and
``j3`` about y in link2 and link3, each at its body's origin; site ``ee`` at the payload; motors
``m1``..``m3`` on ``j1``..``j3`` with gear 1 and a symmetric force range, the torque limit.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import itertools
import math
from pathlib import Path

import mujoco
import numpy as np
from workcycle.optimizer.errors import InputError
from workcycle.optimizer.params import ArmParams

__all__ = [
    "ACTUATORS",
    "ARM_XML",
    "JOINTS",
    "LINKS",
    "Plant",
    "build_model",
    "mujoco_inverse",
    "params_from_mjcf",
    "params_from_model",
    "torque_limits_from_model",
    "without_contacts",
]

#: The MJCF of the paper's arm.
ARM_XML = Path(__file__).resolve().parent.parent / "assets" / "arm.xml"

JOINTS = ("j1", "j2", "j3")
LINKS = ("link1", "link2", "link3")
ACTUATORS = ("m1", "m2", "m3")
PAYLOAD = "payload"
EE_SITE = "ee"

#: Joint axes in the link frames: j1 vertical, j2 and j3 along y (spec §1).
_AXES = ((0.0, 0.0, 1.0), (0.0, 1.0, 0.0), (0.0, 1.0, 0.0))

# Geometry that should be exactly zero (positions off the link axis [m], quaternion components,
# products of inertia relative to the largest moment) is accepted up to this round-off.
_ROUNDOFF = 1e-12


def _fmt(v) -> str:
    return "(" + ", ".join(f"{float(a):.6g}" for a in np.ravel(v)) + ")"


def _named(model: mujoco.MjModel, kind: str, name: str):
    try:
        return getattr(model, kind)(name)
    except KeyError:
        raise InputError(f"{kind} {name!r}", "missing from the model") from None


def _quat_is_identity(q) -> bool:
    q = np.asarray(q, dtype=float)
    return bool(abs(q[0]) >= 1.0 - _ROUNDOFF and np.all(np.abs(q[1:]) <= _ROUNDOFF))


def _on_axis(where: str, pos, what: str) -> float:
    """The z of a point that must lie on the link's z axis."""
    pos = np.asarray(pos, dtype=float)
    if abs(pos[0]) > _ROUNDOFF or abs(pos[1]) > _ROUNDOFF:
        raise InputError(where, f"{what} must lie on the link's z axis, got {_fmt(pos)} m")
    return float(pos[2])


def _inertia_diagonal(where: str, inertia, iquat) -> tuple[float, float, float]:
    """Diagonal of a body's inertia tensor in the body frame; rejects products of inertia."""
    inertia = np.asarray(inertia, dtype=float)
    if _quat_is_identity(iquat):
        return tuple(float(a) for a in inertia)
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, np.asarray(iquat, dtype=float))
    rot = rot.reshape(3, 3)
    full = rot @ np.diag(inertia) @ rot.T
    off = full - np.diag(np.diag(full))
    scale = max(float(np.max(inertia)), 1.0)
    if np.max(np.abs(off)) > _ROUNDOFF * scale:
        raise InputError(
            where, f"inertia tensor must be diagonal in the link frame (z along the link, y along "
            f"the joint axis); its principal axes are rotated by quaternion {_fmt(iquat)}")
    return tuple(float(a) for a in np.diag(full))


def params_from_model(model: mujoco.MjModel) -> ArmParams:
    """The analytic parameters of a compiled MuJoCo model of the arm.

    Every quantity is read by name. The model must be the chain described in the module
    docstring, with no joint damping, armature, friction, stiffness, limits or gravity
    compensation, since the analytic model has none of them.

    Raises:
      ValueError: a one-line message naming the element and what is wrong with it.
    """
    if model.njnt != 3 or model.nq != 3 or model.nv != 3:
        raise InputError("model", f"expected 3 hinge joints, got {model.njnt} joints with "
                         f"{model.nv} degrees of freedom")
    expected_bodies = ("world",) + LINKS + (PAYLOAD,)
    if model.nbody != len(expected_bodies):
        names = [model.body(i).name for i in range(model.nbody)]
        extra = [n for n in names if n not in expected_bodies]
        what = f"extra body {extra[0]!r}" if extra else f"{model.nbody} bodies"
        raise InputError("model", f"expected the bodies {', '.join(expected_bodies[1:])} only, got {what}")

    bodies = [_named(model, "body", name) for name in LINKS + (PAYLOAD,)]
    parents = (0,) + tuple(b.id for b in bodies[:3])
    for body, parent in zip(bodies, parents, strict=True):
        if int(body.parentid[0]) != parent:
            want = model.body(parent).name
            raise InputError(f"body {body.name!r}", f"must be a child of {want!r}, "
                             f"got {model.body(int(body.parentid[0])).name!r}")
        if not _quat_is_identity(body.quat):
            raise InputError(f"body {body.name!r}", f"must not be rotated relative to its parent, "
                             f"got quaternion {_fmt(body.quat)}")
        if float(model.body_gravcomp[body.id]) != 0.0:
            raise InputError(f"body {body.name!r}", "gravity compensation must be 0")

    # Joint i sits at the origin of link i, about the axis of the convention.
    for name, body, axis in zip(JOINTS, bodies[:3], _AXES, strict=True):
        j = _named(model, "joint", name)
        where = f"joint {name!r}"
        if int(j.type[0]) != mujoco.mjtJoint.mjJNT_HINGE:
            raise InputError(where, f"must be a hinge, got {mujoco.mjtJoint(int(j.type[0])).name}")
        if int(j.bodyid[0]) != body.id:
            raise InputError(where, f"must belong to body {body.name!r}, "
                             f"got {model.body(int(j.bodyid[0])).name!r}")
        if np.max(np.abs(j.pos)) > _ROUNDOFF:
            raise InputError(where, f"must sit at the origin of {body.name!r}, got {_fmt(j.pos)} m")
        if np.max(np.abs(j.axis - np.array(axis))) > _ROUNDOFF:
            raise InputError(where, f"axis must be {_fmt(axis)} in {body.name!r}, got {_fmt(j.axis)}")
        if bool(j.limited[0]):
            raise InputError(where, "must not be limited (the analytic model has no joint limits)")
        dof = int(j.dofadr[0])
        for attr, value in (("damping", model.dof_damping[dof]),
                            ("damping polynomial", np.max(np.abs(model.dof_dampingpoly[dof]))),
                            ("armature", model.dof_armature[dof]),
                            ("frictionloss", model.dof_frictionloss[dof]),
                            ("stiffness", model.jnt_stiffness[j.id]),
                            ("stiffness polynomial", np.max(np.abs(model.jnt_stiffnesspoly[j.id])))):
            if float(value) != 0.0:
                raise InputError(where, f"{attr} must be 0 (the analytic model has none), got {float(value):g}")
    if int(bodies[3].jntnum[0]) != 0:
        raise InputError(f"body {PAYLOAD!r}", "must be fixed to link3 (no joint)")

    # Lengths: each link's distal body sits on its axis.
    if np.max(np.abs(bodies[0].pos)) > _ROUNDOFF:
        raise InputError("body 'link1'", f"must sit at the world origin, got {_fmt(bodies[0].pos)} m")
    lengths = []
    for link, child in itertools.pairwise(bodies):
        length = _on_axis(f"body {child.name!r}", child.pos, "its origin")
        if not length > 0:
            raise InputError(f"body {child.name!r}", f"must sit at a positive distance along "
                             f"{link.name!r}'s z axis, got {length:g} m")
        lengths.append(length)

    masses, com, inertia = [], [], []
    for body, length in zip(bodies[:3], lengths, strict=True):
        where = f"body {body.name!r}"
        c = _on_axis(where, body.ipos, "the centre of mass")
        if not 0.0 <= c <= length:
            raise InputError(where, f"centre of mass must lie on the link, in [0, {length:g}] m, got {c:g} m")
        masses.append(float(body.mass[0]))
        com.append(c)
        inertia.append(_inertia_diagonal(where, body.inertia, body.iquat))

    payload = bodies[3]
    if np.max(np.abs(payload.ipos)) > _ROUNDOFF or np.max(np.abs(payload.inertia)) > _ROUNDOFF:
        raise InputError(f"body {PAYLOAD!r}", f"must be a point mass at its origin (zero inertia), got "
                         f"centre {_fmt(payload.ipos)} m and inertia {_fmt(payload.inertia)} kg·m²")
    site = _named(model, "site", EE_SITE)
    if int(site.bodyid[0]) != payload.id or np.max(np.abs(site.pos)) > _ROUNDOFF:
        raise InputError(f"site {EE_SITE!r}", f"must sit at the origin of body {PAYLOAD!r}")

    gravity = np.asarray(model.opt.gravity, dtype=float)
    if abs(gravity[0]) > _ROUNDOFF or abs(gravity[1]) > _ROUNDOFF or gravity[2] > 0:
        raise InputError("option", f"gravity must point along -z, got {_fmt(gravity)} m/s²")
    if model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_GRAVITY:
        raise InputError("option", "gravity must not be disabled")
    if model.opt.density != 0 or model.opt.viscosity != 0:
        raise InputError("option", "fluid forces (density, viscosity) must be 0")

    torque_limits_from_model(model)  # the actuators must have the expected shape too
    try:
        return ArmParams(lengths=lengths, masses=masses, com=com, inertia=inertia,
                         payload=float(payload.mass[0]), gravity=float(-gravity[2]))
    except ValueError as e:
        raise InputError("model", str(e)) from None


def torque_limits_from_model(model: mujoco.MjModel) -> np.ndarray:
    """Torque limits of the motors m1..m3.

    Returns:
      (3,) M_max per joint [N·m]: each motor's symmetric force range.
    Raises:
      ValueError: a motor is missing, drives the wrong joint, is not a plain unit-gear torque
        motor, or has no symmetric force range (or a control range that differs from it).
    """
    if model.nu != 3:
        raise InputError("model", f"expected 3 actuators m1, m2, m3, got {model.nu}")
    limits = np.empty(3)
    for i, (name, joint) in enumerate(zip(ACTUATORS, JOINTS, strict=True)):
        a = _named(model, "actuator", name)
        where = f"actuator {name!r}"
        jid = _named(model, "joint", joint).id
        if int(a.trntype[0]) != mujoco.mjtTrn.mjTRN_JOINT or int(a.trnid[0]) != jid:
            raise InputError(where, f"must drive joint {joint!r}")
        plain = (int(a.dyntype[0]) == mujoco.mjtDyn.mjDYN_NONE
                 and int(a.gaintype[0]) == mujoco.mjtGain.mjGAIN_FIXED
                 and int(a.biastype[0]) == mujoco.mjtBias.mjBIAS_NONE
                 and float(a.gainprm[0]) == 1.0
                 and float(a.gear[0]) == 1.0 and not np.any(a.gear[1:])
                 and float(model.actuator_armature[a.id]) == 0.0
                 and float(model.actuator_damping[a.id]) == 0.0)
        if not plain:
            raise InputError(where, "must be a <motor> with gear 1 (torque equals control)")
        lo, hi = (float(v) for v in a.forcerange)
        if not (bool(a.forcelimited[0]) and hi > 0 and lo == -hi):
            raise InputError(where, f"needs a symmetric forcerange, the torque limit of {joint!r}; "
                             f"got {f'[{lo:g}, {hi:g}]' if a.forcelimited[0] else 'none'}")
        if bool(a.ctrllimited[0]) and tuple(float(v) for v in a.ctrlrange) != (lo, hi):
            raise InputError(where, f"ctrlrange {_fmt(a.ctrlrange)} must equal forcerange {_fmt(a.forcerange)}")
        limits[i] = hi
    return limits


def _one_line(message: str) -> str:
    return "; ".join(part.strip() for part in str(message).splitlines() if part.strip())


def _compile_file(path: str | Path) -> mujoco.MjModel:
    p = Path(path)
    if not p.is_file():
        raise InputError("path", f"no such file {str(p)!r}")
    try:
        return mujoco.MjModel.from_xml_path(str(p))
    except ValueError as e:
        raise InputError(f"{p.name}", f"not a valid MuJoCo model: {_one_line(e)}") from None


def params_from_mjcf(path: str | Path) -> ArmParams:
    """Compile an MJCF file and read the arm from it (see :func:`params_from_model`).

    Raises:
      ValueError: the file is missing, not a MuJoCo model, or not a chain of this shape; the
        message is one line.
    """
    return params_from_model(_compile_file(path))


def arm_from_mjcf(path: str | Path) -> tuple[ArmParams, np.ndarray]:
    """The arm and the motors' torque limits (3,) [N·m] of an MJCF file, compiled once.

    Raises:
      ValueError: as :func:`params_from_mjcf` and :func:`torque_limits_from_model`.
    """
    model = _compile_file(path)
    return params_from_model(model), torque_limits_from_model(model)


def _vec3(name: str, value, lo: float = 0.0) -> np.ndarray:
    a = np.broadcast_to(np.asarray(value, dtype=float), (3,)).copy()
    if not np.all(np.isfinite(a)) or np.any(a < lo):
        raise InputError(name, f"expected finite values >= {lo:g}, got {_fmt(a)}")
    return a


@dataclasses.dataclass(frozen=True)
class Plant:
    """The robot that is simulated: an arm plus the joint effects the analytic model leaves out.

    Attributes:
      arm: the arm's parameters (payload included).
      damping: (3,) viscous joint damping [N·m·s/rad].
      frictionloss: (3,) dry joint friction [N·m].
      armature: (3,) rotor inertia reflected to each joint [kg·m²].
      mjcf: the MJCF to start from; None is assets/arm.xml.
    """

    arm: ArmParams
    damping: tuple[float, float, float] = (0.0, 0.0, 0.0)
    frictionloss: tuple[float, float, float] = (0.0, 0.0, 0.0)
    armature: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mjcf: Path | None = None

    def __post_init__(self) -> None:
        for name in ("damping", "frictionloss", "armature"):
            object.__setattr__(self, name, tuple(float(v) for v in _vec3(name, getattr(self, name))))

    @property
    def nominal(self) -> bool:
        """True when the plant has none of the effects the analytic model leaves out."""
        return not any(self.damping + self.frictionloss + self.armature)

    def to_dict(self) -> dict:
        """The plant as JSON: payload [kg], damping, frictionloss and armature (3 each)."""
        return {"payload": self.arm.payload, "damping": list(self.damping),
                "frictionloss": list(self.frictionloss), "armature": list(self.armature)}

    def build(self, torque_limit, timestep: float, **kwargs) -> mujoco.MjModel:
        """The MuJoCo model of this plant (see :func:`build_model`)."""
        return build_model(self.arm, torque_limit, timestep, damping=self.damping,
                           frictionloss=self.frictionloss, armature=self.armature,
                           mjcf=self.mjcf, **kwargs)


_INTEGRATORS = {
    "euler": mujoco.mjtIntegrator.mjINT_EULER,
    "rk4": mujoco.mjtIntegrator.mjINT_RK4,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
}


def _rescale_link_geoms(body: mujoco.MjsBody, old: float, new: float) -> None:
    """Stretch the capsules drawn along a link's z axis from length old to new."""
    for g in body.geoms:
        ft = np.asarray(g.fromto, dtype=float)
        if np.all(np.isfinite(ft)) and not np.any(ft[[0, 1, 3, 4]]):
            ft[[2, 5]] *= new / old
            g.fromto = ft


def build_model(arm: ArmParams, torque_limit=(10.0, 50.0, 30.0), timestep: float = 0.001, *,
                damping=0.0, frictionloss=0.0, armature=0.0, integrator: str = "rk4",
                mjcf: str | Path | None = None) -> mujoco.MjModel:
    """Compile the MuJoCo model of an arm, every parameter applied with MjSpec.

    The MJCF is parsed and checked once per file content (:func:`_base_spec`), and each set of
    parameters compiled once (:func:`_compiled`); every call returns a copy of its own, which
    the caller may change.

    Args:
      arm: lengths, masses, centres of mass, inertia diagonals, payload and gravity.
      torque_limit: (3,) M_max per joint [N·m]; each motor's control and force range.
      timestep: simulation time step [s].
      damping: scalar or (3,) viscous joint damping [N·m·s/rad] (plant perturbation).
      frictionloss: scalar or (3,) dry joint friction [N·m] (plant perturbation).
      armature: scalar or (3,) rotor inertia reflected to each joint [kg·m²] (plant perturbation).
      integrator: "rk4" (default, see sim/replay.py), "euler", "implicit" or "implicitfast".
      mjcf: the MJCF to start from (it must have the chain's shape); None is assets/arm.xml.
    Raises:
      InputError: bad arguments, or MuJoCo refuses the parameters (for example an inertia that
        violates the triangle inequality); one line.
    """
    limits = _vec3("torque_limit", torque_limit)
    if np.any(limits <= 0):
        raise InputError("torque_limit", f"expected positive values, got {_fmt(limits)}")
    if not (math.isfinite(timestep) and timestep > 0):
        raise InputError("timestep", f"expected a positive number of seconds, got {timestep!r}")
    if integrator not in _INTEGRATORS:
        raise InputError("integrator", f"expected one of {', '.join(_INTEGRATORS)}, got {integrator!r}")
    effects = tuple(tuple(float(a) for a in _vec3(n, v)) for n, v in (
        ("damping", damping), ("frictionloss", frictionloss), ("armature", armature)))
    source = ARM_XML if mjcf is None else Path(mjcf)
    try:
        content = source.read_bytes()
    except OSError:
        content = None  # MjSpec.from_file below reports it
    # repr keeps every float exactly (and -0.0 apart from 0.0), so equal keys give equal models.
    key = repr((dataclasses.astuple(arm), tuple(float(a) for a in limits), float(timestep), integrator, effects))
    return copy.copy(_compiled(key, str(source), content, arm, tuple(float(a) for a in limits), float(timestep),
                               integrator, effects))


#: Compiled models kept, and MJCF files kept parsed (each a few tens of kB).
_MODEL_CACHE = 64
_SPEC_CACHE = 8


@functools.lru_cache(maxsize=_SPEC_CACHE)
def _base_spec(source: str, content: bytes | None) -> tuple[mujoco.MjSpec, ArmParams]:
    """The parsed MJCF and the arm it describes; content (the file's bytes) is only the cache key,
    so that an edited file is read again. Never edit the spec returned: copy it."""
    name = Path(source).name
    try:
        spec = mujoco.MjSpec.from_file(source)
    except ValueError as e:
        raise InputError(name, f"not a valid MuJoCo model: {_one_line(e)}") from None
    # The starting model must already be this chain: then every field set in _compiled exists.
    try:
        template = spec.compile()
    except ValueError as e:
        raise InputError(name, f"MuJoCo cannot compile it: {_one_line(e)}") from None
    return spec, params_from_model(template)


@functools.lru_cache(maxsize=_MODEL_CACHE)
def _compiled(key: str, source: str, content: bytes | None, arm: ArmParams, limit: tuple, timestep: float,
              integrator: str, effects: tuple) -> mujoco.MjModel:
    """The model of build_model's checked arguments (key: their exact repr). Never mutate the
    model returned: build_model hands out copies."""
    base, old = _base_spec(source, content)
    spec = base.copy()
    damping, frictionloss, armature = effects
    spec.option.timestep = timestep
    spec.option.integrator = _INTEGRATORS[integrator]
    spec.option.gravity = [0.0, 0.0, -arm.gravity]
    links = [spec.body(name) for name in LINKS]
    distal = links[1:] + [spec.body(PAYLOAD)]
    for i, (link, child) in enumerate(zip(links, distal, strict=True)):
        link.explicitinertial = True
        link.mass = arm.masses[i]
        link.ipos = [0.0, 0.0, arm.com[i]]
        link.iquat = [1.0, 0.0, 0.0, 0.0]
        link.fullinertia = [math.nan] + [0.0] * 5
        link.inertia = list(arm.inertia[i])
        child.pos = [0.0, 0.0, arm.lengths[i]]
        _rescale_link_geoms(link, old.lengths[i], arm.lengths[i])
    payload = spec.body(PAYLOAD)
    payload.explicitinertial = True
    payload.mass = arm.payload
    payload.ipos = [0.0, 0.0, 0.0]
    payload.inertia = [0.0, 0.0, 0.0]
    for i, name in enumerate(JOINTS):
        j = spec.joint(name)
        j.damping = [damping[i], 0.0, 0.0]  # linear coefficient, then the polynomial terms
        j.frictionloss = frictionloss[i]
        j.armature = armature[i]
    for i, name in enumerate(ACTUATORS):
        a = spec.actuator(name)
        a.ctrlrange = [-limit[i], limit[i]]
        a.forcerange = [-limit[i], limit[i]]
    try:
        return spec.compile()
    except ValueError as e:
        raise InputError("build_model", f"MuJoCo refuses the arm: {_one_line(e)}") from None


def without_contacts(model: mujoco.MjModel) -> mujoco.MjModel:
    """A copy of model with contacts disabled (``mjDSBL_CONTACT``), for the dynamics of free
    motion at states that may go through the floor; model itself is left as it is."""
    m = copy.copy(model)
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    return m


def mujoco_inverse(model: mujoco.MjModel, q, qd, qdd, *, contacts: bool = False) -> np.ndarray:
    """MuJoCo's inverse dynamics, ``mj_inverse``'s ``qfrc_inverse``, along a batch of states.

    It includes whatever the model holds: armature, damping and (through MuJoCo's soft inverse
    constraint model) dry friction.

    Args:
      model: a model of the arm (from :func:`build_model`).
      q: (n, 3) joint angles [rad].
      qd: (n, 3) joint velocities [rad/s].
      qdd: (n, 3) joint accelerations [rad/s²].
      contacts: keep contacts; off by default, giving the torque for free motion.
    Returns:
      (n, 3) joint torques [N·m].
    """
    q, qd, qdd = (np.asarray(a, dtype=float).reshape(-1, 3) for a in (q, qd, qdd))
    m = model if contacts else without_contacts(model)
    d = mujoco.MjData(m)
    out = np.empty_like(q)
    qpos, qvel, qacc, tau = d.qpos, d.qvel, d.qacc, d.qfrc_inverse
    for i in range(q.shape[0]):
        qpos[:] = q[i]
        qvel[:] = qd[i]
        qacc[:] = qdd[i]
        mujoco.mj_inverse(m, d)
        out[i] = tau
    return out
