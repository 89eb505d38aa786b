"""The arm of a scenario and its task points: from the robot fields (the paper's 3R arm) or from
an MJCF file (any serial chain of hinges, read by the simulator), the points A and B in joints
or as Cartesian positions, and every per-joint field fitted to the arm's n joints.

Reading an MJCF and solving a Cartesian point on a general arm need MuJoCo, which this package
never imports: the caller passes a :class:`RobotReader` (``workcycle.sim.plant.robot`` is one).
"""

from __future__ import annotations

from pathlib import Path
from typing import Protocol

import numpy as np

from workcycle.optimizer.arm.backend import Arm
from workcycle.optimizer.arm.kinematics import UnreachableError, inverse_kinematics
from workcycle.optimizer.arm.params import ArmParams
from workcycle.optimizer.base.errors import InputError, ScenarioError
from workcycle.optimizer.base.files import mjcf_files
from workcycle.optimizer.config.schema import FIELDS, fit_joints

__all__ = ["RobotReader", "fit_fields", "read_arm", "resolve_point"]


class RobotReader(Protocol):
    """What the simulator provides to read arms (``workcycle.sim.plant.robot.READER``)."""

    def read(self, mjcf: Path, site: str) -> tuple[Arm, np.ndarray, str]:
        """The arm an MJCF file describes, with the payload the model carries, its motors'
        torque limits (n,) [N·m], and the end-effector site's name (site, or for "" the one the
        reader chose; "" for a 3R arm, whose site is fixed). Raises InputError naming the
        element that cannot be used."""

    def solve_point(self, arm: Arm, mjcf: Path | None, site: str, point: np.ndarray, near: np.ndarray,
                    field: str) -> np.ndarray:
        """(n,) joint angles [rad] that put the site at point (3,) [m], found from near (n,)
        [rad]; UnreachableError (naming field, stating the residual) when none is found."""


def _mjcf_path(robot: dict, given: set, source: Path | None) -> Path:
    """The MJCF file robot.mjcf names, with every file it names checked by the one file guard
    (:func:`workcycle.optimizer.base.files.mjcf_files`), and no other robot field given."""
    clash = sorted(k for (s, k) in given if s == "robot" and k not in ("mjcf", "payload", "site", "base"))
    if clash:
        raise ScenarioError(f"robot.{clash[0]}", "cannot be given together with robot.mjcf")
    base = source.parent if source else Path.cwd()
    try:
        mjcf = (base / robot["mjcf"]).resolve()
    except (ValueError, OSError):
        raise ScenarioError("robot.mjcf", f"not a usable path {robot['mjcf']!r}") from None
    try:
        mjcf_files(mjcf, "robot.mjcf")  # the model and every file it names, before MuJoCo opens them
    except InputError as e:
        raise ScenarioError(e.field, e.reason) from None
    return mjcf


def _arm_from_file(t: dict, given: set, mjcf: Path, reader: RobotReader | None) -> Arm:
    """The arm of an MJCF file; its motor ranges become limits.torque, and t["robot"] gets the
    numbers of a 3R arm (a chain's come from the file)."""
    if reader is None:
        raise ScenarioError("robot.mjcf", "reading an MJCF needs the simulator (use the workcycle CLI)")
    robot = t["robot"]
    try:
        arm, motor_limits, robot["site"] = reader.read(mjcf, robot["site"])
    except InputError as e:  # a model that cannot be used; any other exception is a bug
        if e.field.startswith("robot."):
            raise ScenarioError(e.field, e.reason) from None
        raise ScenarioError("robot.mjcf", str(e)) from None
    motor_limits = [float(a) for a in motor_limits]
    if ("limits", "torque") in given and fit_joints("limits.torque", t["limits"]["torque"], arm.n,
                                                    True) != motor_limits:
        raise ScenarioError(
            "limits.torque", f"{t['limits']['torque']} differs from the motor ranges "
            f"{motor_limits} of robot.mjcf")
    t["limits"]["torque"] = motor_limits
    if ("robot", "payload") in given:
        arm = arm.replace(payload=robot["payload"])
    robot["payload"] = arm.payload
    if isinstance(arm, ArmParams):
        robot.update(lengths=list(arm.lengths), masses=list(arm.masses), com=list(arm.com),
                     inertia=[list(r) for r in arm.inertia], gravity=arm.gravity)
    else:  # a chain's numbers are the file's; the resolved table keeps only what names them
        for key in ("lengths", "masses", "com", "inertia", "gravity"):
            robot.pop(key)
    return arm


