"""The one builder of a plant's MuJoCo model, for every arm: :func:`build_chain_model` loads the
robot's own MJCF (:mod:`workcycle.sim.plant.chain_mjcf`; the paper's with the 3R arm's numbers
written in, :func:`workcycle.sim.plant.mjcf.paper_spec`) with :class:`mujoco.MjSpec` and applies, in
code and never by editing XML, what a scenario sets: the payload (a point mass at the end-effector site), the time
step, the integrator, and the plant effects the analytic model leaves out (joint damping, dry
friction, rotor armature).

The payload is a body of its own, welded to the site's body at the site's pose, with the payload's
mass at its origin and zero inertia (MuJoCo requires inertia only of a body that is the sole mass
of a moving subtree; the site's body has the last link's). Read back by
:func:`workcycle.sim.plant.chain_model.chain_from_model`, the model is the robot's chain with that
payload.
"""

from __future__ import annotations

import copy
import functools
import math
from pathlib import Path

import mujoco
import numpy as np

from workcycle.optimizer.base import files
from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.base.values import fmt_numbers, one_line, per_joint
from workcycle.sim.plant.chain_mjcf import Request, Robot, read_driven, same_robot

__all__ = ["INTEGRATORS", "PAYLOAD_BODY", "build_chain_model", "mjcf_signature", "payload_body", "read_robot_cached"]

#: The integrators a plant may use, by the names a scenario gives.
INTEGRATORS = {
    "euler": mujoco.mjtIntegrator.mjINT_EULER,
    "rk4": mujoco.mjtIntegrator.mjINT_RK4,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
}

#: The name of the payload's body (with a numeric suffix if the robot's file already uses it).
PAYLOAD_BODY = "workcycle_payload"

#: Compiled models kept (each a few tens of kB).
_MODEL_CACHE = 64


def mjcf_signature(path: str | Path, source: str = "robot.mjcf") -> tuple:
    """What identifies the content of an MJCF and every file it consists of, for caching: each
    file's real path with its bytes (files up to MAX_MJCF_BYTES: the MJCF files and small assets)
    or its size and modification time (larger meshes and textures).

    Raises:
      InputError: as :func:`workcycle.optimizer.base.files.mjcf_files`.
    """
    out = []
    for p in files.mjcf_files(path, source):
        st = p.stat()
        if st.st_size <= files.MAX_MJCF_BYTES:
            out.append((str(p), files.read_bytes(p, source, files.MAX_MJCF_BYTES)))
        else:
            out.append((str(p), st.st_size, st.st_mtime_ns))
    return tuple(out)


def read_robot_cached(path: str | Path, request: Request) -> Robot:
    """:func:`workcycle.sim.plant.chain_mjcf.read_robot`, read once per content of the robot's files
    (:func:`mjcf_signature`) and request: a replay asks for its plant's robot several times, and a
    box of plants for the same one on every plant. The Robot returned is shared (it is frozen, its
    arrays read-only)."""
    return _read(str(path), request, repr(request), mjcf_signature(path))[2]


@functools.lru_cache(maxsize=_MODEL_CACHE)
def _read(path: str, request: Request, exact: str, signature: tuple):
    """read_driven of a checked path (exact: the request's repr, which tells -0.0 from 0.0;
    signature: the files' content; cache keys only). Shared: never edit the spec, copy it."""
    return read_driven(path, request)


def build_chain_model(robot: Robot, *, payload: float, timestep: float, integrator: str = "rk4",
                      damping=0.0, frictionloss=0.0, armature=0.0, mass_scale=1.0) -> mujoco.MjModel:
    """Compile the MuJoCo model of a robot's plant, every setting applied with MjSpec.

    Each set of arguments is compiled once per content of the robot's files (:func:`mjcf_signature`);
    every call returns a copy of its own, which the caller may change.

    Args:
      robot: the arm (:func:`workcycle.sim.plant.chain_mjcf.read_robot`); its file must still describe it.
      payload: point mass at the end-effector site [kg].
      timestep: simulation time step [s].
      integrator: "rk4" (default, see sim/validate/replay.py), "euler", "implicit" or "implicitfast".
      damping: scalar or (n,) viscous joint damping [N·m·s/rad] (plant perturbation), added to
        the file's.
      frictionloss: scalar or (n,) dry joint friction [N·m] (plant perturbation), added to the file's.
      armature: scalar or (n,) rotor inertia reflected to each joint [kg·m²] (plant perturbation),
        added to the file's.
      mass_scale: scalar or (n,) each link's mass scale (> 0): the mass and inertia of every body
        the link carries (those without a joint of their own below it) times it (plant
        perturbation; the payload is not scaled).
    Raises:
      InputError: bad arguments, the robot's file has changed since it was read, or MuJoCo refuses
        the model; one line.
    """
    if not isinstance(robot, Robot):
        raise InputError("robot", f"expected a Robot, got {type(robot).__name__}")
    payload = float(payload)
    if not (math.isfinite(payload) and payload >= 0):
        raise InputError("payload", f"expected a finite non-negative mass [kg], got {payload!r}")
    timestep = float(timestep)
    if not (math.isfinite(timestep) and timestep > 0):
        raise InputError("timestep", f"expected a positive number of seconds, got {timestep!r}")
    if integrator not in INTEGRATORS:
        raise InputError("integrator", f"expected one of {', '.join(INTEGRATORS)}, got {integrator!r}")
    effects = tuple(tuple(float(a) for a in per_joint(name, v, robot.n, lo=0.0)) for name, v in (
        ("damping", damping), ("frictionloss", frictionloss), ("armature", armature)))
    scales = tuple(float(a) for a in per_joint("mass_scale", mass_scale, robot.n, lo=0.0))
    if min(scales) <= 0.0:
        raise InputError("mass_scale", f"must be > 0 on every link, got {list(scales)}")
    effects += (scales,)
    signature = mjcf_signature(robot.mjcf)
    # repr keeps every float exactly (and -0.0 apart from 0.0), so equal keys give equal models.
    request = robot.request or Request(site=robot.site)
    key = repr((request, payload, timestep, integrator, effects))
    model, read = _compiled(str(robot.mjcf), request, signature, key, payload, timestep, integrator, effects)
    if not same_robot(read, robot):
        raise InputError("robot.mjcf", f"{str(robot.mjcf)!r} no longer describes the robot read from it "
                         "(the file has changed): read it again")
    return copy.copy(model)


