"""The arm of a problem, whichever model describes it: the paper's 3R arm in closed form
(:class:`workcycle.optimizer.arm.params.ArmParams`) or a general serial chain
(:class:`workcycle.optimizer.arm.chain.Chain`). Every function is batched over leading axes and
takes the arm last, as the two models' own functions do.
"""

from __future__ import annotations

import numpy as np

from workcycle.optimizer.arm import chain, dynamics, kinematics
from workcycle.optimizer.arm.chain import Chain
from workcycle.optimizer.arm.params import ArmParams

__all__ = ["Arm", "end_effector", "gravity_torque", "inverse_dynamics", "mass_matrix", "skeleton"]

#: Either model of an arm; both have ``n`` (the number of joints), ``payload`` and ``replace``.
Arm = ArmParams | Chain


def inverse_dynamics(q, qd, qdd, arm: Arm) -> np.ndarray:
    """Joint torques of states: q, qd, qdd (..., n) [rad, rad/s, rad/s²] -> (..., n) [N·m]."""
    if isinstance(arm, Chain):
        return chain.inverse_dynamics(q, qd, qdd, arm)
    return dynamics.inverse_dynamics(q, qd, qdd, arm)


def mass_matrix(q, arm: Arm) -> np.ndarray:
    """Joint-space mass matrices: q (..., n) [rad] -> (..., n, n) [kg·m²]."""
    if isinstance(arm, Chain):
        return chain.mass_matrix(q, arm)
    return dynamics.mass_matrix(q, arm)


def gravity_torque(q, arm: Arm) -> np.ndarray:
    """Torques that hold the arm still: q (..., n) [rad] -> (..., n) [N·m]."""
    if isinstance(arm, Chain):
        return chain.gravity_torque(q, arm)
    return dynamics.gravity_torque(q, arm)


def end_effector(q, arm: Arm) -> np.ndarray:
    """End-effector (site) positions: q (..., n) [rad] -> (..., 3) [m], base frame."""
    if isinstance(arm, Chain):
        return chain.positions(q, arm)[1]
    return kinematics.end_effector(q, arm)


def skeleton(q, arm: Arm) -> np.ndarray:
    """Points to draw the arm through, base to end effector: q (..., n) [rad] -> (..., m, 3) [m].

    For the 3R arm, the base, joints 2 and 3 and the end effector (m = 4); for a chain, the base,
    each body frame's origin and the site (m = n + 2).
    """
    if isinstance(arm, Chain):
        return chain.frame_origins(q, arm)
    return kinematics.joint_positions(q, arm)
