"""The simulator's side of reading a scenario's arm (:class:`workcycle.optimizer.scenario.cell.RobotReader`):
an MJCF of the paper's layout is recognised for the fast path, the 3R arm in closed form
(:func:`workcycle.sim.plant.mjcf.paper_arm`), any other read as a general serial chain
(:func:`workcycle.sim.plant.chain_mjcf.read_robot`); a Cartesian task point given with ``near`` is
solved on MuJoCo's Jacobians (:mod:`workcycle.sim.plant.ik`) of the arm's torque-driven model, read
as every plant is.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from workcycle.optimizer.arm.backend import Arm
from workcycle.sim.plant.chain_mjcf import Request, driven_model, read_robot
from workcycle.sim.plant.ik import solve_point
from workcycle.sim.plant.mjcf import ARM_XML, paper_arm

__all__ = ["READER", "SimulatorReader"]


class SimulatorReader:
    """Reads arms from MJCF files and solves Cartesian task points, with MuJoCo."""

    def read(self, mjcf: Path, site: str, *, offset=(0.0, 0.0, 0.0), lock=(), torque_limit=None
             ) -> tuple[Arm, np.ndarray, str]:
        """The arm of an MJCF file, its torque limits (n,) [N·m] and its end effector's name.

        A file of the paper's layout (:func:`workcycle.sim.plant.mjcf.paper_arm`), given without a
        site or with its own (``ee``) and no offset or lock, is the 3R arm in closed form; any
        other file is read as it comes, made torque-driven in memory
        (:func:`workcycle.sim.plant.chain_mjcf.read_robot`). The name returned is the site or body
        of the file that is the end effector (the one chosen where site is "").
        """
        request = Request.of(site, offset, lock, torque_limit)
        paper = paper_arm(mjcf, site, request.offset, request.lock)
        if paper is not None:
            return (*paper, "")
        robot = read_robot(mjcf, request)
        return robot.chain, robot.torque_limit, robot.end_effector

    def solve_point(self, arm: Arm, mjcf: Path | None, site: str, point: np.ndarray, near: np.ndarray,
                    field: str, *, offset=(0.0, 0.0, 0.0), lock=(), torque_limit=None) -> np.ndarray:
        """(n,) joint angles [rad] that put the end effector at point (3,) [m], from near (n,)."""
        model, plant = driven_model(ARM_XML if mjcf is None else mjcf,
                                    Request.for_arm(arm, site, offset, lock, torque_limit))
        return solve_point(model, plant.site, point, near, field=field)


#: The reader the command line loads scenarios with.
READER = SimulatorReader()