@functools.lru_cache(maxsize=_MODEL_CACHE)
def _compiled(mjcf: str, request: Request, signature: tuple, key: str, payload: float, timestep: float,
              integrator: str, effects: tuple) -> tuple[mujoco.MjModel, Robot]:
    """The model of build_chain_model's checked arguments (signature: the files' content, the
    cache key only; key: the settings' exact repr) and the robot its file describes. Never mutate
    the model returned: build_chain_model hands out copies."""
    base, driven, robot = _read(mjcf, request, repr(request), signature)
    spec = driven.spec.copy()
    site = robot.site
    damping, frictionloss, armature, scales = effects
    spec.option.timestep = timestep
    spec.option.integrator = INTEGRATORS[integrator]
    for i, name in enumerate(robot.joint_names):  # the file's effects, plus the perturbation's
        j = spec.joint(name)
        j.damping = [robot.chain.damping[i] + damping[i], 0.0, 0.0]  # linear coefficient, then the polynomial terms
        j.frictionloss = robot.chain.frictionloss[i] + frictionloss[i]
        j.armature = robot.chain.armature[i] + armature[i]
    if any(v != 1.0 for v in scales):
        _scale_links(spec, base, robot, scales)
    # The payload: a body welded to the site's body at the site's pose (as compiled: in the
    # body's frame, whatever frames the file used), its mass at its origin.
    sid = base.site(site).id
    name = PAYLOAD_BODY
    k = 0
    while spec.body(name) is not None:
        k += 1
        name = f"{PAYLOAD_BODY}_{k}"
    body = spec.site(site).parent.add_body(name=name, pos=base.site_pos[sid].tolist(),
                                            quat=base.site_quat[sid].tolist())
    body.explicitinertial = True
    body.mass = payload
    body.ipos = [0.0, 0.0, 0.0]
    body.iquat = [1.0, 0.0, 0.0, 0.0]
    body.inertia = [0.0, 0.0, 0.0]
    try:
        model = spec.compile()
    except ValueError as e:
        raise InputError("build_chain_model", f"MuJoCo refuses the plant: {one_line(e)}") from None
    try:
        b = model.body(name)
    except KeyError:  # <compiler fusestatic>: the payload's mass joined the site's body
        return model, robot
    if float(b.mass[0]) != payload or np.any(b.inertia != 0.0) or np.any(b.ipos != 0.0):
        # e.g. the file's <compiler boundmass/boundinertia> raised them
        raise InputError("robot.mjcf", f"the payload cannot be a point mass of {payload:g} kg in this model: "
                         f"MuJoCo compiled mass {float(b.mass[0]):g} kg, inertia {fmt_numbers(b.inertia)} kg·m² "
                         "(check the <compiler> bounds on mass and inertia)")
    return model, robot


def payload_body(model: mujoco.MjModel) -> int:
    """The id of the payload's body in a model of :func:`build_chain_model` (the one named
    PAYLOAD_BODY with the highest suffix), or -1 where <compiler fusestatic> joined it to the
    site's body."""
    found = {}
    for b in range(model.nbody):
        name = model.body(b).name
        if name == PAYLOAD_BODY or (name.startswith(PAYLOAD_BODY + "_") and name[len(PAYLOAD_BODY) + 1:].isdigit()):
            found[int(name[len(PAYLOAD_BODY) + 1:] or 0)] = b
    return found[max(found)] if found else -1


def _scale_links(spec: mujoco.MjSpec, base: mujoco.MjModel, robot: Robot, scales) -> None:
    """Scale the mass and inertia of every body each chain link carries (its own body and the
    bodies fixed below it) by the link's scale, in the spec, from the compiled base model's."""
    link = {int(base.joint(name).bodyid[0]): i for i, name in enumerate(robot.joint_names)}
    owner = np.full(base.nbody, -1)
    for b in range(1, base.nbody):  # parents come before their children
        owner[b] = link.get(b, owner[base.body_parentid[b]] if base.body_jntnum[b] == 0 else -1)
    for b in range(1, base.nbody):
        if owner[b] < 0 or base.body_mass[b] == 0.0:
            continue
        name = base.body(b).name
        if not name:
            raise InputError("mass_scale", f"body #{b} has no name, so its mass cannot be scaled; name it")
        body = spec.body(name)
        s = scales[owner[b]]
        body.explicitinertial = True
        body.mass = float(base.body_mass[b]) * s
        body.ipos = base.body_ipos[b].tolist()
        body.iquat = base.body_iquat[b].tolist()
        body.inertia = (base.body_inertia[b] * s).tolist()
