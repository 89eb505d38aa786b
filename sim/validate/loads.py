"""What the arm carries along a replay: a cycle's part, picked and placed, as the mass of the
payload's body, changed between MuJoCo steps.

The part is a change of mass, not a second body welded on and off. The analytic model takes the
payload as a point mass at the end effector, and a mass change is exactly that: at a pick the
torque MuJoCo needs jumps by the analytic gravity torque of the part, to round-off
(tests/test_cycle.py). A weld is an equality constraint, soft in MuJoCo, whose settling would add
a transient of its own to the tracking being checked, and a free body to weld would need a place
to rest and contacts.
"""

from __future__ import annotations

import mujoco
import numpy as np

from workcycle.optimizer.base.errors import InputError
from workcycle.sim.plant.model import Plant, mujoco_inverse

__all__ = ["carried", "load_changes", "required_torque", "set_load"]


def carried(problem, plant: Plant, x, t) -> np.ndarray:
    """(n_times,) what the plant's arm carries at times t of cycle x [kg]: the problem's payload
    schedule, moved by the plant's perturbation of the payload (exactly the plant's payload
    wherever the problem carries its own)."""
    sched = problem.payload_at(x, t)
    own = float(problem.arm.payload)
    return np.where(sched == own, float(plant.arm.payload), sched + (float(plant.arm.payload) - own))


def load_changes(model, plant: Plant, mass_of: np.ndarray) -> dict[int, tuple[int, float]]:
    """step j -> (body, mass [kg]) where the payload's mass changes (at a cycle's pick or place):
    the body whose mass MuJoCo changes between steps, none for a single move."""
    body = plant.payload_body(model)
    changes = np.flatnonzero(np.diff(mass_of, prepend=model.body_mass[body] if body >= 0 else mass_of[0]))
    if not changes.size:
        return {}
    if body < 0:
        raise InputError("robot.mjcf", "a cycle picks and places a part at the end effector, but the model's "
                         "<compiler fusestatic> joined the payload to the site's body")
    return {int(j): (body, float(mass_of[j])) for j in changes}


def set_load(model, scratch, body: int, mass: float) -> None:
    """The payload's body given a new mass, and the model's constants derived from the masses
    (mj_setConst, on a scratch MjData: it poses the model at qpos0)."""
    model.body_mass[body] = mass
    mujoco.mj_setConst(model, scratch)


def required_torque(model, plant: Plant, q, qd, qdd, mass_of: np.ndarray) -> np.ndarray:
    """(n, J) MuJoCo's inverse dynamics along the plan, each sample with the payload mass_of then."""
    loads = load_changes(model, plant, mass_of)
    if not loads:
        return mujoco_inverse(model, q, qd, qdd)
    out = np.empty_like(q)
    scratch = mujoco.MjData(model)
    edges = sorted(loads) + [len(q)]
    if edges[0] > 0:
        out[:edges[0]] = mujoco_inverse(model, q[:edges[0]], qd[:edges[0]], qdd[:edges[0]])
    for a, b in zip(edges, edges[1:], strict=False):
        set_load(model, scratch, *loads[a])
        out[a:b] = mujoco_inverse(model, q[a:b], qd[a:b], qdd[a:b])
    return out
