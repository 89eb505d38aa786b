"""The MuJoCo model of a plant, built from the analytic parameters: :func:`build_model` loads the
MJCF (``assets/arm.xml``, or a scenario's, checked by :mod:`workcycle.sim.plant.mjcf`) with
:class:`mujoco.MjSpec` and applies every parameter of a scenario in code (lengths, masses,
centres of mass, inertias, payload, gravity, torque limits, time step) plus the plant effects
the analytic model leaves out (joint damping, dry friction, rotor armature), never by copying
XML. :func:`mujoco_inverse` is MuJoCo's inverse dynamics of such a model along a batch of states.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import math
from pathlib import Path

import mujoco
import numpy as np

from workcycle.optimizer.arm.backend import Arm
from workcycle.optimizer.arm.chain import Chain
from workcycle.optimizer.arm.params import ArmParams
from workcycle.optimizer.base import files
from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.base.values import fmt_numbers, one_line, per_joint
from workcycle.sim.plant.chain_mjcf import Request
from workcycle.sim.plant.chain_plant import INTEGRATORS, build_chain_model, payload_body, read_robot_cached
from workcycle.sim.plant.mjcf import (
    ACTUATORS,
    ARM_XML,
    EE_SITE,
    JOINTS,
    LINKS,
    PAYLOAD,
    params_from_model,
)

__all__ = ["Plant", "build_model", "mujoco_inverse", "without_contacts"]


@dataclasses.dataclass(frozen=True)
class Plant:
    """The robot that is simulated: an arm plus the joint effects the analytic model leaves out.

    Attributes:
      arm: the arm of n joints, payload included: the 3R arm's parameters (ArmParams), applied
        to the MJCF in code, or a chain (Chain) read from its MJCF, whose model is simulated as
        the file gives it, the payload added at the site.
      damping: (n,) viscous joint damping [N·m·s/rad] (a scalar: the same on every joint).
      frictionloss: (n,) dry joint friction [N·m].
      armature: (n,) rotor inertia reflected to each joint [kg·m²].
      mjcf: the MJCF to start from; None is assets/arm.xml (a chain needs its file).
      site: the end effector of a chain's MJCF, a site or a body ("" for the 3R arm's, ``ee``).
      offset: (3,) a chain's end-effector offset in that site's or body's frame [m].
      lock: a chain's (joint name, value) pairs of joints off the chain [rad or m].
      limits: a chain's torque limits [N·m] where its file gives none (None: not given).
      mass_scale: (n,) a chain's link mass scales, applied to its file's bodies (the 3R arm's
        are in its numbers); the arm should be the chain scaled alike.
      The damping, frictionloss and armature of a chain's file are its own (in the arm); those
      here are added to them.
    """

    arm: Arm
    damping: tuple[float, ...] = 0.0
    frictionloss: tuple[float, ...] = 0.0
    armature: tuple[float, ...] = 0.0
    mjcf: Path | None = None
    site: str = ""
    offset: tuple[float, ...] = (0.0, 0.0, 0.0)
    lock: tuple[tuple[str, float], ...] = ()
    limits: tuple[float, ...] | None = None
    mass_scale: tuple[float, ...] = 1.0

    @classmethod
    def of(cls, scenario, **effects) -> Plant:
        """The plant of a scenario (:class:`workcycle.optimizer.scenario.loader.Scenario`), with
        the extra joint effects given (damping, frictionloss, armature)."""
        pr = scenario.problem
        return cls(pr.arm, mjcf=scenario.mjcf, site=scenario.site, offset=scenario.offset, lock=scenario.lock,
                   limits=tuple(float(v) for v in pr.torque_limit) if isinstance(pr.arm, Chain) else None,
                   **effects)

    def robot(self):
        """A chain's robot, read from its file (:func:`workcycle.sim.plant.chain_mjcf.read_robot`)."""
        return read_robot_cached(self.mjcf, Request.of(self.site, self.offset, self.lock, self.limits))

    def __post_init__(self) -> None:
        for name in ("damping", "frictionloss", "armature", "mass_scale"):
            values = per_joint(name, getattr(self, name), self.arm.n, lo=0.0)
            object.__setattr__(self, name, tuple(float(v) for v in values))
        if not isinstance(self.arm, Chain) and any(v != 1.0 for v in self.mass_scale):
            raise InputError("mass_scale", "applies to a chain's file; a 3R arm's scaled masses are in its numbers")
        if isinstance(self.arm, Chain) and self.mjcf is None:
            raise InputError("mjcf", "a chain's plant is built from its MJCF file, which is not given")

    @property
    def site_name(self) -> str:
        """The name of the end-effector site in the built model."""
        return self.robot().site if isinstance(self.arm, Chain) else EE_SITE

    @property
    def nominal(self) -> bool:
        """True when the plant has none of the effects the analytic model leaves out."""
        return not any(self.damping + self.frictionloss + self.armature) and all(v == 1.0 for v in self.mass_scale)

    def to_dict(self) -> dict:
        """The plant as JSON: payload [kg], damping, frictionloss and armature (n each)."""
        return {"payload": self.arm.payload, "damping": list(self.damping),
                "frictionloss": list(self.frictionloss), "armature": list(self.armature),
                "mass_scale": list(self.mass_scale)}

    def build(self, torque_limit, timestep: float, **kwargs) -> mujoco.MjModel:
        """The MuJoCo model of this plant (see :func:`build_model`; a chain's torque limits are
        its motors', which torque_limit must equal)."""
        if isinstance(self.arm, Chain):
            robot = read_robot_cached(self.mjcf, Request.of(self.site, self.offset, self.lock, torque_limit))
            if not np.array_equal(np.asarray(torque_limit, dtype=float), robot.torque_limit):
                raise InputError("torque_limit", f"{fmt_numbers(torque_limit)} differs from the motors' "
                                 f"{fmt_numbers(robot.torque_limit)}")
            return build_chain_model(robot, payload=self.arm.payload, timestep=timestep, damping=self.damping,
                                     frictionloss=self.frictionloss, armature=self.armature,
                                     mass_scale=self.mass_scale, **kwargs)
        return build_model(self.arm, torque_limit, timestep, damping=self.damping,
                           frictionloss=self.frictionloss, armature=self.armature,
                           mjcf=self.mjcf, **kwargs)

    def payload_body(self, model: mujoco.MjModel) -> int:
        """The id of the body that holds the payload in a model this plant built (-1: none of its
        own, its mass joined to the end effector's body)."""
        return payload_body(model) if isinstance(self.arm, Chain) else model.body(PAYLOAD).id

    def drives(self) -> tuple[np.ndarray, np.ndarray]:
        """(n,) the actuator of each joint, in joint order, and (n,) its gear: joint j's torque
        is gear[j]·ctrl[actuator[j]] [N·m]."""
        if isinstance(self.arm, Chain):
            robot = self.robot()
            return np.asarray(robot.actuator_ids, dtype=int), np.asarray(robot.gear, dtype=float)
        return np.arange(3), np.ones(3)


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
      integrator: "rk4" (default, see sim/validate/replay.py), "euler", "implicit" or "implicitfast".
      mjcf: the MJCF to start from (it must have the chain's shape); None is assets/arm.xml.
    Raises:
      InputError: bad arguments, or MuJoCo refuses the parameters (for example an inertia that
        violates the triangle inequality); one line.
    """
    limits = per_joint("torque_limit", torque_limit, 3, lo=0.0)
    if np.any(limits <= 0):
        raise InputError("torque_limit", f"expected positive values, got {fmt_numbers(limits)}")
    if not (math.isfinite(timestep) and timestep > 0):
        raise InputError("timestep", f"expected a positive number of seconds, got {timestep!r}")
    if integrator not in INTEGRATORS:
        raise InputError("integrator", f"expected one of {', '.join(INTEGRATORS)}, got {integrator!r}")
    effects = tuple(tuple(float(a) for a in per_joint(n, v, 3, lo=0.0)) for n, v in (
        ("damping", damping), ("frictionloss", frictionloss), ("armature", armature)))
    source = ARM_XML if mjcf is None else Path(mjcf)
    content = files.read_bytes(source, "robot.mjcf", files.MAX_MJCF_BYTES)  # the one file guard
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
        raise InputError(name, f"not a valid MuJoCo model: {one_line(e)}") from None
    # The starting model must already be this chain: then every field set in _compiled exists.
    try:
        template = spec.compile()
    except ValueError as e:
        raise InputError(name, f"MuJoCo cannot compile it: {one_line(e)}") from None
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
    spec.option.integrator = INTEGRATORS[integrator]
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
        raise InputError("build_model", f"MuJoCo refuses the arm: {one_line(e)}") from None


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
      q: (k, n) joint angles [rad].
      qd: (k, n) joint velocities [rad/s].
      qdd: (k, n) joint accelerations [rad/s²].
      contacts: keep contacts; off by default, giving the torque for free motion.
    Returns:
      (k, n) joint torques [N·m], n = model.nv.
    """
    q, qd, qdd = (np.asarray(a, dtype=float).reshape(-1, model.nv) for a in (q, qd, qdd))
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
