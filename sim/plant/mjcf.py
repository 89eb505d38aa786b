"""The paper's layout in MJCF, both ways: recognised in a file (:func:`paper_arm`, the fast
path's :class:`workcycle.optimizer.arm.params.ArmParams` and torque limits), and written into its
spec (:func:`paper_spec`, a scenario's numbers for the 3R arm).

:func:`params_from_model` reads every quantity by name (``model.joint("j2")``,
``model.body("link3")``, ``model.actuator("m2")``) and rejects, with a one-line
:class:`~workcycle.optimizer.base.errors.InputError` naming the element, a model that is not this chain.
:func:`paper_spec` goes the other way, so the MJCF in ``assets/arm.xml`` and the analytic model
cannot drift apart silently. The spec it writes is then read and built like any robot's file
(:func:`workcycle.sim.plant.chain_mjcf.driven_model`, :func:`workcycle.sim.plant.chain_plant.build_chain_model`).

The chain (spec §1): bodies ``link1`` (child of the world, at the origin), ``link2`` at
(0, 0, l1) in link1, ``link3`` at (0, 0, l2) in link2 and ``payload`` (no joint, a point mass) at
(0, 0, l3) in link3, all with identity orientation; hinge ``j1`` about z in link1, ``j2`` and
``j3`` about y in link2 and link3, each at its body's origin; site ``ee`` at the payload; motors
``m1``..``m3`` on ``j1``..``j3`` with gear 1 and a symmetric force range, the torque limit.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import math
from pathlib import Path

import mujoco
import numpy as np

from workcycle.optimizer.arm.params import ArmParams
from workcycle.optimizer.base import files
from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.base.files import mjcf_files
from workcycle.optimizer.base.values import fmt_numbers, one_line
from workcycle.optimizer.config.schema import FIELDS, check_number, in_range

__all__ = [
    "ACTUATORS",
    "ARM_XML",
    "EE_SITE",
    "JOINTS",
    "LINKS",
    "PAYLOAD",
    "compile_file",
    "paper_arm",
    "paper_layout",
    "paper_spec",
    "params_from_model",
    "torque_limits_from_model",
]

#: The MJCF of the paper's arm.
ARM_XML = Path(__file__).resolve().parents[2] / "assets" / "arm.xml"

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


def _named(model: mujoco.MjModel, kind: str, name: str):
    try:
        return getattr(model, kind)(name)
    except KeyError:
        raise InputError(f"{kind} {name!r}", "missing from the model") from None


def _finite(where: str, *values) -> None:
    """Every number of values must be finite (a comparison with NaN would pass silently)."""
    for v in values:
        if not np.all(np.isfinite(np.asarray(v, dtype=float))):
            raise InputError(where, f"must be finite, got {fmt_numbers(v)}")


def _quat_is_identity(q) -> bool:
    q = np.asarray(q, dtype=float)
    return bool(abs(q[0]) >= 1.0 - _ROUNDOFF and np.all(np.abs(q[1:]) <= _ROUNDOFF))


def _on_axis(where: str, pos, what: str) -> float:
    """The z of a point that must lie on the link's z axis."""
    pos = np.asarray(pos, dtype=float)
    if abs(pos[0]) > _ROUNDOFF or abs(pos[1]) > _ROUNDOFF:
        raise InputError(where, f"{what} must lie on the link's z axis, got {fmt_numbers(pos)} m")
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
            f"the joint axis); its principal axes are rotated by quaternion {fmt_numbers(iquat)}")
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
    for b in bodies:
        for attr in ("pos", "quat", "ipos", "iquat", "mass", "inertia"):
            _finite(f"body {b.name!r} {attr}", getattr(b, attr))
    _finite("option gravity", model.opt.gravity)
    parents = (0,) + tuple(b.id for b in bodies[:3])
    for body, parent in zip(bodies, parents, strict=True):
        if int(body.parentid[0]) != parent:
            want = model.body(parent).name
            raise InputError(f"body {body.name!r}", f"must be a child of {want!r}, "
                             f"got {model.body(int(body.parentid[0])).name!r}")
        if not _quat_is_identity(body.quat):
            raise InputError(f"body {body.name!r}", f"must not be rotated relative to its parent, "
                             f"got quaternion {fmt_numbers(body.quat)}")
        if float(model.body_gravcomp[body.id]) != 0.0:
            raise InputError(f"body {body.name!r}", "gravity compensation must be 0")

    # Joint i sits at the origin of link i, about the axis of the convention.
    for name, body, axis in zip(JOINTS, bodies[:3], _AXES, strict=True):
        j = _named(model, "joint", name)
        where = f"joint {name!r}"
        _finite(f"{where} pos", j.pos)
        _finite(f"{where} axis", j.axis)
        if int(j.type[0]) != mujoco.mjtJoint.mjJNT_HINGE:
            raise InputError(where, f"must be a hinge, got {mujoco.mjtJoint(int(j.type[0])).name}")
        if int(j.bodyid[0]) != body.id:
            raise InputError(where, f"must belong to body {body.name!r}, "
                             f"got {model.body(int(j.bodyid[0])).name!r}")
        if np.max(np.abs(j.pos)) > _ROUNDOFF:
            raise InputError(where, f"must sit at the origin of {body.name!r}, got {fmt_numbers(j.pos)} m")
        if np.max(np.abs(j.axis - np.array(axis))) > _ROUNDOFF:
            raise InputError(where, f"axis must be {fmt_numbers(axis)} in {body.name!r}, got {fmt_numbers(j.axis)}")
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
        raise InputError("body 'link1'", f"must sit at the world origin, got {fmt_numbers(bodies[0].pos)} m")
    lengths = []
    for link, child in itertools.pairwise(bodies):
        length = _on_axis(f"body {child.name!r}", child.pos, "its origin")
        if not length > 0:
            raise InputError(f"body {child.name!r}", f"must sit at a positive distance along "
                             f"{link.name!r}'s z axis, got {length:g} m")
        lengths.append(in_range(f"body {child.name!r} pos", length, "robot", "lengths"))

    masses, com, inertia = [], [], []
    for body, length in zip(bodies[:3], lengths, strict=True):
        where = f"body {body.name!r}"
        c = _on_axis(where, body.ipos, "the centre of mass")
        if not 0.0 <= c <= length:
            raise InputError(where, f"centre of mass must lie on the link, in [0, {length:g}] m, got {c:g} m")
        masses.append(in_range(f"{where} mass", body.mass[0], "robot", "masses"))
        com.append(in_range(f"{where} inertial pos", c, "robot", "com"))
        inertia.append(tuple(in_range(f"{where} inertia", a, "robot", "inertia")
                             for a in _inertia_diagonal(where, body.inertia, body.iquat)))

    payload = bodies[3]
    if np.max(np.abs(payload.ipos)) > _ROUNDOFF or np.max(np.abs(payload.inertia)) > _ROUNDOFF:
        raise InputError(f"body {PAYLOAD!r}", f"must be a point mass at its origin (zero inertia), got "
                         f"centre {fmt_numbers(payload.ipos)} m and inertia {fmt_numbers(payload.inertia)} kg·m²")
    site = _named(model, "site", EE_SITE)
    if int(site.bodyid[0]) != payload.id or np.max(np.abs(site.pos)) > _ROUNDOFF:
        raise InputError(f"site {EE_SITE!r}", f"must sit at the origin of body {PAYLOAD!r}")

    gravity = np.asarray(model.opt.gravity, dtype=float)
    if abs(gravity[0]) > _ROUNDOFF or abs(gravity[1]) > _ROUNDOFF or gravity[2] > 0:
        raise InputError("option", f"gravity must point along -z, got {fmt_numbers(gravity)} m/s²")
    if model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_GRAVITY:
        raise InputError("option", "gravity must not be disabled")
    if model.opt.density != 0 or model.opt.viscosity != 0:
        raise InputError("option", "fluid forces (density, viscosity) must be 0")

    torque_limits_from_model(model)  # the actuators must have the expected shape too
    payload_mass = in_range(f"body {PAYLOAD!r} mass", payload.mass[0], "robot", "payload")
    g = in_range("option gravity", -gravity[2], "robot", "gravity")
    try:
        return ArmParams(lengths=lengths, masses=masses, com=com, inertia=inertia,
                         payload=payload_mass, gravity=g)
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
        if bool(a.forcelimited[0]):
            _finite(f"{where} forcerange", a.forcerange)
        if bool(a.ctrllimited[0]):
            _finite(f"{where} ctrlrange", a.ctrlrange)
        if not (bool(a.forcelimited[0]) and hi > 0 and lo == -hi):
            raise InputError(where, f"needs a symmetric forcerange, the torque limit of {joint!r}; "
                             f"got {f'[{lo:g}, {hi:g}]' if a.forcelimited[0] else 'none'}")
        if bool(a.ctrllimited[0]) and tuple(float(v) for v in a.ctrlrange) != (lo, hi):
            raise InputError(where, f"ctrlrange {fmt_numbers(a.ctrlrange)} must equal forcerange "
                                    f"{fmt_numbers(a.forcerange)}")
        limits[i] = in_range(f"{where} forcerange", hi, "limits", "torque")
    return limits


