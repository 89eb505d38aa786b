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

from workcycle.optimizer.arm.backend import Arm, closed_form
from workcycle.optimizer.arm.kinematics import UnreachableError, inverse_kinematics
from workcycle.optimizer.arm.params import ArmParams
from workcycle.optimizer.base.errors import InputError, ScenarioError
from workcycle.optimizer.base.files import mjcf_files
from workcycle.optimizer.config.schema import FIELDS, fit_joints

__all__ = ["RobotReader", "file_options", "fit_fields", "read_arm", "resolve_point"]


class RobotReader(Protocol):
    """What the simulator provides to read arms (``workcycle.sim.plant.robot.READER``)."""

    def read(self, mjcf: Path, site: str, *, offset=(0.0, 0.0, 0.0), lock=(), torque_limit=None
             ) -> tuple[Arm, np.ndarray, str]:
        """The arm an MJCF file describes, with the payload the model carries, its torque limits
        (n,) [N·m] (the file's, else torque_limit's), and the end effector's name (site, or for
        "" the one the reader chose; "" for a 3R arm, whose site is fixed). offset (3,) [m] moves
        the end effector in its frame; lock maps joints off the chain to their values. Raises
        InputError naming the element that cannot be used."""

    def solve_point(self, arm: Arm, mjcf: Path | None, site: str, point: np.ndarray, near: np.ndarray | str,
                    field: str, *, offset=(0.0, 0.0, 0.0), lock=(), torque_limit=None) -> np.ndarray:
        """(n,) joint angles [rad] that put the end effector (read as :meth:`read` does) at point
        (3,) [m], found from near (n,) [rad] or from the model's keyframe of that name;
        UnreachableError (naming field, stating the residual) when none is found."""


def _mjcf_path(robot: dict, given: set, source: Path | None) -> Path:
    """The MJCF file robot.mjcf names, with every file it names checked by the one file guard
    (:func:`workcycle.optimizer.base.files.mjcf_files`), and no other robot field given."""
    clash = sorted(k for (s, k) in given if s == "robot" and k not in ("mjcf", "payload", "site", "base", "offset",
                                                                        "lock"))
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
        arm, motor_limits, robot["site"] = reader.read(mjcf, robot["site"], **file_options(t, given))
    except InputError as e:  # a model that cannot be used; any other exception is a bug
        if e.field.startswith(("robot.", "limits.")):  # a scenario field (robot.site, limits.torque, ...)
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
    if closed_form(arm):
        robot.update(lengths=list(arm.lengths), masses=list(arm.masses), com=list(arm.com),
                     inertia=[list(r) for r in arm.inertia], gravity=arm.gravity)
    else:  # a chain's numbers are the file's; the resolved table keeps only what names them
        for key in ("lengths", "masses", "com", "inertia", "gravity"):
            robot.pop(key)
    return arm


def file_options(t: dict, given: set) -> dict:
    """How the reader makes robot.mjcf torque-driven: robot.offset, robot.lock, and limits.torque
    where the scenario gives it (used where the file gives a joint no limit)."""
    return {"offset": tuple(t["robot"]["offset"]), "lock": tuple(t["robot"]["lock"].items()),
            "torque_limit": t["limits"]["torque"] if ("limits", "torque") in given else None}


def read_arm(t: dict, given: set, source: Path | None, reader: RobotReader | None) -> tuple[Arm, Path | None]:
    """The arm, from robot.mjcf or from the robot fields, and the MJCF file (or None)."""
    robot = t["robot"]
    if robot["mjcf"]:
        mjcf = _mjcf_path(robot, given, source)
        return _arm_from_file(t, given, mjcf, reader), mjcf
    for key in ("site", "offset", "lock"):
        if ("robot", key) in given:
            raise ScenarioError(f"robot.{key}", "applies to robot.mjcf, which is not given")
    try:
        return ArmParams(lengths=robot["lengths"], masses=robot["masses"], com=robot["com"],
                         inertia=robot["inertia"], payload=robot["payload"],
                         gravity=robot["gravity"]), None
    except InputError as e:
        raise ScenarioError(f"robot.{e.field}", e.reason) from None


def resolve_point(where: str, spec: dict, arm: Arm, mjcf: Path | None, site: str, given: bool,
                  reader: RobotReader | None, options: dict | None = None) -> np.ndarray:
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
        if not closed_form(arm):
            raise ScenarioError(where, "reach and elbow choose a branch of the paper's 3R arm; for this "
                                f"arm give near = [{n} angles], a configuration near the one wanted")
        try:
            return inverse_kinematics(spec["point"], spec["reach"], spec["elbow"], arm, name=where)
        except UnreachableError as e:
            raise ScenarioError(e.field, e.reason) from None
    near = spec["near"]  # n angles, or a keyframe's name, which the reader looks up in the model
    if isinstance(near, str) and not (1 <= len(near) <= 64 and near.isprintable()):
        raise ScenarioError(f"{where}.near", f"a keyframe's name must be 1 to 64 printable characters, got {near!r}")
    if not isinstance(near, str):
        near = np.array(near, dtype=float)
        if near.shape != (n,):
            raise ScenarioError(f"{where}.near", f"expected {n} angles, one per joint of the arm, or a "
                                f"keyframe's name, got {near.size} angles")
    if reader is None:
        raise ScenarioError(where, "solving a point from near needs the simulator (use the workcycle CLI)")
    try:
        return np.asarray(reader.solve_point(arm, mjcf, site, np.array(spec["point"], dtype=float), near, where,
                                             **(options or {})), dtype=float)
    except InputError as e:
        raise ScenarioError(e.field, e.reason) from None


def fit_fields(t: dict, given: set, n: int) -> None:
    """Fit every per-joint field of t to n joints in place (a scalar becomes n numbers)."""
    for section, fields in FIELDS.items():
        for key, f in fields.items():
            if f.kind == "joints":
                t[section][key] = fit_joints(f"{section}.{key}", t[section][key], n, (section, key) in given,
                                             f.any_arm)
            elif f.kind == "models":
                value = t[section][key]
                names = [value] if isinstance(value, str) else value
                if len(names) == 1:
                    names = names * n
                if len(names) != n:
                    raise ScenarioError(f"{section}.{key}", f"expected one model or {n}, one per joint of "
                                        f"the arm, got {len(names)}")
                t[section][key] = list(names)
