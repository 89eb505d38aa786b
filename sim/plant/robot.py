"""The simulator's side of reading a scenario's arm (:class:`workcycle.optimizer.scenario.cell.RobotReader`):
an MJCF of the paper's layout is read as the 3R arm in closed form (:mod:`workcycle.sim.plant.mjcf`),
any other as a general serial chain (:mod:`workcycle.sim.plant.chain_model`); a Cartesian task point
given with ``near`` is solved on MuJoCo's Jacobians (:mod:`workcycle.sim.plant.ik`).
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from workcycle.optimizer.arm.backend import Arm
from workcycle.optimizer.arm.chain import Chain
from workcycle.optimizer.base.errors import InputError
from workcycle.sim.plant.chain_mjcf import Request, driven_model, read_robot
from workcycle.sim.plant.ik import solve_point
from workcycle.sim.plant.mjcf import EE_SITE, arm_from_mjcf, compile_file, paper_layout
from workcycle.sim.plant.model import build_model

__all__ = ["READER", "SimulatorReader", "only_site"]


def only_site(model: mujoco.MjModel, source: str = "robot.mjcf") -> str:
    """The name of a model's only site (the end effector when robot.site is not given)."""
    if model.nsite == 0:
        raise InputError(source, "has no site to be the end effector, and is not the paper's arm (joints "
                         "j1..j3, bodies link1..link3 and payload); add a site at the tool")
    if model.nsite > 1:
        names = ", ".join(repr(model.site(i).name) for i in range(min(model.nsite, 8)))
        raise InputError("robot.site", f"{source} has {model.nsite} sites ({names}); name the end effector's")
    name = model.site(0).name
    if not name:
        raise InputError("robot.site", f"the only site of {source} has no name; name it")
    return name


class SimulatorReader:
    """Reads arms from MJCF files and solves Cartesian task points, with MuJoCo."""

    def read(self, mjcf: Path, site: str, *, offset=(0.0, 0.0, 0.0), lock=(), torque_limit=None
             ) -> tuple[Arm, np.ndarray, str]:
        """The arm of an MJCF file, its torque limits (n,) [N·m] and its end effector's name.

        A file of the paper's layout (:func:`workcycle.sim.plant.mjcf.paper_layout`), given without a
        site or with its own (``ee``) and no offset or lock, is the 3R arm in closed form; any
        other file is read as it comes, made torque-driven in memory
        (:func:`workcycle.sim.plant.chain_mjcf.read_robot`). The name returned is the site or body
        of the file that is the end effector (the one chosen where site is "").
        """
        request = Request.of(site, offset, lock, torque_limit)
        if site in ("", EE_SITE) and not any(request.offset) and not request.lock:
            model = compile_file(mjcf)
            if paper_layout(model):
                arm, limits = arm_from_mjcf(mjcf)
                return arm, limits, ""
        robot = read_robot(mjcf, request)
        return robot.chain, robot.torque_limit, robot.end_effector

    def solve_point(self, arm: Arm, mjcf: Path | None, site: str, point: np.ndarray, near: np.ndarray,
                    field: str, *, offset=(0.0, 0.0, 0.0), lock=(), torque_limit=None) -> np.ndarray:
        """(n,) joint angles [rad] that put the end effector at point (3,) [m], from near (n,)."""
        if isinstance(arm, Chain):
            model, plant = driven_model(mjcf, Request.of(site, offset, lock, torque_limit))
            site = plant.site
        else:
            model, site = build_model(arm, mjcf=mjcf), EE_SITE
        return solve_point(model, site, point, near, field=field)


#: The reader the command line loads scenarios with.
READER = SimulatorReader()
