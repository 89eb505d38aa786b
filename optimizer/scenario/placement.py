"""Where the arm stands in the cell: ``robot.base = [x, y, z, yaw]``.

The base frame is the world frame moved by (x, y, z) [m] and turned by yaw [rad] about the
vertical z axis. Gravity points along −z in both frames, so the arm's dynamics in joint space do
not depend on the base; what changes is the joints' task. Cartesian task points are given in the
world and stay there when the base moves: :func:`to_base` turns such a point into the base
frame, in which the arm's own kinematics (closed form or MuJoCo's, on the model at the origin)
solve it. The simulator puts the model's root bodies at the same pose
(:mod:`workcycle.sim.plant.placement`), and :func:`to_world` brings the analytic end effector
back into the world for the replay's comparison.
"""

from __future__ import annotations

import numpy as np

__all__ = ["ORIGIN", "rotation", "to_base", "to_world", "point_in_base", "is_origin"]

#: The default base: the arm at the world's origin, unturned.
ORIGIN = (0.0, 0.0, 0.0, 0.0)


def is_origin(base) -> bool:
    """Whether a base [x, y, z, yaw] is the world's origin (every entry 0)."""
    return not any(float(b) for b in base)


def rotation(yaw: float) -> np.ndarray:
    """(3, 3) rotation about z by yaw [rad], base axes in world coordinates."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def to_base(p, base) -> np.ndarray:
    """World point(s) p: (..., 3) [m] in the base frame of base [x, y, z, yaw]: (..., 3) [m]."""
    b = np.asarray(base, dtype=float)
    return (np.asarray(p, dtype=float) - b[:3]) @ rotation(b[3])


def to_world(p, base) -> np.ndarray:
    """Base-frame point(s) p: (..., 3) [m] in the world: (..., 3) [m]."""
    b = np.asarray(base, dtype=float)
    return np.asarray(p, dtype=float) @ rotation(b[3]).T + b[:3]


def point_in_base(spec: dict, base) -> dict:
    """A task point's table with its Cartesian ``point`` (world) turned into the base frame; a
    point in joints, or any point with the base at the origin, is returned as it is."""
    if "point" not in spec or is_origin(base):
        return spec
    return {**spec, "point": [float(a) for a in to_base(spec["point"], base)]}
