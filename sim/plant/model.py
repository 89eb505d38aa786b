"""The robot that is simulated (:class:`Plant`): an arm, the file it is read from and the joint
effects the analytic model leaves out. Every plant, the paper's 3R arm's included, is read by the
one reader (:func:`workcycle.sim.plant.chain_mjcf.read_robot`, the 3R arm's numbers written into
the paper's file first: :func:`workcycle.sim.plant.mjcf.paper_spec`) and compiled by the one
builder (:func:`workcycle.sim.plant.chain_plant.build_chain_model`: time step, integrator, joint
effects and payload applied with MjSpec, never by copying XML). :func:`build_model` is the 3R
arm's plant in one call; :func:`mujoco_inverse` is MuJoCo's inverse dynamics of such a model
along a batch of states.
"""

from __future__ import annotations

import copy
import dataclasses
from pathlib import Path

import mujoco
import numpy as np

from workcycle.optimizer.arm.backend import Arm, closed_form
from workcycle.optimizer.arm.params import ArmParams
from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.base.values import fmt_numbers, per_joint
from workcycle.sim.plant.chain_mjcf import Request, Robot
from workcycle.sim.plant.chain_plant import build_chain_model, payload_body, read_robot_cached
from workcycle.sim.plant.mjcf import ARM_XML

__all__ = ["Plant", "build_model", "mujoco_inverse", "without_contacts"]


@dataclasses.dataclass(frozen=True)
class Plant:
    """The robot that is simulated: an arm plus the joint effects the analytic model leaves out.

    Attributes:
      arm: the arm of n joints, payload included: the 3R arm's parameters (ArmParams), written
        into its MJCF, or a chain (Chain) read from its MJCF, whose model is simulated as the
        file gives it; the payload is added at the end effector either way.
      damping: (n,) viscous joint damping [N·m·s/rad] (a scalar: the same on every joint).
      frictionloss: (n,) dry joint friction [N·m].
      armature: (n,) rotor inertia reflected to each joint [kg·m²].
      mjcf: the MJCF to start from; None is assets/arm.xml (a chain needs its file).
      site: a chain's end effector in its MJCF, a site or a body ("": the one site at the end).
      offset: (3,) a chain's end-effector offset in that site's or body's frame [m].
      lock: a chain's (joint name, value) pairs of joints off the chain [rad or m].
      limits: the torque limits [N·m]: the 3R arm's motors', or a chain's where its file gives
        none (None: not given; the file's).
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
                   limits=tuple(float(v) for v in pr.torque_limit), **effects)

    def robot(self, torque_limit=None) -> Robot:
        """The plant's robot, read from its file (:func:`workcycle.sim.plant.chain_mjcf.read_robot`),
        with torque_limit as :attr:`limits` (None: those)."""
        limits = self.limits if torque_limit is None else torque_limit
        source = ARM_XML if self.mjcf is None else self.mjcf
        return read_robot_cached(source, Request.for_arm(self.arm, self.site, self.offset, self.lock, limits))

    def __post_init__(self) -> None:
        for name in ("damping", "frictionloss", "armature", "mass_scale"):
            values = per_joint(name, getattr(self, name), self.arm.n, lo=0.0)
            object.__setattr__(self, name, tuple(float(v) for v in values))
        if closed_form(self.arm) and any(v != 1.0 for v in self.mass_scale):
            raise InputError("mass_scale", "applies to a chain's file; a 3R arm's scaled masses are in its numbers")
        if not closed_form(self.arm) and self.mjcf is None:
            raise InputError("mjcf", "a chain's plant is built from its MJCF file, which is not given")

    @property
    def site_name(self) -> str:
        """The name of the end-effector site in the built model."""
        return self.robot().site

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
        """The MuJoCo model of this plant (:func:`workcycle.sim.plant.chain_plant.build_chain_model`),
        with the motors' torque limits torque_limit: (n,) [N·m], which a chain's file must give
        (or leave to :attr:`limits`) alike."""
        limits = per_joint("torque_limit", torque_limit, self.arm.n, lo=0.0)
        if np.any(limits <= 0):
            raise InputError("torque_limit", f"expected positive values, got {fmt_numbers(limits)}")
        robot = self.robot(tuple(float(v) for v in limits))
        if not np.array_equal(limits, robot.torque_limit):
            raise InputError("torque_limit", f"{fmt_numbers(limits)} differs from the motors' "
                             f"{fmt_numbers(robot.torque_limit)}")
        return build_chain_model(robot, payload=self.arm.payload, timestep=timestep, damping=self.damping,
                                 frictionloss=self.frictionloss, armature=self.armature,
                                 mass_scale=self.mass_scale, **kwargs)

    def payload_body(self, model: mujoco.MjModel) -> int:
        """The id of the body that holds the payload in a model this plant built (-1: none of its
        own, its mass joined to the end effector's body)."""
        return payload_body(model)

    def drives(self) -> tuple[np.ndarray, np.ndarray]:
        """(n,) the actuator of each joint, in joint order, and (n,) its gear: joint j's torque
        is gear[j]·ctrl[actuator[j]] [N·m]."""
        robot = self.robot()
        return np.asarray(robot.actuator_ids, dtype=int), np.asarray(robot.gear, dtype=float)


def build_model(arm: ArmParams, torque_limit=(10.0, 50.0, 30.0), timestep: float = 0.001, *,
                damping=0.0, frictionloss=0.0, armature=0.0, integrator: str = "rk4",
                mjcf: str | Path | None = None) -> mujoco.MjModel:
    """The MuJoCo model of the 3R arm's plant: :class:`Plant` built (every parameter applied with
    MjSpec, each set compiled once; every call returns a copy of its own, which the caller may
    change).

    Args:
      arm: lengths, masses, centres of mass, inertia diagonals, payload and gravity.
      torque_limit: (3,) M_max per joint [N·m]; each motor's control range.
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
    plant = Plant(arm, damping=damping, frictionloss=frictionloss, armature=armature,
                  mjcf=None if mjcf is None else Path(mjcf))
    return plant.build(torque_limit, timestep, integrator=integrator)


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