def _at_most(where: str, value, section: str, key: str) -> None:
    """value no larger than the scenario field's upper bound (its lower bound is checked on the
    compiled model, where MuJoCo has filled in what the file left out)."""
    f = FIELDS[section][key]
    try:
        check_number(where, float(value), dataclasses.replace(f, lo=None))
    except InputError as e:
        raise InputError(e.field, e.reason) from None


def _check_spec(spec: mujoco.MjSpec) -> None:
    """The masses and inertias a file gives explicitly, no larger than a scenario allows, before
    compiling: MuJoCo's compiler would otherwise warn on stderr about the singular mass matrix
    that a mass of 1e300 makes."""
    for name in LINKS + (PAYLOAD,):
        b = spec.body(name)
        if b is None or not b.explicitinertial:
            continue
        _at_most(f"body {name!r} mass", b.mass, "robot", "payload" if name == PAYLOAD else "masses")
        for attr in ("inertia", "fullinertia"):
            for v in np.ravel(getattr(b, attr)):
                if np.isfinite(v):  # NaN (fullinertia unset) is compiled away
                    _at_most(f"body {name!r} {attr}", abs(v), "robot", "inertia")


def compile_file(path: str | Path) -> mujoco.MjModel:
    """The compiled model of an MJCF file, whose every file has passed the one file guard
    (:func:`workcycle.optimizer.base.files.mjcf_files`) before MuJoCo opens it."""
    p = Path(path)
    mjcf_files(p, "path")
    try:
        spec = mujoco.MjSpec.from_file(str(p))
    except ValueError as e:
        raise InputError(f"{p.name}", f"not a valid MuJoCo model: {one_line(e)}") from None
    _check_spec(spec)
    try:
        return spec.compile()
    except ValueError as e:
        raise InputError(f"{p.name}", f"not a valid MuJoCo model: {one_line(e)}") from None


