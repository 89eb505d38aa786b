"""Any serial arm from its MJCF, as the file comes: :func:`read_robot` makes the user's file the
harness's torque-driven plant in memory (:func:`workcycle.sim.plant.torque_plant.torque_driven`:
the file's actuators of any kind replaced by one motor per chain joint, the joints off the chain
locked, the end effector placed), then checks that it is a chain the tool can use, and
:class:`Robot` is what it reads (the chain's plain description with its joints' armature, damping
and frictionloss, the motors and their torque limits). It is the one reader of every plant: the
paper's file too, the 3R arm's numbers written into it first (:attr:`Request.numbers`,
:func:`workcycle.sim.plant.mjcf.paper_spec`).

A usable robot is a serial chain of hinge joints from the world to the end effector
(:func:`workcycle.sim.plant.chain_model.chain_joints`), each joint driven by its motor, and nothing
else that exerts a force the analytic model does not have:
- every motor (the harness's, after torque_driven) is a ``<motor>`` on a chain joint: a joint
  transmission, no activation dynamics, a fixed gain of 1, no bias, no delay, no damping or
  armature of its own; its torque is gear·control;
- every motor has a symmetric torque limit, the smallest of |gear|·ctrlrange, |gear|·forcerange
  and the joint's actuatorfrcrange, whichever are set (at least one);
- the chain's joints may have armature, damping and frictionloss (the analytic model has them:
  :class:`workcycle.optimizer.arm.chain.Chain`), but no stiffness or damping polynomial, and the
  model has no tendons, equality constraints, flexes, engine plugins or fluid forces, and does
  not disable actuation or the clamping of controls.
Joint limits and contacts are allowed: the analytic model ignores them, the replay has them.
Each refusal is one :class:`~workcycle.optimizer.base.errors.InputError` whose field names the file
and the element (``robot.mjcf: actuator 'elbow'``). The file may use ``<include>``, ``<default>``
classes and meshes; every file it consists of passes the one file guard
(:func:`workcycle.optimizer.base.files.mjcf_files`) before MuJoCo opens it.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import mujoco
import numpy as np

from workcycle.optimizer.arm.backend import Arm, closed_form
from workcycle.optimizer.arm.chain import Chain
from workcycle.optimizer.arm.params import ArmParams
from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.base.files import mjcf_files
from workcycle.optimizer.base.values import frozen, one_line
from workcycle.optimizer.config.schema import in_range
from workcycle.sim.plant.chain_model import chain_from_model, chain_joints
from workcycle.sim.plant.mjcf import paper_spec
from workcycle.sim.plant.torque_plant import torque_driven

__all__ = ["Request", "Robot", "driven_model", "driven_robot", "load_spec", "read_driven", "read_robot",
           "robot_from_model", "same_robot"]


@dataclasses.dataclass(frozen=True)
class Request:
    """How a robot file is made the harness's torque-driven plant
    (:func:`workcycle.sim.plant.torque_plant.torque_driven`).

    Attributes:
      site: robot.site, the end effector: a site's or a body's name ("": the one site at the end).
      offset: (3,) robot.offset, the end effector's offset in that site's or body's frame [m].
      lock: robot.lock, (joint name, value) pairs [rad or m] of joints off the chain.
      torque_limit: limits.torque per chain joint [N·m], used where the file gives a joint no
        limit; None: not given.
      numbers: the 3R arm's numbers, payload 0, written into a file of the paper's layout before
        it is read (:func:`workcycle.sim.plant.mjcf.paper_spec`, torque_limit its motors'); None:
        the file as it comes.
    """

    site: str = ""
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    lock: tuple[tuple[str, float], ...] = ()
    torque_limit: tuple[float, ...] | None = None
    numbers: ArmParams | None = None

    @classmethod
    def of(cls, site: str = "", offset=(0.0, 0.0, 0.0), lock=(), torque_limit=None) -> Request:
        """A request from a scenario's values: lock a mapping or pairs, torque_limit a scalar,
        a sequence or None."""
        return cls(site=site, offset=tuple(float(v) for v in offset),
                   lock=tuple((str(k), float(v)) for k, v in dict(lock).items()),
                   torque_limit=None if torque_limit is None else tuple(float(v) for v in np.atleast_1d(torque_limit)))

    @classmethod
    def for_arm(cls, arm: Arm, site: str = "", offset=(0.0, 0.0, 0.0), lock=(), torque_limit=None) -> Request:
        """How the plant of an arm is read from its file: a chain's file as it comes, or, for the
        3R arm in closed form, the paper's file with the arm's numbers written in."""
        request = cls.of(site, offset, lock, torque_limit)
        if closed_form(arm):
            return dataclasses.replace(request, numbers=arm.replace(payload=0.0))
        return request


@dataclasses.dataclass(frozen=True, eq=False)
class Robot:
    """A serial arm read from MJCF (:func:`read_robot`). Arrays are read-only copies, in chain order
    (base first).

    Attributes:
      chain: the chain's plain description, payload 0 (``chain.replace(payload=...)`` adds one).
      torque_limit: (n,) M_max per joint [N·m], the motor's symmetric limit.
      joint_names: the n chain joints' names, base first.
      actuator_ids: (n,) the id of the motor driving each chain joint in the compiled model.
      gear: (n,) each motor's gear: the joint torque is gear·control [N·m per unit of control].
      mjcf: the file it was read from.
      site: the end-effector site's name in the torque-driven model.
      request: how it was read (:class:`Request`), to build its plant again.
      end_effector: the file's site or body that is the end effector.
      limit_source: (n,) where each torque limit came from, in words ("" where not known).
      locked: joint name -> value [rad or m], the joints off the chain, locked.
    """

    chain: Chain
    torque_limit: np.ndarray
    joint_names: tuple[str, ...]
    actuator_ids: np.ndarray
    gear: np.ndarray
    mjcf: Path
    site: str
    request: Request = None
    end_effector: str = ""
    limit_source: tuple[str, ...] = ()
    locked: dict = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.chain, Chain):
            raise InputError("chain", f"expected a Chain, got {type(self.chain).__name__}")
        n = self.chain.n
        object.__setattr__(self, "torque_limit", frozen("torque_limit", self.torque_limit, (n,)))
        object.__setattr__(self, "actuator_ids", frozen("actuator_ids", self.actuator_ids, (n,), int))
        object.__setattr__(self, "gear", frozen("gear", self.gear, (n,)))
        names = tuple(str(s) for s in self.joint_names)
        if len(names) != n:
            raise InputError("joint_names", f"expected {n} names, got {len(names)}")
        object.__setattr__(self, "joint_names", names)
        object.__setattr__(self, "mjcf", Path(self.mjcf))

    @property
    def n(self) -> int:  # the number of joints
        return self.chain.n


def load_spec(path: str | Path, source: str = "robot.mjcf") -> mujoco.MjSpec:
    """The parsed MJCF of a robot, every file it consists of checked by the one file guard first.

    Raises:
      InputError: ``source`` (or ``source: include 'x.xml'`` for a file it names) when a file is
        missing or not usable, ``source`` "MuJoCo cannot compile it: ..." when MuJoCo cannot parse it.
    """
    p = Path(path)
    mjcf_files(p, source)
    try:
        return mujoco.MjSpec.from_file(str(p))
    except ValueError as e:
        raise InputError(source, f"MuJoCo cannot compile it: {one_line(e)}") from None


def read_robot(path: str | Path, site: str | Request = "", *, source: str = "robot.mjcf") -> Robot:
    """Read the arm a robot's MJCF describes, as the harness's torque-driven plant: the file as it
    comes, made torque-driven in memory (:func:`workcycle.sim.plant.torque_plant.torque_driven`),
    then the checks of the module docstring.

    Args:
      path: the MJCF file (it may include others).
      site: how to read it (:class:`Request`), or just robot.site.
      source: how error messages name the file (the scenario field it came from).
    Raises:
      InputError: the file is missing or unusable, MuJoCo cannot compile it, or it is not a chain
        the tool can use; one line naming the element, e.g. field "robot.mjcf: joint 'elbow'",
        reason "must be a hinge, got SLIDE".
    """
    return read_driven(path, site if isinstance(site, Request) else Request(site=site), source)[2]


def read_driven(path: str | Path, request: Request, source: str = "robot.mjcf"):
    """:func:`read_robot` with what it reads from: (the compiled torque-driven model, its
    :class:`TorquePlant`, the :class:`Robot`)."""
    if not isinstance(request.site, str):
        raise InputError(f"{source}: site", f"expected a site's name, got {request.site!r}")
    model, plant = driven_model(path, request, source)
    return model, plant, driven_robot(model, plant, path, request, source)


def driven_robot(model: mujoco.MjModel, plant, path: str | Path, request: Request,
                 source: str = "robot.mjcf") -> Robot:
    """The robot of a compiled torque-driven model and its TorquePlant (:func:`driven_model`)."""
    robot = robot_from_model(model, plant.site, mjcf=Path(path), source=source)
    return dataclasses.replace(robot, request=request, end_effector=plant.end_effector,
                               limit_source=plant.limit_source, locked=dict(plant.locked))


def driven_model(path: str | Path, request: Request, source: str = "robot.mjcf"):
    """The compiled torque-driven model of a robot file and its :class:`TorquePlant` (the file
    with request.numbers written in, if given)."""
    if request.numbers is None:
        spec = load_spec(path, source)
    else:
        spec = paper_spec(path, request.numbers, request.torque_limit)
    plant = torque_driven(spec, site=request.site, offset=request.offset, lock=dict(request.lock),
                          torque_limit=request.torque_limit, source=source)
    try:
        return plant.spec.compile(), plant
    except ValueError as e:  # torque_driven compiled it already
        raise InputError(source, f"MuJoCo cannot compile it: {one_line(e)}") from None


def robot_from_model(model: mujoco.MjModel, site: str, *, mjcf: str | Path, source: str = "robot.mjcf") -> Robot:
    """The robot of a compiled model (:func:`read_robot` without the file): the checks of the
    module docstring, in order: the chain's structure, what else exerts forces, the chain
    joints' names and effects, the actuators.

    Args:
      model: the compiled model.
      site: the end-effector site's name.
      mjcf: the file the model was compiled from (kept in the Robot).
      source: how error messages name the file.
    Raises:
      InputError: as :func:`read_robot`.
    """
    def err(element: str, reason: str) -> InputError:
        return InputError(f"{source}: {element}", reason)

    joints = chain_joints(model, site, source=source)
    chain = chain_from_model(model, site, source=source)
    _check_no_other_forces(model, err)
    names = []
    for j in joints:
        name = model.joint(j).name
        if not name:
            raise err(f"joint #{j}", "needs a name (the outputs name each joint)")
        names.append(name)
        dof = int(model.jnt_dofadr[j])
        for attr, value, why in (("damping polynomial", np.max(np.abs(model.dof_dampingpoly[dof])),
                                  "the analytic model's damping is linear"),
                                 ("stiffness", model.jnt_stiffness[j], "the analytic model has no springs"),
                                 ("stiffness polynomial", np.max(np.abs(model.jnt_stiffnesspoly[j])),
                                  "the analytic model has no springs")):
            if float(value) != 0.0:
                raise err(f"joint {name!r}", f"{attr} must be 0 in the MJCF ({why}), got {float(value):g}")
    actuator_ids, gear, limit = _motors(model, joints, err, source)
    return Robot(chain=chain, torque_limit=limit, joint_names=tuple(names), actuator_ids=actuator_ids,
                 gear=gear, mjcf=Path(mjcf), site=site)


def _first_name(model: mujoco.MjModel, kind: str, obj: mujoco.mjtObj) -> str:
    """How a message names the first element of a kind: "tendon 'x'" (or "tendon #0")."""
    name = mujoco.mj_id2name(model, obj, 0)
    return f"{kind} {name!r}" if name else f"{kind} #0"


def _check_no_other_forces(model: mujoco.MjModel, err) -> None:
    """No tendon, equality constraint, flex, engine plugin or fluid force (each adds forces the
    chain's analytic dynamics leaves out), and actuation with its control clamping enabled."""
    obj = mujoco.mjtObj
    if model.ntendon:
        raise err(_first_name(model, "tendon", obj.mjOBJ_TENDON), f"tendons are not supported (the model has "
                  f"{model.ntendon}); each chain joint is driven by its motor alone")
    if model.neq:
        kind = mujoco.mjtEq(model.eq_type[0]).name.split("_", 1)[-1]
        raise err(_first_name(model, "equality", obj.mjOBJ_EQUALITY), f"equality constraints are not supported "
                  f"(a {kind} constraint; the model has {model.neq}): a serial chain's joints move independently")
    if model.nflex:
        raise err(_first_name(model, "flex", obj.mjOBJ_FLEX), "flexes (deformable bodies) are not supported")
    if model.nplugin:
        raise err(_first_name(model, "plugin", obj.mjOBJ_PLUGIN), "engine plugins are not supported (they may "
                  "add forces the analytic model has not)")
    for flag in ("ACTUATION", "CLAMPCTRL"):
        if model.opt.disableflags & getattr(mujoco.mjtDisableBit, f"mjDSBL_{flag}"):
            raise err("option", f"flag {flag.lower()} must stay enabled (the motors and their torque limits need it)")
    if model.opt.density != 0 or model.opt.viscosity != 0:
        raise err("option", f"fluid forces must be off (density and viscosity 0), got density "
                  f"{model.opt.density:g}, viscosity {model.opt.viscosity:g}")


def _symmetric_bound(where: str, what: str, lo: float, hi: float, err) -> float:
    """The bound M of a range that must be [-M, M] with M > 0."""
    if not (np.isfinite(lo) and np.isfinite(hi) and hi > 0 and lo == -hi):
        raise err(where, f"{what} must be symmetric about 0, [-M, M] with M > 0 (the torque limit), "
                  f"got [{lo:g}, {hi:g}]")
    return hi


def _motors(model: mujoco.MjModel, joints: tuple[int, ...], err, source: str):
    """The motor of each chain joint: (actuator ids (n,), gears (n,), torque limits (n,) [N·m])."""
    slot = {j: i for i, j in enumerate(joints)}
    n = len(joints)
    ids = np.full(n, -1, dtype=int)
    gear = np.zeros(n)
    limit = np.zeros(n)
    for a in range(model.nu):
        act = model.actuator(a)
        name = act.name or f"#{a}"
        where = f"actuator {name!r}"
        trn = mujoco.mjtTrn(model.actuator_trntype[a])
        if trn != mujoco.mjtTrn.mjTRN_JOINT:
            raise err(where, f"must drive one of the chain's joints (a joint transmission), got a "
                      f"{trn.name.split('_', 1)[-1]} transmission")
        j = int(model.actuator_trnid[a, 0])
        joint = model.joint(j).name or f"#{j}"
        problem = _not_plain(model, a)
        if problem:
            raise err(where, f"must be a plain <motor> (torque = gear·control), got {problem}")
        i = slot[j]  # every joint is a chain joint (chain_joints)
        if ids[i] >= 0:
            first = model.actuator(int(ids[i])).name or f"#{ids[i]}"
            raise err(where, f"drives joint {joint!r}, which actuator {first!r} already drives (one motor per joint)")
        g = float(model.actuator_gear[a, 0])
        if g == 0.0:
            raise err(where, "gear must not be 0")
        bounds = []
        if model.actuator_ctrllimited[a]:
            lo, hi = model.actuator_ctrlrange[a]
            bounds.append(abs(g) * _symmetric_bound(where, "ctrlrange", float(lo), float(hi), err))
        if model.actuator_forcelimited[a]:  # MuJoCo clamps the actuator's force, before the gear
            lo, hi = model.actuator_forcerange[a]
            bounds.append(abs(g) * _symmetric_bound(where, "forcerange", float(lo), float(hi), err))
        if model.jnt_actfrclimited[j]:
            lo, hi = model.jnt_actfrcrange[j]
            bounds.append(_symmetric_bound(f"joint {joint!r}", "actuatorfrcrange", float(lo), float(hi), err))
        if not bounds:
            raise err(where, f"needs a torque limit for joint {joint!r}: a ctrlrange or a forcerange "
                      "(it is neither ctrllimited nor forcelimited)")
        ids[i], gear[i] = a, g
        limit[i] = in_range(f"{source}: {where} torque limit", min(bounds), "limits", "torque")
    for i, j in enumerate(joints):
        if ids[i] < 0:
            raise err(f"joint {model.joint(j).name or f'#{j}'!r}", "has no motor (each chain joint needs one <motor>)")
    return ids, gear, limit


def _not_plain(model: mujoco.MjModel, a: int) -> str:
    """What makes actuator a not a plain motor, in words ("" if it is one)."""
    dyn = mujoco.mjtDyn(model.actuator_dyntype[a])
    gain = mujoco.mjtGain(model.actuator_gaintype[a])
    bias = mujoco.mjtBias(model.actuator_biastype[a])
    if dyn != mujoco.mjtDyn.mjDYN_NONE:
        return f"activation dynamics {dyn.name.split('_', 1)[-1]}"
    if gain != mujoco.mjtGain.mjGAIN_FIXED:
        return f"gain {gain.name.split('_', 1)[-1]}"
    if bias != mujoco.mjtBias.mjBIAS_NONE:
        return f"bias {bias.name.split('_', 1)[-1]} (a servo, e.g. <position> or <velocity>)"
    if float(model.actuator_gainprm[a, 0]) != 1.0:
        return f"gain {float(model.actuator_gainprm[a, 0]):g} (a motor's is 1; scale with gear)"
    for attr, value in (("damping", model.actuator_damping[a]),
                        ("damping polynomial", np.max(np.abs(model.actuator_dampingpoly[a]))),
                        ("armature", model.actuator_armature[a]),
                        ("delay", model.actuator_delay[a])):
        if float(value) != 0.0:
            return f"{attr} {float(value):g}"
    if int(model.actuator_plugin[a]) >= 0:
        return "a plugin"
    return ""


def same_robot(a: Robot, b: Robot) -> bool:
    """Whether two robots read are the same (every field, to the bit)."""
    arrays = ("pos", "quat", "axis", "anchor", "mass", "com", "inertia", "gravity", "site", "armature", "damping",
              "frictionloss")
    return (a.joint_names == b.joint_names and a.site == b.site and a.chain.payload == b.chain.payload
            and all(np.array_equal(getattr(a.chain, k), getattr(b.chain, k)) for k in arrays)
            and all(np.array_equal(getattr(a, k), getattr(b, k)) for k in ("torque_limit", "actuator_ids", "gear")))

