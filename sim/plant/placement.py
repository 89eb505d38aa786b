"""The arm placed in the cell: a compiled model's root bodies moved to ``robot.base``.

:func:`place` composes the base pose (x, y, z, yaw; :mod:`workcycle.optimizer.scenario.placement`)
with the pose of every body whose parent is the world, in a model's own copy. That is the pose
MjSpec would have compiled had the robot been attached at the base: each such body's frame
relative to the world is ``body_pos``/``body_quat``, and nothing else of the model depends on it
(masses and inertias are in the bodies' own frames). What stays in the world (the floor, the
world's own geoms and lights) stays where it is.
"""

from __future__ import annotations

import mujoco
import numpy as np

from workcycle.optimizer.scenario.placement import is_origin

__all__ = ["place"]


def place(model: mujoco.MjModel, base) -> mujoco.MjModel:
    """The model with its arm standing at base [x, y, z, yaw] [m, rad]; changed in place and
    returned (callers pass their own copy). A base at the origin changes nothing."""
    if is_origin(base):
        return model
    b = np.asarray(base, dtype=float)
    turn = np.array([np.cos(b[3] / 2), 0.0, 0.0, np.sin(b[3] / 2)])  # about z, (w, x, y, z)
    rot = np.empty(9)
    mujoco.mju_quat2Mat(rot, turn)
    rot = rot.reshape(3, 3)
    for body in range(1, model.nbody):
        if model.body_parentid[body] != 0:
            continue
        model.body_pos[body] = rot @ model.body_pos[body] + b[:3]
        q = np.empty(4)
        mujoco.mju_mulQuat(q, turn, model.body_quat[body])
        model.body_quat[body] = q
    return model