def paper_layout(model: mujoco.MjModel) -> bool:
    """Whether a model names the paper's arm's elements (joints j1..j3, bodies link1..link3 and
    payload): such a model is read in the 3R closed form, and must then be that arm."""
    names = [("joint", j) for j in JOINTS] + [("body", b) for b in LINKS + (PAYLOAD,)]
    for kind, name in names:
        try:
            getattr(model, kind)(name)
        except KeyError:
            return False
    return True


def paper_arm(path: str | Path, site: str = "", offset=(0.0, 0.0, 0.0), lock=()) -> tuple[ArmParams, np.ndarray] | None:
    """The fast path's arm and torque limits (3,) [N·m] of an MJCF file, or None: the one place
    that recognises the paper's layout. A file of that layout (:func:`paper_layout`), asked for
    without a site or with its own (``ee``) and no offset or lock, is the 3R arm in closed form and
    must then be that arm (:func:`params_from_model`, :func:`torque_limits_from_model`); any other
    file is read as a chain only.

    Raises:
      InputError: the file is missing or not a MuJoCo model, or it is of the paper's layout but
        not the arm; one line naming the element.
    """
    if site not in ("", EE_SITE) or any(offset) or lock:
        return None
    model = compile_file(path)
    if not paper_layout(model):
        return None
    return params_from_model(model), torque_limits_from_model(model)


#: MJCF files of the paper's layout kept parsed (each a few tens of kB).
_SPEC_CACHE = 8


@functools.lru_cache(maxsize=_SPEC_CACHE)
def _base_spec(source: str, content: bytes) -> tuple[mujoco.MjSpec, ArmParams]:
    """The parsed MJCF and the arm it describes; content (the file's bytes) is only the cache key,
    so that an edited file is read again. Never edit the spec returned: copy it."""
    name = Path(source).name
    try:
        spec = mujoco.MjSpec.from_file(source)
    except ValueError as e:
        raise InputError(name, f"not a valid MuJoCo model: {one_line(e)}") from None
    # The starting model must already be this chain: then every field paper_spec sets exists.
    try:
        template = spec.compile()
    except ValueError as e:
        raise InputError(name, f"MuJoCo cannot compile it: {one_line(e)}") from None
    return spec, params_from_model(template)


def _rescale_link_geoms(body: mujoco.MjsBody, old: float, new: float) -> None:
    """Stretch the capsules drawn along a link's z axis from length old to new."""
    for g in body.geoms:
        ft = np.asarray(g.fromto, dtype=float)
        if np.all(np.isfinite(ft)) and not np.any(ft[[0, 1, 3, 4]]):
            ft[[2, 5]] *= new / old
            g.fromto = ft


def paper_spec(path: str | Path, arm: ArmParams, torque_limit=None) -> mujoco.MjSpec:
    """The spec of an MJCF file of the paper's layout with an arm's numbers written in, a copy of
    its own: lengths, masses, centres of mass, inertias and gravity, and the motors' control and
    force ranges (torque_limit: (3,) [N·m]; None keeps the file's). The payload body is left
    massless: the plant builder adds the payload at the end effector, as for any robot.

    Raises:
      InputError: the file is missing, unusable or not of the paper's layout (one line).
    """
    source = Path(path)
    content = files.read_bytes(source, "robot.mjcf", files.MAX_MJCF_BYTES)  # the one file guard
    base, old = _base_spec(str(source), content)
    spec = base.copy()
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
    payload.mass = 0.0
    payload.ipos = [0.0, 0.0, 0.0]
    payload.inertia = [0.0, 0.0, 0.0]
    if torque_limit is not None:
        limits = np.asarray(torque_limit, dtype=float).reshape(-1)
        if limits.size not in (1, len(ACTUATORS)):
            raise InputError("limits.torque", f"expected a scalar or {len(ACTUATORS)} values, one per joint, "
                             f"got {limits.size}")
        for name, limit in zip(ACTUATORS, np.broadcast_to(limits, (len(ACTUATORS),)).tolist(), strict=True):
            a = spec.actuator(name)
            a.ctrlrange = [-limit, limit]
            a.forcerange = [-limit, limit]
    return spec