def read_arm(t: dict, given: set, source: Path | None, reader: RobotReader | None) -> tuple[Arm, Path | None]:
    """The arm, from robot.mjcf or from the robot fields, and the MJCF file (or None)."""
    robot = t["robot"]
    if robot["mjcf"]:
        mjcf = _mjcf_path(robot, given, source)
        return _arm_from_file(t, given, mjcf, reader), mjcf
    if ("robot", "site") in given:
        raise ScenarioError("robot.site", "names a site of robot.mjcf, which is not given")
    try:
        return ArmParams(lengths=robot["lengths"], masses=robot["masses"], com=robot["com"],
                         inertia=robot["inertia"], payload=robot["payload"],
                         gravity=robot["gravity"]), None
    except InputError as e:
        raise ScenarioError(f"robot.{e.field}", e.reason) from None


def resolve_point(where: str, spec: dict, arm: Arm, mjcf: Path | None, site: str, given: bool,
                  reader: RobotReader | None) -> np.ndarray:
    """(n,) joint angles of a task point [rad]; an unreachable point names ``where``."""
    n = arm.n
    if "joints" in spec:
        q = np.array(spec["joints"], dtype=float)
        if q.shape != (n,):
            what = f"{where}.joints"
            if not given:
                raise ScenarioError(where, f"its default is for the paper's 3 joints; give joints = [{n} "
                                    f"angles] or point = [x, y, z] with near = [{n} angles]")
            raise ScenarioError(what, f"expected {n} angles, one per joint of the arm, got {q.size}")
        return q
    if "reach" in spec:
        if not isinstance(arm, ArmParams):
            raise ScenarioError(where, "reach and elbow choose a branch of the paper's 3R arm; for this "
                                f"arm give near = [{n} angles], a configuration near the one wanted")
        try:
            return inverse_kinematics(spec["point"], spec["reach"], spec["elbow"], arm, name=where)
        except UnreachableError as e:
            raise ScenarioError(e.field, e.reason) from None
    near = np.array(spec["near"], dtype=float)
    if near.shape != (n,):
        raise ScenarioError(f"{where}.near", f"expected {n} angles, one per joint of the arm, got {near.size}")
    if reader is None:
        raise ScenarioError(where, "solving a point from near needs the simulator (use the workcycle CLI)")
    try:
        return np.asarray(reader.solve_point(arm, mjcf, site, np.array(spec["point"], dtype=float), near, where),
                          dtype=float)
    except InputError as e:
        raise ScenarioError(e.field, e.reason) from None


def fit_fields(t: dict, given: set, n: int) -> None:
    """Fit every per-joint field of t to n joints in place (a scalar becomes n numbers)."""
    for section, fields in FIELDS.items():
        for key, f in fields.items():
            if f.kind == "joints":
                t[section][key] = fit_joints(f"{section}.{key}", t[section][key], n, (section, key) in given)
            elif f.kind == "models":
                value = t[section][key]
                names = [value] if isinstance(value, str) else value
                if len(names) == 1:
                    names = names * n
                if len(names) != n:
                    raise ScenarioError(f"{section}.{key}", f"expected one model or {n}, one per joint of "
                                        f"the arm, got {len(names)}")
                t[section][key] = list(names)
